//! Chapter 4's controllers (4.5), (4.7), (4.10), (4.11) on the end-effector pose `(x, y, φ)`
//! (`teleop.task = "pose"`, issue 17 part 3): a 3-link master and the Section 4.5 3-link slave,
//! both square in the pose (J⁻¹, no null space). Theorem 4.2's argument does not use the task
//! dimension: under a damping operator with λ inside its bounds the functional never rises, and
//! both arms come to rest with `e_i, ė_i → 0`, the orientations included. Bad values are refused
//! naming the field.

use netrobots_experiment::{Control, Experiment, Status};
use netrobots_teleop::doc::validate_teleop_value;
use serde_json::{Value, json};

fn doc() -> Value {
    let master = json!({"kind": "planar", "lengths": [1.0, 0.8, 0.5],
        "masses": [2.5, 1.5, 0.8], "inertias": [0.12, 0.06, 0.02], "gravity": 9.8});
    let slave = json!({"kind": "planar", "lengths": [1.08, 0.98, 0.94],
        "masses": [3.12, 1.85, 1.02], "inertias": [0.12, 0.07, 0.04], "gravity": 9.8});
    json!({
        "name": "pose", "t_final": 40.0, "dt": 2e-3, "record_every": 10,
        "robots": [
            {"model": master, "q0": [1.2, 0.8, -0.5], "base": [0.9, 0.6, 0.0], "K": 2.0},
            {"model": slave, "q0": [0.5, -0.3, 0.3], "K": 2.0},
        ],
        "teleop": {"task": "pose", "lambda": 0.8, "k_r": 8.0, "K_J": [5.0, 5.0, 2.0],
                   "delay_master_to_slave": {"kind": "constant", "value": 0.3},
                   "delay_slave_to_master": {"kind": "constant", "value": 0.4},
                   "human": {"kind": "damping", "k_d": 12.0}},
    })
}

#[test]
fn both_poses_agree_at_rest_and_the_theorem_4_2_functional_never_rises() {
    let plan = validate_teleop_value(&doc()).unwrap();
    assert!(plan.gains().theorem_4_2.as_ref().unwrap().satisfied);
    let r = plan.run(&mut Control::default()).unwrap();
    assert_eq!(r.status, Status::Finished, "{:?}", r.warnings);
    let m = &r.metrics;
    assert!(m["storage_max_over_initial"] <= 1.0 + 1e-9, "{m:?}");
    let x1 = &r.signal("X", Some(0)).unwrap().data;
    let x2 = &r.signal("X", Some(1)).unwrap().data;
    assert_eq!(r.signal("X", Some(0)).unwrap().cols, 3);
    // φ = Σ q (+ the base's φ entry, 0): master 1.5 rad, slave 0.5 rad at t = 0
    assert!((x1[2] - 1.5).abs() < 1e-12 && (x2[2] - 0.5).abs() < 1e-12);
    assert!((m["orientation_error_peak"] - 1.0).abs() < 1e-12, "{m:?}");
    // at rest together (known parameters): measured |φ_2 − φ_1| 4.7e-12 rad, |e_i| ≤ 2.5e-11
    // at t = 40 s
    assert!(m["orientation_error_final"] < 1e-9, "{m:?}");
    for k in ["e1_final", "e2_final", "ed1_final", "ed2_final"] {
        assert!(m[k] < 1e-9, "{k}: {m:?}");
    }
    // the reach is of positions: the master's tip is 2.92 m from the slave base (reach 3.0 m),
    // 3.29 m if φ counted
    assert!(
        r.warnings.iter().all(|w| !w.contains("reach")),
        "{:?}",
        r.warnings
    );
}

#[test]
fn a_pose_teleoperation_refuses_what_it_cannot_control() {
    let path = |v: &Value| validate_teleop_value(v).unwrap_err().path().to_owned();
    let mut v = doc();
    v["robots"][0]["model"] = json!({"kind": "planar", "lengths": [1.04, 0.96],
        "masses": [3.1, 2.3], "inertias": [0.16, 0.07]});
    v["robots"][0]["q0"] = json!([1.2, 0.8]);
    assert_eq!(path(&v), "teleop.task");
    let mut v = doc();
    v["robots"][1]["model"] = json!({"kind": "omni"});
    assert_eq!(path(&v), "teleop.task");
    let mut v = doc();
    v["teleop"]["K_J"] = json!([5.0, 5.0]);
    assert_eq!(path(&v), "teleop.K_J");
    let mut v = doc();
    v["robots"][0]["base"] = json!([0.9, 0.6]);
    assert_eq!(path(&v), "robots.0.base");
    let mut v = doc();
    v["robots"][1]["subtasks"] = json!([{"kind": "collision", "weight": 1.0,
        "points": [{"link": 1, "at": 0.5}], "obstacles": [{"center": [0.5, 1.0, 0.0], "R": 0.3, "r": 0.1}]}]);
    assert_eq!(path(&v), "robots.1.subtasks.0");
    let mut v = doc();
    v["teleop"]["task"] = json!("orientation");
    assert_eq!(path(&v), "teleop.task");
}
