//! `validate_scenario` and `simulate`: dicts in (via `pythonize` to `serde_json::Value`),
//! the engine of `netrobots-sim` behind them, dicts of numpy arrays out. The simulation runs
//! with the GIL released, checking for Ctrl-C between chunks of 0.5 simulated seconds.

use std::time::Instant;

use netrobots_sim::normalize::normalized;
use netrobots_sim::{RunControl, SimError, simulate_plan, validate_value};
use numpy::IntoPyArray;
use numpy::ndarray::Array2;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyFloat, PyList, PyTuple};

use crate::errors::invalid_input;

/// Finds a NaN or infinite float anywhere in the data (JSON cannot carry them, so they are
/// reported here with their path rather than as a type error).
fn find_non_finite(obj: &Bound<'_, PyAny>, path: &mut Vec<String>) -> Option<(String, f64)> {
    if let Ok(f) = obj.cast::<PyFloat>() {
        let x = f.value();
        return (!x.is_finite()).then(|| (path.join("."), x));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        for (k, v) in d.iter() {
            path.push(k.str().map(|s| s.to_string()).unwrap_or_default());
            let found = find_non_finite(&v, path);
            path.pop();
            if found.is_some() {
                return found;
            }
        }
        return None;
    }
    let items: Option<Vec<Bound<'_, PyAny>>> = if let Ok(l) = obj.cast::<PyList>() {
        Some(l.iter().collect())
    } else if let Ok(t) = obj.cast::<PyTuple>() {
        Some(t.iter().collect())
    } else {
        None
    };
    for (i, v) in items.into_iter().flatten().enumerate() {
        path.push(i.to_string());
        let found = find_non_finite(&v, path);
        path.pop();
        if found.is_some() {
            return found;
        }
    }
    None
}

pub(crate) fn to_value(data: &Bound<'_, PyAny>) -> PyResult<serde_json::Value> {
    let py = data.py();
    if !data.is_instance_of::<PyDict>() {
        return Err(invalid_input(
            py,
            format!(
                "(scenario): {}: must be a dict",
                data.get_type()
                    .name()
                    .map(|n| n.to_string())
                    .unwrap_or_default()
            ),
        ));
    }
    if let Some((path, x)) = find_non_finite(data, &mut Vec::new()) {
        return Err(invalid_input(py, format!("{path}: {x}: must be finite")));
    }
    pythonize::depythonize(data).map_err(|e| invalid_input(py, format!("(scenario): {e}")))
}

pub(crate) fn sim_error(py: Python<'_>, e: SimError) -> PyErr {
    invalid_input(py, e.to_string())
}

/// Checks a scenario dict and returns it with every default filled in.
#[pyfunction]
pub fn validate_scenario<'py>(
    py: Python<'py>,
    data: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    let value = to_value(data)?;
    let plan = validate_value(&value).map_err(|e| sim_error(py, e))?;
    let out = normalized(&plan).to_value();
    pythonize::pythonize(py, &out).map_err(|e| invalid_input(py, format!("(scenario): {e}")))
}

pub(crate) fn matrix<'py>(
    py: Python<'py>,
    rows: usize,
    cols: usize,
    data: Vec<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let a = Array2::from_shape_vec((rows, cols), data)
        .map_err(|e| invalid_input(py, format!("internal shape error: {e}")))?;
    Ok(a.into_pyarray(py).into_any())
}

/// Runs `work` with the GIL released, handing it a chunk callback that checks for Ctrl-C
/// (a pending `KeyboardInterrupt` stops the run at its next chunk and is raised here).
/// Returns the work's output and its wall-clock seconds.
pub(crate) fn run_released<T: Send>(
    py: Python<'_>,
    work: impl FnOnce(&mut dyn FnMut(f64) -> bool) -> T + Send,
) -> PyResult<(T, f64)> {
    let start = Instant::now();
    let mut interrupt: Option<PyErr> = None;
    let out = py.detach(|| {
        let mut check = |_t: f64| -> bool {
            match Python::attach(|py| py.check_signals()) {
                Ok(()) => true,
                Err(e) => {
                    interrupt = Some(e);
                    false
                }
            }
        };
        work(&mut check)
    });
    let wall = start.elapsed().as_secs_f64();
    match interrupt {
        Some(e) => Err(e),
        None => Ok((out, wall)),
    }
}

/// The keys every result dict has: `status`, `diverged_at`, `reason` (from `diverged`:
/// `None` when finished, else the time and why), `metrics`, `warnings`, `wall_time`.
pub(crate) fn set_outcome(
    out: &Bound<'_, PyDict>,
    diverged: Option<(f64, String)>,
    metrics: &std::collections::BTreeMap<String, f64>,
    warnings: &[String],
    wall: f64,
) -> PyResult<()> {
    let py = out.py();
    match diverged {
        None => {
            out.set_item("status", "finished")?;
            out.set_item("diverged_at", py.None())?;
            out.set_item("reason", py.None())?;
        }
        Some((t, reason)) => {
            out.set_item("status", "diverged")?;
            out.set_item("diverged_at", t)?;
            out.set_item("reason", reason)?;
        }
    }
    let m = PyDict::new(py);
    for (k, v) in metrics {
        m.set_item(k, *v)?;
    }
    out.set_item("metrics", m)?;
    out.set_item("warnings", PyList::new(py, warnings)?)?;
    out.set_item("wall_time", wall)?;
    Ok(())
}

/// Validates and runs a scenario dict; returns the result dict (see `_native.pyi`).
#[pyfunction]
pub fn simulate<'py>(py: Python<'py>, data: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
    let value = to_value(data)?;
    let plan = validate_value(&value).map_err(|e| sim_error(py, e))?;
    let (outcome, wall) = run_released(py, |check| {
        let mut control = RunControl {
            chunk_secs: 0.5,
            on_chunk: Some(check),
        };
        simulate_plan(&plan, &mut control)
    })?;
    let r = outcome.map_err(|e| sim_error(py, e))?;
    let ns = r.t.len();
    let out = PyDict::new(py);
    out.set_item("t", r.t.clone().into_pyarray(py))?;
    let robots = PyList::empty(py);
    for rr in r.robots {
        let d = PyDict::new(py);
        d.set_item("q", matrix(py, ns, rr.n, rr.q)?)?;
        d.set_item("qd", matrix(py, ns, rr.n, rr.qd)?)?;
        d.set_item("X", matrix(py, ns, rr.m, rr.x)?)?;
        d.set_item("tau", matrix(py, ns, rr.n, rr.tau)?)?;
        d.set_item("theta_hat", matrix(py, ns, rr.p, rr.theta_hat)?)?;
        d.set_item("signal", matrix(py, ns, rr.k, rr.signal)?)?;
        d.set_item("signal_name", rr.signal_name)?;
        robots.append(d)?;
    }
    out.set_item("robots", robots)?;
    out.set_item("storage", r.storage.into_pyarray(py))?;
    out.set_item("storage_name", r.storage_name)?;
    set_outcome(&out, r.status.divergence(), &r.metrics, &r.warnings, wall)?;
    out.set_item("steps", r.steps)?;
    Ok(out)
}
