//! `validate`, `Validated`, `CancelFlag` and `simulate`: the one road from a scenario dict to a
//! run, for every chapter. A dict is checked (nesting depth, non-finite numbers: with their
//! path, before anything recursive touches it), converted to `serde_json::Value` (pythonize),
//! read as a `Document` and validated by its chapter (`netrobots_sim::validate`); the run
//! releases the GIL and every 0.5 simulated seconds checks Ctrl-C, the cancel flag and calls
//! the progress callback; the `Run` comes back as a dict of numpy arrays (see `_native.pyi`).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use netrobots_sim::{Control, Document, Laws, MAX_DEPTH, Run, Status, Validated};
use numpy::IntoPyArray;
use numpy::ndarray::Array2;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyFloat, PyList, PyTuple};

use crate::errors::{controller_error, invalid_at, sim_error};
use crate::law::{FailureCell, describe, is_interrupt, laws_of, read_controllers};

/// The first problem found walking `obj` (an explicit stack, so depth cannot overflow it):
/// nesting deeper than [`MAX_DEPTH`] or a float JSON cannot carry. Paths are dotted from
/// `prefix`.
pub(crate) fn scan(obj: &Bound<'_, PyAny>, prefix: &str) -> Option<(String, String, String)> {
    let mut stack: Vec<(Bound<'_, PyAny>, usize, String)> =
        vec![(obj.clone(), 0, prefix.to_owned())];
    let join = |path: &str, key: String| {
        if path.is_empty() {
            key
        } else {
            format!("{path}.{key}")
        }
    };
    while let Some((v, depth, path)) = stack.pop() {
        if let Ok(f) = v.cast::<PyFloat>() {
            let x = f.value();
            if !x.is_finite() {
                return Some((path, x.to_string(), "must be finite".into()));
            }
            continue;
        }
        let children: Vec<(String, Bound<'_, PyAny>)> = if let Ok(d) = v.cast::<PyDict>() {
            d.iter()
                .map(|(k, v)| (k.str().map(|s| s.to_string()).unwrap_or_default(), v))
                .collect()
        } else if let Ok(l) = v.cast::<PyList>() {
            l.iter()
                .enumerate()
                .map(|(i, v)| (i.to_string(), v))
                .collect()
        } else if let Ok(t) = v.cast::<PyTuple>() {
            t.iter()
                .enumerate()
                .map(|(i, v)| (i.to_string(), v))
                .collect()
        } else {
            continue;
        };
        if depth >= MAX_DEPTH {
            let shown = if path.is_empty() {
                "(scenario)".into()
            } else {
                path
            };
            return Some((
                shown,
                "(nested deeper)".into(),
                format!("a scenario is nested at most {MAX_DEPTH} levels deep"),
            ));
        }
        for (k, child) in children.into_iter().rev() {
            stack.push((child, depth + 1, join(&path, k)));
        }
    }
    None
}

/// A Python value as JSON, refused (naming `path`) when too deep or not finite.
pub(crate) fn json_of(obj: &Bound<'_, PyAny>, path: &str) -> PyResult<serde_json::Value> {
    let py = obj.py();
    if let Some((p, value, reason)) = scan(obj, path) {
        let p = if p.is_empty() {
            "(scenario)".to_owned()
        } else {
            p
        };
        return Err(invalid_at(py, &p, value, &reason));
    }
    pythonize::depythonize(obj).map_err(|e| {
        let p = if path.is_empty() { "(scenario)" } else { path };
        invalid_at(py, p, "(not JSON-like)", &e.to_string())
    })
}

/// A scenario dict read as a [`Document`] (its kind decided here, once).
fn document(data: &Bound<'_, PyAny>) -> PyResult<Document> {
    let py = data.py();
    if !data.is_instance_of::<PyDict>() {
        let ty = data
            .get_type()
            .name()
            .map(|n| n.to_string())
            .unwrap_or_default();
        return Err(invalid_at(py, "(scenario)", ty, "must be a dict"));
    }
    Document::read(json_of(data, "")?).map_err(|e| sim_error(py, e))
}

/// A validated scenario: its kind, its warnings, the document with every default filled in.
/// Runs any number of times through `simulate` without being validated again.
#[pyclass(frozen, module = "netrobots._native", name = "Validated")]
pub struct PyValidated {
    inner: Arc<Validated>,
    doc: Document,
}

#[pymethods]
impl PyValidated {
    /// `"network"`, `"teleop"` or `"setpoint"`.
    #[getter]
    fn kind(&self) -> &'static str {
        self.inner.kind().name()
    }

    /// Validation warnings (bypassed assumptions, gain checks).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.inner.warnings().to_vec()
    }

    /// The document with every default filled in.
    fn normalized<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.inner.normalized())
    }

    /// The normalized document with a generated `[network]` written out as its robots and
    /// edges (otherwise the normalized document).
    fn expanded<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.inner.expanded())
    }

    /// The document as given.
    fn document<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, self.doc.value())
    }

    fn __reduce__<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyAny>,))> {
        let f = py.import("netrobots._native")?.getattr("validate")?;
        Ok((f, (self.document(py)?,)))
    }

    fn __repr__(&self) -> String {
        format!("Validated(kind={:?})", self.kind())
    }
}

fn to_python<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    pythonize::pythonize(py, v)
        .map_err(|e| crate::errors::simulation_error(py, format!("converting a result: {e}")))
}

/// Reads a scenario dict once and checks every field of its chapter.
#[pyfunction]
pub fn validate(py: Python<'_>, data: &Bound<'_, PyAny>) -> PyResult<PyValidated> {
    let doc = document(data)?;
    let inner = py
        .detach(|| netrobots_sim::validate(&doc))
        .map_err(|e| sim_error(py, e))?;
    Ok(PyValidated {
        inner: Arc::new(inner),
        doc,
    })
}

/// The one field-path assignment rule (`netrobots_experiment::assign`, shared with sweeps):
/// `doc` with `path` set to `value`, guided by `defaults` (the normalized document).
#[pyfunction]
pub fn assign<'py>(
    py: Python<'py>,
    doc: &Bound<'py, PyAny>,
    defaults: &Bound<'py, PyAny>,
    path: &str,
    value: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    let mut d = json_of(doc, "")?;
    let f = json_of(defaults, "")?;
    let v = json_of(value, path)?;
    netrobots_sim::assign(&mut d, &f, path, v)
        .map_err(|e| invalid_at(py, path, "(path)", &format!("does not exist: {}", e.why)))?;
    to_python(py, &d)
}

/// A flag that stops a running `simulate` at its next chunk (0.5 simulated s); thread-safe.
#[pyclass(frozen, module = "netrobots._native")]
#[derive(Default)]
pub struct CancelFlag {
    flag: Arc<AtomicBool>,
}

#[pymethods]
impl CancelFlag {
    #[new]
    fn new() -> Self {
        Self::default()
    }

    /// Asks the run to stop.
    fn set(&self) {
        self.flag.store(true, Ordering::Relaxed);
    }

    /// Whether it was set.
    fn is_set(&self) -> bool {
        self.flag.load(Ordering::Relaxed)
    }

    /// Unsets it.
    fn clear(&self) {
        self.flag.store(false, Ordering::Relaxed);
    }
}

/// Runs a scenario (a dict or a `Validated`); returns the run dict (see `_native.pyi`).
/// `controllers`: the objects of its `kind = "python"` controllers, by robot index (each run
/// by itself, not a copy: its state after the run is the user's to read).
#[pyfunction]
#[pyo3(signature = (doc, *, cancel = None, progress = None, controllers = None))]
pub fn simulate<'py>(
    py: Python<'py>,
    doc: &Bound<'py, PyAny>,
    cancel: Option<PyRef<'py, CancelFlag>>,
    progress: Option<Bound<'py, PyAny>>,
    controllers: Option<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let plan: Arc<Validated> = match doc.cast::<PyValidated>() {
        Ok(v) => v.get().inner.clone(),
        Err(_) => validate(py, doc)?.inner,
    };
    let failure = FailureCell::default();
    let laws = match &controllers {
        Some(c) if !c.is_none() => laws_of(py, &read_controllers(py, c)?, &failure, false)?,
        _ => Laws::none(),
    };
    let flag = cancel.map(|c| c.flag.clone());
    let progress: Option<Py<PyAny>> = progress.map(Bound::unbind);
    let start = Instant::now();
    let mut stop: Option<PyErr> = None;
    let outcome = py.detach(|| {
        let mut on_chunk = |t: f64| -> bool {
            Python::attach(|py| {
                if let Err(e) = py.check_signals() {
                    stop = Some(e);
                    return false;
                }
                if let Some(cb) = &progress {
                    if let Err(e) = cb.bind(py).call1((t,)) {
                        stop = Some(e);
                        return false;
                    }
                }
                true
            })
        };
        let mut control = Control {
            on_chunk: Some(&mut on_chunk),
            cancel: flag.as_deref(),
            ..Control::default()
        };
        plan.run_with(laws, &mut control)
    });
    let wall = start.elapsed().as_secs_f64();
    let failed = failure
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
        .take();
    let mut run = match outcome {
        Ok(run) => run,
        // A law's exception before any recording (in `reset`): raised from it, no result.
        Err(e) => match failed {
            Some(f) => {
                let msg = format!(
                    "{e}: controllers[{}] raised {}",
                    f.index,
                    describe(py, &f.err)
                );
                return Err(controller_error(py, msg, f.t_secs, None, Some(f.err)));
            }
            None => return Err(sim_error(py, e)),
        },
    };
    let mut law_err = None;
    if let Some(f) = failed {
        if is_interrupt(py, &f.err) {
            // Ctrl-C while a law ran: the run was interrupted, not failed.
            run.status = Status::Cancelled {
                t_secs: f.t_secs.unwrap_or(run.stopped_at_secs),
            };
            stop.get_or_insert(f.err);
        } else {
            law_err = Some(f.err);
        }
    }
    let failed_at = match &run.status {
        Status::Failed { t_secs, .. } => Some(*t_secs),
        _ => None,
    };
    let out = run_dict(py, run, wall)?;
    if let Some(e) = stop {
        // Ctrl-C (or the progress callback's own error): what was recorded goes with it.
        let _ = e.value(py).setattr("partial", &out);
        return Err(e);
    }
    match failed_at {
        None => Ok(out),
        Some(t) => {
            let reason: String = out
                .get_item("reason")?
                .map(|r| r.extract())
                .transpose()?
                .unwrap_or_default();
            Err(controller_error(
                py,
                reason,
                Some(t),
                Some(out.as_any()),
                law_err,
            ))
        }
    }
}

fn array<'py>(py: Python<'py>, cols: usize, data: Vec<f64>) -> PyResult<Bound<'py, PyAny>> {
    if cols == 0 {
        return Ok(data.into_pyarray(py).into_any());
    }
    let rows = data.len() / cols;
    let a = Array2::from_shape_vec((rows, cols), data)
        .map_err(|e| crate::errors::simulation_error(py, format!("internal shape error: {e}")))?;
    Ok(a.into_pyarray(py).into_any())
}

/// A [`Run`] as the run dict of `_native.pyi` (arrays moved, not copied).
pub(crate) fn run_dict(py: Python<'_>, run: Run, wall: f64) -> PyResult<Bound<'_, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("kind", run.kind.name())?;
    out.set_item("t", run.t_secs.into_pyarray(py))?;
    let signals = PyList::empty(py);
    for s in run.signals {
        let d = PyDict::new(py);
        d.set_item("name", s.name)?;
        d.set_item("robot", s.robot)?;
        d.set_item("unit", s.unit)?;
        d.set_item("data", array(py, s.cols, s.data)?)?;
        signals.append(d)?;
    }
    out.set_item("signals", signals)?;
    out.set_item("storage_name", run.storage_name)?;
    out.set_item("status", run.status.word())?;
    match &run.status {
        Status::Finished => {
            out.set_item("diverged_at", py.None())?;
            out.set_item("reason", py.None())?;
        }
        Status::Diverged { t_secs, reason } => {
            out.set_item("diverged_at", *t_secs)?;
            out.set_item("reason", reason)?;
        }
        Status::Failed { t_secs, reason } => {
            out.set_item("diverged_at", py.None())?;
            out.set_item(
                "reason",
                format!("controller failed at t = {t_secs} s: {reason}"),
            )?;
        }
        Status::Cancelled { t_secs } => {
            out.set_item("diverged_at", py.None())?;
            out.set_item("reason", format!("cancelled at t = {t_secs} s"))?;
        }
    }
    out.set_item("stopped_at", run.stopped_at_secs)?;
    let m = PyDict::new(py);
    for (k, v) in &run.metrics {
        m.set_item(k, *v)?;
    }
    out.set_item("metrics", m)?;
    out.set_item("warnings", PyList::new(py, &run.warnings)?)?;
    out.set_item("steps", run.steps)?;
    out.set_item("wall_time", wall)?;
    out.set_item("info", to_python(py, &run.info)?)?;
    Ok(out)
}
