//! Throughput of a sweep: `--runs` runs of the `ch5.position_feedback` preset (one Omni, the
//! position-feedback architecture (5.28)–(5.31) under the sinusoidal delays (5.40), 20 s at
//! 1 ms), each with its own `setpoint.K1` (50 mN·m·s/rad raised by up to 1 %, so every run is a
//! different simulation), on `--threads` threads, through [`netrobots_sweep::sweep`].
//!
//! ```text
//! cargo run --release -p netrobots-sweep --example ch5_sweep -- --runs 10000 --threads 2 \
//!     [--t-final 20] [--chunk 1000]
//! ```
//!
//! The runs go in calls of `--chunk` runs (outcomes kept: metrics only, no trajectories), so
//! the memory stays that of one run per thread plus the outcomes. Prints one JSON object:
//! `{"runs", "threads", "t_final", "wall_secs", "secs_per_run", "finished", "steps",
//! "ns_per_step", "final_error": [min, max]}` (`ns_per_step`: wall time per integration step
//! and thread).

use std::time::Instant;

use netrobots_sweep::{RunSpec, SweepControl, SweepOptions, sweep};
use serde_json::{Value, json};

fn arg(args: &[String], name: &str, default: f64) -> f64 {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .map_or(default, |v| {
            v.parse()
                .unwrap_or_else(|_| panic!("{name}: not a number: {v}"))
        })
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let runs = arg(&args, "--runs", 1000.0) as usize;
    let threads = arg(&args, "--threads", 2.0) as usize;
    let t_final = arg(&args, "--t-final", 20.0);
    let chunk = (arg(&args, "--chunk", 1000.0) as usize).max(1);
    let text = include_str!(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../python/netrobots/presets/ch5.position_feedback.toml"
    ));
    let mut doc: Value = toml::from_str(text).expect("the preset is TOML");
    doc["t_final"] = json!(t_final);
    // The normalized document is the base a sweep assigns into.
    let base = netrobots_sim::validate_value(doc)
        .expect("the preset is valid")
        .normalized();
    let specs: Vec<RunSpec> = (0..runs)
        .map(|i| RunSpec {
            index: i as u64,
            assignments: vec![(
                "setpoint.K1".into(),
                json!(50.0 * (1.0 + 0.01 * i as f64 / runs as f64)),
            )],
        })
        .collect();
    let (opts, control) = (SweepOptions::default(), SweepControl::default());
    let start = Instant::now();
    let (mut finished, mut steps) = (0usize, 0usize);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for part in specs.chunks(chunk) {
        let out = sweep(&base, part, &opts, &control, Some(threads)).expect("the sweep runs");
        for o in &out {
            finished += usize::from(o.status == "finished");
            steps += o.steps;
            if let Some(&e) = o.metrics.get("final_error") {
                (lo, hi) = (lo.min(e), hi.max(e));
            }
        }
    }
    let wall = start.elapsed().as_secs_f64();
    println!(
        "{}",
        json!({
            "runs": runs, "threads": threads, "t_final": t_final, "wall_secs": wall,
            "secs_per_run": wall / runs as f64, "finished": finished, "steps": steps,
            "ns_per_step": 1e9 * wall * threads as f64 / steps as f64,
            "final_error": [lo, hi],
        })
    );
}
