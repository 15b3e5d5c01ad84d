//! Python classes over the `Robot` models: `RobotModel` (all methods) and its constructors
//! `PlanarArm` and `Omni`. Arguments are checked here; the kernels are the core crate's.

use nalgebra::DMatrix;
use netrobots_dynamics::{self as dynamics, Robot, Workspace};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use crate::convert::{matrix_out, scalar, vector, vector_len, vector_out};
use crate::errors::{CoreError, invalid_input};

/// An Euler–Lagrange robot model: `M(q) q̈ + C(q, q̇) q̇ + g(q) = τ`.
///
/// Base class of `PlanarArm` and `Omni`; every array argument is a 1-D array-like of floats of
/// length `dof`, every result a new numpy array.
#[pyclass(subclass, frozen, module = "netrobots._native")]
pub struct RobotModel {
    robot: Box<dyn Robot>,
}

impl RobotModel {
    fn q(&self, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
        vector_len(obj, name, self.robot.dof())
    }

    fn mat(&self, rows: usize, cols: usize) -> DMatrix<f64> {
        DMatrix::zeros(rows, cols)
    }

    /// Resolves `link=None, at=None` to the tip; checks the link index and the distance.
    fn point_args(
        &self,
        py: Python<'_>,
        link: Option<i64>,
        at: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<(usize, f64)> {
        let n_links = self.robot.n_links();
        let link = match link {
            None => n_links - 1,
            Some(l) if l >= 0 && (l as usize) < n_links => l as usize,
            Some(l) => {
                return Err(invalid_input(
                    py,
                    format!("link = {l}: must be in 0..{n_links}"),
                ));
            }
        };
        let at = match at {
            None => self.robot.link_length(link),
            Some(obj) => scalar(obj, "at")?,
        };
        Ok((link, at))
    }
}

#[pymethods]
impl RobotModel {
    /// Number of joints.
    #[getter]
    fn dof(&self) -> usize {
        self.robot.dof()
    }

    /// Dimension of the task space (the tip position).
    #[getter]
    fn task_dim(&self) -> usize {
        self.robot.task_dim()
    }

    /// Number of links that carry points.
    #[getter]
    fn n_links(&self) -> usize {
        self.robot.n_links()
    }

    /// Number of entries of the parameter vector Θ.
    #[getter]
    fn n_params(&self) -> usize {
        self.robot.n_params()
    }

    /// Names of the entries of Θ, in order.
    #[getter]
    fn param_names(&self) -> Vec<String> {
        self.robot.param_names()
    }

    /// Lengths of the links (metres).
    #[getter]
    fn link_lengths(&self) -> Vec<f64> {
        (0..self.robot.n_links())
            .map(|l| self.robot.link_length(l))
            .collect()
    }

    /// The model's true parameter vector Θ, ordered as `param_names`.
    fn params<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let mut theta = vec![0.0; self.robot.n_params()];
        self.robot.params(&mut theta);
        vector_out(py, theta)
    }

    /// Inertia matrix M(q), shape (dof, dof).
    fn mass_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = self.q(q, "q")?;
        let n = self.robot.dof();
        let mut m = self.mat(n, n);
        self.robot.mass_matrix(&q, m.as_view_mut());
        Ok(matrix_out(py, &m))
    }

    /// Coriolis matrix C(q, q̇) in the Christoffel form, shape (dof, dof).
    fn coriolis<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (q, qd) = (self.q(q, "q")?, self.q(qd, "qd")?);
        let n = self.robot.dof();
        let mut c = self.mat(n, n);
        self.robot.coriolis(&q, &qd, c.as_view_mut());
        Ok(matrix_out(py, &c))
    }

    /// Gravity torque g(q), shape (dof,).
    fn gravity<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.q(q, "q")?;
        let mut g = vec![0.0; self.robot.dof()];
        self.robot.gravity(&q, &mut g);
        Ok(vector_out(py, g))
    }

    /// Regressor Y(q, q̇, v, a), shape (dof, n_params): `Y @ params() == M a + C v + g`.
    fn regressor<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        a: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (q, qd, v, a) = (
            self.q(q, "q")?,
            self.q(qd, "qd")?,
            self.q(v, "v")?,
            self.q(a, "a")?,
        );
        let mut y = self.mat(self.robot.dof(), self.robot.n_params());
        self.robot.regressor(&q, &qd, &v, &a, y.as_view_mut());
        Ok(matrix_out(py, &y))
    }

    /// `M(q) a + C(q, q̇) v + g(q)`, shape (dof,).
    fn inverse_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        a: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, qd, v, a) = (
            self.q(q, "q")?,
            self.q(qd, "qd")?,
            self.q(v, "v")?,
            self.q(a, "a")?,
        );
        let mut tau = vec![0.0; self.robot.dof()];
        let mut ws = Workspace::new(self.robot.as_ref());
        self.robot
            .inverse_dynamics(&q, &qd, &v, &a, &mut ws, &mut tau);
        Ok(vector_out(py, tau))
    }

    /// Joint accelerations `M(q)⁻¹ (τ − C(q, q̇) q̇ − g(q))`, shape (dof,).
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, qd, tau) = (self.q(q, "q")?, self.q(qd, "qd")?, self.q(tau, "tau")?);
        let mut qdd = vec![0.0; self.robot.dof()];
        let mut ws = Workspace::new(self.robot.as_ref());
        self.robot
            .forward_dynamics(&q, &qd, &tau, &mut ws, &mut qdd);
        Ok(vector_out(py, qdd))
    }

    /// `(kinetic, potential)` energy at (q, q̇).
    fn energy(&self, q: &Bound<'_, PyAny>, qd: &Bound<'_, PyAny>) -> PyResult<(f64, f64)> {
        let (q, qd) = (self.q(q, "q")?, self.q(qd, "qd")?);
        let mut ws = Workspace::new(self.robot.as_ref());
        Ok((
            self.robot.kinetic_energy(&q, &qd, &mut ws),
            self.robot.potential_energy(&q),
        ))
    }

    /// Position of a point: the tip by default, or `at` metres along link `link` (0-based; `at`
    /// defaults to the link's length). Shape (task_dim,).
    #[pyo3(signature = (q, link=None, at=None))]
    fn fk<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        link: Option<i64>,
        at: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.q(q, "q")?;
        let (link, at) = self.point_args(py, link, at)?;
        let mut x = vec![0.0; self.robot.task_dim()];
        self.robot.point(&q, link, at, &mut x);
        Ok(vector_out(py, x))
    }

    /// Jacobian ∂p/∂q of the point named as in `fk`, shape (task_dim, dof).
    #[pyo3(signature = (q, link=None, at=None))]
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        link: Option<i64>,
        at: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = self.q(q, "q")?;
        let (link, at) = self.point_args(py, link, at)?;
        let mut j = self.mat(self.robot.task_dim(), self.robot.dof());
        self.robot.point_jacobian(&q, link, at, j.as_view_mut());
        Ok(matrix_out(py, &j))
    }

    /// Time derivative J̇(q, q̇) of that Jacobian, shape (task_dim, dof).
    #[pyo3(signature = (q, qd, link=None, at=None))]
    fn jacobian_dot<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        link: Option<i64>,
        at: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (q, qd) = (self.q(q, "q")?, self.q(qd, "qd")?);
        let (link, at) = self.point_args(py, link, at)?;
        let mut j = self.mat(self.robot.task_dim(), self.robot.dof());
        self.robot
            .point_jacobian_dot(&q, &qd, link, at, j.as_view_mut());
        Ok(matrix_out(py, &j))
    }

    /// Manipulability sqrt(det(J Jᵀ)) of the tip.
    fn manipulability(&self, q: &Bound<'_, PyAny>) -> PyResult<f64> {
        let q = self.q(q, "q")?;
        let mut ws = Workspace::new(self.robot.as_ref());
        Ok(self.robot.manipulability(&q, &mut ws))
    }

    /// Exact gradient of the manipulability in q (zeros at an exact singularity), shape (dof,).
    fn manipulability_gradient<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.q(q, "q")?;
        let mut ws = Workspace::new(self.robot.as_ref());
        let mut g = vec![0.0; self.robot.dof()];
        self.robot.manipulability_gradient(&q, &mut ws, &mut g);
        Ok(vector_out(py, g))
    }

    /// Exact gradient of det(J Jᵀ) in q (smooth through singularities), shape (dof,).
    fn det_jjt_gradient<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.q(q, "q")?;
        let mut ws = Workspace::new(self.robot.as_ref());
        let mut g = vec![0.0; self.robot.dof()];
        self.robot.det_jjt_gradient(&q, &mut ws, &mut g);
        Ok(vector_out(py, g))
    }

    fn __repr__(&self) -> String {
        format!(
            "<netrobots.{} dof={} params={}>",
            self.robot.name(),
            self.robot.dof(),
            self.robot.n_params()
        )
    }
}

/// An n-link planar revolute arm in a vertical plane (SI units; relative joint angles).
///
/// `lengths` (m, > 0), `masses` (kg, > 0), `inertias` (kg·m² about each centre of mass, ≥ 0);
/// `com`: distance of each centre of mass from its proximal joint (m; default mid-link);
/// `gravity`: magnitude (m/s², 0 for a horizontal arm); `gravity_direction`: a 2-vector.
#[pyclass(extends = RobotModel, frozen, module = "netrobots._native")]
pub struct PlanarArm;

#[pymethods]
impl PlanarArm {
    #[new]
    #[pyo3(signature = (lengths, masses, inertias, *, com=None, gravity=None, gravity_direction=None))]
    fn new(
        lengths: &Bound<'_, PyAny>,
        masses: &Bound<'_, PyAny>,
        inertias: &Bound<'_, PyAny>,
        com: Option<&Bound<'_, PyAny>>,
        gravity: Option<&Bound<'_, PyAny>>,
        gravity_direction: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyClassInitializer<Self>> {
        let gravity_direction = match gravity_direction {
            None => [0.0, -1.0],
            Some(d) => {
                let d = vector_len(d, "gravity_direction", 2)?;
                [d[0], d[1]]
            }
        };
        let params = dynamics::PlanarArmParams {
            lengths_m: vector(lengths, "lengths")?,
            masses_kg: vector(masses, "masses")?,
            inertias_kgm2: vector(inertias, "inertias")?,
            com_m: com.map(|c| vector(c, "com")).transpose()?,
            gravity_mps2: opt_scalar(gravity, "gravity", 9.8)?,
            gravity_direction,
        };
        let arm = dynamics::PlanarArm::new(params).map_err(CoreError::from)?;
        Ok(PyClassInitializer::from(RobotModel {
            robot: Box::new(arm),
        })
        .add_subclass(PlanarArm))
    }
}

fn opt_scalar(obj: Option<&Bound<'_, PyAny>>, name: &str, default: f64) -> PyResult<f64> {
    obj.map_or(Ok(default), |o| scalar(o, name))
}

fn triple(obj: Option<&Bound<'_, PyAny>>, name: &str, default: [f64; 3]) -> PyResult<[f64; 3]> {
    match obj {
        None => Ok(default),
        Some(o) => {
            let v = vector_len(o, name, 3)?;
            Ok([v[0], v[1], v[2]])
        }
    }
}

/// The PHANToM Omni's three actuated joints (Appendix B, re-derived). Units: grams, metres,
/// seconds, so torques are in mN·m and inertias in g·m².
///
/// Every argument is keyword-only; an omitted one takes the default Omni's value: l1 = l2 =
/// 0.133 m, m2 = 100 g, m3 = 107.41 g, com2 = −0.05612 m (a counterweight behind joint 2, so that
/// the gravity parameters are the 70 and 85 mN·m of (5.39)), com3 = l2/2, inertia1..3 principal
/// inertias [Ix, Iy, Iz] in g·m² with y vertical, gravity = 9.8 m/s². `Omni.appendix_b()` gives
/// the literal Appendix-B model (mid-link centres of mass).
#[pyclass(extends = RobotModel, frozen, module = "netrobots._native")]
pub struct Omni;

#[pymethods]
impl Omni {
    #[new]
    #[pyo3(signature = (*, l1=None, l2=None, m2=None, m3=None, com2=None, com3=None, inertia1=None, inertia2=None, inertia3=None, gravity=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        l1: Option<&Bound<'_, PyAny>>,
        l2: Option<&Bound<'_, PyAny>>,
        m2: Option<&Bound<'_, PyAny>>,
        m3: Option<&Bound<'_, PyAny>>,
        com2: Option<&Bound<'_, PyAny>>,
        com3: Option<&Bound<'_, PyAny>>,
        inertia1: Option<&Bound<'_, PyAny>>,
        inertia2: Option<&Bound<'_, PyAny>>,
        inertia3: Option<&Bound<'_, PyAny>>,
        gravity: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyClassInitializer<Self>> {
        let d = dynamics::OmniParams::default();
        let params = dynamics::OmniParams {
            l1_m: opt_scalar(l1, "l1", d.l1_m)?,
            l2_m: opt_scalar(l2, "l2", d.l2_m)?,
            m2_g: opt_scalar(m2, "m2", d.m2_g)?,
            m3_g: opt_scalar(m3, "m3", d.m3_g)?,
            com2_m: com2.map(|c| scalar(c, "com2")).transpose()?.or(d.com2_m),
            com3_m: com3.map(|c| scalar(c, "com3")).transpose()?.or(d.com3_m),
            inertia1_gm2: triple(inertia1, "inertia1", d.inertia1_gm2)?,
            inertia2_gm2: triple(inertia2, "inertia2", d.inertia2_gm2)?,
            inertia3_gm2: triple(inertia3, "inertia3", d.inertia3_gm2)?,
            gravity_mps2: opt_scalar(gravity, "gravity", d.gravity_mps2)?,
        };
        Self::build(params)
    }

    /// The Omni under Appendix B's literal assumptions: both centres of mass at mid-link, masses
    /// solving (5.39) as printed (m3 = 107.41 g, m2 = 23.02 g); its corrected Θ8 is 155 mN·m.
    #[staticmethod]
    fn appendix_b(py: Python<'_>) -> PyResult<Py<Omni>> {
        Py::new(py, Self::build(dynamics::OmniParams::appendix_b())?)
    }
}

impl Omni {
    fn build(params: dynamics::OmniParams) -> PyResult<PyClassInitializer<Self>> {
        let omni = dynamics::Omni::new(params).map_err(CoreError::from)?;
        Ok(PyClassInitializer::from(RobotModel {
            robot: Box::new(omni),
        })
        .add_subclass(Omni))
    }
}
