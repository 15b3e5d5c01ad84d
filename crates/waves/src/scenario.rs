//! The run description: [`SetpointScenario`], the four [`Architecture`]s of Chapter 5, the
//! external torque table [`ExternalTorque`], and validation.
//!
//! Units follow the robot model: for the Omni (grams, metres, seconds) torques are mN·m, so
//! `k1`, `b`, `b_n` are mN·m·s/rad and `k2` is mN·m/rad; for a planar arm in SI they are N·m·s/rad
//! and N·m/rad. Angles are radians, times seconds.

use std::sync::Arc;

use netrobots_dde::{Delay, Table};
use netrobots_dynamics::Robot;

use crate::error::WavesError;

/// How the robot and its controller (5.2) talk across the delayed network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Architecture {
    /// Fig 5.3: `u_c(t) = q̇(t − T1)`, `τ_s(t) = y_c(t − T2)`, no scattering (the unstable
    /// baseline of Section 5.3, citing reference \[7\]).
    Direct,
    /// Fig 5.4: scattering variables (5.4), transmission (5.5) `z1(t) = z2(t − T2)`,
    /// `v2(t) = v1(t − T1)`; Theorem 5.1.
    Scattering,
    /// Fig 5.5: scattering with rate-dependent gains (5.25) `z1(t) = d2 z2(t − T2(t))`,
    /// `v2(t) = d1 v1(t − T1(t))`, `d_i² < 1 − max Ṫ_i` (5.24); Theorem 5.2.
    RateScaled,
    /// Fig 5.6: the velocity goes as a wave, the position directly; controller (5.28)
    /// `y_c = K1 u_c + K2 (q(t − T1(t)) − q_d)`, transmission (5.29), torque (5.31);
    /// Theorem 5.3 and, with natural damping, Corollary 5.1.
    PositionFeedback,
}

impl Architecture {
    /// Whether the architecture sends scattering (wave) variables.
    pub fn uses_waves(self) -> bool {
        !matches!(self, Self::Direct)
    }

    /// Short name: `"direct"`, `"scattering"`, `"rate_scaled"`, `"position_feedback"`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Direct => "direct",
            Self::Scattering => "scattering",
            Self::RateScaled => "rate_scaled",
            Self::PositionFeedback => "position_feedback",
        }
    }
}

/// The controller's reference `q_d(t)`, rad: the constant set point of Chapter 5, or — beyond
/// the dissertation (its Section 6.3: "the system was considered only for set-point control") —
/// a moving one.
///
/// It enters each architecture where the set point does: the controller's spring,
/// `p = K2 (x_c − q_d(t))` of (5.2) (direct, scattering, rate-scaled) or
/// `p = K2 (q(t − T1(t)) − q_d(t))` of (5.28) (position feedback), evaluated at the
/// controller's own clock `t` (the reference is generated on the controller's side, so it is
/// not delayed). No velocity feed-forward is added: the laws are the text's with `q_d → q_d(t)`.
///
/// ```
/// use netrobots_waves::Reference;
/// let r = Reference::sinusoid(vec![0.4], vec![0.1], vec![2.0], vec![0.0]).unwrap();
/// let (mut q, mut v) = ([0.0], [0.0]);
/// r.eval(0.0, &mut q);
/// r.rate(0.0, &mut v);
/// assert_eq!((q, v), ([0.4], [0.2])); // q_d(0) = offset, q̇_d(0) = amplitude · ω
/// assert!(Reference::Constant(vec![0.4]).constant().is_some());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub enum Reference {
    /// The set point of Chapter 5, rad.
    Constant(Vec<f64>),
    /// `q_d,i(t) = offset_i + amplitude_i sin(omega_i t + phase_i)`, per joint.
    Sinusoid {
        /// rad.
        offset: Vec<f64>,
        /// rad.
        amplitude: Vec<f64>,
        /// rad/s, ≥ 0.
        omega_rad_per_s: Vec<f64>,
        /// rad.
        phase_rad: Vec<f64>,
    },
    /// Piecewise linear in time (rad per row), held outside its knots (the one edge rule of
    /// [`Table`]). The integrator does not land on the knots: each kink costs RK4 one local
    /// `O(h²)` error, as for the external torque.
    Table(Table),
}

impl From<Vec<f64>> for Reference {
    fn from(q_d: Vec<f64>) -> Self {
        Self::Constant(q_d)
    }
}

impl Reference {
    /// A sinusoid; every vector of one length, finite, `omega ≥ 0` (errors name
    /// `q_d.<field>[i]`).
    pub fn sinusoid(
        offset: Vec<f64>,
        amplitude: Vec<f64>,
        omega_rad_per_s: Vec<f64>,
        phase_rad: Vec<f64>,
    ) -> Result<Self, WavesError> {
        let r = Self::Sinusoid {
            offset,
            amplitude,
            omega_rad_per_s,
            phase_rad,
        };
        r.validate(r.dim())?;
        Ok(r)
    }

    /// Number of joints it gives.
    pub fn dim(&self) -> usize {
        match self {
            Self::Constant(v) => v.len(),
            Self::Sinusoid { offset, .. } => offset.len(),
            Self::Table(t) => t.dim(),
        }
    }

    /// The set point when the reference is constant (a sinusoid of zero amplitude or a table
    /// with one row are not: they take the moving reference's road, the same numbers).
    pub fn constant(&self) -> Option<&[f64]> {
        match self {
            Self::Constant(v) => Some(v),
            _ => None,
        }
    }

    /// Whether it is a moving reference (not [`Reference::Constant`]).
    pub fn is_moving(&self) -> bool {
        self.constant().is_none()
    }

    /// Short name: `"constant"`, `"sinusoid"`, `"table"`.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Constant(_) => "constant",
            Self::Sinusoid { .. } => "sinusoid",
            Self::Table(_) => "table",
        }
    }

    /// Writes `q_d(t)` (rad) into `out[..dim]`.
    #[inline]
    pub fn eval(&self, t_secs: f64, out: &mut [f64]) {
        match self {
            Self::Constant(v) => out[..v.len()].copy_from_slice(v),
            Self::Sinusoid {
                offset,
                amplitude,
                omega_rad_per_s,
                phase_rad,
            } => {
                for i in 0..offset.len() {
                    out[i] = offset[i]
                        + amplitude[i] * (omega_rad_per_s[i] * t_secs + phase_rad[i]).sin();
                }
            }
            Self::Table(tab) => tab.eval(t_secs, out),
        }
    }

    /// Writes `q̇_d(t)` (rad/s) into `out[..dim]`: zero for a constant, the slope of the
    /// segment `[t_k, t_{k+1})` holding `t` for a table (zero outside its knots).
    #[inline]
    pub fn rate(&self, t_secs: f64, out: &mut [f64]) {
        match self {
            Self::Constant(v) => out[..v.len()].fill(0.0),
            Self::Sinusoid {
                amplitude,
                omega_rad_per_s,
                phase_rad,
                ..
            } => {
                for i in 0..amplitude.len() {
                    let w = omega_rad_per_s[i];
                    out[i] = amplitude[i] * w * (w * t_secs + phase_rad[i]).cos();
                }
            }
            Self::Table(tab) => {
                let (ts, d) = (tab.times(), tab.dim());
                let k = ts.partition_point(|&x| x <= t_secs);
                if k == 0 || k == ts.len() {
                    out[..d].fill(0.0);
                } else {
                    let (a, b) = (tab.row(k - 1), tab.row(k));
                    let h = ts[k] - ts[k - 1];
                    for i in 0..d {
                        out[i] = (b[i] - a[i]) / h;
                    }
                }
            }
        }
    }

    /// `q_d(t)` as a vector.
    pub fn at(&self, t_secs: f64) -> Vec<f64> {
        let mut out = vec![0.0; self.dim()];
        self.eval(t_secs, &mut out);
        out
    }

    /// Checks lengths (`n` joints) and values; errors name `q_d` or `q_d.<field>[i]`.
    pub fn validate(&self, n: usize) -> Result<(), WavesError> {
        let check = |name: &str, v: &[f64], nonneg: bool| check_vec(name, v, n, false, nonneg);
        match self {
            Self::Constant(v) => check("q_d", v, false),
            Self::Sinusoid {
                offset,
                amplitude,
                omega_rad_per_s,
                phase_rad,
            } => {
                check("q_d.offset", offset, false)?;
                check("q_d.amplitude", amplitude, false)?;
                check("q_d.omega", omega_rad_per_s, true)?;
                check("q_d.phase", phase_rad, false)
            }
            Self::Table(t) if t.dim() != n => Err(WavesError::WrongLength {
                field: "q_d.values".into(),
                expected: n,
                got: t.dim(),
            }),
            Self::Table(_) => Ok(()), // a Table is valid by construction
        }
    }
}

/// An external torque `τ_e(t)` of (5.1) given as a piecewise-linear table, held constant before
/// the first and after the last knot.
///
/// The integrator does not land steps on the knots (a kink of `τ_e` costs RK4 one local
/// `O(h²)` error per knot).
///
/// ```
/// use netrobots_waves::ExternalTorque;
/// // 10 mN·m on joint 1 between 1 s and 2 s, ramped over 10 ms.
/// let tau = ExternalTorque::new(
///     vec![1.0, 1.01, 2.0, 2.01],
///     vec![vec![0.0, 0.0], vec![10.0, 0.0], vec![10.0, 0.0], vec![0.0, 0.0]],
/// ).unwrap();
/// let mut out = [0.0; 2];
/// tau.eval(1.5, &mut out);
/// assert_eq!(out, [10.0, 0.0]);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct ExternalTorque {
    /// The knots, with the one edge rule of [`Table`] (held before the first time and after
    /// the last).
    table: Table,
}

impl ExternalTorque {
    /// Builds the table: `times_secs` finite and strictly increasing, one torque row (all of
    /// the same length, finite) per time.
    pub fn new(times_secs: Vec<f64>, torques: Vec<Vec<f64>>) -> Result<Self, WavesError> {
        let field = "external_torque.times_secs";
        if times_secs.is_empty() || times_secs.len() != torques.len() {
            return Err(WavesError::Invalid {
                field: field.into(),
                why: format!(
                    "need at least one knot and one torque row per knot (got {} times, {} rows)",
                    times_secs.len(),
                    torques.len()
                ),
            });
        }
        if times_secs.iter().any(|t| !t.is_finite()) || times_secs.windows(2).any(|w| w[1] <= w[0])
        {
            return Err(WavesError::Invalid {
                field: field.into(),
                why: "times must be finite and strictly increasing".into(),
            });
        }
        let n = torques[0].len();
        for (i, row) in torques.iter().enumerate() {
            if row.len() != n {
                return Err(WavesError::WrongLength {
                    field: format!("external_torque.torques[{i}]"),
                    expected: n,
                    got: row.len(),
                });
            }
            if let Some((j, v)) = row.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(WavesError::value(
                    format!("external_torque.torques[{i}][{j}]"),
                    *v,
                    "must be finite",
                ));
            }
        }
        let table = Table::new(times_secs, torques).map_err(|e| WavesError::Invalid {
            field: field.into(),
            why: e.to_string(),
        })?;
        Ok(Self { table })
    }

    /// Number of torque components per knot.
    pub fn dim(&self) -> usize {
        self.table.dim()
    }

    /// Writes `τ_e(t)` into `out` (length [`ExternalTorque::dim`]).
    pub fn eval(&self, t_secs: f64, out: &mut [f64]) {
        self.table.eval(t_secs, out);
    }
}

/// One set-point run of Chapter 5: a robot (5.1)/(5.37) with its gravity compensated, the
/// controller (5.2) or (5.28), and two delayed channels.
///
/// Every per-joint vector has one entry per joint of `robot`. Gains are diagonal.
///
/// ```
/// use std::sync::Arc;
/// use netrobots_dde::Delay;
/// use netrobots_dynamics::{Omni, OmniParams};
/// use netrobots_waves::{Architecture, Status, SetpointScenario};
/// let omni = Arc::new(Omni::new(OmniParams::default()).unwrap());
/// let (t1, t2) = (Delay::constant(0.3).unwrap(), Delay::constant(0.2).unwrap());
/// let (k1, k2) = (vec![40.0; 3], vec![400.0, 600.0, 600.0]);
/// let q_d = vec![0.4, 0.5, 0.3];
/// let mut s = SetpointScenario::new(omni, Architecture::Scattering, k1, k2, 40.0, q_d, t1, t2);
/// s.t_final_secs = 1.0;
/// s.dt_secs = 2e-3;
/// let r = s.run().unwrap();
/// assert_eq!(r.status, Status::Finished);
/// assert_eq!(s.architecture, Architecture::Scattering);
/// assert!((r.bounds.round_trip_secs - 0.5).abs() < 1e-12);
/// ```
#[derive(Debug, Clone)]
pub struct SetpointScenario {
    /// The plant. Its own gravity `g(q)` is cancelled exactly by the compensation (ERRATA 17).
    pub robot: Arc<dyn Robot>,
    /// Which of Figs 5.3–5.6 connects robot and controller.
    pub architecture: Architecture,
    /// Damping gain `K1` of (5.2)/(5.28), per joint, > 0 (mN·m·s/rad for the Omni).
    pub k1: Vec<f64>,
    /// Stiffness gain `K2` of (5.2)/(5.28), per joint, > 0 (mN·m/rad for the Omni).
    pub k2: Vec<f64>,
    /// Wave impedance `b` of (5.4), > 0 (units of `k1`). Theorems 5.1 and 5.3 take `b = K1`.
    /// Ignored by [`Architecture::Direct`].
    pub b: f64,
    /// Gain `d1` of (5.25) on the robot-to-controller wave, in (0, 1]; only
    /// [`Architecture::RateScaled`] uses it. Checked against (5.24) in the bounds.
    pub d1: f64,
    /// Gain `d2` of (5.25) on the controller-to-robot wave, in (0, 1]; see `d1`.
    pub d2: f64,
    /// Natural damping `B_n` of (5.37), per joint, ≥ 0 (units of `k1`). Zero gives (5.1).
    pub b_n: Vec<f64>,
    /// Initial configuration `q(0)`, rad. The robot starts at rest (`q̇(0) = 0`).
    pub q0: Vec<f64>,
    /// Initial controller state `x_c(0)` of (5.2), rad (Theorem 5.1: `x_c(0) = q(0)` for
    /// regulation; otherwise (5.22) predicts the offset).
    pub x_c0: Vec<f64>,
    /// The reference `q_d(t)`, rad: the set point of Chapter 5 ([`Reference::Constant`]), or a
    /// moving reference (beyond the dissertation, see [`Reference`]).
    pub q_d: Reference,
    /// Robot-to-controller delay `T1(t)`, seconds.
    pub t1: Delay,
    /// Controller-to-robot delay `T2(t)`, seconds.
    pub t2: Delay,
    /// External torque `τ_e(t)` of (5.1); `None` is zero.
    pub external_torque: Option<ExternalTorque>,
    /// The remote controller's sample period `T_s`, seconds (`≥ dt_secs`, finite): `None` is
    /// the continuous controller of the text; `Some` evaluates it at `t_k = k T_s` on what it
    /// has received then and holds its output (`crate::sampled`'s docs; format
    /// `setpoint.controller.sample_period`).
    pub sample_period_secs: Option<f64>,
    /// A packet link on the forward channel (robot → controller, `setpoint.link_forward`,
    /// issue 19): the wave `v1` (and position feedback's `q`, held after an expiry) as packets.
    /// `None`: the continuous channel.
    pub link_forward: Option<netrobots_dde::ReaderLink>,
    /// A packet link on the backward channel (controller → robot, `setpoint.link_backward`):
    /// the wave `z2` (direct: `y_c`) as packets.
    pub link_backward: Option<netrobots_dde::ReaderLink>,
    /// Fixed RK4 step, seconds (≤ the smallest delay). Default of the presets `1e-3`.
    pub dt_secs: f64,
    /// End of the run, seconds.
    pub t_final_secs: f64,
    /// Record every `record_every` steps (and the last node), ≥ 1.
    pub record_every: usize,
    /// The run is reported [`crate::Status::Diverged`] when some `|q_i|` (rad) or `|q̇_i|`
    /// (rad/s) exceeds this. Default of the presets `1e3`.
    pub divergence_limit: f64,
}

impl SetpointScenario {
    /// A scenario with the given robot, architecture, gains and delays; `q0 = x_c0 = 0`,
    /// `b_n = 0`, `d1 = d2 = 1`, `dt = 1 ms`, `t_final = 10 s`, `record_every = 10`,
    /// `divergence_limit = 1e3`, no external torque.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        robot: Arc<dyn Robot>,
        architecture: Architecture,
        k1: Vec<f64>,
        k2: Vec<f64>,
        b: f64,
        q_d: Vec<f64>,
        t1: Delay,
        t2: Delay,
    ) -> Self {
        let n = robot.dof();
        Self {
            robot,
            architecture,
            k1,
            k2,
            b,
            d1: 1.0,
            d2: 1.0,
            b_n: vec![0.0; n],
            q0: vec![0.0; n],
            x_c0: vec![0.0; n],
            q_d: Reference::Constant(q_d),
            t1,
            t2,
            external_torque: None,
            sample_period_secs: None,
            link_forward: None,
            link_backward: None,
            dt_secs: 1e-3,
            t_final_secs: 10.0,
            record_every: 10,
            divergence_limit: 1e3,
        }
    }

    /// Checks every field; errors name the field.
    pub fn validate(&self) -> Result<(), WavesError> {
        let n = self.robot.dof();
        self.q_d.validate(n)?;
        let vecs: [(&str, &Vec<f64>, bool, bool); 5] = [
            ("k1", &self.k1, true, false),
            ("k2", &self.k2, true, false),
            ("b_n", &self.b_n, false, true),
            ("q0", &self.q0, false, false),
            ("x_c0", &self.x_c0, false, false),
        ];
        for (name, v, positive, nonneg) in vecs {
            check_vec(name, v, n, positive, nonneg)?;
        }
        if self.architecture.uses_waves() && !(self.b.is_finite() && self.b > 0.0) {
            return Err(WavesError::value(
                "b",
                self.b,
                "wave impedance must be finite and > 0",
            ));
        }
        if self.architecture == Architecture::RateScaled {
            for (name, d) in [("d1", self.d1), ("d2", self.d2)] {
                if !(d.is_finite() && d > 0.0 && d <= 1.0) {
                    return Err(WavesError::value(name, d, "must lie in (0, 1]"));
                }
            }
        }
        if !(self.dt_secs.is_finite() && self.dt_secs > 0.0) {
            return Err(WavesError::value(
                "dt_secs",
                self.dt_secs,
                "must be finite and > 0",
            ));
        }
        if let Some(ts) = self.sample_period_secs {
            if !(ts.is_finite() && ts >= self.dt_secs) {
                return Err(WavesError::value(
                    "sample_period_secs",
                    ts,
                    "must be finite and >= dt_secs (at most one sample per step)",
                ));
            }
        }
        if !(self.t_final_secs.is_finite() && self.t_final_secs >= self.dt_secs) {
            return Err(WavesError::value(
                "t_final_secs",
                self.t_final_secs,
                "must be finite and at least one step",
            ));
        }
        if self.record_every == 0 {
            return Err(WavesError::value("record_every", 0.0, "must be >= 1"));
        }
        if self.divergence_limit.is_nan() || self.divergence_limit <= 0.0 {
            return Err(WavesError::value(
                "divergence_limit",
                self.divergence_limit,
                "must be > 0",
            ));
        }
        for (name, d) in [("t1", &self.t1), ("t2", &self.t2)] {
            d.validate().map_err(|e| WavesError::Invalid {
                field: name.into(),
                why: e.to_string(),
            })?;
            netrobots_experiment::delay::check_delay(d, self.dt_secs).map_err(|(value, why)| {
                WavesError::Invalid {
                    field: name.into(),
                    why: format!("{value}: {why}"),
                }
            })?;
        }
        if let Some(tau) = &self.external_torque {
            if tau.dim() != n {
                return Err(WavesError::WrongLength {
                    field: "external_torque.torques".into(),
                    expected: n,
                    got: tau.dim(),
                });
            }
        }
        Ok(())
    }
}

/// Checks a per-joint vector: `n` entries, finite, `> 0` when `positive`, `>= 0` when `nonneg`;
/// errors name `<name>[i]`.
fn check_vec(
    name: &str,
    v: &[f64],
    n: usize,
    positive: bool,
    nonneg: bool,
) -> Result<(), WavesError> {
    if v.len() != n {
        return Err(WavesError::WrongLength {
            field: name.into(),
            expected: n,
            got: v.len(),
        });
    }
    for (i, &x) in v.iter().enumerate() {
        if !x.is_finite() {
            return Err(WavesError::value(
                format!("{name}[{i}]"),
                x,
                "must be finite",
            ));
        }
        if positive && x <= 0.0 {
            return Err(WavesError::value(format!("{name}[{i}]"), x, "must be > 0"));
        }
        if nonneg && x < 0.0 {
            return Err(WavesError::value(format!("{name}[{i}]"), x, "must be >= 0"));
        }
    }
    Ok(())
}
