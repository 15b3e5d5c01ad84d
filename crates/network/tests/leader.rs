//! Only some robots know the trajectory (`[reference]`, crates/network/src/leader.rs): the
//! reduction to the dissertation's law, the chain's predicted lag, the storage of the
//! derivation, and the checks naming their paths.

mod common;

use common::{joint_net, sig, storage};
use netrobots_experiment::Status;
use netrobots_network::{Scenario, simulate, validate_value};
use serde_json::{Value, json};

fn run(v: &Value) -> netrobots_experiment::Run {
    simulate(&Scenario::from_value(v).unwrap()).unwrap()
}

fn constant(t: f64) -> Value {
    json!({"kind": "constant", "value": t})
}

/// Three robots, ring both ways, law (2.36) with delays on every edge.
fn delayed_ring(t_final: f64) -> Value {
    let mut sc = joint_net(3, "2.36", true, t_final, 1e-3);
    let delays = [
        ("1->2", 0.2),
        ("2->3", 0.3),
        ("3->1", 0.25),
        ("2->1", 0.15),
        ("3->2", 0.35),
        ("1->3", 0.1),
    ];
    for (k, t) in delays {
        sc["edges"][k]["delay"] = constant(t);
        sc["edges"][k]["weight"] = json!(2.0);
    }
    sc
}

/// |a − b| over every entry.
fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn every_robot_informed_without_delay_is_the_dissertations_law_bit_for_bit() {
    let base = delayed_ring(4.0);
    let mut all = base.clone();
    all["reference"] = json!({"informed": [3, 1, 2]});
    let (a, b) = (run(&base), run(&all));
    for i in 0..3 {
        for name in ["q", "qd", "tau", "theta_hat", "s"] {
            assert_eq!(sig(&a, name, i), sig(&b, name, i), "{name} of robot {i}");
        }
    }
    assert_eq!(storage(&a), storage(&b));
    assert_eq!(b.metrics["tracking_error_uninformed_final"], 0.0); // an empty group
    assert_eq!(
        b.metrics["tracking_error_informed_final"],
        a.metrics["tracking_error_final"]
    );
}

/// q_d(t) of `joint_net`: [0.2 + 0.3 sin t, 0.3 + 0.2 sin(1.5 t + 1)].
fn q_d(t: f64) -> [f64; 2] {
    [0.2 + 0.3 * t.sin(), 0.3 + 0.2 * (1.5 * t + 1.0).sin()]
}

/// Two robots, edges 1->2 (0.3 s) and 2->1 (0.2 s), robot 1 informed through 0.2 s: the
/// derivation (module docs of `leader`) predicts s_i → 0 for both, so q_1 → q_d(t − 0.2) and
/// q_2 → q_1(t − 0.3) → q_d(t − 0.5): the uninformed robot lags the reference by the delays
/// along its path from it, independently of the gains.
#[test]
fn an_uninformed_robot_lags_the_reference_by_the_path_delay() {
    let mut sc = joint_net(2, "2.20", true, 40.0, 1e-3);
    sc["edges"]["1->2"]["delay"] = constant(0.3);
    sc["edges"]["2->1"]["delay"] = constant(0.2);
    sc["reference"] = json!({"informed": [1], "delay": constant(0.2)});
    // Known parameters (Θ̂ = Θ): the closed loop of s_i is exponentially stable, so the
    // predicted limit is reached to the integration error within the run.
    for k in 0..2 {
        sc["robots"][k]["controller"] =
            json!({"kind": "joint", "Lambda": 2.0, "K_t": 3.0, "K_s": 2.0, "adapt": false});
    }
    let r = run(&sc);
    assert_eq!(r.status, Status::Finished);
    let (q1, q2) = (sig(&r, "q", 0), sig(&r, "q", 1));
    let late: Vec<usize> = (0..r.t_secs.len())
        .filter(|&s| r.t_secs[s] >= 30.0)
        .collect();
    let err = |q: &[f64], lag: f64| {
        late.iter()
            .map(|&s| max_diff(&q[2 * s..2 * s + 2], &q_d(r.t_secs[s] - lag)))
            .fold(0.0, f64::max)
    };
    let (e1, e2, e2_now) = (err(q1, 0.2), err(q2, 0.5), err(q2, 0.0));
    println!("|q1 - q_d(t-0.2)| {e1:.3e}, |q2 - q_d(t-0.5)| {e2:.3e}, |q2 - q_d(t)| {e2_now:.3e}");
    // measured 2.9e-11 and 1.3e-10
    assert!(e1 < 1e-8 && e2 < 1e-8, "{e1:.3e} {e2:.3e}");
    // The lag itself: |q_d(t) − q_d(t − 0.5)| reaches 0.3·2 sin(0.25) = 0.148 rad on joint 1.
    assert!(e2_now > 0.1, "{e2_now}");
    // The storage of Theorem 2.2 (2.21), q̃ against each robot's own reference: nonincreasing
    // up to the integration error.
    let v = storage(&r);
    assert_eq!(r.storage_name, "2.21");
    assert!(
        r.metrics["storage_max_increase"] < 1e-6 * v[0],
        "{} of {}",
        r.metrics["storage_max_increase"],
        v[0]
    );
}

#[test]
fn one_informed_robot_of_a_weighted_ring_keeps_the_storage_nonincreasing() {
    let mut sc = delayed_ring(20.0);
    sc["reference"] = json!({"informed": [2], "delay": constant(0.4)});
    let r = run(&sc);
    assert_eq!(r.status, Status::Finished);
    let v = storage(&r);
    assert_eq!(r.storage_name, "2.34-delayed");
    // Theorem 2.6's functional with q̃ against each robot's own reference (the derivation of
    // `leader`): nonincreasing, measured max rise 0 with V(0) = 39.2.
    assert!(r.metrics["storage_max_increase"] <= 1e-9 * v[0]);
    assert!(v[v.len() - 1] < v[0]);
}

fn refused(v: &Value) -> (String, String) {
    let e = validate_value(v).unwrap_err();
    (e.path().to_owned(), e.to_string())
}

#[test]
fn bad_reference_tables_are_refused_naming_the_field() {
    let base = delayed_ring(1.0);
    let with = |r: Value| {
        let mut sc = base.clone();
        sc["reference"] = r;
        sc
    };
    let cases = [
        (json!({"informed": []}), "reference.informed"),
        (json!({"informed": [1, 4]}), "reference.informed.1"),
        (json!({"informed": [0]}), "reference.informed.0"),
        (json!({"informed": [2, 3, 2]}), "reference.informed.2"),
        (
            json!({"informed": [1], "delay": {"kind": "constant", "value": -0.1}}),
            "reference.delay.value",
        ),
        (
            json!({"informed": [1], "delay": {"kind": "constant", "value": 1e-4}}),
            "reference.delay",
        ),
        (
            json!({"informed": [1, 2], "delays": [constant(0.1)]}),
            "reference.delays",
        ),
        (
            json!({"informed": [1], "delays": [{"kind": "sinusoid", "mean": 0.2, "amplitude": 0.3, "omega": 1.0}]}),
            "reference.delays.0.amplitude",
        ),
        (
            json!({"informed": [1], "delay": constant(0.1), "delays": [constant(0.1)]}),
            "reference.delays",
        ),
    ];
    for (r, path) in cases {
        let (p, msg) = refused(&with(r.clone()));
        assert_eq!(p, path, "{r}: {msg}");
    }
    // Unknown fields and wrong types by serde, with their path.
    let e = Scenario::from_value(&with(json!({"informed": [1], "gain": 2.0}))).unwrap_err();
    assert!(e.to_string().contains("gain"), "{e}");
    // An uninformed robot with an undelayed incoming edge.
    let mut sc = with(json!({"informed": [1]}));
    sc["edges"]["1->3"]["delay"] = json!({"kind": "none"});
    assert_eq!(refused(&sc).0, "edges.1->3.delay");
    // No coupling: an uninformed robot cannot follow.
    let mut sc = with(json!({"informed": [1]}));
    sc["coupling"]["law"] = json!("none");
    assert_eq!(refused(&sc).0, "coupling.law");
    // Informing everyone needs no coupling.
    let mut sc = with(json!({"informed": [1, 2, 3], "delay": constant(0.1)}));
    sc["coupling"]["law"] = json!("none");
    assert!(validate_value(&sc).is_ok());
    // The constant-state past is built on q_d.
    let mut sc = with(json!({"informed": [1]}));
    sc["history"] = json!("constant_state");
    assert_eq!(refused(&sc).0, "history");
    // Task space.
    let mut sc = common::task_net("3.15", 1.0, 1.0, 1e-3);
    sc["reference"] = json!({"informed": [1]});
    assert_eq!(refused(&sc).0, "reference");
}
