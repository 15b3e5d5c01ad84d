//! Scenario builders shared by the tests (plain JSON, as Python would hand them over).
#![allow(dead_code)]

use serde_json::{Value, json};

/// Robot 1 and robot 4 of (2.37) (crates/dynamics/tests/planar_data.rs).
pub fn planar(k: usize) -> Value {
    let data = [
        ([1.2, 1.2], [1.1, 1.1], [0.01, 0.02]),
        ([0.6, 0.4], [1.2, 0.8], [0.12, 0.14]),
        ([1.0, 0.8], [1.2, 1.3], [0.10, 0.20]),
        ([1.0, 1.0], [1.0, 1.0], [0.01, 0.01]),
        ([1.3, 1.1], [0.9, 1.1], [0.02, 0.02]),
    ];
    let (l, m, i) = data[k];
    json!({"kind": "planar", "lengths": l, "masses": m, "inertias": i})
}

/// A joint-space network of the first `n` robots of (2.37), ring 1->2->…->1 plus reverse
/// edges when `both_ways` (balanced either way), law `law`, adaptive.
pub fn joint_net(n: usize, law: &str, both_ways: bool, t_final: f64, dt: f64) -> Value {
    let q0 = [
        [0.3, -0.2],
        [-0.4, 0.5],
        [0.8, 0.1],
        [0.1, 0.9],
        [-0.6, -0.3],
    ];
    let robots: Vec<Value> = (0..n)
        .map(|k| {
            json!({
                "q0": q0[k],
                "model": planar(k),
                "controller": {"kind": "joint", "Lambda": 2.0, "K_t": 3.0, "K_s": 2.0,
                               "adapt": true, "Gamma_inv": 0.05,
                               "theta0": theta0(k)}
            })
        })
        .collect();
    let mut edges = serde_json::Map::new();
    for k in 0..n {
        let j = (k + 1) % n;
        edges.insert(format!("{}->{}", k + 1, j + 1), json!({}));
        if both_ways && n > 2 {
            edges.insert(format!("{}->{}", j + 1, k + 1), json!({}));
        }
    }
    json!({
        "name": "test",
        "t_final": t_final,
        "dt": dt,
        "coupling": {"law": law},
        "trajectory": {"space": "joint", "offset": [0.2, 0.3],
                       "terms": [{"amplitude": [0.3, 0.2], "omega": [1.0, 1.5], "phase": [0.0, 1.0]}]},
        "robots": robots,
        "edges": edges,
    })
}

/// Θ̂(0) of Section 2.5 (first five printed estimates).
pub fn theta0(k: usize) -> [f64; 5] {
    [
        [2.647, 0.871, 0.458, 2.178, 0.726],
        [0.585, 0.082, 0.146, 0.714, 0.136],
        [2.003, 0.494, 0.388, 1.805, 0.494],
        [1.368, 0.450, 0.234, 1.350, 0.450],
        [1.596, 0.525, 0.273, 1.575, 0.525],
    ][k]
}

/// Sets every edge's delay.
pub fn set_delays(sc: &mut Value, delays: &[(&str, Value)]) {
    for (key, d) in delays {
        sc["edges"][*key]["delay"] = d.clone();
    }
}

/// The ch3.planar4 network (ring 1->2->3->4->1), task space, law `law`, K_s given.
pub fn task_net(law: &str, k_s: f64, t_final: f64, dt: f64) -> Value {
    let arms = [
        (
            vec![1.2, 0.9, 0.8],
            vec![1.1, 0.8, 0.5],
            vec![0.012, 0.135, 0.025],
            vec![0.8, 1.2, 0.4],
        ),
        (
            vec![1.5, 1.4],
            vec![1.2, 0.6],
            vec![0.24, 0.12],
            vec![0.5, 0.8],
        ),
        (
            vec![1.5, 0.6],
            vec![0.8, 0.75],
            vec![0.035, 0.08],
            vec![-0.8, 1.8],
        ),
        (
            vec![0.9, 0.8, 0.7],
            vec![1.1, 0.9, 0.8],
            vec![0.12, 0.023, 0.31],
            vec![1.7, 1.6, 0.9],
        ),
    ];
    let robots: Vec<Value> = arms
        .iter()
        .map(|(l, m, i, q0)| {
            json!({
                "q0": q0,
                "model": {"kind": "planar", "lengths": l, "masses": m, "inertias": i},
                "controller": {"kind": "task", "Lambda": 10.0, "K_t": 5.0, "K_J": 2.0,
                               "K_s": k_s, "adapt": false}
            })
        })
        .collect();
    json!({
        "name": "task",
        "t_final": t_final,
        "dt": dt,
        "coupling": {"law": law},
        "trajectory": {"space": "task", "offset": [1.2, 1.0],
                       "terms": [{"amplitude": [0.5, 0.3], "omega": [1.0, 1.0], "phase": [0.0, std::f64::consts::FRAC_PI_2]}]},
        "robots": robots,
        "edges": {"1->2": {}, "2->3": {}, "3->4": {}, "4->1": {}},
    })
}

/// The recorded signal `name` of robot `robot` (row-major, one row per sample).
pub fn sig<'a>(r: &'a netrobots_experiment::Run, name: &str, robot: usize) -> &'a [f64] {
    &r.signal(name, Some(robot))
        .unwrap_or_else(|| panic!("no {name} of robot {robot}"))
        .data
}

/// The storage function along the run.
pub fn storage(r: &netrobots_experiment::Run) -> &[f64] {
    &r.signal("storage", None)
        .expect("every run records its storage")
        .data
}
