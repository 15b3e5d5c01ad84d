//! Controllers against what the theory says they do, with truth computed from the dynamics
//! crate (not from the engine): exact feedback linearisation (2.5)/(2.9), the null-space
//! property of (3.17), the sub-task, and bounded errors under a human torque (Theorem 2.3).

mod common;

use nalgebra::{DMatrix, DVector};
use netrobots_dynamics::{PlanarArm, PlanarArmParams, Robot, Workspace};
use netrobots_experiment::{Run, Status};
use netrobots_network::{Scenario, simulate};
use serde_json::{Value, json};

fn run(v: &Value) -> Run {
    let r = simulate(&Scenario::from_value(v).unwrap()).unwrap();
    assert_eq!(r.status, Status::Finished, "{:?}", r.warnings);
    r
}

fn arm(l: &[f64], m: &[f64], i: &[f64]) -> PlanarArm {
    PlanarArm::new(PlanarArmParams {
        lengths_m: l.to_vec(),
        masses_kg: m.to_vec(),
        inertias_kgm2: i.to_vec(),
        ..Default::default()
    })
    .unwrap()
}

/// Known parameters, no adaptation, no coupling: M ṡ + (C + K_t) s = 0, hence
/// d/dt(½ sᵀ M s) = −sᵀ K_t s (skew-symmetry of Ṁ − 2C), and (2.9) for the whole V.
#[test]
fn exact_feedback_linearisation_decays_s_per_2_9() {
    let mut v = common::joint_net(1, "none", false, 3.0, 1e-3);
    v["robots"][0]["controller"] =
        json!({"kind": "joint", "Lambda": [2.0, 1.5], "K_t": [3.0, 4.0], "adapt": false});
    v["robots"][0]["qd0"] = json!([1.0, -0.5]);
    v["edges"] = json!({});
    let r = run(&v);
    let model = arm(&[1.2, 1.2], &[1.1, 1.1], &[0.01, 0.02]);
    let (rob_q, rob_signal) = (
        common::sig(&r, "q", 0),
        common::sig(&r, common_signal(&r), 0),
    );
    let kt = [3.0, 4.0];
    let mut mm = DMatrix::zeros(2, 2);
    let es: Vec<f64> = (0..r.t_secs.len())
        .map(|k| {
            let q = &rob_q[2 * k..2 * k + 2];
            let s = &rob_signal[2 * k..2 * k + 2];
            model.mass_matrix(q, mm.as_view_mut());
            let sv = DVector::from_column_slice(s);
            0.5 * (sv.transpose() * &mm * &sv)[0]
        })
        .collect();
    let dt = r.t_secs[1] - r.t_secs[0];
    let mut worst: f64 = 0.0;
    // Fourth-order central differences of the recorded samples.
    let d4 =
        |f: &[f64], k: usize| (f[k - 2] - 8.0 * f[k - 1] + 8.0 * f[k + 1] - f[k + 2]) / (12.0 * dt);
    for k in 2..r.t_secs.len() - 2 {
        let de = d4(&es, k);
        let s = &rob_signal[2 * k..2 * k + 2];
        let want = -(kt[0] * s[0] * s[0] + kt[1] * s[1] * s[1]);
        worst = worst.max((de - want).abs() / want.abs().max(1e-3));
    }
    eprintln!(
        "d/dt(½ sᵀMs) vs −sᵀK_t s: worst relative mismatch {worst:.2e}; E_s {:.3e} -> {:.3e}",
        es[0],
        es.last().unwrap()
    );
    assert!(worst < 1e-3);
    // and so E_s(t) ≤ E_s(0) exp(−2 min K_t t / max λ_max(M)).
    let lmax = (0..r.t_secs.len())
        .map(|k| {
            model.mass_matrix(&rob_q[2 * k..2 * k + 2], mm.as_view_mut());
            mm.clone().symmetric_eigen().eigenvalues.max()
        })
        .fold(0.0, f64::max);
    let t_end = *r.t_secs.last().unwrap();
    let bound = es[0] * (-2.0 * 3.0 * t_end / lmax).exp();
    eprintln!("E_s(end) = {:.3e} ≤ bound {bound:.3e}", es.last().unwrap());
    assert!(*es.last().unwrap() <= bound);
    // (2.9) for V of (2.8): V̇ = −(q̃̇ᵀ K q̃̇ + q̃ᵀ ΛKΛ q̃) along the run.
    let lam = [2.0, 1.5];
    let mut worst: f64 = 0.0;
    for k in 2..r.t_secs.len() - 2 {
        let dv = d4(common::storage(&r), k);
        let t = r.t_secs[k];
        let qd = [0.2 + 0.3 * t.sin(), 0.3 + 0.2 * (1.5 * t + 1.0).sin()];
        let qdd = [0.3 * t.cos(), 0.3 * (1.5 * t + 1.0).cos()];
        let mut want = 0.0;
        for i in 0..2 {
            let e = rob_q[2 * k + i] - qd[i];
            let ed = common::sig(&r, "qd", 0)[2 * k + i] - qdd[i];
            want -= ed * kt[i] * ed + e * lam[i] * kt[i] * lam[i] * e;
        }
        worst = worst.max((dv - want).abs() / want.abs().max(1e-2));
    }
    eprintln!("(2.9): worst relative mismatch {worst:.2e}");
    assert!(worst < 1e-3);
}

/// Agent 1 of ch3.planar4 alone, with exact parameters, started on the trajectory with
/// `s(0) = 0`: then `s ≡ 0` and `X ≡ X_d` whatever ψ does (J (I − J⁺J) = 0), which holds only
/// if `a = v̇` exactly (J̇⁺, Ṅ and ψ̇ right); meanwhile the sub-task moves the arm.
fn redundant_on_trajectory(subtask: Value, t_final: f64) -> (Run, PlanarArm) {
    let (l, m, i) = ([1.2, 0.9, 0.8], [1.1, 0.8, 0.5], [0.012, 0.135, 0.025]);
    let model = arm(&l, &m, &i);
    let q0 = [0.8, 1.2, 0.4];
    let mut x0 = [0.0; 2];
    model.tip(&q0, &mut x0);
    // X_d(t) = X(q0) + 0.2 [sin t, sin(t + π/2) − 1]: offset chosen so X_d(0) = X(q0).
    let (amp, w) = ([0.2, 0.2], [1.0, 1.0]);
    let offset = [x0[0], x0[1] - 0.2];
    let xd_dot0 = [amp[0] * w[0], 0.0];
    // q̇(0) = v(0) = J⁺ Ẋ_d(0) + (I − J⁺J) ψ(q0) (Λ X̃(0) = 0), by nalgebra's pseudo-inverse.
    let mut j = DMatrix::zeros(2, 3);
    model.jacobian(&q0, j.as_view_mut());
    let jp = j.clone().pseudo_inverse(1e-14).unwrap();
    let psi = match subtask["kind"].as_str().unwrap() {
        "joint_target" => DVector::from_vec(vec![-20.0 * (q0[0] - 1.0), 0.0, 0.0]),
        _ => {
            let mut ws = Workspace::new(&model);
            let mut g = vec![0.0; 3];
            model.det_jjt_gradient(&q0, &mut ws, &mut g);
            DVector::from_vec(g) * subtask["gain"].as_f64().unwrap()
        }
    };
    let nmat = DMatrix::identity(3, 3) - &jp * &j;
    let qd0 = &jp * DVector::from_column_slice(&xd_dot0) + &nmat * psi;
    let v = json!({
        "name": "redundant", "t_final": t_final, "dt": 1e-3,
        "trajectory": {"space": "task", "offset": offset,
                       "terms": [{"amplitude": amp, "omega": w, "phase": [0.0, std::f64::consts::FRAC_PI_2]}]},
        "robots": [{
            "q0": q0, "qd0": qd0.as_slice(),
            "model": {"kind": "planar", "lengths": l, "masses": m, "inertias": i},
            "controller": {"kind": "task", "Lambda": 10.0, "K_t": 5.0, "K_J": 2.0, "adapt": false,
                           "subtask": subtask}
        }]
    });
    (run(&v), model)
}

#[test]
fn null_space_term_leaves_the_task_alone_and_the_joint_target_is_reached() {
    let (r, _) = redundant_on_trajectory(
        json!({"kind": "joint_target", "gain": 20.0, "joints": [0], "target": [1.0]}),
        3.0,
    );
    let (rob_q, rob_signal) = (
        common::sig(&r, "q", 0),
        common::sig(&r, common_signal(&r), 0),
    );
    let r_max = rob_signal.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
    let e_max = r.metrics["tracking_error_peak"];
    let q11: Vec<f64> = (0..r.t_secs.len()).map(|k| rob_q[3 * k]).collect();
    eprintln!(
        "joint target: max |r| {r_max:.2e}, max |X − X_d| {e_max:.2e}, q11 {:.4} -> {:.4}",
        q11[0],
        q11.last().unwrap()
    );
    assert!(r_max < 1e-6 && e_max < 1e-6);
    // q11 moves from 0.8 toward 1 (the path is reachable near q11 = 1 here).
    assert!(
        (q11.last().unwrap() - 1.0).abs() < 0.05,
        "{}",
        q11.last().unwrap()
    );
    assert!((q11.last().unwrap() - 1.0).abs() < 0.25 * (q11[0] - 1.0).abs());
}

#[test]
fn det_jjt_subtask_keeps_the_task_and_raises_manipulability() {
    let (r, model) = redundant_on_trajectory(json!({"kind": "det_jjt", "gain": 1.0}), 3.0);
    let (rob_q, rob_signal) = (
        common::sig(&r, "q", 0),
        common::sig(&r, common_signal(&r), 0),
    );
    let r_max = rob_signal.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
    let mut ws = Workspace::new(&model);
    let w0 = model.manipulability(&rob_q[..3], &mut ws);
    let n = r.t_secs.len();
    let w1 = model.manipulability(&rob_q[3 * (n - 1)..3 * n], &mut ws);
    // and without the sub-task, for comparison
    let (r0, _) = redundant_on_trajectory(json!({"kind": "det_jjt", "gain": 0.0}), 3.0);
    let w1_free = model.manipulability(&common::sig(&r0, "q", 0)[3 * (n - 1)..3 * n], &mut ws);
    eprintln!(
        "det_jjt: max |r| {r_max:.2e}, manipulability {w0:.4} -> {w1:.4} (without sub-task {w1_free:.4})"
    );
    assert!(r_max < 1e-6, "central-difference ψ̇ must keep s ≡ 0");
    assert!(w1 > w1_free);
}

#[test]
fn human_input_keeps_errors_bounded_and_they_recover() {
    // Theorem 2.3: a bounded torque on agent 3 for t in [1, 3] s; known parameters.
    let mut v = common::joint_net(3, "2.14", true, 8.0, 1e-3);
    for r in v["robots"].as_array_mut().unwrap() {
        r["controller"] =
            json!({"kind": "joint", "Lambda": 2.0, "K_t": 3.0, "K_s": 5.0, "adapt": false});
    }
    v["robots"][2]["human"] =
        json!({"times": [0.0, 1.0, 1.1, 3.0, 3.1], "values": [[0,0],[0,0],[8,4],[8,4],[0,0]]});
    let r = run(&v);
    assert_eq!(r.storage_name, "2.24");
    let during: f64 = (0..r.t_secs.len())
        .filter(|&k| r.t_secs[k] > 1.0 && r.t_secs[k] < 3.1)
        .map(|k| common::storage(&r)[k])
        .fold(0.0, f64::max);
    let end = *common::storage(&r).last().unwrap();
    let m = &r.metrics;
    eprintln!("human: storage peak during push {during:.3}, at end {end:.3}; {m:?}");
    assert!(m["tracking_error_peak"].is_finite() && m["tracking_error_peak"] < 2.0);
    assert!(end < 0.2 * during, "errors recover after the push");
    assert!(
        m["tracking_error_final"]
            < 0.2 * m["tracking_error_peak_after_transient"].max(m["tracking_error_peak"])
    );
}

#[test]
fn human_input_with_delays_theorem_2_4_stays_bounded() {
    // Theorem 2.4: (2.20) with constant delays and a bounded push on agent 3; storage (2.30).
    let mut v = common::joint_net(3, "2.20", true, 8.0, 1e-3);
    for r in v["robots"].as_array_mut().unwrap() {
        r["controller"] =
            json!({"kind": "joint", "Lambda": 2.0, "K_t": 3.0, "K_s": 5.0, "adapt": false});
    }
    for (k, t) in [
        ("1->2", 0.3),
        ("2->1", 0.2),
        ("2->3", 0.25),
        ("3->2", 0.5),
        ("3->1", 0.15),
        ("1->3", 0.4),
    ] {
        v["edges"][k]["delay"] = json!({"kind": "constant", "value": t});
    }
    v["robots"][2]["human"] =
        json!({"times": [0.0, 1.0, 1.1, 3.0, 3.1], "values": [[0,0],[0,0],[8,4],[8,4],[0,0]]});
    let r = run(&v);
    assert_eq!(r.storage_name, "2.30");
    let during: f64 = (0..r.t_secs.len())
        .filter(|&k| r.t_secs[k] > 1.0 && r.t_secs[k] < 3.1)
        .map(|k| common::storage(&r)[k])
        .fold(0.0, f64::max);
    let end = *common::storage(&r).last().unwrap();
    eprintln!(
        "human with delays: storage peak during push {during:.3}, at end {end:.3}; {:?}",
        r.metrics
    );
    assert!(
        common::storage(&r)
            .iter()
            .all(|x| x.is_finite() && *x >= 0.0)
    );
    assert!(r.metrics["tracking_error_peak"] < 2.0);
    assert!(end < 0.2 * during);
}

/// The exchanged signal's name: `s` (joint space) or `r` (task space).
fn common_signal(r: &Run) -> &'static str {
    if r.signal("s", Some(0)).is_some() {
        "s"
    } else {
        "r"
    }
}
