//! Chapter-4 scenarios: semi-autonomous bilateral teleoperation of a master arm (moved by a
//! human) and a redundant slave over two delayed channels (docs/scenario.md, "Teleoperation
//! scenarios (Chapter 4)").
//!
//! A teleoperation scenario is told apart from a Chapter 2–3 one by its top-level `[teleop]`
//! table. It has exactly two `[[robots]]` entries (index 0 the master, 1 the slave), each with a
//! `model` as in Chapters 2–3 plus its base, gain `K_i`, adaptation and sub-tasks; no
//! `coupling`, `trajectory` or `edges`:
//!
//! ```text
//! serde_json::Value ──TeleopDoc::from_value──► TeleopDoc ──validate_teleop──► TeleopPlan
//!     (an Experiment) ──start──► TeleopRun (TeleopSim) ──drive──► Run
//! ```
//!
//! The robot models and delay tables are those of [`crate::scenario`] (`ModelSpec`,
//! `DelaySpec` of `netrobots-experiment`); the physics — (4.3), (4.5), (4.7), (4.10), (4.11), the human and environment
//! models, the sub-tasks (4.38)–(4.43), the gain checks and the storage functionals of
//! Theorems 4.1–4.3 — is this crate. Every error names its field path
//! (`teleop.lambda`, `robots.1.subtasks.0.limits.1.min`, `teleop.human.schedule.0.target`).
//!
//! ```
//! use netrobots_experiment::{Control, Experiment, Status};
//! use netrobots_teleop::doc::validate_teleop_value;
//! let master = serde_json::json!({"kind": "planar", "lengths": [1.04, 0.96],
//!     "masses": [3.14, 2.26], "inertias": [0.16, 0.07]});
//! let slave = serde_json::json!({"kind": "planar", "lengths": [1.08, 0.98, 0.94],
//!     "masses": [3.12, 1.85, 1.02], "inertias": [0.12, 0.07, 0.04]});
//! let v = serde_json::json!({
//!     "name": "damping", "t_final": 1.0, "dt": 5e-3, "record_every": 2,
//!     "robots": [{"model": master, "q0": [1.2, 0.8], "base": [0.9, 0.6], "K": 2.0},
//!                {"model": slave, "q0": [0.5, -0.3, 0.3], "K": 2.0}],
//!     "teleop": {"lambda": 0.8, "k_r": 8.0, "K_J": 5.0,
//!                "delay_master_to_slave": {"kind": "constant", "value": 0.3},
//!                "delay_slave_to_master": {"kind": "constant", "value": 0.4},
//!                "human": {"kind": "damping", "k_d": 12.0}},
//! });
//! let plan = validate_teleop_value(&v)?;
//! assert!(plan.gains().theorem_4_2.as_ref().unwrap().satisfied);
//! let run = plan.run(&mut Control::default())?;
//! assert_eq!(run.status, Status::Finished);
//! assert!(run.metrics["storage_max_over_initial"] <= 1.0 + 1e-9);
//! // A wrong value names its field:
//! let mut bad = v.clone();
//! bad["robots"][1]["q0"][2] = serde_json::json!("x");
//! assert_eq!(validate_teleop_value(&bad).unwrap_err().path(), "robots.1.q0.2");
//! # Ok::<(), netrobots_experiment::SimError>(())
//! ```

use netrobots_experiment::check::{
    careless_warnings, finite, finite_vec, gain, max_over_initial, max_rise, non_negative,
    positive, recording_size, time_span,
};
use netrobots_experiment::spec::{one, one_u64};
use std::collections::BTreeMap;
use std::sync::Arc;

use nalgebra::DMatrix;
use netrobots_dde::{Delay, DelayModel};
use netrobots_dynamics::{PlanarArm, ThetaConvention};
use serde::{Deserialize, Serialize};

use crate::sampled::check_controller;
use crate::{
    ArmConfig, ArmController, ArmModel, ControllerMode, Environment, ForceTrace, GainReport,
    HumanModel, JointLimit, JointTarget, Obstacle, ProtectedPoint, SetPoint, SubTask, TeleopError,
    TeleopResult, TeleopScenario, TeleopSim, Wall, WeightedSubTask,
};

use netrobots_experiment::delay::required_channel_delay;
use netrobots_experiment::error::Errors;
use netrobots_experiment::law::{LawInfo, check_laws};
use netrobots_experiment::link::{HoldWord, LinkTable, check_over, link_metrics, reader_link};
use netrobots_experiment::model::{
    BuiltModel, build_concrete_model, energy_unit, pose_model, torque_unit,
};
use netrobots_experiment::spec::{DelaySpec, Gain, HistorySpec, ModelSpec, TaskKind};
use netrobots_experiment::{
    Experiment, Kind, Laws, Run, Signal, SimError, Status, Stepper, show_vec,
};

fn default_min_manipulability() -> f64 {
    1e-2
}
fn default_warn_manipulability() -> f64 {
    0.2
}
fn default_divergence_limit() -> f64 {
    1e6
}
fn default_history() -> HistorySpec {
    HistorySpec::InitialState
}
fn is_zero(v: &u64) -> bool {
    *v == 0
}

/// A Chapter-4 scenario (docs/scenario.md). Field names follow the file format exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeleopDoc {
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
    /// Stop as diverged when a state component exceeds this (the same field in every
    /// chapter). Default 1e6.
    #[serde(default = "default_divergence_limit")]
    pub divergence_limit: f64,
    /// The seed of the packet links' losses and jitter (each link's derives from it and its
    /// channel's name, `"master_to_slave"` / `"slave_to_master"`). Default 0.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub seed: u64,
    /// What each arm reads of the other for `t − T < 0` (the same field in every chapter):
    /// its `[X, Ẋ]` held at the `t = 0` values (`"initial_state"`, the default, and
    /// `"constant_state"`, the same here: the channels are functions of the state only) or
    /// zero (`"zero"`).
    #[serde(default = "default_history")]
    pub history: HistorySpec,
    /// Exactly two robots: index 0 the master, 1 the slave.
    pub robots: Vec<TeleopRobot>,
    /// The gains, channels, human, environment and thresholds.
    pub teleop: TeleopSpec,
}

/// How `theta0` is written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ThetaConventionSpec {
    /// The model's canonical ordering (gravity entries are first moments, kg·m). Default.
    #[default]
    Canonical,
    /// Section 4.5's printed numbers: gravity entries multiplied by g (ERRATA 7; planar only).
    GravityTimesG,
}

/// One arm of the pair.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeleopRobot {
    /// The plant (as in Chapters 2–3).
    pub model: ModelSpec,
    /// `q_i(0)`, rad. Default zeros.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub q0: Option<Vec<f64>>,
    /// `q̇_i(0)`, rad/s. Default zeros.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub qd0: Option<Vec<f64>>,
    /// Base position in the world frame, m (task dimension). Default the origin.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base: Option<Vec<f64>>,
    /// `K_i` of (4.5): a number (× I) or n diagonal entries, ≥ 0.
    #[serde(rename = "K")]
    pub k: Gain,
    /// Adapt Θ̂ with (4.11). Default false (Θ̂ ≡ theta0).
    #[serde(default)]
    pub adapt: bool,
    /// Adaptation gain Γ_i of `Θ̂' = −Γ Yᵀ s` (ERRATA 6): a number or p entries, > 0.
    /// Required when `adapt = true`.
    #[serde(rename = "Gamma", default, skip_serializing_if = "Option::is_none")]
    pub gamma: Option<Gain>,
    /// `Θ̂_i(0)` (p entries) in `theta0_convention`. Default the model's true Θ.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub theta0: Option<Vec<f64>>,
    /// How `theta0` is written. Default `"canonical"`.
    #[serde(default)]
    pub theta0_convention: ThetaConventionSpec,
    /// Null-space sub-tasks through ψ (4.38), summed with their weights. Default none.
    #[serde(default)]
    pub subtasks: Vec<SubtaskSpec>,
    /// How the arm's control law runs: continuous (absent, the default), sampled at
    /// `sample_period`, or a law supplied at run time (`kind = "python"`). The gains stay
    /// where they are ([`crate::sampled`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller: Option<ControllerSpec>,
}

/// `robots.<i>.controller`: the arm's control law as built in or supplied at run time, and its
/// sample period.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// `"builtin"` (the default: (4.5)/(4.7)/(4.10)/(4.11)) or `"python"` (the law given at
    /// run time for this robot's index).
    #[serde(default)]
    pub kind: ControllerKind,
    /// `T_s`, s: the law is evaluated at `k T_s` and its torque held between (≥ dt, finite).
    /// Absent: the continuous law (built in only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample_period: Option<f64>,
}

/// Who evaluates an arm's control law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// The built-in law of (4.5)/(4.7)/(4.10)/(4.11).
    #[default]
    Builtin,
    /// A `netrobots_experiment::Law` supplied at run time (a Python object).
    Python,
}

/// One limited joint of (4.40).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointLimitSpec {
    /// Joint index, 0-based.
    pub joint: usize,
    /// `q_min` < 0, rad.
    pub min: f64,
    /// `q_max` > 0, rad.
    pub max: f64,
}

/// One joint target (the function after (4.40)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointTargetSpec {
    /// Joint index, 0-based.
    pub joint: usize,
    /// Target angle, rad.
    pub target: f64,
    /// Coefficient c_j > 0. Default 1.
    #[serde(default = "one")]
    pub coefficient: f64,
}

/// A protected point: `at` metres along link `link` (0-based) from its proximal joint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointSpec {
    /// Link index, 0-based.
    pub link: usize,
    /// Distance along the link, m (0 ≤ at ≤ length).
    pub at: f64,
}

/// A circular obstacle of (4.41).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    /// Centre `X_o`, world frame, m.
    pub center: Vec<f64>,
    /// Avoidance distance R, m (> r).
    #[serde(rename = "R")]
    pub big_r: f64,
    /// Safe distance r, m (≥ 0).
    pub r: f64,
}

/// A sub-task of (4.38) with its weight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SubtaskSpec {
    /// (4.39): raise `sqrt(det(J Jᵀ))`.
    Singularity {
        /// Weight ≥ 0. Default 1.
        #[serde(default = "one")]
        weight: f64,
    },
    /// (4.40) on the listed joints.
    JointLimits {
        /// The limited joints.
        limits: Vec<JointLimitSpec>,
        /// Weight ≥ 0. Default 1.
        #[serde(default = "one")]
        weight: f64,
    },
    /// `f = Σ c_j (q_j − q_j*)²`.
    JointTargets {
        /// The targets.
        targets: Vec<JointTargetSpec>,
        /// Weight ≥ 0. Default 1.
        #[serde(default = "one")]
        weight: f64,
    },
    /// (4.41)–(4.43): every point against every obstacle.
    Collision {
        /// Protected points.
        points: Vec<PointSpec>,
        /// Obstacles.
        obstacles: Vec<ObstacleSpec>,
        /// Weight ≥ 0. Default 1.
        #[serde(default = "one")]
        weight: f64,
    },
}

/// One segment of a spring-damper schedule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SetPointSpec {
    /// Start, s.
    pub start: f64,
    /// End, s (> start). Default: never ends.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub end: Option<f64>,
    /// Target of the master tip, world frame, m.
    pub target: Vec<f64>,
}

/// The human operator's force F1 on the master tip.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum HumanSpec {
    /// F1 = 0 (Theorem 4.1). Default.
    #[default]
    None,
    /// F1 = −k_d Ẋ1 (Theorem 4.2).
    Damping {
        /// N·s/m, ≥ 0.
        k_d: f64,
    },
    /// F1 = K (X* − X1) − B Ẋ1 while a segment is active, 0 otherwise (Section 4.5).
    SpringDamper {
        /// K, N/m, ≥ 0.
        stiffness: f64,
        /// B, N·s/m, ≥ 0.
        damping: f64,
        /// Active segments.
        schedule: Vec<SetPointSpec>,
    },
    /// F1 = K_f − k_h r1 (4.30).
    NonPassive {
        /// Constant force, N (task dimension).
        #[serde(rename = "K_f")]
        k_f: Vec<f64>,
        /// ≥ 0.
        k_h: f64,
    },
    /// A recorded force trace, linear between samples and held outside (the one rule of every table, `netrobots_dde::Table`: end a trace with a zero row to let go): either `file` (a text
    /// table `t, f_1, …, f_m` per line, `#` comments; relative paths from the working
    /// directory) or `times` and `forces`.
    Trace {
        /// Path of the table.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        file: Option<String>,
        /// Strictly increasing times, s.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        times: Option<Vec<f64>>,
        /// One row of m forces (N) per time.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        forces: Option<Vec<Vec<f64>>>,
    },
}

/// A half-plane wall: free side `(X − point)·normal ≥ 0`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    /// A point on the surface, m.
    pub point: Vec<f64>,
    /// Normal into the free side (non-zero; normalised).
    pub normal: Vec<f64>,
    /// N/m, ≥ 0.
    pub stiffness: f64,
    /// N·s/m, ≥ 0.
    pub damping: f64,
}

/// The slave's environment (F2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum EnvironmentSpec {
    /// F2 = 0. Default.
    #[default]
    Free,
    /// Spring-damper walls acting on penetration only; their forces add.
    Walls {
        /// At least one.
        walls: Vec<WallSpec>,
    },
    /// The passive environment of (4.30), F2 = k_e r2.
    Passive {
        /// ≥ 0.
        k_e: f64,
    },
}

/// The `[teleop]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeleopSpec {
    /// λ of (4.7), 1/s, > 0.
    pub lambda: f64,
    /// `k_r` of (4.10), > 0.
    pub k_r: f64,
    /// `K_J` of (4.10): a number or m diagonal entries, > 0.
    #[serde(rename = "K_J")]
    pub k_j: Gain,
    /// T1, master → slave (a delay table as on edges; at least dt at all times).
    pub delay_master_to_slave: DelaySpec,
    /// T2, slave → master.
    pub delay_slave_to_master: DelaySpec,
    /// The operator. Default `{kind = "none"}`.
    #[serde(default)]
    pub human: HumanSpec,
    /// The slave's environment. Default `{kind = "free"}`.
    #[serde(default)]
    pub environment: EnvironmentSpec,
    /// Stop as singular below this manipulability `sqrt(det(J Jᵀ))`. Default 1e-2.
    #[serde(default = "default_min_manipulability")]
    pub min_manipulability: f64,
    /// Warn (once per arm) below this manipulability. Default 0.2.
    #[serde(default = "default_warn_manipulability")]
    pub warn_manipulability: f64,
    /// Both arms' task: the tip position (`"position"`, the default) or, for planar arms of at
    /// least 3 joints, the end-effector pose `(x, y, φ)`, `φ = Σ q` in rad (`"pose"`, m = 3;
    /// issue 17 part 3): then `base`, set-points, `K_J` and walls have 3 entries.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub task: Option<TaskKind>,
    /// A packet link on the master → slave channel (issue 19, docs/scenario.md "Packet
    /// links"). Default none: the continuous channel.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link_master_to_slave: Option<LinkTable>,
    /// A packet link on the slave → master channel.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link_slave_to_master: Option<LinkTable>,
}

/// Whether a JSON-like scenario is a teleoperation (Chapter 4) one: it has a `teleop` table.
pub fn is_teleop(value: &serde_json::Value) -> bool {
    value.get("teleop").is_some()
}

impl TeleopDoc {
    /// Reads a teleoperation scenario: unknown fields, missing fields and wrong types are
    /// errors naming the field path.
    pub fn from_value(value: &serde_json::Value) -> Result<Self, SimError> {
        netrobots_experiment::spec::read_doc(value)
    }

    /// The scenario as a JSON value (the inverse of [`TeleopDoc::from_value`]).
    pub fn to_value(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("a teleoperation scenario always serializes")
    }
}

/// A validated teleoperation scenario.
#[derive(Debug, Clone)]
/// Valid by construction: built only by [`validate_teleop`] from a document (every check
/// naming the user's path), read through its accessors, never changed after.
pub struct TeleopPlan {
    /// What the user gave.
    doc: TeleopDoc,
    /// The same with every default filled in (`q0`, `qd0`, `base`, canonical `theta0`, …).
    normalized: TeleopDoc,
    /// The physics' input, built once (robot models are shared, so each run clones it
    /// cheaply).
    scenario: TeleopScenario,
    /// The gain checks (Theorems 4.2, 4.3, (4.29)).
    gains: GainReport,
    /// Gain warnings, static reachability warnings and [`careless_warnings`].
    warnings: Vec<String>,
    /// The static reachability warnings ([`crate::run::reach_warnings`]), computed once.
    reach: Vec<String>,
    /// The [`careless_warnings`] alone (the run's own list starts with the others).
    careless: Vec<String>,
    /// How each arm's law runs (`robots.<i>.controller`), master first.
    controllers: [ControllerMode; 2],
}

/// The packet link of the channel at `path` (`teleop.link_master_to_slave` or
/// `teleop.link_slave_to_master`), checked once against `dt` and the channel's delay, every
/// error naming the user's path. The channel carries `[X, Ẋ, W, P, Q]` (task dimension `nt`):
/// `Ẋ` reads zero after an expiry (`hold = "zero"`), the rest is held (see
/// [`crate::run`]); the energy-bounded hold of wave variables (Chapter 5) is refused.
fn link(
    path: &str,
    table: &LinkTable,
    delay: &Delay,
    dt: f64,
    seed: u64,
    channel: &str,
    nt: usize,
) -> Result<Option<netrobots_dde::ReaderLink>, SimError> {
    if table.hold == Some(HoldWord::Energy) {
        return Err(SimError::invalid(
            format!("{path}.hold"),
            "\"energy\"",
            "the energy-bounded hold reconstructs wave variables (Chapter 5); Chapter 4's \
             channels carry X and Xdot: use \"last\" or \"zero\"",
        ));
    }
    let mask = crate::system::zero_on_expiry(nt);
    let l = reader_link(path, table, dt, seed, channel, mask)?;
    if let Some(l) = &l {
        check_over(l, delay)?;
    }
    Ok(l)
}

fn delay(path: &str, spec: &DelaySpec, dt: f64) -> Result<Delay, SimError> {
    required_channel_delay(
        path,
        spec,
        dt,
        "each teleoperation channel needs a delay (at least dt)",
    )
}

/// The model of `robots.<i>` as an [`ArmModel`] (validated by [`build_concrete_model`], which names the
/// offending field), and the planar arm itself when it is one (for ERRATA 7's convention).
fn build_arc(i: usize, spec: &ModelSpec) -> Result<(ArmModel, Option<PlanarArm>), SimError> {
    Ok(match build_concrete_model(i, spec)? {
        BuiltModel::Planar(arm) => (ArmModel::from(arm.clone()), Some(arm)),
        BuiltModel::Omni(omni) => (ArmModel::Other(Arc::new(omni)), None),
    })
}

/// One arm checked, with its normalized spec.
fn arm(
    i: usize,
    spec: &TeleopRobot,
    nt_expected: Option<usize>,
    task: Option<TaskKind>,
) -> Result<(ArmConfig, TeleopRobot), SimError> {
    let p0 = format!("robots.{i}");
    let (robot, planar) = build_arc(i, &spec.model)?;
    let pose = task == Some(TaskKind::Pose);
    let robot = if pose {
        // the error names teleop.task, and says which arm cannot take it
        pose_model("teleop.task", robot).map_err(|e| match e {
            SimError::Invalid {
                path,
                value,
                reason,
            } => SimError::Invalid {
                path,
                value,
                reason: format!("robots.{i}: {reason}"),
            },
            e => e,
        })?
    } else {
        robot
    };
    let (n, nt, p) = (robot.dof(), robot.task_dim(), robot.n_params());
    if let Some(m) = nt_expected
        && m != nt
    {
        return Err(SimError::invalid(
            format!("{p0}.model"),
            format!("task dimension {nt}"),
            format!("must equal the master's task dimension {m}"),
        ));
    }
    let q0 = match &spec.q0 {
        Some(v) => finite_vec(&format!("{p0}.q0"), v, n, "one per joint")?,
        None => vec![0.0; n],
    };
    let qd0 = match &spec.qd0 {
        Some(v) => finite_vec(&format!("{p0}.qd0"), v, n, "one per joint")?,
        None => vec![0.0; n],
    };
    let base = match &spec.base {
        Some(v) => finite_vec(&format!("{p0}.base"), v, nt, "the task dimension")?,
        None => vec![0.0; nt],
    };
    let k = gain(&format!("{p0}.K"), &spec.k, n, "one per joint", false)?;
    let mut truth = vec![0.0; p];
    robot.params(&mut truth);
    let theta0 = match &spec.theta0 {
        None => truth.clone(),
        Some(v) => {
            let v = finite_vec(&format!("{p0}.theta0"), v, p, "one per model parameter")?;
            match (spec.theta0_convention, &planar) {
                (ThetaConventionSpec::Canonical, _) => v,
                (ThetaConventionSpec::GravityTimesG, Some(arm)) => {
                    arm.theta_from_convention(&v, ThetaConvention::GravityTimesG)
                }
                (ThetaConventionSpec::GravityTimesG, None) => {
                    return Err(SimError::invalid(
                        format!("{p0}.theta0_convention"),
                        "\"gravity_times_g\"",
                        "only planar arms have Chapter 4's gravity-times-g convention",
                    ));
                }
            }
        }
    };
    let gamma = match (spec.adapt, &spec.gamma) {
        (true, Some(g)) => Some(DMatrix::from_diagonal(&nalgebra::DVector::from_vec(gain(
            &format!("{p0}.Gamma"),
            g,
            p,
            "one per model parameter",
            true,
        )?))),
        (true, None) => {
            return Err(SimError::invalid(
                format!("{p0}.Gamma"),
                "(missing)",
                "adapt = true needs the adaptation gain Gamma of (4.11)",
            ));
        }
        (false, Some(g)) => {
            // Checked, unused (documented): lets a user flip `adapt` alone.
            gain(
                &format!("{p0}.Gamma"),
                g,
                p,
                "one per model parameter",
                true,
            )?;
            None
        }
        (false, None) => None,
    };
    let mut subtasks = Vec::with_capacity(spec.subtasks.len());
    for (k_, st) in spec.subtasks.iter().enumerate() {
        let ps = format!("{p0}.subtasks.{k_}");
        let (weight, task) = match st {
            SubtaskSpec::Singularity { weight } => (*weight, SubTask::SingularityAvoidance),
            SubtaskSpec::JointLimits { limits, weight } => {
                let mut out = Vec::with_capacity(limits.len());
                for (j, l) in limits.iter().enumerate() {
                    let pl = format!("{ps}.limits.{j}");
                    if l.joint >= n {
                        return Err(SimError::invalid(
                            format!("{pl}.joint"),
                            l.joint,
                            format!("the arm has {n} joints (0-based)"),
                        ));
                    }
                    let lo = finite(&format!("{pl}.min"), l.min)?;
                    let hi = finite(&format!("{pl}.max"), l.max)?;
                    if lo >= 0.0 {
                        return Err(SimError::invalid(
                            format!("{pl}.min"),
                            lo,
                            "(4.40) needs min < 0 < max",
                        ));
                    }
                    if hi <= 0.0 {
                        return Err(SimError::invalid(
                            format!("{pl}.max"),
                            hi,
                            "(4.40) needs min < 0 < max",
                        ));
                    }
                    out.push(JointLimit {
                        joint: l.joint,
                        min_rad: lo,
                        max_rad: hi,
                    });
                }
                (*weight, SubTask::JointLimits(out))
            }
            SubtaskSpec::JointTargets { targets, weight } => {
                let mut out = Vec::with_capacity(targets.len());
                for (j, t) in targets.iter().enumerate() {
                    let pt = format!("{ps}.targets.{j}");
                    if t.joint >= n {
                        return Err(SimError::invalid(
                            format!("{pt}.joint"),
                            t.joint,
                            format!("the arm has {n} joints (0-based)"),
                        ));
                    }
                    out.push(JointTarget {
                        joint: t.joint,
                        target_rad: finite(&format!("{pt}.target"), t.target)?,
                        coefficient: positive(&format!("{pt}.coefficient"), t.coefficient)?,
                    });
                }
                (*weight, SubTask::JointTargets(out))
            }
            SubtaskSpec::Collision { .. } if pose => {
                return Err(SimError::invalid(
                    ps,
                    "collision",
                    "obstacle distances are distances of positions: not with teleop.task = \"pose\"",
                ));
            }
            SubtaskSpec::Collision {
                points,
                obstacles,
                weight,
            } => {
                let mut pts = Vec::with_capacity(points.len());
                for (j, pt) in points.iter().enumerate() {
                    let pp = format!("{ps}.points.{j}");
                    if pt.link >= robot.n_links() {
                        return Err(SimError::invalid(
                            format!("{pp}.link"),
                            pt.link,
                            format!("the arm has {} links (0-based)", robot.n_links()),
                        ));
                    }
                    let len = robot.link_length(pt.link);
                    let at = non_negative(&format!("{pp}.at"), pt.at)?;
                    if at > len * (1.0 + 1e-12) {
                        return Err(SimError::invalid(
                            format!("{pp}.at"),
                            at,
                            format!("must lie in [0, {len}] (the link's length)"),
                        ));
                    }
                    pts.push(ProtectedPoint {
                        link: pt.link,
                        at_m: at.min(len),
                    });
                }
                let mut obs = Vec::with_capacity(obstacles.len());
                for (j, o) in obstacles.iter().enumerate() {
                    let po = format!("{ps}.obstacles.{j}");
                    let c =
                        finite_vec(&format!("{po}.center"), &o.center, nt, "the task dimension")?;
                    let r = non_negative(&format!("{po}.r"), o.r)?;
                    let big = finite(&format!("{po}.R"), o.big_r)?;
                    if big <= r {
                        return Err(SimError::invalid(
                            format!("{po}.R"),
                            big,
                            format!("must exceed r = {r}"),
                        ));
                    }
                    obs.push(Obstacle {
                        center_m: c,
                        avoid_radius_m: big,
                        safe_radius_m: r,
                    });
                }
                (
                    *weight,
                    SubTask::CollisionAvoidance {
                        points: pts,
                        obstacles: obs,
                    },
                )
            }
        };
        let weight = non_negative(&format!("{ps}.weight"), weight)?;
        subtasks.push(WeightedSubTask { weight, task });
    }
    let mut norm = spec.clone();
    norm.q0 = Some(q0.clone());
    norm.qd0 = Some(qd0.clone());
    norm.base = Some(base.clone());
    norm.theta0 = Some(theta0.clone());
    norm.theta0_convention = ThetaConventionSpec::Canonical;
    let cfg = ArmConfig {
        robot,
        base_m: base,
        q0_rad: q0,
        qd0_radps: qd0,
        k_s: DMatrix::from_diagonal(&nalgebra::DVector::from_vec(k)),
        theta_hat0: theta0,
        gamma,
        subtasks,
    };
    Ok((cfg, norm))
}

fn human(spec: &HumanSpec, nt: usize, trace: &Option<ForceTrace>) -> Result<HumanModel, SimError> {
    let p = "teleop.human";
    Ok(match spec {
        HumanSpec::None => HumanModel::None,
        HumanSpec::Damping { k_d } => HumanModel::Damping {
            k_d: non_negative(&format!("{p}.k_d"), *k_d)?,
        },
        HumanSpec::SpringDamper {
            stiffness,
            damping,
            schedule,
        } => {
            let mut segs = Vec::with_capacity(schedule.len());
            for (k, s) in schedule.iter().enumerate() {
                let ps = format!("{p}.schedule.{k}");
                let start = finite(&format!("{ps}.start"), s.start)?;
                let end = match s.end {
                    Some(e) => {
                        finite(&format!("{ps}.end"), e)?;
                        if e <= start {
                            return Err(SimError::invalid(
                                format!("{ps}.end"),
                                e,
                                format!("must be after start = {start}"),
                            ));
                        }
                        e
                    }
                    None => f64::INFINITY,
                };
                segs.push(SetPoint {
                    start_secs: start,
                    end_secs: end,
                    target_m: finite_vec(
                        &format!("{ps}.target"),
                        &s.target,
                        nt,
                        "the task dimension",
                    )?,
                });
            }
            HumanModel::SpringDamper {
                stiffness_n_per_m: non_negative(&format!("{p}.stiffness"), *stiffness)?,
                damping_ns_per_m: non_negative(&format!("{p}.damping"), *damping)?,
                schedule: segs,
            }
        }
        HumanSpec::NonPassive { k_f, k_h } => HumanModel::NonPassive {
            k_f_n: finite_vec(&format!("{p}.K_f"), k_f, nt, "the task dimension")?,
            k_h: non_negative(&format!("{p}.k_h"), *k_h)?,
        },
        HumanSpec::Trace {
            file,
            times,
            forces,
        } => {
            let tr = match (file, times, forces) {
                (Some(_), None, None) => trace.clone().expect("read at validation"),
                (None, Some(ts), Some(fs)) => ForceTrace {
                    times_secs: ts.clone(),
                    forces_n: fs.clone(),
                },
                _ => {
                    return Err(SimError::invalid(
                        p,
                        "{kind = \"trace\"}",
                        "give either file = \"path\" or both times and forces",
                    ));
                }
            };
            let pt = if file.is_some() {
                format!("{p}.file")
            } else {
                p.to_owned()
            };
            check_trace(&tr, nt, &pt)?;
            // Checked just above, naming the fields: the table cannot refuse it.
            HumanModel::Trace(
                tr.table()
                    .map_err(|e| SimError::invalid(pt.as_str(), "(trace)", e.to_string()))?,
            )
        }
    })
}

fn check_trace(tr: &ForceTrace, nt: usize, p: &str) -> Result<(), SimError> {
    let file = p.ends_with(".file");
    let tp = if file {
        p.to_owned()
    } else {
        format!("{p}.times")
    };
    if tr.times_secs.is_empty() {
        return Err(SimError::invalid(
            tp,
            "[]",
            "a force trace needs at least one sample",
        ));
    }
    if !file && tr.forces_n.len() != tr.times_secs.len() {
        return Err(SimError::invalid(
            format!("{p}.forces"),
            format!("{} rows", tr.forces_n.len()),
            format!("must have one row per time ({})", tr.times_secs.len()),
        ));
    }
    for (i, t) in tr.times_secs.iter().enumerate() {
        let pi = if file {
            format!("{p} (sample {})", i + 1)
        } else {
            format!("{p}.times.{i}")
        };
        finite(&pi, *t)?;
        if i > 0 && *t <= tr.times_secs[i - 1] {
            return Err(SimError::invalid(
                pi,
                t,
                "times must be strictly increasing",
            ));
        }
    }
    for (i, row) in tr.forces_n.iter().enumerate() {
        let pi = if file {
            format!("{p} (sample {})", i + 1)
        } else {
            format!("{p}.forces.{i}")
        };
        finite_vec(&pi, row, nt, "the task dimension")?;
    }
    Ok(())
}

fn environment(spec: &EnvironmentSpec, nt: usize) -> Result<Environment, SimError> {
    let p = "teleop.environment";
    Ok(match spec {
        EnvironmentSpec::Free => Environment::FreeSpace,
        EnvironmentSpec::Passive { k_e } => Environment::Passive {
            k_e: non_negative(&format!("{p}.k_e"), *k_e)?,
        },
        EnvironmentSpec::Walls { walls } => {
            if walls.is_empty() {
                return Err(SimError::invalid(
                    format!("{p}.walls"),
                    "[]",
                    "needs at least one wall (or kind = \"free\")",
                ));
            }
            let mut out = Vec::with_capacity(walls.len());
            for (k, w) in walls.iter().enumerate() {
                let pw = format!("{p}.walls.{k}");
                let normal =
                    finite_vec(&format!("{pw}.normal"), &w.normal, nt, "the task dimension")?;
                if normal.iter().all(|x| *x == 0.0) {
                    return Err(SimError::invalid(
                        format!("{pw}.normal"),
                        show_vec(&normal),
                        "must be non-zero",
                    ));
                }
                out.push(Wall {
                    point_m: finite_vec(
                        &format!("{pw}.point"),
                        &w.point,
                        nt,
                        "the task dimension",
                    )?,
                    normal,
                    stiffness_n_per_m: non_negative(&format!("{pw}.stiffness"), w.stiffness)?,
                    damping_ns_per_m: non_negative(&format!("{pw}.damping"), w.damping)?,
                });
            }
            Environment::Walls(out)
        }
    })
}

/// A `netrobots_teleop` error after validation: a fault of the engine, not of the input.
fn teleop_fault(e: TeleopError) -> SimError {
    match e {
        TeleopError::Dde(e) => SimError::Integrator(e),
        e => SimError::Fault(e.to_string()),
    }
}

/// Reads and validates a JSON-like teleoperation scenario.
pub fn validate_teleop_value(value: &serde_json::Value) -> Result<TeleopPlan, SimError> {
    validate_teleop(&TeleopDoc::from_value(value)?)
}

fn read_trace_file(doc: &TeleopDoc) -> Result<Option<ForceTrace>, SimError> {
    let HumanSpec::Trace { file: Some(f), .. } = &doc.teleop.human else {
        return Ok(None);
    };
    let p = "teleop.human.file";
    let text = std::fs::read_to_string(f).map_err(|e| {
        SimError::invalid(
            p,
            format!("{f:?}"),
            format!("cannot read the force trace: {e}"),
        )
    })?;
    ForceTrace::parse(&text)
        .map(Some)
        .map_err(|e| SimError::invalid(p, format!("{f:?}"), e.to_string()))
}

/// The physics' input, the normalized document and each arm's controller.
type Built = (TeleopScenario, TeleopDoc, [ControllerMode; 2]);

fn build(doc: &TeleopDoc, trace: &Option<ForceTrace>) -> Result<Built, SimError> {
    let steps = time_span(doc.t_final, doc.dt, doc.record_every)?;
    let (t_final, dt) = (doc.t_final, doc.dt);
    if doc.robots.len() != 2 {
        return Err(SimError::invalid(
            "robots",
            format!("{} robots", doc.robots.len()),
            "a teleoperation scenario has exactly two robots: 0 the master, 1 the slave",
        ));
    }
    // The arms and the [teleop] table's fields are checked side by side: every wrong field of
    // them is reported at once (the slave's task dimension is checked against the master's).
    let tp = &doc.teleop;
    let mut errors = Errors::default();
    let master = errors.keep(arm(0, &doc.robots[0], None, tp.task));
    let nt_master = master.as_ref().map(|(m, _)| m.robot.task_dim());
    let slave = errors.keep(arm(1, &doc.robots[1], nt_master, tp.task));
    let nt = nt_master.or(slave.as_ref().map(|(s, _)| s.robot.task_dim()));
    let lambda = errors.keep(positive("teleop.lambda", tp.lambda));
    let k_r = errors.keep(positive("teleop.k_r", tp.k_r));
    let k_j =
        nt.and_then(|nt| errors.keep(gain("teleop.K_J", &tp.k_j, nt, "the task dimension", true)));
    let t1 = errors.keep(delay(
        "teleop.delay_master_to_slave",
        &tp.delay_master_to_slave,
        dt,
    ));
    let t2 = errors.keep(delay(
        "teleop.delay_slave_to_master",
        &tp.delay_slave_to_master,
        dt,
    ));
    let links = [
        (
            "teleop.link_master_to_slave",
            &tp.link_master_to_slave,
            &t1,
            "master_to_slave",
        ),
        (
            "teleop.link_slave_to_master",
            &tp.link_slave_to_master,
            &t2,
            "slave_to_master",
        ),
    ]
    .map(|(path, table, delay, channel)| match (table, delay, nt) {
        (Some(t), Some(d), Some(nt)) => errors.keep(link(path, t, d, dt, doc.seed, channel, nt)),
        _ => Some(None),
    });
    let human = nt.and_then(|nt| errors.keep(human(&tp.human, nt, trace)));
    let environment = nt.and_then(|nt| errors.keep(environment(&tp.environment, nt)));
    let min_manipulability = errors.keep(non_negative(
        "teleop.min_manipulability",
        tp.min_manipulability,
    ));
    let warn_manipulability = errors.keep(non_negative(
        "teleop.warn_manipulability",
        tp.warn_manipulability,
    ));
    let max_abs_state = errors.keep(positive("divergence_limit", doc.divergence_limit));
    let controllers =
        [0, 1].map(|i| errors.keep(check_controller(i, &doc.robots[i].controller, dt)));
    errors.finish()?;
    let controllers = controllers.map(|c| c.expect("checked above"));
    let checked = "every field was checked above";
    let ((master, nm), (slave, ns)) = (master.expect(checked), slave.expect(checked));
    let nt = master.robot.task_dim();
    let per_sample = 2 * (3 * master.robot.dof() + 5 * nt + master.robot.n_params())
        + 2 * (slave.robot.dof() + slave.robot.n_params())
        + 8;
    recording_size(
        steps / doc.record_every as f64 + 3.0,
        per_sample,
        doc.record_every,
    )?;
    let (lambda, k_r, k_j) = (
        lambda.expect(checked),
        k_r.expect(checked),
        k_j.expect(checked),
    );
    let (t1, t2) = (t1.expect(checked), t2.expect(checked));
    let [link_m2s, link_s2m] = links.map(|l| l.expect(checked));
    let (human, environment) = (human.expect(checked), environment.expect(checked));
    let (min_manipulability, warn_manipulability, max_abs_state) = (
        min_manipulability.expect(checked),
        warn_manipulability.expect(checked),
        max_abs_state.expect(checked),
    );
    let sc = TeleopScenario {
        master,
        slave,
        lambda,
        k_r,
        k_j: DMatrix::from_diagonal(&nalgebra::DVector::from_vec(k_j)),
        delay_master_to_slave: t1,
        delay_slave_to_master: t2,
        human,
        environment,
        dt_secs: dt,
        t_final_secs: t_final,
        record_every: doc.record_every as usize,
        min_manipulability,
        warn_manipulability,
        max_abs_state,
        link_master_to_slave: link_m2s,
        link_slave_to_master: link_s2m,
    };
    let mut norm = doc.clone();
    norm.robots = vec![nm, ns];
    Ok((sc, norm, controllers))
}

/// Every semantic check of a teleoperation scenario, each failure naming the user's field
/// path (a force trace file is read here, once); the gain checks of Theorems 4.2/4.3 and
/// (4.29) and the static reachability warnings come with the plan.
pub fn validate_teleop(doc: &TeleopDoc) -> Result<TeleopPlan, SimError> {
    let trace = read_trace_file(doc)?;
    let (scenario, normalized, controllers) = build(doc, &trace)?;
    let gains = crate::run::gain_report(&scenario);
    let careless = careless_warnings(
        doc.t_final,
        doc.dt,
        doc.record_every,
        &[
            (
                "teleop.delay_master_to_slave".into(),
                scenario.delay_master_to_slave.max_delay_secs(),
            ),
            (
                "teleop.delay_slave_to_master".into(),
                scenario.delay_slave_to_master.max_delay_secs(),
            ),
        ],
    );
    let reach = crate::run::reach_warnings(&scenario);
    let mut warnings = gains.warnings.clone();
    warnings.extend(reach.iter().cloned());
    warnings.extend(careless.iter().cloned());
    Ok(TeleopPlan {
        doc: doc.clone(),
        normalized,
        scenario,
        gains,
        warnings,
        reach,
        careless,
        controllers,
    })
}

impl TeleopPlan {
    /// The document as the user gave it.
    pub fn doc(&self) -> &TeleopDoc {
        &self.doc
    }
    /// The document with every default filled in.
    pub fn normalized_doc(&self) -> &TeleopDoc {
        &self.normalized
    }
    /// The gain checks of Theorems 4.2, 4.3 and (4.29).
    pub fn gains(&self) -> &GainReport {
        &self.gains
    }
    /// The physics' input, as validated (each run clones it).
    pub fn scenario(&self) -> &TeleopScenario {
        &self.scenario
    }

    /// How each arm's law runs (`robots.<i>.controller`), master first.
    pub fn controllers(&self) -> [ControllerMode; 2] {
        self.controllers
    }

    /// What a law given at run time for arm `i` is told (see [`crate::sampled`] for `extra`).
    pub fn law_info(&self, i: usize, period_secs: f64) -> LawInfo {
        let sc = &self.scenario;
        let arms = [&sc.master, &sc.slave];
        let (a, norm) = (arms[i], &self.normalized);
        let (n, m, p) = (a.robot.dof(), a.robot.task_dim(), a.robot.n_params());
        let model = |k: usize| {
            let mut theta = vec![0.0; arms[k].robot.n_params()];
            arms[k].robot.params(&mut theta);
            let mut v = serde_json::to_value(norm.robots[k].model.with_defaults())
                .expect("a model spec serializes");
            v["theta"] = theta.into();
            v
        };
        let robot = |k: usize| {
            let mut v = serde_json::to_value(&norm.robots[k]).expect("a robot serializes");
            v["model"] = model(k);
            v
        };
        let diag = |g: &DMatrix<f64>| g.diagonal().iter().copied().collect::<Vec<f64>>();
        let role = ["master", "slave"][i];
        LawInfo {
            role,
            index: i,
            dof: n,
            dt_secs: sc.dt_secs,
            sample_period_secs: period_secs,
            output: ("tau", n),
            received: vec![("X".into(), m), ("Xdot".into(), m)],
            extra: serde_json::json!({
                "model": model(i),
                "controller": norm.robots[i].controller,
                "scenario": norm.name,
                "base": a.base_m,
                "K": diag(&a.k_s),
                "adapt": a.gamma.is_some(),
                "Gamma": a.gamma.as_ref().map(diag),
                "theta0": a.theta_hat0,
                "robots": [robot(0), robot(1)],
                "teleop": norm.teleop,
                "lambda": sc.lambda,
                "k_r": sc.k_r,
                "K_J": diag(&sc.k_j),
                "dof": n,
                "task_dim": m,
                "n_params": p,
            }),
        }
    }

    /// The storage functional of the theorem that covers this scenario.
    pub fn storage_name(&self) -> &'static str {
        let tp = &self.doc.teleop;
        match (&tp.human, &tp.environment) {
            (HumanSpec::None, EnvironmentSpec::Free) => "thm_4_1",
            (HumanSpec::Damping { .. }, EnvironmentSpec::Free) => "thm_4_2",
            _ => "thm_4_3",
        }
    }
}

/// Validates `doc` and returns it with every default filled in.
pub fn normalize_teleop(doc: &TeleopDoc) -> Result<TeleopDoc, SimError> {
    Ok(validate_teleop(doc)?.normalized)
}

impl Experiment for TeleopPlan {
    type Stepper<'a> = TeleopRun<'a>;

    fn kind(&self) -> Kind {
        Kind::Teleop
    }

    fn start_with(&self, mut laws: Laws) -> Result<TeleopRun<'_>, SimError> {
        let python = [0, 1].map(|i| {
            matches!(self.controllers[i], ControllerMode::External { .. })
                .then(|| format!("robots.{i}.controller.kind"))
        });
        check_laws(&laws, &python)?;
        let controllers = [0, 1].map(|i| match self.controllers[i] {
            ControllerMode::Continuous => ArmController::Continuous,
            ControllerMode::Sampled { period_secs } => ArmController::Sampled { period_secs },
            ControllerMode::External { period_secs } => ArmController::Law {
                period_secs,
                law: laws
                    .take(i)
                    .expect("check_laws: every python arm has its law"),
                info: self.law_info(i, period_secs),
            },
        });
        let sc = self.scenario.clone();
        let first_arrival = sc
            .delay_master_to_slave
            .min_delay_secs()
            .min(sc.delay_slave_to_master.min_delay_secs());
        let dt = sc.dt_secs;
        let units = [
            torque_unit(&*sc.master.robot),
            torque_unit(&*sc.slave.robot),
        ];
        let joule = energy_unit(&*sc.slave.robot);
        // Checked and its gains computed at validation: the run starts without doing either again.
        let (history, gains, reach) = (self.doc.history, self.gains.clone(), self.reach.clone());
        let sim = TeleopSim::start_with_controllers(sc, history, gains, reach, controllers)
            .map_err(teleop_fault)?;
        Ok(TeleopRun {
            plan: self,
            sim,
            first_arrival,
            dt,
            units,
            joule,
        })
    }

    fn warnings(&self) -> &[String] {
        &self.warnings
    }

    fn normalized(&self) -> serde_json::Value {
        self.normalized.to_value()
    }
}

/// A Chapter-4 run in progress.
pub struct TeleopRun<'a> {
    plan: &'a TeleopPlan,
    sim: TeleopSim,
    /// The first time a delayed signal can arrive, s.
    first_arrival: f64,
    dt: f64,
    /// Torque units of the master and the slave.
    units: [&'static str; 2],
    /// Energy unit of the storage functionals.
    joule: &'static str,
}

impl Stepper for TeleopRun<'_> {
    fn time_secs(&self) -> f64 {
        self.sim.time_secs()
    }

    fn step(&mut self) -> Result<Option<Status>, SimError> {
        self.sim.step().map_err(teleop_fault)
    }

    /// Metrics: `e1_final`, `e1_peak`, `e2_final`, `e2_peak`, `ed1_final`, `ed1_peak`,
    /// `ed2_final`, `ed2_peak` (Euclidean norms of (4.3)'s errors and their rates at the last
    /// sample / over the run); `storage_max_over_initial` (max V / V(0) of the applicable
    /// functional, see [`TeleopPlan::storage_name`]) and `storage_max_increase` (largest rise
    /// over any earlier value), also per theorem as `thm_4_k_max_over_initial`,
    /// `thm_4_k_max_increase`; `manipulability_slave_min`, `manipulability_slave_mean`,
    /// `manipulability_master_min`; with walls `contact_time` (first sample with the slave tip
    /// on a wall's closed side, `inf` when never); with a collision sub-task
    /// `min_clearance_minus_r` (smallest `d − r`); with packet links the links' counts
    /// (`packets_sent`, …, `netrobots_experiment::link::link_metrics`; per channel,
    /// `"master_to_slave"` and `"slave_to_master"`, in `info["links"]`).
    fn finish(self, status: Status) -> Result<Run, SimError> {
        let plan = self.plan;
        let steps = self.sim.steps_taken();
        let stopped_at_secs = self.sim.time_secs();
        let mut r = self.sim.into_result();
        let dt = self.dt;
        let first_arrival = self.first_arrival;
        if let Status::Diverged { t_secs, reason } = &status {
            r.warnings
                .push(format!("run stopped at t = {t_secs:.3} s: {reason}"));
            if *t_secs < first_arrival {
                // Nothing delayed had arrived yet: the local loop of each arm alone blew up.
                r.warnings.push(format!(
                    "diverged at t = {t_secs:.4} s, before the first delayed signal arrived \
                     (t = {first_arrival:.3} s): the local loop (λ, k_r, K) is too stiff for dt = {dt} s; \
                     try a smaller dt"
                ));
            }
        }
        let mut metrics = metrics(plan, &r);
        let storage_name = plan.storage_name();
        // The run's own list starts with the validation's gain checks and reachability.
        let mut warnings = r.warnings.clone();
        warnings.extend(plan.careless.iter().cloned());
        let mut info = serde_json::json!({ "gains": gains_json(&r.gains) });
        if !r.links.is_empty() {
            let counts: Vec<_> = r.links.iter().map(|(k, c)| (*k, *c)).collect();
            link_metrics(&counts, &mut metrics, &mut info);
            for (key, log) in r.link_logs.iter().cloned() {
                info["links"][key]["log"] = log;
            }
        }
        let stored = match storage_name {
            "thm_4_1" => r.storage.thm_4_1.clone(),
            "thm_4_2" => r.storage.thm_4_2.clone(),
            _ => r.storage.thm_4_3.clone(),
        };
        let [u0, u1] = self.units;
        let arm = |robot: usize| Some(robot);
        let mut signals = Vec::with_capacity(32);
        let mut push = |name: &str, robot: usize, unit: &'static str, series: crate::Series| {
            signals.push(Signal::new(name, arm(robot), unit, series.dim, series.data));
        };
        push("q", 0, "rad", r.q1);
        push("qd", 0, "rad/s", r.qd1);
        push("X", 0, "m", r.x1);
        push("Xd", 0, "m/s", r.xd1);
        push("tau", 0, u0, r.tau1);
        push("F", 0, "N", r.f1);
        push("theta_hat", 0, "", r.theta_hat1);
        push("s", 0, "rad/s", r.s1);
        push("e", 0, "m", r.e1);
        push("ed", 0, "m/s", r.ed1);
        push("q", 1, "rad", r.q2);
        push("qd", 1, "rad/s", r.qd2);
        push("X", 1, "m", r.x2);
        push("Xd", 1, "m/s", r.xd2);
        push("tau", 1, u1, r.tau2);
        push("F", 1, "N", r.f2);
        push("theta_hat", 1, "", r.theta_hat2);
        push("s", 1, "rad/s", r.s2);
        push("e", 1, "m", r.e2);
        push("ed", 1, "m/s", r.ed2);
        signals.push(Signal::new(
            "manipulability",
            arm(0),
            "",
            0,
            r.manipulability_master,
        ));
        signals.push(Signal::new(
            "manipulability",
            arm(1),
            "",
            0,
            r.manipulability_slave,
        ));
        signals.push(Signal::new(
            "min_clearance",
            arm(1),
            "m",
            0,
            r.min_clearance_m,
        ));
        signals.extend(r.link_signals.iter().cloned());
        signals.push(Signal::new("storage", None, self.joule, 0, stored));
        signals.push(Signal::new(
            "storage.thm_4_1",
            None,
            self.joule,
            0,
            r.storage.thm_4_1,
        ));
        signals.push(Signal::new(
            "storage.thm_4_2",
            None,
            self.joule,
            0,
            r.storage.thm_4_2,
        ));
        signals.push(Signal::new(
            "storage.thm_4_3",
            None,
            self.joule,
            0,
            r.storage.thm_4_3,
        ));
        Ok(Run {
            kind: Kind::Teleop,
            t_secs: r.t_secs,
            signals,
            storage_name,
            status,
            stopped_at_secs,
            metrics,
            warnings,
            steps,
            info,
        })
    }
}

/// The metrics of docs/scenario.md (listed at [`TeleopRun::finish`]).
/// With `teleop.task = "pose"`: `orientation_error_final` and `orientation_error_peak`, the
/// slave's orientation against the master's, `|φ_2 − φ_1|` (rad, undelayed; the third
/// coordinate of `X`).
fn orientation_metrics(r: &TeleopResult, m: &mut BTreeMap<String, f64>) {
    let err: Vec<f64> = (0..r.t_secs.len())
        .map(|i| (r.x2.row(i)[2] - r.x1.row(i)[2]).abs())
        .collect();
    m.insert(
        "orientation_error_final".into(),
        err.last().copied().unwrap_or(f64::NAN),
    );
    m.insert(
        "orientation_error_peak".into(),
        err.iter().copied().fold(0.0, f64::max),
    );
}

fn metrics(plan: &TeleopPlan, r: &TeleopResult) -> BTreeMap<String, f64> {
    let mut m = BTreeMap::new();
    for (name, s) in [
        ("e1", &r.e1),
        ("e2", &r.e2),
        ("ed1", &r.ed1),
        ("ed2", &r.ed2),
    ] {
        let n = s.len();
        m.insert(
            format!("{name}_final"),
            if n > 0 { s.norm(n - 1) } else { f64::NAN },
        );
        m.insert(
            format!("{name}_peak"),
            (0..n).map(|i| s.norm(i)).fold(0.0, f64::max),
        );
    }
    let storage_name = plan.storage_name();
    for (name, v) in [
        ("thm_4_1", &r.storage.thm_4_1),
        ("thm_4_2", &r.storage.thm_4_2),
        ("thm_4_3", &r.storage.thm_4_3),
    ] {
        m.insert(format!("{name}_max_over_initial"), max_over_initial(v));
        m.insert(format!("{name}_max_increase"), max_rise(v));
        if name == storage_name {
            m.insert("storage_max_over_initial".into(), max_over_initial(v));
            m.insert("storage_max_increase".into(), max_rise(v));
        }
    }
    let ms = &r.manipulability_slave;
    m.insert(
        "manipulability_slave_min".into(),
        ms.iter().copied().fold(f64::INFINITY, f64::min),
    );
    m.insert(
        "manipulability_slave_mean".into(),
        if ms.is_empty() {
            f64::NAN
        } else {
            ms.iter().sum::<f64>() / ms.len() as f64
        },
    );
    m.insert(
        "manipulability_master_min".into(),
        r.manipulability_master
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min),
    );
    if plan.doc.teleop.task == Some(TaskKind::Pose) {
        orientation_metrics(r, &mut m);
    }
    if let EnvironmentSpec::Walls { walls } = &plan.doc.teleop.environment {
        let mut contact = f64::INFINITY;
        'outer: for i in 0..r.t_secs.len() {
            let x = r.x2.row(i);
            for w in walls {
                let side: f64 = x
                    .iter()
                    .zip(&w.point)
                    .zip(&w.normal)
                    .map(|((a, b), c)| (a - b) * c)
                    .sum();
                if side < 0.0 {
                    contact = r.t_secs[i];
                    break 'outer;
                }
            }
        }
        m.insert("contact_time".into(), contact);
    }
    let has_collision = plan.doc.robots.iter().any(|rb| {
        rb.subtasks
            .iter()
            .any(|s| matches!(s, SubtaskSpec::Collision { .. }))
    });
    if has_collision {
        m.insert(
            "min_clearance_minus_r".into(),
            r.min_clearance_m
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min),
        );
    }
    m
}

/// The gain checks of Theorems 4.2, 4.3 and (4.29) as a JSON table.
fn gains_json(g: &GainReport) -> serde_json::Value {
    serde_json::json!({
        "lambda": g.lambda,
        "k_r": g.k_r,
        "t_bar": g.t_bar_secs,
        "theorem_4_2": g.theorem_4_2.as_ref().map(|c| serde_json::json!({
            "k_d": c.k_d, "lambda_upper": c.lambda_upper, "lambda_lower": c.lambda_lower,
            "satisfied": c.satisfied,
        })),
        "inequality_4_29": g.inequality_4_29.as_ref().map(|c| serde_json::json!({
            "lhs": c.lhs, "rhs": c.rhs, "satisfied": c.satisfied,
        })),
        "theorem_4_3": {
            "lambda_t_bar": g.theorem_4_3.lambda_t_bar,
            "k_r_lower": g.theorem_4_3.k_r_lower,
            "satisfied": g.theorem_4_3.satisfied,
        },
        "warnings": g.warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `ch4.teleop_damping` as its TOML file gives it (the adaptive, printed Θ(0) case), made
    /// short, with a joint-limit sub-task on the slave.
    fn doc() -> serde_json::Value {
        let text = include_str!(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../python/netrobots/presets/ch4.teleop_damping.toml"
        ));
        let mut v: serde_json::Value = toml::from_str(text).unwrap();
        v["t_final"] = serde_json::json!(0.5);
        v["dt"] = serde_json::json!(5e-3);
        v["robots"][1]["subtasks"] = serde_json::json!(
            [{"kind": "joint_limits", "limits": [{"joint": 0, "min": -0.5, "max": 0.5}]}]
        );
        v
    }

    #[test]
    fn errors_name_their_paths() {
        let cases: Vec<(&str, serde_json::Value, &str)> = vec![
            ("/teleop/lambda", serde_json::json!(-1.0), "teleop.lambda"),
            ("/teleop/K_J", serde_json::json!([1.0]), "teleop.K_J"),
            (
                "/robots/1/subtasks/0/limits/0/min",
                serde_json::json!(0.2),
                "robots.1.subtasks.0.limits.0.min",
            ),
            (
                "/robots/1/subtasks/0/limits/0/joint",
                serde_json::json!(7),
                "robots.1.subtasks.0.limits.0.joint",
            ),
            (
                "/robots/1/theta0",
                serde_json::json!([1.0]),
                "robots.1.theta0",
            ),
            ("/robots/0/base", serde_json::json!([0.0]), "robots.0.base"),
            (
                "/teleop/delay_slave_to_master",
                serde_json::json!({"kind": "none"}),
                "teleop.delay_slave_to_master",
            ),
            (
                "/teleop/delay_master_to_slave/value",
                serde_json::json!(1e-3),
                "teleop.delay_master_to_slave",
            ),
            (
                "/teleop/human",
                serde_json::json!({"kind": "spring_damper", "stiffness": 1.0, "damping": 1.0,
                "schedule": [{"start": 0.0, "target": [1.0]}]}),
                "teleop.human.schedule.0.target",
            ),
            (
                "/teleop/environment",
                serde_json::json!({"kind": "walls", "walls": [{"point": [0.0, 0.0],
                "normal": [0.0, 0.0], "stiffness": 1.0, "damping": 0.0}]}),
                "teleop.environment.walls.0.normal",
            ),
            ("/teleop/bogus", serde_json::json!(1), "teleop.bogus"),
            ("/robots/0/Gamma", serde_json::json!(-1.0), "robots.0.Gamma"),
        ];
        for (ptr, val, want) in cases {
            let mut v = doc();
            let (parent, key) = ptr.rsplit_once('/').unwrap();
            v.pointer_mut(parent).unwrap()[key] = val;
            let e = validate_teleop_value(&v).unwrap_err();
            assert_eq!(e.path(), want, "{ptr}: {e}");
        }
        let mut v = doc();
        v["robots"][1]["adapt"] = serde_json::json!(true);
        v["robots"][1].as_object_mut().unwrap().remove("Gamma");
        assert_eq!(
            validate_teleop_value(&v).unwrap_err().path(),
            "robots.1.Gamma"
        );
    }

    #[test]
    fn normalized_theta0_is_canonical_and_round_trips() {
        let plan = validate_teleop_value(&doc()).unwrap();
        let n = &plan.normalized;
        assert_eq!(
            n.robots[1].theta0_convention,
            ThetaConventionSpec::Canonical
        );
        let th = n.robots[1].theta0.as_ref().unwrap();
        assert!((th[6] - 60.0 / 9.8).abs() < 1e-12 && th[0] == 7.0);
        assert_eq!(n.robots[1].base.as_deref(), Some(&[0.0, 0.0][..]));
        let again = validate_teleop_value(&n.to_value()).unwrap();
        assert_eq!(again.normalized, *n);
        assert!(plan.gains.theorem_4_2.as_ref().unwrap().satisfied);
    }
}
