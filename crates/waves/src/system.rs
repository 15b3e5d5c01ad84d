//! The closed loop of Figs 5.3–5.6 as one [`netrobots_dde::System`]: robot (5.1)/(5.37),
//! controller (5.2)/(5.28), scattering (5.4), transmission (5.5)/(5.25)/(5.29), and the
//! running integrals that make up the storage functionals.
//!
//! # State (length `3n + 5`)
//! `[q, q̇, x_c, E1, E2, D_c, D_n, W_e]` with
//! - `E1 = ½ ∫_{t−T1(t)}^t |v1|²`, `E2 = ½ ∫_{t−T2(t)}^t |z2|²`: the energy held by the two
//!   channels (the integrals of (5.6)/(5.7) and (5.26)), integrated exactly as
//!   `Ė1 = ½|v1(t)|² − ½|v1(t − T1)|² (1 − Ṫ1(t))` (Leibniz rule, as in the proof of
//!   Theorem 5.2); `E1(0) = E2(0) = 0` because nothing was sent before `t = 0`;
//! - `D_c = ∫ Σ K1_i u_ci²` (the dissipation of (5.8)), `D_n = ∫ Σ B_n,i q̇_i²` ((5.37)),
//!   `W_e = ∫ τ_eᵀ q̇` (the supply of (5.8)).
//!
//! # Channels (all with zero history: the Chapter 5 convention, `history = "zero"`)
//! - `up`, robot → controller, read through `T1`: `q̇` ([`ChannelKind::State`]) for
//!   [`Architecture::Direct`], the wave `v1` ([`ChannelKind::Algebraic`]) otherwise;
//! - `down`, controller → robot, read through `T2`: `y_c` (direct) or the wave `z2`, algebraic;
//! - `q`, read through `T1`, for [`Architecture::PositionFeedback`] only (declared algebraic
//!   to keep the breaking-point schedule linear in time; see [`WaveSystem::new`]);
//! - `monitor` (algebraic, read by nobody): `[τ_s, u_c, y_c, z1, v2, K, P, E1 + E2, S]`, so the
//!   recording holds every local signal and the storage at the recorded nodes.
//!
//! Each side computes only from what it has received (Figs 5.3–5.6):
//! - robot: `z1 = z2(t − T2)` (`d2 z2(t − T2)` for (5.25)), `τ_s = √(2b) z1 + b q̇` (from (5.4);
//!   this is (5.31) for Fig 5.6), `v1 = z1 + √(2b) q̇`; direct: `τ_s = y_c(t − T2)`;
//! - controller: `v2 = v1(t − T1)` (`d1 v1(t − T1)`), and `(K1 + b) u_c + p = √(2b) v2` with
//!   `p = K2 (x_c − q_d)` ((5.2), (5.11)) or `p = K2 (q(t − T1) − q_d)` ((5.28)), then
//!   `y_c = K1 u_c + p`, `z2 = (y_c − b u_c)/√(2b)`; direct: `u_c = q̇(t − T1)`.
//!
//! The plant is `M q̈ + C q̇ + g(q) = g(q) − τ_s + τ_e − B_n q̇`: the compensation cancels the
//! model's own gravity exactly (ERRATA 17), leaving (5.37) (or (5.1) with `B_n = 0`).

use std::sync::Arc;

use netrobots_dde::{
    ChannelId, ChannelKind, Delay, DelayModel, Delayed, History, Layout, Outputs, ReaderId, System,
};
use netrobots_dynamics::{Robot, Workspace};

use crate::error::WavesError;
use crate::scenario::{Architecture, ExternalTorque, SetpointScenario};

/// Offsets of the scalar entries of the state after `[q, q̇, x_c]` (times `3n`).
pub(crate) const ST_E1: usize = 0;
pub(crate) const ST_E2: usize = 1;
pub(crate) const ST_DC: usize = 2;
pub(crate) const ST_DN: usize = 3;
pub(crate) const ST_WE: usize = 4;
/// Number of scalar state entries after `[q, q̇, x_c]`.
pub(crate) const ST_SCALARS: usize = 5;

/// Monitor layout: five `n`-blocks then four scalars.
pub(crate) const MON_BLOCKS: usize = 5;
pub(crate) const MON_SCALARS: usize = 4;

/// `dT/dt` of a delay model: exact for constants and sinusoids, a central difference
/// (step 1e-7 s) otherwise.
pub(crate) fn delay_rate(d: &Delay, t: f64) -> f64 {
    match d {
        Delay::Constant { .. } => 0.0,
        Delay::Sinusoid {
            amplitude_secs,
            omega_rad_per_s,
            phase_rad,
            ..
        } => amplitude_secs * omega_rad_per_s * (omega_rad_per_s * t + phase_rad).cos(),
        Delay::Sum(parts) => parts.iter().map(|p| delay_rate(p, t)).sum(),
        _ => {
            let e = 1e-7;
            (d.delay_secs(t + e) - d.delay_secs(t - e)) / (2.0 * e)
        }
    }
}

/// Channel and reader handles.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Ids {
    pub(crate) up: ChannelId,
    pub(crate) down: ChannelId,
    pub(crate) q: Option<ChannelId>,
    pub(crate) monitor: ChannelId,
    r_up: ReaderId,
    r_down: ReaderId,
    r_q: Option<ReaderId>,
}

/// The delay system of one scenario.
#[derive(Debug)]
pub(crate) struct WaveSystem {
    robot: Arc<dyn Robot>,
    pub(crate) n: usize,
    arch: Architecture,
    k1: Vec<f64>,
    k2: Vec<f64>,
    b: f64,
    sqrt2b: f64,
    /// Scaling of the received waves: `d1`, `d2` for (5.25), 1 otherwise.
    s_up: f64,
    s_down: f64,
    b_n: Vec<f64>,
    q_d: Vec<f64>,
    tau_e: Option<ExternalTorque>,
    t1: Delay,
    t2: Delay,
    pub(crate) ids: Ids,
    ws: Workspace,
    // scratch, length n each
    r_up: Vec<f64>,
    r_down: Vec<f64>,
    r_q: Vec<f64>,
    tau_s: Vec<f64>,
    u_c: Vec<f64>,
    y_c: Vec<f64>,
    v1: Vec<f64>,
    z1: Vec<f64>,
    v2: Vec<f64>,
    z2: Vec<f64>,
    tau: Vec<f64>,
    tau_ext: Vec<f64>,
    qdd: Vec<f64>,
}

impl WaveSystem {
    /// Builds the system and its layout from a validated scenario.
    pub(crate) fn new(s: &SetpointScenario) -> Result<(Self, Layout), WavesError> {
        let n = s.robot.dof();
        let waves = s.architecture.uses_waves();
        let mut layout = Layout::new();
        let up = if waves {
            layout.add_channel("v1", n, ChannelKind::Algebraic, History::Zero)?
        } else {
            layout.add_channel("qdot", n, ChannelKind::State, History::Zero)?
        };
        let down = layout.add_channel(
            if waves { "z2" } else { "y_c" },
            n,
            ChannelKind::Algebraic,
            History::Zero,
        )?;
        let q = if s.architecture == Architecture::PositionFeedback {
            // Declared algebraic although it is a function of the state: nothing feeds it, so the
            // schedule tracks its switch-on at t = 0 (a jump when q(0) ≠ 0) and not the order-2
            // kinks it inherits from every wave arrival. As a state channel each of those kinks
            // would start a new chain of z2/v1 breaks around the wave loop (more than 10⁶
            // breaking points in 20 s under (5.41)). Those kinks reach the controller through
            // the same delay T1 as the v1 jump that caused them, at a time already landed on.
            Some(layout.add_channel("q", n, ChannelKind::Algebraic, History::Zero)?)
        } else {
            None
        };
        let monitor = layout.add_channel(
            "monitor",
            MON_BLOCKS * n + MON_SCALARS,
            ChannelKind::Algebraic,
            History::Zero,
        )?;
        let r_up = layout.add_reader(up, s.t1.clone())?;
        let r_down = layout.add_reader(down, s.t2.clone())?;
        // What each read enters directly (the breaking-point schedule follows these).
        layout.set_reader_feeds(r_up, &[down, monitor])?;
        layout.set_reader_feeds(r_down, &[up, monitor])?;
        let r_q = match q {
            Some(c) => {
                let r = layout.add_reader(c, s.t1.clone())?;
                layout.set_reader_feeds(r, &[down, monitor])?;
                Some(r)
            }
            None => None,
        };
        let (s_up, s_down) = if s.architecture == Architecture::RateScaled {
            (s.d1, s.d2)
        } else {
            (1.0, 1.0)
        };
        let z = || vec![0.0; n];
        let sys = Self {
            robot: s.robot.clone(),
            n,
            arch: s.architecture,
            k1: s.k1.clone(),
            k2: s.k2.clone(),
            b: s.b,
            sqrt2b: (2.0 * s.b).sqrt(),
            s_up,
            s_down,
            b_n: s.b_n.clone(),
            q_d: s.q_d.clone(),
            tau_e: s.external_torque.clone(),
            t1: s.t1.clone(),
            t2: s.t2.clone(),
            ids: Ids {
                up,
                down,
                q,
                monitor,
                r_up,
                r_down,
                r_q,
            },
            ws: Workspace::new(s.robot.as_ref()),
            r_up: z(),
            r_down: z(),
            r_q: z(),
            tau_s: z(),
            u_c: z(),
            y_c: z(),
            v1: z(),
            z1: z(),
            v2: z(),
            z2: z(),
            tau: z(),
            tau_ext: z(),
            qdd: z(),
        };
        Ok((sys, layout))
    }

    /// Both sides of the network at time `t` from the state and the received signals.
    fn sides(&mut self, x: &[f64], d: &Delayed<'_>) {
        let n = self.n;
        let (_q, rest) = x.split_at(n);
        let (qd, rest) = rest.split_at(n);
        let xc = &rest[..n];
        d.read_into(self.ids.r_down, &mut self.r_down);
        d.read_into(self.ids.r_up, &mut self.r_up);
        if let Some(r) = self.ids.r_q {
            d.read_into(r, &mut self.r_q);
        }
        let (b, s2b) = (self.b, self.sqrt2b);
        for i in 0..n {
            if self.arch == Architecture::Direct {
                // Fig 5.3: τ_s(t) = y_c(t − T2), u_c(t) = q̇(t − T1), (5.2).
                self.tau_s[i] = self.r_down[i];
                self.u_c[i] = self.r_up[i];
                self.y_c[i] = self.k1[i] * self.u_c[i] + self.k2[i] * (xc[i] - self.q_d[i]);
                continue;
            }
            // Robot side: (5.5)/(5.25)/(5.29) then (5.4) solved for τ_s ((5.31)) and v1.
            self.z1[i] = self.s_down * self.r_down[i];
            self.tau_s[i] = s2b * self.z1[i] + b * qd[i];
            self.v1[i] = self.z1[i] + s2b * qd[i];
            // Controller side: v2 from (5.5)/(5.25)/(5.29); (5.4) with (5.2) or (5.28) gives
            // (K1 + b) u_c + p = √(2b) v2 ((5.11)).
            self.v2[i] = self.s_up * self.r_up[i];
            let p = if self.arch == Architecture::PositionFeedback {
                self.k2[i] * (self.r_q[i] - self.q_d[i]) // (5.28): q(t − T1(t)) received
            } else {
                self.k2[i] * (xc[i] - self.q_d[i]) // (5.2)
            };
            self.u_c[i] = (s2b * self.v2[i] - p) / (self.k1[i] + b);
            self.y_c[i] = self.k1[i] * self.u_c[i] + p;
            self.z2[i] = (self.y_c[i] - b * self.u_c[i]) / s2b;
        }
    }
}

impl System for WaveSystem {
    fn state_dim(&self) -> usize {
        3 * self.n + ST_SCALARS
    }

    fn rhs(&mut self, t: f64, x: &[f64], d: &Delayed<'_>, dx: &mut [f64]) {
        let n = self.n;
        self.sides(x, d);
        let (q, qd) = (&x[..n], &x[n..2 * n]);
        match &self.tau_e {
            Some(te) => te.eval(t, &mut self.tau_ext),
            None => self.tau_ext.fill(0.0),
        }
        // Gravity compensation of the plant's own g(q), then (5.37): −τ_s + τ_e − B_n q̇.
        self.robot.gravity(q, &mut self.tau);
        for i in 0..n {
            self.tau[i] += -self.tau_s[i] + self.tau_ext[i] - self.b_n[i] * qd[i];
        }
        self.robot
            .forward_dynamics(q, qd, &self.tau, &mut self.ws, &mut self.qdd);
        dx[..n].copy_from_slice(qd);
        dx[n..2 * n].copy_from_slice(&self.qdd);
        dx[2 * n..3 * n].copy_from_slice(&self.u_c); // ẋ_c = u_c (5.2)
        let s = &mut dx[3 * n..];
        if self.arch.uses_waves() {
            let (r1, r2) = (1.0 - delay_rate(&self.t1, t), 1.0 - delay_rate(&self.t2, t));
            let sq = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>();
            // d/dt ½∫_{t−T(t)}^t |w|² = ½|w(t)|² − ½|w(t − T)|² (1 − Ṫ) (proof of Thm 5.2).
            s[ST_E1] = 0.5 * (sq(&self.v1) - sq(&self.r_up) * r1);
            s[ST_E2] = 0.5 * (sq(&self.z2) - sq(&self.r_down) * r2);
        } else {
            s[ST_E1] = 0.0;
            s[ST_E2] = 0.0;
        }
        let (mut dc, mut dn, mut we) = (0.0, 0.0, 0.0);
        for i in 0..n {
            dc += self.k1[i] * self.u_c[i] * self.u_c[i];
            dn += self.b_n[i] * qd[i] * qd[i];
            we += self.tau_ext[i] * qd[i];
        }
        s[ST_DC] = dc;
        s[ST_DN] = dn;
        s[ST_WE] = we;
    }

    fn outputs(&mut self, _t: f64, x: &[f64], d: &Delayed<'_>, out: &mut Outputs<'_>) {
        let n = self.n;
        self.sides(x, d);
        let (q, qd, xc) = (&x[..n], &x[n..2 * n], &x[2 * n..3 * n]);
        if self.arch.uses_waves() {
            out.set(self.ids.up, &self.v1);
            out.set(self.ids.down, &self.z2);
        } else {
            out.set(self.ids.up, qd);
            out.set(self.ids.down, &self.y_c);
        }
        if let Some(c) = self.ids.q {
            out.set(c, q);
        }
        if !out.wants(self.ids.monitor) {
            return; // the monitor (torques, energies) is recorded, never read
        }
        let kinetic = self.robot.kinetic_energy(q, qd, &mut self.ws);
        let pf = self.arch == Architecture::PositionFeedback;
        let mut potential = 0.0;
        for i in 0..n {
            // ½ K2 |x_c − q_d|² of (5.6), or ½ K2 |q − q_d|² of Theorem 5.3.
            let e = if pf { q[i] } else { xc[i] } - self.q_d[i];
            potential += 0.5 * self.k2[i] * e * e;
        }
        let s = &x[3 * n..];
        let channel = s[ST_E1] + s[ST_E2];
        let storage = kinetic + potential + if pf { 0.0 } else { channel };
        let m = out.channel_mut(self.ids.monitor);
        if m.len() != MON_BLOCKS * n + MON_SCALARS {
            return; // unknown id: the integrator reports the misuse
        }
        for (k, v) in [&self.tau_s, &self.u_c, &self.y_c, &self.z1, &self.v2]
            .into_iter()
            .enumerate()
        {
            m[k * n..(k + 1) * n].copy_from_slice(v);
        }
        let o = MON_BLOCKS * n;
        m[o] = kinetic;
        m[o + 1] = potential;
        m[o + 2] = channel;
        m[o + 3] = storage;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delay_rates_match_finite_differences() {
        let d = [
            Delay::constant(0.3).unwrap(),
            Delay::sinusoid(0.23, -0.19, 5.0 * std::f64::consts::PI / 3.0, 0.0).unwrap(),
            Delay::piecewise_linear(vec![0.0, 1.0, 2.0], vec![0.1, 0.3, 0.2]).unwrap(),
            Delay::sum(vec![
                Delay::constant(0.1).unwrap(),
                Delay::sinusoid(0.2, 0.05, 3.0, 0.4).unwrap(),
            ])
            .unwrap(),
        ];
        for (k, d) in d.iter().enumerate() {
            for t in [0.13, 0.77, 1.5, 3.3] {
                let e = 1e-6;
                let fd = (d.delay_secs(t + e) - d.delay_secs(t - e)) / (2.0 * e);
                assert!((delay_rate(d, t) - fd).abs() < 1e-6, "delay {k} at {t}");
            }
        }
    }
}
