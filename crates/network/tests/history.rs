//! The document's `history` (docs/scenario.md, "The history before t = 0"): what a receiver
//! reads of a sender's exchanged output at `t − T < 0`, and the storage function's window
//! before 0, against values computed here from the document's own numbers:
//! - `"initial_state"`: `s_j(0)` (resp. `r_j(0)`);
//! - `"zero"`: 0;
//! - `"constant_state"`: (2.4) `s_j(σ) = q̇0 − q̇_d(σ) + Λ (q0 − q_d(σ))` at `σ = t − T`, and
//!   (3.5) `r_j(σ) = Ẋ0 − Ẋ_d(σ) + Λ (X0 − X_d(σ))` with `X0`, `Ẋ0` from the arm's forward
//!   kinematics written out below.
//!
//! The reads are observed through one more reader of the sender's channel, with the same
//! delay, added to the network's own layout (a reader sees exactly what the receivers see).

mod common;

use netrobots_dde::{Delay, Delayed, Integrator, Outputs, Params, ReaderId, Status, System};
use netrobots_network::{ConstantPast, Network, validate_value};
use serde_json::{Value, json};

const T: f64 = 0.25;
const DT: f64 = 1e-3;

/// The network with an extra reader of one channel, recording `(t, value)` at every stage.
struct Probe {
    net: Network,
    r: ReaderId,
    seen: Vec<(f64, Vec<f64>)>,
    dim: usize,
}

impl System for Probe {
    fn state_dim(&self) -> usize {
        self.net.state_dim()
    }
    fn rhs(&mut self, t: f64, x: &[f64], d: &Delayed<'_>, dxdt: &mut [f64]) {
        self.net.rhs(t, x, d, dxdt);
        let mut v = vec![0.0; self.dim];
        d.read_into(self.r, &mut v);
        self.seen.push((t, v));
    }
    fn outputs(&mut self, t: f64, x: &[f64], d: &Delayed<'_>, out: &mut Outputs<'_>) {
        self.net.outputs(t, x, d, out);
    }
}

/// Runs `doc` to `t_end` with a probe on `channel`; the probe's reads and the storage at t = 0.
fn probe(doc: &Value, channel: &str, t_end: f64) -> (Vec<(f64, Vec<f64>)>, f64) {
    let plan = validate_value(doc).expect("valid");
    let (net, mut layout) = Network::build(&plan).expect("builds");
    let ch = layout.channel_by_name(channel).expect("channel");
    let dim = layout.channel_dim(ch).unwrap();
    let r = layout.add_reader(ch, Delay::constant(T).unwrap()).unwrap();
    let v_off = layout
        .channel_offset(layout.channel_by_name("V").unwrap())
        .unwrap();
    let x0 = net.initial_state().to_vec();
    let mut integ = Integrator::new(
        layout,
        Params {
            dt_secs: DT,
            ..Params::default()
        },
    )
    .unwrap();
    let mut sys = Probe {
        net,
        r,
        seen: Vec::new(),
        dim,
    };
    assert_eq!(integ.run(&mut sys, &x0, t_end).unwrap(), Status::Finished);
    let v0 = integ.recording().channel_values(0)[v_off];
    (sys.seen, v0)
}

fn with_history(mut doc: Value, history: &str) -> Value {
    doc["history"] = json!(history);
    doc
}

// ---- joint space (2.4) ----

const Q0: [[f64; 2]; 2] = [[0.3, -0.2], [-0.4, 0.5]];
const QD0: [[f64; 2]; 2] = [[0.7, -0.4], [0.2, 0.1]];
const LAMBDA: f64 = 2.0;
const K_S: f64 = 2.0;
/// q_d = offset + Σ a sin(ω t + φ), two terms per joint.
const OFFSET: [f64; 2] = [0.2, 0.3];
const TERMS: [([f64; 2], [f64; 2], [f64; 2]); 2] = [
    ([0.3, 0.2], [1.0, 1.5], [0.0, 1.0]),
    ([0.1, 0.05], [3.0, 0.0], [0.5, 0.2]),
];

fn joint_doc() -> Value {
    let mut doc = common::joint_net(2, "2.20", false, 1.0, DT);
    for k in 0..2 {
        doc["robots"][k]["q0"] = json!(Q0[k]);
        doc["robots"][k]["qd0"] = json!(QD0[k]);
    }
    doc["trajectory"]["offset"] = json!(OFFSET);
    doc["trajectory"]["terms"] = json!(
        TERMS
            .iter()
            .map(|(a, w, p)| json!({"amplitude": a, "omega": w, "phase": p}))
            .collect::<Vec<_>>()
    );
    doc["edges"] = json!({
        "1->2": {"delay": {"kind": "constant", "value": T}},
        "2->1": {"delay": {"kind": "constant", "value": T}},
    });
    doc
}

/// `(q_d(σ), q̇_d(σ))`.
fn qd(sigma: f64) -> ([f64; 2], [f64; 2]) {
    let (mut y, mut yd) = (OFFSET, [0.0; 2]);
    for (a, w, p) in TERMS {
        for c in 0..2 {
            y[c] += a[c] * (w[c] * sigma + p[c]).sin();
            yd[c] += a[c] * w[c] * (w[c] * sigma + p[c]).cos();
        }
    }
    (y, yd)
}

/// (2.4) of robot `k` on its initial state at time `σ`.
fn s_past(k: usize, sigma: f64) -> [f64; 2] {
    let (y, yd) = qd(sigma);
    [0, 1].map(|c| QD0[k][c] - yd[c] + LAMBDA * (Q0[k][c] - y[c]))
}

fn assert_reads(seen: &[(f64, Vec<f64>)], want: impl Fn(f64) -> [f64; 2]) {
    let mut checked = 0;
    for (t, v) in seen {
        if *t >= T - 1e-9 {
            continue;
        }
        let w = want(t - T);
        for c in 0..2 {
            assert!(
                (v[c] - w[c]).abs() < 1e-12,
                "t = {t}: read {:?}, want {w:?}",
                v
            );
        }
        checked += 1;
    }
    assert!(checked > 600, "only {checked} reads before T");
}

#[test]
fn joint_space_reads_before_t_equal_the_chosen_past() {
    let (seen, _) = probe(&with_history(joint_doc(), "constant_state"), "s1", 0.3);
    assert_reads(&seen, |sigma| s_past(0, sigma));
    let (seen, _) = probe(&with_history(joint_doc(), "initial_state"), "s1", 0.3);
    assert_reads(&seen, |_| s_past(0, 0.0));
    let (seen, _) = probe(&with_history(joint_doc(), "zero"), "s1", 0.3);
    assert_reads(&seen, |_| [0.0, 0.0]);
    // The default is initial_state.
    let (seen, _) = probe(&joint_doc(), "s1", 0.3);
    assert_reads(&seen, |_| s_past(0, 0.0));
}

/// ∫_a^b |f|² by composite Simpson (2000 panels: error ~1e-14 for these smooth functions).
fn simpson(a: f64, b: f64, f: impl Fn(f64) -> [f64; 2]) -> f64 {
    let n = 2000;
    let h = (b - a) / n as f64;
    let g = |x: f64| f(x).iter().map(|v| v * v).sum::<f64>();
    let mut s = g(a) + g(b);
    for i in 1..n {
        s += g(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    s * h / 3.0
}

#[test]
fn storage_window_before_zero_uses_the_same_past() {
    // (2.21): V = Σ V_i + K_s/2 Σ_edges ∫_{t−T}^t |s_j|²; at t = 0 the window is all past.
    let (_, v_init) = probe(&with_history(joint_doc(), "initial_state"), "s1", 0.01);
    let (_, v_const) = probe(&with_history(joint_doc(), "constant_state"), "s1", 0.01);
    let (_, v_zero) = probe(&with_history(joint_doc(), "zero"), "s1", 0.01);
    let held: f64 = (0..2)
        .map(|j| T * s_past(j, 0.0).iter().map(|v| v * v).sum::<f64>())
        .sum();
    let past: f64 = (0..2).map(|j| simpson(-T, 0.0, |s| s_past(j, s))).sum();
    let base = v_init - 0.5 * K_S * held;
    assert!((v_zero - base).abs() < 1e-12, "{v_zero} vs {base}");
    let want = base + 0.5 * K_S * past;
    assert!(
        (v_const - want).abs() < 1e-12 * want.abs().max(1.0),
        "{v_const} vs {want}"
    );
}

#[test]
fn closed_form_square_integral_matches_quadrature() {
    let plan = validate_value(&with_history(joint_doc(), "constant_state")).unwrap();
    let past = ConstantPast::new(&plan.robots()[1], plan.trajectory());
    for (a, b) in [(-T, 0.0), (-0.8, -0.1), (-2.0, 0.0)] {
        let got = past.sq_integral(a, b);
        let want = simpson(a, b, |s| s_past(1, s));
        assert!(
            (got - want).abs() < 1e-12 * want.max(1.0),
            "[{a}, {b}]: {got} vs {want}"
        );
        let mut v = [0.0; 2];
        past.value(a, &mut v);
        let w = s_past(1, a);
        assert!((v[0] - w[0]).abs() < 1e-14 && (v[1] - w[1]).abs() < 1e-14);
    }
}

// ---- task space (3.5), a redundant 3-link sender ----

const L3: [f64; 3] = [1.2, 0.9, 0.8];
const Q03: [f64; 3] = [0.8, 1.2, 0.4];
const QD03: [f64; 3] = [0.3, -0.5, 0.2];
const LAMBDA_T: f64 = 10.0;

fn task_doc() -> Value {
    let mut doc = common::task_net("3.15", 2.0, 1.0, DT);
    doc["robots"][0]["qd0"] = json!(QD03);
    let d = json!({"delay": {"kind": "constant", "value": T}});
    doc["edges"] = json!({"1->2": d, "2->3": d, "3->4": d, "4->1": d});
    doc
}

/// Tip of a planar arm with relative joint angles from the x axis, and `J q̇`.
fn tip_and_rate(l: &[f64], q: &[f64], qd: &[f64]) -> ([f64; 2], [f64; 2]) {
    let (mut x, mut xd) = ([0.0; 2], [0.0; 2]);
    let (mut ang, mut rate) = (0.0, 0.0);
    for k in 0..l.len() {
        ang += q[k];
        rate += qd[k];
        x[0] += l[k] * ang.cos();
        x[1] += l[k] * ang.sin();
        xd[0] -= l[k] * ang.sin() * rate;
        xd[1] += l[k] * ang.cos() * rate;
    }
    (x, xd)
}

/// (3.5) of robot 1 on its initial state at `σ`, `X_d` of `common::task_net`.
fn r_past(sigma: f64) -> [f64; 2] {
    let (x, xd) = tip_and_rate(&L3, &Q03, &QD03);
    let (a, w, p) = ([0.5, 0.3], [1.0, 1.0], [0.0, std::f64::consts::FRAC_PI_2]);
    let off = [1.2, 1.0];
    [0, 1].map(|c| {
        let y = off[c] + a[c] * (w[c] * sigma + p[c]).sin();
        let yd = a[c] * w[c] * (w[c] * sigma + p[c]).cos();
        xd[c] - yd + LAMBDA_T * (x[c] - y)
    })
}

#[test]
fn task_space_reads_before_t_equal_the_chosen_past() {
    let check = |seen: &[(f64, Vec<f64>)], want: &dyn Fn(f64) -> [f64; 2]| {
        let early: Vec<_> = seen.iter().filter(|(t, _)| *t < T - 1e-9).collect();
        assert!(early.len() > 600, "only {} reads before T", early.len());
        for (t, v) in early {
            let w = want(t - T);
            for c in 0..2 {
                assert!((v[c] - w[c]).abs() < 1e-11, "t = {t}: {v:?} vs {w:?}");
            }
        }
    };
    let (seen, _) = probe(&with_history(task_doc(), "constant_state"), "r1", 0.3);
    check(&seen, &r_past);
    let (seen, _) = probe(&with_history(task_doc(), "initial_state"), "r1", 0.3);
    check(&seen, &|_| r_past(0.0));
}

// ---- the field itself ----

#[test]
fn the_old_place_is_refused_naming_the_new_one() {
    let mut doc = joint_doc();
    doc["coupling"]["history"] = json!("zero");
    let err = validate_value(&doc).unwrap_err();
    assert_eq!(err.path(), "coupling.history");
    assert!(
        err.to_string().contains("top-level field `history`"),
        "{err}"
    );
    let err = validate_value(&with_history(joint_doc(), "held")).unwrap_err();
    assert_eq!(err.path(), "history");
}
