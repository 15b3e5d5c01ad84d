//! Maps core errors to the exception classes of `netrobots.errors` (defined in Python so that
//! `InvalidInput` can subclass both `NetRobotsError` and `ValueError`): a user's bad input is
//! `InvalidInput(message, path=, value=, reason=)`, a fault of the engine `SimulationError`.

use netrobots_sim::SimError;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyType};

static INVALID_INPUT: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static SIMULATION_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();

fn class(
    py: Python<'_>,
    cell: &'static PyOnceLock<Py<PyType>>,
    name: &str,
) -> PyResult<Py<PyType>> {
    cell.get_or_try_init(py, || {
        Ok::<_, PyErr>(
            py.import("netrobots.errors")?
                .getattr(name)?
                .cast_into::<PyType>()?
                .unbind(),
        )
    })
    .map(|t| t.clone_ref(py))
}

/// `netrobots.InvalidInput(message)` for a bad argument (the message names it and its value).
pub fn invalid_input(py: Python<'_>, message: impl Into<String>) -> PyErr {
    match class(py, &INVALID_INPUT, "InvalidInput") {
        Ok(ty) => PyErr::from_type(ty.into_bound(py), message.into()),
        Err(e) => e,
    }
}

/// `netrobots.InvalidInput` naming the field `path`, the `value` found and the `reason`.
pub fn invalid_at(
    py: Python<'_>,
    path: &str,
    value: impl std::fmt::Display,
    reason: &str,
) -> PyErr {
    invalid_fields(
        py,
        &[(path.to_owned(), value.to_string(), reason.to_owned())],
    )
}

/// `netrobots.InvalidInput` for one or several wrong fields `(path, value, reason)`: the first
/// gives `path`, `value`, `reason` and the message, all are in `errors`.
fn invalid_fields(py: Python<'_>, fields: &[(String, String, String)]) -> PyErr {
    let build = || -> PyResult<PyErr> {
        let ty = class(py, &INVALID_INPUT, "InvalidInput")?;
        let (path, value, reason) = &fields[0];
        let kwargs = PyDict::new(py);
        kwargs.set_item("path", path)?;
        kwargs.set_item("value", value)?;
        kwargs.set_item("reason", reason)?;
        kwargs.set_item("errors", fields.to_vec())?;
        let mut message = format!("{path}: {value}: {reason}");
        if fields.len() > 1 {
            let rest: Vec<&str> = fields[1..].iter().map(|f| f.0.as_str()).collect();
            message.push_str(&format!(" (and {} more: {})", rest.len(), rest.join(", ")));
        }
        let exc = ty.bind(py).call((message,), Some(&kwargs))?;
        Ok(PyErr::from_value(exc))
    };
    build().unwrap_or_else(|e| e)
}

/// `netrobots.SimulationError(message)`: a fault of the engine itself.
pub fn simulation_error(py: Python<'_>, message: impl Into<String>) -> PyErr {
    match class(py, &SIMULATION_ERROR, "SimulationError") {
        Ok(ty) => PyErr::from_type(ty.into_bound(py), message.into()),
        Err(e) => e,
    }
}

/// A core error as the exception it means.
pub fn sim_error(py: Python<'_>, e: SimError) -> PyErr {
    match e {
        e if e.is_invalid_input() => {
            let fields: Vec<(String, String, String)> = e
                .fields()
                .into_iter()
                .filter_map(|f| match f {
                    SimError::Invalid {
                        path,
                        value,
                        reason,
                    } => Some((path.clone(), value.clone(), reason.clone())),
                    _ => None,
                })
                .collect();
            invalid_fields(py, &fields)
        }
        e => simulation_error(py, e.to_string()),
    }
}

/// Newtype bridging the orphan rule: core errors become `netrobots` exceptions.
pub struct CoreError(pub netrobots_dynamics::ModelError);

impl From<netrobots_dynamics::ModelError> for CoreError {
    fn from(e: netrobots_dynamics::ModelError) -> Self {
        Self(e)
    }
}

impl From<CoreError> for PyErr {
    fn from(e: CoreError) -> Self {
        Python::attach(|py| invalid_input(py, e.0.to_string()))
    }
}

static CONTROLLER_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();

/// `netrobots.ControllerError(message, t=)`: a controller written in Python failed at the
/// sample `t` (s; None: before the run); raised from `cause` (the law's own exception, its
/// traceback kept) when there is one, with `partial` = what was recorded up to it.
pub fn controller_error(
    py: Python<'_>,
    message: String,
    t_secs: Option<f64>,
    partial: Option<&Bound<'_, PyAny>>,
    cause: Option<PyErr>,
) -> PyErr {
    let build = || -> PyResult<PyErr> {
        let ty = class(py, &CONTROLLER_ERROR, "ControllerError")?;
        let kwargs = PyDict::new(py);
        kwargs.set_item("t", t_secs)?;
        let exc = ty.bind(py).call((message,), Some(&kwargs))?;
        if let Some(p) = partial {
            exc.setattr("partial", p)?;
        }
        let err = PyErr::from_value(exc);
        err.set_cause(py, cause);
        Ok(err)
    };
    build().unwrap_or_else(|e| e)
}
