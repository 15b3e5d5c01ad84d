//! Semi-autonomous bilateral teleoperation with communication delays — the physics of Chapter 4
//! of "Control of Networked Robotic Systems", as plain Rust (no Python).
//!
//! A master arm moved by a human and a redundant slave exchange `X_i`, `Ẋ_i` over channels
//! with their own delays (any `netrobots_dde::Delay`). Each arm runs the task-space controller
//! (4.5) with (4.7) (ERRATA 12 for `d/dt J⁺`), the coordinating control (4.10) and, optionally,
//! the adaptation (4.11) (`Θ̂' = −Γ Yᵀ s`, ERRATA 6). The slave uses its redundancy for
//! sub-tasks through ψ_s (4.38): singularity avoidance (4.39), joint limits (4.40), joint
//! targets, collision avoidance (4.41)–(4.43), and weighted sums.
//!
//! - [`scenario`]: the input ([`TeleopScenario`], [`ArmConfig`], [`HumanModel`],
//!   [`Environment`]).
//! - [`subtask`]: ψ_s and its objectives.
//! - [`gains`]: the conditions of Theorems 4.2, 4.3 and (4.29).
//! - [`mod@run`]: [`TeleopSim`] / [`run()`] and the [`TeleopResult`] (signals, storage
//!   functionals of Theorems 4.1–4.3, status).
//! - [`sampled`]: an arm's law sampled at its own clock, or supplied at run time
//!   (`robots.<i>.controller`).
//! - [`doc`]: the chapter's section of the scenario format (`[teleop]`), its validation into a
//!   [`doc::TeleopPlan`] (the chapter's `Experiment`) and its `Run`.
//!
//! The Section 4.5 scenarios are the `ch4.*` presets, TOML files under
//! `python/netrobots/presets/` (their only copy); the tests read them with [`doc`]:
//!
//! ```
//! use netrobots_teleop::doc::validate_teleop_value;
//! use netrobots_teleop::{run, Status};
//! let text = include_str!(concat!(
//!     env!("CARGO_MANIFEST_DIR"),
//!     "/../../python/netrobots/presets/ch4.teleop_damping.toml"
//! ));
//! let mut value: serde_json::Value = toml::from_str(text)?;
//! value["t_final"] = 1.0.into();
//! value["dt"] = 5e-3.into();
//! let plan = validate_teleop_value(&value)?;
//! let res = run(plan.scenario().clone())?;
//! assert_eq!(res.status, Status::Finished);
//! assert!(res.gains.theorem_4_2.as_ref().unwrap().satisfied);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

// Index loops read like the formulas they implement.
#![allow(clippy::needless_range_loop)]

pub mod doc;
pub mod error;
pub mod gains;
pub mod run;
pub mod sampled;
pub mod scenario;
pub mod subtask;
mod system;

pub use error::TeleopError;
pub use gains::{GainReport, Inequality429Check, Theorem42Check, Theorem43Check, check_gains};
pub use netrobots_experiment::Status;
pub use run::{Series, StorageSeries, TeleopResult, TeleopSim, run};
pub use sampled::{ArmController, ControllerMode};
pub use scenario::{
    ArmConfig, ArmModel, Environment, ForceTrace, HumanModel, SetPoint, TeleopScenario, Wall,
};
pub use subtask::{
    JointLimit, JointTarget, Obstacle, ProtectedPoint, SubTask, SubTaskSet, WeightedSubTask,
    avoidance_coefficient, avoidance_coefficient_slope, avoidance_value, clearance,
};
