//! A planar arm whose task space is its end-effector's pose `(x, y, φ)` (issue 17 part 3; the
//! dissertation's Section 6.2 names "end-effector attitude tracking" as future work).
//!
//! [`PlanarPose`] is a [`PlanarArm`] with one more task coordinate: the absolute angle of the
//! link a point sits on, `φ_k = q_1 + … + q_{k+1}` (radians; for the tip, `φ = Σ q_i`, the
//! orientation of the last link). Everything else — `M`, `C`, `g`, `Y`, Θ, energies — is the
//! arm's, bit for bit. A point's value is `(x, y, φ_k)` (metres, metres, radians), its Jacobian
//! the arm's two rows with the row `∂φ_k/∂q = [1, …, 1, 0, …, 0]` (ones for joints `0..=k`)
//! below, and that row's `J̇` and `∂J/∂q_j` are zero (the row is constant). So the task
//! controllers of Chapters 3 and 4, written for any `m ≤ 3`, control the orientation with no
//! change: `m = 3`, and a 4-link arm keeps one degree of redundancy (`N = I − J⁺J` of rank 1)
//! for the sub-task (3.17)/(4.38).
//!
//! Units: the task vector mixes metres and radians, so a gain per task coordinate (Λ, K_J) is
//! per unit: `K_J`'s φ entry is a torque per radian (N·m/rad), its position entries forces per
//! metre (N/m); `J⁺` and `det(J Jᵀ)` mix them too (the manipulability of the pose is in m²·rad
//! units, not comparable with the position-only one).

use crate::PlanarArm;
use crate::linalg::MAX_DOF;
use crate::robot::{MatMut, Robot, Workspace};

/// A planar arm with the task `(x, y, φ)`: see the module docs.
#[derive(Debug, Clone)]
pub struct PlanarPose {
    arm: PlanarArm,
}

impl PlanarPose {
    /// The arm with its pose as the task.
    pub fn new(arm: PlanarArm) -> Self {
        Self { arm }
    }

    /// The arm itself (its position-only task).
    pub fn arm(&self) -> &PlanarArm {
        &self.arm
    }

    /// Writes the orientation row `∂φ_link/∂q` (ones for joints `0..=link`) into row 2 of `out`.
    fn orientation_row(&self, link: usize, out: &mut MatMut<'_>) {
        for j in 0..self.arm.dof() {
            out[(2, j)] = if j <= link { 1.0 } else { 0.0 };
        }
    }

    /// The arm's 2 × n matrix written by `f` into a stack buffer, copied into the first two rows
    /// of `out` (3 × n), the third row zero.
    fn position_rows(&self, out: &mut MatMut<'_>, f: impl FnOnce(MatMut<'_>)) {
        let n = self.arm.dof();
        let mut buf = [0.0; 2 * MAX_DOF];
        f(MatMut::from_slice(&mut buf[..2 * n], 2, n));
        for j in 0..n {
            out[(0, j)] = buf[2 * j];
            out[(1, j)] = buf[2 * j + 1];
            out[(2, j)] = 0.0;
        }
    }
}

impl Robot for PlanarPose {
    fn name(&self) -> &'static str {
        "PlanarPose"
    }

    fn dof(&self) -> usize {
        self.arm.dof()
    }

    /// `(x, y, φ)`.
    fn task_dim(&self) -> usize {
        3
    }

    fn link_length(&self, link: usize) -> f64 {
        self.arm.link_length(link)
    }

    fn n_params(&self) -> usize {
        self.arm.n_params()
    }

    fn param_names(&self) -> Vec<String> {
        self.arm.param_names()
    }

    fn params(&self, theta: &mut [f64]) {
        self.arm.params(theta)
    }

    fn mass_matrix(&self, q: &[f64], out: MatMut<'_>) {
        self.arm.mass_matrix(q, out)
    }

    fn coriolis(&self, q: &[f64], qd: &[f64], out: MatMut<'_>) {
        self.arm.coriolis(q, qd, out)
    }

    fn gravity(&self, q: &[f64], out: &mut [f64]) {
        self.arm.gravity(q, out)
    }

    fn potential_energy(&self, q: &[f64]) -> f64 {
        self.arm.potential_energy(q)
    }

    fn kinetic_energy(&self, q: &[f64], qd: &[f64], ws: &mut Workspace) -> f64 {
        self.arm.kinetic_energy(q, qd, ws)
    }

    fn forward_dynamics(
        &self,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
        ws: &mut Workspace,
        qdd: &mut [f64],
    ) {
        self.arm.forward_dynamics(q, qd, tau, ws, qdd)
    }

    fn regressor(&self, q: &[f64], qd: &[f64], v: &[f64], a: &[f64], out: MatMut<'_>) {
        self.arm.regressor(q, qd, v, a, out)
    }

    /// `(x, y, φ_link)`: the arm's point and the link's absolute angle, rad.
    fn point(&self, q: &[f64], link: usize, at_m: f64, out: &mut [f64]) {
        self.arm.point(q, link, at_m, &mut out[..2]);
        out[2] = q[..=link].iter().sum();
    }

    fn point_jacobian(&self, q: &[f64], link: usize, at_m: f64, mut out: MatMut<'_>) {
        self.position_rows(&mut out, |o| self.arm.point_jacobian(q, link, at_m, o));
        self.orientation_row(link, &mut out);
    }

    /// The orientation row is constant: its `J̇` row is zero.
    fn point_jacobian_dot(
        &self,
        q: &[f64],
        qd: &[f64],
        link: usize,
        at_m: f64,
        mut out: MatMut<'_>,
    ) {
        self.position_rows(&mut out, |o| {
            self.arm.point_jacobian_dot(q, qd, link, at_m, o)
        });
    }

    fn point_jacobian_partial(
        &self,
        q: &[f64],
        link: usize,
        at_m: f64,
        joint: usize,
        mut out: MatMut<'_>,
    ) {
        self.position_rows(&mut out, |o| {
            self.arm.point_jacobian_partial(q, link, at_m, joint, o)
        });
    }

    fn prepare(&self, q: &[f64], qd: &[f64], ws: &mut Workspace) {
        self.arm.prepare(q, qd, ws)
    }

    fn regressor_at(&self, ws: &Workspace, v: &[f64], a: &[f64], out: &mut [f64]) {
        self.arm.regressor_at(ws, v, a, out)
    }

    fn forward_dynamics_at(&self, ws: &mut Workspace, tau: &[f64], qdd: &mut [f64]) {
        self.arm.forward_dynamics_at(ws, tau, qdd)
    }

    fn mass_matrix_at(&self, ws: &Workspace, out: &mut [f64]) {
        self.arm.mass_matrix_at(ws, out)
    }

    /// The arm's tip kinematics at the prepared point, with `φ = Σ q` (from the prepared `q`),
    /// the orientation row of ones and its zero `J̇` row.
    fn tip_kinematics_at(
        &self,
        ws: &Workspace,
        tip: &mut [f64],
        jac: &mut [f64],
        jac_dot: Option<&mut [f64]>,
    ) {
        let n = self.arm.dof();
        let (mut j2, mut jd2) = ([0.0; 2 * MAX_DOF], [0.0; 2 * MAX_DOF]);
        let want_dot = jac_dot.is_some();
        self.arm.tip_kinematics_at(
            ws,
            &mut tip[..2],
            &mut j2[..2 * n],
            want_dot.then_some(&mut jd2[..2 * n]),
        );
        tip[2] = ws.prepared(n).0.iter().sum();
        for c in 0..n {
            jac[3 * c] = j2[2 * c];
            jac[3 * c + 1] = j2[2 * c + 1];
            jac[3 * c + 2] = 1.0;
        }
        if let Some(jd) = jac_dot {
            for c in 0..n {
                jd[3 * c] = jd2[2 * c];
                jd[3 * c + 1] = jd2[2 * c + 1];
                jd[3 * c + 2] = 0.0;
            }
        }
    }
}
