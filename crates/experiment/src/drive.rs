//! The one driver loop of every chapter: an [`Experiment`] (a validated input) starts a
//! [`Stepper`], and [`drive`] steps it, every `chunk_secs` of simulated time asks the caller
//! whether to go on (Ctrl-C, progress) and checks the cancel flag, and turns the end into a
//! [`Run`] with its [`Status`]. Divergence is the stepper's to detect (its status); a fault of
//! the engine is an error.

use std::sync::atomic::{AtomicBool, Ordering};

use crate::document::Kind;
use crate::error::SimError;
use crate::law::Laws;
use crate::run::{Run, Status};

/// One run in progress.
pub trait Stepper {
    /// Simulated time reached, s.
    fn time_secs(&self) -> f64;
    /// One integration step; `Some(status)` when the run has ended (finished or diverged).
    fn step(&mut self) -> Result<Option<Status>, SimError>;
    /// Steps until the simulated time reaches `t_secs` or the run ends (`Some(status)`): one
    /// chunk of [`drive`]. A stepper whose steps fork onto rayon's threads overrides it to run
    /// the whole chunk on one of them, so that the forks are joined by work stealing instead of
    /// each handing its work to the pool and waiting for it.
    fn steps_until(&mut self, t_secs: f64) -> Result<Option<Status>, SimError> {
        step_to(self, t_secs)
    }
    /// Collects what was recorded into a [`Run`] ending with `status`.
    fn finish(self, status: Status) -> Result<Run, SimError>;
}

/// A validated input of one chapter, ready to run any number of times.
pub trait Experiment {
    /// Its run in progress.
    type Stepper<'a>: Stepper
    where
        Self: 'a;
    /// The chapter.
    fn kind(&self) -> Kind;
    /// Builds the system and its integrator at `t = 0`, with every controller built in (a
    /// document with a `kind = "python"` controller is refused: it needs [`Experiment::start_with`]).
    fn start(&self) -> Result<Self::Stepper<'_>, SimError> {
        self.start_with(Laws::none())
    }
    /// [`Experiment::start`] with the laws of the document's `kind = "python"` controllers
    /// (checked against the document: [`crate::law::check_laws`]).
    fn start_with(&self, laws: Laws) -> Result<Self::Stepper<'_>, SimError>;
    /// Warnings of validation (bypassed assumptions, gain checks).
    fn warnings(&self) -> &[String];
    /// The document with every default filled in.
    fn normalized(&self) -> serde_json::Value;
    /// Runs to the end (or until `control` stops it).
    fn run(&self, control: &mut Control<'_>) -> Result<Run, SimError> {
        drive(self.start()?, control)
    }
    /// Runs to the end with the given laws (or until `control` stops it).
    fn run_with(&self, laws: Laws, control: &mut Control<'_>) -> Result<Run, SimError> {
        drive(self.start_with(laws)?, control)
    }
}

/// How a caller follows and stops a run.
pub struct Control<'a> {
    /// Simulated seconds between checks. Default 0.5.
    pub chunk_secs: f64,
    /// Called with the time after each chunk; `false` stops the run (status cancelled).
    pub on_chunk: Option<&'a mut dyn FnMut(f64) -> bool>,
    /// When set, the run stops at its next chunk (status cancelled).
    pub cancel: Option<&'a AtomicBool>,
}

impl Default for Control<'_> {
    fn default() -> Self {
        Self {
            chunk_secs: 0.5,
            on_chunk: None,
            cancel: None,
        }
    }
}

/// [`Stepper::steps_until`] on the calling thread.
pub fn step_to<S: Stepper + ?Sized>(
    stepper: &mut S,
    t_secs: f64,
) -> Result<Option<Status>, SimError> {
    loop {
        if let Some(status) = stepper.step()? {
            return Ok(Some(status));
        }
        if stepper.time_secs() >= t_secs {
            return Ok(None);
        }
    }
}

/// Steps `stepper` to its end, checking `control` every `chunk_secs` of simulated time.
pub fn drive<S: Stepper>(mut stepper: S, control: &mut Control<'_>) -> Result<Run, SimError> {
    let chunk = if control.chunk_secs > 0.0 {
        control.chunk_secs
    } else {
        0.5
    };
    let mut next = chunk;
    loop {
        if let Some(status) = stepper.steps_until(next)? {
            return stepper.finish(status);
        }
        let t = stepper.time_secs();
        while next <= t {
            next += chunk;
        }
        let cancelled = control.cancel.is_some_and(|c| c.load(Ordering::Relaxed))
            || control.on_chunk.as_mut().is_some_and(|go_on| !go_on(t));
        if cancelled {
            return stepper.finish(Status::Cancelled { t_secs: t });
        }
    }
}
