//! The `netrobots._native` extension module: conversions between numpy and the core crates,
//! and the mapping of their errors to the `netrobots` exception tree. No model logic lives here.

mod convert;
mod errors;
mod graph;
mod law;
mod robots;
mod run;
mod sweep;

use pyo3::prelude::*;

/// Native core of netrobots (private: import `netrobots`).
#[pymodule]
mod _native {
    #[pymodule_export]
    use crate::graph::Graph;
    #[pymodule_export]
    use crate::robots::{Omni, PlanarArm, RobotModel};
    #[pymodule_export]
    use crate::run::{CancelFlag, PyValidated, assign, simulate, validate};
    #[pymodule_export]
    use crate::sweep::sweep_chunk;

    use pyo3::prelude::*;

    #[pymodule_init]
    fn init(m: &Bound<'_, PyModule>) -> PyResult<()> {
        m.add("__version__", env!("CARGO_PKG_VERSION"))?;
        m.add("MAX_DOF", netrobots_dynamics::MAX_DOF)?;
        m.add("MAX_DEPTH", netrobots_sim::MAX_DEPTH)?;
        m.add("MAX_THREADS", netrobots_sweep::max_threads())?;
        Ok(())
    }
}
