// Throwaway (not committed): every preset's run, hashed, and its arrays dumped for diffs.
use std::io::Write;
fn main() {
    let dir = std::path::Path::new("/work/main/python/netrobots/presets");
    let out = std::env::args().nth(1).expect("out dir");
    std::fs::create_dir_all(&out).unwrap();
    let mut names: Vec<_> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    names.sort();
    for p in names {
        let text = std::fs::read_to_string(&p).unwrap();
        let v: toml::Value = toml::from_str(&text).unwrap();
        let j = serde_json::to_value(v).unwrap();
        let plan = netrobots_sim::validate_value(j).unwrap();
        let run = plan.run(&mut Default::default()).unwrap();
        let stem = p.file_stem().unwrap().to_string_lossy().to_string();
        let mut f = std::fs::File::create(format!("{out}/{stem}.txt")).unwrap();
        writeln!(f, "status {:?} steps {} stopped {:?}", run.status, run.steps, run.stopped_at_secs.to_bits()).unwrap();
        for (k, m) in &run.metrics { writeln!(f, "metric {k} {:016x} {m}", m.to_bits()).unwrap(); }
        for s in &run.signals {
            let h = s.data.iter().fold(0xcbf29ce484222325u64, |h, x| (h ^ x.to_bits()).wrapping_mul(0x100000001b3));
            writeln!(f, "signal {} {:?} {} {:016x}", s.name, s.robot, s.data.len(), h).unwrap();
        }
        let h = run.t_secs.iter().fold(0u64, |h, x| (h ^ x.to_bits()).wrapping_mul(0x100000001b3));
        writeln!(f, "t {h:016x}").unwrap();
        println!("{stem} {:?}", run.status);
    }
}
