//! What every chapter of netrobots shares, and nothing chapter-specific:
//!
//! ```text
//! serde_json::Value ──Document::read──► Document {kind, value}      (decided once: document.rs)
//!     ──a chapter crate: its section → validated input (checks: check.rs, model.rs, delay.rs)
//!     ──Experiment::start──► Stepper ──drive (chunks, Ctrl-C, cancel)──► Run   (drive.rs, run.rs)
//! ```
//!
//! - [`Document`]: a scenario as given, its [`Kind`] (network, teleop, setpoint) decided by its
//!   tables, once; every other place asks it.
//! - [`spec`]: the format parts every chapter uses (robot models, gains, delay models, torque
//!   tables) and [`spec::read_doc`], which reads a format struct naming the path of any error.
//! - [`check`], [`model`], [`delay`]: field checks, each error a [`SimError`] naming the user's
//!   field path; [`delay::channel_delay`] is the one rule for a channel's delay.
//! - [`link`]: a channel's `link` table (packet links, issue 19) → the reader's link.
//! - [`law`]: controllers run from outside the engine at sample instants (a Python object).
//! - [`Run`], [`Status`], [`Signal`]: what every run returns; [`Experiment`] and [`drive`]: the
//!   one driver loop (chunking, Ctrl-C, sweep cancellation, divergence) of every chapter.

pub mod check;
pub mod delay;
pub mod document;
pub mod drive;
pub mod error;
pub mod law;
pub mod link;
pub mod model;
pub mod run;
pub mod spec;

pub use document::{Document, Kind, MAX_DEPTH, PathError, assign};
pub use drive::{Control, Experiment, Stepper, drive, step_to};
pub use error::{SimError, show_vec};
pub use law::{Law, LawError, LawInfo, Laws, Sample};
pub use run::{Run, Signal, Status};

/// Most integration steps a run may take (`t_final / dt`).
pub const MAX_STEPS: f64 = 2e7;
/// Most recorded floats (samples × recorded values per sample).
pub const MAX_RECORDED_FLOATS: f64 = 4e7;
/// Most history intervals a delay may need (`T_max / dt`).
pub const MAX_DELAY_STEPS: f64 = 2e6;
