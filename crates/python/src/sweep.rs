//! `sweep_chunk`: one call of the sweep engine (`netrobots-sweep`) over a chunk of runs. The
//! base scenario and the assignments are converted to `serde_json::Value` with the GIL held;
//! the runs then execute on a rayon pool of their own with the GIL released, while the calling
//! thread polls for Ctrl-C (→ `KeyboardInterrupt`, the remaining runs cancelled) and reports
//! progress. In a process forked after a sweep used threads, the runs go sequentially (a forked
//! child inherits no threads; cf. tokenizers' `bindings/python/src/lib.rs`).

use std::sync::Once;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use netrobots_sim::Laws;
use netrobots_sweep::{MakeLaws, RunOutcome, RunSpec, SweepControl, SweepOptions};
use numpy::IntoPyArray;
use numpy::ndarray::Array2;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::errors::{invalid_at, invalid_input};
use crate::law::{FailureCell, describe, laws_of, read_controllers};
use crate::run::{json_of, scan};

static USED_THREADS: AtomicBool = AtomicBool::new(false);
static IN_FORKED_CHILD: AtomicBool = AtomicBool::new(false);
static REGISTER_ATFORK: Once = Once::new();

extern "C" fn child_after_fork() {
    if USED_THREADS.load(Ordering::SeqCst) {
        IN_FORKED_CHILD.store(true, Ordering::SeqCst);
    }
}

fn threads_for_call(threads: Option<usize>) -> Option<usize> {
    if IN_FORKED_CHILD.load(Ordering::SeqCst) {
        return Some(1);
    }
    if threads != Some(1) {
        REGISTER_ATFORK.call_once(|| unsafe {
            // SAFETY: registers a handler that only stores to an atomic.
            libc::pthread_atfork(None, None, Some(child_after_fork));
        });
        USED_THREADS.store(true, Ordering::SeqCst);
    }
    threads
}

fn outcome_dict<'py>(py: Python<'py>, o: RunOutcome) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("index", o.index)?;
    d.set_item("seed", o.seed)?;
    d.set_item("status", o.status)?;
    d.set_item("diverged_at", o.diverged_at)?;
    d.set_item("reason", o.reason)?;
    let m = PyDict::new(py);
    for (k, v) in &o.metrics {
        m.set_item(k, *v)?;
    }
    d.set_item("metrics", m)?;
    d.set_item("warnings", PyList::new(py, &o.warnings)?)?;
    d.set_item("steps", o.steps)?;
    d.set_item("wall_time", o.wall_secs)?;
    match o.trace {
        None => d.set_item("trace", py.None())?,
        Some(tr) => {
            let t = PyDict::new(py);
            t.set_item("t", tr.t_secs.into_pyarray(py))?;
            t.set_item("storage", tr.storage.into_pyarray(py))?;
            let q = PyList::empty(py);
            for (qi, n) in tr.q.into_iter().zip(tr.dof) {
                let rows = qi.len().checked_div(n).unwrap_or(0);
                let a = Array2::from_shape_vec((rows, n), qi)
                    .map_err(|e| invalid_input(py, format!("internal shape error: {e}")))?;
                q.append(a.into_pyarray(py))?;
            }
            t.set_item("q", q)?;
            d.set_item("trace", t)?;
        }
    }
    Ok(d)
}

/// Runs a chunk of a sweep; see `_native.pyi`.
#[pyfunction]
#[pyo3(signature = (base, runs, threads=None, *, seed=0, indices=None, trace_every=None, progress=None, controllers=None))]
#[allow(clippy::too_many_arguments)]
pub fn sweep_chunk<'py>(
    py: Python<'py>,
    base: &Bound<'py, PyDict>,
    runs: &Bound<'py, PyList>,
    threads: Option<usize>,
    seed: u64,
    indices: Option<Vec<u64>>,
    trace_every: Option<usize>,
    progress: Option<Bound<'py, PyAny>>,
    controllers: Option<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyList>> {
    let controllers = match &controllers {
        Some(c) if !c.is_none() => read_controllers(py, c)?,
        _ => Vec::new(),
    };
    if threads == Some(0) {
        return Err(invalid_at(
            py,
            "threads",
            0,
            "must be at least 1 (or None for one per core)",
        ));
    }
    if let Some(t) = threads.filter(|&t| t > netrobots_sweep::max_threads()) {
        return Err(invalid_at(
            py,
            "threads",
            t,
            &format!(
                "at most {} (4 per core of this machine)",
                netrobots_sweep::max_threads()
            ),
        ));
    }
    if trace_every == Some(0) {
        return Err(invalid_input(
            py,
            "trace_every: 0: must be ≥ 1 (or None for no trace)",
        ));
    }
    if let Some(ix) = &indices {
        if ix.len() != runs.len() {
            return Err(invalid_input(
                py,
                format!("indices: {} entries for {} runs", ix.len(), runs.len()),
            ));
        }
    }
    let base_value = json_of(base.as_any(), "")?;
    let opts = SweepOptions { seed, trace_every };
    // Runs whose values JSON cannot carry are answered here; the others go to the engine.
    let mut specs = Vec::with_capacity(runs.len());
    let mut early: Vec<(usize, RunOutcome)> = Vec::new();
    for (k, run) in runs.iter().enumerate() {
        let index = indices.as_ref().map_or(k as u64, |ix| ix[k]);
        let mut assignments = Vec::new();
        let mut bad: Option<String> = None;
        for item in run.try_iter()? {
            let item = item?;
            let (path, value): (String, Bound<'py, PyAny>) = item.extract().map_err(|_| {
                invalid_input(
                    py,
                    format!("runs.{k}: each assignment must be a (path, value) pair"),
                )
            })?;
            if bad.is_none() {
                if let Some((p, v, why)) = scan(&value, &path) {
                    bad = Some(format!("{p}: {v}: {why}"));
                    continue;
                }
            }
            if bad.is_none() {
                assignments.push((path.clone(), json_of(&value, &path)?));
            }
        }
        let spec = RunSpec { index, assignments };
        match bad {
            Some(reason) => {
                let mut o = netrobots_sweep::run_one(
                    &serde_json::Value::Null,
                    &RunSpec {
                        index,
                        assignments: Vec::new(),
                    },
                    &opts,
                    &SweepControl::default(),
                );
                o.status = "invalid";
                o.reason = Some(reason);
                o.wall_secs = 0.0;
                early.push((k, o));
            }
            None => specs.push((k, spec)),
        }
    }
    let threads = threads_for_call(threads);
    let control = SweepControl::default();
    let only: Vec<RunSpec> = specs.iter().map(|(_, s)| s.clone()).collect();
    let progress: Option<Py<PyAny>> = progress.map(Bound::unbind);
    let mut reported = 0usize;
    let mut interrupt: Option<PyErr> = None;
    // Each run gets its own copy.deepcopy of every controller (a law has state), made on the
    // thread that runs it with the GIL taken for the copy; its samples take the GIL likewise.
    let make = |run: &RunSpec| -> Result<Laws, String> {
        Python::attach(|py| {
            laws_of(py, &controllers, &FailureCell::default(), true).map_err(|e| {
                format!(
                    "run {}: copying the controllers (copy.deepcopy) raised {}",
                    run.index,
                    describe(py, &e)
                )
            })
        })
    };
    let make_laws: Option<MakeLaws<'_>> = if controllers.is_empty() {
        None
    } else {
        Some(&make)
    };
    let result = py.detach(|| {
        std::thread::scope(|scope| {
            // The worker drops `done_tx` when it returns: the wait below ends then, not at its
            // next 20 ms tick (a chunk's runs last a few ms each).
            let (done_tx, done_rx) = std::sync::mpsc::channel::<()>();
            let (base_value, only, opts, control) = (&base_value, &only, &opts, &control);
            let worker = scope.spawn(move || {
                let _done_tx = done_tx;
                netrobots_sweep::sweep_with(base_value, only, opts, control, threads, make_laws)
            });
            loop {
                let finished = worker.is_finished();
                let done = control.done.load(Ordering::Relaxed);
                if interrupt.is_none() && (done > reported || !finished) {
                    Python::attach(|py| {
                        if let Err(e) = py.check_signals() {
                            control.cancel.store(true, Ordering::Relaxed);
                            interrupt = Some(e);
                            return;
                        }
                        if let (Some(cb), true) = (&progress, done > reported) {
                            if let Err(e) = cb.bind(py).call1((done - reported,)) {
                                control.cancel.store(true, Ordering::Relaxed);
                                interrupt = Some(e);
                            }
                        }
                    });
                    reported = done;
                }
                if finished {
                    break;
                }
                let _ = done_rx.recv_timeout(Duration::from_millis(20));
            }
            worker.join()
        })
    });
    if let Some(e) = interrupt {
        return Err(e);
    }
    let outcomes = match result {
        Ok(Ok(v)) => v,
        Ok(Err(e)) => return Err(invalid_input(py, e.to_string())),
        Err(_) => {
            return Err(invalid_input(
                py,
                "internal error: the sweep thread panicked",
            ));
        }
    };
    let mut ordered: Vec<Option<RunOutcome>> = (0..runs.len()).map(|_| None).collect();
    for ((k, _), o) in specs.iter().zip(outcomes) {
        ordered[*k] = Some(o);
    }
    for (k, o) in early {
        ordered[k] = Some(o);
    }
    let out = PyList::empty(py);
    for o in ordered.into_iter().flatten() {
        out.append(outcome_dict(py, o)?)?;
    }
    Ok(out)
}
