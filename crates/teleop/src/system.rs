//! The closed loop as one delay system for `netrobots_dde`: both arms' dynamics (4.1) under the
//! control (4.5) with (4.7), the coordinating control (4.10) and the adaptation (4.11), the
//! human and environment forces, and the quadratures the storage functionals need.
//!
//! # State
//! Per arm, at its offset: `q (n)`, `q̇ (n)`, `Θ̂ (p)`, then three quadratures
//! `W = ∫₀ᵗ Ẋᵀ K_J Ẋ`, `P = ∫₀ᵗ |Ẋ|²`, `Q = ∫₀ᵗ θ |Ẋ(θ)|² dθ`.
//!
//! # Channels
//! Each arm publishes one state channel `[X, Ẋ, W, P, Q]`; the other arm reads it through its
//! delay (T1 master → slave, T2 slave → master). Before `t = 0` (the document's `history`) it
//! holds its value at `t = 0` (`"initial_state"`, the default; `"constant_state"` is the same,
//! since `X = h(q)` and `Ẋ = J(q) q̇` depend on the state only: the arm at rest in its initial
//! state) or zero (`"zero"`). The delayed `W, P, Q` give the windowed integrals of the storage
//! functionals exactly: `∫_{t−T}^t Ẋᵀ K_J Ẋ = W(t) − W(t − T)`, plus, for `t < T`, the part
//! of the window before 0 under the same past: `(T − t) Ẋ(0)ᵀ K_J Ẋ(0)` held, nothing for
//! zero.
//!
//! # Control of arm i (one evaluation, no allocation)
//! ```text
//! e_i  = X_j(t − T_j) − X_i,  ė_i = Ẋ_j(t − T_j) − Ẋ_i                 (4.3), transmitted Ẋ
//! J⁺   = Jᵀ A,  A = (J Jᵀ)⁻¹   (J⁻¹ for a square J)
//! d/dt J⁺ = J̇ᵀ A − Jᵀ A (J̇ Jᵀ + J J̇ᵀ) A                              (ERRATA 12)
//! v_i  = J⁺ λ e_i + N ψ,   N = I − J⁺ J                                  (4.7)
//! a_i  = (d/dt J⁺) λ e_i + J⁺ λ ė_i + d/dt(N ψ)                          (4.7)
//! s_i  = q̇_i − v_i,   r_i = −λ e_i + Ẋ_i                                 (4.7), (4.8)
//! τ̄_i  = k_r r_i − K_J ė_i                                              (4.10)
//! τ_i  = Y_i(q, q̇, v, a) Θ̂_i − K_i s_i − J_iᵀ τ̄_i                       (4.5)
//! Θ̂'_i = −Γ_i Y_iᵀ s_i                                                  (4.11), ERRATA 6
//! M q̈ + C q̇ + g = τ_i + J_iᵀ F1 (master) or τ_i − J_iᵀ F2 (slave)        (4.1)
//! ```
//! `A`, `J⁺` and `d/dt J⁺` are not formed: (4.7) is evaluated as products with two vectors,
//! `v = ψ + Jᵀ u`, `a = ψ̇ + J̇ᵀ u + Jᵀ w` with `u = A (λ e − J ψ)`,
//! `w = A (λ ė − J̇ ψ − J ψ̇ − S u)`, `S = J̇ Jᵀ + J J̇ᵀ` and `A y = adj(J Jᵀ) y / det(J Jᵀ)`
//! (the same `v`, `a` as the matrix forms above, to rounding).
//!
//! A sampled arm ([`crate::sampled`]) evaluates the same body, with `τ_i` and `Θ̂'_i` replaced
//! by the values held since its last tick ([`System::sample`]).
//!
//! `d/dt(N ψ) = Ṅ ψ + N ψ̇` with `Ṅ = −(d/dt J⁺) J − J⁺ J̇` exact and `ψ̇ = (∂ψ/∂q) q̇` exact
//! ([`crate::SubTaskSet::psi_and_rate`]; for singularity avoidance the model's
//! `manipulability_gradient_at` rate, exact for planar arms, a central difference of the exact
//! gradient with `|Δq| = 1e-6` rad for others). Where
//! `det(J Jᵀ) < 1e-12`, `A` is damped (`J Jᵀ + 1e-6 I`) so nothing becomes NaN; the run is
//! stopped by the manipulability check long before (see `run`).
//!
//! # One evaluation point, one trigonometry
//! Each right-hand side evaluates each arm once ([`Arm::evaluate`]: control, tip force,
//! dynamics, adaptation and quadratures in one body) at one evaluation point: a planar arm of
//! 1–4 joints through `PlanarArm`'s `*_of` kernels, compiled for its joint count, from one
//! `PlanarPoint` (its angles' sines, cosines and rates, in stack arrays: no workspace, no
//! dispatch per quantity; the regressor enters only as `YΘ` and `Yᵀs`, summed over its
//! non-zero entries without forming `Y`, `PlanarArm::regressor_products_of`); any other model
//! through [`Robot::prepare`] and the `*_at` methods ([`Kernel`]; the same numbers either way).
//! The channel values at a new node are the ones that right-hand side computed
//! ([`System::rhs_and_outputs`]); the inner samples of a step evaluate the tip kinematics alone.
//! The arm kernels are compiled for the shapes that run (n = 1–4 joints with a planar task, the
//! Omni's 3 × 3), loops unrolled, with a run-time-size fallback; the tip forces are compiled into
//! them, and an arm's per-evaluation values live in arrays. Constant gains whose off-diagonal
//! entries are zero are applied as diagonals (`K I`, `Γ I` as one number): the dropped terms are
//! exact zeros, so the sums keep their bits. The storage functionals are not part of the
//! right-hand side: [`TeleopSystem::storage`] evaluates them at the last evaluation point (the
//! step's new node), at the steps that are recorded.

use std::sync::Arc;

use nalgebra::DMatrix;
use netrobots_dde::{ChannelId, ClockId, Delayed, Outputs, ReaderId, System};
use netrobots_dynamics::planar::PlanarPoint;
use netrobots_dynamics::trig::NearAngle;
use netrobots_dynamics::{MAX_DOF, MAX_TASK, PlanarArm, Robot, Workspace, linalg};

use crate::sampled::{Held, Sampler};
use crate::scenario::{ArmModel, Environment, HumanModel};
use crate::subtask::SubTaskSet;

/// Calls an arm kernel with its joint count `$k`, task dimension `$t` and parameter count
/// `$q` as constants (`$N`, `$M` the capacities of its stack arrays) for the shapes that run
/// (planar arms of 1–4 joints, the Omni), so the kernel (inlined) is compiled for that exact
/// size; other arms use the capacity [`MAX_DOF`] with `$k` and `$q` at run time (the task
/// dimension is always exact: 1, 2 or 3).
macro_rules! by_shape {
    ($n:expr, $m:expr, $p:expr, $N:ident, $M:ident, $k:ident, $t:ident, $q:ident => $call:expr) => {{
        match ($n, $m, $p) {
            (2, 2, 5) => {
                const $N: usize = 2;
                const $M: usize = 2;
                let ($k, $t, $q) = (2, 2, 5);
                $call
            }
            (3, 2, 9) => {
                const $N: usize = 3;
                const $M: usize = 2;
                let ($k, $t, $q) = (3, 2, 9);
                $call
            }
            (4, 2, 14) => {
                const $N: usize = 4;
                const $M: usize = 2;
                let ($k, $t, $q) = (4, 2, 14);
                $call
            }
            (1, 2, 2) => {
                const $N: usize = 1;
                const $M: usize = 2;
                let ($k, $t, $q) = (1, 2, 2);
                $call
            }
            (3, 3, 8) => {
                const $N: usize = 3;
                const $M: usize = 3;
                let ($k, $t, $q) = (3, 3, 8);
                $call
            }
            (n, 1, p) => {
                const $N: usize = MAX_DOF;
                const $M: usize = 1;
                let ($k, $t, $q) = (n, 1, p);
                $call
            }
            (n, 2, p) => {
                const $N: usize = MAX_DOF;
                const $M: usize = 2;
                let ($k, $t, $q) = (n, 2, p);
                $call
            }
            (n, _, p) => {
                const $N: usize = MAX_DOF;
                const $M: usize = MAX_TASK;
                let ($k, $t, $q) = (n, MAX_TASK, p);
                $call
            }
        }
    }};
}

/// Which components of a published channel `[X, Ẋ, W, P, Q]` (task dimension `nt`) a packet
/// link's receiver reads as zero once the packet in use has expired (`hold = "zero"`): the
/// velocity `Ẋ` of (4.3)'s `ė` and (4.10)'s `K_J ė`; the position `X` of (4.3)'s `e` and the
/// storage's running integrals `W, P, Q` keep the packet's value (docs/scenario.md).
pub(crate) fn zero_on_expiry(nt: usize) -> Vec<bool> {
    (0..2 * nt + 3).map(|k| (nt..2 * nt).contains(&k)).collect()
}

/// A constant gain matrix (`K_i`, `Γ_i`, `Γ_i⁻¹`, `K_J`): one number `k` for `k I`, its diagonal
/// when every off-diagonal entry is zero, else all of it (column-major). The diagonal's products
/// and sums are the dense ones without their exact-zero terms, so all three give the same values.
#[derive(Debug, Clone)]
pub(crate) enum Gain {
    Scalar(f64),
    Diagonal(Vec<f64>),
    Dense { n: usize, a: Vec<f64> },
}

impl Gain {
    pub(crate) fn new(g: &DMatrix<f64>) -> Self {
        let n = g.nrows();
        let diagonal = (0..n).all(|i| (0..n).all(|j| i == j || g[(i, j)] == 0.0));
        if diagonal && n > 0 && (0..n).all(|i| g[(i, i)] == g[(0, 0)]) {
            Self::Scalar(g[(0, 0)])
        } else if diagonal {
            Self::Diagonal((0..n).map(|i| g[(i, i)]).collect())
        } else {
            Self::Dense {
                n,
                a: g.as_slice().to_vec(),
            }
        }
    }

    /// `out = G x` (each row summed in `j`'s order).
    #[inline(always)]
    fn mul_into(&self, x: &[f64], out: &mut [f64]) {
        match self {
            Self::Scalar(k) => {
                for (o, x) in out.iter_mut().zip(x) {
                    *o = k * x;
                }
            }
            Self::Diagonal(d) => {
                let len = out.len();
                let (d, x) = (&d[..len], &x[..len]);
                for i in 0..len {
                    out[i] = d[i] * x[i];
                }
            }
            Self::Dense { n, a } => {
                for (i, o) in out.iter_mut().enumerate().take(*n) {
                    *o = (0..*n).map(|j| a[i + j * n] * x[j]).sum();
                }
            }
        }
    }

    /// `t −= G x`, subtracting term by term.
    #[inline(always)]
    fn sub_from(&self, x: &[f64], t: &mut [f64]) {
        match self {
            Self::Scalar(k) => {
                for (t, x) in t.iter_mut().zip(x) {
                    *t -= k * x;
                }
            }
            Self::Diagonal(d) => {
                let len = t.len();
                let (d, x) = (&d[..len], &x[..len]);
                for i in 0..len {
                    t[i] -= d[i] * x[i];
                }
            }
            Self::Dense { n, a } => {
                for (i, ti) in t.iter_mut().enumerate().take(*n) {
                    for j in 0..*n {
                        *ti -= a[i + j * n] * x[j];
                    }
                }
            }
        }
    }

    /// `xᵀ G x = Σ_k Σ_l x_k G_kl x_l`.
    #[inline(always)]
    fn quad(&self, x: &[f64]) -> f64 {
        let mut s = 0.0;
        match self {
            Self::Scalar(g) => {
                for x in x {
                    s += x * g * x;
                }
            }
            Self::Diagonal(d) => {
                let d = &d[..x.len()];
                for k in 0..x.len() {
                    s += x[k] * d[k] * x[k];
                }
            }
            Self::Dense { n, a } => {
                for k in 0..*n {
                    for l in 0..*n {
                        s += x[k] * a[k + l * n] * x[l];
                    }
                }
            }
        }
        s
    }
}

/// Calls a planar kernel with the arm's joint count as the constant `$N` (one to four joints:
/// the sizes [`Kernel::Planar`] holds).
macro_rules! by_joints {
    ($n:expr, $N:ident => $call:expr) => {{
        match $n {
            1 => {
                const $N: usize = 1;
                $call
            }
            2 => {
                const $N: usize = 2;
                $call
            }
            3 => {
                const $N: usize = 3;
                $call
            }
            4 => {
                const $N: usize = 4;
                $call
            }
            n => unreachable!("Kernel::Planar holds arms of 1 to 4 joints, not {n}"),
        }
    }};
}

/// How the right-hand side evaluates an arm's model: a planar arm of one to four joints
/// through [`PlanarArm`]'s `*_of` kernels compiled for its joint count (one trigonometry per
/// evaluation point, everything in stack arrays), any other model through [`Robot::prepare`]
/// and the `*_at` methods with a workspace. Both give the same numbers.
#[derive(Debug)]
pub(crate) enum Kernel {
    /// The arm and its absolute angles' bases ([`PlanarArm::point_near`]).
    Planar {
        arm: Arc<PlanarArm>,
        near: [NearAngle; 4],
    },
    General {
        robot: Arc<dyn Robot>,
        ws: Workspace,
    },
}

impl Kernel {
    pub(crate) fn new(model: &ArmModel) -> Self {
        match model {
            ArmModel::Planar(arm) if arm.dof() <= 4 => Self::Planar {
                arm: arm.clone(),
                near: [NearAngle::new(); 4],
            },
            _ => {
                let robot = model.to_robot();
                let ws = Workspace::new(&*robot);
                Self::General { robot, ws }
            }
        }
    }
}

/// What the control reads of an arm's model at one evaluation point (`n` joints in arrays of
/// capacity `N`, task dimension `M`).
trait AtPoint<const N: usize, const M: usize> {
    /// The tip (base excluded), `J` and `J̇`, column `i` of each in entry `i`.
    fn tip_kinematics(&self, tip: &mut [f64; M], j: &mut [[f64; M]; N], jd: &mut [[f64; M]; N]);
    /// `Y Θ` (returned) and `Yᵀ s` (into `ys`, p entries) for `Y = Y(q, q̇, v, a)` (`y`:
    /// scratch for it, n × p, where the model forms it).
    fn regressor_products(
        &self,
        v: &[f64; N],
        a: &[f64; N],
        theta: &[f64],
        s: &[f64; N],
        y: &mut [f64],
        ys: &mut [f64],
    ) -> [f64; N];
    /// `q̈` of (4.1) under the joint torques `tau` into `qdd` (n entries).
    fn forward_dynamics(&mut self, tau: &[f64; N], qdd: &mut [f64]);
}

/// A planar arm of exactly `N` joints at one point.
struct PlanarAt<'a, const N: usize> {
    arm: &'a PlanarArm,
    at: PlanarPoint<N>,
}

impl<const N: usize> AtPoint<N, 2> for PlanarAt<'_, N> {
    #[inline(always)]
    fn tip_kinematics(&self, tip: &mut [f64; 2], j: &mut [[f64; 2]; N], jd: &mut [[f64; 2]; N]) {
        *tip = self.arm.tip_of(&self.at);
        *j = self.arm.jacobian_of(&self.at);
        *jd = self.arm.jacobian_dot_of(&self.at);
    }
    /// Without forming `Y` ([`PlanarArm::regressor_products_of`]).
    #[inline(always)]
    fn regressor_products(
        &self,
        v: &[f64; N],
        a: &[f64; N],
        theta: &[f64],
        s: &[f64; N],
        _y: &mut [f64],
        ys: &mut [f64],
    ) -> [f64; N] {
        self.arm.regressor_products_of(&self.at, v, a, theta, s, ys)
    }
    #[inline(always)]
    fn forward_dynamics(&mut self, tau: &[f64; N], qdd: &mut [f64]) {
        qdd[..N].copy_from_slice(&self.arm.forward_dynamics_of(&self.at, tau));
    }
}

/// Any model at the point its workspace was prepared at (`n` joints, task dimension `m`).
struct GeneralAt<'a> {
    robot: &'a dyn Robot,
    ws: &'a mut Workspace,
    n: usize,
    m: usize,
}

impl<const N: usize, const M: usize> AtPoint<N, M> for GeneralAt<'_> {
    #[inline(always)]
    fn tip_kinematics(&self, tip: &mut [f64; M], j: &mut [[f64; M]; N], jd: &mut [[f64; M]; N]) {
        let (n, m) = (self.n, self.m);
        self.robot.tip_kinematics_at(
            &*self.ws,
            &mut tip[..m],
            &mut j.as_flattened_mut()[..m * n],
            Some(&mut jd.as_flattened_mut()[..m * n]),
        );
    }
    /// `Y` formed, then the dense products.
    #[inline(always)]
    fn regressor_products(
        &self,
        v: &[f64; N],
        a: &[f64; N],
        theta: &[f64],
        s: &[f64; N],
        y: &mut [f64],
        ys: &mut [f64],
    ) -> [f64; N] {
        let n = self.n;
        self.robot.regressor_at(&*self.ws, &v[..n], &a[..n], y);
        let mut yt = [0.0; N];
        for (col, th_c) in y.chunks_exact(n).zip(theta) {
            for i in 0..n {
                yt[i] += col[i] * th_c;
            }
        }
        for (c, ys) in ys.iter_mut().enumerate() {
            *ys = (0..n).map(|i| y[i + c * n] * s[i]).sum();
        }
        yt
    }
    #[inline(always)]
    fn forward_dynamics(&mut self, tau: &[f64; N], qdd: &mut [f64]) {
        let n = self.n;
        self.robot
            .forward_dynamics_at(self.ws, &tau[..n], &mut qdd[..n]);
    }
}

/// The task-space gains shared by both arms: `λ` of (4.7), `k_r` and `K_J` of (4.10).
#[derive(Debug)]
pub(crate) struct Coupling {
    pub lambda: f64,
    pub k_r: f64,
    pub k_j: Gain,
}

/// One arm: its constants and the values of its last evaluation.
#[derive(Debug)]
pub(crate) struct Arm {
    pub robot: Arc<dyn Robot>,
    pub n: usize,
    pub nt: usize,
    pub p: usize,
    pub base: Vec<f64>,
    k_s: Gain,
    gamma: Option<Gain>,
    gamma_inv: Option<Gain>,
    pub theta_true: Vec<f64>,
    pub subtasks: SubTaskSet,
    /// Offset of `q` in the state.
    pub off: usize,
    /// `Ẋ(0)` (the channel's history before 0).
    pub xd0: Vec<f64>,
    // the values of the last evaluation (recorded, and read by the storage), in arrays whose
    // first `nt` (task space) or `n` (joints) entries are used: no heap reads in the step
    pub x_tip: [f64; MAX_TASK],
    pub xd: [f64; MAX_TASK],
    pub e: [f64; MAX_TASK],
    pub ed: [f64; MAX_TASK],
    pub r: [f64; MAX_TASK],
    psi: Vec<f64>,
    psid: Vec<f64>,
    pub s: [f64; MAX_DOF],
    pub tau: [f64; MAX_DOF],
    /// `Y` (n × p, column-major).
    y: Vec<f64>,
    tmp_p: Vec<f64>,
    mm: Vec<f64>,
    pub manip: f64,
    pub damped: bool,
    /// A sampled arm's torque and Θ̂' held since its last tick ([`crate::sampled`]); None:
    /// the continuous law.
    pub held: Option<Held>,
}

impl Arm {
    pub(crate) fn new(
        robot: Arc<dyn Robot>,
        base: Vec<f64>,
        k_s: DMatrix<f64>,
        gamma: Option<DMatrix<f64>>,
        subtasks: SubTaskSet,
        off: usize,
    ) -> Self {
        let (n, nt, p) = (robot.dof(), robot.task_dim(), robot.n_params());
        let gamma_inv = gamma.as_ref().and_then(|g| g.clone().try_inverse());
        let mut theta_true = vec![0.0; p];
        robot.params(&mut theta_true);
        Self {
            n,
            nt,
            p,
            base,
            k_s: Gain::new(&k_s),
            gamma: gamma.as_ref().map(Gain::new),
            gamma_inv: gamma_inv.as_ref().map(Gain::new),
            theta_true,
            subtasks,
            off,
            xd0: vec![0.0; nt],
            x_tip: [0.0; MAX_TASK],
            xd: [0.0; MAX_TASK],
            e: [0.0; MAX_TASK],
            ed: [0.0; MAX_TASK],
            r: [0.0; MAX_TASK],
            psi: vec![0.0; n],
            psid: vec![0.0; n],
            s: [0.0; MAX_DOF],
            tau: [0.0; MAX_DOF],
            y: vec![0.0; n * p],
            tmp_p: vec![0.0; p],
            mm: vec![0.0; n * n],
            manip: 0.0,
            damped: false,
            held: None,
            robot,
        }
    }

    /// Length of this arm's block of the state.
    pub(crate) fn state_len(&self) -> usize {
        2 * self.n + self.p + 3
    }

    /// Offset of the quadratures `W, P, Q`.
    pub(crate) fn quad_off(&self) -> usize {
        self.off + 2 * self.n + self.p
    }

    /// Writes the published channel `[X, Ẋ, W, P, Q]` for state `x` (tip kinematics alone).
    pub(crate) fn publish(&self, kernel: &mut Kernel, x: &[f64], out: &mut [f64]) {
        let (n, nt) = (self.n, self.nt);
        match kernel {
            Kernel::Planar { arm, near } => by_joints!(n, N => {
                // The arm's block in one slice: q, q̇ and W, P, Q at constant offsets.
                let p = PlanarArm::param_count(N);
                debug_assert_eq!(p, self.p);
                let block = &x[self.off..self.off + 2 * N + p + 3];
                let (q, qd) = (&block[..N], &block[N..2 * N]);
                let at = arm.point_near::<N>(q, qd, near);
                let (tip, jac) = (arm.tip_of(&at), arm.jacobian_of(&at));
                let (base, out) = (&self.base[..2], &mut out[..7]);
                for k in 0..2 {
                    out[k] = base[k] + tip[k];
                    out[2 + k] = (0..N).map(|i| jac[i][k] * qd[i]).sum();
                }
                out[4..].copy_from_slice(&block[2 * N + p..]);
            }),
            Kernel::General { robot, ws } => {
                let q = &x[self.off..self.off + n];
                let qd = &x[self.off + n..self.off + 2 * n];
                let mut tip = [0.0; MAX_TASK];
                let mut jac = [0.0; MAX_TASK * MAX_DOF];
                robot.prepare(q, qd, ws);
                robot.tip_kinematics_at(ws, &mut tip[..nt], &mut jac[..nt * n], None);
                for k in 0..nt {
                    out[k] = self.base[k] + tip[k];
                    out[nt + k] = (0..n).map(|i| jac[k + i * nt] * qd[i]).sum();
                }
                let qo = self.quad_off();
                out[2 * nt..2 * nt + 3].copy_from_slice(&x[qo..qo + 3]);
            }
        }
    }

    /// The published channel at the point of the last [`Arm::evaluate`] (state `x`): its own
    /// tip and tip velocity, the values [`Arm::publish`] computes there.
    pub(crate) fn publish_last(&self, x: &[f64], out: &mut [f64]) {
        let nt = self.nt;
        out[..nt].copy_from_slice(&self.x_tip[..nt]);
        out[nt..2 * nt].copy_from_slice(&self.xd[..nt]);
        let qo = self.quad_off();
        out[2 * nt..2 * nt + 3].copy_from_slice(&x[qo..qo + 3]);
    }

    /// One evaluation of this arm for state `x` and the received `[X_j, Ẋ_j, …]` (`remote`):
    /// the control (4.3)–(4.10), then the tip force of `force` from the values just computed
    /// (what enters (4.1) as `J_iᵀ f`: `F1` for the master, `−F2` for the slave), then the
    /// dynamics (4.1), the adaptation (4.11) and the quadratures into this arm's block of
    /// `dxdt`. Returns the tip force.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn evaluate(
        &mut self,
        kernel: &mut Kernel,
        t: f64,
        x: &[f64],
        remote: &[f64],
        c: &Coupling,
        force: TipForce<'_>,
        dxdt: &mut [f64],
    ) -> [f64; MAX_TASK] {
        let (n, off) = (self.n, self.off);
        match kernel {
            Kernel::Planar { arm, near } => by_joints!(n, N => {
                let qqd = &x[off..off + 2 * N];
                let at = arm.point_near::<N>(&qqd[..N], &qqd[N..], near);
                let mut at = PlanarAt { arm, at };
                let p = PlanarArm::param_count(N);
                self.evaluate_k::<N, 2, _>(&mut at, N, 2, p, t, x, remote, c, force, dxdt)
            }),
            Kernel::General { robot, ws } => {
                robot.prepare(&x[off..off + n], &x[off + n..off + 2 * n], ws);
                let (m, robot) = (self.nt, &**robot);
                let mut at = GeneralAt { robot, ws, n, m };
                by_shape!(n, m, self.p, N, M, n, m, p => {
                    self.evaluate_k::<N, M, _>(&mut at, n, m, p, t, x, remote, c, force, dxdt)
                })
            }
        }
    }

    /// [`Arm::evaluate`] for `n` joints and task dimension `m` (capacities `N`, `M`), the model
    /// at the point in `at`.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn evaluate_k<const N: usize, const M: usize, K: AtPoint<N, M>>(
        &mut self,
        at: &mut K,
        n: usize,
        m: usize,
        p: usize,
        t: f64,
        x: &[f64],
        remote: &[f64],
        c: &Coupling,
        force: TipForce<'_>,
        dxdt: &mut [f64],
    ) -> [f64; MAX_TASK] {
        let (lambda, k_r, k_j) = (c.lambda, c.k_r, &c.k_j);
        let off = self.off;
        let block = &x[off..off + 2 * n + p];
        let (q, qd, th) = (&block[..n], &block[n..2 * n], &block[2 * n..]);
        let (remote, base) = (&remote[..2 * m], &self.base[..m]);
        // J and J̇ as columns: j[i] is column i. The vectors live in local arrays (registers,
        // once unrolled); what the recording, the forces and the storage read is written to
        // the fields at the end of the control.
        let mut j = [[0.0; M]; N];
        let mut jd = [[0.0; M]; N];
        let mut x_tip = [0.0; M];
        at.tip_kinematics(&mut x_tip, &mut j, &mut jd);
        let mut xd = [0.0; M];
        for k in 0..m {
            x_tip[k] += base[k];
            xd[k] = (0..n).map(|i| j[i][k] * qd[i]).sum();
        }
        // A = (J Jᵀ)⁻¹ through the adjugate (nt ≤ 3).
        let mut aa = [[0.0; MAX_TASK]; MAX_TASK];
        for r in 0..m {
            for s in r..m {
                let v: f64 = (0..n).map(|i| j[i][r] * j[i][s]).sum();
                aa[r][s] = v;
                aa[s][r] = v;
            }
        }
        let det = linalg::det_small(&aa, m);
        self.manip = det.max(0.0).sqrt();
        self.damped = det.is_nan() || det <= 1e-12;
        let mut det2 = det;
        if self.damped {
            for k in 0..m {
                aa[k][k] += 1e-6;
            }
            det2 = linalg::det_small(&aa, m);
        }
        // The adjugate of `linalg::adjugate_small`, written out for a planar task.
        let adj = if m == 2 {
            let mut adj = [[0.0; MAX_TASK]; MAX_TASK];
            adj[0][0] = aa[1][1];
            adj[0][1] = -aa[0][1];
            adj[1][0] = -aa[1][0];
            adj[1][1] = aa[0][0];
            adj
        } else {
            linalg::adjugate_small(&aa, m)
        };
        // A applied to a vector: `A y = adj y / det` (A itself, J⁺ and d/dt J⁺ are never formed).
        let inv = |y: &[f64; M]| -> [f64; M] {
            let mut o = [0.0; M];
            for k in 0..m {
                o[k] = (0..m).map(|l| adj[k][l] * y[l]).sum::<f64>() / det2;
            }
            o
        };
        // S = J̇Jᵀ + JJ̇ᵀ, the middle of d/dt J⁺ = J̇ᵀA − JᵀA S A (ERRATA 12).
        let mut b = [[0.0; M]; M];
        for k in 0..m {
            for l in 0..m {
                b[k][l] = (0..n).map(|i| jd[i][k] * j[i][l]).sum();
            }
        }
        let mut sm = [[0.0; M]; M];
        for k in 0..m {
            for l in k..m {
                sm[k][l] = b[k][l] + b[l][k];
                sm[l][k] = sm[k][l];
            }
        }
        // (4.3), (4.8), (4.10).
        let (mut e, mut ed, mut r) = ([0.0; M], [0.0; M], [0.0; M]);
        for k in 0..m {
            e[k] = remote[k] - x_tip[k];
            ed[k] = remote[m + k] - xd[k];
            r[k] = -lambda * e[k] + xd[k];
        }
        let mut kjed = [0.0; M];
        k_j.mul_into(&ed[..m], &mut kjed[..m]);
        let mut taubar = [0.0; M];
        for k in 0..m {
            taubar[k] = k_r * r[k] - kjed[k];
        }
        // (4.7) by products with vectors: J⁺ y = Jᵀ (A y), (d/dt J⁺) y = J̇ᵀ (A y) − Jᵀ A S (A y),
        // and with the sub-task's N ψ = ψ − J⁺ J ψ, d/dt(N ψ) = ψ̇ − (d/dt J⁺) J ψ − J⁺ (J̇ ψ + J ψ̇):
        //   v = ψ + Jᵀ u,          u = A (λ e − J ψ),
        //   a = ψ̇ + J̇ᵀ u + Jᵀ w,   w = A (λ ė − J̇ ψ − J ψ̇ − S u).
        let (mut yv, mut ya) = ([0.0; M], [0.0; M]);
        for k in 0..m {
            yv[k] = lambda * e[k];
            ya[k] = lambda * ed[k];
        }
        let subtasks = !self.subtasks.is_empty();
        if subtasks {
            let (psi, psid) = (&mut self.psi[..n], &mut self.psid[..n]);
            self.subtasks.psi_and_rate(&*self.robot, q, qd, psi, psid);
            for k in 0..m {
                for i in 0..n {
                    yv[k] -= j[i][k] * psi[i];
                    ya[k] -= jd[i][k] * psi[i] + j[i][k] * psid[i];
                }
            }
        }
        let u = inv(&yv);
        for k in 0..m {
            ya[k] -= (0..m).map(|l| sm[k][l] * u[l]).sum::<f64>();
        }
        let w = inv(&ya);
        let (mut v, mut a) = ([0.0; N], [0.0; N]);
        for i in 0..n {
            v[i] = (0..m).map(|k| j[i][k] * u[k]).sum();
            a[i] = (0..m).map(|k| jd[i][k] * u[k] + j[i][k] * w[k]).sum();
        }
        if subtasks {
            let (psi, psid) = (&self.psi[..n], &self.psid[..n]);
            for i in 0..n {
                v[i] += psi[i];
                a[i] += psid[i];
            }
        }
        let mut s = [0.0; N];
        for i in 0..n {
            s[i] = qd[i] - v[i];
        }
        // (4.5), and Yᵀ s of (4.11).
        // (`y` has n p entries, `tmp_p` p: no slicing)
        let (y, ys) = (&mut self.y[..], &mut self.tmp_p[..]);
        let mut tq = at.regressor_products(&v, &a, th, &s, y, ys);
        self.k_s.sub_from(&s[..n], &mut tq[..n]);
        let mut tau = [0.0; N];
        for i in 0..n {
            let mut ti = tq[i];
            for k in 0..m {
                ti -= j[i][k] * taubar[k];
            }
            tau[i] = ti;
        }
        if let Some(h) = &self.held {
            // Sampled: the torque of the last tick, held.
            tau[..n].copy_from_slice(&h.tau[..n]);
        }
        self.x_tip[..m].copy_from_slice(&x_tip[..m]);
        self.xd[..m].copy_from_slice(&xd[..m]);
        self.e[..m].copy_from_slice(&e[..m]);
        self.ed[..m].copy_from_slice(&ed[..m]);
        self.r[..m].copy_from_slice(&r[..m]);
        self.s[..n].copy_from_slice(&s[..n]);
        self.tau[..n].copy_from_slice(&tau[..n]);
        // The tip force, then (4.1): M q̈ + C q̇ + g = τ + Jᵀ f.
        let tip = Tip {
            x: &x_tip[..m],
            xd: &xd[..m],
            r: &r[..m],
        };
        let f = force.at(t, tip);
        let f_tip = &f[..m];
        let mut tau_tot = tau;
        if !force.is_none() {
            for i in 0..n {
                tau_tot[i] += (0..m).map(|k| j[i][k] * f_tip[k]).sum::<f64>();
            }
        }
        let out = &mut dxdt[off..off + 2 * n + p + 3];
        out[..n].copy_from_slice(qd);
        at.forward_dynamics(&tau_tot, &mut out[n..2 * n]);
        let th_d = &mut out[2 * n..2 * n + p];
        // (4.11): Θ̂' = −Γ Yᵀ s.
        let ys = &self.tmp_p[..p];
        match (&self.held, &self.gamma) {
            // Sampled: the rate of the last tick, held (forward Euler, `crate::sampled`).
            (Some(h), _) => th_d.copy_from_slice(&h.theta_rate[..p]),
            (None, Some(Gain::Scalar(g))) => {
                for c in 0..p {
                    th_d[c] = -(g * ys[c]);
                }
            }
            (None, Some(Gain::Diagonal(d))) => {
                let d = &d[..p];
                for c in 0..p {
                    th_d[c] = -(d[c] * ys[c]);
                }
            }
            (None, Some(g)) => {
                g.mul_into(ys, th_d);
                for o in th_d.iter_mut() {
                    *o = -*o;
                }
            }
            (None, None) => th_d.fill(0.0),
        }
        // The quadratures W, P, Q.
        let mut pk = 0.0;
        for k in 0..m {
            pk += xd[k] * xd[k];
        }
        let quad = &mut out[2 * n + p..];
        quad[0] = k_j.quad(&xd[..m]);
        quad[1] = pk;
        quad[2] = t * pk;
        f
    }

    /// `sᵀ M s` and `Θ̃ᵀ Γ⁻¹ Θ̃` (0 without adaptation) at state `x`, the point of the last
    /// [`Arm::evaluate`] (whose `s` it uses).
    pub(crate) fn energy_terms(&mut self, kernel: &mut Kernel, x: &[f64]) -> (f64, f64) {
        let (n, p, off) = (self.n, self.p, self.off);
        let (q, qd) = (&x[off..off + n], &x[off + n..off + 2 * n]);
        let mm = &mut self.mm[..n * n];
        match kernel {
            Kernel::Planar { arm, .. } => by_joints!(n, N => {
                let m = arm.mass_matrix_of(&arm.point_of::<N>(q, qd));
                mm.copy_from_slice(m.as_flattened());
            }),
            Kernel::General { robot, ws } => {
                robot.prepare(q, qd, ws);
                robot.mass_matrix_at(ws, mm);
            }
        }
        let s = &self.s[..n];
        let mut sms = 0.0;
        for i in 0..n {
            for c in 0..n {
                sms += s[i] * mm[i + c * n] * s[c];
            }
        }
        let mut tt = 0.0;
        if let Some(gi) = &self.gamma_inv {
            let th = &x[off + 2 * n..off + 2 * n + p];
            let (dt, truth) = (&mut self.tmp_p[..p], &self.theta_true[..p]);
            for a in 0..p {
                dt[a] = th[a] - truth[a];
            }
            tt = gi.quad(dt);
        }
        (sms, tt)
    }
}

/// Per-evaluation values that are not per-arm.
#[derive(Debug, Clone, Default)]
pub(crate) struct Diag {
    pub f1: [f64; MAX_TASK],
    pub f2: [f64; MAX_TASK],
    /// Storage of Theorem 4.1, 4.2, 4.3 (at the point of [`TeleopSystem::storage`]).
    pub v: [f64; 3],
}

/// The closed loop (see the module docs).
#[derive(Debug)]
pub(crate) struct TeleopSystem {
    pub arms: [Arm; 2],
    pub kernels: [Kernel; 2],
    pub coupling: Coupling,
    pub human: HumanModel,
    pub environment: Environment,
    pub ch: [ChannelId; 2],
    /// `rd[0]`: the master's reader of the slave channel (T2); `rd[1]`: the slave's reader of
    /// the master channel (T1).
    pub rd: [ReaderId; 2],
    pub remote: [Vec<f64>; 2],
    pub state_dim: usize,
    pub diag: Diag,
    /// Whether the channels read zero before `t = 0` (`history = "zero"`; else `Ẋ(0)` held).
    pub zero_past: bool,
    /// `t` and `[T1(t), T2(t)]` of the last right-hand side (what the storage reads).
    pub last_t: f64,
    pub last_delays: [f64; 2],
    /// The arms' clocks and laws when sampled ([`crate::sampled`]).
    pub sampler: Sampler,
}

/// The force model at an arm's tip.
#[derive(Debug, Clone, Copy)]
pub(crate) enum TipForce<'a> {
    /// The master's: the human operator, `F1`.
    Human(&'a HumanModel),
    /// The slave's: the environment, `F2` (entering (4.1) as `−F2`).
    Environment(&'a Environment),
}

/// What a tip force reads of its arm's evaluation (task space, one entry per task dimension):
/// the tip `X`, its velocity `Ẋ` and `r` of (4.8).
#[derive(Debug, Clone, Copy)]
struct Tip<'a> {
    x: &'a [f64],
    xd: &'a [f64],
    r: &'a [f64],
}

impl TipForce<'_> {
    /// Whether the model exerts no force at all (`HumanModel::None`, free space): then `J_iᵀ f`
    /// is not formed (it would add zeros to `τ_i`).
    #[inline(always)]
    fn is_none(self) -> bool {
        matches!(
            self,
            Self::Human(HumanModel::None) | Self::Environment(Environment::FreeSpace)
        )
    }

    /// The force entering (4.1) as `J_iᵀ f` at time `t` for the values of an arm's evaluation
    /// (compiled into the evaluation, for its task dimension).
    #[inline(always)]
    fn at(self, t: f64, tip: Tip<'_>) -> [f64; MAX_TASK] {
        match self {
            Self::Human(h) => human_force(h, t, tip),
            Self::Environment(e) => environment_force(e, tip).map(|f| -f),
        }
    }
}

/// `F1` of (4.1): the human's force on the master's tip `m` at time `t`.
#[inline(always)]
fn human_force(human: &HumanModel, t: f64, m: Tip<'_>) -> [f64; MAX_TASK] {
    let nt = m.x.len();
    let mut out = [0.0; MAX_TASK];
    match human {
        HumanModel::None => {}
        HumanModel::Damping { k_d } => {
            for k in 0..nt {
                out[k] = -k_d * m.xd[k];
            }
        }
        HumanModel::SpringDamper {
            stiffness_n_per_m,
            damping_ns_per_m,
            schedule,
        } => {
            if let Some(sp) = schedule
                .iter()
                .find(|s| s.start_secs <= t && t < s.end_secs)
            {
                for k in 0..nt {
                    out[k] =
                        stiffness_n_per_m * (sp.target_m[k] - m.x[k]) - damping_ns_per_m * m.xd[k];
                }
            }
        }
        HumanModel::NonPassive { k_f_n, k_h } => {
            for k in 0..nt {
                out[k] = k_f_n[k] - k_h * m.r[k];
            }
        }
        HumanModel::Trace(tr) => tr.eval(t, &mut out[..nt]),
    }
    out
}

/// `F2` of (4.1): the force the slave's tip `s` exerts on the environment.
#[inline(always)]
fn environment_force(environment: &Environment, s: Tip<'_>) -> [f64; MAX_TASK] {
    let nt = s.x.len();
    let mut out = [0.0; MAX_TASK];
    match environment {
        Environment::FreeSpace => {}
        Environment::Passive { k_e } => {
            for k in 0..nt {
                out[k] = k_e * s.r[k];
            }
        }
        Environment::Walls(walls) => {
            for w in walls {
                let mut pen = 0.0;
                let mut vn = 0.0;
                for k in 0..nt {
                    pen -= (s.x[k] - w.point_m[k]) * w.normal[k];
                    vn += s.xd[k] * w.normal[k];
                }
                if pen > 0.0 {
                    let f = w.stiffness_n_per_m * pen - w.damping_ns_per_m * vn;
                    for k in 0..nt {
                        // the wall pushes the slave with f n; F2 = −(that).
                        out[k] -= f * w.normal[k];
                    }
                }
            }
        }
    }
    out
}

impl TeleopSystem {
    /// The storage functionals of Theorems 4.1–4.3 into `diag.v`, at state `x`: the point of
    /// the last right-hand side (its `s`, `e`, received channels and delays).
    pub(crate) fn storage(&mut self, x: &[f64]) {
        let (lambda, k_r, t) = (self.coupling.lambda, self.coupling.k_r, self.last_t);
        let k_j = &self.coupling.k_j;
        let nt = self.arms[0].nt;
        // Arm i's own channel delayed by T_i sits in the other arm's received buffer.
        let delays = self.last_delays;
        let mut v41 = 0.0;
        let mut v43 = 0.0;
        let mut v43_extra = 0.0;
        for i in 0..2 {
            let other = 1 - i;
            let ti = delays[i];
            let (mut sms, mut tt) = self.arms[i].energy_terms(&mut self.kernels[i], x);
            if self.sampler.is_external(i) {
                // A law given at run time: its s and Θ̂ are its own (crate::sampled).
                (sms, tt) = (f64::NAN, f64::NAN);
            }
            let a = &self.arms[i];
            let qo = a.quad_off();
            let (w, pp, qq) = (x[qo], x[qo + 1], x[qo + 2]);
            let rem = &self.remote[other];
            let (wd, pd, qdl) = (rem[2 * nt], rem[2 * nt + 1], rem[2 * nt + 2]);
            let eke = k_j.quad(&a.e[..nt]);
            let x0k = k_j.quad(&a.xd0);
            let mut x0p = 0.0;
            for k in 0..nt {
                x0p += a.xd0[k] * a.xd0[k];
            }
            // Length of the window's part before t = 0 (nothing in it for a zero past).
            let pre = if self.zero_past {
                0.0
            } else {
                (ti - t).max(0.0)
            };
            let int_kj = (w - wd) + pre * x0k;
            // ∫_{t−T}^t (θ − t + T)|Ẋ|² dθ = (Q(t) − Q(t−T)) − (t − T)(P(t) − P(t−T)) (+ history).
            let int_w = (qq - qdl) - (t - ti) * (pp - pd) + 0.5 * pre * pre * x0p;
            v41 += 0.5 * (sms + tt + lambda * eke + int_kj);
            v43 += 0.5 * (sms + lambda * eke + int_kj);
            // Theorem 4.3's weighted integral enters with λ k_r (not ½ λ k_r): that is what its
            // derivative (4.33) needs.
            v43_extra += lambda * k_r * int_w;
        }
        let mut d12 = 0.0;
        for k in 0..nt {
            let d = self.arms[0].x_tip[k] - self.arms[1].x_tip[k];
            d12 += d * d;
        }
        self.diag.v = [
            v41,
            v41 + lambda * k_r * d12,
            v43 + v43_extra + lambda * k_r * d12,
        ];
    }
}

impl System for TeleopSystem {
    fn state_dim(&self) -> usize {
        self.state_dim
    }

    fn rhs(&mut self, t: f64, x: &[f64], delayed: &Delayed<'_>, dxdt: &mut [f64]) {
        delayed.read_into(self.rd[0], &mut self.remote[0]);
        delayed.read_into(self.rd[1], &mut self.remote[1]);
        let [m, s] = &mut self.arms;
        let [km, ks] = &mut self.kernels;
        let c = &self.coupling;
        let human = TipForce::Human(&self.human);
        let f1 = m.evaluate(km, t, x, &self.remote[0], c, human, dxdt);
        let environment = TipForce::Environment(&self.environment);
        let mf2 = s.evaluate(ks, t, x, &self.remote[1], c, environment, dxdt);
        self.diag.f1 = f1;
        self.diag.f2 = mf2.map(|f| -f);
        self.last_t = t;
        self.last_delays = [
            delayed.delay_secs(self.rd[1]),
            delayed.delay_secs(self.rd[0]),
        ];
    }

    fn outputs(&mut self, _t: f64, x: &[f64], _delayed: &Delayed<'_>, out: &mut Outputs<'_>) {
        for i in 0..2 {
            let c = self.ch[i];
            if out.wants(c) {
                let dst = out.channel_mut(c);
                if !dst.is_empty() {
                    self.arms[i].publish(&mut self.kernels[i], x, dst);
                }
            }
        }
    }

    /// The channels `[X, Ẋ, W, P, Q]` are the arm's own state and tip kinematics.
    fn outputs_free_of_delays(&self) -> bool {
        true
    }

    /// A sampled arm's tick ([`crate::sampled`]).
    fn sample(
        &mut self,
        clock: ClockId,
        t_secs: f64,
        x: &[f64],
        delayed: &Delayed<'_>,
    ) -> std::ops::ControlFlow<()> {
        self.sample_arm(clock, t_secs, x, delayed)
    }

    /// The right-hand side, then the channels from the tips and tip velocities it computed.
    fn rhs_and_outputs(
        &mut self,
        t: f64,
        x: &[f64],
        delayed: &Delayed<'_>,
        dxdt: &mut [f64],
        out: &mut Outputs<'_>,
    ) {
        self.rhs(t, x, delayed, dxdt);
        for i in 0..2 {
            let dst = out.channel_mut(self.ch[i]);
            if !dst.is_empty() {
                self.arms[i].publish_last(x, dst);
            }
        }
    }
}
