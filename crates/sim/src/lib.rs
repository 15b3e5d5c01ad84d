//! Any netrobots document to its [`Run`]: the one road every chapter takes.
//!
//! ```text
//! serde_json::Value ──Document::read (kind decided once)──► Document
//!     ──validate──► Validated ─┬─ Network(netrobots_network::Plan)      Chapters 2–3
//!                              ├─ Teleop(netrobots_teleop::doc::TeleopPlan)  Chapter 4
//!                              └─ Setpoint(netrobots_waves::doc::SetpointPlan) Chapter 5
//!     ──Validated::run (the driver of netrobots-experiment: chunks, Ctrl-C, cancel)──► Run
//! ```
//!
//! Each chapter crate owns its section of the format, its checks (every error naming the
//! user's field path), its engine and its metrics; this crate only dispatches on the kind.
//!
//! ```
//! use netrobots_sim::{Document, Kind, validate};
//! let doc = Document::read(serde_json::json!({
//!     "name": "scattering", "t_final": 1.0, "dt": 2e-3, "record_every": 10,
//!     "robots": [{"model": {"kind": "omni"}}],
//!     "setpoint": {"architecture": "scattering", "K1": 40.0, "K2": 400.0, "b": 40.0,
//!                  "q_d": [0.4, 0.5, 0.3],
//!                  "delay_forward": {"kind": "constant", "value": 0.3},
//!                  "delay_backward": {"kind": "constant", "value": 0.2}},
//! }))?;
//! let plan = validate(&doc)?;
//! assert_eq!(plan.kind(), Kind::Setpoint);
//! let run = plan.run(&mut Default::default())?;
//! assert_eq!(run.signal("q", Some(0)).unwrap().cols, 3);
//! assert_eq!(run.steps, 500);
//! # Ok::<(), netrobots_sim::SimError>(())
//! ```

pub use netrobots_experiment::{
    Control, Document, Experiment, Kind, Law, LawError, LawInfo, Laws, MAX_DEPTH, PathError, Run,
    Sample, Signal, SimError, Status, assign,
};

use netrobots_network::Plan;
use netrobots_teleop::doc::{TeleopDoc, TeleopPlan, validate_teleop};
use netrobots_waves::doc::{SetpointDoc, SetpointPlan, validate_setpoint};

/// A document validated by its chapter: ready to run any number of times.
#[derive(Debug, Clone)]
pub enum Validated {
    /// Chapters 2–3.
    Network(Box<Plan>),
    /// Chapter 4.
    Teleop(Box<TeleopPlan>),
    /// Chapter 5.
    Setpoint(Box<SetpointPlan>),
}

/// Reads the document's section of its chapter and checks every field.
pub fn validate(doc: &Document) -> Result<Validated, SimError> {
    let v = doc.value();
    Ok(match doc.kind() {
        Kind::Network => Validated::Network(Box::new(netrobots_network::validate_value(v)?)),
        Kind::Teleop => Validated::Teleop(Box::new(validate_teleop(&TeleopDoc::from_value(v)?)?)),
        Kind::Setpoint => {
            Validated::Setpoint(Box::new(validate_setpoint(&SetpointDoc::from_value(v)?)?))
        }
    })
}

/// Reads a JSON-like value as a document and validates it.
pub fn validate_value(value: serde_json::Value) -> Result<Validated, SimError> {
    validate(&Document::read(value)?)
}

impl Validated {
    /// The chapter.
    pub fn kind(&self) -> Kind {
        match self {
            Self::Network(p) => p.kind(),
            Self::Teleop(p) => p.kind(),
            Self::Setpoint(p) => p.kind(),
        }
    }

    /// Warnings of validation.
    pub fn warnings(&self) -> &[String] {
        match self {
            Self::Network(p) => p.warnings(),
            Self::Teleop(p) => p.warnings(),
            Self::Setpoint(p) => p.warnings(),
        }
    }

    /// The document with every default filled in.
    pub fn normalized(&self) -> serde_json::Value {
        match self {
            Self::Network(p) => p.normalized(),
            Self::Teleop(p) => p.normalized(),
            Self::Setpoint(p) => p.normalized(),
        }
    }

    /// The normalized document with a generated network (`[network]`, docs/scenario.md)
    /// written out as the robots and edges it stands for; otherwise the normalized document.
    pub fn expanded(&self) -> serde_json::Value {
        match self {
            Self::Network(p) => netrobots_network::normalize::expanded(p).to_value(),
            _ => self.normalized(),
        }
    }

    /// Runs it to the end, or until `control` stops it (status cancelled).
    pub fn run(&self, control: &mut Control<'_>) -> Result<Run, SimError> {
        self.run_with(Laws::none(), control)
    }

    /// [`Validated::run`] with the laws of its `kind = "python"` controllers, by robot index
    /// (checked against the document: a missing or an unasked-for law names its path).
    pub fn run_with(&self, laws: Laws, control: &mut Control<'_>) -> Result<Run, SimError> {
        match self {
            Self::Network(p) => p.run_with(laws, control),
            Self::Teleop(p) => p.run_with(laws, control),
            Self::Setpoint(p) => p.run_with(laws, control),
        }
    }
}
