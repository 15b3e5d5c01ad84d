//! Sweeps over scenario fields: many runs of one base scenario, each with a few fields changed,
//! executed in parallel with rayon and reduced to their metrics.
//!
//! ```text
//! base serde_json::Value ─┬─ run 0: clone, assign (path, value)… ─ validate ─ simulate ─► RunOutcome
//!                         ├─ run 1: …                                                   ► RunOutcome
//!                         └─ …  (rayon, one thread pool per call)
//! ```
//!
//! Each run depends only on the base, its own assignments and its own run index (which gives
//! its seed by [`run_seed`]), so the outcomes are identical whatever the thread count or the way
//! the runs are split into calls. A run keeps only its metrics, status and wall time (and, when
//! asked, a decimated trace); its full history is dropped as soon as the metrics are computed,
//! so the memory of a sweep is bounded by one run per thread. A run that is invalid, diverges,
//! or panics gets a status saying so; it never stops the other runs.
//!
//! ```
//! use netrobots_sweep::{sweep, RunSpec, SweepControl, SweepOptions};
//! let arm = serde_json::json!({"kind": "planar", "lengths": [1.0, 1.0],
//!                              "masses": [1.0, 1.0], "inertias": [0.01, 0.01]});
//! let ctrl = serde_json::json!({"kind": "joint", "Lambda": 2.0, "K_t": 3.0, "adapt": false});
//! let base = serde_json::json!({
//!     "name": "two arms", "t_final": 0.5, "dt": 1e-3, "coupling": {"law": "2.20"},
//!     "trajectory": {"space": "joint", "offset": [0.2, 0.3]},
//!     "robots": [{"model": arm, "controller": ctrl}, {"model": arm, "controller": ctrl}],
//!     "edges": {"1->2": {"delay": {"kind": "constant", "value": 0.1}},
//!               "2->1": {"delay": {"kind": "constant", "value": 0.1}}},
//! });
//! let runs: Vec<RunSpec> = [0.05, 0.2, -1.0, 7.0].iter().enumerate().map(|(i, &d)| RunSpec {
//!     index: i as u64,
//!     assignments: vec![("edges.1->2.delay.value".into(), serde_json::json!(d))],
//! }).collect();
//! let mut bad = runs[3].clone();
//! bad.assignments[0].0 = "edges.1->3.delay.value".into();
//! let runs = [&runs[..3], &[bad]].concat();
//! let out = sweep(&base, &runs, &SweepOptions::default(), &SweepControl::default(), Some(2)).unwrap();
//! assert_eq!(out[0].status, "finished");
//! assert!(out[0].metrics.contains_key("tracking_error_final"));
//! assert_eq!(out[2].status, "invalid");
//! assert!(out[2].reason.as_deref().unwrap().starts_with("edges.1->2.delay.value"));
//! assert_eq!(out[3].reason.as_deref(), Some("path edges.1->3.delay.value does not exist (no field 1->3 in edges)"));
//! ```

use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

use netrobots_experiment::assign;
use netrobots_sim::{Control, Laws, Run, SimError, Status, validate_value};
use rayon::prelude::*;
use serde_json::Value;

/// One run of a sweep: its global index (which fixes its seed) and the fields it changes.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Index of the run in the whole sweep (not in the current call), from 0.
    pub index: u64,
    /// `(path, value)` pairs applied in order to a copy of the base scenario (by
    /// `netrobots_experiment::assign`, with the base as the defaults: a sweep passes the
    /// normalized document); paths as in docs/scenario.md (`robots.0.controller.K_s`,
    /// `edges.1->2.delay.mean`).
    pub assignments: Vec<(String, Value)>,
}

/// Options shared by every run of a sweep.
///
/// ```
/// let opts = netrobots_sweep::SweepOptions { seed: 7, ..Default::default() };
/// assert_eq!(opts.trace_every, None);
/// ```
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SweepOptions {
    /// Seed of the sweep; run `i` gets `run_seed(seed, i)`. Default 0.
    pub seed: u64,
    /// Keep a trace of every k-th recorded sample (time, storage, each robot's `q`); `None`
    /// (default) keeps no trace at all.
    pub trace_every: Option<usize>,
}

/// Shared state of a running sweep: a counter of finished runs (for progress reports from
/// another thread) and a cancel flag (runs not yet started are skipped, running ones stop at
/// their next 0.5 s chunk with status `"cancelled"`).
#[derive(Debug, Default)]
pub struct SweepControl {
    /// Runs finished so far (any status).
    pub done: AtomicUsize,
    /// Set to stop the sweep early.
    pub cancel: AtomicBool,
}

/// A decimated trace of one run (every `trace_every`-th recorded sample).
#[derive(Debug, Clone, PartialEq)]
pub struct Trace {
    /// Times, s.
    pub t_secs: Vec<f64>,
    /// The storage function.
    pub storage: Vec<f64>,
    /// Per robot, `q` row-major (samples × n), rad.
    pub q: Vec<Vec<f64>>,
    /// Per robot, its number of joints n.
    pub dof: Vec<usize>,
}

/// What a sweep keeps of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutcome {
    /// The run's index in the sweep.
    pub index: u64,
    /// The run's seed, `run_seed(sweep seed, index)`.
    pub seed: u64,
    /// One of [`STATUSES`]: `"finished"`, `"diverged"`, `"invalid"`, `"cancelled"`, `"error"`.
    pub status: &'static str,
    /// For `"diverged"`: the time, s.
    pub diverged_at: Option<f64>,
    /// Why, in words, for every status but `"finished"`.
    pub reason: Option<String>,
    /// The metrics of docs/scenario.md (empty unless the run was simulated).
    pub metrics: BTreeMap<String, f64>,
    /// Validation and run warnings.
    pub warnings: Vec<String>,
    /// Integration steps taken.
    pub steps: usize,
    /// Wall-clock time of the run (assignment, validation, simulation), s.
    pub wall_secs: f64,
    /// The decimated trace, if asked for.
    pub trace: Option<Trace>,
}

/// Every status a run of a sweep can end with.
pub const STATUSES: [&str; 5] = ["finished", "diverged", "invalid", "cancelled", "error"];

/// Errors of a whole sweep call (a single run never fails the call).
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// More threads asked for than [`max_threads`] allows.
    #[error("threads: {threads}: at most {limit} (4 per core of this machine)")]
    TooManyThreads {
        /// Threads asked for.
        threads: usize,
        /// The limit.
        limit: usize,
    },
    /// The rayon thread pool could not be built.
    #[error("cannot start {threads} threads: {source}")]
    ThreadPool {
        /// Threads asked for.
        threads: usize,
        /// Why.
        source: rayon::ThreadPoolBuildError,
    },
}

/// SplitMix64's finaliser (Steele, Lea & Flood, "Fast splittable pseudorandom number
/// generators", OOPSLA 2014).
fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of run `index` of a sweep seeded with `sweep_seed`: two rounds of SplitMix64, so
/// neighbouring runs and neighbouring sweep seeds get unrelated seeds.
///
/// ```
/// use netrobots_sweep::run_seed;
/// assert_eq!(run_seed(0, 3), run_seed(0, 3));
/// assert_ne!(run_seed(0, 3), run_seed(0, 4));
/// assert_ne!(run_seed(1, 3), run_seed(0, 3));
/// ```
pub fn run_seed(sweep_seed: u64, index: u64) -> u64 {
    splitmix64(splitmix64(sweep_seed) ^ index)
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_owned()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "panic".to_owned()
    }
}

fn empty_outcome(run: &RunSpec, seed: u64, status: &'static str, reason: String) -> RunOutcome {
    RunOutcome {
        index: run.index,
        seed,
        status,
        diverged_at: None,
        reason: Some(reason),
        metrics: BTreeMap::new(),
        warnings: Vec::new(),
        steps: 0,
        wall_secs: 0.0,
        trace: None,
    }
}

/// Makes the laws of one run (its `kind = "python"` controllers, [`netrobots_sim::Law`]),
/// each run its own: a law has state. `Err` (why, in words) makes the run's status `"error"`.
pub type MakeLaws<'a> = &'a (dyn Fn(&RunSpec) -> Result<Laws, String> + Sync);

fn run_inner(
    base: &Value,
    run: &RunSpec,
    seed: u64,
    opts: &SweepOptions,
    cancel: &AtomicBool,
    make_laws: Option<MakeLaws<'_>>,
) -> RunOutcome {
    let mut value = base.clone();
    for (path, new) in &run.assignments {
        if let Err(e) = assign(&mut value, base, path, new.clone()) {
            return empty_outcome(run, seed, "invalid", e.to_string());
        }
    }
    // The v1 format has no seed field; a format that gains one gets the run's seed.
    if let Value::Object(map) = &mut value {
        if map.contains_key("seed") {
            map.insert("seed".into(), Value::from(seed));
        }
    }
    let plan = match validate_value(value) {
        Ok(p) => p,
        Err(e) => return sim_failure(run, seed, e),
    };
    let laws = match make_laws.map(|make| make(run)) {
        None => Laws::none(),
        Some(Ok(laws)) => laws,
        Some(Err(why)) => return empty_outcome(run, seed, "error", why),
    };
    let mut control = Control {
        cancel: Some(cancel),
        ..Control::default()
    };
    match plan.run_with(laws, &mut control) {
        Ok(r) => outcome_of(run, seed, r, opts.trace_every),
        Err(e) => sim_failure(run, seed, e),
    }
    // The full history is dropped here.
}

/// What a sweep keeps of a finished engine call, whatever the chapter.
fn outcome_of(run: &RunSpec, seed: u64, r: Run, trace_every: Option<usize>) -> RunOutcome {
    let trace = trace_every.map(|k| trace_of(&r, k.max(1)));
    let (status, diverged_at, reason) = match r.status {
        Status::Finished => ("finished", None, None),
        Status::Diverged { t_secs, reason } => ("diverged", Some(t_secs), Some(reason)),
        Status::Failed { t_secs, reason } => (
            "error",
            None,
            Some(format!("controller failed at t = {t_secs} s: {reason}")),
        ),
        Status::Cancelled { t_secs } => (
            "cancelled",
            None,
            Some(format!("cancelled at t = {t_secs} s")),
        ),
    };
    RunOutcome {
        index: run.index,
        seed,
        status,
        diverged_at,
        reason,
        metrics: r.metrics,
        warnings: r.warnings,
        steps: r.steps,
        wall_secs: 0.0,
        trace,
    }
}

/// Every `k`-th recorded sample of the time, the storage functional and each robot's `q`.
fn trace_of(r: &Run, k: usize) -> Trace {
    let keep: Vec<usize> = (0..r.len()).step_by(k).collect();
    let storage = r.signal("storage", None);
    let robots: Vec<_> = (0..r.n_robots())
        .filter_map(|i| r.signal("q", Some(i)))
        .collect();
    Trace {
        t_secs: keep.iter().map(|&s| r.t_secs[s]).collect(),
        storage: keep
            .iter()
            .map(|&s| storage.map_or(f64::NAN, |v| v.row(s)[0]))
            .collect(),
        q: robots
            .iter()
            .map(|q| {
                keep.iter()
                    .flat_map(|&s| q.row(s).iter().copied())
                    .collect()
            })
            .collect(),
        dof: robots.iter().map(|q| q.cols).collect(),
    }
}

fn sim_failure(run: &RunSpec, seed: u64, e: SimError) -> RunOutcome {
    if e.is_invalid_input() {
        empty_outcome(run, seed, "invalid", e.to_string())
    } else {
        empty_outcome(run, seed, "error", e.to_string())
    }
}

/// Runs one run of a sweep; never panics (a panic in the engine becomes status `"error: …"`).
pub fn run_one(
    base: &Value,
    run: &RunSpec,
    opts: &SweepOptions,
    control: &SweepControl,
) -> RunOutcome {
    run_one_with(base, run, opts, control, None)
}

/// [`run_one`] with the run's laws made by `make_laws`.
pub fn run_one_with(
    base: &Value,
    run: &RunSpec,
    opts: &SweepOptions,
    control: &SweepControl,
    make_laws: Option<MakeLaws<'_>>,
) -> RunOutcome {
    let seed = run_seed(opts.seed, run.index);
    let start = Instant::now();
    let mut out = if control.cancel.load(Ordering::Relaxed) {
        empty_outcome(run, seed, "cancelled", "cancelled before it started".into())
    } else {
        catch_unwind(AssertUnwindSafe(|| {
            run_inner(base, run, seed, opts, &control.cancel, make_laws)
        }))
        .unwrap_or_else(|p| {
            empty_outcome(run, seed, "error", format!("panic: {}", panic_message(&*p)))
        })
    };
    out.wall_secs = start.elapsed().as_secs_f64();
    control.done.fetch_add(1, Ordering::Relaxed);
    out
}

/// The most threads a sweep may use: 4 per core of this machine.
pub fn max_threads() -> usize {
    4 * std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Runs `runs` over `base`, in the order given, on `threads` threads (`None`: rayon's default,
/// one per core; `Some(1)`: sequentially on the calling thread, no pool). One thread pool is
/// built per call. Outcomes come back in the order of `runs`.
pub fn sweep(
    base: &Value,
    runs: &[RunSpec],
    opts: &SweepOptions,
    control: &SweepControl,
    threads: Option<usize>,
) -> Result<Vec<RunOutcome>, SweepError> {
    sweep_with(base, runs, opts, control, threads, None)
}

/// [`sweep`] with each run's laws made by `make_laws` (called once per run, on the thread
/// that runs it).
pub fn sweep_with(
    base: &Value,
    runs: &[RunSpec],
    opts: &SweepOptions,
    control: &SweepControl,
    threads: Option<usize>,
    make_laws: Option<MakeLaws<'_>>,
) -> Result<Vec<RunOutcome>, SweepError> {
    if let Some(t) = threads {
        let limit = max_threads();
        if t > limit {
            return Err(SweepError::TooManyThreads { threads: t, limit });
        }
    }
    if threads == Some(1) || runs.len() <= 1 {
        return Ok(runs
            .iter()
            .map(|r| run_one_with(base, r, opts, control, make_laws))
            .collect());
    }
    let n = threads.unwrap_or(0);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .thread_name(|i| format!("netrobots-sweep-{i}"))
        .build()
        .map_err(|source| SweepError::ThreadPool { threads: n, source })?;
    Ok(pool.install(|| {
        runs.par_iter()
            .with_max_len(1)
            .map(|r| run_one_with(base, r, opts, control, make_laws))
            .collect()
    }))
}
