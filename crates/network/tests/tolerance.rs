//! The `[integrator]` table (issue 15): error control instead of the fixed step, checked naming
//! its fields; absent or without `rtol` it is today's fixed step, bit for bit.

mod common;

use netrobots_experiment::{Run, Status};
use netrobots_network::{Scenario, SimError, simulate, validate_value};
use serde_json::{Value, json};

fn run(v: &Value) -> Run {
    let r = simulate(&Scenario::from_value(v).unwrap()).unwrap();
    assert_eq!(r.status, Status::Finished, "{:?}", r.warnings);
    r
}

/// A delayed three-arm network (2.20) over 4 s, recorded every 0.05 s.
fn net(dt: f64) -> Value {
    let mut v = common::joint_net(3, "2.20", true, 4.0, dt);
    common::set_delays(
        &mut v,
        &[
            ("1->2", json!({"kind": "constant", "value": 0.3})),
            ("2->1", json!({"kind": "constant", "value": 0.12})),
            ("2->3", json!({"kind": "constant", "value": 0.5})),
            ("3->2", json!({"kind": "constant", "value": 0.2})),
            ("3->1", json!({"kind": "constant", "value": 0.25})),
            ("1->3", json!({"kind": "constant", "value": 0.41})),
        ],
    );
    v["record_every"] = json!((0.05 / dt).round() as u64);
    v
}

fn q_all(r: &Run) -> Vec<f64> {
    (0..3)
        .flat_map(|i| common::sig(r, "q", i).to_vec())
        .collect()
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn an_integrator_table_without_rtol_is_the_fixed_step_bit_for_bit() {
    let base = net(1e-3);
    let mut with = base.clone();
    with["integrator"] = json!({});
    let (a, b) = (run(&base), run(&with));
    assert_eq!(a.steps, b.steps);
    assert!(
        q_all(&a)
            .iter()
            .zip(q_all(&b))
            .all(|(x, y)| x.to_bits() == y.to_bits())
    );
    assert!(a.info.get("steps_rejected").is_none());
}

#[test]
fn error_control_meets_the_tolerance_in_fewer_steps_on_the_same_grid() {
    // Reference: the fixed step at dt / 8 (RK4's error there is ~4000 times below dt's).
    let reference = run(&net(1.25e-4));
    let q_ref = q_all(&reference);
    let fixed = run(&net(1e-3));
    let err_fixed = max_diff(&q_all(&fixed), &q_ref);
    let mut last = f64::INFINITY;
    for rtol in [1e-5, 1e-7] {
        let mut v = net(1e-3);
        v["integrator"] = json!({"rtol": rtol, "atol": rtol});
        let r = run(&v);
        assert_eq!(
            r.t_secs, fixed.t_secs,
            "the recording grid is the fixed-step run's"
        );
        let err = max_diff(&q_all(&r), &q_ref);
        eprintln!(
            "rtol {rtol:e}: error {err:.2e} in {} steps ({} rejected); fixed dt = 1e-3: {err_fixed:.2e} in {}",
            r.steps, r.info["steps_rejected"], fixed.steps
        );
        assert!(err < 20.0 * rtol, "rtol {rtol:e}: error {err:e}");
        assert!(err < last);
        last = err;
        if rtol == 1e-5 {
            assert!(
                r.steps < fixed.steps,
                "{} steps vs {}",
                r.steps,
                fixed.steps
            );
        }
    }
}

fn err_path(v: &Value) -> String {
    match validate_value(v) {
        Err(e) if e.is_invalid_input() => match e.fields()[0] {
            SimError::Invalid { path, .. } => path.clone(),
            other => panic!("unexpected error kind {other}"),
        },
        Err(e) => panic!("unexpected error kind {e}"),
        Ok(_) => panic!("accepted: {}", v["integrator"]),
    }
}

#[test]
fn bad_tolerances_are_refused_naming_the_field() {
    let base = net(1e-3);
    let cases = [
        (json!({"rtol": 0.0}), "integrator.rtol"),
        (json!({"rtol": -1e-6}), "integrator.rtol"),
        (json!({"rtol": 2.0}), "integrator.rtol"),
        (json!({"rtol": 1e-20}), "integrator.rtol"),
        (json!({"rtol": "tight"}), "integrator.rtol"),
        (json!({"rtol": 1e-6, "atol": 0.0}), "integrator.atol"),
        (
            json!({"rtol": 1e-6, "max_step": -1.0}),
            "integrator.max_step",
        ),
        (
            json!({"rtol": 1e-6, "max_step": 1e-3, "min_step": 1e-2}),
            "integrator.min_step",
        ),
        (json!({"atol": 1e-6}), "integrator.atol"),
        (json!({"rtol": 1e-6, "step": 1e-3}), "integrator.step"),
    ];
    for (table, want) in cases {
        let mut v = base.clone();
        v["integrator"] = table;
        assert_eq!(err_path(&v), want);
    }
}
