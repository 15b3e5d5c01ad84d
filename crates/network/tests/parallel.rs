//! A network of at least `PARALLEL_FROM` robots evaluates its robots on all of rayon's threads;
//! the run must be the same bits as on one thread (each robot's kinematics and plant read only
//! its own state, the delayed reads stay in order). Checked on a random graph (unequal in-degrees,
//! task-space and joint-space sizes mixed would need a template per robot: one shape here) with
//! delays and adaptation, under thread pools of 1, 2 and 3 threads.

use netrobots_experiment::{Control, Experiment};
use netrobots_network::network::PARALLEL_FROM;
use netrobots_network::validate_value;
use serde_json::json;

#[test]
fn a_large_network_gives_the_same_bits_on_any_thread_count() {
    same_bits_on_any_thread_count(None);
}

/// With error control the steps themselves must not depend on the thread count either.
#[test]
fn error_control_gives_the_same_steps_on_any_thread_count() {
    same_bits_on_any_thread_count(Some(json!({"rtol": 1e-4})));
}

fn same_bits_on_any_thread_count(integrator: Option<serde_json::Value>) {
    let n = PARALLEL_FROM + 44; // not a multiple of the chunk size
    let mut doc = json!({
        "name": "parallel", "t_final": 0.06, "dt": 1e-3, "record_every": 5,
        "coupling": {"law": "2.20", "allow_unbalanced": true},
        "trajectory": {"space": "joint", "offset": [0.0, 0.3],
                       "terms": [{"amplitude": [0.25, 0.15], "omega": [0.5, 0.8]}]},
        "network": {
            "topology": "random", "n": n, "degree": 3.0, "seed": 11, "q0_spread": 0.4,
            "robot": {"q0": [0.0, 0.3],
                      "model": {"kind": "planar", "lengths": [1.2, 0.9], "masses": [1.1, 0.7],
                                "inertias": [0.01, 0.02]},
                      "controller": {"kind": "joint", "Lambda": 2.0, "K_t": 3.0, "K_s": 1.0,
                                     "adapt": true, "Gamma_inv": 0.05}},
            "edge": {"delay": {"kind": "constant", "value": 0.02}},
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
