//! Criterion benchmarks of the integrator alone: nanoseconds per RK4 step for the scalar DDE
//! `x' = -x(t - 1)` and for a chain of 10 coupled delayed oscillators, each with and without
//! delays (the difference is the cost of the history). `benches/dde_numpy_baseline.py` at the
//! repository root times the same problems in numpy and prints the ratio.
//!
//! Each criterion iteration is one step (`iter_custom`), so the reported time is ns/step.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use netrobots_dde::test_problems::{OscillatorChain, ScalarDecay, ScalarLag};
use netrobots_dde::{Integrator, Layout, Params, StepOutcome, System};

const DT: f64 = 0.01;
/// Runs restart every `T_END` seconds (reset time excluded): long runs of these decaying
/// problems would reach subnormal numbers, whose arithmetic is far slower.
const T_END: f64 = 20.0;

fn per_step<S: System>(c: &mut Criterion, name: &str, layout: Layout, mut sys: S, x0: Vec<f64>) {
    let params = Params {
        dt_secs: DT,
        record_every: 100,
        ..Params::default()
    };
    let mut integ = Integrator::new(layout, params).expect("setup");
    integ.reset(&mut sys, &x0, T_END).expect("reset");
    c.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            let mut start = Instant::now();
            for _ in 0..iters {
                if let StepOutcome::Done(_) = integ.step(&mut sys).expect("step") {
                    total += start.elapsed();
                    integ.reset(&mut sys, &x0, T_END).expect("reset");
                    start = Instant::now();
                }
            }
            black_box(integ.state());
            total + start.elapsed()
        });
    });
}

fn benches(c: &mut Criterion) {
    let lag = ScalarLag::new(1.0, 1.0).expect("problem");
    per_step(c, "scalar/delay_1s", lag.layout(), lag, vec![1.0]);
    per_step(c, "scalar/no_delay", Layout::new(), ScalarDecay, vec![1.0]);
    for (name, delay) in [
        ("chain10/delay_0.5s", Some(0.5)),
        ("chain10/no_delay", None),
    ] {
        let chain = OscillatorChain::new(10, delay).expect("problem");
        let x0 = chain.initial_state();
        per_step(c, name, chain.layout(), chain, x0);
    }
}

criterion_group! {
    name = dde;
    config = Criterion::default().measurement_time(Duration::from_secs(3)).warm_up_time(Duration::from_secs(1));
    targets = benches
}
criterion_main!(dde);
