//! The `[network]` table: the generated graphs against independent truth (the ring's edges
//! written out, strong connectivity by a breadth-first search of this file, counts, no
//! self-loops or repeats, the seed's effect), every bad field refused naming its path, and a
//! generated network running bit-identically to the same network written by hand.

use std::collections::{BTreeSet, VecDeque};

use netrobots_network::generate::{SplitMix64, random_strongly_connected};
use netrobots_network::normalize::{expanded, normalized};
use netrobots_network::{Scenario, simulate, validate, validate_value};
use serde_json::{Value, json};

fn arm() -> Value {
    json!({"kind": "planar", "lengths": [1.2, 1.2], "masses": [1.1, 1.1], "inertias": [0.01, 0.02]})
}

fn controller() -> Value {
    json!({"kind": "joint", "Lambda": 2.0, "K_t": 3.0, "K_s": 1.0, "adapt": true,
           "Gamma_inv": 0.05, "theta0": [2.647, 0.871, 0.458, 2.178, 0.726]})
}

/// A Chapter 2 document around `network` (law 2.20, delays on every edge).
fn doc(network: Value) -> Value {
    json!({
        "name": "generated", "t_final": 0.3, "dt": 1e-3, "record_every": 10,
        "coupling": {"law": "2.20", "allow_unbalanced": true},
        "trajectory": {"space": "joint", "offset": [0.0, 0.3],
                       "terms": [{"amplitude": [0.25, 0.15], "omega": [0.5, 0.8]}]},
        "network": network,
    })
}

fn ring(n: usize) -> Value {
    doc(json!({
        "topology": "ring", "n": n, "seed": 3, "q0_spread": 0.4,
        "robot": {"q0": [0.0, 0.3], "model": arm(), "controller": controller()},
        "edge": {"delay": {"kind": "constant", "value": 0.05}},
    }))
}

fn random(n: usize, degree: f64, seed: u64) -> Value {
    doc(json!({
        "topology": "random", "n": n, "degree": degree, "seed": seed, "q0_spread": 0.4,
        "robot": {"q0": [0.0, 0.3], "model": arm(), "controller": controller()},
        "edge": {"delay": {"kind": "constant", "value": 0.05}},
    }))
}

/// The plan's edges as (from, to) pairs, 0-based.
fn edges_of(v: &Value) -> Vec<(usize, usize)> {
    let plan = validate_value(v).unwrap();
    plan.edges().iter().map(|e| (e.from, e.to)).collect()
}

/// Whether every agent reaches every other: a breadth-first search from 0 along the edges and
/// one against them, written here independently of the crate's check.
fn strongly_connected(n: usize, edges: &[(usize, usize)]) -> bool {
    [false, true].iter().all(|&reverse| {
        let mut seen = vec![false; n];
        let mut queue = VecDeque::from([0]);
        seen[0] = true;
        while let Some(k) = queue.pop_front() {
            for &(a, b) in edges {
                let (a, b) = if reverse { (b, a) } else { (a, b) };
                if a == k && !seen[b] {
                    seen[b] = true;
                    queue.push_back(b);
                }
            }
        }
        seen.iter().all(|&s| s)
    })
}

#[test]
fn the_ring_has_exactly_the_edges_i_to_i_plus_1() {
    for n in [2, 3, 7, 50] {
        let got: BTreeSet<(usize, usize)> = edges_of(&ring(n)).into_iter().collect();
        let want: BTreeSet<(usize, usize)> = (0..n).map(|i| (i, (i + 1) % n)).collect();
        assert_eq!(got, want, "n = {n}");
        assert_eq!(edges_of(&ring(n)).len(), n);
    }
}

#[test]
fn random_graphs_are_strongly_connected_simple_and_of_the_mean_degree() {
    for (n, k, seed) in [
        (2, 1.0, 0),
        (5, 4.0, 1),   // complete: every ordered pair
        (6, 3.5, 2),   // dense: the pairs listed and shuffled
        (30, 2.0, 3),  // sparse: pairs drawn and repeats rejected
        (200, 4.0, 4), //
        (101, 1.7, 5), // a fractional degree: round(k n) edges
    ] {
        let e = edges_of(&random(n, k, seed));
        assert_eq!(e.len(), (k * n as f64).round() as usize, "n = {n}, k = {k}");
        assert!(e.iter().all(|&(a, b)| a != b && a < n && b < n));
        let distinct: BTreeSet<_> = e.iter().collect();
        assert_eq!(distinct.len(), e.len(), "a repeated edge");
        assert!(strongly_connected(n, &e), "n = {n}, k = {k}, seed = {seed}");
    }
}

#[test]
fn the_seed_decides_the_graph() {
    let a = edges_of(&random(40, 3.0, 11));
    assert_eq!(a, edges_of(&random(40, 3.0, 11)));
    assert_ne!(a, edges_of(&random(40, 3.0, 12)));
    // The algorithm is fixed (docs/scenario.md): these are its edges on every machine.
    // Drawn pairs (sparse), and listed-then-shuffled pairs (dense); checked against a Python
    // transcription of the algorithm.
    assert_eq!(
        random_strongly_connected(6, 9, 7),
        [
            (5, 4),
            (4, 1),
            (1, 3),
            (3, 0),
            (0, 2),
            (2, 5),
            (1, 0),
            (2, 0),
            (3, 5)
        ]
    );
    assert_eq!(
        random_strongly_connected(5, 12, 3)[5..],
        [(1, 0), (3, 0), (0, 1), (4, 2), (0, 2), (0, 4), (4, 0)]
    );
    // SplitMix64 is Vigna's splitmix64.c (its outputs from x = 0).
    let mut r = SplitMix64::new(0);
    assert_eq!(r.next_u64(), 0xE220_A839_7B1D_CDAF);
    assert_eq!(r.next_u64(), 0x6E78_9E6A_A1B9_65F4);
}

#[test]
fn initial_angles_are_spread_around_the_template() {
    let plan = validate_value(&ring(50)).unwrap();
    let q0: Vec<&[f64]> = plan.robots().iter().map(|r| r.q0.as_slice()).collect();
    for q in &q0 {
        assert!(
            (q[0] - 0.0).abs() <= 0.4 && (q[1] - 0.3).abs() <= 0.4,
            "{q:?}"
        );
    }
    let distinct: BTreeSet<String> = q0.iter().map(|q| format!("{q:?}")).collect();
    assert_eq!(distinct.len(), 50);
    // A random graph of the same seed starts alike; the spread 0 starts every robot at q0.
    let other = validate_value(&random(50, 2.0, 3)).unwrap();
    assert!(other.robots().iter().zip(&q0).all(|(r, q)| r.q0 == *q));
    let mut still = ring(5);
    still["network"]["q0_spread"] = json!(0.0);
    let plan = validate_value(&still).unwrap();
    assert!(plan.robots().iter().all(|r| r.q0 == [0.0, 0.3]));
}

#[test]
fn a_generated_ring_runs_as_the_same_ring_written_by_hand() {
    let generated = ring(4);
    let plan = validate_value(&generated).unwrap();
    let q0: Vec<Vec<f64>> = plan.robots().iter().map(|r| r.q0.clone()).collect();
    let robot = |q: &Vec<f64>| json!({"q0": q, "model": arm(), "controller": controller()});
    let edge = json!({"delay": {"kind": "constant", "value": 0.05}});
    let mut by_hand = generated.clone();
    by_hand.as_object_mut().unwrap().remove("network");
    by_hand["robots"] = q0.iter().map(robot).collect();
    by_hand["edges"] = json!({"1->2": edge, "2->3": edge, "3->4": edge, "4->1": edge});
    let a = simulate(&Scenario::from_value(&generated).unwrap()).unwrap();
    let b = simulate(&Scenario::from_value(&by_hand).unwrap()).unwrap();
    assert_eq!(a.steps, b.steps);
    assert_eq!(a.t_secs, b.t_secs);
    assert_eq!(a.signals.len(), b.signals.len());
    for (x, y) in a.signals.iter().zip(&b.signals) {
        assert_eq!((&x.name, x.robot), (&y.name, y.robot));
        assert!(
            x.data
                .iter()
                .zip(&y.data)
                .all(|(p, q)| p.to_bits() == q.to_bits()),
            "{} of robot {:?} differs",
            x.name,
            x.robot
        );
    }
    assert_eq!(a.metrics, b.metrics);
    assert!(a.metrics["sync_error_peak"] > 0.1, "the robots start apart");
}

#[test]
fn the_expansion_runs_bit_identically_and_the_normalized_table_is_a_fixed_point() {
    let v = random(7, 2.5, 9);
    let plan = validate_value(&v).unwrap();
    let ex = expanded(&plan);
    assert!(ex.network.is_none());
    assert_eq!((ex.robots.len(), ex.edges.len()), (7, 18));
    let a = simulate(plan.scenario()).unwrap();
    let b = simulate(&ex).unwrap();
    for (x, y) in a.signals.iter().zip(&b.signals) {
        assert!(
            x.data
                .iter()
                .zip(&y.data)
                .all(|(p, q)| p.to_bits() == q.to_bits())
        );
    }
    // The normalized document keeps the table, its defaults written out, and validates to the
    // same network.
    let norm = normalized(&plan);
    let net = norm.network.as_ref().expect("the table is kept");
    assert!(norm.robots.is_empty() && norm.edges.is_empty());
    assert_eq!(net.robot.qd0.as_deref(), Some(&[0.0, 0.0][..]));
    assert!(net.robot.controller.theta0.is_some());
    let again = validate(&norm).unwrap();
    assert_eq!(normalized(&again), norm);
    let pairs = |p: &netrobots_network::Plan| -> Vec<(usize, usize, Vec<f64>)> {
        p.edges()
            .iter()
            .map(|e| (e.from, e.to, p.robots()[e.to].q0.clone()))
            .collect()
    };
    assert_eq!(pairs(&again), pairs(&plan));
}

#[test]
fn ten_thousand_robots_validate() {
    let plan = validate_value(&random(10_000, 4.0, 1)).unwrap();
    assert_eq!((plan.robots().len(), plan.edges().len()), (10_000, 40_000));
}

#[test]
fn every_bad_field_is_refused_naming_its_path() {
    let set = |mut v: Value, path: &[&str], new: Value| {
        let mut node = &mut v;
        for p in &path[..path.len() - 1] {
            node = &mut node[*p];
        }
        node[path[path.len() - 1]] = new;
        v
    };
    let drop = |mut v: Value, key: &str| {
        v["network"].as_object_mut().unwrap().remove(key);
        v
    };
    let r = || random(10, 3.0, 1);
    let cases: Vec<(Value, &str)> = vec![
        (set(r(), &["network", "n"], json!(0)), "network.n"),
        (set(r(), &["network", "n"], json!(1)), "network.n"),
        (set(r(), &["network", "n"], json!(100_001)), "network.n"),
        (set(r(), &["network", "n"], json!(-3)), "network.n"),
        (set(r(), &["network", "n"], json!(2.5)), "network.n"),
        (
            set(r(), &["network", "degree"], json!(0.5)),
            "network.degree",
        ),
        (
            set(r(), &["network", "degree"], json!(10)),
            "network.degree",
        ),
        (
            set(r(), &["network", "degree"], json!("four")),
            "network.degree",
        ),
        (drop(r(), "degree"), "network.degree"),
        (
            set(ring(5), &["network", "degree"], json!(1)),
            "network.degree",
        ),
        (
            set(
                set(r(), &["network", "n"], json!(100_000)),
                &["network", "degree"],
                json!(11),
            ),
            "network.degree",
        ),
        (set(r(), &["network", "seed"], json!(-1)), "network.seed"),
        (
            set(r(), &["network", "q0_spread"], json!(-0.1)),
            "network.q0_spread",
        ),
        (
            set(
                set(r(), &["network", "robot", "q0"], json!([1.7e308, 0.0])),
                &["network", "q0_spread"],
                json!(1.7e308),
            ),
            "network.q0_spread",
        ),
        (
            set(r(), &["network", "topology"], json!("star")),
            "network.topology",
        ),
        (drop(r(), "topology"), "network.topology"),
        (drop(r(), "robot"), "network.robot"),
        (set(r(), &["network", "colour"], json!(1)), "network.colour"),
        (
            set(r(), &["network", "robot", "controller", "K_t"], json!(-3.0)),
            "network.robot.controller.K_t",
        ),
        (
            set(
                r(),
                &["network", "robot", "model", "masses"],
                json!([1.0, -1.0]),
            ),
            "network.robot.model.masses.1",
        ),
        (
            set(r(), &["network", "robot", "q0"], json!([0.0, 0.3, 1.0])),
            "network.robot.q0",
        ),
        (
            set(r(), &["network", "edge", "delay", "value"], json!(-0.3)),
            "network.edge.delay.value",
        ),
        (
            set(r(), &["network", "edge", "weight"], json!(0.0)),
            "network.edge.weight",
        ),
        (
            set(
                r(),
                &["robots"],
                json!([{"model": arm(), "controller": controller()}]),
            ),
            "robots",
        ),
        (set(r(), &["edges"], json!({"1->2": {}})), "edges"),
    ];
    for (v, path) in cases {
        let Err(err) = validate_value(&v) else {
            panic!("{path}: accepted");
        };
        assert!(err.is_invalid_input(), "{err}");
        assert_eq!(err.path(), path, "{err}");
    }
}

#[test]
fn a_history_beyond_memory_is_refused_naming_the_longest_delay() {
    // 20 000 delayed arms, 3 s delays at 1 ms: 4 × 60 001 × 3 003 ≈ 7.2e8 numbers (5.8 GB).
    let mut v = ring(20_000);
    v["t_final"] = json!(5.0);
    v["record_every"] = json!(1000);
    v["network"]["edge"]["delay"]["value"] = json!(3.0);
    let err = validate_value(&v).unwrap_err();
    assert_eq!(err.path(), "network.edge.delay", "{err}");
    v["network"]["edge"]["delay"]["value"] = json!(0.5);
    assert!(validate_value(&v).is_ok());
}

#[test]
fn weighted_laws_past_the_dense_limit_need_a_balanced_graph() {
    let weighted = |mut v: Value| {
        v["coupling"] = json!({"law": "2.36"});
        v
    };
    let plan = validate_value(&weighted(ring(2001))).unwrap();
    assert!(plan.gamma().unwrap().iter().all(|&g| g == 1.0));
    let err = validate_value(&weighted(random(2001, 2.0, 1))).unwrap_err();
    assert_eq!(err.path(), "coupling.law", "{err}");
    // Below the limit γ is computed (Lemma A.1: γᵀ L_w = 0, γ > 0).
    let plan = validate_value(&weighted(random(50, 2.0, 1))).unwrap();
    let gamma = plan.gamma().unwrap();
    let mut residual = vec![0.0; 50];
    for e in plan.edges() {
        residual[e.to] += gamma[e.to] * e.weight;
        residual[e.from] -= gamma[e.to] * e.weight;
    }
    assert!(gamma.iter().all(|&g| g > 0.0));
    assert!(residual.iter().all(|r| r.abs() < 1e-9), "{residual:?}");
}

#[test]
fn sweeps_assign_into_the_table() {
    let v = ring(4);
    let defaults = normalized(&validate_value(&v).unwrap()).to_value();
    let mut w = v.clone();
    netrobots_experiment::assign(&mut w, &defaults, "network.n", json!(6)).unwrap();
    netrobots_experiment::assign(
        &mut w,
        &defaults,
        "network.robot.controller.K_s",
        json!(2.0),
    )
    .unwrap();
    let plan = validate_value(&w).unwrap();
    assert_eq!(plan.robots().len(), 6);
    assert!(plan.robots().iter().all(|r| r.k_s == 2.0));
}
