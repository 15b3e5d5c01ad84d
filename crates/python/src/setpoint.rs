//! `validate_setpoint` and `simulate_setpoint`: Chapter-5 scenario dicts (docs/scenario.md,
//! "Set-point scenarios") in, via `netrobots_sim::setpoint`; dicts of numpy arrays out. The run
//! releases the GIL (the physics has no chunk callback: Ctrl-C is seen when it returns).

use netrobots_sim::setpoint::{Bounds, normalized_setpoint, run_setpoint, validate_setpoint_value};
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::errors::invalid_input;
use crate::sim::{matrix, run_released, set_outcome, sim_error, to_value};

/// Checks a set-point scenario dict and returns it with every default filled in.
#[pyfunction]
pub fn validate_setpoint<'py>(
    py: Python<'py>,
    data: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    let value = to_value(data)?;
    let plan = validate_setpoint_value(&value).map_err(|e| sim_error(py, e))?;
    let out = normalized_setpoint(&plan).to_value();
    pythonize::pythonize(py, &out).map_err(|e| invalid_input(py, format!("(scenario): {e}")))
}

fn bounds_dict<'py>(py: Python<'py>, b: &Bounds) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("T_M", b.t_m_secs)?;
    d.set_item("round_trip", b.round_trip_secs)?;
    d.set_item("max_rate", b.max_rate.to_vec())?;
    d.set_item("K2_max_thm_5_3", b.k2_max_thm_5_3.clone())?;
    d.set_item("K2_max_cor_5_1", b.k2_max_cor_5_1.clone())?;
    d.set_item(
        "K2_max_cor_5_1_round_trip",
        b.k2_max_cor_5_1_round_trip.clone(),
    )?;
    d.set_item("B_n_min_cor_5_1", b.b_n_min_cor_5_1.clone())?;
    d.set_item("d_max_5_24", b.d_max_5_24.to_vec())?;
    d.set_item("d_satisfy_5_24", b.d_satisfy_5_24)?;
    d.set_item("K1_equals_b", b.k1_equals_b)?;
    d.set_item("predicted_final_q", b.predicted_final_q.clone())?;
    d.set_item("predicted_final_offset", b.predicted_final_offset.clone())?;
    d.set_item("violations", PyList::new(py, &b.violations)?)?;
    Ok(d)
}

/// Validates and runs a set-point scenario dict; returns the result dict (see `_native.pyi`).
#[pyfunction]
pub fn simulate_setpoint<'py>(
    py: Python<'py>,
    data: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyDict>> {
    let value = to_value(data)?;
    let plan = validate_setpoint_value(&value).map_err(|e| sim_error(py, e))?;
    // A set-point run is not chunked: a Ctrl-C during it is raised when it returns.
    let (outcome, wall) = run_released(py, |_check| run_setpoint(&plan))?;
    py.check_signals()?;
    let run = outcome.map_err(|e| sim_error(py, e))?;
    let diverged = run.divergence();
    let r = run.result;
    let (ns, n) = (r.len(), r.dof);
    let out = PyDict::new(py);
    out.set_item("t", r.t_secs.into_pyarray(py))?;
    for (key, sig) in [
        ("q", r.q),
        ("qd", r.qdot),
        ("tau", r.tau_s),
        ("x_c", r.x_c),
        ("u_c", r.u_c),
        ("y_c", r.y_c),
        ("v1", r.v1),
        ("z1", r.z1),
        ("z2", r.z2),
        ("v2", r.v2),
    ] {
        out.set_item(key, matrix(py, ns, n, sig)?)?;
    }
    let st = r.storage;
    let balance: Vec<f64> = (0..ns)
        .map(|i| {
            st.total[i] - st.total[0] + st.dissipated_control[i] + st.dissipated_natural[i]
                - st.external_work[i]
        })
        .collect();
    let storage = PyDict::new(py);
    for (key, v) in [
        ("kinetic", st.kinetic),
        ("potential", st.potential),
        ("channel", st.channel),
        ("total", st.total),
        ("dissipated_control", st.dissipated_control),
        ("dissipated_natural", st.dissipated_natural),
        ("external_work", st.external_work),
        ("balance", balance),
    ] {
        storage.set_item(key, v.into_pyarray(py))?;
    }
    out.set_item("storage", storage)?;
    out.set_item("bounds", bounds_dict(py, &r.bounds)?)?;
    set_outcome(&out, diverged, &run.metrics, &run.warnings, wall)?;
    out.set_item("architecture", plan.scenario.architecture.name())?;
    out.set_item("q_d", plan.scenario.q_d.clone().into_pyarray(py))?;
    out.set_item("steps", r.steps)?;
    out.set_item("breaking_points", r.breaking_points)?;
    Ok(out)
}
