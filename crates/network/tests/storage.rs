//! The storage function of every theorem never increases (beyond the integration error) for
//! small networks without human input (Theorems 2.1, 2.2, 2.5, 2.6, 3.1, 3.2), and the errors
//! converge.

mod common;

use netrobots_experiment::{Run, Status};
use netrobots_network::{Scenario, simulate};
use serde_json::{Value, json};

fn run(v: &Value) -> Run {
    let r = simulate(&Scenario::from_value(v).unwrap()).unwrap();
    assert_eq!(r.status, Status::Finished, "{:?}", r.warnings);
    r
}

/// Largest rise over any earlier value, relative to V(0).
fn check_non_increasing(r: &Run, name: &str, rel_tol: f64) {
    assert_eq!(r.storage_name, name);
    let v0 = common::storage(r)[0];
    let rise = r.metrics["storage_max_increase"];
    let last = *common::storage(r).last().unwrap();
    eprintln!(
        "{name}: V(0) = {v0:.6}, V(end) = {last:.6}, largest rise {rise:.3e} ({:.3e} of V(0))",
        rise / v0
    );
    assert!(v0 > 0.1);
    assert!(rise <= rel_tol * v0, "storage {name} rose by {rise:e}");
    assert!(last < 0.7 * v0, "storage {name} should decrease notably");
}

fn delays_3() -> Vec<(&'static str, Value)> {
    vec![
        ("1->2", json!({"kind": "constant", "value": 0.3})),
        ("2->1", json!({"kind": "constant", "value": 0.12})),
        ("2->3", json!({"kind": "constant", "value": 0.5})),
        ("3->2", json!({"kind": "constant", "value": 0.2})),
        ("3->1", json!({"kind": "constant", "value": 0.25})),
        ("1->3", json!({"kind": "constant", "value": 0.41})),
    ]
}

#[test]
fn theorem_2_1_storage_2_15() {
    let r = run(&common::joint_net(3, "2.14", true, 3.0, 1e-3));
    check_non_increasing(&r, "2.15", 1e-9);
}

#[test]
fn theorem_2_2_storage_2_21_with_constant_delays() {
    let mut v = common::joint_net(3, "2.20", true, 3.0, 1e-3);
    common::set_delays(&mut v, &delays_3());
    let r = run(&v);
    check_non_increasing(&r, "2.21", 1e-9);
}

/// A strongly connected, unbalanced weighted graph: 1->2 (3), 2->3 (1), 3->1 (2), 1->3 (0.5).
fn weighted(law: &str) -> Value {
    let mut v = common::joint_net(3, law, false, 3.0, 1e-3);
    v["edges"] = json!({
        "1->2": {"weight": 3.0}, "2->3": {"weight": 1.0}, "3->1": {"weight": 2.0}, "1->3": {"weight": 0.5}
    });
    v
}

#[test]
fn theorem_2_5_storage_2_34_on_an_unbalanced_graph() {
    let r = run(&weighted("2.33"));
    check_non_increasing(&r, "2.34", 1e-9);
}

#[test]
fn theorem_2_6_delayed_storage_2_34() {
    let mut v = weighted("2.36");
    common::set_delays(
        &mut v,
        &[
            ("1->2", json!({"kind": "constant", "value": 0.3})),
            ("2->3", json!({"kind": "constant", "value": 0.2})),
            ("3->1", json!({"kind": "constant", "value": 0.45})),
            (
                "1->3",
                json!({"kind": "sum", "terms": [{"kind": "constant", "value": 0.1}, {"kind": "constant", "value": 0.15}]}),
            ),
        ],
    );
    let r = run(&v);
    check_non_increasing(&r, "2.34-delayed", 1e-9);
}

#[test]
fn theorem_3_1_storage_3_16() {
    let r = run(&common::task_net("3.15", 10.0, 2.0, 2e-4));
    check_non_increasing(&r, "3.16", 1e-9);
}

#[test]
fn theorem_3_2_functional_under_time_varying_delays() {
    let mut v = common::task_net("3.22", 10.0, 2.5, 2e-4);
    for (k, mean, amp) in [
        ("1->2", 0.6, 0.5),
        ("2->3", 0.6, 0.5),
        ("3->4", 0.3, 0.2),
        ("4->1", 0.3, 0.2),
    ] {
        v["edges"][k]["delay"] =
            json!({"kind": "sinusoid", "mean": mean, "amplitude": amp, "omega": 0.5});
        v["edges"][k]["d"] = json!(0.5);
    }
    let r = run(&v);
    check_non_increasing(&r, "theorem-3.2", 1e-9);
}

#[test]
fn joint_errors_converge() {
    let r = run(&common::joint_net(3, "2.14", true, 12.0, 2e-3));
    let m = &r.metrics;
    eprintln!("{m:?}");
    assert!(m["tracking_error_final"] < 0.05 * m["tracking_error_peak"]);
    assert!(m["sync_error_final"] < 0.05 * m["sync_error_peak"]);
}

#[test]
fn negative_control_an_unbalanced_graph_can_raise_2_15() {
    // (2.16) fails on an unbalanced graph: with a strong coupling and a fast agent 1 that
    // sends to two agents, the storage rises — so the checks above can fail.
    let mut v = common::joint_net(3, "2.14", false, 2.0, 2e-4);
    v["edges"] = json!({"1->2": {}, "2->3": {}, "3->1": {}, "1->3": {}});
    v["coupling"]["allow_unbalanced"] = json!(true);
    for r in v["robots"].as_array_mut().unwrap() {
        r["controller"] =
            json!({"kind": "joint", "Lambda": 0.5, "K_t": 0.5, "K_s": 20.0, "adapt": false});
    }
    v["robots"][0]["qd0"] = json!([3.0, -3.0]);
    v["robots"][1]["q0"] = json!([0.2, 0.3]);
    v["robots"][2]["q0"] = json!([0.2, 0.3]);
    let r = run(&v);
    assert!(r.warnings.iter().any(|w| w.contains("not balanced")));
    assert!(r.metrics["storage_max_increase"] > 1e-3 * common::storage(&r)[0]);
}

#[test]
fn task_errors_converge() {
    // Theorem 3.1 / Corollary 3.1 on ch3.planar4 (redundant agents 1 and 4 with sub-tasks).
    let mut v = common::task_net("3.15", 10.0, 8.0, 1e-3);
    v["robots"][0]["controller"]["subtask"] =
        json!({"kind": "joint_target", "gain": 20.0, "joints": [0], "target": [1.0]});
    v["robots"][3]["controller"]["subtask"] = json!({"kind": "det_jjt"});
    let r = run(&v);
    let m = &r.metrics;
    eprintln!("{m:?}");
    assert_eq!(r.storage_name, "3.16");
    assert!(m["tracking_error_final"] < 1e-3 * m["tracking_error_peak"]);
    assert!(m["sync_error_final"] < 1e-3 * m["sync_error_peak"]);
    assert!(m["time_to_converge"] < 8.0);
}
