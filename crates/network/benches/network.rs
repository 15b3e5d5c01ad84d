//! ns per integration step per robot for the five-robot planar network of Section 2.5 with
//! the delays of `ch2.planar5_sync_delay` (law (2.36), L_w weights, adaptive, dt = 5e-4).
//! Physical data of the robots: crates/dynamics/tests/planar_data.rs.

use std::time::Instant;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use netrobots_dde::{Integrator, Params, StepOutcome};
use netrobots_network::{Network, Plan, validate_value};
use serde_json::{Value, json};

fn scenario() -> Value {
    let data = [
        (
            [1.2, 1.2],
            [1.1, 1.1],
            [0.01, 0.02],
            [2.647, 0.871, 0.458, 2.178, 0.726],
        ),
        (
            [0.6, 0.4],
            [1.2, 0.8],
            [0.12, 0.14],
            [0.585, 0.082, 0.146, 0.714, 0.136],
        ),
        (
            [1.0, 0.8],
            [1.2, 1.3],
            [0.10, 0.20],
            [2.003, 0.494, 0.388, 1.805, 0.494],
        ),
        (
            [1.0, 1.0],
            [1.0, 1.0],
            [0.01, 0.01],
            [1.368, 0.450, 0.234, 1.350, 0.450],
        ),
        (
            [1.3, 1.1],
            [0.9, 1.1],
            [0.02, 0.02],
            [1.596, 0.525, 0.273, 1.575, 0.525],
        ),
    ];
    let q0 = [
        [0.3, -0.2],
        [-0.4, 0.5],
        [0.8, 0.1],
        [0.1, 0.9],
        [-0.6, -0.3],
    ];
    let robots: Vec<Value> = data
        .iter()
        .zip(q0)
        .map(|((l, m, i, th), q0)| {
            json!({"q0": q0,
                   "model": {"kind": "planar", "lengths": l, "masses": m, "inertias": i},
                   "controller": {"kind": "joint", "Lambda": 2.0, "K_t": 3.0, "K_s": 1.0,
                                  "adapt": true, "Gamma_inv": 0.05, "theta0": th}})
        })
        .collect();
    let edge = |w: f64, t: f64| json!({"weight": w, "delay": {"kind": "constant", "value": t}});
    json!({
        "name": "bench.planar5_sync_delay", "t_final": 30.0, "dt": 5e-4, "record_every": 20,
        "coupling": {"law": "2.36"},
        "trajectory": {"space": "joint", "offset": [0.2, 0.3],
                       "terms": [{"amplitude": [0.3, 0.2], "omega": [1.0, 1.5], "phase": [0.0, 1.0]}]},
        "robots": robots,
        "edges": {"3->1": edge(25.0, 0.1), "4->1": edge(20.0, 0.8), "5->1": edge(15.0, 0.7),
                  "1->2": edge(45.0, 0.2), "2->3": edge(55.0, 0.6), "3->4": edge(50.0, 0.3),
                  "4->5": edge(40.0, 0.25)}
    })
}

/// Runs `t_end` seconds; returns the steps taken.
fn run(plan: &Plan, t_end: f64) -> usize {
    let (mut net, layout) = Network::build(plan).unwrap();
    let sc = plan.scenario();
    let params = Params {
        dt_secs: sc.dt,
        record_every: sc.record_every as usize,
        max_abs_state: sc.divergence_limit,
        ..Params::default()
    };
    let mut integ = Integrator::new(layout, params).unwrap();
    let x0 = net.initial_state().to_vec();
    integ.reset(&mut net, &x0, t_end).unwrap();
    while let StepOutcome::Continue = integ.step(&mut net).unwrap() {}
    integ.steps_taken()
}

fn bench(c: &mut Criterion) {
    let plan = validate_value(&scenario()).unwrap();
    // One full 30 s run, timed directly (the number the issue asks for).
    let start = Instant::now();
    let steps = run(&plan, 30.0);
    let secs = start.elapsed().as_secs_f64();
    eprintln!(
        "planar5_sync_delay, 30 s simulated: {steps} steps in {secs:.3} s wall = {:.0} ns/step/robot, {:.1} simulated s per wall s",
        secs * 1e9 / (steps as f64 * 5.0),
        30.0 / secs
    );
    let t_end = 2.0;
    let steps = run(&plan, t_end);
    let mut g = c.benchmark_group("planar5_sync_delay");
    g.throughput(Throughput::Elements((steps * 5) as u64));
    g.sample_size(10);
    g.bench_function("2s_simulated (elements = steps x robots)", |b| {
        b.iter(|| run(&plan, t_end))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
