//! Controllers written outside the engine (a Python object, say), evaluated at sample instants:
//! the [`Law`] trait, what a law is told before a run ([`LawInfo`]) and given at each sample
//! ([`Sample`]), and the laws of one run ([`Laws`], keyed by robot index).
//!
//! A robot (Chapters 2–3), the master or slave (Chapter 4, robots 0 and 1) or the remote
//! controller of Chapter 5 (key 0, the robot it controls) whose controller table says
//! `kind = "python"` is run by the law given for its index: at every tick `t_k = k T_s` of its
//! `sample_period` the engine calls [`Law::sample`] with the local state and the received
//! signals as delivered then, and holds what the law returns until the next tick. Everything
//! else (the robots' dynamics, the channels and their delays, recording) stays in the engine.
//!
//! A law's error stops the run: the status is [`crate::Status::Failed`] at the tick, with the
//! law's message, and what was recorded up to it is kept.

use std::collections::BTreeMap;

/// What a law is told once, before the run.
#[derive(Debug, Clone, PartialEq)]
pub struct LawInfo {
    /// `"robot"` (Chapters 2–3), `"master"`, `"slave"` (Chapter 4) or `"controller"` (the
    /// remote controller of Chapter 5).
    pub role: &'static str,
    /// The key the law was given under (the robot's index).
    pub index: usize,
    /// The robot's joint count.
    pub dof: usize,
    /// The integration step, s.
    pub dt_secs: f64,
    /// The law's sample period `T_s`, s.
    pub sample_period_secs: f64,
    /// What the law returns: its name (`"tau"`, a joint torque; `"z2"`, Chapter 5's wave sent
    /// back) and length.
    pub output: (&'static str, usize),
    /// The signals it receives at each sample, in the order of [`Sample::received`]: name
    /// (Chapters 2–3: the edge `"j->i"`) and length.
    pub received: Vec<(String, usize)>,
    /// The chapter's extras: the robot's model (its kind and parameters, the regressor's
    /// parameter vector Θ), the controller table as normalized, the scenario's name.
    pub extra: serde_json::Value,
}

/// What a law is given at one sample. Slices are views of the engine's buffers, valid for the
/// call.
#[derive(Debug, Clone, Copy)]
pub struct Sample<'a> {
    /// The tick's time, s.
    pub t_secs: f64,
    /// The robot's joint positions (Chapter 5's controller: empty, it has no local robot).
    pub q: &'a [f64],
    /// The robot's joint velocities (Chapter 5's controller: empty).
    pub qd: &'a [f64],
    /// The received signals, flat, in the order of [`LawInfo::received`].
    pub received: &'a [f64],
}

impl Sample<'_> {
    /// The received signal `i` of `info` (its slice of [`Sample::received`]).
    pub fn received_at(&self, info: &LawInfo, i: usize) -> &[f64] {
        let start: usize = info.received[..i].iter().map(|(_, n)| n).sum();
        &self.received[start..start + info.received[i].1]
    }
}

/// Why a law failed, in words (the binding keeps the Python exception itself).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LawError(pub String);

impl std::fmt::Display for LawError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// A controller evaluated at sample instants.
pub trait Law: Send {
    /// Called once before the run (before the sample at `t = 0`).
    fn reset(&mut self, info: &LawInfo) -> Result<(), LawError>;
    /// At a tick: writes the output (`info.output.1` values: the torque, or Chapter 5's wave)
    /// into `out`, which the engine then holds until the next tick. A non-finite value is an
    /// error of the law (the engine names the entry).
    fn sample(&mut self, s: &Sample<'_>, out: &mut [f64]) -> Result<(), LawError>;
}

/// The laws of one run, by robot index.
#[derive(Default)]
pub struct Laws(pub BTreeMap<usize, Box<dyn Law>>);

impl std::fmt::Debug for Laws {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_set().entries(self.0.keys()).finish()
    }
}

impl Laws {
    /// No laws (every controller built in).
    pub fn none() -> Self {
        Self::default()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// Takes the law for robot `index` out of the set.
    pub fn take(&mut self, index: usize) -> Option<Box<dyn Law>> {
        self.0.remove(&index)
    }

    /// The indices given.
    pub fn indices(&self) -> Vec<usize> {
        self.0.keys().copied().collect()
    }
}

/// Checks that the laws given are exactly those the document asks for: `python[i]` is the
/// controller path of a `kind = "python"` controller of robot `i` (None when built in).
/// Errors name the controller's path (a missing law) or `controllers[i]` (a law for a built-in
/// controller or an unknown robot).
pub fn check_laws(laws: &Laws, python: &[Option<String>]) -> Result<(), crate::SimError> {
    for (i, path) in python.iter().enumerate() {
        if let Some(path) = path
            && !laws.0.contains_key(&i)
        {
            return Err(crate::SimError::invalid(
                path.clone(),
                "\"python\"",
                format!(
                    "a Python controller needs its object at run time: \
                     netrobots.simulate(scenario, controllers={{{i}: MyLaw()}})"
                ),
            ));
        }
    }
    for &i in laws.0.keys() {
        match python.get(i) {
            Some(Some(_)) => {}
            Some(None) => {
                return Err(crate::SimError::invalid(
                    format!("controllers[{i}]"),
                    "a controller object",
                    format!(
                        "robot {i}'s controller is built in: set its controller's kind = \"python\" to run it by a Python object"
                    ),
                ));
            }
            None => {
                return Err(crate::SimError::invalid(
                    format!("controllers[{i}]"),
                    "a controller object",
                    format!("there is no robot {i} (the scenario has {})", python.len()),
                ));
            }
        }
    }
    Ok(())
}
