//! Running a [`SetpointScenario`]: [`SetpointScenario::run`] and its [`SetpointResult`].
//!
//! The loop is stepped by the RK4 delay integrator of `netrobots-dde` with breaking points
//! (`max_break_order = 3`). At `t = 0` the controller's wave `z2` switches on (zero history,
//! nonzero value); it reaches the robot at `T2`, whose reply `v1` jumps there and reaches the
//! controller at `T1 + T2`, and so on every round trip. The integrator computes these times
//! before the run (`t − T(t) = ξ`, following each wave around its loop), lands a shortened step
//! on each, reads left limits in the last stage and right limits in the next step, and never
//! interpolates across a jump: the switch-on costs no order. Recorded values at a jump are
//! right limits. (Section 5.5 says the control torque reaches the robot after `T1 + T2`; with
//! (5.4)/(5.5) and zero history it arrives at `T2`, because the controller's `K2 (x_c − q_d)`
//! makes `z2(0) ≠ 0`: `tests/causality.rs`.) Instability is a status, never a panic: the run stops as
//! `Status::Diverged` when `|q_i|` or `|q̇_i|` passes the scenario's `divergence_limit`
//! or a value becomes non-finite.

use netrobots_dde::{Integrator, Params, StepOutcome};
use netrobots_experiment::Status;
use netrobots_experiment::law::Law;

use crate::bounds::Bounds;
use crate::error::WavesError;
use crate::sampled::{External, law_info};
use crate::scenario::SetpointScenario;
use crate::system::{
    AnyWaveSystem, MON_BLOCKS, ST_DC, ST_DN, ST_E1, ST_E2, ST_SCALARS, ST_WE, ST_WR,
};

/// The storage functional along the run, one entry per recorded sample.
///
/// `total` is the functional of the scenario's theorem: (5.6)/(5.7) for Theorem 5.1 and (5.26)
/// for Theorem 5.2 (`kinetic + potential + channel`), Theorem 5.3's
/// `½ q̇ᵀ M q̇ + ½ (q − q_d)ᵀ K2 (q − q_d)` (`kinetic + potential`) for the position-feedback
/// architecture, and `kinetic + ½ K2 |x_c − q_d|²` for direct transmission.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StorageTrace {
    /// `½ q̇ᵀ M(q) q̇`.
    pub kinetic: Vec<f64>,
    /// `½ Σ K2_i (x_c,i − q_d,i)²`, or with `q` in place of `x_c` for position feedback.
    pub potential: Vec<f64>,
    /// Energy held by the channels, `½ ∫_{t−T1(t)}^t |v1|² + ½ ∫_{t−T2(t)}^t |z2|²` (zero for
    /// direct transmission).
    pub channel: Vec<f64>,
    /// The forward channel's part of `channel`, `E1` (robot → controller; over a packet link
    /// the energy sent minus the energy delivered, `system.rs`).
    pub channel_forward: Vec<f64>,
    /// The backward channel's part of `channel`, `E2` (controller → robot).
    pub channel_backward: Vec<f64>,
    /// The theorem's storage functional (see the type docs).
    pub total: Vec<f64>,
    /// `∫_0^t Σ K1_i u_ci²`, the dissipation of (5.8).
    pub dissipated_control: Vec<f64>,
    /// `∫_0^t Σ B_n,i q̇_i²`, the natural damping's dissipation (5.37).
    pub dissipated_natural: Vec<f64>,
    /// `∫_0^t τ_eᵀ q̇`, the supply of (5.8).
    pub external_work: Vec<f64>,
    /// `−∫_0^t Σ K2_i (s_i − q_d,i) q̇_d,i` (`s = x_c`, or `q` for position feedback): the work
    /// a moving reference does on the storage's spring; zero for a set point (beyond the
    /// dissertation: (5.8) assumes `q̇_d = 0`).
    pub reference_work: Vec<f64>,
}

impl StorageTrace {
    /// Empty traces with room for `len` samples.
    fn with_capacity(len: usize) -> Self {
        let v = || Vec::with_capacity(len);
        Self {
            kinetic: v(),
            potential: v(),
            channel: v(),
            channel_forward: v(),
            channel_backward: v(),
            total: v(),
            dissipated_control: v(),
            dissipated_natural: v(),
            external_work: v(),
            reference_work: v(),
        }
    }

    /// The passivity balance `S(t) − S(0) + D_c + D_n − W_e − W_r` at sample `i`: zero for
    /// Theorem 5.1 ((5.8) integrated), `≤ 0` for Theorem 5.2 ((5.27)); with a moving reference
    /// the same identity with its work `W_r` as a second supply (for the scattering
    /// architectures still an identity of the loop, so it checks the integration).
    pub fn balance(&self, i: usize) -> f64 {
        self.total[i] - self.total[0] + self.dissipated_control[i] + self.dissipated_natural[i]
            - self.external_work[i]
            - self.reference_work[i]
    }
}

/// Everything recorded in a run. Per-joint signals are row-major: sample `i`, joint `j` at
/// `i * dof + j` (use [`SetpointResult::row`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SetpointResult {
    /// Number of joints.
    pub dof: usize,
    /// Sample times, seconds.
    pub t_secs: Vec<f64>,
    /// Configuration `q`, rad.
    pub q: Vec<f64>,
    /// The reference `q_d(t)` at the sample times, rad (the set point repeated for Chapter 5).
    pub q_d: Vec<f64>,
    /// Velocity `q̇`, rad/s.
    pub qdot: Vec<f64>,
    /// Controller state `x_c` of (5.2), rad (position feedback integrates `u_c` too, unused).
    pub x_c: Vec<f64>,
    /// Torque `τ_s` applied to the robot (it enters (5.1) as `−τ_s`), robot units.
    pub tau_s: Vec<f64>,
    /// Controller input `u_c`, rad/s.
    pub u_c: Vec<f64>,
    /// Controller output `y_c`, robot torque units.
    pub y_c: Vec<f64>,
    /// Wave `v1` sent by the robot (zero for direct transmission).
    pub v1: Vec<f64>,
    /// Wave `z1` received by the robot.
    pub z1: Vec<f64>,
    /// Wave `z2` sent by the controller.
    pub z2: Vec<f64>,
    /// Wave `v2` received by the controller.
    pub v2: Vec<f64>,
    /// Storage functional and its budget.
    pub storage: StorageTrace,
    /// How the run ended.
    pub status: Status,
    /// The sufficient conditions and predictions for this scenario.
    pub bounds: Bounds,
    /// Number of breaking points the integrator landed on (scheduled up to `t_final`).
    pub breaking_points: usize,
    /// Integration steps taken (regular and shortened).
    pub steps: usize,
    /// The packet counts of the channels with a link: `("forward" | "backward", counts)`.
    pub links: Vec<(&'static str, netrobots_dde::links::Counters)>,
    /// Their recorded samples: `link.forward.*` (received by the controller, a signal of the
    /// run) and `link.backward.*` (received by the robot), see
    /// [`netrobots_experiment::link::link_signals`].
    pub link_signals: Vec<netrobots_experiment::Signal>,
    /// Their first value changes ([`netrobots_experiment::link::link_log_json`]) by channel.
    pub link_logs: Vec<(&'static str, serde_json::Value)>,
}

impl SetpointResult {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t_secs.len()
    }

    /// Whether nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.t_secs.is_empty()
    }

    /// Sample `i` of a per-joint signal (`&r.q`, `&r.tau_s`, …).
    pub fn row<'a>(&self, signal: &'a [f64], i: usize) -> &'a [f64] {
        &signal[i * self.dof..(i + 1) * self.dof]
    }

    /// The last recorded configuration.
    pub fn final_q(&self) -> &[f64] {
        self.row(&self.q, self.len() - 1)
    }

    /// `max_j |q_j(t) − q_d,j(t)|` over the samples with `t ≥ from_secs`, against the recorded
    /// reference.
    pub fn tracking_error_after(&self, from_secs: f64) -> f64 {
        (0..self.len())
            .filter(|&i| self.t_secs[i] >= from_secs)
            .flat_map(|i| {
                let (q, r) = (self.row(&self.q, i), self.row(&self.q_d, i));
                q.iter()
                    .zip(r)
                    .map(|(a, b)| (a - b).abs())
                    .collect::<Vec<_>>()
            })
            .fold(0.0, f64::max)
    }

    /// `max_j |q_j − q_d,j|` over the samples with `t ≥ from_secs`.
    pub fn max_error_after(&self, q_d: &[f64], from_secs: f64) -> f64 {
        (0..self.len())
            .filter(|&i| self.t_secs[i] >= from_secs)
            .flat_map(|i| {
                self.row(&self.q, i)
                    .iter()
                    .zip(q_d)
                    .map(|(a, b)| (a - b).abs())
                    .collect::<Vec<_>>()
            })
            .fold(0.0, f64::max)
    }
}

impl SetpointScenario {
    /// Validates, builds the delay system and runs it to `t_final_secs`.
    pub fn run(&self) -> Result<SetpointResult, WavesError> {
        self.run_with(Some(3))
    }

    /// As [`SetpointScenario::run`] with the integrator's breaking-point depth (`None`: a plain
    /// fixed grid that steps across the wave jumps; for comparisons).
    pub fn run_with(&self, max_break_order: Option<u32>) -> Result<SetpointResult, WavesError> {
        let mut run = self.start(max_break_order)?;
        let status = loop {
            if let Some(status) = run.step()? {
                break status;
            }
        };
        Ok(run.finish(status))
    }

    /// Validates, builds the delay system and its integrator at `t = 0`: a run to step
    /// ([`WaveRun::step`]) and collect ([`WaveRun::finish`]).
    pub fn start(&self, max_break_order: Option<u32>) -> Result<WaveRun<'_>, WavesError> {
        self.validate()?;
        self.start_checked(Bounds::of(self), max_break_order)
    }

    /// As [`SetpointScenario::start`] for a scenario whose every field was already checked
    /// (the document's validation, `crate::doc`, which names the user's paths) and whose
    /// [`Bounds`] were computed then: nothing is checked or computed twice.
    pub fn start_checked(
        &self,
        bounds: Bounds,
        max_break_order: Option<u32>,
    ) -> Result<WaveRun<'_>, WavesError> {
        self.start_checked_with(bounds, max_break_order, None)
    }

    /// As [`SetpointScenario::start`] with the remote controller run by `law` at the ticks of
    /// [`SetpointScenario::sample_period_secs`] (required): it returns the wave `z2` (direct:
    /// `y_c`) from what the controller received (module `sampled` of this crate, and
    /// [`netrobots_experiment::LawInfo`] for what it is told; `extra` is merged into
    /// `LawInfo::extra`). A law's error or a non-finite output stops the run as
    /// [`Status::Failed`] at that tick.
    pub fn start_with_law(
        &self,
        law: Box<dyn Law>,
        extra: serde_json::Value,
    ) -> Result<WaveRun<'_>, WavesError> {
        self.validate()?;
        self.start_checked_with(Bounds::of(self), Some(3), Some((law, extra)))
    }

    /// [`SetpointScenario::start_checked`] with an optional external law (see
    /// [`SetpointScenario::start_with_law`]).
    pub fn start_checked_with(
        &self,
        bounds: Bounds,
        max_break_order: Option<u32>,
        law: Option<(Box<dyn Law>, serde_json::Value)>,
    ) -> Result<WaveRun<'_>, WavesError> {
        debug_assert!(self.validate().is_ok(), "{:?}", self.validate());
        if law.is_some() && self.sample_period_secs.is_none() {
            return Err(WavesError::Invalid {
                field: "sample_period_secs".into(),
                why: "an external law needs a sample period".into(),
            });
        }
        let external = law.map(|(law, extra)| External {
            law,
            info: law_info(self, extra),
        });
        let (mut sys, layout) = AnyWaveSystem::new(self, external)?;
        let n = sys.n();
        let ids = sys.ids();
        let offsets = [
            layout.channel_offset(ids.up).unwrap_or(0),
            layout.channel_offset(ids.down).unwrap_or(0),
            layout.channel_offset(ids.monitor).unwrap_or(0),
        ];
        let params = Params {
            dt_secs: self.dt_secs,
            record_every: self.record_every,
            max_break_order,
            max_breaking_points: 1_000_000,
            ..Params::default()
        };
        let mut integ = Integrator::new(layout, params)?;
        let mut x0 = vec![0.0; 3 * n + ST_SCALARS];
        x0[..n].copy_from_slice(&self.q0);
        x0[2 * n..3 * n].copy_from_slice(&self.x_c0);
        sys.reset(&mut integ, &x0, self.t_final_secs)?;
        Ok(WaveRun {
            scenario: self,
            sys,
            integ,
            bounds,
            offsets,
        })
    }
}

/// A Chapter-5 run in progress (see [`SetpointScenario::start`]).
pub struct WaveRun<'a> {
    scenario: &'a SetpointScenario,
    sys: AnyWaveSystem,
    integ: Integrator,
    bounds: Bounds,
    /// Offsets of the up, down and monitor channels in a recorded sample's channel values.
    offsets: [usize; 3],
}

impl WaveRun<'_> {
    /// Simulated time reached, s.
    pub fn time_secs(&self) -> f64 {
        self.integ.time_secs()
    }

    /// Integration steps taken so far.
    pub fn steps_taken(&self) -> usize {
        self.integ.steps_taken()
    }

    /// One integration step; the status once the run has ended (finished, or diverged past
    /// the scenario's `divergence_limit` or to a non-finite value).
    pub fn step(&mut self) -> Result<Option<Status>, WavesError> {
        let n = self.sys.n();
        let outcome = self.sys.step(&mut self.integ)?;
        let x = self.integ.state();
        let limit = self.scenario.divergence_limit;
        // One test per step for all of q, q̇ (`!(|v| ≤ limit)` holds for NaN too); the entry
        // is looked for only when one is over.
        let within = |v: &f64| v.abs() <= limit;
        let all_within = x[..2 * n].iter().fold(true, |all, v| all & within(v));
        if !all_within
            && let Some(k) = x[..2 * n].iter().position(|v| !within(v))
            && x[k].is_finite()
        {
            let (what, unit) = if k < n {
                ("q", "rad")
            } else {
                ("qdot", "rad/s")
            };
            return Ok(Some(Status::Diverged {
                t_secs: self.integ.time_secs(),
                reason: format!(
                    "|{what}_{}| = {:.4e} {unit} exceeded divergence_limit",
                    k % n,
                    x[k].abs()
                ),
            }));
        }
        Ok(match outcome {
            StepOutcome::Continue => None,
            StepOutcome::Done(netrobots_dde::Status::Finished) => Some(Status::Finished),
            StepOutcome::Done(netrobots_dde::Status::Diverged { t_secs, reason }) => {
                Some(Status::Diverged {
                    t_secs,
                    reason: format!("integrator: {reason}"),
                })
            }
            StepOutcome::Done(netrobots_dde::Status::Stopped { t_secs }) => Some(Status::Failed {
                t_secs,
                reason: self
                    .sys
                    .sampler()
                    .and_then(|h| h.error.clone())
                    .unwrap_or_else(|| "the controller stopped the run".into()),
            }),
        })
    }

    /// What was recorded, ending with `status`.
    pub fn finish(self, status: Status) -> SetpointResult {
        let n = self.sys.n();
        let [up_off, down_off, mon_off] = self.offsets;
        let integ = self.integ;
        let rec = integ.recording();
        let len = rec.len();
        let mut r = SetpointResult {
            dof: n,
            t_secs: rec.times_secs().to_vec(),
            q: Vec::with_capacity(len * n),
            q_d: Vec::with_capacity(len * n),
            qdot: Vec::with_capacity(len * n),
            x_c: Vec::with_capacity(len * n),
            tau_s: Vec::with_capacity(len * n),
            u_c: Vec::with_capacity(len * n),
            y_c: Vec::with_capacity(len * n),
            v1: Vec::with_capacity(len * n),
            z1: Vec::with_capacity(len * n),
            z2: Vec::with_capacity(len * n),
            v2: Vec::with_capacity(len * n),
            storage: StorageTrace::with_capacity(len),
            status,
            bounds: self.bounds,
            breaking_points: integ.breaking_points().len(),
            steps: integ.steps_taken(),
            links: [
                ("forward", self.sys.ids().r_up),
                ("backward", self.sys.ids().r_down),
            ]
            .into_iter()
            .filter_map(|(name, r)| Some((name, integ.link_counters(r)?)))
            .collect(),
            link_signals: Vec::new(),
            link_logs: Vec::new(),
        };
        {
            use netrobots_experiment::link::{LinkSignal, link_logs, link_signals};
            let ids = self.sys.ids();
            let links = [
                LinkSignal {
                    key: "forward",
                    reader: ids.r_up,
                    robot: None,
                    unit: "",
                },
                LinkSignal {
                    key: "backward",
                    reader: ids.r_down,
                    robot: Some(0),
                    unit: "",
                },
            ];
            link_signals(rec, &links, &mut r.link_signals);
            r.link_logs = link_logs(&integ, &links);
        }
        let waves = self.scenario.architecture.uses_waves();
        let mut q_d = vec![0.0; self.scenario.q_d.dim()];
        for i in 0..len {
            let x = rec.state(i);
            let c = rec.channel_values(i);
            r.q.extend_from_slice(&x[..n]);
            self.scenario.q_d.eval(rec.times_secs()[i], &mut q_d);
            r.q_d.extend_from_slice(&q_d);
            r.qdot.extend_from_slice(&x[n..2 * n]);
            r.x_c.extend_from_slice(&x[2 * n..3 * n]);
            let m = &c[mon_off..];
            r.tau_s.extend_from_slice(&m[..n]);
            r.u_c.extend_from_slice(&m[n..2 * n]);
            r.y_c.extend_from_slice(&m[2 * n..3 * n]);
            r.z1.extend_from_slice(&m[3 * n..4 * n]);
            r.v2.extend_from_slice(&m[4 * n..5 * n]);
            if waves {
                r.v1.extend_from_slice(&c[up_off..up_off + n]);
                r.z2.extend_from_slice(&c[down_off..down_off + n]);
            } else {
                r.v1.extend(std::iter::repeat_n(0.0, n));
                r.z2.extend(std::iter::repeat_n(0.0, n));
            }
            let o = MON_BLOCKS * n;
            let st = &mut r.storage;
            st.kinetic.push(m[o]);
            st.potential.push(m[o + 1]);
            st.channel.push(m[o + 2]);
            st.total.push(m[o + 3]);
            let s = &x[3 * n..];
            debug_assert!((s[ST_E1] + s[ST_E2] - m[o + 2]).abs() <= 1e-9 * (1.0 + m[o + 2].abs()));
            st.channel_forward.push(s[ST_E1]);
            st.channel_backward.push(s[ST_E2]);
            st.dissipated_control.push(s[ST_DC]);
            st.dissipated_natural.push(s[ST_DN]);
            st.external_work.push(s[ST_WE]);
            st.reference_work.push(s[ST_WR]);
        }
        if self.sys.sampler().is_some_and(|h| h.is_external()) {
            // An external law's gains are its own: the terms built from the document's K1, K2
            // would be another controller's (module `sampled`).
            let st = &mut r.storage;
            for v in [
                &mut st.potential,
                &mut st.total,
                &mut st.dissipated_control,
                &mut st.reference_work,
            ] {
                v.fill(f64::NAN);
            }
        }
        r
    }
}
