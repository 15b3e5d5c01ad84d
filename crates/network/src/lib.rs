//! Chapters 2–3 of netrobots: robots on a communication graph with delays, under the
//! synchronization controllers (2.14), (2.20), (2.33), (2.36), (3.15), (3.22), with their
//! storage functions and metrics.
//!
//! ```text
//! Document (kind Network) ──Scenario::from_value──► Scenario ──validate──► Plan (an Experiment)
//!     ──start──► NetworkRun (Network: a netrobots_dde::System + Integrator) ──drive──► Run
//! ```
//!
//! - [`Scenario`]: the chapter's section of the format as serde structs (unknown fields and
//!   wrong types are errors with their path).
//! - [`validate()`]: every semantic check, giving a [`Plan`] (or a [`SimError`] naming the
//!   field); [`normalize()`] writes the scenario back with every default filled in.
//! - [`Network`]: the controllers and storage functions as a `netrobots_dde::System`.
//! - [`simulate()`]: runs a scenario to a [`Run`].
//!
//! ```
//! use netrobots_experiment::Status;
//! use netrobots_network::{simulate, Scenario};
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
//! assert_eq!(r.status, Status::Finished);
//! assert_eq!(r.storage_name, "2.21");
//! let v = &r.signal("storage", None).unwrap().data;
//! assert!(r.metrics["storage_max_increase"] < 1e-9 * v[0]);
//! // A wrong value names its field:
//! let mut bad = sc.to_value();
//! bad["edges"]["1->2"]["delay"]["value"] = serde_json::json!(-0.3);
//! let err = netrobots_network::validate_value(&bad).unwrap_err();
//! assert_eq!(err.path(), "edges.1->2.delay.value");
//! # Ok::<(), netrobots_experiment::SimError>(())
//! ```

// Index loops read like the formulas they implement.
#![allow(clippy::needless_range_loop)]

pub mod generate;
pub mod graph;
pub mod leader;
pub mod network;
pub mod normalize;
pub mod scenario;
pub mod simulate;
pub mod trajectory;
pub mod validate;

pub use graph::{Graph, GraphError};
pub use netrobots_experiment::SimError;
pub use network::{ConstantPast, Network, StorageKind};
pub use normalize::{normalize, validate_value};
pub use scenario::Scenario;
pub use simulate::{NetworkRun, simulate};
pub use validate::{Plan, validate};
