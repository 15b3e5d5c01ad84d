//! The simulation engine of netrobots: scenarios (docs/scenario.md), communication graphs,
//! the synchronization controllers of Chapters 2 and 3, turned into one delay system for
//! `netrobots-dde`, run, and summarised in metrics.
//!
//! ```text
//! serde_json::Value ──Scenario::from_value──► Scenario ──validate──► Plan ──Network::build──►
//!     (System, Layout) ──netrobots_dde::Integrator──► Recording ──► SimResult (+ metrics)
//! ```
//!
//! - [`Scenario`]: the format as serde structs (unknown fields and wrong types are errors
//!   with their path).
//! - [`validate()`]: every semantic check, giving a [`Plan`] (or a [`SimError`] naming the
//!   field); [`normalize()`] writes the scenario back with every default filled in.
//! - [`Network`]: the controllers and storage functions as a `netrobots_dde::System`.
//! - [`simulate()`]: runs a scenario to a [`SimResult`].
//!
//! ```
//! use netrobots_sim::{simulate, RunStatus, Scenario};
//! let arm = serde_json::json!({"kind": "planar", "lengths": [1.0, 1.0],
//!                              "masses": [1.0, 1.0], "inertias": [0.01, 0.01]});
//! let ctrl = serde_json::json!({"kind": "joint", "Lambda": 2.0, "K_t": 3.0, "K_s": 2.0,
//!                               "adapt": false});
//! let sc = Scenario::from_value(&serde_json::json!({
//!     "name": "two arms, (2.20)", "t_final": 1.0, "dt": 1e-3,
//!     "coupling": {"law": "2.20"},
//!     "trajectory": {"space": "joint", "offset": [0.2, 0.3]},
//!     "robots": [{"model": arm, "controller": ctrl},
//!                {"model": arm, "controller": ctrl, "q0": [0.5, -0.2]}],
//!     "edges": {"1->2": {"delay": {"kind": "constant", "value": 0.3}},
//!               "2->1": {"delay": {"kind": "constant", "value": 0.2}}},
//! }))?;
//! let r = simulate(&sc)?;
//! assert_eq!(r.status, RunStatus::Finished);
//! assert_eq!(r.storage_name, "2.21");
//! assert!(r.metrics["storage_max_increase"] < 1e-9 * r.storage[0]);
//! // A wrong value names its field:
//! let mut bad = sc.to_value();
//! bad["edges"]["1->2"]["delay"]["value"] = serde_json::json!(-0.3);
//! let err = netrobots_sim::validate_value(&bad).unwrap_err();
//! assert_eq!(err.path(), "edges.1->2.delay.value");
//! # Ok::<(), netrobots_sim::SimError>(())
//! ```

// Index loops read like the formulas they implement.
#![allow(clippy::needless_range_loop)]

mod check;
pub mod error;
pub mod graph;
pub mod network;
pub mod normalize;
pub mod scenario;
pub mod setpoint;
pub mod simulate;
pub mod teleop;
pub mod trajectory;
pub mod validate;

pub use error::SimError;
pub use graph::{Graph, GraphError};
pub use network::{Network, StorageKind};
pub use normalize::{normalize, validate_value};
pub use scenario::Scenario;
pub use simulate::{RobotResult, RunControl, RunStatus, SimResult, simulate, simulate_plan};
pub use validate::{Plan, validate};
