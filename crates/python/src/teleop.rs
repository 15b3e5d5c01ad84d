//! `validate_teleop` and `simulate_teleop`: Chapter-4 scenario dicts (docs/scenario.md,
//! "Teleoperation scenarios") in, via `netrobots_sim::teleop`; dicts of numpy arrays out. The run
//! releases the GIL and checks for Ctrl-C every 0.5 simulated seconds.

use netrobots_sim::teleop::{GainReport, run_teleop, validate_teleop_value};
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::errors::invalid_input;
use crate::sim::{matrix, run_released, set_outcome, sim_error, to_value};

/// Checks a teleoperation scenario dict and returns it with every default filled in.
#[pyfunction]
pub fn validate_teleop<'py>(
    py: Python<'py>,
    data: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    let value = to_value(data)?;
    let plan = validate_teleop_value(&value).map_err(|e| sim_error(py, e))?;
    let out = plan.normalized.to_value();
    pythonize::pythonize(py, &out).map_err(|e| invalid_input(py, format!("(scenario): {e}")))
}

fn gains_dict<'py>(py: Python<'py>, g: &GainReport) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("lambda", g.lambda)?;
    d.set_item("k_r", g.k_r)?;
    d.set_item("t_bar", g.t_bar_secs)?;
    match &g.theorem_4_2 {
        Some(c) => {
            let t = PyDict::new(py);
            t.set_item("k_d", c.k_d)?;
            t.set_item("lambda_upper", c.lambda_upper)?;
            t.set_item("lambda_lower", c.lambda_lower)?;
            t.set_item("satisfied", c.satisfied)?;
            d.set_item("theorem_4_2", t)?;
        }
        None => d.set_item("theorem_4_2", py.None())?,
    }
    match &g.inequality_4_29 {
        Some(c) => {
            let t = PyDict::new(py);
            t.set_item("lhs", c.lhs)?;
            t.set_item("rhs", c.rhs)?;
            t.set_item("satisfied", c.satisfied)?;
            d.set_item("inequality_4_29", t)?;
        }
        None => d.set_item("inequality_4_29", py.None())?,
    }
    let t = PyDict::new(py);
    t.set_item("lambda_t_bar", g.theorem_4_3.lambda_t_bar)?;
    t.set_item("k_r_lower", g.theorem_4_3.k_r_lower)?;
    t.set_item("satisfied", g.theorem_4_3.satisfied)?;
    d.set_item("theorem_4_3", t)?;
    d.set_item("warnings", PyList::new(py, &g.warnings)?)?;
    Ok(d)
}

/// Validates and runs a teleoperation scenario dict; returns the result dict (see
/// `_native.pyi`).
#[pyfunction]
pub fn simulate_teleop<'py>(
    py: Python<'py>,
    data: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyDict>> {
    let value = to_value(data)?;
    let plan = validate_teleop_value(&value).map_err(|e| sim_error(py, e))?;
    let (outcome, wall) = run_released(py, |check| run_teleop(&plan, check))?;
    let run = outcome.map_err(|e| sim_error(py, e))?;
    let diverged = run.divergence();
    let r = run.result;
    let ns = r.t_secs.len();
    let out = PyDict::new(py);
    out.set_item("t", r.t_secs.into_pyarray(py))?;
    for (key, s) in [
        ("q1", r.q1),
        ("qd1", r.qd1),
        ("q2", r.q2),
        ("qd2", r.qd2),
        ("x1", r.x1),
        ("x2", r.x2),
        ("xd1", r.xd1),
        ("xd2", r.xd2),
        ("tau1", r.tau1),
        ("tau2", r.tau2),
        ("f1", r.f1),
        ("f2", r.f2),
        ("theta_hat1", r.theta_hat1),
        ("theta_hat2", r.theta_hat2),
        ("s1", r.s1),
        ("s2", r.s2),
        ("e1", r.e1),
        ("e2", r.e2),
        ("ed1", r.ed1),
        ("ed2", r.ed2),
    ] {
        let dim = s.dim;
        out.set_item(key, matrix(py, ns, dim, s.data)?)?;
    }
    out.set_item(
        "manipulability_slave",
        r.manipulability_slave.into_pyarray(py),
    )?;
    out.set_item(
        "manipulability_master",
        r.manipulability_master.into_pyarray(py),
    )?;
    out.set_item("min_clearance", r.min_clearance_m.into_pyarray(py))?;
    let storage = PyDict::new(py);
    storage.set_item("thm_4_1", r.storage.thm_4_1.into_pyarray(py))?;
    storage.set_item("thm_4_2", r.storage.thm_4_2.into_pyarray(py))?;
    storage.set_item("thm_4_3", r.storage.thm_4_3.into_pyarray(py))?;
    out.set_item("storage", storage)?;
    out.set_item("storage_name", run.storage_name)?;
    out.set_item("gains", gains_dict(py, &r.gains)?)?;
    set_outcome(&out, diverged, &run.metrics, &run.warnings, wall)?;
    Ok(out)
}
