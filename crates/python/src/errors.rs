//! Maps core errors to the exception classes of `netrobots.errors` (defined in Python so that
//! `InvalidInput` can subclass both `NetRobotsError` and `ValueError`).

use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyType;

static INVALID_INPUT: PyOnceLock<Py<PyType>> = PyOnceLock::new();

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

/// `netrobots.InvalidInput(message)`.
pub fn invalid_input(py: Python<'_>, message: impl Into<String>) -> PyErr {
    match class(py, &INVALID_INPUT, "InvalidInput") {
        Ok(ty) => PyErr::from_type(ty.into_bound(py), message.into()),
        Err(e) => e,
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
