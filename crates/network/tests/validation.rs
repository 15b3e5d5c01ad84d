//! Broken scenarios are refused with an error naming the field path (docs/scenario.md).

mod common;

use netrobots_network::{Scenario, SimError, normalize::normalized, validate_value};
use serde_json::{Value, json};

fn err_path(v: &Value) -> (String, String) {
    // The first wrong field (independent sections report every one: see the last test).
    match validate_value(v) {
        Err(e) if e.is_invalid_input() => match e.fields()[0] {
            SimError::Invalid {
                path,
                value,
                reason,
            } => (path.clone(), format!("{value}: {reason}")),
            other => panic!("unexpected error kind {other}"),
        },
        Err(e) => panic!("unexpected error kind {e}"),
        Ok(_) => panic!("accepted: {v}"),
    }
}

fn with(mut v: Value, f: impl FnOnce(&mut Value)) -> Value {
    f(&mut v);
    v
}

#[test]
fn broken_inputs_name_their_field() {
    let base = common::joint_net(3, "2.20", true, 1.0, 1e-3);
    assert!(validate_value(&base).is_ok());
    let cases: Vec<(Value, &str)> = vec![
        (with(base.clone(), |v| v["dt"] = json!("fast")), "dt"),
        (with(base.clone(), |v| v["dt"] = json!(-1e-3)), "dt"),
        (with(base.clone(), |v| v["t_final"] = json!(0.0)), "t_final"),
        (
            with(base.clone(), |v| {
                v["robots"][0]["controller"]["K_t"] = json!([3.0, 3.0, 3.0])
            }),
            "robots.0.controller.K_t",
        ),
        (
            with(base.clone(), |v| {
                v["robots"][1]["controller"]["K_t"] = json!(-3.0)
            }),
            "robots.1.controller.K_t",
        ),
        (
            with(base.clone(), |v| {
                v["robots"][2]["controller"]["Lambda"] = json!([2.0, "x"])
            }),
            "robots.2.controller.Lambda.1",
        ),
        (
            with(base.clone(), |v| {
                v["robots"][0]["controller"]["Gamma_inv"] = json!([0.05, 0.05])
            }),
            "robots.0.controller.Gamma_inv",
        ),
        (
            with(base.clone(), |v| {
                v["robots"][0]["controller"]["K_tt"] = json!(1.0)
            }),
            "robots.0.controller.K_tt",
        ),
        (
            with(base.clone(), |v| {
                v["robots"][1]["model"]["masses"] = json!([1.0, -1.0])
            }),
            "robots.1.model.masses.1",
        ),
        (
            with(base.clone(), |v| {
                v["robots"][1]["model"]["kind"] = json!("scara")
            }),
            "robots.1.model.kind",
        ),
        (
            with(base.clone(), |v| v["robots"][0]["q0"] = json!([0.1])),
            "robots.0.q0",
        ),
        (
            with(base.clone(), |v| {
                v["edges"]["1->2"]["delay"] = json!({"kind": "constant", "value": 0.0})
            }),
            "edges.1->2.delay.value",
        ),
        (
            with(base.clone(), |v| {
                v["edges"]["1->2"]["delay"] = json!({"kind": "constant", "value": 1e-4})
            }),
            "edges.1->2.delay",
        ),
        (
            with(
                base.clone(),
                |v| {
                    v["edges"]["2->3"]["delay"] =
                        json!({"kind": "sinusoid", "mean": 0.5, "amplitude": 0.6, "omega": 1.0})
                },
            ),
            "edges.2->3.delay.amplitude",
        ),
        (
            with(
                base.clone(),
                |v| {
                    v["edges"]["2->3"]["delay"] =
                        json!({"kind": "sinusoid", "mean": 0.5, "amplitud": 0.1, "omega": 1.0})
                },
            ),
            "edges.2->3.delay.amplitud",
        ),
        (
            with(base.clone(), |v| v["edges"]["1->2"]["weight"] = json!(0.0)),
            "edges.1->2.weight",
        ),
        (
            with(base.clone(), |v| {
                v["edges"]["1->9"] = json!({});
            }),
            "edges.1->9",
        ),
        (
            with(base.clone(), |v| {
                v["edges"]["1->1"] = json!({});
            }),
            "edges.1->1",
        ),
        (
            with(base.clone(), |v| {
                v["trajectory"]["offset"] = json!([0.0, 0.0, 0.0])
            }),
            "trajectory.offset",
        ),
        (
            with(base.clone(), |v| {
                v["trajectory"]["terms"][0]["omega"] = json!([1.0])
            }),
            "trajectory.terms.0.omega",
        ),
        (
            with(base.clone(), |v| {
                v["robots"][0]["human"] = json!({"times": [0.0, 1.0], "values": [[0.0, 0.0]]})
            }),
            "robots.0.human.values",
        ),
        (
            with(
                base.clone(),
                |v| {
                    v["robots"][0]["human"] =
                        json!({"times": [1.0, 0.5], "values": [[0.0, 0.0], [1.0, 1.0]]})
                },
            ),
            "robots.0.human.times.1",
        ),
        (
            with(base.clone(), |v| v["record_every"] = json!(0)),
            "record_every",
        ),
        (
            with(base.clone(), |v| v["coupling"]["law"] = json!("2.99")),
            "coupling.law",
        ),
        (
            with(base.clone(), |v| {
                v.as_object_mut().unwrap().remove("dt");
            }),
            "dt",
        ),
        (with(base.clone(), |v| v["robots"] = json!([])), "robots"),
        (with(base.clone(), |v| v["dt"] = json!(1e-9)), "dt"),
        (
            with(base.clone(), |v| {
                v["robots"][0]["controller"]["kind"] = json!("task")
            }),
            "robots.0.controller.kind",
        ),
    ];
    for (v, want) in cases {
        let (path, msg) = err_path(&v);
        assert_eq!(path, want, "message: {msg}");
    }
}

#[test]
fn graph_checks() {
    // 1->2->3->1 plus 1->3 is strongly connected but not balanced: refused for 2.20 …
    let mut v = common::joint_net(3, "2.20", false, 1.0, 1e-3);
    v["edges"]["1->3"] = json!({});
    let (path, msg) = err_path(&v);
    assert_eq!(path, "edges");
    assert!(msg.contains("balanced"), "{msg}");
    // … runs with a warning when allowed, and is fine for the weighted law.
    v["coupling"]["allow_unbalanced"] = json!(true);
    let plan = validate_value(&v).unwrap();
    assert!(plan.warnings().iter().any(|w| w.contains("not balanced")));
    v["coupling"] = json!({"law": "2.36"});
    let plan = validate_value(&v).unwrap();
    assert!(plan.gamma().is_some());
    // A chain is not strongly connected.
    let mut v = common::joint_net(3, "2.33", false, 1.0, 1e-3);
    v["edges"].as_object_mut().unwrap().remove("3->1");
    let (path, msg) = err_path(&v);
    assert_eq!(path, "edges");
    assert!(msg.contains("strongly connected"), "{msg}");
}

#[test]
fn d_bound_3_21() {
    let mut v = common::task_net("3.22", 10.0, 1.0, 1e-3);
    for k in ["1->2", "2->3", "3->4", "4->1"] {
        v["edges"][k]["delay"] =
            json!({"kind": "sinusoid", "mean": 0.6, "amplitude": 0.5, "omega": 0.5});
        v["edges"][k]["d"] = json!(0.9);
    }
    // max rate 0.25: d² = 0.81 > 0.75
    let (path, msg) = err_path(&v);
    assert_eq!(path, "edges.1->2.d", "{msg}");
    v["coupling"]["allow_d_violation"] = json!(true);
    assert!(
        validate_value(&v)
            .unwrap()
            .warnings()
            .iter()
            .any(|w| w.contains("(3.21)"))
    );
    v["coupling"]["allow_d_violation"] = json!(false);
    for k in ["1->2", "2->3", "3->4", "4->1"] {
        v["edges"][k]["d"] = json!(0.5);
    }
    assert!(validate_value(&v).is_ok());
}

#[test]
fn normalizer_fills_defaults_and_round_trips() {
    let mut v = common::joint_net(2, "2.14", false, 1.0, 1e-3);
    v["robots"][0].as_object_mut().unwrap().remove("q0");
    v["robots"][0]["controller"]
        .as_object_mut()
        .unwrap()
        .remove("theta0");
    let plan = validate_value(&v).unwrap();
    let n = normalized(&plan).to_value();
    assert_eq!(n["robots"][0]["q0"], json!([0.0, 0.0]));
    assert_eq!(n["record_every"], json!(1));
    assert_eq!(n["edges"]["1->2"]["weight"], json!(1.0));
    assert_eq!(n["edges"]["1->2"]["delay"], json!({"kind": "none"}));
    assert_eq!(n["robots"][0]["model"]["com"], json!([0.6, 0.6]));
    let theta = n["robots"][0]["controller"]["theta0"].as_array().unwrap();
    assert!(
        (theta[3].as_f64().unwrap() - 1.980).abs() < 1e-12,
        "ERRATA 2: {theta:?}"
    );
    // The normalized form reads back to the same scenario.
    let again = Scenario::from_value(&n).unwrap();
    assert_eq!(again.to_value(), n);
}

#[test]
fn the_stiff_network_warns_about_a_long_step() {
    // Section 2.5's L_w on robots 1..5: fastest mode ≈ 1.9e3 1/s (SCENARIOS.md).
    let mut v = common::joint_net(5, "2.33", false, 0.01, 1e-3);
    let lw = [
        (1, 3, 25.0),
        (1, 4, 20.0),
        (1, 5, 15.0),
        (2, 1, 45.0),
        (3, 2, 55.0),
        (4, 3, 50.0),
        (5, 4, 40.0),
    ];
    let mut edges = serde_json::Map::new();
    for (i, j, w) in lw {
        edges.insert(format!("{j}->{i}"), json!({"weight": w}));
    }
    v["edges"] = Value::Object(edges);
    for r in v["robots"].as_array_mut().unwrap() {
        r["controller"]["K_s"] = json!(1.0);
        r["controller"]["K_t"] = json!(3.0);
    }
    let plan = validate_value(&v).unwrap();
    assert!(
        plan.warnings()
            .iter()
            .any(|w| w.contains("likely too large")),
        "{:?}",
        plan.warnings()
    );
    v["dt"] = json!(5e-4);
    let plan = validate_value(&v).unwrap();
    assert!(
        !plan
            .warnings()
            .iter()
            .any(|w| w.contains("likely too large")),
        "{:?}",
        plan.warnings()
    );
}

#[test]
fn task_controller_needs_enough_joints_and_matching_kinds() {
    let mut v = common::task_net("3.15", 10.0, 1.0, 1e-3);
    v["robots"][1]["model"] =
        json!({"kind": "planar", "lengths": [1.0], "masses": [1.0], "inertias": [0.1]});
    v["robots"][1]["q0"] = json!([0.1]);
    assert_eq!(err_path(&v).0, "robots.1.controller.kind");
    // a joint controller under a task-space law
    let mut v = common::task_net("3.15", 10.0, 1.0, 1e-3);
    v["trajectory"] = json!({"space": "joint", "offset": [0.0, 0.0, 0.0]});
    assert_eq!(err_path(&v).0, "robots.0.controller.kind");
    // K_J on a joint controller, a subtask on a joint controller
    let mut v = common::joint_net(2, "2.14", false, 1.0, 1e-3);
    v["robots"][0]["controller"]["K_J"] = json!(2.0);
    assert_eq!(err_path(&v).0, "robots.0.controller.K_J");
    let mut v = common::joint_net(2, "2.14", false, 1.0, 1e-3);
    v["robots"][1]["controller"]["subtask"] = json!({"kind": "det_jjt"});
    assert_eq!(err_path(&v).0, "robots.1.controller.subtask");
    // adapt without Gamma_inv
    let mut v = common::joint_net(2, "2.14", false, 1.0, 1e-3);
    v["robots"][1]["controller"]
        .as_object_mut()
        .unwrap()
        .remove("Gamma_inv");
    assert_eq!(err_path(&v).0, "robots.1.controller.Gamma_inv");
    // joint_target on a joint that does not exist
    let mut v = common::task_net("3.15", 10.0, 1.0, 1e-3);
    v["robots"][0]["controller"]["subtask"] =
        json!({"kind": "joint_target", "joints": [3], "target": [1.0]});
    assert_eq!(err_path(&v).0, "robots.0.controller.subtask.joints.0");
}

#[test]
fn every_wrong_field_of_independent_sections_is_reported() {
    // Two robots with a bad field each and a bad edge: one error naming all three, in
    // document order (robots, then edges), the first as its path.
    let mut v = common::joint_net(3, "2.20", true, 1.0, 1e-3);
    v["robots"][0]["q0"] = json!([0.1]);
    v["robots"][2]["controller"]["K_t"] = json!(-1.0);
    v["edges"]["1->2"]["weight"] = json!(-2.0);
    let e = validate_value(&v).unwrap_err();
    let paths: Vec<&str> = e.fields().iter().map(|f| f.path()).collect();
    assert_eq!(
        paths,
        [
            "robots.0.q0",
            "robots.2.controller.K_t",
            "edges.1->2.weight"
        ],
        "{e}"
    );
    assert_eq!(e.path(), "robots.0.q0");
    assert!(e.to_string().contains("and 2 more"), "{e}");
}
