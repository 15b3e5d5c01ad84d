//! The scenario format of `docs/scenario.md` as serde structs.
//!
//! [`Scenario::from_value`] reads a `serde_json::Value` (what Python hands over, or a parsed
//! TOML file) with `deny_unknown_fields` everywhere, so a misspelt field is an error, and
//! `serde_path_to_error`, so a type error names its field path (`robots.0.controller.K_t`).
//! Semantic checks (finiteness, positivity, lengths, the graph, delays against the step,
//! (3.21)) live in [`crate::validate()`]; the defaults of the format are the `default`
//! attributes below, and [`crate::normalize()`] writes them all out.

use std::collections::BTreeMap;
use std::fmt;

use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::{Deserialize, Serialize, Serializer};

use crate::error::SimError;

pub(crate) fn one() -> f64 {
    1.0
}
pub(crate) fn one_u64() -> u64 {
    1
}
fn yes() -> bool {
    true
}
fn default_max_abs_state() -> f64 {
    1e8
}
fn default_gravity() -> f64 {
    9.8
}
fn default_gravity_direction() -> [f64; 2] {
    [0.0, -1.0]
}

/// A scenario (docs/scenario.md). Field names follow the file format exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Free text, required.
    pub name: String,
    /// Optional free text.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// Optional: the dissertation figure it redraws.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub figure: Option<String>,
    /// Simulated time span, seconds (> 0).
    pub t_final: f64,
    /// Fixed integration step, seconds (> 0, ≤ `t_final`, shorter than every delay).
    pub dt: f64,
    /// Record every k steps (≥ 1). Default 1.
    #[serde(default = "one_u64")]
    pub record_every: u64,
    /// Divergence bound on `|x|_∞`. Default 1e8.
    #[serde(default = "default_max_abs_state")]
    pub max_abs_state: f64,
    /// Metrics named `*_after_transient` look at `t ≥ transient`, seconds. Default 0.
    #[serde(default)]
    pub transient: f64,
    /// The coupling law. Default: `law = "none"`.
    #[serde(default)]
    pub coupling: Coupling,
    /// The shared desired trajectory.
    pub trajectory: Trajectory,
    /// The robots, agent `i + 1` at index `i`.
    pub robots: Vec<RobotSpec>,
    /// Directed edges keyed `"j->i"` (agents numbered from 1): agent i receives agent j's output.
    #[serde(default)]
    pub edges: BTreeMap<String, EdgeSpec>,
}

/// Coupling law of the network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Law {
    /// No coupling.
    #[default]
    #[serde(rename = "none")]
    None,
    /// (2.14): `τ_si = K_s Σ (s_j − s_i)`, balanced graph, no delay.
    #[serde(rename = "2.14")]
    L2_14,
    /// (2.20): `τ_si = K_s Σ (s_j(t − T_ji) − s_i)`, balanced graph, constant delays.
    #[serde(rename = "2.20")]
    L2_20,
    /// (2.33): `τ_si = K_s Σ w_ji (s_j − s_i)`, strongly connected graph.
    #[serde(rename = "2.33")]
    L2_33,
    /// (2.36): `τ_si = K_s Σ w_ji (s_j(t − T_ji) − s_i)`, strongly connected graph, delays.
    #[serde(rename = "2.36")]
    L2_36,
    /// (3.15): `τ_si = K_s Σ (r_j − r_i)` in task space, balanced graph.
    #[serde(rename = "3.15")]
    L3_15,
    /// (3.22): `τ_si = K_s Σ (d_ji² r_j(t − T_ji(t)) − (d_ji²/2 + 1/2) r_i)`, time-varying delays.
    #[serde(rename = "3.22")]
    L3_22,
}

impl Law {
    /// The name as written in a scenario.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::L2_14 => "2.14",
            Self::L2_20 => "2.20",
            Self::L2_33 => "2.33",
            Self::L2_36 => "2.36",
            Self::L3_15 => "3.15",
            Self::L3_22 => "3.22",
        }
    }
    /// Whether the law's theorem assumes a balanced graph.
    pub fn needs_balanced(self) -> bool {
        matches!(self, Self::L2_14 | Self::L2_20 | Self::L3_15 | Self::L3_22)
    }
    /// Whether the law uses the edge weights `w_ji`.
    pub fn weighted(self) -> bool {
        matches!(self, Self::L2_33 | Self::L2_36)
    }
    /// Whether the law couples task-space outputs `r_i` (Chapter 3).
    pub fn task_space(self) -> bool {
        matches!(self, Self::L3_15 | Self::L3_22)
    }
    /// Whether the law couples joint-space outputs `s_i` (Chapter 2).
    pub fn joint_space(self) -> bool {
        matches!(self, Self::L2_14 | Self::L2_20 | Self::L2_33 | Self::L2_36)
    }
}

/// What a channel holds before `t = 0` (an addition to the v1 format, see docs/scenario.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SignalHistory {
    /// Each agent's output held at its `t = 0` value (the network at rest before the start).
    #[default]
    InitialState,
    /// Nothing received before `t = 0` (zero).
    Zero,
}

/// The `[coupling]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Coupling {
    /// The law. Default `"none"`.
    #[serde(default)]
    pub law: Law,
    /// Run a balanced-graph law on an unbalanced graph (with a warning). Default false.
    #[serde(default)]
    pub allow_unbalanced: bool,
    /// Run (3.22) with gains that break (3.21) (with a warning). Default false.
    #[serde(default)]
    pub allow_d_violation: bool,
    /// Exchanged signals before `t = 0`. Default `"initial_state"`.
    #[serde(default)]
    pub history: SignalHistory,
}

/// Joint or task space.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Space {
    /// `q_d(t)`, Chapter 2.
    Joint,
    /// `X_d(t)`, Chapter 3.
    Task,
}

/// `q_d(t) = offset + Σ_k amplitude_k ∘ sin(omega_k t + phase_k)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Trajectory {
    /// Joint or task space.
    pub space: Space,
    /// Constant part (its length is the trajectory's dimension).
    pub offset: Vec<f64>,
    /// Sinusoidal terms. Default none.
    #[serde(default)]
    pub terms: Vec<TrajectoryTerm>,
}

/// One sinusoidal term of a trajectory, entry-wise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrajectoryTerm {
    /// Amplitudes.
    pub amplitude: Vec<f64>,
    /// Angular frequencies, rad/s.
    pub omega: Vec<f64>,
    /// Phases, rad. Default zeros.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phase: Option<Vec<f64>>,
}

/// One robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// Initial joint angles, rad. Default zeros.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub q0: Option<Vec<f64>>,
    /// Initial joint velocities, rad/s. Default zeros.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub qd0: Option<Vec<f64>>,
    /// The plant.
    pub model: ModelSpec,
    /// Its controller.
    pub controller: ControllerSpec,
    /// Optional human torque (2.22).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub human: Option<HumanSpec>,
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

/// Joint-space (Chapter 2) or task-space (Chapter 3) controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// Slotine–Li (2.3)–(2.6).
    Joint,
    /// (3.3)–(3.7), (3.17) when redundant.
    Task,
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

/// The `[robots.controller]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// Joint or task.
    pub kind: ControllerKind,
    /// Λ: n entries (joint) or m entries (task).
    #[serde(rename = "Lambda")]
    pub lambda: Gain,
    /// K_t: n entries.
    #[serde(rename = "K_t")]
    pub k_t: Gain,
    /// K_J: task only, m entries.
    #[serde(rename = "K_J", default, skip_serializing_if = "Option::is_none")]
    pub k_j: Option<Gain>,
    /// Synchronizing gain K_s (a number ≥ 0). Default 1.
    #[serde(rename = "K_s", default = "one")]
    pub k_s: f64,
    /// Integrate Θ̂ by (2.6)/(3.7). Default true.
    #[serde(default = "yes")]
    pub adapt: bool,
    /// Γ⁻¹ of (2.6)/(3.7) (ERRATA 6): p entries or a number. Required when `adapt`.
    #[serde(rename = "Gamma_inv", default, skip_serializing_if = "Option::is_none")]
    pub gamma_inv: Option<Gain>,
    /// Θ̂(0). Default: the model's true Θ.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub theta0: Option<Vec<f64>>,
    /// Task only: controller's X = task_scale × model X. Default 1.
    #[serde(default = "one")]
    pub task_scale: f64,
    /// Task only: the sub-task velocity ψ of (3.17).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub subtask: Option<Subtask>,
}

/// Sub-task velocity ψ of (3.17) for redundant arms.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Subtask {
    /// `ψ = −gain (q − target)` on `joints` (0-based), zero elsewhere.
    JointTarget {
        /// Gain (1/s). Default 1.
        #[serde(default = "one")]
        gain: f64,
        /// Joint indices, 0-based.
        joints: Vec<usize>,
        /// Targets, rad, one per joint.
        target: Vec<f64>,
    },
    /// `ψ = gain ∂w/∂q`, w the manipulability `sqrt(det(J Jᵀ))`.
    Manipulability {
        /// Default 1.
        #[serde(default = "one")]
        gain: f64,
    },
    /// `ψ = gain ∂det(J Jᵀ)/∂q`.
    DetJjt {
        /// Default 1.
        #[serde(default = "one")]
        gain: f64,
    },
    /// A user-given potential `f(q) = ½ (q − center)ᵀ W (q − center)`: `ψ = −gain ∇f =
    /// −gain W_sym (q − center)` (joint limits, preferred postures, any weighted target).
    Quadratic {
        /// Default 1.
        #[serde(default = "one")]
        gain: f64,
        /// W: a number, a diagonal (n entries) or a full matrix (n rows of n); its symmetric
        /// part is used.
        weights: Weights,
        /// The preferred configuration, rad (n entries).
        center: Vec<f64>,
    },
}

/// The weight matrix of a [`Subtask::Quadratic`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Weights {
    /// `c I`.
    Scalar(f64),
    /// `diag(v)`.
    Diagonal(Vec<f64>),
    /// Rows of a full matrix.
    Matrix(Vec<Vec<f64>>),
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

/// One directed edge.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EdgeSpec {
    /// w_ji > 0 of L_w (2.33)/(2.36). Default 1.
    #[serde(default = "one")]
    pub weight: f64,
    /// d_ji of (3.22). Default 1.
    #[serde(default = "one")]
    pub d: f64,
    /// The link's delay. Default none.
    #[serde(default)]
    pub delay: DelaySpec,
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
pub(crate) fn read_doc<T: serde::de::DeserializeOwned>(
    value: &serde_json::Value,
) -> Result<T, SimError> {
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

pub(crate) fn brief(v: &serde_json::Value) -> String {
    let s = v.to_string();
    if s.chars().count() > 80 {
        format!("{}…", s.chars().take(80).collect::<String>())
    } else {
        s
    }
}

impl Scenario {
    /// Reads a scenario from a JSON-like value: unknown fields, missing required fields and
    /// wrong types are errors naming the field path. No semantic checks (see
    /// [`crate::validate()`]).
    pub fn from_value(value: &serde_json::Value) -> Result<Self, SimError> {
        read_doc(value)
    }

    /// The scenario as a JSON value (the inverse of [`Scenario::from_value`]).
    pub fn to_value(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("a scenario always serializes")
    }
}
