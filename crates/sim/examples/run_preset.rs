//! Runs a scenario file (TOML), optionally shortened, and prints `steps robots status`.
//!
//! The native driver of `benches/callgrind_presets.py --native`: no interpreter, so the
//! difference of two run lengths under callgrind is the engine's own cost per step.
//!
//! With `--dump FILE` it also writes every recorded signal and metric as JSON, for
//! `benches/fingerprint.py` to compare a change's output with before it.
//!
//! ```text
//! cargo run --release -p netrobots-sim --example run_preset -- \
//!     python/netrobots/presets/ch2.planar5_sync_delay.toml [t_final] [--dump out.json]
//! ```

use netrobots_sim::{Control, validate_value};

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let dump = args.iter().position(|a| a == "--dump").map(|i| {
        let file = args.get(i + 1).expect("--dump needs a file").clone();
        args.drain(i..i + 2);
        file
    });
    let mut args = args.into_iter();
    let path = args
        .next()
        .expect("usage: run_preset SCENARIO.toml [t_final] [--dump FILE]");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let table: toml::Table = toml::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut doc = serde_json::to_value(table).expect("TOML is JSON-like");
    if let Some(t) = args.next() {
        let t: f64 = t.parse().expect("t_final is a number");
        doc["t_final"] = serde_json::json!(t);
    }
    let plan = validate_value(doc).unwrap_or_else(|e| panic!("{path}: {e}"));
    let run = plan
        .run(&mut Control::default())
        .unwrap_or_else(|e| panic!("{path}: {e}"));
    println!("{} {} {}", run.steps, run.n_robots(), run.status.word());
    if let Some(file) = dump {
        let mut signals = serde_json::Map::new();
        signals.insert("t".into(), run.t_secs.clone().into());
        for s in &run.signals {
            let key = match s.robot {
                Some(r) => format!("{}[{r}]", s.name),
                None => s.name.clone(),
            };
            signals.insert(key, s.data.clone().into());
        }
        let out = serde_json::json!({
            "status": run.status.word(),
            "steps": run.steps,
            "metrics": run.metrics,
            "signals": signals,
        });
        std::fs::write(&file, out.to_string()).unwrap_or_else(|e| panic!("{file}: {e}"));
    }
}
