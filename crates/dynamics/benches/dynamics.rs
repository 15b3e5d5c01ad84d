//! Cost of one evaluation of M, C, g and Y (and the inverse dynamics from them) for a 3-link
//! planar arm (the Section 4.5 slave) and the Omni. Run `python benches/dynamics_vs_numpy.py`
//! for the same numbers next to a plain numpy implementation, measured in one run.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::DMatrix;
use netrobots_dynamics::{Omni, OmniParams, PlanarArm, PlanarArmParams, Robot, Workspace};

fn bench_model(c: &mut Criterion, label: &str, robot: &dyn Robot) {
    let n = robot.dof();
    let q: Vec<f64> = (0..n).map(|i| 0.3 + 0.2 * i as f64).collect();
    let qd: Vec<f64> = (0..n).map(|i| -0.5 + 0.4 * i as f64).collect();
    let v: Vec<f64> = (0..n).map(|i| 0.1 * i as f64 - 0.2).collect();
    let a: Vec<f64> = (0..n).map(|i| 1.0 - 0.3 * i as f64).collect();
    let mut m = DMatrix::zeros(n, n);
    let mut cm = DMatrix::zeros(n, n);
    let mut g = vec![0.0; n];
    let mut y = DMatrix::zeros(n, robot.n_params());
    let mut tau = vec![0.0; n];
    let mut ws = Workspace::new(robot);
    let mut group = c.benchmark_group(label);
    group.bench_function("M", |b| {
        b.iter(|| robot.mass_matrix(black_box(&q), m.as_view_mut()))
    });
    group.bench_function("C", |b| {
        b.iter(|| robot.coriolis(black_box(&q), black_box(&qd), cm.as_view_mut()))
    });
    group.bench_function("g", |b| b.iter(|| robot.gravity(black_box(&q), &mut g)));
    group.bench_function("Y", |b| {
        b.iter(|| robot.regressor(black_box(&q), black_box(&qd), &v, &a, y.as_view_mut()))
    });
    group.bench_function("M+C+g", |b| {
        b.iter(|| {
            robot.mass_matrix(black_box(&q), m.as_view_mut());
            robot.coriolis(&q, black_box(&qd), cm.as_view_mut());
            robot.gravity(&q, &mut g);
        })
    });
    let mut qdd = vec![0.0; n];
    group.bench_function("forward_dynamics", |b| {
        b.iter(|| robot.forward_dynamics(black_box(&q), &qd, &a, &mut ws, &mut qdd))
    });
    group.bench_function("inverse_dynamics", |b| {
        b.iter(|| robot.inverse_dynamics(black_box(&q), &qd, &v, &a, &mut ws, &mut tau))
    });
    group.finish();
}

fn benches(c: &mut Criterion) {
    let arm = PlanarArm::new(PlanarArmParams {
        lengths_m: vec![1.08, 0.98, 0.94],
        masses_kg: vec![3.12, 1.85, 1.02],
        inertias_kgm2: vec![0.12, 0.07, 0.04],
        ..Default::default()
    })
    .expect("valid arm");
    bench_model(c, "planar3", &arm);
    let omni = Omni::new(OmniParams::default()).expect("valid Omni");
    bench_model(c, "omni", &omni);
}

criterion_group!(dynamics, benches);
criterion_main!(dynamics);
