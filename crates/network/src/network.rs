//! The networked robots as one [`netrobots_dde::System`]: per robot the state `(q, q̇, Θ̂, I)`,
//! one channel per exchanged output (`s_i` of (2.4) or `r_i = J_i s_i` of (3.5), ERRATA 11),
//! one reader per delayed edge, and a scalar channel `V` holding the theorem's storage
//! function along the run.
//!
//! # Controllers
//! - Joint space, Slotine–Li (2.3)–(2.6): `q̃ = q − q_d`, `v = q̇_d − Λ q̃`,
//!   `a = q̈_d − Λ (q̇ − q̇_d)`, `s = q̇ − v`; `u = Y(q, q̇, v, a) Θ̂ − K_t s + τ_s`;
//!   `Θ̂' = −Γ⁻¹ Yᵀ s` (ERRATA 6).
//! - Task space (3.3)–(3.7) with (3.17): `X = c h(q)`, `J = c ∂h/∂q` (`c` = `task_scale`),
//!   `e = Ẋ_d − Λ X̃`, `v = J⁺ e + N ψ`, `a = J⁺ ė + (d/dt J⁺) e + Ṅ ψ + N ψ̇`,
//!   `N = I − J⁺J`, `J⁺ = Jᵀ (J Jᵀ)⁻¹` (= J⁻¹ when square), `d/dt J⁺` by ERRATA 12,
//!   `Ṅ = −((d/dt J⁺) J + J⁺ J̇)`; `u = Y Θ̂ − K_t s − Jᵀ K_J X̃ + Jᵀ τ_s`, `r = J s`.
//!   For ψ = gain ∇f(q) (manipulability, det(JJᵀ)), `ψ̇ = gain H(q) q̇` is the central
//!   difference of the exact gradient along q̇, `(∇f(q + ε q̇) − ∇f(q − ε q̇)) / 2ε` with
//!   `ε ‖q̇‖_∞ = 1e-6` (error `O(1e-12)` relative); ψ uses the model's (unscaled) Jacobian.
//! - Couplings: `τ_si = Σ_{j→i} (α_ji y_j(t − T_ji) − β_ji y_i)` with
//!   `α = β = K_s` for (2.14)/(2.20)/(3.15), `α = β = K_s w_ji` for (2.33)/(2.36), and
//!   `α = K_s d_ji², β = K_s (d_ji²/2 + 1/2)` for (3.22). An edge without delay reads the
//!   sender's current output.
//! - The human torque τ_h (2.22) is added to the plant's input; the recorded `tau` is `u`.
//!
//! # The history before t = 0 (the document's `history`)
//! What a receiver reads of `y_j` at `t − T < 0`:
//! - `"initial_state"`: `y_j(0)` held ([`History::InitialState`]);
//! - `"zero"`: 0;
//! - `"constant_state"`: the state held at `(q0, q̇0, Θ̂0)` and the reference taken at the
//!   negative time, `y_j(σ) = c_j − ẏ_d(σ) − Λ y_d(σ)` with `c_j = q̇0 + Λ q0` in joint space
//!   ((2.4): `s = q̇ − q̇_d + Λ (q − q_d)`) and `c_j = Ẋ0 + Λ X0`, `X0 = c h(q0)`,
//!   `Ẋ0 = c J(q0) q̇0`, in task space ((3.5): `r = J s = Ẋ − e` because `J J⁺ = I` and
//!   `J N = 0`, so the sub-task term drops out); a [`History::Function`] of [`ConstantPast`].
//!
//! # Storage functions
//! `I_j(t) = ∫_0^t |y_j|²` is integrated as a state and read through each delayed edge's
//! reader (its own history: `I_j = 0` held), so `∫_{t−T}^t |y_j|² = I_j(t) − I_j(t − T(t))`
//! to the integrator's accuracy, plus, while `t < T`, the part of the window before 0 under
//! the same past: `∫_{t−T}^0 |y_j|²` = `(T − t) |y_j(0)|²` for `"initial_state"`, 0 for
//! `"zero"`, and [`ConstantPast::sq_integral`] (closed form) for `"constant_state"`.
//!
//! Nothing here allocates after construction: all matrices are per-robot scratch.

use std::ops::ControlFlow;
use std::sync::Arc;

use rayon::prelude::*;

use nalgebra::DMatrix;
use netrobots_dde::{
    ChannelId, ChannelKind, ClockId, Delayed, History, Layout, Outputs, PastFn, ReaderId,
    ReaderLink, System,
};
use netrobots_dynamics::linalg::{adjugate_small, det_small, jjt_of, sum};
use netrobots_dynamics::planar::PlanarPoint;
use netrobots_dynamics::robot::rate_by_differences;
use netrobots_dynamics::trig::NearAngle;
use netrobots_dynamics::{MatMut, PlanarArm, Robot, Workspace};
use netrobots_experiment::link::attach;
use netrobots_experiment::model::ArmModel;

use crate::scenario::{ControllerKind, HistorySpec, Law};
use crate::trajectory::{Sinusoids, Table};
use crate::validate::{Plan, RobotPlan, SubtaskPlan};
use netrobots_experiment::SimError;

/// Calls `$call` with `$k` the agent's joint count: a constant for one to four joints (the
/// inlined stage is compiled for that size, its loops unrolled), the run-time count otherwise.
macro_rules! by_dof {
    ($n:expr, $k:ident => $call:expr) => {{
        match $n {
            1 => {
                let $k = 1;
                $call
            }
            2 => {
                let $k = 2;
                $call
            }
            3 => {
                let $k = 3;
                $call
            }
            4 => {
                let $k = 4;
                $call
            }
            $k => $call,
        }
    }};
}

/// Calls `$call` with `$n` the agent's joint count and `$k` its output's dimension (n in joint
/// space (2.4), m in task space (3.5)), constants for the shapes that run (see [`by_dof`]).
macro_rules! by_shape {
    ($agent:expr, $n:ident, $k:ident => $call:expr) => {{
        match ($agent.kind, $agent.m) {
            (ControllerKind::Joint, _) => by_dof!($agent.n, $n => {
                let $k = $n;
                $call
            }),
            (ControllerKind::Task, 2) => by_dof!($agent.n, $n => {
                let $k = 2;
                $call
            }),
            (ControllerKind::Task, m) => by_dof!($agent.n, $n => {
                let $k = m;
                $call
            }),
        }
    }};
}

mod fused;
mod sampled;
use fused::Fused;
use sampled::{Held, add_clocks};
pub(crate) use sampled::{check_controller, python_paths};

/// Which storage function is computed, with its name in results.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StorageKind {
    /// (2.15): Σ ½ (sᵀMs + 2 q̃ᵀΛK_t q̃ + Θ̃ᵀΓΘ̃) (also the uncoupled joint network).
    S2_15,
    /// (2.21) with ERRATA 13: (2.15) + Σ K_s/2 ∫_{t−T_ji}^t |s_j|².
    S2_21,
    /// (2.24): (2.15) + Σ K_s/2 e_ijᵀ Λ e_ij, e_ij = q_j − q_i (human input, no delay).
    S2_24,
    /// (2.30): (2.21) + Σ K_s/2 e^dᵀ Λ e^d, e^d_ij = q_j(t − T_ji) − q_i + q_d − q_d(t − T_ji)
    /// (human input with delays, Theorem 2.4).
    S2_30,
    /// (2.34): Σ γ_i (sᵀMs + 2 q̃ᵀΛK_t q̃ + Θ̃ᵀΓΘ̃) (P_i = 2ΛK_i).
    S2_34,
    /// Theorem 2.6's functional: (2.34) + Σ γ_i K_s w_ji ∫_{t−T_ji}^t |s_j|².
    S2_34Delayed,
    /// (3.16): Σ ½ (sᵀMs + X̃ᵀK_J X̃ + Θ̃ᵀΓΘ̃).
    S3_16,
    /// (3.16) + Σ K_s/2 ∫_{t−T_ji}^t |r_j|² ((3.15) with delays).
    S3_16Delayed,
    /// Theorem 3.2's functional: (3.16) + Σ K_s/2 ∫_{t−T_ji(t)}^t |r_j|².
    Theorem3_2,
}

impl StorageKind {
    /// The name reported with the signal.
    pub fn name(self) -> &'static str {
        match self {
            Self::S2_15 => "2.15",
            Self::S2_21 => "2.21",
            Self::S2_24 => "2.24",
            Self::S2_30 => "2.30",
            Self::S2_34 => "2.34",
            Self::S2_34Delayed => "2.34-delayed",
            Self::S3_16 => "3.16",
            Self::S3_16Delayed => "3.16-delayed",
            Self::Theorem3_2 => "theorem-3.2",
        }
    }

    /// The storage function of a plan's law (and its delays / human input).
    pub fn for_plan(plan: &Plan) -> Self {
        let delays = plan.has_delays();
        match plan.law {
            Law::None => match plan.space {
                crate::scenario::Space::Joint => Self::S2_15,
                crate::scenario::Space::Task => Self::S3_16,
            },
            Law::L2_14 | Law::L2_20 => {
                if delays && plan.has_human() {
                    Self::S2_30
                } else if delays {
                    Self::S2_21
                } else if plan.has_human() {
                    Self::S2_24
                } else {
                    Self::S2_15
                }
            }
            Law::L2_33 | Law::L2_36 => {
                if delays {
                    Self::S2_34Delayed
                } else {
                    Self::S2_34
                }
            }
            Law::L3_15 => {
                if delays {
                    Self::S3_16Delayed
                } else {
                    Self::S3_16
                }
            }
            Law::L3_22 => Self::Theorem3_2,
        }
    }
}

/// An agent's exchanged output before `t = 0` under `history = "constant_state"`:
/// `y(σ) = c − ẏ_d(σ) − Λ y_d(σ)` for `σ < 0` (module docs: (2.4) and (3.5) on the constant
/// initial state, the reference `y_d = offset + Σ_k a_k ∘ sin(ω_k σ + φ_k)` at `σ`).
#[derive(Debug, Clone, PartialEq)]
pub struct ConstantPast {
    /// `q̇0 + Λ q0` (joint space) or `Ẋ0 + Λ X0` (task space).
    c: Vec<f64>,
    /// Λ (diagonal).
    lambda: Vec<f64>,
    /// The shared desired trajectory.
    traj: Sinusoids,
}

impl ConstantPast {
    /// The past of robot `r`'s output (its `q0`, `q̇0`, Λ, and for task space its tip, Jacobian
    /// and `task_scale`) under the trajectory `traj`.
    pub fn new(r: &RobotPlan, traj: &Sinusoids) -> Self {
        let c = match r.kind {
            ControllerKind::Joint => (0..r.n).map(|i| r.qd0[i] + r.lambda[i] * r.q0[i]).collect(),
            ControllerKind::Task => {
                let mut x = vec![0.0; r.m];
                let mut j = DMatrix::zeros(r.m, r.n);
                r.model.tip(&r.q0, &mut x);
                r.model.jacobian(&r.q0, j.as_view_mut());
                (0..r.m)
                    .map(|k| {
                        let xdot: f64 = (0..r.n).map(|i| j[(k, i)] * r.qd0[i]).sum();
                        r.task_scale * (xdot + r.lambda[k] * x[k])
                    })
                    .collect()
            }
        };
        Self {
            c,
            lambda: r.lambda.clone(),
            traj: traj.clone(),
        }
    }

    /// `y(σ)` into `out` (no allocation: it runs inside a step).
    pub fn value(&self, sigma: f64, out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate() {
            let l = self.lambda[i];
            let mut v = self.c[i] - l * self.traj.offset[i];
            for (a, w, p) in &self.traj.terms {
                let (sn, cs) = (w[i] * sigma + p[i]).sin_cos();
                v -= a[i] * (w[i] * cs + l * sn);
            }
            *o = v;
        }
    }

    /// `∫_a^b |y(σ)|² dσ` in closed form: per component `y = b − Σ_k B_k sin(ω_k σ + ρ_k)` with
    /// `b = c − λ offset`, `B_k = a_k √(ω_k² + λ²)`, `ρ_k = φ_k + atan2(ω_k, λ)`, and
    /// `∫ sin·sin = ½ ∫ (cos(Δ) − cos(Σ))`; each `∫_a^b cos(wσ + p)` is
    /// `L cos(w m + p) sinc(w L / 2)` (`L = b − a`, `m` the midpoint), exact for `w = 0` too.
    pub fn sq_integral(&self, a: f64, b: f64) -> f64 {
        let (len, mid) = (b - a, 0.5 * (a + b));
        let int_cos = |w: f64, p: f64| {
            let x = 0.5 * w * len;
            let sinc = if x == 0.0 { 1.0 } else { x.sin() / x };
            len * (w * mid + p).cos() * sinc
        };
        let int_sin = |w: f64, p: f64| int_cos(w, p - std::f64::consts::FRAC_PI_2);
        let mut total = 0.0;
        for i in 0..self.c.len() {
            let l = self.lambda[i];
            let b0 = self.c[i] - l * self.traj.offset[i];
            let term = |(a, w, p): &(Vec<f64>, Vec<f64>, Vec<f64>)| {
                (a[i] * w[i].hypot(l), w[i], p[i] + w[i].atan2(l))
            };
            total += b0 * b0 * len;
            for tk in &self.traj.terms {
                let (bk, wk, rk) = term(tk);
                total -= 2.0 * b0 * bk * int_sin(wk, rk);
                for tl in &self.traj.terms {
                    let (bl, wl, rl) = term(tl);
                    total +=
                        0.5 * bk * bl * (int_cos(wk - wl, rk - rl) - int_cos(wk + wl, rk + rl));
                }
            }
        }
        total
    }
}

/// One incoming edge of an agent.
#[derive(Debug, Clone)]
struct Input {
    from: usize,
    /// α_ji: gain on the received signal.
    alpha: f64,
    /// β_ji: gain on the agent's own signal.
    beta: f64,
    sig_reader: Option<ReaderId>,
    int_reader: Option<ReaderId>,
    /// Reader of the sender's `q` (only for (2.30)).
    q_reader: Option<ReaderId>,
    /// Weight of `∫_{t−T}^t |y_j|²` in the storage function.
    int_coef: f64,
    /// Weight of `e_ijᵀ Λ e_ij` in (2.24).
    e_coef: f64,
    /// The sender's output dimension.
    len: usize,
}

/// Where a robot on rayon's threads finds an input's received output ([`Network::receive`]).
#[derive(Debug, Clone, Copy)]
enum Source {
    /// A delayed edge's reader.
    Delayed(ReaderId),
    /// An undelayed edge: the sender's current output at this offset of the outputs.
    Current(usize),
}

/// A joint-space planar arm's evaluation point for [`PlanarArm`]'s kernels compiled for its
/// joint count ([`PlanarArm::point_of`]); `None` for every other agent, which prepares its
/// [`Workspace`] instead.
#[derive(Debug, Clone, Copy)]
enum Point {
    None,
    J1(PlanarPoint<1>),
    J2(PlanarPoint<2>),
    J3(PlanarPoint<3>),
    J4(PlanarPoint<4>),
}

/// Calls `$call` with `$pt` the agent's [`Point`] and `$N` its joint count as a constant, or
/// `$other` when it has none.
macro_rules! by_point {
    ($point:expr, $pt:ident, $N:ident => $call:expr, None => $other:expr) => {
        match $point {
            Point::J1($pt) => {
                const $N: usize = 1;
                $call
            }
            Point::J2($pt) => {
                const $N: usize = 2;
                $call
            }
            Point::J3($pt) => {
                const $N: usize = 3;
                $call
            }
            Point::J4($pt) => {
                const $N: usize = 4;
                $call
            }
            Point::None => $other,
        }
    };
}

/// The first `N` entries of `v` as an array reference (`v` has at least `N`).
#[inline(always)]
fn first<const N: usize>(v: &[f64]) -> &[f64; N] {
    v[..N].try_into().expect("at least N entries")
}

/// The reference velocity and acceleration of (3.4) with the null-space term of (3.17), as
/// vectors (no `n × m` or `n × n` matrix formed). With `A = (J Jᵀ)⁻¹`, `J⁺ = Jᵀ A`,
/// `N = I − J⁺ J`, `Ṅ = −((d/dt J⁺) J + J⁺ J̇)`, `d/dt J⁺ = J̇ᵀ A − J⁺ B A`,
/// `B = J̇ Jᵀ + J J̇ᵀ` (ERRATA 12) and `w = A (e − J ψ)`:
///
/// ```text
/// v = J⁺ e + N ψ                         = Jᵀ w + ψ
/// a = J⁺ ė + (d/dt J⁺) e + Ṅ ψ + N ψ̇    = Jᵀ A (ė − J̇ ψ − J ψ̇ − B w) + J̇ᵀ w + ψ̇,
///                                          B w = J̇ (Jᵀ w) + J (J̇ᵀ w).
/// ```
///
/// `j`, `jd`: `m × n`, column `k` from `k m`; `jd` (and `a`'s terms) only when the
/// acceleration is wanted; `psi`: `(ψ, ψ̇)` of a sub-task.
#[inline(always)]
fn reference_rates(
    (n, m): (usize, usize),
    (j, jd): (&[f64], Option<&[f64]>),
    a_inv: &[[f64; 3]; 3],
    (e, ed): (&[f64], &[f64]),
    psi: Option<(&[f64], &[f64])>,
    (v, a): (&mut [f64], &mut [f64]),
) {
    let (j, e, ed) = (&j[..m * n], &e[..m], &ed[..m]);
    let col = |mat: &[f64], r: usize, z: &[f64; 3]| sum(m, |k| mat[k + r * m] * z[k]);
    // e − J ψ, and ė − J̇ ψ − J ψ̇ less B w (below).
    let (mut ep, mut z) = ([0.0; 3], [0.0; 3]);
    ep[..m].copy_from_slice(e);
    z[..m].copy_from_slice(ed);
    if let Some((psi, psid)) = psi {
        for k in 0..m {
            ep[k] -= sum(n, |r| j[k + r * m] * psi[r]);
            if let Some(jd) = jd {
                z[k] -= sum(n, |r| jd[k + r * m] * psi[r] + j[k + r * m] * psid[r]);
            }
        }
    }
    let mut w = [0.0; 3];
    for k in 0..m {
        w[k] = sum(m, |c| a_inv[k][c] * ep[c]);
    }
    for r in 0..n {
        let v0 = col(j, r, &w);
        v[r] = v0;
        if let Some(jd) = jd {
            // a ← J̇ᵀ w, z ← z − B w.
            let g = col(jd, r, &w);
            a[r] = g;
            for k in 0..m {
                z[k] -= jd[k + r * m] * v0 + j[k + r * m] * g;
            }
        }
    }
    if let Some((psi, psid)) = psi {
        for r in 0..n {
            v[r] += psi[r];
            if jd.is_some() {
                a[r] += psid[r];
            }
        }
    }
    if jd.is_some() {
        let mut y = [0.0; 3];
        for k in 0..m {
            y[k] = sum(m, |c| a_inv[k][c] * z[c]);
        }
        for r in 0..n {
            a[r] += col(j, r, &y);
        }
    }
}

/// One robot with its controller and scratch space.
#[derive(Debug)]
pub(crate) struct Agent {
    pub(crate) model: Arc<dyn Robot>,
    /// The arm by its type for the joint-space stage (planar, one to four joints).
    planar: Option<Arc<PlanarArm>>,
    /// Its point at the last right-hand side (see [`Point`]).
    point: Point,
    /// Its absolute angles' bases for [`PlanarArm::point_near`].
    near: [NearAngle; 4],
    pub(crate) kind: ControllerKind,
    pub(crate) n: usize,
    pub(crate) m: usize,
    pub(crate) p: usize,
    /// Signal dimension k.
    pub(crate) k: usize,
    lambda: Vec<f64>,
    k_t: Vec<f64>,
    k_j: Vec<f64>,
    gamma_inv: Vec<f64>,
    theta_true: Vec<f64>,
    theta_fixed: Vec<f64>,
    scale: f64,
    subtask: Option<SubtaskPlan>,
    human: Option<Table>,
    /// Offset of q in x; q̇ at off + n; Θ̂ at off_th; I at off_int.
    pub(crate) off: usize,
    pub(crate) off_th: Option<usize>,
    pub(crate) off_int: Option<usize>,
    /// The end of its block of the state ([`Agent::block`]).
    end: usize,
    sig_ch: Option<ChannelId>,
    int_ch: Option<ChannelId>,
    /// Channel of `q` (only for (2.30)).
    q_ch: Option<ChannelId>,
    /// Scratch for a delayed `q_j` read.
    q_lag: Vec<f64>,
    inputs: Vec<Input>,
    /// Storage weight of this agent's V_i (1, or 2 γ_i for (2.34)).
    v_coef: f64,
    /// |y_i(0)|² for the initial-state history correction.
    y0_sq: f64,
    /// The output's past under `history = "constant_state"` (also its storage correction).
    past: Option<Arc<ConstantPast>>,
    // scratch
    ws: Workspace,
    mm: Vec<f64>,
    y: Vec<f64>,
    j: Vec<f64>,
    jd: Vec<f64>,
    xt: Vec<f64>,
    xtil: Vec<f64>,
    e: Vec<f64>,
    ed: Vec<f64>,
    xdot: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    pub(crate) s: Vec<f64>,
    /// The exchanged output, when the robots' kinematics run in parallel.
    out: Vec<f64>,
    psi: Vec<f64>,
    psid: Vec<f64>,
    tau_s: Vec<f64>,
    recv: Vec<f64>,
    pub(crate) u: Vec<f64>,
    tau_tot: Vec<f64>,
    qdd: Vec<f64>,
    /// Worst conditioning of J Jᵀ seen (see `task_kinematics`) and when.
    pub(crate) min_cond: (f64, f64),
    /// Its own reference in place of `q_d` (a `[reference]` table, [`crate::leader`]).
    pub(crate) lead: Option<Box<crate::leader::Lead>>,
    /// A sampled controller's hold (`sample_period`, [`sampled`]); `None`: the continuous law.
    held: Option<Box<Held>>,
    /// Its fused stage ([`fused`]), or `Fused::None`: the general path.
    fused: Fused,
}

impl Agent {
    /// Phase 1: tracking signals `v`, `a` (when `acc`), `s` and the exchanged output into `sig`.
    fn kinematics(&mut self, t: f64, x: &[f64], traj: &TrajBuf, need: Need, sig: &mut [f64]) {
        let need = match need {
            Need::Tick => Need::Rhs,
            Need::Rhs if self.held.is_some() && self.kind == ControllerKind::Task => Need::Full,
            need => need,
        };
        let q = &x[self.off..self.off + self.n];
        let qd = &x[self.off + self.n..self.off + 2 * self.n];
        let acc = need == Need::Rhs;
        match (self.kind, self.m) {
            (ControllerKind::Task, m) if need == Need::Output => {
                by_dof!(self.n, n => self.task_output(n, m, q, qd, traj, sig))
            }
            (ControllerKind::Joint, _) => {
                by_dof!(self.n, n => self.joint_kinematics(n, q, qd, traj, acc, sig))
            }
            (ControllerKind::Task, 2) => {
                by_dof!(self.n, n => self.task_kinematics(n, 2, t, q, qd, traj, acc, sig))
            }
            (ControllerKind::Task, m) => {
                by_dof!(self.n, n => self.task_kinematics(n, m, t, q, qd, traj, acc, sig))
            }
        }
    }

    /// (2.4) for `n` joints (a constant where [`by_dof`] makes it one).
    #[inline(always)]
    fn joint_kinematics(
        &mut self,
        n: usize,
        q: &[f64],
        qd: &[f64],
        traj: &TrajBuf,
        acc: bool,
        sig: &mut [f64],
    ) {
        // Once per robot per evaluation point, for the regressor and the dynamics (the output
        // alone needs none of it).
        if acc {
            match &self.planar {
                Some(arm) => {
                    // The angles turned from their last direct evaluation (trig::NearAngle).
                    let near = &mut self.near;
                    self.point = match n {
                        1 => Point::J1(arm.point_near_together::<1>(q, qd, near)),
                        2 => Point::J2(arm.point_near_together::<2>(q, qd, near)),
                        3 => Point::J3(arm.point_near_together::<3>(q, qd, near)),
                        _ => Point::J4(arm.point_near_together::<4>(q, qd, near)),
                    }
                }
                None => self.model.prepare(q, qd, &mut self.ws),
            }
        }
        let (y, yd, ydd) = match &self.lead {
            Some(l) => (&l.y[..n], &l.yd[..n], &l.ydd[..n]),
            None => (&traj.y[..n], &traj.yd[..n], &traj.ydd[..n]),
        };
        let (v, a, s) = (&mut self.v[..n], &mut self.a[..n], &mut self.s[..n]);
        let (lambda, sig) = (&self.lambda[..n], &mut sig[..n]);
        for i in 0..n {
            let qt = q[i] - y[i];
            v[i] = yd[i] - lambda[i] * qt;
            a[i] = ydd[i] - lambda[i] * (qd[i] - yd[i]);
            s[i] = qd[i] - v[i];
            sig[i] = s[i];
        }
    }

    /// The exchanged output alone, `r = J s = Ẋ − e` (J J⁺ = I and J N = 0 in (3.5)): the
    /// tip and its Jacobian, without J⁺, the sub-task or N.
    #[inline(always)]
    fn task_output(
        &mut self,
        n: usize,
        m: usize,
        q: &[f64],
        qd: &[f64],
        traj: &TrajBuf,
        sig: &mut [f64],
    ) {
        let c = self.scale;
        let (xt, j) = (&mut self.xt[..m], &mut self.j[..m * n]);
        match &self.planar {
            // A planar arm (m = 2) through its kernels for its joint count.
            Some(arm) => {
                /// The tip and `J` (column-major, m = 2) of an `N`-joint planar arm.
                #[inline(always)]
                fn tip_and_jacobian<const N: usize>(
                    arm: &PlanarArm,
                    (q, qd): (&[f64], &[f64]),
                    near: &mut [NearAngle; 4],
                    xt: &mut [f64],
                    j: &mut [f64],
                ) {
                    let pt = arm.point_near_together::<N>(q, qd, near);
                    xt.copy_from_slice(&arm.tip_of(&pt));
                    for (col, jk) in j.chunks_exact_mut(2).zip(arm.jacobian_of(&pt)) {
                        col.copy_from_slice(&jk);
                    }
                }
                let near = &mut self.near;
                match n {
                    1 => tip_and_jacobian::<1>(arm, (q, qd), near, xt, j),
                    2 => tip_and_jacobian::<2>(arm, (q, qd), near, xt, j),
                    3 => tip_and_jacobian::<3>(arm, (q, qd), near, xt, j),
                    _ => tip_and_jacobian::<4>(arm, (q, qd), near, xt, j),
                }
            }
            None => {
                self.model.prepare(q, qd, &mut self.ws);
                self.model.tip_kinematics_at(&self.ws, xt, j, None);
            }
        }
        let (lambda, sig) = (&self.lambda[..m], &mut sig[..m]);
        let (y, yd) = (&traj.y[..m], &traj.yd[..m]);
        for r in 0..m {
            // Ẋ = c J q̇ and X̃ = c h(q) − X_d, as in `task_kinematics`.
            let xdot = sum(n, |k| c * j[r + k * m] * qd[k]);
            let e = yd[r] - lambda[r] * (c * xt[r] - y[r]);
            sig[r] = xdot - e;
        }
    }

    /// (3.3)–(3.7) with (3.17) for `n` joints and task dimension `m` (constants where the
    /// dispatch of [`Agent::kinematics`] makes them so).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn task_kinematics(
        &mut self,
        n: usize,
        m: usize,
        t: f64,
        q: &[f64],
        qd: &[f64],
        traj: &TrajBuf,
        acc: bool,
        sig: &mut [f64],
    ) {
        let c = self.scale;
        // Once per robot per evaluation point: the task kinematics, the sub-task, the regressor
        // and the dynamics read it.
        self.model.prepare(q, qd, &mut self.ws);
        let (xt, j, jd) = (
            &mut self.xt[..m],
            &mut self.j[..m * n],
            &mut self.jd[..m * n],
        );
        self.model
            .tip_kinematics_at(&self.ws, xt, j, acc.then_some(&mut *jd));
        if c != 1.0 {
            let jd = if acc { &mut jd[..] } else { &mut [] };
            for v in xt.iter_mut().chain(j.iter_mut()).chain(jd) {
                *v *= c;
            }
        }
        let j = &*j;
        let (xdot, xtil) = (&mut self.xdot[..m], &mut self.xtil[..m]);
        let (e, ed, lambda) = (&mut self.e[..m], &mut self.ed[..m], &self.lambda[..m]);
        let (y, yd, ydd) = (&traj.y[..m], &traj.yd[..m], &traj.ydd[..m]);
        for r in 0..m {
            xdot[r] = sum(n, |k| j[r + k * m] * qd[k]);
            xtil[r] = xt[r] - y[r];
            e[r] = yd[r] - lambda[r] * xtil[r];
            ed[r] = ydd[r] - lambda[r] * (xdot[r] - yd[r]);
        }
        // A = (J Jᵀ)⁻¹ by the adjugate (m ≤ 3).
        let jj = jjt_of(j, m);
        let det = det_small(&jj, m);
        let tr: f64 = sum(m, |r| jj[r][r]);
        // Conditioning det(JJᵀ) / (tr(JJᵀ)/m)^m ∈ [0, 1] (1: isotropic, 0: singular).
        let cond = det / (tr / m as f64).powi(m as i32);
        if cond.is_nan() || cond < self.min_cond.0 {
            self.min_cond = (if cond.is_nan() { 0.0 } else { cond }, t);
        }
        let adj = adjugate_small(&jj, m);
        let mut a_inv = [[0.0; 3]; 3];
        for r in 0..m {
            for s in 0..m {
                a_inv[r][s] = adj[r][s] / det;
            }
        }
        // Taken out and put back (no clone: a step must not allocate).
        let sub = self.subtask.take();
        if let Some(st) = &sub {
            self.subtask_terms(st, q, qd, acc);
        }
        let psi = sub.is_some().then_some((&self.psi[..n], &self.psid[..n]));
        self.subtask = sub;
        reference_rates(
            (n, m),
            (&self.j[..m * n], acc.then_some(&self.jd[..m * n])),
            &a_inv,
            (&self.e[..m], &self.ed[..m]),
            psi,
            (&mut self.v[..n], &mut self.a[..n]),
        );
        let (j, v, s) = (&self.j[..m * n], &self.v[..n], &mut self.s[..n]);
        for r in 0..n {
            s[r] = qd[r] - v[r];
        }
        // r = J s (ERRATA 11).
        for r in 0..m {
            sig[r] = sum(n, |k| j[r + k * m] * s[k]);
        }
    }

    /// ψ and (when `acc`) ψ̇ into `self.psi`, `self.psid`.
    fn subtask_terms(&mut self, st: &SubtaskPlan, q: &[f64], qd: &[f64], acc: bool) {
        let n = self.n;
        match st {
            SubtaskPlan::JointTarget { gain, joints } => {
                self.psi.fill(0.0);
                self.psid.fill(0.0);
                for &(k, target) in joints {
                    self.psi[k] = -gain * (q[k] - target);
                    self.psid[k] = -gain * qd[k];
                }
            }
            SubtaskPlan::Quadratic { gain, w, center } => {
                for a in 0..n {
                    let row = &w[a * n..(a + 1) * n];
                    self.psi[a] = -gain * (0..n).map(|b| row[b] * (q[b] - center[b])).sum::<f64>();
                    self.psid[a] = -gain * (0..n).map(|b| row[b] * qd[b]).sum::<f64>();
                }
            }
            // ψ = gain ∇f and ψ̇ = gain H(q) q̇, exact for a planar arm (the model's own rate
            // otherwise), at the point `kinematics` prepared.
            SubtaskPlan::Manipulability { gain } | SubtaskPlan::DetJjt { gain } => {
                let rate = acc.then_some(&mut self.psid[..]);
                if matches!(st, SubtaskPlan::Manipulability { .. }) {
                    self.model
                        .manipulability_gradient_at(&mut self.ws, &mut self.psi, rate);
                } else {
                    self.model
                        .det_jjt_gradient_at(&mut self.ws, &mut self.psi, rate);
                }
                for v in self
                    .psi
                    .iter_mut()
                    .chain(if acc { &mut self.psid[..] } else { &mut [] })
                {
                    *v *= gain;
                }
            }
            SubtaskPlan::Custom { gain, psi } => {
                psi.psi(q, &mut self.psi);
                if acc && !psi.psi_dot(q, qd, &mut self.psid) {
                    rate_by_differences(q, qd, &mut self.psid, |q, out| psi.psi(q, out));
                }
                for v in self
                    .psi
                    .iter_mut()
                    .chain(if acc { &mut self.psid[..] } else { &mut [] })
                {
                    *v *= gain;
                }
            }
        }
    }

    /// The agent's block of the state, `[from, to)`: `q`, `q̇`, then `Θ̂` and `I` when it has them.
    #[inline(always)]
    fn block(&self) -> (usize, usize) {
        (self.off, self.end)
    }

    /// Phases 2 and 3 of the right-hand side for this agent on one thread, after its first
    /// phase (`own`: its output's offset in the current outputs `sigs`): its block of `dxdt`.
    #[inline(always)]
    fn rhs_after_first_phase(
        &mut self,
        t: f64,
        x: &[f64],
        (delayed, sigs, sig_off): (&Delayed<'_>, &[f64], &[usize]),
        own: usize,
        dxdt: &mut [f64],
    ) {
        let (from, to) = self.block();
        let reads = (delayed, sigs, sig_off);
        if self.fused_plant(reads, x, &sigs[own..], &mut dxdt[from..to]) {
            return;
        }
        by_shape!(self, n, k => {
            if self.held.is_none() {
                self.couple(k, delayed, sigs, own, sig_off);
            }
            self.plant(n, k, t, x, &sigs[own..], &mut dxdt[from..to]);
        });
    }

    /// Phase 2 of the right-hand side for this agent: the coupling τ_s from the received
    /// outputs (delayed reads, or the senders' current outputs `sigs`). `k` is its output's
    /// dimension.
    #[inline(always)]
    fn couple(
        &mut self,
        k: usize,
        delayed: &Delayed<'_>,
        sigs: &[f64],
        own: usize,
        sig_off: &[usize],
    ) {
        let own_sig = &sigs[own..own + k];
        let (tau_s, recv) = (&mut self.tau_s[..k], &mut self.recv[..k]);
        tau_s.fill(0.0);
        for inp in &self.inputs {
            match inp.sig_reader {
                Some(r) => delayed.read_into(r, recv),
                None => {
                    let o = sig_off[inp.from];
                    recv.copy_from_slice(&sigs[o..o + k]);
                }
            }
            for ((t, r), y) in tau_s.iter_mut().zip(&*recv).zip(own_sig) {
                *t += inp.alpha * r - inp.beta * y;
            }
        }
    }

    /// Phase 3 of the right-hand side for this agent (after [`Agent::kinematics`] and
    /// [`Agent::couple`]): the control `u`, the plant's `q̈` and the adaptation `Θ̂'`, into
    /// `dxdt`, the agent's own block of the state's derivative (it starts at `self.off`). `n`
    /// is the agent's joint count and `k` its output's dimension, constants where the dispatch
    /// of `rhs` makes them so. Reads nothing of the other agents: agents run in any order, on
    /// any thread, to the same bits.
    #[inline(always)]
    fn plant(&mut self, n: usize, k: usize, t: f64, x: &[f64], own_sig: &[f64], dxdt: &mut [f64]) {
        // A planar arm's parameter count n (n + 1)/2 + n as a constant too (its sums unrolled).
        let planar_p = n * (n + 1) / 2 + n;
        if self.p == planar_p {
            self.plant_p(n, k, planar_p, t, x, own_sig, dxdt);
        } else {
            self.plant_p(n, k, self.p, t, x, own_sig, dxdt);
        }
    }

    /// [`Agent::plant`] with `p` the agent's parameter count.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn plant_p(
        &mut self,
        n: usize,
        k: usize,
        p: usize,
        t: f64,
        x: &[f64],
        own_sig: &[f64],
        dxdt: &mut [f64],
    ) {
        debug_assert_eq!(p, self.p);
        debug_assert_eq!(k, self.k);
        let own_sig = &own_sig[..k];
        // Phase 3: u (a sampled controller holds its tick's), the plant, the adaptation.
        if self.held.is_none() {
            self.control_p(n, p, x);
        }
        let qd = &x[self.off + n..self.off + 2 * n];
        let (u, tau) = (&self.u[..n], &mut self.tau_tot[..n]);
        tau.copy_from_slice(u);
        let qdd = &mut self.qdd[..n];
        if let Some(h) = &self.human {
            h.eval(t, qdd);
            for r in 0..n {
                tau[r] += qdd[r];
            }
        }
        by_point!(&self.point, pt, N => {
            let arm = self.planar.as_deref().expect("a point is a planar arm's");
            qdd.copy_from_slice(&arm.forward_dynamics_of::<N>(pt, first(tau)))
        }, None => self.model.forward_dynamics_at(&mut self.ws, tau, qdd));
        let out = &mut dxdt[..2 * n];
        out[..n].copy_from_slice(qd);
        out[n..].copy_from_slice(qdd);
        if let Some(o) = self.off_th {
            let o = o - self.off;
            match &self.held {
                None => self.theta_rate_p(n, p, &mut dxdt[o..o + p]),
                Some(h) => dxdt[o..o + p].copy_from_slice(&h.th_rate),
            }
        }
        if let Some(o) = self.off_int {
            dxdt[o - self.off] = sum(k, |c| own_sig[c] * own_sig[c]);
        }
    }

    /// The control `u` of (2.3)/(3.3) into `self.u`, after [`Agent::kinematics`] (with
    /// `Need::Rhs`) and [`Agent::couple`]; `p` the parameter count (a constant where
    /// [`Agent::plant`] makes it one). The regressor stays in `self.y`.
    #[inline(always)]
    fn control_p(&mut self, n: usize, p: usize, x: &[f64]) {
        let k = self.k;
        let tau_s = &self.tau_s[..k];
        let y = &mut self.y[..n * p];
        by_point!(&self.point, pt, N => {
            let arm = self.planar.as_deref().expect("a point is a planar arm's");
            arm.regressor_of::<N>(pt, first(&self.v), first(&self.a), y)
        }, None => self.model.regressor_at(&self.ws, &self.v, &self.a, y));
        let theta = match self.off_th {
            Some(o) => &x[o..o + p],
            None => &self.theta_fixed[..p],
        };
        let (u, s) = (&mut self.u[..n], &self.s[..n]);
        let k_t = &self.k_t[..n];
        for r in 0..n {
            let yt: f64 = sum(p, |c| y[r + c * n] * theta[c]);
            u[r] = yt - k_t[r] * s[r];
        }
        match self.kind {
            ControllerKind::Joint => {
                for r in 0..n {
                    u[r] += tau_s[r];
                }
            }
            ControllerKind::Task => {
                let m = self.m;
                let (j, k_j, xtil) = (&self.j[..m * n], &self.k_j[..m], &self.xtil[..m]);
                for r in 0..n {
                    u[r] += sum(m, |c| j[c + r * m] * (tau_s[c] - k_j[c] * xtil[c]));
                }
            }
        }
    }

    /// The adaptation's rate `−Γ⁻¹ Yᵀ s` (ERRATA 6) into `out` (p entries), after
    /// [`Agent::control_p`].
    #[inline(always)]
    fn theta_rate_p(&self, n: usize, p: usize, out: &mut [f64]) {
        let (y, s, gamma_inv) = (&self.y[..n * p], &self.s[..n], &self.gamma_inv[..p]);
        for (c, d) in out[..p].iter_mut().enumerate() {
            let yts: f64 = sum(n, |r| y[r + c * n] * s[r]);
            *d = -gamma_inv[c] * yts;
        }
    }

    /// [`Agent::control_p`] at a tick, for `n` joints.
    fn control(&mut self, n: usize, x: &[f64]) {
        self.control_p(n, self.p, x);
    }

    /// [`Agent::theta_rate_p`] at a tick.
    fn theta_rate(&self, out: &mut [f64]) {
        self.theta_rate_p(self.n, self.p, out);
    }

    /// `V_i` of the agent's controller (without the weight `v_coef`), after [`Agent::kinematics`].
    fn own_storage(&mut self, x: &[f64], traj: &TrajBuf) -> f64 {
        let n = self.n;
        let q = &x[self.off..self.off + n];
        self.model
            .mass_matrix(q, MatMut::from_slice(&mut self.mm, n, n));
        let mut v = 0.0;
        for r in 0..n {
            v += self.s[r] * sum(n, |c| self.mm[r + c * n] * self.s[c]);
        }
        match self.kind {
            ControllerKind::Joint => {
                let y = self.lead.as_ref().map_or(&traj.y[..], |l| &l.y[..]);
                for i in 0..n {
                    let qt = q[i] - y[i];
                    // ERRATA 13: the factor 2 of (2.15).
                    v += 2.0 * qt * self.lambda[i] * self.k_t[i] * qt;
                }
            }
            ControllerKind::Task => {
                for r in 0..self.m {
                    v += self.xtil[r] * self.k_j[r] * self.xtil[r];
                }
            }
        }
        if let Some(o) = self.off_th {
            for k in 0..self.p {
                let d = x[o + k] - self.theta_true[k];
                v += d * d / self.gamma_inv[k];
            }
        }
        0.5 * v
    }
}

/// Networks of at least this many robots evaluate their robots on all of rayon's threads
/// (chunks of [`PARALLEL_CHUNK`] robots per task; the same bits as one thread).
pub const PARALLEL_FROM: usize = 256;

/// Robots per parallel task.
const PARALLEL_CHUNK: usize = 64;

/// Runs `f(agent, index, block, sig)` on every agent of `agents` (the first has index
/// `first`) with its own block of `dxdt` (which starts at the state offset `base`) and its own
/// output in `sigs` (offsets `sig_off`, by index; `sigs` starts at `sig_base`), splitting the
/// agents in halves onto rayon's threads down to [`PARALLEL_CHUNK`]: allocation-free, and each
/// agent's work is its own, so the order does not change a bit.
fn each_block<F>(
    agents: &mut [Agent],
    first: usize,
    (dxdt, base): (&mut [f64], usize),
    (sigs, sig_base): (&mut [f64], usize),
    sig_off: &[usize],
    f: &F,
) where
    F: Fn(&mut Agent, usize, &mut [f64], &mut [f64]) + Sync,
{
    if agents.len() <= PARALLEL_CHUNK {
        for (i, agent) in agents.iter_mut().enumerate() {
            let (from, to) = agent.block();
            let o = sig_off[first + i] - sig_base;
            let k = agent.k;
            f(
                agent,
                first + i,
                &mut dxdt[from - base..to - base],
                &mut sigs[o..o + k],
            );
        }
        return;
    }
    let mid = agents.len() / 2;
    let (split, sig_split) = (agents[mid].off, sig_off[first + mid]);
    let (a1, a2) = agents.split_at_mut(mid);
    let (d1, d2) = dxdt.split_at_mut(split - base);
    let (s1, s2) = sigs.split_at_mut(sig_split - sig_base);
    rayon::join(
        || each_block(a1, first, (d1, base), (s1, sig_base), sig_off, f),
        || each_block(a2, first + mid, (d2, split), (s2, sig_split), sig_off, f),
    );
}

/// What an evaluation of [`Agent::kinematics`] is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Need {
    /// A right-hand side: `v`, `a`, `s`, the output, and the prepared point for the dynamics.
    Rhs,
    /// `v`, `s` and the output (the storage function reads `s` and `X̃`).
    Full,
    /// The exchanged output only.
    Output,
    /// A tick of a sampled controller ([`sampled`]): `Rhs` for every agent. (In a right-hand
    /// side a sampled task controller, which holds its torque, needs only `Full`.)
    Tick,
}

/// The shared desired trajectory at the current evaluation time.
///
/// A step evaluates it at five times for seven evaluation points: the step's inner times
/// `t_a + h/3`, `t_a + h/2`, `t_a + 2h/3` and its end `t_b = t_a + h` by angle addition from
/// `t_a`'s sines ([`Sinusoids::rotations`], computed once per step length): a few ulps of the
/// argument `ω t + φ` from the direct formula. The end's sines become the next step's `t_a`'s,
/// so the rotations follow each other from node to node: after [`TRAJ_DIRECT_EVERY`]` − 1` of
/// them in a row the end's sines are computed directly again, which bounds what their rounding
/// (an ulp or two each) can accumulate. The rotated times' values are computed together when
/// the step begins ([`TrajBuf::begin_step`]); an evaluation at one of them copies its values.
#[derive(Debug, Clone)]
struct TrajBuf {
    /// The time they were evaluated at (NaN: none yet).
    t: f64,
    y: Vec<f64>,
    yd: Vec<f64>,
    ydd: Vec<f64>,
    /// `(sin, cos)` of the active components at the last direct evaluation.
    sc: Vec<(f64, f64)>,
    /// The last node (a direct evaluation or a step's end), its sines and how many rotations
    /// in a row made them (0: direct).
    node_t: f64,
    node_sc: Vec<(f64, f64)>,
    node_age: u32,
    /// The current step's start `t_a`, its sines and their age, and the step's rotated times
    /// (`t_a + θ h`, θ = 1/3, 1/2, 2/3, 1, as the integrator computes them).
    base_sc: Vec<(f64, f64)>,
    base_age: u32,
    rotated: [f64; 4],
    /// How many of the rotated times (from the first) have their values in `rot_sc` and
    /// `rot_vals` in this step: 4, 3 when the end is due for a direct evaluation, 0 without
    /// rotations.
    ready: usize,
    /// Per active component, its sines at the four rotated times; per entry of `y_d`, `ẏ_d`,
    /// `ÿ_d` (in that order, n each), its values at them.
    rot_sc: Vec<[(f64, f64); 4]>,
    rot_vals: Vec<[f64; 4]>,
    /// The step length the rotations are for, and the rotations (four per component).
    rot_h: f64,
    rots: Vec<[(f64, f64); 4]>,
    /// The constant part and the active components ([`Sinusoids::active`]).
    offset: Vec<f64>,
    comps: Vec<(usize, f64, f64, f64, f64)>,
}

/// The trajectory's sines at a step's end are computed directly at least every this many nodes
/// (else rotated from the step's start, [`TrajBuf`]): 32 rotations in a row move them by at
/// most about 64 ulps.
const TRAJ_DIRECT_EVERY: u32 = 32;

/// The fractions `θ` of a step at whose times `t_a + θ h` the trajectory is rotated.
const TRAJ_ROTATED: [f64; 4] = [1.0 / 3.0, 0.5, 2.0 / 3.0, 1.0];

impl TrajBuf {
    fn new(traj: &Sinusoids) -> Self {
        let (n, k) = (traj.dim(), traj.active_len());
        Self {
            t: f64::NAN,
            y: vec![0.0; n],
            yd: vec![0.0; n],
            ydd: vec![0.0; n],
            sc: vec![(0.0, 1.0); k],
            node_t: f64::NAN,
            node_sc: vec![(0.0, 1.0); k],
            node_age: 0,
            base_sc: vec![(0.0, 1.0); k],
            base_age: 0,
            rotated: [f64::NAN; 4],
            ready: 0,
            rot_sc: vec![[(0.0, 1.0); 4]; k],
            rot_vals: vec![[0.0; 4]; 3 * n],
            rot_h: f64::NAN,
            rots: vec![[(0.0, 1.0); 4]; k],
            offset: traj.offset.clone(),
            comps: traj.active(),
        }
    }

    /// A step from `t_a` of length `h` starts ([`System::begin_step`]): the values at its
    /// rotated times.
    fn begin_step(&mut self, traj: &Sinusoids, ta: f64, h: f64) {
        self.ready = 0;
        if self.sc.is_empty() {
            return;
        }
        if ta == self.node_t {
            self.base_sc.copy_from_slice(&self.node_sc);
            self.base_age = self.node_age;
        } else {
            traj.sin_cos_at(ta, &mut self.base_sc);
            self.base_age = 0;
        }
        // As the integrator computes them (its t_b may differ from t_a + h by a rounding: then
        // the end is evaluated directly).
        self.rotated = TRAJ_ROTATED.map(|th| ta + th * h);
        // Rotations are reused while h is theirs up to the rounding of the node times (none
        // yet: rot_h is NaN and the difference is too).
        let same = (h - self.rot_h).abs() <= 4.0 * f64::EPSILON * (ta + h).abs().max(1.0);
        if !same {
            let rots = self.rots.as_flattened_mut();
            traj.rotations(&TRAJ_ROTATED.map(|th| th * h), rots);
            self.rot_h = h;
        }
        // `h − rot_h` (exact: the step lengths differ by a few ulps of the node times): the
        // end is turned by `ω (h − rot_h)` more, so that the rotated arguments follow the node
        // times instead of drifting from them.
        let end_shift = h - self.rot_h;
        let last = TRAJ_ROTATED.len() - 1;
        self.ready = if self.base_age + 1 < TRAJ_DIRECT_EVERY {
            last + 1
        } else {
            last
        };
        // The arithmetic of `values` at the four times at once (the end's too when it is due
        // for a direct evaluation: unused then).
        let n = self.y.len();
        for (i, &o) in self.offset.iter().enumerate() {
            (self.rot_vals[i], self.rot_vals[n + i]) = ([o; 4], [0.0; 4]);
            self.rot_vals[2 * n + i] = [0.0; 4];
        }
        let comps = self.comps.iter().zip(&self.base_sc).zip(&self.rots);
        for (((&(i, a, aw, aww, w), &(s, c)), rot), out) in comps.zip(&mut self.rot_sc) {
            for (o, &(sd, cd)) in out.iter_mut().zip(rot) {
                *o = (s * cd + c * sd, c * cd - s * sd);
            }
            if end_shift != 0.0 {
                // sin(α + δ) = s + c δ, cos(α + δ) = c − s δ to rounding (|δ| is a few ulps of
                // ω t: δ²/2 is far below an ulp).
                let ((s, c), d) = (out[last], w * end_shift);
                out[last] = (s + c * d, c - s * d);
            }
            for (j, &(s, c)) in out.iter().enumerate() {
                self.rot_vals[i][j] += a * s;
                self.rot_vals[n + i][j] += aw * c;
                self.rot_vals[2 * n + i][j] -= aww * s;
            }
        }
    }

    /// `y_d`, `ẏ_d`, `ÿ_d` at `t` (evaluated again only at a new time).
    fn at(&mut self, traj: &Sinusoids, t: f64) {
        if t == self.t {
            return;
        }
        self.t = t;
        let ready = &self.rotated[..self.ready];
        if let Some(j) = ready.iter().position(|&ti| ti == t) {
            let j = j.min(TRAJ_ROTATED.len() - 1); // (always: tells the indexing below)
            let n = self.y.len();
            let (vy, rest) = self.rot_vals.split_at(n);
            let (vyd, vydd) = rest.split_at(n);
            let outs = self.y.iter_mut().zip(&mut self.yd).zip(&mut self.ydd);
            for (((y, yd), ydd), ((a, b), c)) in outs.zip(vy.iter().zip(vyd).zip(vydd)) {
                (*y, *yd, *ydd) = (a[j], b[j], c[j]);
            }
            if j == TRAJ_ROTATED.len() - 1 {
                self.node_t = t;
                for (o, v) in self.node_sc.iter_mut().zip(&self.rot_sc) {
                    *o = v[j];
                }
                self.node_age = self.base_age + 1;
            }
            return;
        }
        traj.sin_cos_at(t, &mut self.sc);
        self.node_t = t;
        self.node_sc.copy_from_slice(&self.sc);
        self.node_age = 0;
        values(
            &self.offset,
            &self.comps,
            &self.sc,
            (&mut self.y, &mut self.yd, &mut self.ydd),
        );
    }
}

/// `y_d`, `ẏ_d`, `ÿ_d` from the active components' sines `sc`: the arithmetic of
/// `Sinusoids::eval`, in its order (the same bits for the same sines).
#[inline(always)]
fn values(
    offset: &[f64],
    comps: &[(usize, f64, f64, f64, f64)],
    sc: &[(f64, f64)],
    (y, yd, ydd): (&mut [f64], &mut [f64], &mut [f64]),
) {
    for (i, &o) in offset.iter().enumerate() {
        (y[i], yd[i], ydd[i]) = (o, 0.0, 0.0);
    }
    for (&(i, a, aw, aww, _), &(s, c)) in comps.iter().zip(sc) {
        y[i] += a * s;
        yd[i] += aw * c;
        ydd[i] -= aww * s;
    }
}

/// The network: every agent, the layout's ids, and the storage channel.
#[derive(Debug)]
pub struct Network {
    pub(crate) agents: Vec<Agent>,
    traj: Sinusoids,
    tb: TrajBuf,
    /// Every agent's current output, flat (offsets `sig_off`).
    sigs: Vec<f64>,
    sig_off: Vec<usize>,
    state_dim: usize,
    storage_ch: ChannelId,
    storage: StorageKind,
    history: HistorySpec,
    pub(crate) x0: Vec<f64>,
    /// Whether the robots run on all threads ([`PARALLEL_FROM`]).
    parallel: bool,
    /// Whether a right-hand side runs each robot's phases in one pass: no robot reading
    /// another's current output (every edge delayed), and on rayon's threads every robot with a
    /// fused stage (its inputs read beforehand into `received`).
    single_pass: bool,
    /// On rayon's threads, the outputs every robot with a fused stage receives at the current
    /// evaluation point (its inputs' in order, `k` entries each, from `recv_off` by robot),
    /// gathered in order before the robots' parallel work ([`Network::receive`]).
    received: Vec<f64>,
    recv_off: Vec<usize>,
    /// Where `received`'s entries come from, in its order, with the entries each fills.
    recv_src: Vec<(Source, usize)>,
    /// Whether some robot tracks its own reference ([`crate::leader`]).
    leads: bool,
    /// Channel names in creation order (index = channel index).
    pub(crate) channel_names: Vec<String>,
    /// Per clock of the layout (by index), the robots it samples ([`sampled`]).
    clocks: Vec<Vec<usize>>,
    /// Why a tick stopped the run (a law's error or non-finite torque).
    pub(crate) failure: Option<String>,
    /// Whether the storage function cannot be computed (a python robot's K_t and Θ̂ are its
    /// law's): the recorded storage is then NaN.
    pub(crate) storage_nan: bool,
    /// The edges with a packet link, the reader of their exchanged signal and the receiving
    /// agent.
    pub(crate) linked: Vec<(String, ReaderId, usize)>,
}

impl Network {
    /// Builds the delay system of a validated plan and its layout.
    pub fn build(plan: &Plan) -> Result<(Self, Layout), SimError> {
        let storage = StorageKind::for_plan(plan);
        let mut layout = Layout::new();
        let nr = plan.robots.len();
        let mut delayed_sender = vec![false; nr];
        for e in plan.edges.iter().filter(|e| e.delay.is_some()) {
            delayed_sender[e.from] = true;
        }
        // A robot with its own reference records its `s` from its channel (crate::leader).
        if let Some(lp) = &plan.leader {
            for (i, d) in delayed_sender.iter_mut().enumerate() {
                *d |= lp.own_reference(i);
            }
        }
        let mut agents = Vec::with_capacity(nr);
        let mut channel_names = Vec::new();
        let mut off = 0;
        let mut sig_off = Vec::with_capacity(nr);
        let mut sig_total = 0;
        for (i, r) in plan.robots.iter().enumerate() {
            let (n, m, p) = (r.n, r.m, r.p);
            let k = r.signal_dim();
            let q_off = off;
            off += 2 * n;
            let off_th = if r.adapt {
                off += p;
                Some(off - p)
            } else {
                None
            };
            let off_int = if delayed_sender[i] {
                off += 1;
                Some(off - 1)
            } else {
                None
            };
            let past = (delayed_sender[i] && plan.history == HistorySpec::ConstantState)
                .then(|| Arc::new(ConstantPast::new(r, &plan.trajectory)));
            let (sig_ch, int_ch) = if delayed_sender[i] {
                let name = match r.kind {
                    ControllerKind::Joint => format!("s{}", i + 1),
                    ControllerKind::Task => format!("r{}", i + 1),
                };
                let history = match (plan.history, &past) {
                    (HistorySpec::Zero, _) => History::Zero,
                    (HistorySpec::ConstantState, Some(p)) => {
                        let p = Arc::clone(p);
                        History::Function(PastFn::new(move |s, out| p.value(s, out)))
                    }
                    _ => History::InitialState,
                };
                let sc = layout.add_channel(&name, k, ChannelKind::State, history)?;
                channel_names.push(name);
                channel_names.push(format!("I{}", i + 1));
                // The running integral is a state: the integrator copies it into its channel.
                let ic = layout.add_state_channel(
                    &format!("I{}", i + 1),
                    off_int.expect("a delayed sender integrates its output"),
                    1,
                    History::InitialState,
                )?;
                (Some(sc), Some(ic))
            } else {
                (None, None)
            };
            let q_ch = if delayed_sender[i] && storage == StorageKind::S2_30 {
                let name = format!("q{}", i + 1);
                let c = layout.add_state_channel(&name, q_off, n, History::InitialState)?;
                channel_names.push(name);
                Some(c)
            } else {
                None
            };
            sig_off.push(sig_total);
            sig_total += k;
            // A planar arm of one to four joints: the joint-space stage and the task-space
            // outputs through the kernels compiled for its joint count.
            let planar = match &r.model {
                ArmModel::Planar(arm) if n <= 4 => Some(arm.clone()),
                _ => None,
            };
            agents.push(Agent {
                model: r.model.to_robot(),
                planar,
                point: Point::None,
                near: [NearAngle::new(); 4],
                kind: r.kind,
                n,
                m,
                p,
                k,
                lambda: r.lambda.clone(),
                k_t: r.k_t.clone(),
                k_j: r.k_j.clone(),
                gamma_inv: r.gamma_inv.clone(),
                theta_true: r.theta_true.clone(),
                theta_fixed: r.theta0.clone(),
                scale: r.task_scale,
                subtask: r.subtask.clone(),
                human: r.human.clone(),
                off: q_off,
                off_th,
                off_int,
                end: off,
                sig_ch,
                int_ch,
                q_ch,
                q_lag: vec![0.0; n],
                inputs: Vec::new(),
                v_coef: match storage {
                    StorageKind::S2_34 | StorageKind::S2_34Delayed => {
                        2.0 * plan.gamma.as_ref().map_or(1.0, |g| g[i])
                    }
                    _ => 1.0,
                },
                y0_sq: 0.0,
                past,
                ws: Workspace::new(&*r.model),
                mm: vec![0.0; n * n],
                y: vec![0.0; n * p],
                j: vec![0.0; m * n],
                jd: vec![0.0; m * n],
                xt: vec![0.0; m],
                xtil: vec![0.0; m],
                e: vec![0.0; m],
                ed: vec![0.0; m],
                xdot: vec![0.0; m],
                v: vec![0.0; n],
                a: vec![0.0; n],
                s: vec![0.0; n],
                out: vec![0.0; k],
                psi: vec![0.0; n],
                psid: vec![0.0; n],
                tau_s: vec![0.0; k],
                recv: vec![0.0; k],
                u: vec![0.0; n],
                tau_tot: vec![0.0; n],
                qdd: vec![0.0; n],
                min_cond: (1.0, 0.0),
                lead: None,
                held: None,
                fused: Fused::None,
            });
        }
        if let Some(lp) = &plan.leader {
            crate::leader::attach(
                lp,
                &plan.edges,
                plan.law.weighted(),
                plan.history,
                &mut agents,
                &mut layout,
                &mut channel_names,
            )?;
        }
        let storage_ch = layout.add_channel("V", 1, ChannelKind::State, History::InitialState)?;
        channel_names.push("V".to_owned());
        // Inputs (edges into each agent).
        let mut linked = Vec::new();
        for e in &plan.edges {
            // Under no coupling only a python robot reads its edges (its law may couple).
            if plan.law == Law::None && !plan.robots[e.to].python {
                continue;
            }
            let i = e.to;
            let ks = plan.robots[i].k_s;
            let (alpha, beta) = match plan.law {
                Law::L2_33 | Law::L2_36 => (ks * e.weight, ks * e.weight),
                Law::L3_22 => (ks * e.d * e.d, ks * (0.5 * e.d * e.d + 0.5)),
                _ => (ks, ks),
            };
            let (sig_reader, int_reader, q_reader) = match &e.delay {
                Some(d) => {
                    let sender = &agents[e.from];
                    let sr = layout.add_reader(
                        sender.sig_ch.expect("delayed sender has a channel"),
                        d.clone(),
                    )?;
                    let ir = layout.add_reader(
                        sender.int_ch.expect("delayed sender has a channel"),
                        d.clone(),
                    )?;
                    layout.set_reader_feeds(sr, &[])?;
                    layout.set_reader_feeds(ir, &[])?;
                    // The integral and the position enter the storage function alone, read
                    // at the recorded nodes: not gathered at every stage.
                    layout.set_reader_on_demand(ir)?;
                    let qr = match sender.q_ch {
                        Some(c) => {
                            let qr = layout.add_reader(c, d.clone())?;
                            layout.set_reader_feeds(qr, &[])?;
                            layout.set_reader_on_demand(qr)?;
                            Some(qr)
                        }
                        None => None,
                    };
                    // A packet link carries the exchanged signal (zero after an expiry: it
                    // enters the coupling torque) and, for (2.30), the sender's q in the same
                    // packets (one seed: the same schedule; held, a position). The storage's
                    // running integral stays on the continuous delay (a measurement).
                    if let Some(l) = &e.link {
                        let sig = ReaderLink {
                            zero_on_expiry: vec![true; sender.k],
                            ..l.clone()
                        };
                        attach(&mut layout, sr, sig)?;
                        if let Some(qr) = qr {
                            let q = ReaderLink {
                                zero_on_expiry: vec![false; sender.n],
                                ..l.clone()
                            };
                            attach(&mut layout, qr, q)?;
                        }
                        linked.push((e.key.clone(), sr, i));
                    }
                    (Some(sr), Some(ir), qr)
                }
                None => (None, None, None),
            };
            let int_coef = match storage {
                StorageKind::S2_34Delayed => {
                    plan.gamma.as_ref().map_or(1.0, |g| g[i]) * ks * e.weight
                }
                StorageKind::S2_21
                | StorageKind::S2_30
                | StorageKind::S3_16Delayed
                | StorageKind::Theorem3_2 => 0.5 * ks,
                _ => 0.0,
            };
            let e_coef = if matches!(storage, StorageKind::S2_24 | StorageKind::S2_30) {
                0.5 * ks
            } else {
                0.0
            };
            let len = agents[e.from].k;
            agents[i].inputs.push(Input {
                from: e.from,
                alpha,
                beta,
                sig_reader,
                int_reader,
                q_reader,
                int_coef,
                e_coef,
                len,
            });
        }
        let clocks = add_clocks(plan, &mut layout)?;
        for (agent, r) in agents.iter_mut().zip(&plan.robots) {
            if r.sample_period.is_some() {
                let recv = if r.python {
                    agent.inputs.iter().map(|inp| inp.len).sum()
                } else {
                    0
                };
                agent.held = Some(Held::new(agent, recv));
            }
        }
        let parallel = nr >= PARALLEL_FROM && rayon::current_num_threads() > 1;
        // The fused stage between no ticks (a tick's first phase runs every agent's general
        // kinematics: `sampled`).
        if clocks.is_empty() {
            for agent in &mut agents {
                agent.fused = Fused::of(agent);
            }
        }
        let mut x0 = vec![0.0; off];
        for (a, r) in agents.iter().zip(&plan.robots) {
            x0[a.off..a.off + a.n].copy_from_slice(&r.q0);
            x0[a.off + a.n..a.off + 2 * a.n].copy_from_slice(&r.qd0);
            if let Some(o) = a.off_th {
                x0[o..o + a.p].copy_from_slice(&r.theta0);
            }
        }
        let single_pass = agents.iter().all(|a| {
            a.inputs.iter().all(|inp| inp.sig_reader.is_some()) && (!parallel || !a.fused.is_none())
        });
        let (mut recv_off, mut recv_src) = (Vec::new(), Vec::new());
        let mut received = 0;
        if parallel {
            for a in &agents {
                recv_off.push(received);
                if a.fused.is_none() {
                    continue;
                }
                for inp in &a.inputs {
                    let src = match inp.sig_reader {
                        Some(r) => Source::Delayed(r),
                        None => Source::Current(sig_off[inp.from]),
                    };
                    recv_src.push((src, a.k));
                }
                received += a.inputs.len() * a.k;
            }
        }
        let mut net = Self {
            agents,
            traj: plan.trajectory.clone(),
            tb: TrajBuf::new(&plan.trajectory),
            sigs: vec![0.0; sig_total],
            sig_off,
            state_dim: off,
            storage_ch,
            storage,
            history: plan.history,
            x0: x0.clone(),
            parallel,
            single_pass,
            received: vec![0.0; received],
            recv_off,
            recv_src,
            leads: plan.leader.is_some(),
            channel_names,
            clocks,
            failure: None,
            storage_nan: plan.robots.iter().any(|r| r.python),
            linked,
        };
        // |y_i(0)|² for the history correction of the delay integrals.
        net.tb.at(&net.traj, 0.0);
        if net.leads {
            crate::leader::start(&mut net.agents, &net.traj, net.history, &x0);
        }
        for i in 0..net.agents.len() {
            let o = net.sig_off[i];
            let k = net.agents[i].k;
            let (agent, sig) = (&mut net.agents[i], &mut net.sigs[o..o + k]);
            agent.first_phase(0.0, &x0, &net.tb, Need::Full, sig);
            agent.y0_sq = sig.iter().map(|v| v * v).sum();
            agent.min_cond = (1.0, 0.0);
        }
        Ok((net, layout))
    }

    /// Whether the robots run on rayon's threads ([`PARALLEL_FROM`]).
    pub fn parallel(&self) -> bool {
        self.parallel
    }

    /// The storage function computed along the run.
    pub fn storage_kind(&self) -> StorageKind {
        self.storage
    }

    /// The storage channel's id.
    pub fn storage_channel(&self) -> ChannelId {
        self.storage_ch
    }

    /// The initial state.
    pub fn initial_state(&self) -> &[f64] {
        &self.x0
    }

    /// Exchanged output of agent `i` at `(t, x)` into `out` (length: signal dimension). A
    /// robot with its own reference ([`crate::leader`]) needs the run's delayed reads: this uses
    /// the reference of its last evaluation (a run records its `s` from [`Network::signal_channel`]).
    pub fn signal_at(&mut self, i: usize, t: f64, x: &[f64], out: &mut [f64]) {
        self.tb.at(&self.traj, t);
        self.agents[i].first_phase(t, x, &self.tb, Need::Full, out);
    }

    /// The robot whose `J Jᵀ` came closest to singular, with its worst conditioning
    /// `det(JJᵀ) / (tr(JJᵀ)/m)^m` and when, if that fell below `threshold`.
    pub fn worst_conditioning(&self, threshold: f64) -> Option<(usize, f64, f64)> {
        self.agents
            .iter()
            .enumerate()
            .filter(|(_, a)| a.kind == ControllerKind::Task && a.min_cond.0 < threshold)
            .map(|(i, a)| (i, a.min_cond.0, a.min_cond.1))
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// The channel of agent `i`'s exchanged output, if it has one (a delayed sender, or a robot
    /// with its own reference).
    pub fn signal_channel(&self, i: usize) -> Option<ChannelId> {
        self.agents[i].sig_ch
    }

    /// Control torque `u` of agent `i` at the last right-hand-side evaluation.
    pub fn torque(&self, i: usize) -> &[f64] {
        &self.agents[i].u
    }

    /// [`System::rhs`] with the robots on rayon's threads: phase 1 in parallel chunks, phase 2
    /// in order (the fused robots' received outputs into `received`, [`Network::receive`], the
    /// others' coupling), then phase 3 in parallel chunks. Out of line, so that the one-thread
    /// path's code does not depend on it.
    #[inline(never)]
    fn rhs_on_threads(&mut self, t: f64, x: &[f64], delayed: &Delayed<'_>, dxdt: &mut [f64]) {
        self.phase1(t, x, Need::Rhs);
        self.receive(delayed);
        let (sigs, sig_off) = (&self.sigs[..], &self.sig_off[..]);
        for (i, agent) in self.agents.iter_mut().enumerate() {
            if agent.held.is_none() && agent.fused.is_none() {
                by_shape!(agent, _n, k => agent.couple(k, delayed, sigs, sig_off[i], sig_off));
            }
        }
        let (received, recv_off) = (&self.received[..], &self.recv_off[..]);
        let plant = |agent: &mut Agent, i: usize, block: &mut [f64], own: &mut [f64]| {
            if !agent.fused_plant_received(&received[recv_off[i]..], x, own, block) {
                by_shape!(agent, n, k => agent.plant(n, k, t, x, own, block));
            }
        };
        let sigs = (&mut self.sigs[..], 0);
        each_block(&mut self.agents, 0, (dxdt, 0), sigs, &self.sig_off, &plant);
    }

    /// `received` at the current evaluation point: the delayed reads (one view, not shared
    /// across threads) and the current outputs in `sigs`, in order.
    fn receive(&mut self, delayed: &Delayed<'_>) {
        let mut o = 0;
        for &(src, k) in &self.recv_src {
            let dst = &mut self.received[o..o + k];
            match src {
                Source::Delayed(r) => delayed.read_into(r, dst),
                Source::Current(at) => dst.copy_from_slice(&self.sigs[at..at + k]),
            }
            o += k;
        }
    }

    /// [`System::rhs`] with the robots on rayon's threads in one pass each
    /// ([`Network::single_pass`]): the delayed reads in order into `received`, then every
    /// robot's three phases in parallel chunks ([`Agent::fused_rhs_received`]). Out of line, as
    /// [`Network::rhs_on_threads`].
    #[inline(never)]
    fn rhs_one_pass_on_threads(
        &mut self,
        t: f64,
        x: &[f64],
        delayed: &Delayed<'_>,
        dxdt: &mut [f64],
    ) {
        self.tb.at(&self.traj, t);
        self.receive(delayed);
        let (tb, received, recv_off) = (&self.tb, &self.received[..], &self.recv_off[..]);
        let pass = |agent: &mut Agent, i: usize, block: &mut [f64], sig: &mut [f64]| {
            agent.fused_rhs_received(t, x, tb, &received[recv_off[i]..], sig, block);
        };
        let sigs = (&mut self.sigs[..], 0);
        each_block(&mut self.agents, 0, (dxdt, 0), sigs, &self.sig_off, &pass);
    }

    fn phase1(&mut self, t: f64, x: &[f64], need: Need) {
        self.tb.at(&self.traj, t);
        if !self.parallel {
            for (i, agent) in self.agents.iter_mut().enumerate() {
                let o = self.sig_off[i];
                agent.first_phase(t, x, &self.tb, need, &mut self.sigs[o..o + agent.k]);
            }
            return;
        }
        // Each agent's kinematics reads only its own state and the trajectory: chunks of agents
        // on the threads, each output kept in the agent, then gathered in order.
        let tb = &self.tb;
        self.agents
            .par_chunks_mut(PARALLEL_CHUNK)
            .for_each(|chunk| {
                for agent in chunk {
                    let mut out = std::mem::take(&mut agent.out);
                    agent.first_phase(t, x, tb, need, &mut out);
                    agent.out = out;
                }
            });
        for (agent, &o) in self.agents.iter().zip(&self.sig_off) {
            self.sigs[o..o + agent.k].copy_from_slice(&agent.out);
        }
    }
}

impl System for Network {
    fn state_dim(&self) -> usize {
        self.state_dim
    }

    fn begin_step(&mut self, t_a_secs: f64, h_secs: f64) {
        self.tb.begin_step(&self.traj, t_a_secs, h_secs);
    }

    fn rhs(&mut self, t: f64, x: &[f64], delayed: &Delayed<'_>, dxdt: &mut [f64]) {
        if self.leads {
            crate::leader::update(&mut self.agents, &self.traj, t, delayed);
        }
        if self.parallel {
            if self.single_pass {
                self.rhs_one_pass_on_threads(t, x, delayed, dxdt);
            } else {
                self.rhs_on_threads(t, x, delayed, dxdt);
            }
            return;
        }
        // With no robot reading another's current output, each robot's three phases run in
        // one pass (one loop: in a debug build every inlined copy of the phases adds to the
        // frame).
        let single = self.single_pass;
        if single {
            self.tb.at(&self.traj, t);
        } else {
            self.phase1(t, x, Need::Rhs);
        }
        let (sigs, sig_off) = (&mut self.sigs, &self.sig_off[..]);
        for (i, agent) in self.agents.iter_mut().enumerate() {
            let own = sig_off[i];
            if single {
                let sig = &mut sigs[own..own + agent.k];
                agent.first_phase(t, x, &self.tb, Need::Rhs, sig);
            }
            agent.rhs_after_first_phase(t, x, (delayed, &sigs[..], sig_off), own, dxdt);
        }
    }

    fn outputs(&mut self, t: f64, x: &[f64], delayed: &Delayed<'_>, out: &mut Outputs<'_>) {
        // The storage function is recorded, never read: skip it at a step's inner samples.
        let need = if out.wants(self.storage_ch) {
            Need::Full
        } else {
            Need::Output
        };
        if self.leads {
            crate::leader::update(&mut self.agents, &self.traj, t, delayed);
        }
        if need == Need::Output && !self.parallel {
            // The exchanged outputs alone (a step's inner samples): each channel's straight into
            // it; a robot without a channel is not evaluated (its output is read undelayed, at
            // a right-hand side's own first phase).
            self.tb.at(&self.traj, t);
            for agent in &mut self.agents {
                if let Some(c) = agent.sig_ch {
                    agent.first_phase(t, x, &self.tb, need, out.channel_mut(c));
                }
            }
            return;
        }
        self.phase1(t, x, need);
        self.write_outputs(t, x, delayed, out);
    }

    /// The channels (`s_i` or `r_i`, the integral states, `q_i`) are computed from `(t, x)`;
    /// only a leader's reference (read through its delayed channel) and the recorded storage
    /// function read delayed values.
    fn outputs_free_of_delays(&self) -> bool {
        !self.leads
    }

    fn sample(
        &mut self,
        clock: ClockId,
        t_secs: f64,
        x: &[f64],
        delayed: &Delayed<'_>,
    ) -> ControlFlow<()> {
        self.sample_tick(clock.index(), t_secs, x, delayed)
    }

    /// At a node the right-hand side's first phase has already computed everything the
    /// outputs need (`Need::Rhs` includes `Need::Full`): the outputs reuse it. In task space
    /// the exchanged `r` is then the right-hand side's `J s` rather than `Ẋ − e` (equal but for
    /// rounding, ≤ 1e-13 relative: `J J⁺ = I`, `J N = 0`).
    fn rhs_and_outputs(
        &mut self,
        t: f64,
        x: &[f64],
        delayed: &Delayed<'_>,
        dxdt: &mut [f64],
        out: &mut Outputs<'_>,
    ) {
        self.rhs(t, x, delayed, dxdt);
        self.write_outputs(t, x, delayed, out);
    }
}

impl Network {
    /// The channels (and, where recorded, the storage function) from the agents' last first
    /// phase at `(t, x)`.
    fn write_outputs(&mut self, t: f64, x: &[f64], delayed: &Delayed<'_>, out: &mut Outputs<'_>) {
        // The running integrals and (2.30)'s q are state channels: the integrator copies them.
        for (agent, &own) in self.agents.iter().zip(&self.sig_off) {
            if let Some(c) = agent.sig_ch {
                out.set(c, &self.sigs[own..own + agent.k]);
            }
        }
        if out.wants(self.storage_ch) {
            let total = self.storage_value(t, x, delayed);
            out.set_scalar(self.storage_ch, total);
        }
    }

    /// The storage function at `(t, x)`, after the agents' first phase there.
    fn storage_value(&mut self, t: f64, x: &[f64], delayed: &Delayed<'_>) -> f64 {
        let mut total = 0.0;
        for i in 0..self.agents.len() {
            let vi = self.agents[i].own_storage(x, &self.tb);
            total += self.agents[i].v_coef * vi;
            let agent = &mut self.agents[i];
            let mut q_lag = std::mem::take(&mut agent.q_lag);
            let agent = &self.agents[i];
            for inp in &agent.inputs {
                if inp.int_coef != 0.0 {
                    if let (Some(r), Some(o)) = (inp.int_reader, self.agents[inp.from].off_int) {
                        let mut window = x[o] - delayed.read(r);
                        // The part of the window before t = 0, under the same past.
                        let lag = delayed.delay_secs(r) - t;
                        if lag > 0.0 {
                            let from = &self.agents[inp.from];
                            match (self.history, &from.past) {
                                (HistorySpec::InitialState, _) => window += lag * from.y0_sq,
                                (HistorySpec::ConstantState, Some(p)) => {
                                    window += p.sq_integral(-lag, 0.0);
                                }
                                _ => {}
                            }
                        }
                        total += inp.int_coef * window;
                    }
                }
                if inp.e_coef != 0.0 {
                    let from = &self.agents[inp.from];
                    match inp.q_reader {
                        // e^d of (2.19): q_j(t − T) − q_i + q_d(t) − q_d(t − T).
                        Some(r) => {
                            delayed.read_into(r, &mut q_lag);
                            let lag_t = t - delayed.delay_secs(r);
                            let n = agent.n;
                            for c in 0..n {
                                // q_d(t − T) component-wise, without allocating
                                let mut qd_lag = self.traj.offset[c];
                                for (a, w, p) in &self.traj.terms {
                                    qd_lag += a[c] * (w[c] * lag_t + p[c]).sin();
                                }
                                let e = q_lag[c] - x[agent.off + c] + self.tb.y[c] - qd_lag;
                                total += inp.e_coef * e * agent.lambda[c] * e;
                            }
                        }
                        None => {
                            for c in 0..agent.n {
                                let e = x[from.off + c] - x[agent.off + c];
                                total += inp.e_coef * e * agent.lambda[c] * e;
                            }
                        }
                    }
                }
            }
            self.agents[i].q_lag = q_lag;
        }
        total
    }
}

#[cfg(test)]
mod tests {
    use super::{Sinusoids, TrajBuf};

    /// The trajectory along many steps as the integrator times them (node times `k dt`, each
    /// step's inner times from its start; the first node 6 ulps off the grid, so that the
    /// rotations are for a step length 6 ulps of `t` from the later ones, which they are reused
    /// for), against `Sinusoids::eval` at each time: within a few ulps of the argument (the
    /// end's rotations follow the node times, their rounding bounded by the direct evaluations
    /// every `TRAJ_DIRECT_EVERY` nodes).
    #[test]
    fn rotated_trajectory_follows_the_direct_one() {
        let traj = Sinusoids {
            offset: vec![0.1, -0.2],
            terms: vec![
                (vec![0.25, 0.15], vec![0.5, 0.8], vec![0.0, 0.3]),
                (vec![0.1, 0.0], vec![1.7, 0.0], vec![-1.0, 0.0]),
            ],
        };
        let (dt, first) = (5e-4, 2_000_000_usize);
        let mut tb = TrajBuf::new(&traj);
        let (mut y, mut yd, mut ydd) = ([0.0; 2], [0.0; 2], [0.0; 2]);
        let mut worst = 0.0f64;
        // An ulp of t ≈ 1000 s.
        let ulp = 512.0 * f64::EPSILON;
        let mut ta = first as f64 * dt;
        tb.at(&traj, ta);
        for k in first..first + 5_000 {
            let off = if k == first { 6.0 * ulp } else { 0.0 };
            let t_end = (k + 1) as f64 * dt + off;
            let h = t_end - ta;
            tb.begin_step(&traj, ta, h);
            for t in [
                ta + 0.5 * h,
                ta + (1.0 / 3.0) * h,
                t_end,
                ta + (2.0 / 3.0) * h,
            ] {
                tb.at(&traj, t);
                traj.eval(t, &mut y, &mut yd, &mut ydd);
                for i in 0..2 {
                    worst = worst
                        .max((tb.y[i] - y[i]).abs())
                        .max((tb.yd[i] - yd[i]).abs())
                        .max((tb.ydd[i] - ydd[i]).abs());
                }
            }
            tb.at(&traj, t_end);
            ta = t_end;
        }
        // At t ≈ 1000 s the direct formula's own argument ω t + φ is rounded to an ulp of
        // 1 700 (2.3e-13): allow four of them, times the largest coefficient (a ω² = 0.289).
        // Rotations for a step 6 ulps of t off, uncorrected, would drift by 6 ω ulps per step
        // (1.2e-12 for ω = 1.7), 31 of them between direct evaluations.
        let bound = 4.0 * f64::EPSILON * 2048.0 * 0.289;
        assert!(worst < bound, "worst {worst:e} against {bound:e}");
    }
}
