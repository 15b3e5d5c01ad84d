//! Chapter-5 scenarios: one robot and its set-point controller on two sides of a delayed
//! network (docs/scenario.md, "Set-point scenarios (Chapter 5)").
//!
//! A set-point scenario is told apart from a Chapter 2–3 one by its top-level `[setpoint]` table.
//! It has exactly one `[[robots]]` entry (`model` as in Chapters 2–3 and `q0`, no controller), no
//! `coupling`, `trajectory` or `edges`:
//!
//! ```text
//! serde_json::Value ──SetpointDoc::from_value──► SetpointDoc ──validate_setpoint──►
//!     SetpointPlan (an Experiment over a SetpointScenario) ──start──► SetpointRun ──drive──► Run
//! ```
//!
//! The robot model and the delay tables are those of [`crate::scenario`] (`ModelSpec`,
//! `DelaySpec` of `netrobots-experiment`), built by the same code as for Chapters 2–3; the physics is this crate
//! (Figs 5.3–5.6, Theorems 5.1–5.3, Corollary 5.1). Every error names its field path
//! (`setpoint.K2.1`, `setpoint.delay_forward.mean`, `robots.0.model.masses.1`).
//!
//! ```
//! use netrobots_experiment::{Control, Experiment, Status};
//! use netrobots_waves::doc::validate_setpoint_value;
//! let v = serde_json::json!({
//!     "name": "scattering", "t_final": 2.0, "dt": 2e-3, "record_every": 10,
//!     "robots": [{"model": {"kind": "omni"}}],
//!     "setpoint": {"architecture": "scattering", "K1": 40.0, "K2": [400.0, 600.0, 600.0],
//!                  "b": 40.0, "q_d": [0.4, 0.5, 0.3],
//!                  "delay_forward": {"kind": "constant", "value": 0.3},
//!                  "delay_backward": {"kind": "constant", "value": 0.2}},
//! });
//! let plan = validate_setpoint_value(&v)?;
//! let run = plan.run(&mut Control::default())?;
//! assert_eq!(run.status, Status::Finished);
//! // Theorem 5.1: the storage decreases by exactly ∫ K1 |u_c|² (5.8).
//! assert!(run.metrics["energy_balance_residual"] < 1e-3);
//! // A wrong value names its field:
//! let mut bad = v.clone();
//! bad["setpoint"]["K2"][1] = serde_json::json!(-1.0);
//! assert_eq!(validate_setpoint_value(&bad).unwrap_err().path(), "setpoint.K2.1");
//! # Ok::<(), netrobots_experiment::SimError>(())
//! ```

use netrobots_experiment::check::{
    careless_warnings, finite_vec, gain, max_rise, positive, recording_size, time_span,
    torque_table,
};
use netrobots_experiment::spec::one_u64;
use std::collections::BTreeMap;

use netrobots_dde::{Delay, DelayModel};
use serde::{Deserialize, Serialize};

use netrobots_experiment::delay::required_channel_delay;
use netrobots_experiment::error::Errors;
use netrobots_experiment::law::check_laws;
use netrobots_experiment::link::{LinkTable, check_over, link_metrics, reader_link};
use netrobots_experiment::model::{build_model, energy_unit, torque_unit};
use netrobots_experiment::spec::{DelaySpec, Gain, HistorySpec, HumanSpec, ModelSpec};
use netrobots_experiment::{
    Experiment, Kind, Laws, Run, Signal, SimError, Status, Stepper, show_vec,
};

use crate::{Architecture, Bounds, SetpointResult, SetpointScenario, WaveRun, WavesError};

fn default_divergence_limit() -> f64 {
    1e3
}
fn default_history() -> HistorySpec {
    HistorySpec::Zero
}

/// A Chapter-5 scenario (docs/scenario.md). Field names follow the file format exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SetpointDoc {
    /// Free text, required.
    pub name: String,
    /// Optional free text.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// Optional: the dissertation figure it redraws.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub figure: Option<String>,
    /// Simulated time span, s (> 0).
    pub t_final: f64,
    /// Fixed RK4 step, s (> 0, ≤ t_final, ≤ the smallest delay).
    pub dt: f64,
    /// Record every k steps (≥ 1). Default 1.
    #[serde(default = "one_u64")]
    pub record_every: u64,
    /// The seed of the packet links' losses and jitter (each link's derives from it and its
    /// channel's name, `"forward"` / `"backward"`). Default 0.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub seed: u64,
    /// Stop as diverged when some `|q_i|` (rad) or `|q̇_i|` (rad/s) exceeds this (the same
    /// field in every chapter). Default 1e3.
    #[serde(default = "default_divergence_limit")]
    pub divergence_limit: f64,
    /// What each side reads for `t − T < 0` (the same field in every chapter). Chapter 5 takes
    /// only `"zero"`, its default: "signals are assumed to be equal to zero for t < 0" (seed
    /// line 1511); the other two are refused (see [`validate_setpoint`]).
    ///
    /// ```
    /// use netrobots_waves::doc::validate_setpoint_value;
    /// let mut v = serde_json::json!({
    ///     "name": "s", "t_final": 1.0, "dt": 2e-3, "robots": [{"model": {"kind": "omni"}}],
    ///     "setpoint": {"architecture": "scattering", "K1": 40.0, "K2": 400.0, "b": 40.0,
    ///                  "q_d": [0.4, 0.5, 0.3],
    ///                  "delay_forward": {"kind": "constant", "value": 0.3},
    ///                  "delay_backward": {"kind": "constant", "value": 0.2}},
    ///     "history": "zero",
    /// });
    /// assert!(validate_setpoint_value(&v).is_ok());
    /// for other in ["initial_state", "constant_state"] {
    ///     v["history"] = serde_json::json!(other);
    ///     let err = validate_setpoint_value(&v).unwrap_err();
    ///     assert_eq!(err.path(), "history");
    ///     assert!(err.to_string().contains("seed line 1511"));
    /// }
    /// ```
    #[serde(default = "default_history")]
    pub history: HistorySpec,
    /// Exactly one robot.
    pub robots: Vec<SetpointRobot>,
    /// The controller and the network.
    pub setpoint: SetpointSpec,
}

/// The `[[robots]]` entry of a set-point scenario: a model and its initial configuration
/// (it starts at rest).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SetpointRobot {
    /// `q(0)`, rad. Default zeros.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub q0: Option<Vec<f64>>,
    /// The plant (as in Chapters 2–3).
    pub model: ModelSpec,
}

/// Which of Figs 5.3–5.6 connects the robot and its controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ArchitectureSpec {
    /// Fig 5.3, no scattering.
    Direct,
    /// Fig 5.4, Theorem 5.1.
    Scattering,
    /// Fig 5.5, (5.25), Theorem 5.2.
    RateScaled,
    /// Fig 5.6, (5.28)–(5.31), Theorem 5.3 / Corollary 5.1.
    PositionFeedback,
}

impl From<ArchitectureSpec> for Architecture {
    fn from(a: ArchitectureSpec) -> Self {
        match a {
            ArchitectureSpec::Direct => Self::Direct,
            ArchitectureSpec::Scattering => Self::Scattering,
            ArchitectureSpec::RateScaled => Self::RateScaled,
            ArchitectureSpec::PositionFeedback => Self::PositionFeedback,
        }
    }
}

/// The `[setpoint]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SetpointSpec {
    /// `"direct"` | `"scattering"` | `"rate_scaled"` | `"position_feedback"`.
    pub architecture: ArchitectureSpec,
    /// Damping gain `K1` of (5.2)/(5.28): a number or n entries, > 0.
    #[serde(rename = "K1")]
    pub k1: Gain,
    /// Stiffness gain `K2`: a number or n entries, > 0.
    #[serde(rename = "K2")]
    pub k2: Gain,
    /// Wave impedance `b` of (5.4), > 0; required unless `architecture = "direct"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub b: Option<f64>,
    /// `[d1, d2]` of (5.25), each in (0, 1]; required for `"rate_scaled"`, refused otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub d: Option<Vec<f64>>,
    /// Natural damping `B_n` of (5.37): a number or n entries, ≥ 0. Default 0.
    #[serde(rename = "B_n", default, skip_serializing_if = "Option::is_none")]
    pub b_n: Option<Gain>,
    /// The reference, rad: a set point of n entries (Chapter 5), or a moving reference (beyond
    /// the dissertation, Section 6.3): a sinusoid or a table ([`QdSpec`]).
    pub q_d: QdSpec,
    /// Controller state `x_c(0)`, rad. Default `q0`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x_c0: Option<Vec<f64>>,
    /// `T1(t)`, robot → controller.
    pub delay_forward: DelaySpec,
    /// `T2(t)`, controller → robot.
    pub delay_backward: DelaySpec,
    /// External torque `τ_e(t)` of (5.1): piecewise linear, held outside. Default none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub external_torque: Option<HumanSpec>,
    /// The remote controller's timing and who runs it ([`ControllerSpec`]). Default: the
    /// continuous built-in controller of the text.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller: Option<ControllerSpec>,
    /// A packet link on the forward channel (robot → controller; issue 19, docs/scenario.md
    /// "Packet links"). Default none: the continuous channel.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link_forward: Option<LinkTable>,
    /// A packet link on the backward channel (controller → robot).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link_backward: Option<LinkTable>,
}

/// Who runs a controller: the engine (`"builtin"`) or an object given at run time
/// (`"python"`, a [`netrobots_experiment::Law`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// The law of the architecture, (5.2)/(5.28).
    #[default]
    Builtin,
    /// A law supplied at run time (needs `sample_period`).
    Python,
}

/// `setpoint.controller`: the remote controller of Figs 5.3–5.6 as a sampled-data controller
/// (issue 16). Absent, or without `sample_period` and `kind = "builtin"`: the continuous law.
///
/// ```
/// use netrobots_waves::doc::validate_setpoint_value;
/// let text = include_str!(concat!(
///     env!("CARGO_MANIFEST_DIR"),
///     "/../../python/netrobots/presets/ch5.position_feedback.toml"
/// ));
/// let mut v: serde_json::Value = toml::from_str(text).unwrap();
/// v["setpoint"]["controller"] = serde_json::json!({"sample_period": 1e-3});
/// assert_eq!(validate_setpoint_value(&v)?.scenario().sample_period_secs, Some(1e-3));
/// v["setpoint"]["controller"] = serde_json::json!({"sample_period": 1e-4}); // < dt
/// let err = validate_setpoint_value(&v).unwrap_err();
/// assert_eq!(err.path(), "setpoint.controller.sample_period");
/// v["setpoint"]["controller"] = serde_json::json!({"kind": "python"});
/// assert_eq!(validate_setpoint_value(&v).unwrap_err().path(), "setpoint.controller.sample_period");
/// # Ok::<(), netrobots_experiment::SimError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// `"builtin"` (default) or `"python"`.
    #[serde(default)]
    pub kind: ControllerKind,
    /// `T_s`, s: finite, `≥ dt` (at most one sample per step; need not be a multiple of `dt`).
    /// Required for `"python"`; absent for `"builtin"`: continuous.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample_period: Option<f64>,
}

/// `setpoint.q_d`: a set point, or a moving reference `q_d(t)` (docs/scenario.md).
///
/// - an array of n angles, rad: the set point of Chapter 5;
/// - `{ offset, amplitude, omega, phase }`: `q_d,i(t) = offset_i + amplitude_i sin(omega_i t +
///   phase_i)`, each n entries (rad, rad, rad/s ≥ 0, rad; `phase` default zeros);
/// - `{ times, values }`: piecewise linear (s; one row of n angles in rad per time), held
///   outside its knots, the edge rule of every table of the format.
///
/// ```
/// use netrobots_waves::doc::validate_setpoint_value;
/// let mut v = serde_json::json!({
///     "name": "s", "t_final": 1.0, "dt": 2e-3, "robots": [{"model": {"kind": "omni"}}],
///     "setpoint": {"architecture": "scattering", "K1": 40.0, "K2": 400.0, "b": 40.0,
///                  "q_d": {"offset": [0.4, 0.5, 0.3], "amplitude": [0.1, 0.0, 0.0],
///                          "omega": [1.0, 1.0, 1.0]},
///                  "delay_forward": {"kind": "constant", "value": 0.3},
///                  "delay_backward": {"kind": "constant", "value": 0.2}},
/// });
/// assert_eq!(validate_setpoint_value(&v)?.scenario().q_d.kind(), "sinusoid");
/// v["setpoint"]["q_d"]["omega"][2] = serde_json::json!(-1.0);
/// assert_eq!(validate_setpoint_value(&v).unwrap_err().path(), "setpoint.q_d.omega.2");
/// v["setpoint"]["q_d"] = serde_json::json!({"times": [0.0, 1.0], "values": [[0.0, 0.0, 0.0]]});
/// assert_eq!(validate_setpoint_value(&v).unwrap_err().path(), "setpoint.q_d.values");
/// # Ok::<(), netrobots_experiment::SimError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub enum QdSpec {
    /// A set point, rad.
    SetPoint(Vec<f64>),
    /// A sinusoid or a table.
    Moving(MovingQd),
}

/// The table form of `setpoint.q_d` (see [`QdSpec`]): either the sinusoid's fields or the
/// table's, not both.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MovingQd {
    /// Sinusoid: the mean, rad, n entries.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset: Option<Vec<f64>>,
    /// Sinusoid: the amplitude, rad, n entries.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub amplitude: Option<Vec<f64>>,
    /// Sinusoid: the angular frequency, rad/s, n entries ≥ 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub omega: Option<Vec<f64>>,
    /// Sinusoid: the phase, rad, n entries; default zeros.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phase: Option<Vec<f64>>,
    /// Table: strictly increasing times, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub times: Option<Vec<f64>>,
    /// Table: one row of n angles (rad) per time.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub values: Option<Vec<Vec<f64>>>,
}

impl Serialize for QdSpec {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Self::SetPoint(v) => v.serialize(s),
            Self::Moving(m) => m.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for QdSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::{MapAccess, SeqAccess, Visitor, value::MapAccessDeserializer};
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = QdSpec;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(
                    "an array of angles (a set point) or a table {offset, amplitude, omega, \
                     phase} or {times, values}",
                )
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<QdSpec, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = seq.next_element::<f64>()? {
                    v.push(x);
                }
                Ok(QdSpec::SetPoint(v))
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<QdSpec, A::Error> {
                MovingQd::deserialize(MapAccessDeserializer::new(map)).map(QdSpec::Moving)
            }
        }
        d.deserialize_any(V)
    }
}

/// The checked reference of `setpoint.q_d` (every error names its path).
fn reference(spec: &QdSpec, n: usize) -> Result<crate::Reference, SimError> {
    let path = "setpoint.q_d";
    let m = match spec {
        QdSpec::SetPoint(v) => {
            return finite_vec(path, v, n, "one per joint").map(crate::Reference::Constant);
        }
        QdSpec::Moving(m) => m,
    };
    let sinusoid = [&m.offset, &m.amplitude, &m.omega, &m.phase];
    let names = ["offset", "amplitude", "omega", "phase"];
    let is_table = m.times.is_some() || m.values.is_some();
    if is_table {
        if let Some(k) = sinusoid.iter().position(|f| f.is_some()) {
            return Err(SimError::invalid(
                format!("{path}.{}", names[k]),
                "(given)",
                "a table reference {times, values} takes no sinusoid field",
            ));
        }
        let (Some(times), Some(values)) = (&m.times, &m.values) else {
            let missing = if m.times.is_none() { "times" } else { "values" };
            return Err(SimError::invalid(
                format!("{path}.{missing}"),
                "(missing)",
                "a table reference needs times (s) and values (one row of angles per time)",
            ));
        };
        let h = HumanSpec {
            times: times.clone(),
            values: values.clone(),
        };
        torque_table(path, &h, n)?;
        let tab = netrobots_dde::Table::new(h.times, h.values).map_err(|e| {
            SimError::invalid(format!("{path}.times"), show_vec(times), e.to_string())
        })?;
        return Ok(crate::Reference::Table(tab));
    }
    let mut got = Vec::with_capacity(4);
    for (k, f) in sinusoid.iter().enumerate() {
        let p = format!("{path}.{}", names[k]);
        match f {
            Some(v) => {
                let v = finite_vec(&p, v, n, "one per joint")?;
                if k == 2 {
                    if let Some((i, w)) = v.iter().enumerate().find(|(_, w)| **w < 0.0) {
                        return Err(SimError::invalid(
                            format!("{p}.{i}"),
                            w,
                            "must be >= 0 (rad/s)",
                        ));
                    }
                }
                got.push(v);
            }
            None if k == 3 => got.push(vec![0.0; n]),
            None => {
                return Err(SimError::invalid(
                    p,
                    "(missing)",
                    "a sinusoid reference needs offset, amplitude and omega (phase optional), \
                     or give a table {times, values}",
                ));
            }
        }
    }
    let phase = got.pop().expect("four fields");
    let omega = got.pop().expect("four fields");
    let amplitude = got.pop().expect("four fields");
    let offset = got.pop().expect("four fields");
    crate::Reference::sinusoid(offset, amplitude, omega, phase).map_err(waves_fault)
}

/// Whether a JSON-like scenario is a set-point (Chapter 5) one: it has a `setpoint` table.
pub fn is_setpoint(value: &serde_json::Value) -> bool {
    value.get("setpoint").is_some()
}

impl SetpointDoc {
    /// Reads a set-point scenario: unknown fields (`coupling`, `edges`, a robot's
    /// `controller`, …), missing fields and wrong types are errors naming the field path.
    pub fn from_value(value: &serde_json::Value) -> Result<Self, SimError> {
        netrobots_experiment::spec::read_doc(value)
    }

    /// The scenario as a JSON value (the inverse of [`SetpointDoc::from_value`]).
    pub fn to_value(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("a set-point scenario always serializes")
    }
}

/// A validated set-point scenario, ready to run.
#[derive(Debug, Clone)]
/// Valid by construction: built only by [`validate_setpoint`] from a document (every check
/// naming the user's path), read through its accessors, never changed after.
pub struct SetpointPlan {
    /// What the user gave.
    doc: SetpointDoc,
    /// The physics.
    scenario: SetpointScenario,
    /// Its sufficient conditions and predictions, computed once.
    bounds: Bounds,
    /// Bypassed theorem assumptions (the bounds' violations) and careless input, in words.
    warnings: Vec<String>,
}

impl SetpointPlan {
    /// The document as the user gave it.
    pub fn doc(&self) -> &SetpointDoc {
        &self.doc
    }
    /// The physics' input it built.
    pub fn scenario(&self) -> &SetpointScenario {
        &self.scenario
    }
    /// The sufficient conditions and predictions of its theorems.
    pub fn bounds(&self) -> &Bounds {
        &self.bounds
    }
}

fn delay(path: &str, spec: &DelaySpec, dt: f64) -> Result<Delay, SimError> {
    required_channel_delay(
        path,
        spec,
        dt,
        "Chapter 5 needs a delay on each direction (at least dt)",
    )
}

/// A `netrobots_waves` error after the document's checks: a fault of the engine (every field
/// it checks was checked here first, naming the user's path).
fn waves_fault(e: WavesError) -> SimError {
    match e {
        WavesError::Dde(e) => SimError::Integrator(e),
        e => SimError::Fault(e.to_string()),
    }
}

/// Reads and validates a JSON-like set-point scenario.
pub fn validate_setpoint_value(value: &serde_json::Value) -> Result<SetpointPlan, SimError> {
    validate_setpoint(&SetpointDoc::from_value(value)?)
}

/// Every semantic check of a set-point scenario (each failure names the field path), giving
/// the physics' [`SetpointScenario`].
pub fn validate_setpoint(doc: &SetpointDoc) -> Result<SetpointPlan, SimError> {
    let steps = time_span(doc.t_final, doc.dt, doc.record_every)?;
    let (t_final, dt) = (doc.t_final, doc.dt);
    if doc.history != HistorySpec::Zero {
        // The waves are algebraic channels computed from each other's delayed values: a past
        // "held at t = 0" would be a fixed point of the wave loop, not a function of the
        // state; and the channel energies E1, E2 of the storage (5.6)/(5.7) start from nothing
        // in transit.
        return Err(SimError::invalid(
            "history",
            doc.history.as_str(),
            "Chapter 5 takes only \"zero\": the text assumes every signal zero for t < 0 \
             (seed line 1511), its wave variables are computed from each other's delayed \
             values (a past held at t = 0 would be a fixed point of the wave loop, not a \
             function of the state) and the channel energies of its storage functions start \
             from nothing in transit",
        ));
    }
    if doc.robots.len() != 1 {
        return Err(SimError::invalid(
            "robots",
            format!("{} robots", doc.robots.len()),
            "a set-point scenario has exactly one robot",
        ));
    }
    let spec = &doc.robots[0];
    let robot = build_model(0, &spec.model)?;
    let n = robot.dof();
    recording_size(
        steps / doc.record_every as f64 + 2.0,
        12 * n + 8,
        doc.record_every,
    )?;
    // The fields below do not depend on each other: all are checked, every wrong one reported.
    let sp = &doc.setpoint;
    let arch: Architecture = sp.architecture.into();
    let mut errors = Errors::default();
    let q0 = errors.keep(match &spec.q0 {
        Some(v) => finite_vec("robots.0.q0", v, n, "one per joint"),
        None => Ok(vec![0.0; n]),
    });
    let k1 = errors.keep(gain("setpoint.K1", &sp.k1, n, "one per joint", true));
    let k2 = errors.keep(gain("setpoint.K2", &sp.k2, n, "one per joint", true));
    let b = errors.keep(wave_impedance(sp, arch, k1.as_deref()));
    let d = errors.keep(rate_gains(sp, arch));
    let b_n = errors.keep(match &sp.b_n {
        Some(g) => gain("setpoint.B_n", g, n, "one per joint", false),
        None => Ok(vec![0.0; n]),
    });
    let q_d = errors.keep(reference(&sp.q_d, n));
    let x_c0 = errors.keep(match &sp.x_c0 {
        Some(v) => finite_vec("setpoint.x_c0", v, n, "one per joint"),
        None => Ok(q0.clone().unwrap_or_default()),
    });
    let t1 = errors.keep(delay("setpoint.delay_forward", &sp.delay_forward, dt));
    let t2 = errors.keep(delay("setpoint.delay_backward", &sp.delay_backward, dt));
    let external_torque = errors.keep(match &sp.external_torque {
        None => Ok(None),
        Some(h) => external_torque(h, n).map(Some),
    });
    let links = [
        ("setpoint.link_forward", &sp.link_forward, &t1, "forward"),
        ("setpoint.link_backward", &sp.link_backward, &t2, "backward"),
    ]
    .map(|(path, table, delay, channel)| match (table, delay) {
        (Some(t), Some(d)) => errors.keep(
            reader_link(path, t, dt, doc.seed, channel, vec![true]).and_then(|l| {
                if let Some(l) = &l {
                    check_over(l, d)?;
                }
                Ok(l)
            }),
        ),
        _ => Some(None),
    });
    let limit = errors.keep(positive("divergence_limit", doc.divergence_limit));
    let sample_period = errors.keep(sample_period(sp.controller.as_ref(), dt));
    errors.finish()?;
    let checked = "every field was checked above";
    let (q0, k1, k2, b, (d1, d2)) = (
        q0.expect(checked),
        k1.expect(checked),
        k2.expect(checked),
        b.expect(checked),
        d.expect(checked),
    );
    let (b_n, q_d, x_c0) = (
        b_n.expect(checked),
        q_d.expect(checked),
        x_c0.expect(checked),
    );
    let (t1, t2) = (t1.expect(checked), t2.expect(checked));
    let (external_torque, limit) = (external_torque.expect(checked), limit.expect(checked));

    let mut s = SetpointScenario::new(robot, arch, k1, k2, b, Vec::new(), t1, t2);
    s.q_d = q_d;
    s.d1 = d1;
    s.d2 = d2;
    s.b_n = b_n;
    s.q0 = q0;
    s.x_c0 = x_c0;
    s.external_torque = external_torque;
    s.dt_secs = dt;
    s.t_final_secs = t_final;
    s.record_every = doc.record_every as usize;
    s.divergence_limit = limit;
    s.sample_period_secs = sample_period.expect(checked);
    let [link_forward, link_backward] = links;
    s.link_forward = link_forward.expect(checked);
    s.link_backward = link_backward.expect(checked);
    // Every field the physics' own `SetpointScenario::validate` checks was checked above,
    // naming the user's path; the run does not check again (`start_checked`).
    let bounds = Bounds::of(&s);
    let mut warnings: Vec<String> = bounds
        .violations
        .iter()
        .map(|v| format!("{}: {v}", arch.name()))
        .collect();
    warnings.extend(careless_warnings(
        t_final,
        dt,
        doc.record_every,
        &[
            ("setpoint.delay_forward".into(), s.t1.max_delay_secs()),
            ("setpoint.delay_backward".into(), s.t2.max_delay_secs()),
        ],
    ));
    Ok(SetpointPlan {
        doc: doc.clone(),
        scenario: s,
        bounds,
        warnings,
    })
}

/// `setpoint.controller.sample_period`: finite, `≥ dt`; required for `kind = "python"`.
fn sample_period(c: Option<&ControllerSpec>, dt: f64) -> Result<Option<f64>, SimError> {
    let path = "setpoint.controller.sample_period";
    let Some(c) = c else { return Ok(None) };
    match c.sample_period {
        None if c.kind == ControllerKind::Python => Err(SimError::invalid(
            path,
            "(missing)",
            "a Python controller is sampled: give sample_period (s), e.g. 1e-3",
        )),
        None => Ok(None),
        Some(ts) => {
            positive(path, ts)?;
            if ts < dt {
                return Err(SimError::invalid(
                    path,
                    ts,
                    format!("must be >= dt = {dt} s (at most one sample per step)"),
                ));
            }
            Ok(Some(ts))
        }
    }
}

/// Whether the document's remote controller is run by an external law.
fn is_python(doc: &SetpointDoc) -> bool {
    doc.setpoint
        .controller
        .as_ref()
        .is_some_and(|c| c.kind == ControllerKind::Python)
}

/// `LawInfo::extra` of the document's external law (module `sampled` adds the scenario's
/// gains): `model` (kind and parameters as normalized, `theta` the regressor's Θ),
/// `controller` (the table as normalized), `scenario` (its name), `q_d`, `delay_forward`,
/// `delay_backward` as normalized.
fn law_extra(plan: &SetpointPlan) -> serde_json::Value {
    let norm = normalized_setpoint(plan);
    let robot = &plan.scenario.robot;
    let mut theta = vec![0.0; robot.n_params()];
    robot.params(&mut theta);
    let mut model = serde_json::to_value(norm.robots[0].model.with_defaults())
        .expect("a model always serializes");
    model["theta"] = theta.into();
    let sp = &norm.setpoint;
    serde_json::json!({
        "model": model,
        "controller": json(&sp.controller),
        "scenario": norm.name,
        "q_d": json(&sp.q_d),
        "delay_forward": json(&sp.delay_forward),
        "delay_backward": json(&sp.delay_backward),
    })
}

/// A document's field as JSON.
fn json<T: Serialize>(v: &T) -> serde_json::Value {
    serde_json::to_value(v).expect("a document's field always serializes")
}

fn wave_impedance(
    sp: &SetpointSpec,
    arch: Architecture,
    k1: Option<&[f64]>,
) -> Result<f64, SimError> {
    Ok(match sp.b {
        Some(b) => positive("setpoint.b", b)?,
        // direct transmission uses no waves: b only shows K1 (the text's choice of b = K1)
        None if arch == Architecture::Direct => k1.map_or(1.0, |k| k[0]),
        None => {
            return Err(SimError::invalid(
                "setpoint.b",
                "(missing)",
                format!(
                    "the wave impedance is required for architecture {:?}",
                    arch.name()
                ),
            ));
        }
    })
}

fn rate_gains(sp: &SetpointSpec, arch: Architecture) -> Result<(f64, f64), SimError> {
    Ok(match (&sp.d, arch) {
        (Some(d), Architecture::RateScaled) => {
            if d.len() != 2 {
                return Err(SimError::invalid(
                    "setpoint.d",
                    show_vec(d),
                    "must be [d1, d2] (robot → controller, controller → robot)",
                ));
            }
            for (i, x) in d.iter().enumerate() {
                let p = format!("setpoint.d.{i}");
                positive(&p, *x)?;
                if *x > 1.0 {
                    return Err(SimError::invalid(p, x, "must lie in (0, 1]"));
                }
            }
            (d[0], d[1])
        }
        (None, Architecture::RateScaled) => {
            return Err(SimError::invalid(
                "setpoint.d",
                "(missing)",
                "rate_scaled needs d = [d1, d2] of (5.25), checked against (5.24)",
            ));
        }
        (Some(d), _) => {
            return Err(SimError::invalid(
                "setpoint.d",
                show_vec(d),
                format!(
                    "only architecture \"rate_scaled\" uses d (this is {:?})",
                    arch.name()
                ),
            ));
        }
        (None, _) => (1.0, 1.0),
    })
}

fn external_torque(h: &HumanSpec, n: usize) -> Result<crate::ExternalTorque, SimError> {
    torque_table("setpoint.external_torque", h, n)?;
    crate::ExternalTorque::new(h.times.clone(), h.values.clone()).map_err(waves_fault)
}

/// The plan's scenario with every default filled in (`record_every`, `q0`, `b`, `B_n`,
/// `x_c0`, `divergence_limit`; gains as given, the model as given).
pub fn normalized_setpoint(plan: &SetpointPlan) -> SetpointDoc {
    let mut out = plan.doc.clone();
    let s = &plan.scenario;
    out.robots[0].q0 = Some(s.q0.clone());
    let sp = &mut out.setpoint;
    sp.b = Some(s.b);
    if sp.b_n.is_none() {
        sp.b_n = Some(Gain::Scalar(0.0));
    }
    sp.x_c0 = Some(s.x_c0.clone());
    out
}

/// Validates `doc` and returns it with every default filled in.
pub fn normalize_setpoint(doc: &SetpointDoc) -> Result<SetpointDoc, SimError> {
    Ok(normalized_setpoint(&validate_setpoint(doc)?))
}

impl Experiment for SetpointPlan {
    type Stepper<'a> = SetpointRun<'a>;

    fn kind(&self) -> Kind {
        Kind::Setpoint
    }

    fn start_with(&self, mut laws: Laws) -> Result<SetpointRun<'_>, SimError> {
        let python = is_python(&self.doc).then(|| "setpoint.controller.kind".to_string());
        check_laws(&laws, &[python])?;
        let law = laws.take(0).map(|law| (law, law_extra(self)));
        Ok(SetpointRun {
            plan: self,
            run: self
                .scenario
                .start_checked_with(self.bounds.clone(), Some(3), law)
                .map_err(waves_fault)?,
        })
    }

    fn warnings(&self) -> &[String] {
        &self.warnings
    }

    fn normalized(&self) -> serde_json::Value {
        normalized_setpoint(self).to_value()
    }
}

/// A Chapter-5 run in progress.
pub struct SetpointRun<'a> {
    plan: &'a SetpointPlan,
    run: WaveRun<'a>,
}

impl Stepper for SetpointRun<'_> {
    fn time_secs(&self) -> f64 {
        self.run.time_secs()
    }

    fn step(&mut self) -> Result<Option<Status>, SimError> {
        self.run.step().map_err(waves_fault)
    }

    /// Signals: robot 0's `q`, `qd`, `tau` (τ_s applied to it); of the run (the controller and
    /// the channel) `x_c`, `u_c`, `y_c`, `v1`, `z1`, `z2`, `v2`; `storage` (the theorem's
    /// functional) and its terms `storage.kinetic`, `storage.potential`, `storage.channel`,
    /// `storage.dissipated_control`, `storage.dissipated_natural`, `storage.external_work`,
    /// `storage.balance` (`S(t) − S(0) + D_c + D_n − W_e − W_r`, (5.8)); with a moving
    /// reference also `q_d` (the reference at the samples, rad) and `storage.reference_work`
    /// (`W_r`, the work the moving reference does on the storage's spring); with a packet link
    /// on either channel also `storage.channel_forward` and `storage.channel_backward` (the two
    /// terms of `storage.channel`; over a link the energy sent minus the energy delivered).
    ///
    /// Metrics: `final_error` (`|q − q_d(t)|`, Euclidean, at the last sample), `peak_error`,
    /// `error_after_half` (peak over `t ≥ t_end / 2`), `storage_max_increase` (largest rise of
    /// the theorem's storage functional over any earlier value), `energy_balance_residual`
    /// (`max_t |S(t) − S(0) + D_c + D_n − W_e|` over `max(D_c + D_n + |W_e|)`, the relative
    /// error of (5.8); zero for Theorem 5.1, `≤ 0` in sign for Theorem 5.2, see
    /// `energy_balance_max`), `energy_balance_max` (the same without the absolute value),
    /// `dissipated_control` (`∫ K1 |u_c|²` at the end), `round_trip` (s); with a moving
    /// reference also `error_rms_after_half` (the RMS of `|q − q_d(t)|` over `t ≥ t_end / 2`)
    /// and `reference_work` (`W_r` at the end), the balance's scale then including `|W_r|`.
    fn finish(self, status: Status) -> Result<Run, SimError> {
        let plan = self.plan;
        let steps = self.run.steps_taken();
        let stopped_at_secs = self.run.time_secs();
        // The physics' own status is not used: `status` says how the run ended.
        let r = self.run.finish(Status::Finished);
        let mut metrics = metrics(plan, &r);
        let sc = &plan.scenario;
        let (ns, n) = (r.len(), r.dof);
        let st = &r.storage;
        let balance: Vec<f64> = (0..ns).map(|i| st.balance(i)).collect();
        let info = serde_json::json!({
            "bounds": bounds_json(&r.bounds),
            "architecture": sc.architecture.name(),
            // the set point, or a moving reference's value at t = 0 (its samples: signal q_d)
            "q_d": sc.q_d.at(0.0),
            "reference": sc.q_d.kind(),
            "breaking_points": r.breaking_points,
        });
        let mut info = info;
        let linked = !r.links.is_empty();
        if linked {
            let counts: Vec<_> = r.links.iter().map(|(k, c)| (*k, *c)).collect();
            link_metrics(&counts, &mut metrics, &mut info);
            for (key, log) in r.link_logs.iter().cloned() {
                info["links"][key]["log"] = log;
            }
        }
        let unit = torque_unit(&*sc.robot);
        let joule = energy_unit(&*sc.robot);
        let robot = Some(0);
        let st = r.storage;
        let moving = sc.q_d.is_moving();
        let q_d_samples = r.q_d;
        let mut signals = vec![
            Signal::new("q", robot, "rad", n, r.q),
            Signal::new("qd", robot, "rad/s", n, r.qdot),
            Signal::new("tau", robot, unit, n, r.tau_s),
            Signal::new("x_c", None, "rad", n, r.x_c),
            Signal::new("u_c", None, "rad/s", n, r.u_c),
            Signal::new("y_c", None, unit, n, r.y_c),
            Signal::new("v1", None, "", n, r.v1),
            Signal::new("z1", None, "", n, r.z1),
            Signal::new("z2", None, "", n, r.z2),
            Signal::new("v2", None, "", n, r.v2),
            Signal::new("storage", None, joule, 0, st.total.clone()),
            Signal::new("storage.kinetic", None, joule, 0, st.kinetic),
            Signal::new("storage.potential", None, joule, 0, st.potential),
            Signal::new("storage.channel", None, joule, 0, st.channel),
            Signal::new(
                "storage.dissipated_control",
                None,
                joule,
                0,
                st.dissipated_control,
            ),
            Signal::new(
                "storage.dissipated_natural",
                None,
                joule,
                0,
                st.dissipated_natural,
            ),
            Signal::new("storage.external_work", None, joule, 0, st.external_work),
            Signal::new("storage.balance", None, joule, 0, balance),
        ];
        signals.extend(r.link_signals);
        if linked {
            signals.push(Signal::new(
                "storage.channel_forward",
                None,
                joule,
                0,
                st.channel_forward,
            ));
            signals.push(Signal::new(
                "storage.channel_backward",
                None,
                joule,
                0,
                st.channel_backward,
            ));
        }
        if moving {
            signals.push(Signal::new("q_d", None, "rad", n, q_d_samples));
            signals.push(Signal::new(
                "storage.reference_work",
                None,
                joule,
                0,
                st.reference_work,
            ));
        }
        Ok(Run {
            kind: Kind::Setpoint,
            t_secs: r.t_secs,
            signals,
            storage_name: storage_name(sc.architecture),
            status,
            stopped_at_secs,
            metrics,
            warnings: plan.warnings.clone(),
            steps,
            info,
        })
    }
}

/// The theorem's storage functional of each architecture: (5.6)/(5.7) for Theorem 5.1,
/// (5.26) for Theorem 5.2, Theorem 5.3's, and none for direct transmission.
fn storage_name(a: Architecture) -> &'static str {
    match a {
        Architecture::Direct => "direct",
        Architecture::Scattering => "5.6-5.7",
        Architecture::RateScaled => "5.26",
        Architecture::PositionFeedback => "theorem-5.3",
    }
}

/// The metrics of docs/scenario.md (listed at [`SetpointRun::finish`]).
fn metrics(plan: &SetpointPlan, r: &SetpointResult) -> BTreeMap<String, f64> {
    let err: Vec<f64> = (0..r.len())
        .map(|i| {
            r.row(&r.q, i)
                .iter()
                .zip(r.row(&r.q_d, i))
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
                .sqrt()
        })
        .collect();
    let t_end = r.t_secs.last().copied().unwrap_or(0.0);
    let after_half = (0..r.len())
        .filter(|&i| r.t_secs[i] >= 0.5 * t_end)
        .map(|i| err[i])
        .fold(0.0, f64::max);
    let st = &r.storage;
    let scale = (0..r.len())
        .map(|i| {
            st.dissipated_control[i]
                + st.dissipated_natural[i]
                + st.external_work[i].abs()
                + st.reference_work[i].abs()
        })
        .fold(0.0, f64::max);
    let (mut res_abs, mut res_max) = (0.0f64, f64::NEG_INFINITY);
    for i in 0..r.len() {
        let b = st.balance(i);
        res_abs = res_abs.max(b.abs());
        res_max = res_max.max(b);
    }
    let rel = |x: f64| if scale > 0.0 { x / scale } else { x };
    let mut metrics = BTreeMap::new();
    metrics.insert(
        "final_error".into(),
        err.last().copied().unwrap_or(f64::NAN),
    );
    metrics.insert("peak_error".into(), err.iter().copied().fold(0.0, f64::max));
    metrics.insert("error_after_half".into(), after_half);
    metrics.insert("storage_max_increase".into(), max_rise(&st.total));
    metrics.insert("energy_balance_residual".into(), rel(res_abs));
    metrics.insert("energy_balance_max".into(), rel(res_max));
    metrics.insert(
        "dissipated_control".into(),
        st.dissipated_control.last().copied().unwrap_or(0.0),
    );
    metrics.insert("round_trip".into(), r.bounds.round_trip_secs);
    if plan.scenario.q_d.is_moving() {
        let late: Vec<f64> = (0..r.len())
            .filter(|&i| r.t_secs[i] >= 0.5 * t_end)
            .map(|i| err[i] * err[i])
            .collect();
        let rms = (late.iter().sum::<f64>() / late.len().max(1) as f64).sqrt();
        metrics.insert("error_rms_after_half".into(), rms);
        metrics.insert(
            "reference_work".into(),
            st.reference_work.last().copied().unwrap_or(0.0),
        );
    }
    metrics
}

/// The sufficient conditions and predictions of [`Bounds`] as a JSON table.
fn bounds_json(b: &Bounds) -> serde_json::Value {
    serde_json::json!({
        "T_M": b.t_m_secs,
        "round_trip": b.round_trip_secs,
        "max_rate": b.max_rate,
        "K2_max_thm_5_3": b.k2_max_thm_5_3,
        "K2_max_cor_5_1": b.k2_max_cor_5_1,
        "K2_max_cor_5_1_round_trip": b.k2_max_cor_5_1_round_trip,
        "B_n_min_cor_5_1": b.b_n_min_cor_5_1,
        "d_max_5_24": b.d_max_5_24,
        "d_satisfy_5_24": b.d_satisfy_5_24,
        "K1_equals_b": b.k1_equals_b,
        "predicted_final_q": b.predicted_final_q,
        "predicted_final_offset": b.predicted_final_offset,
        "violations": b.violations,
    })
}

fn is_zero(v: &u64) -> bool {
    *v == 0
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    /// `ch5.position_feedback` as its TOML file gives it.
    fn position_feedback() -> serde_json::Value {
        let text = include_str!(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../python/netrobots/presets/ch5.position_feedback.toml"
        ));
        toml::from_str(text).unwrap()
    }

    #[test]
    fn the_format_fills_the_physics_from_the_document() {
        let v = position_feedback();
        let plan = validate_setpoint_value(&v).unwrap();
        let (s, sp) = (&plan.scenario, &v["setpoint"]);
        let num = |x: &serde_json::Value| x.as_f64().unwrap();
        let nums =
            |x: &serde_json::Value| -> Vec<f64> { x.as_array().unwrap().iter().map(num).collect() };
        assert_eq!(s.architecture, Architecture::PositionFeedback);
        // Scalar gains apply to every joint; vectors are per joint.
        assert_eq!(s.k1, vec![num(&sp["K1"]); 3]);
        assert_eq!(s.b_n, vec![num(&sp["B_n"]); 3]);
        assert_eq!(s.k2, nums(&sp["K2"]));
        assert_eq!(
            (s.b, &s.q_d),
            (num(&sp["b"]), &crate::Reference::Constant(nums(&sp["q_d"])))
        );
        assert_eq!(s.q0, nums(&v["robots"][0]["q0"]));
        // Unset: x_c(0) = q(0) (Theorem 5.1's regulation), d1 = d2 = 1, the divergence limit.
        assert!(sp.get("x_c0").is_none() && sp.get("d").is_none());
        assert_eq!((&s.x_c0, s.d1, s.d2), (&s.q0, 1.0, 1.0));
        assert!(v.get("divergence_limit").is_none());
        assert_eq!(s.divergence_limit, default_divergence_limit());
        assert_eq!(
            (s.dt_secs, s.t_final_secs, s.record_every as u64),
            (
                num(&v["dt"]),
                num(&v["t_final"]),
                v["record_every"].as_u64().unwrap()
            )
        );
        // The sinusoids of (5.40) as read: T_M = 0.3 s, max Ṫ1 = 0.1 · 2π/3.
        let b = Bounds::of(s);
        assert!((b.t_m_secs - 0.3).abs() < 1e-9, "{}", b.t_m_secs);
        assert!((b.max_rate[0] - 0.2 * std::f64::consts::PI / 3.0).abs() < 1e-12);
        assert!(plan.warnings.iter().any(|w| w.contains("Corollary 5.1")));
    }

    #[test]
    fn errors_name_the_field() {
        let cases: [(&str, serde_json::Value, &str); 6] = [
            ("/setpoint/K2/2", json!(0.0), "setpoint.K2.2"),
            (
                "/setpoint/delay_forward/mean",
                json!(0.05),
                "setpoint.delay_forward.amplitude",
            ),
            ("/setpoint/x_c0", json!([0.0, 0.0]), "setpoint.x_c0"),
            ("/divergence_limit", json!(-1.0), "divergence_limit"),
            ("/robots/0/q0", json!([0.0, "a", 0.0]), "robots.0.q0.1"),
            (
                "/setpoint/external_torque",
                json!({"times": [0.0, 0.0], "values": [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]}),
                "setpoint.external_torque.times.1",
            ),
        ];
        for (ptr, value, path) in cases {
            let mut v = position_feedback();
            match v.pointer_mut(ptr) {
                Some(slot) => *slot = value,
                None => {
                    let (parent, key) = ptr.rsplit_once('/').unwrap();
                    v.pointer_mut(parent)
                        .and_then(|p| p.as_object_mut())
                        .unwrap_or_else(|| panic!("no {parent}"))
                        .insert(key.into(), value);
                }
            }
            let err = validate_setpoint_value(&v).unwrap_err();
            assert_eq!(err.path(), path, "{err}");
        }
        let mut v = position_feedback();
        v["edges"] = json!({});
        assert_eq!(validate_setpoint_value(&v).unwrap_err().path(), "edges");
    }
}
