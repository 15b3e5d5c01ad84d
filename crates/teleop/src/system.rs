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
//! `d/dt(N ψ) = Ṅ ψ + N ψ̇` with `Ṅ = −(d/dt J⁺) J − J⁺ J̇` exact and `ψ̇ = (∂ψ/∂q) q̇` by a
//! central difference of the (exact) ψ along `q̇` with `|Δq| = 1e-6` rad (error ~1e-10 of ψ's
//! scale). Where `det(J Jᵀ) < 1e-12`, `A` is damped (`J Jᵀ + 1e-6 I`) so nothing becomes
//! NaN; the run is stopped by the manipulability check long before (see `run`).

use std::sync::Arc;

use nalgebra::DMatrix;
use netrobots_dde::{ChannelId, Delayed, Outputs, ReaderId, System};
use netrobots_dynamics::{MAX_TASK, Robot, Workspace, linalg};

use crate::scenario::{Environment, HumanModel};
use crate::subtask::SubTaskSet;

/// One arm with its scratch.
#[derive(Debug)]
pub(crate) struct Arm {
    pub robot: Arc<dyn Robot>,
    pub n: usize,
    pub nt: usize,
    pub p: usize,
    pub base: Vec<f64>,
    pub k_s: DMatrix<f64>,
    pub gamma: Option<DMatrix<f64>>,
    pub gamma_inv: Option<DMatrix<f64>>,
    pub theta_true: Vec<f64>,
    pub subtasks: SubTaskSet,
    /// Offset of `q` in the state.
    pub off: usize,
    /// `Ẋ(0)` (the channel's history before 0).
    pub xd0: Vec<f64>,
    // scratch, holding the values of the last evaluation
    pub x_tip: Vec<f64>,
    pub xd: Vec<f64>,
    j: DMatrix<f64>,
    jd: DMatrix<f64>,
    jp: DMatrix<f64>,
    jpd: DMatrix<f64>,
    pub e: Vec<f64>,
    pub ed: Vec<f64>,
    pub r: Vec<f64>,
    taubar: Vec<f64>,
    psi: Vec<f64>,
    psi_p: Vec<f64>,
    psi_m: Vec<f64>,
    q_tmp: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    pub s: Vec<f64>,
    pub tau: Vec<f64>,
    tau_tot: Vec<f64>,
    qdd: Vec<f64>,
    y: DMatrix<f64>,
    tmp_p: Vec<f64>,
    ws: Workspace,
    mm: DMatrix<f64>,
    pub manip: f64,
    pub damped: bool,
    // outputs scratch (kept apart so that outputs do not overwrite the node's values)
    out_tip: Vec<f64>,
    out_j: DMatrix<f64>,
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
        let ws = Workspace::new(&*robot);
        Self {
            n,
            nt,
            p,
            base,
            k_s,
            gamma,
            gamma_inv,
            theta_true,
            subtasks,
            off,
            xd0: vec![0.0; nt],
            x_tip: vec![0.0; nt],
            xd: vec![0.0; nt],
            j: DMatrix::zeros(nt, n),
            jd: DMatrix::zeros(nt, n),
            jp: DMatrix::zeros(n, nt),
            jpd: DMatrix::zeros(n, nt),
            e: vec![0.0; nt],
            ed: vec![0.0; nt],
            r: vec![0.0; nt],
            taubar: vec![0.0; nt],
            psi: vec![0.0; n],
            psi_p: vec![0.0; n],
            psi_m: vec![0.0; n],
            q_tmp: vec![0.0; n],
            v: vec![0.0; n],
            a: vec![0.0; n],
            s: vec![0.0; n],
            tau: vec![0.0; n],
            tau_tot: vec![0.0; n],
            qdd: vec![0.0; n],
            y: DMatrix::zeros(n, p),
            tmp_p: vec![0.0; p],
            ws,
            mm: DMatrix::zeros(n, n),
            manip: 0.0,
            damped: false,
            out_tip: vec![0.0; nt],
            out_j: DMatrix::zeros(nt, n),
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

    /// Writes the published channel `[X, Ẋ, W, P, Q]` for state `x`.
    pub(crate) fn publish(&mut self, x: &[f64], out: &mut [f64]) {
        let (n, nt) = (self.n, self.nt);
        let q = &x[self.off..self.off + n];
        let qd = &x[self.off + n..self.off + 2 * n];
        self.robot.tip(q, &mut self.out_tip);
        self.robot.jacobian(q, self.out_j.as_view_mut());
        for k in 0..nt {
            out[k] = self.base[k] + self.out_tip[k];
            out[nt + k] = (0..n).map(|i| self.out_j[(k, i)] * qd[i]).sum();
        }
        let qo = self.quad_off();
        out[2 * nt..2 * nt + 3].copy_from_slice(&x[qo..qo + 3]);
    }

    /// Control (4.3)–(4.10) for state `x` and the received `[X_j, Ẋ_j, …]` (`remote`).
    pub(crate) fn control(
        &mut self,
        x: &[f64],
        remote: &[f64],
        lambda: f64,
        k_r: f64,
        k_j: &DMatrix<f64>,
    ) {
        let (n, nt, p) = (self.n, self.nt, self.p);
        let q = &x[self.off..self.off + n];
        let qd = &x[self.off + n..self.off + 2 * n];
        let th = &x[self.off + 2 * n..self.off + 2 * n + p];
        let robot = &*self.robot;
        robot.tip(q, &mut self.x_tip);
        for k in 0..nt {
            self.x_tip[k] += self.base[k];
        }
        robot.jacobian(q, self.j.as_view_mut());
        robot.jacobian_dot(q, qd, self.jd.as_view_mut());
        for k in 0..nt {
            self.xd[k] = (0..n).map(|i| self.j[(k, i)] * qd[i]).sum();
        }
        // A = (J Jᵀ)⁻¹ through the adjugate (nt ≤ 3).
        let mut aa = linalg::jjt(&self.j);
        let det = linalg::det_small(&aa, nt);
        self.manip = det.max(0.0).sqrt();
        self.damped = det.is_nan() || det <= 1e-12;
        let mut det2 = det;
        if self.damped {
            for k in 0..nt {
                aa[k][k] += 1e-6;
            }
            det2 = linalg::det_small(&aa, nt);
        }
        let adj = linalg::adjugate_small(&aa, nt);
        let mut ainv = [[0.0; MAX_TASK]; MAX_TASK];
        for k in 0..nt {
            for l in 0..nt {
                ainv[k][l] = adj[k][l] / det2;
            }
        }
        // J⁺ = Jᵀ A.
        for i in 0..n {
            for k in 0..nt {
                self.jp[(i, k)] = (0..nt).map(|l| self.j[(l, i)] * ainv[l][k]).sum();
            }
        }
        // d/dt J⁺ = J̇ᵀA − JᵀA (J̇Jᵀ + JJ̇ᵀ) A (ERRATA 12).
        let mut b = [[0.0; MAX_TASK]; MAX_TASK];
        for k in 0..nt {
            for l in 0..nt {
                b[k][l] = (0..n).map(|i| self.jd[(k, i)] * self.j[(l, i)]).sum();
            }
        }
        let mut sm = [[0.0; MAX_TASK]; MAX_TASK];
        for k in 0..nt {
            for l in 0..nt {
                sm[k][l] = b[k][l] + b[l][k];
            }
        }
        let mut tmp = [[0.0; MAX_TASK]; MAX_TASK];
        for k in 0..nt {
            for l in 0..nt {
                tmp[k][l] = (0..nt).map(|m| sm[k][m] * ainv[m][l]).sum();
            }
        }
        let mut asa = [[0.0; MAX_TASK]; MAX_TASK];
        for k in 0..nt {
            for l in 0..nt {
                asa[k][l] = (0..nt).map(|m| ainv[k][m] * tmp[m][l]).sum();
            }
        }
        for i in 0..n {
            for k in 0..nt {
                let mut s = 0.0;
                for l in 0..nt {
                    s += self.jd[(l, i)] * ainv[l][k] - self.j[(l, i)] * asa[l][k];
                }
                self.jpd[(i, k)] = s;
            }
        }
        // (4.3), (4.8), (4.10).
        for k in 0..nt {
            self.e[k] = remote[k] - self.x_tip[k];
            self.ed[k] = remote[nt + k] - self.xd[k];
            self.r[k] = -lambda * self.e[k] + self.xd[k];
        }
        for k in 0..nt {
            self.taubar[k] =
                k_r * self.r[k] - (0..nt).map(|l| k_j[(k, l)] * self.ed[l]).sum::<f64>();
        }
        // (4.7).
        for i in 0..n {
            let mut v = 0.0;
            let mut a = 0.0;
            for k in 0..nt {
                v += self.jp[(i, k)] * lambda * self.e[k];
                a += self.jpd[(i, k)] * lambda * self.e[k] + self.jp[(i, k)] * lambda * self.ed[k];
            }
            self.v[i] = v;
            self.a[i] = a;
        }
        if !self.subtasks.is_empty() {
            self.subtasks.psi(robot, q, &mut self.psi);
            // ψ̇ = (∂ψ/∂q) q̇ by a central difference along q̇.
            let qn = qd.iter().map(|x| x * x).sum::<f64>().sqrt();
            if qn > 0.0 {
                let h = 1e-6 / qn;
                for i in 0..n {
                    self.q_tmp[i] = q[i] + h * qd[i];
                }
                self.subtasks.psi(robot, &self.q_tmp, &mut self.psi_p);
                for i in 0..n {
                    self.q_tmp[i] = q[i] - h * qd[i];
                }
                self.subtasks.psi(robot, &self.q_tmp, &mut self.psi_m);
                for i in 0..n {
                    self.psi_p[i] = (self.psi_p[i] - self.psi_m[i]) / (2.0 * h);
                }
            } else {
                self.psi_p.fill(0.0);
            }
            let psid = &self.psi_p;
            let mut jpsi = [0.0; MAX_TASK];
            let mut jdpsi = [0.0; MAX_TASK];
            let mut jpsid = [0.0; MAX_TASK];
            for k in 0..nt {
                for i in 0..n {
                    jpsi[k] += self.j[(k, i)] * self.psi[i];
                    jdpsi[k] += self.jd[(k, i)] * self.psi[i];
                    jpsid[k] += self.j[(k, i)] * psid[i];
                }
            }
            for i in 0..n {
                let mut npsi = self.psi[i];
                let mut dnpsi = psid[i];
                for k in 0..nt {
                    npsi -= self.jp[(i, k)] * jpsi[k];
                    dnpsi -= self.jpd[(i, k)] * jpsi[k]
                        + self.jp[(i, k)] * jdpsi[k]
                        + self.jp[(i, k)] * jpsid[k];
                }
                self.v[i] += npsi;
                self.a[i] += dnpsi;
            }
        }
        for i in 0..n {
            self.s[i] = qd[i] - self.v[i];
        }
        // (4.5).
        robot.regressor(q, qd, &self.v, &self.a, self.y.as_view_mut());
        for i in 0..n {
            let mut t = 0.0;
            for c in 0..p {
                t += self.y[(i, c)] * th[c];
            }
            for c in 0..n {
                t -= self.k_s[(i, c)] * self.s[c];
            }
            for k in 0..nt {
                t -= self.j[(k, i)] * self.taubar[k];
            }
            self.tau[i] = t;
        }
    }

    /// Dynamics (4.1) with the tip force `f_tip` (`F1` for the master, `−F2` for the slave),
    /// the adaptation (4.11) and the quadratures, into this arm's block of `dxdt`.
    pub(crate) fn dynamics(
        &mut self,
        t: f64,
        x: &[f64],
        f_tip: &[f64],
        k_j: &DMatrix<f64>,
        dxdt: &mut [f64],
    ) {
        let (n, nt, p, off) = (self.n, self.nt, self.p, self.off);
        let q = &x[off..off + n];
        let qd = &x[off + n..off + 2 * n];
        for i in 0..n {
            self.tau_tot[i] = self.tau[i] + (0..nt).map(|k| self.j[(k, i)] * f_tip[k]).sum::<f64>();
        }
        self.robot
            .forward_dynamics(q, qd, &self.tau_tot, &mut self.ws, &mut self.qdd);
        dxdt[off..off + n].copy_from_slice(qd);
        dxdt[off + n..off + 2 * n].copy_from_slice(&self.qdd);
        let th_d = &mut dxdt[off + 2 * n..off + 2 * n + p];
        match &self.gamma {
            Some(g) => {
                // (4.11): Θ̂' = −Γ Yᵀ s.
                for c in 0..p {
                    self.tmp_p[c] = (0..n).map(|i| self.y[(i, c)] * self.s[i]).sum();
                }
                for a in 0..p {
                    th_d[a] = -(0..p).map(|b| g[(a, b)] * self.tmp_p[b]).sum::<f64>();
                }
            }
            None => th_d.fill(0.0),
        }
        let qo = self.quad_off();
        let mut wk = 0.0;
        let mut pk = 0.0;
        for k in 0..nt {
            pk += self.xd[k] * self.xd[k];
            for l in 0..nt {
                wk += self.xd[k] * k_j[(k, l)] * self.xd[l];
            }
        }
        dxdt[qo] = wk;
        dxdt[qo + 1] = pk;
        dxdt[qo + 2] = t * pk;
    }

    /// `sᵀ M s` and `Θ̃ᵀ Γ⁻¹ Θ̃` (0 without adaptation) at state `x` (uses `s` of the last
    /// [`Arm::control`]).
    pub(crate) fn energy_terms(&mut self, x: &[f64]) -> (f64, f64) {
        let (n, p, off) = (self.n, self.p, self.off);
        let q = &x[off..off + n];
        self.robot.mass_matrix(q, self.mm.as_view_mut());
        let mut sms = 0.0;
        for i in 0..n {
            for c in 0..n {
                sms += self.s[i] * self.mm[(i, c)] * self.s[c];
            }
        }
        let mut tt = 0.0;
        if let Some(gi) = &self.gamma_inv {
            let th = &x[off + 2 * n..off + 2 * n + p];
            for a in 0..p {
                self.tmp_p[a] = th[a] - self.theta_true[a];
            }
            for a in 0..p {
                for b in 0..p {
                    tt += self.tmp_p[a] * gi[(a, b)] * self.tmp_p[b];
                }
            }
        }
        (sms, tt)
    }
}

/// Per-evaluation values that are not per-arm.
#[derive(Debug, Clone, Default)]
pub(crate) struct Diag {
    pub f1: [f64; MAX_TASK],
    pub f2: [f64; MAX_TASK],
    /// Storage of Theorem 4.1, 4.2, 4.3.
    pub v: [f64; 3],
}

/// The closed loop (see the module docs).
#[derive(Debug)]
pub(crate) struct TeleopSystem {
    pub arms: [Arm; 2],
    pub lambda: f64,
    pub k_r: f64,
    pub k_j: DMatrix<f64>,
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
}

impl TeleopSystem {
    fn human_force(&self, t: f64, out: &mut [f64]) {
        let m = &self.arms[0];
        let nt = m.nt;
        out.fill(0.0);
        match &self.human {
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
                        out[k] = stiffness_n_per_m * (sp.target_m[k] - m.x_tip[k])
                            - damping_ns_per_m * m.xd[k];
                    }
                }
            }
            HumanModel::NonPassive { k_f_n, k_h } => {
                for k in 0..nt {
                    out[k] = k_f_n[k] - k_h * m.r[k];
                }
            }
            HumanModel::Trace(tr) => tr.eval(t, out),
        }
    }

    /// `F2` of (4.1): the force the slave exerts on the environment.
    fn environment_force(&self, out: &mut [f64]) {
        let s = &self.arms[1];
        let nt = s.nt;
        out.fill(0.0);
        match &self.environment {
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
                        pen -= (s.x_tip[k] - w.point_m[k]) * w.normal[k];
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
    }
}

impl System for TeleopSystem {
    fn state_dim(&self) -> usize {
        self.state_dim
    }

    fn rhs(&mut self, t: f64, x: &[f64], delayed: &Delayed<'_>, dxdt: &mut [f64]) {
        delayed.read_into(self.rd[0], &mut self.remote[0]);
        delayed.read_into(self.rd[1], &mut self.remote[1]);
        let (lambda, k_r) = (self.lambda, self.k_r);
        {
            let [m, s] = &mut self.arms;
            m.control(x, &self.remote[0], lambda, k_r, &self.k_j);
            s.control(x, &self.remote[1], lambda, k_r, &self.k_j);
        }
        let nt = self.arms[0].nt;
        let mut f1 = [0.0; MAX_TASK];
        let mut f2 = [0.0; MAX_TASK];
        self.human_force(t, &mut f1[..nt]);
        self.environment_force(&mut f2[..nt]);
        let mut mf2 = [0.0; MAX_TASK];
        for k in 0..nt {
            mf2[k] = -f2[k];
        }
        self.arms[0].dynamics(t, x, &f1[..nt], &self.k_j, dxdt);
        self.arms[1].dynamics(t, x, &mf2[..nt], &self.k_j, dxdt);
        self.diag.f1 = f1;
        self.diag.f2 = f2;

        // Storage functionals of Theorems 4.1–4.3.
        // Arm i's own channel delayed by T_i sits in the other arm's received buffer.
        let delays = [
            delayed.delay_secs(self.rd[1]),
            delayed.delay_secs(self.rd[0]),
        ];
        let mut v41 = 0.0;
        let mut v43 = 0.0;
        let mut v43_extra = 0.0;
        for i in 0..2 {
            let other = 1 - i;
            let ti = delays[i];
            let (sms, tt) = self.arms[i].energy_terms(x);
            let a = &self.arms[i];
            let qo = a.quad_off();
            let (w, pp, qq) = (x[qo], x[qo + 1], x[qo + 2]);
            let rem = &self.remote[other];
            let (wd, pd, qdl) = (rem[2 * nt], rem[2 * nt + 1], rem[2 * nt + 2]);
            let mut eke = 0.0;
            let mut x0k = 0.0;
            let mut x0p = 0.0;
            for k in 0..nt {
                x0p += a.xd0[k] * a.xd0[k];
                for l in 0..nt {
                    eke += a.e[k] * self.k_j[(k, l)] * a.e[l];
                    x0k += a.xd0[k] * self.k_j[(k, l)] * a.xd0[l];
                }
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

    fn outputs(&mut self, _t: f64, x: &[f64], _delayed: &Delayed<'_>, out: &mut Outputs<'_>) {
        for i in 0..2 {
            let c = self.ch[i];
            let dst = out.channel_mut(c);
            if !dst.is_empty() {
                self.arms[i].publish(x, dst);
            }
        }
    }
}
