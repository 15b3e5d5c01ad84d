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
    let value = value.to_string();
    let build = || -> PyResult<PyErr> {
        let ty = class(py, &INVALID_INPUT, "InvalidInput")?;
        let kwargs = PyDict::new(py);
        kwargs.set_item("path", path)?;
        kwargs.set_item("value", &value)?;
        kwargs.set_item("reason", reason)?;
        let exc = ty
            .bind(py)
            .call((format!("{path}: {value}: {reason}"),), Some(&kwargs))?;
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
        SimError::Invalid {
            path,
            value,
            reason,
        } => invalid_at(py, &path, value, &reason),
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
