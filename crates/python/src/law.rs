//! Controllers written in Python: a Python object run as a [`Law`] at the sample instants of a
//! `kind = "python"` controller (docs/python_controllers.md).
//!
//! The run itself goes with the GIL released; each sample takes it (`Python::attach`), copies
//! the sample's values into numpy arrays allocated once at `reset` (read-only to the law: the
//! engine's own buffers are never exposed), calls `obj(t, q, qd, received)` with one argument
//! tuple and a `received` mapping both built once, and copies the returned floats into the
//! engine's output. A Python exception is kept, with the sample time, in a [`Failure`] shared
//! with the caller, who raises `netrobots.ControllerError` from it after the run; the engine
//! sees a [`LawError`] and stops the run (status failed, the partial recording kept).

use std::sync::{Arc, Mutex, PoisonError};

use netrobots_sim::{Law, LawError, LawInfo, Laws, Sample};
use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::PyKeyboardInterrupt;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyType};

use crate::errors::invalid_at;

/// The first Python exception a law raised: the exception, the law's key and the sample time
/// (`None`: in `reset`).
pub(crate) struct Failure {
    pub err: PyErr,
    pub index: usize,
    pub t_secs: Option<f64>,
}

/// Where a run's laws leave their exception for the caller.
pub(crate) type FailureCell = Arc<Mutex<Option<Failure>>>;

/// The numpy arrays a law is called with, allocated at `reset`.
struct Buffers {
    q: Py<PyArray1<f64>>,
    qd: Py<PyArray1<f64>>,
    received: Vec<Py<PyArray1<f64>>>,
    /// The read-only mapping of the received signals' arrays.
    view: Py<PyAny>,
}

/// A Python object run as a [`Law`] (see the module docs).
pub(crate) struct PyLaw {
    index: usize,
    obj: Py<PyAny>,
    output: (&'static str, usize),
    bufs: Option<Buffers>,
    failure: FailureCell,
}

impl PyLaw {
    pub(crate) fn new(index: usize, obj: Py<PyAny>, failure: FailureCell) -> Self {
        Self {
            index,
            obj,
            output: ("tau", 0),
            bufs: None,
            failure,
        }
    }

    /// Keeps `err` (the first one only) and says what happened in words.
    fn fail(&self, py: Python<'_>, err: PyErr, t_secs: Option<f64>) -> LawError {
        // The engine names the law and the time: "controllers[i] raised at t = … s: <words>".
        let words = describe(py, &err);
        let mut cell = self.failure.lock().unwrap_or_else(PoisonError::into_inner);
        if cell.is_none() {
            *cell = Some(Failure {
                err,
                index: self.index,
                t_secs,
            });
        }
        LawError(words)
    }
}

/// `"TypeName: message"` of a Python exception.
pub(crate) fn describe(py: Python<'_>, err: &PyErr) -> String {
    let ty = err
        .get_type(py)
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "exception".into());
    let msg = err
        .value(py)
        .str()
        .map(|s| s.to_string())
        .unwrap_or_default();
    if msg.is_empty() {
        ty
    } else {
        format!("{ty}: {msg}")
    }
}

/// A read-only float64 array of `n` zeros (the engine writes it through its pointer).
fn buffer(py: Python<'_>, n: usize) -> PyResult<Py<PyArray1<f64>>> {
    let a = PyArray1::<f64>::zeros(py, n, false);
    a.call_method1("setflags", (false,))?;
    Ok(a.unbind())
}

/// Copies `src` into the (read-only to Python, owned by us) array `dst`; a buffer of another
/// length (Chapter 5's controller has no local robot: its `q` is empty) is replaced once.
fn fill(py: Python<'_>, dst: &mut Py<PyArray1<f64>>, src: &[f64]) -> PyResult<()> {
    if dst.bind(py).len() != src.len() {
        *dst = buffer(py, src.len())?;
    }
    // SAFETY: the array was allocated contiguous by `buffer` with this length, no Rust
    // reference to its data is alive and the GIL is held. (A law that kept a reference to it
    // sees the new values: documented.)
    if let Ok(s) = unsafe { dst.bind(py).as_slice_mut() } {
        s.copy_from_slice(src);
    }
    Ok(())
}

fn info_dict<'py>(py: Python<'py>, info: &LawInfo) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    // The chapter's extras first, so the fixed keys win a clash.
    if let Ok(extra) = pythonize::pythonize(py, &info.extra)
        && let Ok(extra) = extra.cast::<PyDict>()
    {
        d.update(extra.as_mapping())?;
    }
    d.set_item("role", info.role)?;
    d.set_item("index", info.index)?;
    d.set_item("dof", info.dof)?;
    d.set_item("dt", info.dt_secs)?;
    d.set_item("sample_period", info.sample_period_secs)?;
    d.set_item("output", info.output.0)?;
    d.set_item("output_len", info.output.1)?;
    let received = PyDict::new(py);
    for (name, len) in &info.received {
        received.set_item(name, len)?;
    }
    d.set_item("received", received)?;
    Ok(d)
}

fn short_repr(v: &Bound<'_, PyAny>) -> String {
    let r = v
        .repr()
        .map(|s| s.to_string())
        .unwrap_or_else(|_| "?".into());
    if r.chars().count() > 80 {
        format!("{}…", r.chars().take(79).collect::<String>())
    } else {
        r
    }
}

/// Copies what a law returned into `out`: a float64 ndarray directly, any other sequence entry
/// by entry; `Err` says what was wrong (without the law's name).
fn read_output(value: &Bound<'_, PyAny>, out: &mut [f64]) -> Result<(), String> {
    let n = out.len();
    if let Ok(a) = value.cast::<PyArray1<f64>>()
        && a.is_contiguous()
    {
        if a.len() != n {
            return Err(format!("{} values, expected {n}", a.len()));
        }
        // SAFETY: the GIL is held and no Rust reference to the array's data is alive (the
        // copy ends before any Python code can run); contiguity was checked. Skips rust-numpy's
        // borrow tracking, a shared table looked up per call.
        if let Ok(s) = unsafe { a.as_slice() } {
            out.copy_from_slice(s);
            return Ok(());
        }
    }
    let bad_type = || format!("a {}, expected a sequence of {n} floats", type_name(value));
    if value.is_instance_of::<pyo3::types::PyString>() || value.is_instance_of::<PyDict>() {
        return Err(bad_type());
    }
    let len = value.len().map_err(|_| bad_type())?;
    if len != n {
        return Err(format!("{len} values, expected {n}"));
    }
    for (i, o) in out.iter_mut().enumerate() {
        let item = value.get_item(i).map_err(|_| bad_type())?;
        *o = item.extract::<f64>().map_err(|_| {
            format!(
                "entry {i} = {} (a {}), expected a float",
                short_repr(&item),
                type_name(&item)
            )
        })?;
    }
    Ok(())
}

fn type_name(v: &Bound<'_, PyAny>) -> String {
    v.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_default()
}

impl Law for PyLaw {
    fn reset(&mut self, info: &LawInfo) -> Result<(), LawError> {
        self.output = info.output;
        Python::attach(|py| {
            let build = || -> PyResult<(Buffers, Bound<'_, PyDict>)> {
                let q = buffer(py, info.dof)?;
                let qd = buffer(py, info.dof)?;
                let received_dict = PyDict::new(py);
                let mut received = Vec::with_capacity(info.received.len());
                for (name, len) in &info.received {
                    let a = buffer(py, *len)?;
                    received_dict.set_item(name, a.bind(py))?;
                    received.push(a);
                }
                // A read-only view of the dict: a law cannot add, drop or rebind a signal.
                let view = py
                    .import("types")?
                    .getattr("MappingProxyType")?
                    .call1((received_dict,))?;
                Ok((
                    Buffers {
                        q,
                        qd,
                        received,
                        view: view.unbind(),
                    },
                    info_dict(py, info)?,
                ))
            };
            let (bufs, info_py) = build().map_err(|e| self.fail(py, e, None))?;
            self.bufs = Some(bufs);
            let obj = self.obj.bind(py);
            if obj.hasattr("reset").map_err(|e| self.fail(py, e, None))? {
                obj.call_method1("reset", (info_py,))
                    .map_err(|e| self.fail(py, e, None))?;
            }
            Ok(())
        })
    }

    fn sample(&mut self, s: &Sample<'_>, out: &mut [f64]) -> Result<(), LawError> {
        let Some(mut bufs) = self.bufs.take() else {
            return Err(LawError(format!(
                "controllers[{}] was sampled before reset (an engine bug)",
                self.index
            )));
        };
        let result = Python::attach(|py| {
            let t = Some(s.t_secs);
            fill(py, &mut bufs.q, s.q).map_err(|e| self.fail(py, e, t))?;
            fill(py, &mut bufs.qd, s.qd).map_err(|e| self.fail(py, e, t))?;
            let mut start = 0;
            for a in &mut bufs.received {
                let n = a.bind(py).len();
                fill(py, a, &s.received[start..start + n]).map_err(|e| self.fail(py, e, t))?;
                start += n;
            }
            let args = (
                s.t_secs,
                bufs.q.bind(py),
                bufs.qd.bind(py),
                bufs.view.bind(py),
            );
            let value = self
                .obj
                .bind(py)
                .call1(args)
                .map_err(|e| self.fail(py, e, Some(s.t_secs)))?;
            read_output(&value, out).map_err(|why| {
                LawError(format!(
                    "it returned {}: {why} ({} has length {})",
                    short_repr(&value),
                    self.output.0,
                    self.output.1
                ))
            })
        });
        self.bufs = Some(bufs);
        result
    }
}

/// The laws of `controllers` (`{robot index: object}`), every object checked: an instance (a
/// class is refused with a hint) that is callable. `copy`: each law gets `copy.deepcopy(obj)`
/// (sweeps: a law has state) instead of the object itself.
pub(crate) fn laws_of(
    py: Python<'_>,
    controllers: &[(usize, Py<PyAny>)],
    failure: &FailureCell,
    copy: bool,
) -> PyResult<Laws> {
    let deepcopy = if copy {
        Some(py.import("copy")?.getattr("deepcopy")?)
    } else {
        None
    };
    let mut laws = Laws::none();
    for (i, obj) in controllers {
        let obj = match &deepcopy {
            Some(dc) => dc.call1((obj.bind(py),))?.unbind(),
            None => obj.clone_ref(py),
        };
        laws.0
            .insert(*i, Box::new(PyLaw::new(*i, obj, failure.clone())));
    }
    Ok(laws)
}

/// `controllers` read and checked: keys are robot indices (non-negative ints), values callable
/// instances (a class is refused with a hint). Errors name `controllers[i]`.
pub(crate) fn read_controllers(
    py: Python<'_>,
    controllers: &Bound<'_, PyAny>,
) -> PyResult<Vec<(usize, Py<PyAny>)>> {
    let Ok(d) = controllers.cast::<PyDict>() else {
        return Err(invalid_at(
            py,
            "controllers",
            type_name(controllers),
            "must be a dict {robot index: controller object}, e.g. controllers={0: MyLaw()}",
        ));
    };
    let mut out = Vec::with_capacity(d.len());
    for (k, v) in d.iter() {
        let index = if k.is_instance_of::<pyo3::types::PyBool>() {
            None
        } else {
            k.extract::<usize>().ok()
        };
        let Some(index) = index else {
            return Err(invalid_at(
                py,
                &format!("controllers[{}]", short_repr(&k)),
                short_repr(&k),
                "keys are robot indices (integers from 0)",
            ));
        };
        let path = format!("controllers[{index}]");
        if v.is_instance_of::<PyType>() {
            let name = v
                .cast::<PyType>()
                .ok()
                .and_then(|t| t.name().ok())
                .map(|n| n.to_string())
                .unwrap_or_default();
            return Err(invalid_at(
                py,
                &path,
                format!("the class {name}"),
                &format!(
                    "is a class, not an object: pass an instance, controllers={{{index}: {name}()}}"
                ),
            ));
        }
        if !v.is_callable() {
            return Err(invalid_at(
                py,
                &path,
                short_repr(&v),
                &format!(
                    "is not callable (type {}): a controller object has __call__(self, t, q, qd, received) returning its output",
                    type_name(&v)
                ),
            ));
        }
        out.push((index, v.unbind()));
    }
    out.sort_by_key(|(i, _)| *i);
    Ok(out)
}

/// Whether `err` is a Ctrl-C (the law was interrupted, not wrong).
pub(crate) fn is_interrupt(py: Python<'_>, err: &PyErr) -> bool {
    err.is_instance_of::<PyKeyboardInterrupt>(py)
}
