//! The parts of the scenario format every chapter shares (docs/scenario.md): robot models,
//! gains, delay models, torque tables, and the reader that turns a JSON-like value into a
//! format struct with every error naming its dotted field path.

use std::fmt;

use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::{Deserialize, Serialize, Serializer};

use crate::error::SimError;

/// serde default: 1.0.
pub fn one() -> f64 {
    1.0
}
/// serde default: 1.
pub fn one_u64() -> u64 {
    1
}
fn default_gravity() -> f64 {
    9.8
}
fn default_gravity_direction() -> [f64; 2] {
    [0.0, -1.0]
}

/// The `[integrator]` table (issue 15): error control instead of the fixed step `dt`.
///
/// Absent (or without `rtol`): the fixed step `dt`, as before. With `rtol`, each step is chosen
/// from a local error estimate ([`netrobots_dde::Tolerance`]); `dt` then sets the recording
/// grid (`record_every × dt`, the same times as the fixed-step run) and the history's size.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegratorSpec {
    /// Relative tolerance (dimensionless), > 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rtol: Option<f64>,
    /// Absolute tolerance, in each state component's units (rad, rad/s, the parameters' units),
    /// > 0. Default: `rtol`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub atol: Option<f64>,
    /// Largest step, s (> 0). Default: no limit of its own (the shortest delay and the
    /// recording grid still bound the step).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_step: Option<f64>,
    /// Smallest step the error test may ask for, s (> 0, ≤ `max_step`); asking for less
    /// stops the run with an error. Default: `1e-6 ×` the largest step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_step: Option<f64>,
}

/// The robot model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ModelSpec {
    /// `netrobots.PlanarArm`.
    Planar {
        /// Link lengths, m.
        lengths: Vec<f64>,
        /// Link masses, kg.
        masses: Vec<f64>,
        /// Link inertias about their centres of mass, kg m².
        inertias: Vec<f64>,
        /// Centre-of-mass distances, m. Default mid-link.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        com: Option<Vec<f64>>,
        /// m/s². Default 9.8.
        #[serde(default = "default_gravity")]
        gravity: f64,
        /// Default `[0, -1]`.
        #[serde(default = "default_gravity_direction")]
        gravity_direction: [f64; 2],
    },
    /// `netrobots.Omni` (g, m, s; torques mN·m). Every field defaults to `OmniParams::default()`.
    Omni {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        l1: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        l2: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        m2: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        m3: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        com2: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        com3: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        inertia1: Option<[f64; 3]>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        inertia2: Option<[f64; 3]>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        inertia3: Option<[f64; 3]>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        gravity: Option<f64>,
    },
}

impl ModelSpec {
    /// The same model with every default of the format written out: a planar arm's centres of
    /// mass mid-link, the Omni's unset fields from `OmniParams::default()` (its centres of
    /// mass mid-link unless those give them). What the normalized document shows and what the
    /// Omni is built from.
    pub fn with_defaults(&self) -> ModelSpec {
        let mut out = self.clone();
        match &mut out {
            ModelSpec::Planar { lengths, com, .. } => {
                if com.is_none() {
                    *com = Some(lengths.iter().map(|l| 0.5 * l).collect());
                }
            }
            ModelSpec::Omni {
                l1,
                l2,
                m2,
                m3,
                com2,
                com3,
                inertia1,
                inertia2,
                inertia3,
                gravity,
            } => {
                let d = netrobots_dynamics::OmniParams::default();
                let l1v = *l1.get_or_insert(d.l1_m);
                let l2v = *l2.get_or_insert(d.l2_m);
                m2.get_or_insert(d.m2_g);
                m3.get_or_insert(d.m3_g);
                com2.get_or_insert(d.com2_m.unwrap_or(0.5 * l1v));
                com3.get_or_insert(d.com3_m.unwrap_or(0.5 * l2v));
                inertia1.get_or_insert(d.inertia1_gm2);
                inertia2.get_or_insert(d.inertia2_gm2);
                inertia3.get_or_insert(d.inertia3_gm2);
                gravity.get_or_insert(d.gravity_mps2);
            }
        }
        out
    }
}

/// A gain: a number (times the identity) or an array (a diagonal matrix).
#[derive(Debug, Clone, PartialEq)]
pub enum Gain {
    /// `c I`.
    Scalar(f64),
    /// `diag(v)`.
    Diagonal(Vec<f64>),
}

impl Gain {
    /// The diagonal with `n` entries (`None` when an array has another length).
    pub fn diagonal(&self, n: usize) -> Option<Vec<f64>> {
        match self {
            Self::Scalar(c) => Some(vec![*c; n]),
            Self::Diagonal(v) if v.len() == n => Some(v.clone()),
            Self::Diagonal(_) => None,
        }
    }
    /// The entries as given.
    pub fn entries(&self) -> &[f64] {
        match self {
            Self::Scalar(c) => std::slice::from_ref(c),
            Self::Diagonal(v) => v,
        }
    }
}

impl Serialize for Gain {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Self::Scalar(c) => s.serialize_f64(*c),
            Self::Diagonal(v) => v.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for Gain {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Gain;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a number or an array of numbers")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Gain, E> {
                Ok(Gain::Scalar(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Gain, E> {
                Ok(Gain::Scalar(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Gain, E> {
                Ok(Gain::Scalar(v as f64))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Gain, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = seq.next_element::<f64>()? {
                    v.push(x);
                }
                Ok(Gain::Diagonal(v))
            }
        }
        d.deserialize_any(V)
    }
}

/// Human torque (2.22): piecewise linear in time, held after the last time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HumanSpec {
    /// Strictly increasing times, s.
    pub times: Vec<f64>,
    /// One row of n torques per time.
    pub values: Vec<Vec<f64>>,
}

/// What a task controller controls (`robots.<i>.controller.task` in Chapters 2–3,
/// `teleop.task` in Chapter 4; issue 17 part 3). Absent = `"position"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum TaskKind {
    /// The tip position (m = 2 for planar arms, 3 for the Omni). Default.
    #[default]
    Position,
    /// A planar arm's end-effector pose `(x, y, φ)`: metres, metres, and `φ` the sum of the
    /// joint angles in radians (m = 3; `netrobots_dynamics::PlanarPose`).
    Pose,
}

/// The top-level `history` of every chapter's document: what a receiver reads for
/// `t − T(t) < 0`, before anything sent at `t ≥ 0` has arrived (docs/scenario.md, "The history
/// before t = 0"). Each chapter keeps its own default and may refuse a choice that its
/// engine cannot give a meaning.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HistorySpec {
    /// Each exchanged signal held at its own `t = 0` value (the system at rest in its initial
    /// state, the reference frozen at `t = 0`).
    InitialState,
    /// Nothing received before `t = 0`: every exchanged signal is zero.
    Zero,
    /// The *state* held at its initial value (`q = q0`, `q̇ = q̇0`, `Θ̂ = Θ̂0`, …) with the
    /// desired trajectory evaluated at the negative time: each signal is its output function
    /// on that past (what a DDE solver with a constant initial function gives).
    ConstantState,
}

impl HistorySpec {
    /// The word written in a document.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::InitialState => "initial_state",
            Self::Zero => "zero",
            Self::ConstantState => "constant_state",
        }
    }
}

/// A delay model (all times in seconds).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum DelaySpec {
    /// No delay.
    #[default]
    None,
    /// `T = value`.
    Constant {
        /// s.
        value: f64,
    },
    /// `T = mean + amplitude sin(omega t + phase)`.
    Sinusoid {
        /// s.
        mean: f64,
        /// s.
        amplitude: f64,
        /// rad/s.
        omega: f64,
        /// rad. Default 0.
        #[serde(default)]
        phase: f64,
    },
    /// Piecewise linear, held outside.
    Table {
        /// Strictly increasing, s.
        times: Vec<f64>,
        /// Delays, s.
        values: Vec<f64>,
    },
    /// The sum of the terms.
    Sum {
        /// At least one.
        terms: Vec<DelaySpec>,
    },
}

/// Joins a `serde_path_to_error` path as the format's dotted path (`robots.0.controller.K_t`).
fn dotted(path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let mut parts = Vec::new();
    for seg in path.iter() {
        match seg {
            Segment::Seq { index } => parts.push(index.to_string()),
            Segment::Map { key } => parts.push(key.clone()),
            Segment::Enum { variant } => parts.push(variant.clone()),
            Segment::Unknown => parts.push("?".into()),
        }
    }
    parts.join(".")
}

/// The field name quoted in serde's "unknown field `x`, expected …" or "missing field `x`".
fn quoted_field<'m>(msg: &'m str, prefix: &str) -> Option<&'m str> {
    msg.strip_prefix(prefix)?.split('`').next()
}

/// A short rendering of the JSON value at `path` (for the "value" part of an error).
fn value_at<'a>(root: &'a serde_json::Value, path: &str) -> Option<&'a serde_json::Value> {
    let mut v = root;
    if path.is_empty() {
        return Some(v);
    }
    for part in path.split('.') {
        v = match v {
            serde_json::Value::Object(m) => m.get(part)?,
            serde_json::Value::Array(a) => a.get(part.parse::<usize>().ok()?)?,
            _ => return None,
        };
    }
    Some(v)
}

/// Reads any scenario document (Chapter 2–3, set-point, teleoperation) from a JSON-like value:
/// unknown fields, missing required fields and wrong types become [`SimError::Invalid`] naming
/// the dotted field path (an unknown or missing field is named itself) and the value found.
pub fn read_doc<T: serde::de::DeserializeOwned>(value: &serde_json::Value) -> Result<T, SimError> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let path = dotted(e.path());
        let msg = e.inner().to_string();
        let named = |field: &str| {
            if path == field || path.ends_with(&format!(".{field}")) {
                path.clone()
            } else if path.is_empty() {
                field.to_owned()
            } else {
                format!("{path}.{field}")
            }
        };
        if let Some(field) = quoted_field(&msg, "unknown field `") {
            return SimError::invalid(named(field), "(unknown field)", msg.clone());
        }
        if let Some(field) = quoted_field(&msg, "missing field `") {
            return SimError::invalid(named(field), "(missing)", "required field is missing");
        }
        let shown = value_at(value, &path)
            .map(brief)
            .unwrap_or_else(|| "(missing)".into());
        let path = if path.is_empty() {
            "(scenario)".into()
        } else {
            path
        };
        SimError::invalid(path, shown, msg)
    })
}

pub fn brief(v: &serde_json::Value) -> String {
    let s = v.to_string();
    if s.chars().count() > 80 {
        format!("{}…", s.chars().take(80).collect::<String>())
    } else {
        s
    }
}
