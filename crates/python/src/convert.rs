//! numpy ⇄ Rust conversions with argument checking: every failure names the argument and value.

use nalgebra::DMatrix;
use numpy::ndarray::Array2;
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLike1};
use pyo3::prelude::*;

use crate::errors::invalid_input;

fn describe(obj: &Bound<'_, PyAny>) -> String {
    let repr = obj
        .repr()
        .map(|r| r.to_string())
        .unwrap_or_else(|_| "<unprintable>".into());
    if repr.chars().count() > 80 {
        format!("{}…", repr.chars().take(80).collect::<String>())
    } else {
        repr
    }
}

/// A 1-D float vector of any length from any array-like, all entries finite.
pub fn vector(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    let py = obj.py();
    let arr: PyArrayLike1<'_, f64, AllowTypeChange> = obj.extract().map_err(|_| {
        invalid_input(
            py,
            format!("{name} = {}: must be a 1-D array of numbers", describe(obj)),
        )
    })?;
    let v: Vec<f64> = arr.as_array().iter().copied().collect();
    if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(invalid_input(
            py,
            format!("{name}[{i}] = {x}: must be finite"),
        ));
    }
    Ok(v)
}

/// As [`vector`], with a required length.
pub fn vector_len(obj: &Bound<'_, PyAny>, name: &str, len: usize) -> PyResult<Vec<f64>> {
    let v = vector(obj, name)?;
    if v.len() != len {
        return Err(invalid_input(
            obj.py(),
            format!("{name} has shape ({},): must have shape ({len},)", v.len()),
        ));
    }
    Ok(v)
}

/// A finite scalar.
pub fn scalar(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<f64> {
    let x: f64 = obj.extract().map_err(|_| {
        invalid_input(
            obj.py(),
            format!("{name} = {}: must be a number", describe(obj)),
        )
    })?;
    if !x.is_finite() {
        return Err(invalid_input(
            obj.py(),
            format!("{name} = {x}: must be finite"),
        ));
    }
    Ok(x)
}

/// A column-major nalgebra matrix as a C-ordered numpy array.
pub fn matrix_out<'py>(py: Python<'py>, m: &DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn(m.shape(), |(i, j)| m[(i, j)]).into_pyarray(py)
}

pub fn vector_out<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    v.into_pyarray(py)
}
