//! Criterion benchmark: nanoseconds per integration step of the Chapter 5 presets (read from
//! their TOML files) on the default Omni (scattering under constant delays, position feedback
//! under (5.41)). Each iteration is a whole 1 s run (validation, bounds, layout, breaking-point
//! schedule, 1000 steps, result extraction); the throughput line reads as steps per second.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};

#[path = "../tests/common/mod.rs"]
mod common;
use common::preset;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("waves");
    g.sample_size(10);
    for (name, mut s) in [
        ("scattering_const_1s", preset("ch5.scattering")),
        (
            "position_feedback_5_41_1s",
            preset("ch5.position_feedback_fast"),
        ),
    ] {
        s.t_final_secs = 1.0;
        s.record_every = 100;
        let steps = s.run().unwrap().steps;
        eprintln!("{name}: {steps} steps per run (time per run / steps = ns per step)");
        g.throughput(Throughput::Elements(steps as u64));
        g.bench_function(name, |b| b.iter(|| s.run().unwrap()));
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
