//! The scenario format of `docs/scenario.md` as serde structs.
//!
//! [`Scenario::from_value`] reads a `serde_json::Value` (what Python hands over, or a parsed
//! TOML file) with `deny_unknown_fields` everywhere, so a misspelt field is an error, and
//! `serde_path_to_error`, so a type error names its field path (`robots.0.controller.K_t`).
//! Semantic checks (finiteness, positivity, lengths, the graph, delays against the step,
//! (3.21)) live in [`crate::validate()`]; the defaults of the format are the `default`
//! attributes below, and [`crate::normalize()`] writes them all out.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::generate::NetworkSpec;
use netrobots_experiment::SimError;
use netrobots_experiment::link::LinkTable;
pub use netrobots_experiment::spec::{
    DelaySpec, Gain, HistorySpec, HumanSpec, IntegratorSpec, ModelSpec, TaskKind,
};
use netrobots_experiment::spec::{brief, one, read_doc};

fn default_divergence_limit() -> f64 {
    1e8
}
fn default_history() -> HistorySpec {
    HistorySpec::InitialState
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
    #[serde(default = "netrobots_experiment::spec::one_u64")]
    pub record_every: u64,
    /// Error control instead of the fixed step (issue 15, docs/scenario.md "Error control"):
    /// `rtol`, `atol`, `max_step`, `min_step`. Absent: the fixed step `dt`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub integrator: Option<IntegratorSpec>,
    /// Stop as diverged when `|x|_∞` of the state (q, q̇, Θ̂, the delay integrals) exceeds
    /// this (the same field in every chapter). Default 1e8.
    #[serde(default = "default_divergence_limit")]
    pub divergence_limit: f64,
    /// Metrics named `*_after_transient` look at `t ≥ transient`, seconds. Default 0.
    #[serde(default)]
    pub transient: f64,
    /// What a receiver reads for `t − T < 0` (the same field in every chapter): the exchanged
    /// `s_j` / `r_j` held at their `t = 0` value (`"initial_state"`, the default), zero, or
    /// their (2.4)/(3.5) on the initial state with `q_d`/`X_d` at the negative time
    /// (`"constant_state"`).
    #[serde(default = "default_history")]
    pub history: HistorySpec,
    /// The coupling law. Default: `law = "none"`.
    #[serde(default)]
    pub coupling: Coupling,
    /// The shared desired trajectory.
    pub trajectory: Trajectory,
    /// The robots, agent `i + 1` at index `i`. Required unless `network` generates them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub robots: Vec<RobotSpec>,
    /// The seed of every random thing in the run (the packet links' losses and jitter: each
    /// link's own seed derives from it and its channel's name). Default 0.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub seed: u64,
    /// Directed edges keyed `"j->i"` (agents numbered from 1): agent i receives agent j's output.
    #[serde(default)]
    pub edges: BTreeMap<String, EdgeSpec>,
    /// A generated network (ring or random graph of one template robot) instead of `robots`
    /// and `edges`: see [`crate::generate`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub network: Option<NetworkSpec>,
    /// Only some robots receive the desired trajectory (issue 17, Chapter 6.1): see
    /// [`crate::leader`]. Absent: every robot knows `q_d(t)` undelayed (the dissertation).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<ReferenceSpec>,
}

/// The `[reference]` table: the desired trajectory as a node of the graph with (delayed)
/// edges to the informed robots only ([`crate::leader`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceSpec {
    /// The agents (numbered from 1, as in the edge keys `"j->i"`) that receive `q_d`; at least
    /// one, each once.
    pub informed: Vec<usize>,
    /// The delay of the reference's signal to every informed robot. Default none.
    #[serde(default)]
    pub delay: DelaySpec,
    /// Per informed robot (one per entry of `informed`), instead of `delay`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delays: Option<Vec<DelaySpec>>,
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

/// Joint-space (Chapter 2) or task-space (Chapter 3) controller: the built-in law a robot
/// runs, and the output it sends (`s` of (2.4) or `r` of (3.5)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// Slotine–Li (2.3)–(2.6).
    Joint,
    /// (3.3)–(3.7), (3.17) when redundant.
    Task,
}

/// The `kind` of a `[robots.controller]` table: a built-in law, or `"python"`, a law given at
/// run time (a [`netrobots_experiment::Law`]) that sends `s` of (2.4) as a joint controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerType {
    /// Slotine–Li (2.3)–(2.6).
    Joint,
    /// (3.3)–(3.7), (3.17) when redundant.
    Task,
    /// A law supplied at run time, evaluated at its `sample_period` (joint space only).
    Python,
}

impl ControllerType {
    /// The built-in controller whose output the robot sends (`"python"` sends `s` of (2.4)).
    pub fn sends(self) -> ControllerKind {
        match self {
            Self::Joint | Self::Python => ControllerKind::Joint,
            Self::Task => ControllerKind::Task,
        }
    }
}

/// The `[robots.controller]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// Joint, task or python.
    pub kind: ControllerType,
    /// The sample period T_s, s (> 0, ≥ dt): the law is evaluated at `k T_s` and its torque
    /// (and the adaptation's rate) held until the next tick. Default none: the continuous law.
    /// Required for `"python"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample_period: Option<f64>,
    /// Λ: n entries (joint, python) or m entries (task).
    #[serde(rename = "Lambda")]
    pub lambda: Gain,
    /// K_t: n entries. Required but for `"python"`, which refuses it.
    #[serde(rename = "K_t", default, skip_serializing_if = "Option::is_none")]
    pub k_t: Option<Gain>,
    /// K_J: task only, m entries.
    #[serde(rename = "K_J", default, skip_serializing_if = "Option::is_none")]
    pub k_j: Option<Gain>,
    /// Synchronizing gain K_s (a number ≥ 0). Default 1.
    #[serde(rename = "K_s", default = "one")]
    pub k_s: f64,
    /// Integrate Θ̂ by (2.6)/(3.7). Default true (`"python"` refuses it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub adapt: Option<bool>,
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
    /// Task only: what the task is, the tip position (`"position"`, the default) or, for a
    /// planar arm, its pose `(x, y, φ)` with `φ = Σ q` in rad (`"pose"`, m = 3; issue 17 part 3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub task: Option<TaskKind>,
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
    /// A packet link on the edge (issue 19; docs/scenario.md "Packet links"): the receiver
    /// sees the sender's output as packets sampled, lost, jittered, queued. Needs a delay.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link: Option<LinkTable>,
}

impl Scenario {
    /// Reads a scenario from a JSON-like value: unknown fields, missing required fields and
    /// wrong types are errors naming the field path. No semantic checks (see
    /// [`crate::validate()`]).
    pub fn from_value(value: &serde_json::Value) -> Result<Self, SimError> {
        if let Some(old) = value.get("coupling").and_then(|c| c.get("history")) {
            return Err(SimError::invalid(
                "coupling.history",
                brief(old),
                "unknown field: the history before t = 0 is the top-level field `history` \
                 (the same in every chapter), e.g. history = \"initial_state\"",
            ));
        }
        read_doc(value)
    }

    /// The scenario as a JSON value (the inverse of [`Scenario::from_value`]).
    pub fn to_value(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("a scenario always serializes")
    }
}

fn is_zero(v: &u64) -> bool {
    *v == 0
}
