//! The agents that run most as one body per stage: a continuous joint-space controller
//! (2.3)–(2.6) or a task-space one (3.3)–(3.7) with (3.17) (m = 2, sub-task none, a joint
//! target or det(JJᵀ)) on a planar arm of `N` = 1–4 joints and `P = N (N + 1)/2 + N`
//! parameters, without a human torque or its own reference, in a network without clocks
//! (on one thread, or on rayon's threads from the received outputs gathered in order first:
//! [`Agent::fused_plant_received`]). The tracking signals, the task kinematics, the coupling, the
//! regressor, the torque, the plant and the adaptation run from stack arrays through the arm's
//! kernels for its exact joint count ([`PlanarArm`]'s `*_of` methods): no workspace, no `dyn`
//! call and no slice bookkeeping per quantity.
//!
//! The arithmetic is that of [`Agent::kinematics`] and [`Agent::plant`] in their order, on the
//! same angle bases ([`NearAngle`]: one set for the right-hand sides and the storage's points,
//! as the workspace's, one for the outputs alone, as the agent's): the same bits. Every other
//! agent takes the general path.

use netrobots_dde::Delayed;
use netrobots_dynamics::PlanarArm;
use netrobots_dynamics::linalg::{adjugate_small, det_small, jjt_of, sum};
use netrobots_dynamics::planar::PlanarPoint;
use netrobots_dynamics::trig::NearAngle;

use super::{Agent, Input, Need, TrajBuf, first, reference_rates};
use crate::scenario::ControllerKind;
use crate::validate::SubtaskPlan;

/// What every fused stage keeps: gains as arrays, the point of the last right-hand side and
/// the tracking signals of (2.4)/(3.4).
#[derive(Debug, Clone)]
pub(super) struct Arm<const N: usize, const P: usize> {
    lambda: [f64; N],
    k_t: [f64; N],
    /// `−Γ⁻¹` (the adaptation's rate is `−Γ⁻¹ Yᵀ s`: the negation is exact).
    neg_gamma_inv: [f64; P],
    theta_fixed: [f64; P],
    /// Whether the agent's block of the state holds `Θ̂` (after `q`, `q̇`) and `I` (last).
    adapt: bool,
    integrates: bool,
    /// The absolute angles' bases of the right-hand sides ([`PlanarArm::point_near`]).
    near: [NearAngle; N],
    point: PlanarPoint<N>,
    v: [f64; N],
    a: [f64; N],
    s: [f64; N],
}

/// A task-space agent's part (m = 2): its gains, sub-task, output bases and task kinematics.
#[derive(Debug, Clone)]
pub(super) struct Task<const N: usize> {
    lambda: [f64; 2],
    k_j: [f64; 2],
    scale: f64,
    subtask: Option<SubtaskPlan>,
    /// The bases of the outputs alone (the agent's `near` in the general path).
    near_out: [NearAngle; N],
    /// `J` (column `i` in entry `i`) and `X̃` of the last right-hand side.
    j: [[f64; 2]; N],
    xtil: [f64; 2],
}

/// An agent's fused stage by its kind and joint count, or `None` (the general path).
#[derive(Debug, Clone)]
pub(super) enum Fused {
    None,
    J1(Box<Arm<1, 2>>),
    J2(Box<Arm<2, 5>>),
    J3(Box<Arm<3, 9>>),
    J4(Box<Arm<4, 14>>),
    T1(Box<(Arm<1, 2>, Task<1>)>),
    T2(Box<(Arm<2, 5>, Task<2>)>),
    T3(Box<(Arm<3, 9>, Task<3>)>),
    T4(Box<(Arm<4, 14>, Task<4>)>),
}

/// Calls `$joint` with `$st` an agent's joint-space stage, `$task` with `($st, $tk)` a
/// task-space one (sizes as constants), or `$other`.
macro_rules! by_fused {
    ($fused:expr, $st:ident => $joint:expr, ($st2:ident, $tk:ident) => $task:expr,
     None => $other:expr) => {
        match $fused {
            Fused::J1($st) => $joint,
            Fused::J2($st) => $joint,
            Fused::J3($st) => $joint,
            Fused::J4($st) => $joint,
            Fused::T1(b) => {
                let ($st2, $tk) = &mut **b;
                $task
            }
            Fused::T2(b) => {
                let ($st2, $tk) = &mut **b;
                $task
            }
            Fused::T3(b) => {
                let ($st2, $tk) = &mut **b;
                $task
            }
            Fused::T4(b) => {
                let ($st2, $tk) = &mut **b;
                $task
            }
            Fused::None => $other,
        }
    };
}

impl Fused {
    /// Whether the agent has no fused stage (it takes the general path).
    pub(super) fn is_none(&self) -> bool {
        matches!(self, Fused::None)
    }

    /// The fused stage of `agent`, when it qualifies (module docs; the network's side of the
    /// condition, no clocks, is the caller's).
    pub(super) fn of(agent: &Agent) -> Self {
        let Some(arm) = agent.planar.as_deref() else {
            return Self::None;
        };
        let plain = agent.held.is_none()
            && agent.human.is_none()
            && agent.lead.is_none()
            && agent.p == PlanarArm::param_count(agent.n);
        let subtask = matches!(
            agent.subtask,
            None | Some(SubtaskPlan::JointTarget { .. } | SubtaskPlan::DetJjt { .. })
        );
        match agent.kind {
            _ if !plain => Self::None,
            ControllerKind::Joint => match agent.n {
                1 => Self::J1(Box::new(Arm::new(arm, agent))),
                2 => Self::J2(Box::new(Arm::new(arm, agent))),
                3 => Self::J3(Box::new(Arm::new(arm, agent))),
                4 => Self::J4(Box::new(Arm::new(arm, agent))),
                _ => Self::None,
            },
            ControllerKind::Task if agent.m == 2 && subtask => match agent.n {
                1 => Self::T1(Box::new((Arm::new(arm, agent), Task::new(agent)))),
                2 => Self::T2(Box::new((Arm::new(arm, agent), Task::new(agent)))),
                3 => Self::T3(Box::new((Arm::new(arm, agent), Task::new(agent)))),
                4 => Self::T4(Box::new((Arm::new(arm, agent), Task::new(agent)))),
                _ => Self::None,
            },
            ControllerKind::Task => Self::None,
        }
    }
}

impl<const N: usize, const P: usize> Arm<N, P> {
    fn new(arm: &PlanarArm, agent: &Agent) -> Self {
        Self {
            // A task-space agent's Λ (m entries) is its `Task`'s.
            lambda: padded(&agent.lambda),
            k_t: *first(&agent.k_t),
            // Empty when unused (Γ⁻¹ without adaptation, Θ̂(0) with it).
            neg_gamma_inv: padded(&agent.gamma_inv).map(|g| -g),
            theta_fixed: padded(&agent.theta_fixed),
            adapt: agent.off_th.is_some(),
            integrates: agent.off_int.is_some(),
            near: [NearAngle::new(); N],
            point: arm.point_of::<N>(&[0.0; N], &[0.0; N]),
            v: [0.0; N],
            a: [0.0; N],
            s: [0.0; N],
        }
    }

    /// (2.4): `v`, `s` into the stage, `s` into `sig`; with `prepare` (a right-hand side) also
    /// `a` and the point of the dynamics.
    #[inline(always)]
    fn joint_kinematics(
        &mut self,
        arm: &PlanarArm,
        (q, qd): (&[f64; N], &[f64; N]),
        traj: &TrajBuf,
        prepare: bool,
        sig: &mut [f64],
    ) {
        if prepare {
            // The angles turned from their last direct evaluation (trig::NearAngle).
            self.point = arm.point_near_together::<N>(q, qd, &mut self.near);
        }
        let (y, yd, ydd) = (
            first::<N>(&traj.y),
            first::<N>(&traj.yd),
            first::<N>(&traj.ydd),
        );
        for i in 0..N {
            let qt = q[i] - y[i];
            self.v[i] = yd[i] - self.lambda[i] * qt;
            self.s[i] = qd[i] - self.v[i];
        }
        // `a` is the right-hand side's alone (the outputs need `s`).
        if prepare {
            for i in 0..N {
                self.a[i] = ydd[i] - self.lambda[i] * (qd[i] - yd[i]);
            }
        }
        sig[..N].copy_from_slice(&self.s);
    }

    /// Phase 3 after the coupling: `u = Y Θ̂ − K_t s + extra` ((2.3): `extra = τ_s`; (3.3):
    /// `Jᵀ (τ_s − K_J X̃)`) into `u_out`, `q̈` of the plant, `Θ̂' = −Γ⁻¹ Yᵀ s` (2.6, ERRATA 6)
    /// and `İ = sq` into `dxdt`, the agent's block of the derivative; `x` is its block of the
    /// state (`q`, `q̇`, then `Θ̂` and `I` when it has them).
    #[inline(always)]
    fn plant(
        &self,
        arm: &PlanarArm,
        (extra, sq): (&[f64; N], f64),
        x: &[f64],
        u_out: &mut [f64],
        dxdt: &mut [f64],
    ) {
        let s = &self.s;
        let (_, x) = x.split_at(N);
        let (qd, x) = split::<N>(x);
        let theta = if self.adapt {
            split::<P>(x).0
        } else {
            &self.theta_fixed
        };
        // `Y Θ̂` and `Yᵀ s` over the regressor's non-zero entries (`Y` is not formed).
        let mut ys = [0.0; P];
        let yt = arm.regressor_products_of::<N>(&self.point, &self.v, &self.a, theta, s, &mut ys);
        let mut u = [0.0; N];
        for r in 0..N {
            u[r] = yt[r] - self.k_t[r] * s[r];
        }
        for r in 0..N {
            u[r] += extra[r];
        }
        u_out[..N].copy_from_slice(&u);
        let (dq, rest) = split_mut::<N>(dxdt);
        let (dqd, rest) = split_mut::<N>(rest);
        *dq = *qd;
        *dqd = arm.forward_dynamics_of::<N>(&self.point, &u);
        let rest = if self.adapt {
            let (rate, rest) = split_mut::<P>(rest);
            for c in 0..P {
                rate[c] = self.neg_gamma_inv[c] * ys[c];
            }
            rest
        } else {
            rest
        };
        if self.integrates {
            rest[0] = sq;
        }
    }
}

impl<const N: usize> Task<N> {
    fn new(agent: &Agent) -> Self {
        Self {
            lambda: *first(&agent.lambda),
            k_j: *first(&agent.k_j),
            scale: agent.scale,
            subtask: agent.subtask.clone(),
            near_out: [NearAngle::new(); N],
            j: [[0.0; 2]; N],
            xtil: [0.0; 2],
        }
    }

    /// The tip and `J` at `pt`, scaled by `task_scale`, and `J̇` when `rate`.
    #[inline(always)]
    fn tip_kinematics(
        &self,
        arm: &PlanarArm,
        pt: &PlanarPoint<N>,
        rate: bool,
    ) -> ([f64; 2], [[f64; 2]; N], [[f64; 2]; N]) {
        let (mut xt, mut j) = (arm.tip_of(pt), arm.jacobian_of(pt));
        let mut jd = if rate {
            arm.jacobian_dot_of(pt)
        } else {
            [[0.0; 2]; N]
        };
        let c = self.scale;
        if c != 1.0 {
            for v in xt.iter_mut().chain(j.as_flattened_mut()) {
                *v *= c;
            }
            if rate {
                for v in jd.as_flattened_mut() {
                    *v *= c;
                }
            }
        }
        (xt, j, jd)
    }

    /// `Jᵀ (τ_s − K_J X̃)` of (3.3) at the last right-hand side.
    #[inline(always)]
    fn torque_of_coupling(&self, tau_s: &[f64; 2]) -> [f64; N] {
        let (j, xtil) = (&self.j, &self.xtil);
        let mut out = [0.0; N];
        for (r, o) in out.iter_mut().enumerate() {
            *o = sum(2, |c| j[r][c] * (tau_s[c] - self.k_j[c] * xtil[c]));
        }
        out
    }

    /// The exchanged output alone, `r = J s = Ẋ − e` (as `Agent::task_output`).
    #[inline(always)]
    fn output(
        &mut self,
        arm: &PlanarArm,
        (q, qd): (&[f64; N], &[f64; N]),
        traj: &TrajBuf,
        sig: &mut [f64],
    ) {
        let c = self.scale;
        let pt = arm.point_near_together::<N>(q, qd, &mut self.near_out);
        let (xt, j) = (arm.tip_of(&pt), arm.jacobian_of(&pt));
        let (y, yd) = (first::<2>(&traj.y), first::<2>(&traj.yd));
        for r in 0..2 {
            // Ẋ = c J q̇ and X̃ = c h(q) − X_d.
            let xdot = sum(N, |k| c * j[k][r] * qd[k]);
            let e = yd[r] - self.lambda[r] * (c * xt[r] - y[r]);
            sig[r] = xdot - e;
        }
    }

    /// (3.3)–(3.7) with (3.17) (as `Agent::task_kinematics`): `v`, `a` (when `acc`), `s` into
    /// `st`, `r = J s` into `sig`, the conditioning of `J Jᵀ` into `min_cond`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn kinematics<const P: usize>(
        &mut self,
        st: &mut Arm<N, P>,
        arm: &PlanarArm,
        (q, qd): (&[f64; N], &[f64; N]),
        (t, traj): (f64, &TrajBuf),
        acc: bool,
        min_cond: &mut (f64, f64),
        sig: &mut [f64],
    ) {
        st.point = arm.point_near_together::<N>(q, qd, &mut st.near);
        let (xt, j, jd) = self.tip_kinematics(arm, &st.point, acc);
        let lambda = &self.lambda;
        let (y, yd, ydd) = (
            first::<2>(&traj.y),
            first::<2>(&traj.yd),
            first::<2>(&traj.ydd),
        );
        let (mut xtil, mut e, mut ed) = ([0.0; 2], [0.0; 2], [0.0; 2]);
        for r in 0..2 {
            let xdot = sum(N, |k| j[k][r] * qd[k]);
            xtil[r] = xt[r] - y[r];
            e[r] = yd[r] - lambda[r] * xtil[r];
            ed[r] = ydd[r] - lambda[r] * (xdot - yd[r]);
        }
        self.xtil = xtil;
        // A = (J Jᵀ)⁻¹ by the adjugate.
        let jj = jjt_of(j.as_flattened(), 2);
        let det = det_small(&jj, 2);
        let tr: f64 = sum(2, |r| jj[r][r]);
        // Conditioning det(JJᵀ) / (tr(JJᵀ)/m)^m ∈ [0, 1] (1: isotropic, 0: singular).
        let cond = det / (tr / 2.0).powi(2);
        if cond.is_nan() || cond < min_cond.0 {
            *min_cond = (if cond.is_nan() { 0.0 } else { cond }, t);
        }
        let adj = adjugate_small(&jj, 2);
        let mut a_inv = [[0.0; 3]; 3];
        for r in 0..2 {
            for s in 0..2 {
                a_inv[r][s] = adj[r][s] / det;
            }
        }
        let psi = self
            .subtask
            .as_ref()
            .map(|sub| subtask_terms(sub, arm, &st.point, (q, qd), acc));
        reference_rates(
            (N, 2),
            (j.as_flattened(), acc.then_some(jd.as_flattened())),
            &a_inv,
            (&e, &ed),
            psi.as_ref().map(|(p, pd)| (&p[..], &pd[..])),
            (&mut st.v, &mut st.a),
        );
        for r in 0..N {
            st.s[r] = qd[r] - st.v[r];
        }
        self.j = j;
        // r = J s (ERRATA 11).
        for r in 0..2 {
            sig[r] = sum(N, |k| j[k][r] * st.s[k]);
        }
    }
}

/// ψ and (when `acc`) ψ̇ of the sub-task (as `Agent::subtask_terms`: a joint target, or
/// `gain ∇det(JJᵀ)` with its exact rate at `pt`).
#[inline(always)]
fn subtask_terms<const N: usize>(
    sub: &SubtaskPlan,
    arm: &PlanarArm,
    pt: &PlanarPoint<N>,
    (q, qd): (&[f64; N], &[f64; N]),
    acc: bool,
) -> ([f64; N], [f64; N]) {
    let (mut psi, mut psid) = ([0.0; N], [0.0; N]);
    match sub {
        SubtaskPlan::JointTarget { gain, joints } => {
            for &(k, target) in joints {
                psi[k] = -gain * (q[k] - target);
                psid[k] = -gain * qd[k];
            }
        }
        SubtaskPlan::DetJjt { gain } => {
            arm.det_jjt_gradient_of::<N>(pt, &mut psi, acc.then_some(&mut psid[..]));
            for v in psi
                .iter_mut()
                .chain(if acc { &mut psid[..] } else { &mut [] })
            {
                *v *= gain;
            }
        }
        _ => unreachable!("a fused stage's sub-task is a joint target or det(JJᵀ)"),
    }
    (psi, psid)
}

/// Where a robot's coupling finds the outputs it receives ([`coupling`]).
trait Sources {
    /// Input `j`'s (`inp`) received output.
    fn recv<const K: usize>(&self, j: usize, inp: &Input) -> [f64; K];
}

/// At the evaluation point: an edge's delayed read, or the sender's current output in `sigs`
/// (offsets `sig_off`) for an undelayed edge.
impl Sources for (&Delayed<'_>, &[f64], &[usize]) {
    #[inline(always)]
    fn recv<const K: usize>(&self, _: usize, inp: &Input) -> [f64; K] {
        let (delayed, sigs, sig_off) = *self;
        match inp.sig_reader {
            Some(r) => {
                let mut recv = [0.0; K];
                delayed.read_into(r, &mut recv);
                recv
            }
            None => *first(&sigs[sig_off[inp.from]..]),
        }
    }
}

/// Read beforehand ([`Agent::fused_rhs_received`]): input `j`'s at `j K..(j + 1) K`.
struct Received<'a>(&'a [f64]);

impl Sources for Received<'_> {
    #[inline(always)]
    fn recv<const K: usize>(&self, j: usize, _: &Input) -> [f64; K] {
        *first(&self.0[j * K..])
    }
}

/// τ_s = Σ_{j→i} (α_ji y_j(t − T_ji) − β_ji y_i) of the received outputs.
#[inline(always)]
fn coupling<const K: usize>(inputs: &[Input], from: &impl Sources, own: &[f64; K]) -> [f64; K] {
    let mut tau_s = [0.0; K];
    for (j, inp) in inputs.iter().enumerate() {
        let recv: [f64; K] = from.recv(j, inp);
        for c in 0..K {
            tau_s[c] += inp.alpha * recv[c] - inp.beta * own[c];
        }
    }
    tau_s
}

impl Agent {
    /// Phase 1 ([`Agent::kinematics`]) through the agent's fused stage when it has one.
    #[inline(always)]
    pub(super) fn first_phase(
        &mut self,
        t: f64,
        x: &[f64],
        traj: &TrajBuf,
        need: Need,
        sig: &mut [f64],
    ) {
        let Agent {
            fused,
            planar,
            s,
            xtil,
            min_cond,
            off,
            ..
        } = self;
        let arm = planar.as_deref();
        let (off, rhs) = (*off, need == Need::Rhs);
        by_fused!(fused, st => {
            let arm = arm.expect("a fused stage is a planar arm's");
            st.joint_kinematics(arm, state(x, off), traj, rhs, sig);
            if need != Need::Output {
                s.copy_from_slice(&st.s);
            }
        }, (st, tk) => {
            let arm = arm.expect("a fused stage is a planar arm's");
            if need == Need::Output {
                tk.output(arm, state(x, off), traj, sig);
            } else {
                tk.kinematics(st, arm, state(x, off), (t, traj), rhs, min_cond, sig);
                s.copy_from_slice(&st.s);
                xtil.copy_from_slice(&tk.xtil);
            }
        }, None => self.kinematics(t, x, traj, need, sig))
    }

    /// Phases 2 and 3 ([`Agent::couple`], [`Agent::plant`]) through the agent's fused stage,
    /// after [`Agent::first_phase`] for a right-hand side; `false` (nothing done) without one.
    /// `own` is the agent's output, `dxdt` its block of the derivative.
    #[inline(always)]
    pub(super) fn fused_plant(
        &mut self,
        reads: (&Delayed<'_>, &[f64], &[usize]),
        x: &[f64],
        own: &[f64],
        dxdt: &mut [f64],
    ) -> bool {
        self.fused_plant_from(&reads, x, own, dxdt)
    }

    /// Phases 1–3 of a right-hand side through the agent's fused stage ([`Agent::first_phase`]
    /// into `sig`, then [`Agent::fused_plant`]'s arithmetic), its delayed inputs read beforehand
    /// into `received` (input `j`'s output at `j k`): the one pass of a robot on rayon's
    /// threads, the same bits as on one thread. The agent has a fused stage.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn fused_rhs_received(
        &mut self,
        t: f64,
        x: &[f64],
        traj: &TrajBuf,
        received: &[f64],
        sig: &mut [f64],
        dxdt: &mut [f64],
    ) {
        self.first_phase(t, x, traj, Need::Rhs, sig);
        let done = self.fused_plant_received(received, x, sig, dxdt);
        debug_assert!(done, "fused_rhs_received needs a fused stage");
    }

    /// [`Agent::fused_plant`] from its inputs' outputs read beforehand into `received` (input
    /// `j`'s at `j k`), after [`Agent::first_phase`]: a robot on rayon's threads.
    #[inline(always)]
    pub(super) fn fused_plant_received(
        &mut self,
        received: &[f64],
        x: &[f64],
        own: &[f64],
        dxdt: &mut [f64],
    ) -> bool {
        self.fused_plant_from(&Received(received), x, own, dxdt)
    }

    /// [`Agent::fused_plant`] with the received outputs from `from`.
    #[inline(always)]
    fn fused_plant_from(
        &mut self,
        from: &impl Sources,
        x: &[f64],
        own: &[f64],
        dxdt: &mut [f64],
    ) -> bool {
        let Agent {
            fused,
            planar,
            inputs,
            u,
            ..
        } = self;
        let Some(arm) = planar.as_deref() else {
            return false;
        };
        let x = &x[self.off..];
        by_fused!(fused, st => {
            let own = first(own);
            let tau_s = coupling(inputs, from, own);
            st.plant(arm, (&tau_s, sum(own.len(), |c| own[c] * own[c])), x, u, dxdt);
        }, (st, tk) => {
            let own = first::<2>(own);
            let extra = tk.torque_of_coupling(&coupling(inputs, from, own));
            st.plant(arm, (&extra, sum(2, |c| own[c] * own[c])), x, u, dxdt);
        }, None => return false);
        true
    }
}

/// `(q, q̇)` of the agent at `off` of the state, as arrays.
#[inline(always)]
fn state<const N: usize>(x: &[f64], off: usize) -> (&[f64; N], &[f64; N]) {
    (first(&x[off..]), first(&x[off + N..]))
}

/// The first `K` entries of `v` as an array and the rest (`v` has at least `K`).
#[inline(always)]
fn split<const K: usize>(v: &[f64]) -> (&[f64; K], &[f64]) {
    v.split_first_chunk().expect("at least K entries")
}

/// [`split`] of a mutable slice.
#[inline(always)]
fn split_mut<const K: usize>(v: &mut [f64]) -> (&mut [f64; K], &mut [f64]) {
    v.split_first_chunk_mut().expect("at least K entries")
}

/// The first `K` entries of `v`, zeros where it has fewer.
fn padded<const K: usize>(v: &[f64]) -> [f64; K] {
    let mut out = [0.0; K];
    let k = v.len().min(K);
    out[..k].copy_from_slice(&v[..k]);
    out
}
