//! The input of a run: both arms ([`ArmConfig`]), the gains of (4.5)/(4.7)/(4.10)/(4.11), the
//! delays T1 (master → slave) and T2 (slave → master) of (4.3), the human operator
//! ([`HumanModel`]) and the environment ([`Environment`]) of (4.1), and the step settings.
//!
//! # Frames and base placement
//! Every task-space quantity (set-points, walls, obstacles, `X_i`, `F_i`) lives in one world
//! frame; arm `i`'s end-effector is `X_i = base_i + h_i(q_i)` (4.2). The dissertation does not
//! say where the bases stand (SCENARIOS.md, "Not given"); the resolution the `ch4.*` presets
//! use is in docs/scenario.md and checked in `tests/section45.rs`.
//!
//! # Force conventions (4.1)
//! `F1` is the human's force on the master tip (enters as `+J1ᵀ F1`); `F2` is the force the
//! slave exerts on the environment (enters as `−J2ᵀ F2`), so a wall pushing the slave back with
//! force `f` gives `F2 = −f`. Both are reported in these conventions.

use nalgebra::DMatrix;

use netrobots_dde::{Delay, Table};

use crate::error::TeleopError;
use crate::subtask::WeightedSubTask;

pub use netrobots_experiment::model::ArmModel;

/// One arm of the pair.
#[derive(Debug, Clone)]
pub struct ArmConfig {
    /// The model (any [`Robot`]; the master may be redundant too).
    pub robot: ArmModel,
    /// Position of the arm's base in the world frame, metres (length = task dimension).
    pub base_m: Vec<f64>,
    /// Initial joint angles `q_i(0)`, rad.
    pub q0_rad: Vec<f64>,
    /// Initial joint rates `q̇_i(0)`, rad/s (the history before 0 holds these values).
    pub qd0_radps: Vec<f64>,
    /// `K_i` of (4.5), n × n, symmetric positive semi-definite (Remark 4.1 allows `K_1 = 0`).
    pub k_s: DMatrix<f64>,
    /// Initial estimate `Θ̂_i(0)` in the robot's own (canonical) ordering, length
    /// `robot.n_params()`. Use `PlanarArm::theta_from_convention` for Chapter 4's printed
    /// gravity-times-g entries (ERRATA 7).
    pub theta_hat0: Vec<f64>,
    /// Adaptation gain Γ_i of (4.11), `Θ̂' = −Γ Yᵀ s` (ERRATA 6: Γ is the gain itself);
    /// p × p symmetric positive definite. `None`: no adaptation (`Θ̂ ≡ Θ̂(0)`).
    pub gamma: Option<DMatrix<f64>>,
    /// Null-space sub-tasks through ψ (4.38) (usually only on the redundant slave).
    pub subtasks: Vec<WeightedSubTask>,
}

/// One segment of a set-point schedule: the human pulls towards `target_m` for
/// `start_secs ≤ t < end_secs`.
#[derive(Debug, Clone, PartialEq)]
pub struct SetPoint {
    /// Start, seconds.
    pub start_secs: f64,
    /// End, seconds (`f64::INFINITY` allowed: "after t = 30").
    pub end_secs: f64,
    /// Target position of the master tip, world frame, metres.
    pub target_m: Vec<f64>,
}

/// A recorded force trace as read from a text table (`t, f_1, …, f_m` per line); the human
/// model uses it as a [`Table`] ([`ForceTrace::table`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ForceTrace {
    /// Strictly increasing sample times, seconds.
    pub times_secs: Vec<f64>,
    /// Force samples, one row (task dimension) per time, newtons.
    pub forces_n: Vec<Vec<f64>>,
}

impl ForceTrace {
    /// Parses a text table: one sample per line, `t, f_1, …, f_m` separated by commas or
    /// white space; empty lines and lines starting with `#` are skipped. (The caller reads the
    /// file; this crate does no I/O.)
    pub fn parse(text: &str) -> Result<Self, TeleopError> {
        let mut times = Vec::new();
        let mut forces = Vec::new();
        for (ln, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let nums: Result<Vec<f64>, _> = line
                .split(|c: char| c == ',' || c.is_whitespace())
                .filter(|s| !s.is_empty())
                .map(str::parse::<f64>)
                .collect();
            let nums = nums.map_err(|e| {
                TeleopError::invalid(format!("force_trace line {}", ln + 1), line, e.to_string())
            })?;
            if nums.len() < 2 {
                return Err(TeleopError::invalid(
                    format!("force_trace line {}", ln + 1),
                    line,
                    "needs a time and at least one force component",
                ));
            }
            times.push(nums[0]);
            forces.push(nums[1..].to_vec());
        }
        Ok(Self {
            times_secs: times,
            forces_n: forces,
        })
    }

    /// The trace as the one piecewise-linear [`Table`] of netrobots (linear between samples,
    /// held before the first and after the last: end a trace with a zero row to let go).
    pub fn table(&self) -> Result<Table, TeleopError> {
        Table::new(self.times_secs.clone(), self.forces_n.clone()).map_err(|e| {
            TeleopError::invalid(
                "human.trace",
                format!("{} samples", self.times_secs.len()),
                e.to_string(),
            )
        })
    }
}

/// The human operator's force `F1` on the master tip.
#[derive(Debug, Clone, PartialEq)]
pub enum HumanModel {
    /// No force (`F1 = 0`, free motion of Theorem 4.1).
    None,
    /// `F1 = −k_d Ẋ1` (Theorem 4.2); `k_d` in N·s/m.
    Damping {
        /// Damping gain, N·s/m (≥ 0).
        k_d: f64,
    },
    /// `F1 = K (X* − X1) − B Ẋ1` while a schedule segment is active, 0 otherwise (Section 4.5).
    SpringDamper {
        /// Spring gain K, N/m.
        stiffness_n_per_m: f64,
        /// Damper gain B, N·s/m.
        damping_ns_per_m: f64,
        /// Active segments (may not overlap; the first active one is used).
        schedule: Vec<SetPoint>,
    },
    /// The non-passive operator of (4.30): `F1 = K_f − k_h r1`, `r1 = −λ e1 + Ẋ1`.
    NonPassive {
        /// Constant force `K_f`, newtons (task dimension).
        k_f_n: Vec<f64>,
        /// Gain `k_h ≥ 0`.
        k_h: f64,
    },
    /// A recorded trace.
    Trace(Table),
}

/// A half-plane (half-space) wall: the free side is where `(X − point)·normal ≥ 0`. On
/// penetration `p = −(X − point)·normal > 0` it pushes the slave tip with
/// `f = (K p − B Ẋ·normal) normal`; no force otherwise (the wall of Fig 4.7).
#[derive(Debug, Clone, PartialEq)]
pub struct Wall {
    /// A point on the wall's surface, world frame, metres.
    pub point_m: Vec<f64>,
    /// Normal pointing into the free side (normalised at setup; non-zero).
    pub normal: Vec<f64>,
    /// Spring gain K, N/m (≥ 0).
    pub stiffness_n_per_m: f64,
    /// Damper gain B, N·s/m (≥ 0).
    pub damping_ns_per_m: f64,
}

/// What the slave's environment does (gives `F2` of (4.1)).
#[derive(Debug, Clone, PartialEq)]
pub enum Environment {
    /// `F2 = 0`.
    FreeSpace,
    /// Walls; their forces add.
    Walls(Vec<Wall>),
    /// The passive environment of (4.30): `F2 = k_e r2`.
    Passive {
        /// Gain `k_e ≥ 0`.
        k_e: f64,
    },
}

/// A complete teleoperation run. Units: SI, angles in radians.
#[derive(Debug, Clone)]
pub struct TeleopScenario {
    /// The master (arm 1), moved by the human.
    pub master: ArmConfig,
    /// The slave (arm 2), redundant, in the remote environment.
    pub slave: ArmConfig,
    /// λ of (4.7), 1/s (> 0).
    pub lambda: f64,
    /// `k_r` of (4.10) (> 0).
    pub k_r: f64,
    /// `K_J` of (4.10), task-dim square, symmetric positive definite.
    pub k_j: DMatrix<f64>,
    /// T1: master → slave delay of (4.3) (any [`Delay`]; must be ≥ `dt_secs`).
    pub delay_master_to_slave: Delay,
    /// T2: slave → master delay.
    pub delay_slave_to_master: Delay,
    /// The operator.
    pub human: HumanModel,
    /// The remote environment.
    pub environment: Environment,
    /// Fixed RK4 step, seconds. Section 4.5 runs are accurate with `2e-3`.
    pub dt_secs: f64,
    /// Final time, seconds.
    pub t_final_secs: f64,
    /// Record every this many steps (and the last step). ≥ 1.
    pub record_every: usize,
    /// The run stops as `Diverged { Singular }` when either arm's manipulability
    /// `sqrt(det(J Jᵀ))` falls below this (m² for planar arms). Default use: `1e-2`.
    pub min_manipulability: f64,
    /// A warning (not a stop) is recorded the first time an arm's manipulability falls below
    /// this. Default use: `0.2`.
    pub warn_manipulability: f64,
    /// The run stops as diverged when a state component exceeds this. Default use: `1e6`.
    pub max_abs_state: f64,
    /// A packet link on the master → slave channel (`teleop.link_master_to_slave`, issue 19),
    /// checked by the document's validation; `None`: the continuous channel. Its
    /// `zero_on_expiry` is set by the run ([`crate::run`]: `Ẋ` zeroed, `X` and the storage's
    /// quadratures held).
    pub link_master_to_slave: Option<netrobots_dde::ReaderLink>,
    /// A packet link on the slave → master channel (`teleop.link_slave_to_master`).
    pub link_slave_to_master: Option<netrobots_dde::ReaderLink>,
}

pub(crate) fn check_spd(
    field: &str,
    m: &DMatrix<f64>,
    n: usize,
    semi: bool,
) -> Result<(), TeleopError> {
    if m.nrows() != n || m.ncols() != n {
        return Err(TeleopError::invalid(
            field,
            format!("{}×{}", m.nrows(), m.ncols()),
            format!("must be {n}×{n}"),
        ));
    }
    if m.iter().any(|x| !x.is_finite()) {
        return Err(TeleopError::invalid(
            field,
            "non-finite entry",
            "must be finite",
        ));
    }
    let sym = (m - m.transpose()).amax() <= 1e-12 * (1.0 + m.amax());
    if !sym {
        return Err(TeleopError::invalid(
            field,
            format!("{m}"),
            "must be symmetric",
        ));
    }
    let ev = m.clone().symmetric_eigenvalues();
    let lo = ev.min();
    if (semi && lo < -1e-12) || (!semi && lo <= 0.0) {
        return Err(TeleopError::invalid(
            field,
            format!("smallest eigenvalue {lo}"),
            if semi {
                "must be positive semi-definite"
            } else {
                "must be positive definite"
            },
        ));
    }
    Ok(())
}

pub(crate) fn check_vec(field: &str, v: &[f64], n: usize) -> Result<(), TeleopError> {
    if v.len() != n {
        return Err(TeleopError::invalid(
            field,
            format!("{} entries", v.len()),
            format!("must have {n} entries"),
        ));
    }
    if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(TeleopError::invalid(
            format!("{field}[{i}]"),
            x,
            "must be finite",
        ));
    }
    Ok(())
}

fn check_pos(field: &str, x: f64, allow_zero: bool) -> Result<(), TeleopError> {
    if !x.is_finite() || x < 0.0 || (!allow_zero && x == 0.0) {
        return Err(TeleopError::invalid(
            field,
            x,
            if allow_zero {
                "must be finite and ≥ 0"
            } else {
                "must be finite and > 0"
            },
        ));
    }
    Ok(())
}

impl TeleopScenario {
    /// Checks every field that the arm setup does not (gains, models, step settings).
    pub(crate) fn validate_common(&self) -> Result<(), TeleopError> {
        let nt = self.master.robot.task_dim();
        if self.slave.robot.task_dim() != nt {
            return Err(TeleopError::invalid(
                "slave.robot",
                format!("task dimension {}", self.slave.robot.task_dim()),
                format!("must equal the master's ({nt})"),
            ));
        }
        check_pos("lambda", self.lambda, false)?;
        check_pos("k_r", self.k_r, false)?;
        check_spd("k_j", &self.k_j, nt, false)?;
        check_pos("dt_secs", self.dt_secs, false)?;
        check_pos("t_final_secs", self.t_final_secs, false)?;
        if self.record_every == 0 {
            return Err(TeleopError::invalid("record_every", 0, "must be ≥ 1"));
        }
        check_pos("min_manipulability", self.min_manipulability, true)?;
        check_pos("warn_manipulability", self.warn_manipulability, true)?;
        if self.max_abs_state.is_nan() || self.max_abs_state <= 0.0 {
            return Err(TeleopError::invalid(
                "max_abs_state",
                self.max_abs_state,
                "must be > 0",
            ));
        }
        match &self.human {
            HumanModel::None => {}
            HumanModel::Damping { k_d } => check_pos("human.k_d", *k_d, true)?,
            HumanModel::SpringDamper {
                stiffness_n_per_m,
                damping_ns_per_m,
                schedule,
            } => {
                check_pos("human.stiffness_n_per_m", *stiffness_n_per_m, true)?;
                check_pos("human.damping_ns_per_m", *damping_ns_per_m, true)?;
                for (i, s) in schedule.iter().enumerate() {
                    check_vec(&format!("human.schedule[{i}].target_m"), &s.target_m, nt)?;
                    if !(s.start_secs.is_finite() && s.end_secs > s.start_secs) {
                        return Err(TeleopError::invalid(
                            format!("human.schedule[{i}]"),
                            format!("[{}, {})", s.start_secs, s.end_secs),
                            "needs a finite start before the end",
                        ));
                    }
                }
            }
            HumanModel::NonPassive { k_f_n, k_h } => {
                check_vec("human.k_f_n", k_f_n, nt)?;
                check_pos("human.k_h", *k_h, true)?;
            }
            HumanModel::Trace(tr) => {
                if tr.dim() != nt {
                    return Err(TeleopError::invalid(
                        "human.trace",
                        format!("{} forces per sample", tr.dim()),
                        format!("must have the task dimension {nt}"),
                    ));
                }
            }
        }
        match &self.environment {
            Environment::FreeSpace => {}
            Environment::Passive { k_e } => check_pos("environment.k_e", *k_e, true)?,
            Environment::Walls(ws) => {
                for (i, w) in ws.iter().enumerate() {
                    check_vec(&format!("environment.walls[{i}].point_m"), &w.point_m, nt)?;
                    check_vec(&format!("environment.walls[{i}].normal"), &w.normal, nt)?;
                    if w.normal.iter().map(|x| x * x).sum::<f64>() == 0.0 {
                        return Err(TeleopError::invalid(
                            format!("environment.walls[{i}].normal"),
                            "0",
                            "must be non-zero",
                        ));
                    }
                    check_pos(
                        &format!("environment.walls[{i}].stiffness_n_per_m"),
                        w.stiffness_n_per_m,
                        true,
                    )?;
                    check_pos(
                        &format!("environment.walls[{i}].damping_ns_per_m"),
                        w.damping_ns_per_m,
                        true,
                    )?;
                }
            }
        }
        Ok(())
    }
}
