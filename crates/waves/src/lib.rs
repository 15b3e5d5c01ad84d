//! Set-point control of a robot over input-output delays with scattering (wave) variables:
//! the physics of Chapter 5 of *Control of Networked Robotic Systems*.
//!
//! A robot (5.1) — or (5.37) with natural damping `B_n` — with its gravity compensated sits on
//! one side of a network, the controller (5.2) (or (5.28)) on the other; the velocity goes one
//! way through `T1(t)`, the torque comes back through `T2(t)`. Four [`Architecture`]s:
//!
//! - [`Architecture::Direct`] (Fig 5.3): `u_c = q̇(t − T1)`, `τ_s = y_c(t − T2)` — unstable;
//! - [`Architecture::Scattering`] (Fig 5.4): waves (5.4), transmission (5.5), Theorem 5.1;
//! - [`Architecture::RateScaled`] (Fig 5.5): (5.25) with `d_i² < 1 − max Ṫ_i` (5.24), Thm 5.2;
//! - [`Architecture::PositionFeedback`] (Fig 5.6): (5.28)–(5.31), Thm 5.3, Corollary 5.1.
//!
//! A [`SetpointScenario`] runs ([`SetpointScenario::run`]) into a [`SetpointResult`]: the
//! recorded `q, q̇, x_c, τ_s, u_c, y_c`, the four waves, the storage functional of the theorem
//! ((5.6)/(5.7), (5.26), Theorem 5.3's) with the channel energy and the dissipation integrals of
//! (5.8), a [`Status`] (`Finished` or `Diverged { t_secs, reason }`) and the [`Bounds`]
//! (`K2 < K1/T_M`, `K2 < (K1 + B_n)/T_M`, (5.24), the offset predicted by (5.22), the round trip
//! `max T2(t) + T1(t − T2(t))`).
//!
//! The scenarios of Section 5.5 are the `ch5.*` presets, TOML files under
//! `python/netrobots/presets/` (their only copy), read with [`doc`]:
//!
//! ```
//! use netrobots_waves::{doc::validate_setpoint_value, Status};
//! let text = include_str!(concat!(
//!     env!("CARGO_MANIFEST_DIR"),
//!     "/../../python/netrobots/presets/ch5.scattering.toml"
//! ));
//! let mut s = validate_setpoint_value(&toml::from_str(text)?)?.scenario().clone();
//! s.t_final_secs = 2.0;
//! s.dt_secs = 2e-3;
//! let r = s.run()?;
//! assert_eq!(r.status, Status::Finished);
//! // Theorem 5.1: the storage only decreases, by ∫ K1 |u_c|² (5.8).
//! let last = r.len() - 1;
//! assert!(r.storage.balance(last).abs() < 1e-6 * r.storage.dissipated_control[last]);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Everything is one delay system for `netrobots-dde` (module `system`): the waves are
//! algebraic channels with zero history that jump at switch-on and at every round trip after;
//! the integrator lands steps on those jumps (see [`SetpointScenario::run`]).
//!
//! Modules: [`doc`] (the `[setpoint]` section of the scenario format, validated into the
//! chapter's `Experiment`), [`scenario`] (inputs), [`bounds`] (the theorems' conditions),
//! `system` (the closed loop), `sampled` (the remote controller at the ticks of
//! `setpoint.controller.sample_period`, built in or an external [`netrobots_experiment::Law`]),
//! `run` (results), [`error`].

// Index loops read like the formulas they implement.
#![allow(clippy::needless_range_loop)]

pub mod bounds;
pub mod doc;
pub mod error;
mod run;
mod sampled;
pub mod scenario;
mod system;

pub use bounds::Bounds;
pub use error::WavesError;
pub use netrobots_experiment::Status;
pub use run::{SetpointResult, StorageTrace, WaveRun};
pub use scenario::{Architecture, ExternalTorque, Reference, SetpointScenario};
