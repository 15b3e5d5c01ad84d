//! A network of at least `PARALLEL_FROM` robots evaluates its robots on all of rayon's threads;
//! the run must be the same bits as on one thread (each robot's kinematics and plant read only
//! its own state, the delayed reads stay in order). Checked on a random graph (unequal in-degrees,
//! task-space and joint-space sizes mixed would need a template per robot: one shape here) with
//! delays and adaptation, under thread pools of 1, 2 and 3 threads. On one thread every robot's
//! three phases run in one pass through the fused stages of `network/fused.rs`; on several, with
//! every edge delayed, each robot's pass runs on the threads from outputs read beforehand, and
//! with an undelayed edge the phases run one after the other (the outputs received in order
//! after phase 1): the same bits check each path against the one-thread pass (a joint-space
//! network, delayed and not, and a task-space one with the det(JJᵀ) sub-task).

use netrobots_experiment::{Control, Experiment};
use netrobots_network::network::PARALLEL_FROM;
use netrobots_network::validate_value;
use serde_json::json;

/// A joint-space network (2.20) of two-link arms.
fn joint_space() -> serde_json::Value {
    json!({
        "coupling": {"law": "2.20", "allow_unbalanced": true},
        "trajectory": {"space": "joint", "offset": [0.0, 0.3],
                       "terms": [{"amplitude": [0.25, 0.15], "omega": [0.5, 0.8]}]},
        "robot": {"q0": [0.0, 0.3],
                  "model": {"kind": "planar", "lengths": [1.2, 0.9], "masses": [1.1, 0.7],
                            "inertias": [0.01, 0.02]},
                  "controller": {"kind": "joint", "Lambda": 2.0, "K_t": 3.0, "K_s": 1.0,
                                 "adapt": true, "Gamma_inv": 0.05}},
    })
}

/// Every edge delayed by 0.02 s.
fn delayed() -> serde_json::Value {
    json!({"kind": "constant", "value": 0.02})
}

#[test]
fn a_large_network_gives_the_same_bits_on_any_thread_count() {
    same_bits_on_any_thread_count(joint_space(), None, delayed());
}

/// Undelayed edges: a robot's coupling reads its neighbours' current outputs, so the phases
/// cannot run in one pass per robot.
#[test]
fn an_undelayed_network_gives_the_same_bits_on_any_thread_count() {
    same_bits_on_any_thread_count(joint_space(), None, json!({"kind": "none"}));
}

/// With error control the steps themselves must not depend on the thread count either.
#[test]
fn error_control_gives_the_same_steps_on_any_thread_count() {
    same_bits_on_any_thread_count(joint_space(), Some(json!({"rtol": 1e-4})), delayed());
}

/// Task space (3.15) on redundant three-link arms with the det(JJᵀ) sub-task (its exact ψ̇).
#[test]
fn a_large_task_space_network_gives_the_same_bits_on_any_thread_count() {
    let shape = json!({
        "coupling": {"law": "3.15", "allow_unbalanced": true},
        "trajectory": {"space": "task", "offset": [1.2, 1.0],
                       "terms": [{"amplitude": [0.5, 0.3], "omega": [1.0, 1.0],
                                  "phase": [0.0, std::f64::consts::FRAC_PI_2]}]},
        "robot": {"q0": [0.8, 1.2, 0.4],
                  "model": {"kind": "planar", "lengths": [1.2, 0.9, 0.8],
                            "masses": [1.1, 0.8, 0.5], "inertias": [0.012, 0.135, 0.025]},
                  "controller": {"kind": "task", "Lambda": [10.0, 10.0], "K_t": 5.0,
                                 "K_J": [2.0, 2.0], "K_s": 10.0, "adapt": true,
                                 "Gamma_inv": 0.05,
                                 "subtask": {"kind": "det_jjt", "gain": 1.0}}},
    });
    same_bits_on_any_thread_count(shape, None, delayed());
}

/// `shape`: the coupling, the trajectory and the robot template of the network; `delay`: every
/// edge's.
fn same_bits_on_any_thread_count(
    shape: serde_json::Value,
    integrator: Option<serde_json::Value>,
    delay: serde_json::Value,
) {
    let n = PARALLEL_FROM + 44; // not a multiple of the chunk size
    let mut doc = json!({
        "name": "parallel", "t_final": 0.06, "dt": 1e-3, "record_every": 5,
        "coupling": shape["coupling"],
        "trajectory": shape["trajectory"],
        "network": {
            "topology": "random", "n": n, "degree": 3.0, "seed": 11, "q0_spread": 0.4,
            "robot": shape["robot"],
            "edge": {"delay": delay},
        },
    });
    if let Some(t) = integrator {
        doc["integrator"] = t;
    }
    let plan = validate_value(&doc).unwrap();
    let run_on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| plan.run(&mut Control::default()).unwrap())
    };
    let one = run_on(1);
    assert_eq!(one.status.word(), "finished");
    assert_eq!(one.n_robots(), n);
    for threads in [2, 3] {
        let many = run_on(threads);
        assert_eq!(many.signals.len(), one.signals.len());
        for (a, b) in one.signals.iter().zip(&many.signals) {
            assert_eq!((a.name.as_str(), a.robot), (b.name.as_str(), b.robot));
            // bit for bit: the same f64 values, NaN-free
            assert!(
                a.data
                    .iter()
                    .zip(&b.data)
                    .all(|(x, y)| x.to_bits() == y.to_bits()),
                "{}[{:?}] differs on {threads} threads",
                a.name,
                a.robot
            );
        }
        assert_eq!(one.metrics, many.metrics);
        assert_eq!((one.steps, &one.info), (many.steps, &many.info));
    }
}
