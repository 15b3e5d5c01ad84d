//! What every run returns, whatever the chapter: recorded times, named signals (name, robot,
//! unit, columns), one [`Status`], metrics, warnings and the chapter's extras.
//!
//! Robots are counted from 0 in every chapter (Chapter 4: the master is robot 0, the slave
//! robot 1). A signal of the whole run (a storage function, Chapter 5's controller and
//! channel) has no robot. The theorem's storage functional is the signal `"storage"`; its terms
//! or the other theorems' functionals are `"storage.<term>"`.

use std::collections::BTreeMap;

use crate::document::Kind;

/// One recorded signal: `cols` values per sample (0 for a scalar), row-major, one row per
/// recorded time.
#[derive(Debug, Clone, PartialEq)]
pub struct Signal {
    /// Its name (`"q"`, `"X"`, `"storage.kinetic"`).
    pub name: String,
    /// The robot it belongs to, or `None` for a signal of the whole run.
    pub robot: Option<usize>,
    /// Its unit, in words (`"rad"`, `"N·m"`, `"mN·m"`, `"m"`, `""` when it has none).
    pub unit: &'static str,
    /// Values per sample; 0 for a scalar signal.
    pub cols: usize,
    /// `samples × max(cols, 1)` values.
    pub data: Vec<f64>,
}

impl Signal {
    /// A signal of robot `robot` (or of the run, `None`).
    pub fn new(
        name: impl Into<String>,
        robot: Option<usize>,
        unit: &'static str,
        cols: usize,
        data: Vec<f64>,
    ) -> Self {
        Self {
            name: name.into(),
            robot,
            unit,
            cols,
            data,
        }
    }

    /// Sample `i` (`max(cols, 1)` values).
    pub fn row(&self, i: usize) -> &[f64] {
        let w = self.cols.max(1);
        &self.data[i * w..(i + 1) * w]
    }
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Status {
    /// Reached `t_final`.
    Finished,
    /// Stopped as unstable (a result, not an error).
    Diverged {
        /// Simulated time, s.
        t_secs: f64,
        /// What happened, in words.
        reason: String,
    },
    /// Stopped by a controller's error at one of its samples (a Python law raised, say); what
    /// was recorded up to it is kept.
    Failed {
        /// The sample's time, s.
        t_secs: f64,
        /// The controller's message.
        reason: String,
    },
    /// Stopped on request (Ctrl-C, a sweep's cancellation); what was recorded is kept.
    Cancelled {
        /// Simulated time reached, s.
        t_secs: f64,
    },
}

impl Status {
    /// Whether the run stopped as unstable.
    pub fn is_diverged(&self) -> bool {
        matches!(self, Self::Diverged { .. })
    }

    /// `"finished"`, `"diverged"`, `"failed"` or `"cancelled"`.
    pub fn word(&self) -> &'static str {
        match self {
            Self::Finished => "finished",
            Self::Diverged { .. } => "diverged",
            Self::Failed { .. } => "failed",
            Self::Cancelled { .. } => "cancelled",
        }
    }
}

/// Everything a run returns.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// The chapter that ran it.
    pub kind: Kind,
    /// Recorded times, s.
    pub t_secs: Vec<f64>,
    /// The recorded signals.
    pub signals: Vec<Signal>,
    /// The name of the theorem's storage functional (`"2.21"`, `"thm_4_2"`, `"5.6-5.7"`, …).
    pub storage_name: &'static str,
    /// How it ended.
    pub status: Status,
    /// The last simulated time reached, s.
    pub stopped_at_secs: f64,
    /// The chapter's metrics (docs/scenario.md).
    pub metrics: BTreeMap<String, f64>,
    /// Validation warnings and run events.
    pub warnings: Vec<String>,
    /// Integration steps taken.
    pub steps: usize,
    /// The chapter's extras (Chapter 4's gain checks, Chapter 5's bounds, …).
    pub info: serde_json::Value,
}

impl Run {
    /// The signal `name` of `robot` (`None`: of the whole run).
    pub fn signal(&self, name: &str, robot: Option<usize>) -> Option<&Signal> {
        self.signals
            .iter()
            .find(|s| s.name == name && s.robot == robot)
    }

    /// Number of recorded samples.
    pub fn len(&self) -> usize {
        self.t_secs.len()
    }

    /// Whether nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.t_secs.is_empty()
    }

    /// The number of robots that have signals.
    pub fn n_robots(&self) -> usize {
        self.signals
            .iter()
            .filter_map(|s| s.robot)
            .max()
            .map_or(0, |r| r + 1)
    }
}
