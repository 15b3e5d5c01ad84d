//! The Chapter 3 task controller (3.3)–(3.7), (3.17) on the pose `(x, y, φ)` of a 4-link planar
//! arm (`controller.task = "pose"`, issue 17 part 3), against what the task-space argument of
//! Theorem 3.1 predicts independently of the engine: with known parameters and no coupling,
//! `V = ½ (sᵀ M s + X̃ᵀ K_J X̃)` has `V̇ = −sᵀ K_t s ≤ 0`, so `|φ̃(t)| ≤ √(2 V(0) / K_J,φ)` for all
//! `t`; `r = J s = d/dt X̃ + Λ X̃` (the orientation row of J being ones, `r_φ = Σ s`), so
//! `φ̃ → 0` once `r → 0`; and with a fixed pose the sub-task (3.17) acts in the one-dimensional
//! null space alone: at rest `N ψ = 0`, so `ψ = −g (q_0 − target)` on joint 0 brings `q_0` to its
//! target while the pose holds. Bad values are refused naming the field.

mod common;

use netrobots_experiment::{Run, Status};
use netrobots_network::{Scenario, simulate, validate_value};
use serde_json::{Value, json};

fn run(v: &Value) -> Run {
    let r = simulate(&Scenario::from_value(v).unwrap()).unwrap();
    assert_eq!(r.status, Status::Finished, "{:?}", r.warnings);
    r
}

const K_J: [f64; 3] = [6.0, 6.0, 3.0];
const LAMBDA: [f64; 3] = [4.0, 4.0, 3.0];

/// One 4-link arm tracking the pose `[1.4 + 0.3 sin t, 1.0 + 0.3 cos t, 0.6 + 0.4 sin 0.5t]`
/// (constant `offset` when `moving` is false) with known parameters and no coupling.
fn pose_arm(moving: bool, subtask: Option<Value>) -> Value {
    let mut c = json!({"kind": "task", "task": "pose", "Lambda": LAMBDA, "K_t": 5.0,
                       "K_J": K_J, "adapt": false});
    if let Some(st) = subtask {
        c["subtask"] = st;
    }
    let terms = if moving {
        json!([{"amplitude": [0.3, 0.3, 0.4], "omega": [1.0, 1.0, 0.5],
                "phase": [0.0, std::f64::consts::FRAC_PI_2, 0.0]}])
    } else {
        json!([])
    };
    json!({
        "name": "pose", "t_final": 20.0, "dt": 1e-3, "record_every": 10,
        "trajectory": {"space": "task", "offset": [1.4, 1.0, 0.6], "terms": terms},
        "robots": [{
            "q0": [0.9, -0.3, 0.6, 0.2],
            "model": {"kind": "planar", "lengths": [1.0, 0.8, 0.6, 0.4],
                      "masses": [1.2, 1.0, 0.8, 0.5], "inertias": [0.1, 0.06, 0.03, 0.01]},
            "controller": c,
        }],
    })
}

/// `φ(t) − φ_d(t)` per sample (`X`'s third column against the trajectory's).
fn orientation_error(r: &Run, moving: bool) -> Vec<f64> {
    let x = common::sig(r, "X", 0);
    r.t_secs
        .iter()
        .enumerate()
        .map(|(k, &t)| {
            let phi_d = 0.6 + if moving { 0.4 * (0.5 * t).sin() } else { 0.0 };
            x[3 * k + 2] - phi_d
        })
        .collect()
}

#[test]
fn the_orientation_error_stays_under_the_storage_bound_and_converges() {
    // every step recorded: the differences below resolve the first 0.1 s's fast transient
    let mut v = pose_arm(true, None);
    v["record_every"] = json!(1);
    let r = run(&v);
    assert_eq!(r.storage_name, "3.16");
    let v = common::storage(&r);
    // V̇ = −sᵀ K_t s ≤ 0: never rises (to the integrator's accuracy)
    assert!(
        r.metrics["storage_max_increase"] <= 1e-9 * v[0],
        "{:?}",
        r.metrics
    );
    // |φ̃| ≤ √(2 V(0) / K_J,φ) at every sample
    let e = orientation_error(&r, true);
    let bound = (2.0 * v[0] / K_J[2]).sqrt();
    let peak = e.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
    assert!(
        peak <= bound,
        "peak |φ − φ_d| {peak} above the bound {bound}"
    );
    assert!(
        e[0].abs() > 0.1,
        "the run starts off the orientation: {}",
        e[0]
    );
    // converged: measured 3.7e-13 rad at t = 20 s (the metric is the same number)
    let last = e.last().unwrap().abs();
    assert!(last < 1e-6, "final |φ − φ_d| = {last}");
    assert_eq!(r.metrics["orientation_error_final"], last);
    assert!(r.metrics["tracking_error_final"] < 1e-6);
    // r_φ = d/dt φ̃ + λ_φ φ̃ (the orientation row of (3.5)), by fourth-order differences of
    // the recorded samples, against the exchanged r's third column, past the first 0.1 s (the
    // arm's first jolt, s(0) ≠ 0 on a light last link, is faster than 1 ms samples resolve)
    let rr = common::sig(&r, "r", 0);
    let dt = r.t_secs[1] - r.t_secs[0];
    let mut worst: f64 = 0.0;
    for k in 2..e.len() - 2 {
        let de = (e[k - 2] - 8.0 * e[k - 1] + 8.0 * e[k + 1] - e[k + 2]) / (12.0 * dt);
        if r.t_secs[k] >= 0.1 {
            worst = worst.max((de + LAMBDA[2] * e[k] - rr[3 * k + 2]).abs());
        }
    }
    // measured 5.4e-7 (the differences' truncation in the first second)
    assert!(worst < 1e-5, "r_φ against d/dt φ̃ + λ φ̃: {worst}");
}

#[test]
fn the_subtask_acts_in_the_one_dimensional_null_space() {
    let target = 1.3;
    let st = json!({"kind": "joint_target", "gain": 5.0, "joints": [0], "target": [target]});
    let with = run(&pose_arm(false, Some(st)));
    let without = run(&pose_arm(false, None));
    let n = with.t_secs.len();
    let (qw, qo) = (common::sig(&with, "q", 0), common::sig(&without, "q", 0));
    for r in [&with, &without] {
        // the pose is reached either way: the sub-task does not disturb it
        assert!(r.metrics["tracking_error_final"] < 1e-6, "{:?}", r.metrics);
        assert!(
            r.metrics["orientation_error_final"] < 1e-6,
            "{:?}",
            r.metrics
        );
    }
    // at rest N ψ = 0 with N of rank 1: q_0 at its target (measured 1.1e-7 rad off)
    let q0_with = qw[4 * (n - 1)];
    assert!((q0_with - target).abs() < 1e-5, "q_0 = {q0_with}");
    // without the sub-task the arm rests elsewhere on the same self-motion manifold
    let q0_without = qo[4 * (n - 1)];
    assert!((q0_without - target).abs() > 0.1, "q_0 = {q0_without}");
}

#[test]
fn a_pose_task_refuses_what_it_cannot_control() {
    let path = |v: &Value| validate_value(v).unwrap_err().path().to_owned();
    let mut v = pose_arm(false, None);
    v["robots"][0]["model"] = json!({"kind": "omni"});
    assert_eq!(path(&v), "robots.0.controller.task");
    let mut v = pose_arm(false, None);
    v["robots"][0]["model"]["lengths"] = json!([1.0, 0.8]);
    v["robots"][0]["model"]["masses"] = json!([1.0, 0.8]);
    v["robots"][0]["model"]["inertias"] = json!([0.1, 0.05]);
    v["robots"][0]["q0"] = json!([0.5, 0.5]);
    assert_eq!(path(&v), "robots.0.controller.task");
    let mut v = pose_arm(false, None);
    v["robots"][0]["controller"]["task_scale"] = json!(100.0);
    assert_eq!(path(&v), "robots.0.controller.task_scale");
    let mut v = pose_arm(false, None);
    v["robots"][0]["controller"]["task"] = json!("attitude");
    assert_eq!(path(&v), "robots.0.controller.task");
    let mut v = pose_arm(false, None);
    v["trajectory"]["offset"] = json!([1.4, 1.0]);
    assert_eq!(path(&v), "trajectory.offset");
    let mut v = pose_arm(false, None);
    v["robots"][0]["controller"]["K_J"] = json!([6.0, 6.0]);
    assert_eq!(path(&v), "robots.0.controller.K_J");
    // a joint controller has no task
    let mut v = pose_arm(false, None);
    v["trajectory"] = json!({"space": "joint", "offset": [0.0, 0.0, 0.0, 0.0]});
    v["robots"][0]["controller"] =
        json!({"kind": "joint", "task": "pose", "Lambda": 1.0, "K_t": 1.0, "adapt": false});
    assert_eq!(path(&v), "robots.0.controller.task");
    // "position" is the default, spelt out
    let mut v = common::task_net("3.15", 1.0, 0.1, 1e-3);
    for i in 0..4 {
        v["robots"][i]["controller"]["task"] = json!("position");
    }
    let a = run(&v);
    let b = run(&common::task_net("3.15", 1.0, 0.1, 1e-3));
    assert_eq!(common::sig(&a, "q", 3), common::sig(&b, "q", 3));
    assert!(!a.metrics.contains_key("orientation_error_final"));
}
