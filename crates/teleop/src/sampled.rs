//! Sampled-data control of an arm (`robots.<i>.controller`, issue 16): the built-in law of
//! (4.5)/(4.7)/(4.10)/(4.11) evaluated at the ticks of the arm's own clock, or a law supplied
//! at run time ([`netrobots_experiment::Law`], a Python object through the binding).
//!
//! # What a tick sees, what is held
//! Arm `i`'s clock ticks at `t_k = k T_s` (`k = 0, 1, …`; the master's and the slave's periods
//! may differ, each arm its own clock). At `t_k` the law reads the arm's own state sampled,
//! `q_i(t_k)`, `q̇_i(t_k)`, and the other arm's `[X_j, Ẋ_j]` as its channel delivers them then
//! (`X_j(t_k − T_j(t_k))`, the right limit). Until `t_{k+1}`:
//! - the joint torque `τ_i` is held (the recorded `tau`);
//! - the built-in law's adaptation (4.11) is held as a *rate*: `Θ̂' = r_k = −Γ Y_kᵀ s_k`, which
//!   RK4 integrates exactly (up to rounding) into `Θ̂_{k+1} = Θ̂_k + T_s r_k`, forward Euler,
//!   the usual discretisation of a digital controller; the torque at `t_k` uses `Θ̂_k`. A tick
//!   never changes the state.
//!
//! Everything else stays continuous: the arms' dynamics (4.1), the human's force `F1` and the
//! environment's `F2` (walls, a passive environment: physics, evaluated on the live tip), the
//! channels and the storage quadratures. The recorded `e`, `ė`, `s` of a built-in sampled arm
//! are those of the live state (what the continuous law would compute there), so the storage
//! functionals of Theorems 4.1–4.3 are evaluated along the sampled trajectory.
//!
//! # A law supplied at run time (`kind = "python"`)
//! Its output is the arm's joint torque `τ_i` (`"tau"`, n entries), checked finite. It
//! receives `"X"` and `"Xdot"` (m entries each) of the *other* arm as delivered. Its
//! [`LawInfo`] carries `role` (`"master"` / `"slave"`), and in `extra`: `model` (this arm's
//! model as normalized, with `theta`, the regressor's true Θ), `controller`, `scenario`,
//! `base` (m), `K` (n), `adapt`, `Gamma` (p or null), `theta0` (p, canonical), `robots` (both
//! arms as normalized, each with its model's `theta`), `teleop` (the `[teleop]` table as
//! normalized: λ, `k_r`, `K_J`, delays, human, environment), and `lambda`, `k_r`, `K_J` (m) at
//! the top: enough to rebuild the built-in law. Such an arm's Θ̂ block of the state is frozen
//! at `theta0` (rate 0); its recorded `theta_hat` and `s` are NaN (the law's internals), and so
//! are the storage functionals (their `sᵀ M s`, `Θ̃ᵀ Γ⁻¹ Θ̃` need them): never a wrong number.
//! The human and contact forces still act and are recorded.
//!
//! A law's error, or a non-finite torque entry, stops the run at that tick as
//! `Status::Failed` naming the law (`controllers[0] returned tau[1] = nan at t = 0.513 s`),
//! with everything recorded before kept.

use std::ops::ControlFlow;

use netrobots_dde::{ClockId, Delayed, Layout};
use netrobots_experiment::SimError;
use netrobots_experiment::check::finite;
use netrobots_experiment::law::{Law, LawInfo, Sample};

use crate::doc::{ControllerKind, ControllerSpec};
use crate::system::{TeleopSystem, TipForce};

/// How one arm's control law runs, as validated from `robots.<i>.controller`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum ControllerMode {
    /// The continuous built-in law (no `sample_period`): today's behaviour, bit for bit.
    #[default]
    Continuous,
    /// The built-in law sampled every `period_secs`.
    Sampled {
        /// `T_s`, s.
        period_secs: f64,
    },
    /// A [`Law`] given at run time, sampled every `period_secs`.
    External {
        /// `T_s`, s.
        period_secs: f64,
    },
}

impl ControllerMode {
    /// The sample period, if sampled.
    pub fn period_secs(self) -> Option<f64> {
        match self {
            Self::Continuous => None,
            Self::Sampled { period_secs } | Self::External { period_secs } => Some(period_secs),
        }
    }
}

/// An arm's controller for a run: [`ControllerMode`] with the law itself.
pub enum ArmController {
    /// The continuous built-in law.
    Continuous,
    /// The built-in law sampled every `period_secs`.
    Sampled {
        /// `T_s`, s.
        period_secs: f64,
    },
    /// A law given at run time, told `info` by [`Law::reset`] before the run.
    Law {
        /// `T_s`, s.
        period_secs: f64,
        /// The law.
        law: Box<dyn Law>,
        /// What it is told.
        info: LawInfo,
    },
}

impl std::fmt::Debug for ArmController {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Continuous => f.write_str("Continuous"),
            Self::Sampled { period_secs } => write!(f, "Sampled({period_secs} s)"),
            Self::Law { period_secs, .. } => write!(f, "Law({period_secs} s)"),
        }
    }
}

/// Checks `robots.<i>.controller` against the step `dt`: `sample_period` finite, > 0 and
/// ≥ dt (at most one sample per step), required by `kind = "python"`.
pub(crate) fn check_controller(
    i: usize,
    spec: &Option<ControllerSpec>,
    dt: f64,
) -> Result<ControllerMode, SimError> {
    let Some(spec) = spec else {
        return Ok(ControllerMode::Continuous);
    };
    let path = format!("robots.{i}.controller.sample_period");
    let period = match spec.sample_period {
        None => None,
        Some(ts) => {
            finite(&path, ts)?;
            if ts <= 0.0 {
                return Err(SimError::invalid(path, ts, "must be positive"));
            }
            if ts < dt {
                return Err(SimError::invalid(
                    path,
                    ts,
                    format!("must be at least dt = {dt} s: at most one sample per step"),
                ));
            }
            Some(ts)
        }
    };
    Ok(match (spec.kind, period) {
        (ControllerKind::Builtin, None) => ControllerMode::Continuous,
        (ControllerKind::Builtin, Some(period_secs)) => ControllerMode::Sampled { period_secs },
        (ControllerKind::Python, Some(period_secs)) => ControllerMode::External { period_secs },
        (ControllerKind::Python, None) => {
            return Err(SimError::invalid(
                path,
                "(missing)",
                "kind = \"python\" needs a sample_period: the law is called at k·T_s and its \
                 torque held",
            ));
        }
    })
}

/// What a sampled arm holds from one tick to the next.
#[derive(Debug, Clone)]
pub(crate) struct Held {
    /// `τ_i(t_k)`, n entries.
    pub tau: Vec<f64>,
    /// `Θ̂'` over the interval, p entries (zero for a law given at run time).
    pub theta_rate: Vec<f64>,
}

/// A law given at run time and what it was told.
struct External {
    law: Box<dyn Law>,
    info: LawInfo,
}

/// The arms' clocks and laws (part of [`TeleopSystem`]).
#[derive(Default)]
pub(crate) struct Sampler {
    /// Arm `i`'s clock, when sampled.
    clocks: [Option<ClockId>; 2],
    laws: [Option<External>; 2],
    /// The derivative a tick's evaluation of the built-in law writes (discarded but for Θ̂').
    scratch: Vec<f64>,
    /// Why a law stopped the run (its message, naming it), once it did.
    pub failure: Option<String>,
}

impl std::fmt::Debug for Sampler {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Sampler")
            .field("clocks", &self.clocks)
            .field("external", &self.external())
            .field("failure", &self.failure)
            .finish()
    }
}

impl Sampler {
    /// Adds each sampled arm's clock to `layout` (the master's first) and keeps the laws;
    /// returns what each arm holds (None: continuous). Calls each law's [`Law::reset`]: an
    /// error there is kept as the run's failure (the run then stops at `t = 0`).
    pub(crate) fn new(
        layout: &mut Layout,
        controllers: [ArmController; 2],
        dims: [(usize, usize); 2],
        state_dim: usize,
    ) -> Result<(Self, [Option<Held>; 2]), netrobots_dde::DdeError> {
        let mut s = Self {
            scratch: vec![0.0; state_dim],
            ..Self::default()
        };
        let mut held = [None, None];
        for (i, c) in controllers.into_iter().enumerate() {
            let (n, p) = dims[i];
            let period = match c {
                ArmController::Continuous => continue,
                ArmController::Sampled { period_secs } => period_secs,
                ArmController::Law {
                    period_secs,
                    mut law,
                    info,
                } => {
                    if s.failure.is_none()
                        && let Err(e) = law.reset(&info)
                    {
                        s.failure = Some(format!("controllers[{i}] failed in reset: {e}"));
                    }
                    s.laws[i] = Some(External { law, info });
                    period_secs
                }
            };
            s.clocks[i] = Some(layout.add_clock(period, 0.0, &[])?);
            held[i] = Some(Held {
                tau: vec![0.0; n],
                theta_rate: vec![0.0; p],
            });
        }
        Ok((s, held))
    }

    /// Whether arm `i` is run by a law given at run time.
    pub(crate) fn is_external(&self, i: usize) -> bool {
        self.laws[i].is_some()
    }

    /// Which arms are (master first).
    pub(crate) fn external(&self) -> [bool; 2] {
        [self.is_external(0), self.is_external(1)]
    }
}

impl TeleopSystem {
    /// [`netrobots_dde::System::sample`]: arm `i` of `clock` samples its state and what it
    /// receives, and sets what it holds until its next tick (see the module docs). Never
    /// allocates (but for the text of a failure).
    pub(crate) fn sample_arm(
        &mut self,
        clock: ClockId,
        t: f64,
        x: &[f64],
        delayed: &Delayed<'_>,
    ) -> ControlFlow<()> {
        let Some(i) = (0..2).find(|&i| self.sampler.clocks[i] == Some(clock)) else {
            return ControlFlow::Continue(());
        };
        if self.sampler.failure.is_some() {
            return ControlFlow::Break(());
        }
        delayed.read_into(self.rd[i], &mut self.remote[i]);
        let arm = &mut self.arms[i];
        let mut held = arm.held.take().expect("a sampled arm holds its torque");
        let flow = match &mut self.sampler.laws[i] {
            None => {
                // The built-in law at the tick: the continuous evaluation on the sampled
                // values (held is taken out, so it computes the law itself).
                let force = if i == 0 {
                    TipForce::Human(&self.human)
                } else {
                    TipForce::Environment(&self.environment)
                };
                let dxdt = &mut self.sampler.scratch;
                arm.evaluate(
                    &mut self.kernels[i],
                    t,
                    x,
                    &self.remote[i],
                    &self.coupling,
                    force,
                    dxdt,
                );
                held.tau.copy_from_slice(&arm.tau[..arm.n]);
                let th = arm.off + 2 * arm.n;
                held.theta_rate.copy_from_slice(&dxdt[th..th + arm.p]);
                ControlFlow::Continue(())
            }
            Some(ext) => {
                let (n, m, off) = (arm.n, arm.nt, arm.off);
                let s = Sample {
                    t_secs: t,
                    q: &x[off..off + n],
                    qd: &x[off + n..off + 2 * n],
                    received: &self.remote[i][..2 * m],
                };
                match ext.law.sample(&s, &mut held.tau) {
                    Err(e) => {
                        self.sampler.failure =
                            Some(format!("controllers[{i}] failed at t = {} s: {e}", secs(t)));
                        ControlFlow::Break(())
                    }
                    Ok(()) => match held.tau.iter().position(|v| !v.is_finite()) {
                        Some(k) => {
                            let (out, v) = (ext.info.output.0, held.tau[k]);
                            let v = if v.is_nan() {
                                "nan".into()
                            } else {
                                v.to_string()
                            };
                            self.sampler.failure = Some(format!(
                                "controllers[{i}] returned {out}[{k}] = {v} at t = {} s",
                                secs(t)
                            ));
                            ControlFlow::Break(())
                        }
                        None => ControlFlow::Continue(()),
                    },
                }
            }
        };
        arm.held = Some(held);
        flow
    }
}

/// A tick's time for a message: at most nine decimals, trailing zeros dropped.
fn secs(t: f64) -> String {
    let s = format!("{t:.9}");
    s.trim_end_matches('0').trim_end_matches('.').to_owned()
}
