//! User-given sub-tasks of (3.17): the data form (`kind = "quadratic"`, ψ = −gain W (q − c)) and
//! the Rust form ([`SubtaskPsi`]) must drive a redundant arm exactly as the built-in joint target
//! does when they describe the same potential — three code paths, one trajectory.

mod common;

use std::sync::Arc;

use netrobots_experiment::{Control, Experiment, Run};
use netrobots_network::validate::SubtaskPsi;
use netrobots_network::{Scenario, simulate, validate};
use serde_json::{Value, json};

/// Agent 1 of ch3.planar4 tracking a circle, with the given sub-task.
fn scenario(subtask: Value) -> Value {
    json!({
        "name": "user sub-task", "t_final": 2.0, "dt": 1e-3,
        "trajectory": {"space": "task", "offset": [1.2, 1.0],
                       "terms": [{"amplitude": [0.5, 0.3], "omega": [1.0, 1.0], "phase": [0.0, std::f64::consts::FRAC_PI_2]}]},
        "robots": [{
            "q0": [0.8, 1.2, 0.4],
            "model": {"kind": "planar", "lengths": [1.2, 0.9, 0.8], "masses": [1.1, 0.8, 0.5],
                      "inertias": [0.012, 0.135, 0.025]},
            "controller": {"kind": "task", "Lambda": 10.0, "K_t": 5.0, "K_J": 2.0, "adapt": false,
                           "subtask": subtask}
        }]
    })
}

fn run(v: &Value) -> Run {
    simulate(&Scenario::from_value(v).expect("valid scenario")).expect("runs")
}

fn max_diff(a: &Run, b: &Run) -> f64 {
    common::sig(a, "q", 0)
        .iter()
        .zip(common::sig(b, "q", 0))
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn quadratic_potential_equals_the_joint_target() {
    let target = run(&scenario(
        json!({"kind": "joint_target", "gain": 20.0, "joints": [0], "target": [1.0]}),
    ));
    // Diagonal weights, and a full (non-symmetric) matrix whose symmetric part is diag(1, 0, 0).
    let diag = run(&scenario(
        json!({"kind": "quadratic", "gain": 20.0, "weights": [1.0, 0.0, 0.0], "center": [1.0, 5.0, -3.0]}),
    ));
    let full = run(&scenario(json!({"kind": "quadratic", "gain": 20.0,
        "weights": [[1.0, 0.4, 0.0], [-0.4, 0.0, 0.0], [0.0, 0.0, 0.0]], "center": [1.0, 0.0, 0.0]})));
    assert!(
        max_diff(&target, &diag) < 1e-12,
        "{}",
        max_diff(&target, &diag)
    );
    assert!(
        max_diff(&target, &full) < 1e-12,
        "{}",
        max_diff(&target, &full)
    );
    // And the sub-task does something: without it q11 ends elsewhere.
    let none = run(&{
        let mut v = scenario(Value::Null);
        v["robots"][0]["controller"]
            .as_object_mut()
            .unwrap()
            .remove("subtask");
        v
    });
    assert!(max_diff(&target, &none) > 1e-2);
}

/// ψ = −20 (q1 − 1) e1 given in Rust, with and without its exact rate.
#[derive(Debug)]
struct PullFirstJoint {
    exact_rate: bool,
}

impl SubtaskPsi for PullFirstJoint {
    fn psi(&self, q: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        out[0] = -(q[0] - 1.0);
    }
    fn psi_dot(&self, _q: &[f64], qd: &[f64], out: &mut [f64]) -> bool {
        if self.exact_rate {
            out.fill(0.0);
            out[0] = -qd[0];
        }
        self.exact_rate
    }
}

#[test]
fn rust_subtask_equals_the_joint_target() {
    let v = scenario(json!({"kind": "joint_target", "gain": 20.0, "joints": [0], "target": [1.0]}));
    let target = run(&v);
    for exact_rate in [true, false] {
        let mut plan = validate(&Scenario::from_value(&v).unwrap()).unwrap();
        plan.set_custom_subtask(0, 20.0, Arc::new(PullFirstJoint { exact_rate }))
            .unwrap();
        let custom = plan.run(&mut Control::default()).unwrap();
        // The exact rate reproduces the built-in path; the central difference of a linear ψ is
        // exact up to rounding.
        let tol = if exact_rate { 1e-12 } else { 1e-7 };
        assert!(
            max_diff(&target, &custom) < tol,
            "exact_rate {exact_rate}: {}",
            max_diff(&target, &custom)
        );
    }
}

#[test]
fn quadratic_weights_are_checked() {
    for (weights, center, path) in [
        (
            json!([1.0, 0.0]),
            json!([1.0, 0.0, 0.0]),
            "robots.0.controller.subtask.weights",
        ),
        (
            json!([[1.0, 0.0, 0.0]]),
            json!([1.0, 0.0, 0.0]),
            "robots.0.controller.subtask.weights",
        ),
        (
            json!([1.0, 0.0, 0.0]),
            json!([1.0, 0.0]),
            "robots.0.controller.subtask.center",
        ),
    ] {
        let v = scenario(json!({"kind": "quadratic", "weights": weights, "center": center}));
        let err = netrobots_network::validate_value(&v).unwrap_err();
        assert_eq!(err.path(), path, "{err}");
    }
}
