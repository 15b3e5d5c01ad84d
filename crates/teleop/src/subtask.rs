//! Null-space sub-tasks of the redundant slave (Section 4.4): the auxiliary function
//! `ψ_s = −∂f/∂q_s` of (4.38) for
//!
//! - singularity avoidance (4.39), `f = −sqrt(det(J Jᵀ))`, with the exact manipulability
//!   gradient of `netrobots_dynamics::Robot::manipulability_gradient`;
//! - joint limits (4.40) on any subset of joints;
//! - the joint-target function given after (4.40), `f = Σ (q_j − q_j*)²`;
//! - collision avoidance (4.41)–(4.43) for any set of protected points (joints or points on
//!   links) against any number of circular obstacles, `ψ = Σ_k ψ_sk`;
//!
//! and weighted sums of these. Every gradient is exact (no finite differences).
//!
//! # The singular case of (4.43)
//! (4.43) leaves `d_ko = r` "not defined" and sets the gradient to zero for `d_ko < r` (there
//! `min{0, ·}` of (4.41) is zero). Here `d_ko ≤ r` uses the `d_ko < r` branch (value and
//! gradient 0), and for `r < d_ko` the denominator `d² − r²` is floored at
//! `1e-12 (R² − r²)`, so values stay finite (no NaN, no inf) arbitrarily close to the circle.
//!
//! # Sign of (4.40) for an odd number of limited joints
//! Each factor `(1 − q/q_max)(q/q_min − 1)` of (4.40) is *negative* inside `(q_min, q_max)`
//! (for `q_min < 0 < q_max`), so the printed product has the right sign (a minimum inside the
//! box) only for an even number of limited joints — the case of Section 4.5 (two joints). This
//! crate uses `h_j = (1 − q/q_max)(1 − q/q_min) = −(1 − q/q_max)(q/q_min − 1) > 0` and
//! `f = −Π h_j`, identical to the print for an even count and correct for an odd one.

use nalgebra::DMatrix;
use netrobots_dynamics::{Robot, Workspace};

use crate::error::TeleopError;

/// A point of the arm protected by collision avoidance: `at_m` metres along link `link`
/// (0-based) from its proximal joint. The joint between links `k` and `k+1` is
/// `{ link: k, at_m: link_length(k) }`.
#[derive(Debug, Clone, PartialEq)]
pub struct ProtectedPoint {
    /// Link index, 0-based from the base.
    pub link: usize,
    /// Distance along the link from its proximal joint, metres (`0 ≤ at_m ≤ length`).
    pub at_m: f64,
}

/// A circular (spherical in 3-D) obstacle of (4.41): avoidance distance `R`, safe distance `r`.
#[derive(Debug, Clone, PartialEq)]
pub struct Obstacle {
    /// Centre `X_o` in the world (task) frame, metres (length = task dimension).
    pub center_m: Vec<f64>,
    /// Avoidance (sensing) distance `R`, metres, `R > r`.
    pub avoid_radius_m: f64,
    /// Safe distance `r`, metres, `r ≥ 0`.
    pub safe_radius_m: f64,
}

/// One limited joint of (4.40). Requires `min_rad < 0 < max_rad` (the function divides by both
/// limits and vanishes at `q = q_min`, `q = q_max`).
#[derive(Debug, Clone, PartialEq)]
pub struct JointLimit {
    /// Joint index, 0-based.
    pub joint: usize,
    /// Lower limit `q_min`, rad (< 0).
    pub min_rad: f64,
    /// Upper limit `q_max`, rad (> 0).
    pub max_rad: f64,
}

/// One target of the joint-target function after (4.40): `f = Σ c_j (q_j − q_j*)²`.
#[derive(Debug, Clone, PartialEq)]
pub struct JointTarget {
    /// Joint index, 0-based.
    pub joint: usize,
    /// Target angle `q_j*`, rad.
    pub target_rad: f64,
    /// Coefficient `c_j` (> 0; the text uses 1).
    pub coefficient: f64,
}

/// A sub-task objective `f(q)` (Section 4.4); its `ψ = −∂f/∂q` enters (4.7).
#[derive(Debug, Clone, PartialEq)]
pub enum SubTask {
    /// (4.39): `f = −sqrt(det(J Jᵀ))`, `ψ = ∂w/∂q` (increase the manipulability).
    SingularityAvoidance,
    /// (4.40) on the listed joints (see the module docs for the sign convention).
    JointLimits(Vec<JointLimit>),
    /// The joint-target function after (4.40).
    JointTargets(Vec<JointTarget>),
    /// (4.41)–(4.43): every protected point against every obstacle, summed.
    CollisionAvoidance {
        /// The protected points `X_sk`, `k ∈ Ω`.
        points: Vec<ProtectedPoint>,
        /// The obstacles.
        obstacles: Vec<Obstacle>,
    },
}

/// A sub-task with its weight in the sum `ψ_s = Σ w_k ψ_k`.
#[derive(Debug, Clone, PartialEq)]
pub struct WeightedSubTask {
    /// Weight `w_k` (finite, ≥ 0). Default use: 1.
    pub weight: f64,
    /// The objective.
    pub task: SubTask,
}

impl WeightedSubTask {
    /// Weight 1.
    pub fn unit(task: SubTask) -> Self {
        Self { weight: 1.0, task }
    }
}

/// The avoidance function (4.41) of one point–obstacle pair at squared distance `d2`.
pub fn avoidance_value(d2: f64, big_r: f64, r: f64) -> f64 {
    let (rr2, r2) = (big_r * big_r, r * r);
    if d2 >= rr2 || d2 <= r2 {
        return 0.0;
    }
    let den = (d2 - r2).max(1e-12 * (rr2 - r2));
    let u = (d2 - rr2) / den;
    u * u
}

/// The scalar factor of (4.43): `∂f_k/∂X_sk = c (X_sk − X_o)` with
/// `c = 4 (R² − r²)(d² − R²) / (d² − r²)³` for `r < d < R`, 0 otherwise (module docs).
pub fn avoidance_coefficient(d2: f64, big_r: f64, r: f64) -> f64 {
    let (rr2, r2) = (big_r * big_r, r * r);
    if d2 >= rr2 || d2 <= r2 {
        return 0.0;
    }
    let den = (d2 - r2).max(1e-12 * (rr2 - r2));
    4.0 * (rr2 - r2) * (d2 - rr2) / (den * den * den)
}

/// The derivative `dc/d(d²)` of [`avoidance_coefficient`] (with its floor: where the
/// denominator is floored it is constant), for the exact rate of (4.43).
pub fn avoidance_coefficient_slope(d2: f64, big_r: f64, r: f64) -> f64 {
    let (rr2, r2) = (big_r * big_r, r * r);
    if d2 >= rr2 || d2 <= r2 {
        return 0.0;
    }
    let floor = 1e-12 * (rr2 - r2);
    let den = (d2 - r2).max(floor);
    let den3 = den * den * den;
    let k = 4.0 * (rr2 - r2);
    if d2 - r2 >= floor {
        k / den3 - 3.0 * k * (d2 - rr2) / (den3 * den)
    } else {
        k / den3
    }
}

/// A validated set of weighted sub-tasks for one arm, with its scratch (evaluating allocates
/// nothing).
#[derive(Debug)]
pub struct SubTaskSet {
    tasks: Vec<WeightedSubTask>,
    base: Vec<f64>,
    n: usize,
    nt: usize,
    pj: DMatrix<f64>,
    pjd: DMatrix<f64>,
    pt: Vec<f64>,
    grad: Vec<f64>,
    grad_m: Vec<f64>,
    ws: Workspace,
}

impl SubTaskSet {
    /// Validates `tasks` for `robot` with its base at `base_m` (world frame). `field` prefixes
    /// the paths of validation errors.
    pub fn new(
        robot: &dyn Robot,
        base_m: &[f64],
        tasks: Vec<WeightedSubTask>,
        field: &str,
    ) -> Result<Self, TeleopError> {
        let (n, nt) = (robot.dof(), robot.task_dim());
        if base_m.len() != nt {
            return Err(TeleopError::invalid(
                format!("{field}.base_m"),
                format!("{} entries", base_m.len()),
                format!("must have the task dimension {nt}"),
            ));
        }
        for (k, wt) in tasks.iter().enumerate() {
            let f = format!("{field}.subtasks[{k}]");
            if !(wt.weight.is_finite() && wt.weight >= 0.0) {
                return Err(TeleopError::invalid(
                    format!("{f}.weight"),
                    wt.weight,
                    "must be finite and ≥ 0",
                ));
            }
            match &wt.task {
                SubTask::SingularityAvoidance => {}
                SubTask::JointLimits(lims) => {
                    for (i, l) in lims.iter().enumerate() {
                        if l.joint >= n {
                            return Err(TeleopError::invalid(
                                format!("{f}.limits[{i}].joint"),
                                l.joint,
                                format!("the arm has {n} joints"),
                            ));
                        }
                        if !(l.min_rad.is_finite()
                            && l.max_rad.is_finite()
                            && l.min_rad < 0.0
                            && l.max_rad > 0.0)
                        {
                            return Err(TeleopError::invalid(
                                format!("{f}.limits[{i}]"),
                                format!("[{}, {}]", l.min_rad, l.max_rad),
                                "(4.40) needs q_min < 0 < q_max",
                            ));
                        }
                    }
                }
                SubTask::JointTargets(ts) => {
                    for (i, t) in ts.iter().enumerate() {
                        if t.joint >= n {
                            return Err(TeleopError::invalid(
                                format!("{f}.targets[{i}].joint"),
                                t.joint,
                                format!("the arm has {n} joints"),
                            ));
                        }
                        if !(t.target_rad.is_finite()
                            && t.coefficient.is_finite()
                            && t.coefficient > 0.0)
                        {
                            return Err(TeleopError::invalid(
                                format!("{f}.targets[{i}]"),
                                format!("target {}, coefficient {}", t.target_rad, t.coefficient),
                                "target must be finite and coefficient > 0",
                            ));
                        }
                    }
                }
                SubTask::CollisionAvoidance { points, obstacles } => {
                    for (i, p) in points.iter().enumerate() {
                        if p.link >= robot.n_links() {
                            return Err(TeleopError::invalid(
                                format!("{f}.points[{i}].link"),
                                p.link,
                                format!("the arm has {} links", robot.n_links()),
                            ));
                        }
                        let len = robot.link_length(p.link);
                        if !(p.at_m.is_finite() && p.at_m >= 0.0 && p.at_m <= len * (1.0 + 1e-12)) {
                            return Err(TeleopError::invalid(
                                format!("{f}.points[{i}].at_m"),
                                p.at_m,
                                format!("must lie in [0, {len}]"),
                            ));
                        }
                    }
                    for (i, o) in obstacles.iter().enumerate() {
                        if o.center_m.len() != nt || o.center_m.iter().any(|c| !c.is_finite()) {
                            return Err(TeleopError::invalid(
                                format!("{f}.obstacles[{i}].center_m"),
                                format!("{:?}", o.center_m),
                                format!("must be {nt} finite numbers"),
                            ));
                        }
                        if !(o.safe_radius_m.is_finite()
                            && o.safe_radius_m >= 0.0
                            && o.avoid_radius_m.is_finite()
                            && o.avoid_radius_m > o.safe_radius_m)
                        {
                            return Err(TeleopError::invalid(
                                format!("{f}.obstacles[{i}]"),
                                format!("R = {}, r = {}", o.avoid_radius_m, o.safe_radius_m),
                                "needs R > r ≥ 0",
                            ));
                        }
                    }
                }
            }
        }
        Ok(Self {
            tasks,
            base: base_m.to_vec(),
            n,
            nt,
            pj: DMatrix::zeros(nt, n),
            pjd: DMatrix::zeros(nt, n),
            pt: vec![0.0; nt],
            grad: vec![0.0; n],
            grad_m: vec![0.0; n],
            ws: Workspace::new(robot),
        })
    }

    /// Whether there is any sub-task.
    pub fn is_empty(&self) -> bool {
        self.tasks.is_empty()
    }

    /// The tasks.
    pub fn tasks(&self) -> &[WeightedSubTask] {
        &self.tasks
    }

    /// `ψ_s(q) = −Σ w_k ∂f_k/∂q` (4.38) into `out` (length n).
    pub fn psi(&mut self, robot: &dyn Robot, q: &[f64], out: &mut [f64]) {
        let n = self.n;
        out[..n].fill(0.0);
        for wt in &self.tasks {
            let w = wt.weight;
            match &wt.task {
                SubTask::SingularityAvoidance => {
                    // (4.39): ψ = ∂ sqrt(det(J Jᵀ)) / ∂q, exact.
                    robot.manipulability_gradient(q, &mut self.ws, &mut self.grad);
                    for i in 0..n {
                        out[i] += w * self.grad[i];
                    }
                }
                SubTask::JointLimits(lims) => {
                    // (4.40) with h_j = (1 − q/q_max)(1 − q/q_min) (module docs):
                    // ψ_j = −∂f/∂q_j = h_j'(q_j) Π_{k≠j} h_k.
                    for (a, la) in lims.iter().enumerate() {
                        let qa = q[la.joint];
                        let dh = -(1.0 - qa / la.min_rad) / la.max_rad
                            - (1.0 - qa / la.max_rad) / la.min_rad;
                        let mut prod = 1.0;
                        for (b, lb) in lims.iter().enumerate() {
                            if b != a {
                                let qb = q[lb.joint];
                                prod *= (1.0 - qb / lb.max_rad) * (1.0 - qb / lb.min_rad);
                            }
                        }
                        out[la.joint] += w * dh * prod;
                    }
                }
                SubTask::JointTargets(ts) => {
                    for t in ts {
                        out[t.joint] -= w * 2.0 * t.coefficient * (q[t.joint] - t.target_rad);
                    }
                }
                SubTask::CollisionAvoidance { points, obstacles } => {
                    for p in points {
                        robot.point(q, p.link, p.at_m, &mut self.pt);
                        let mut jac_done = false;
                        for o in obstacles {
                            let mut d2 = 0.0;
                            for k in 0..self.nt {
                                let dx = self.base[k] + self.pt[k] - o.center_m[k];
                                d2 += dx * dx;
                            }
                            let c = avoidance_coefficient(d2, o.avoid_radius_m, o.safe_radius_m);
                            if c == 0.0 {
                                continue;
                            }
                            if !jac_done {
                                robot.point_jacobian(q, p.link, p.at_m, self.pj.as_view_mut());
                                jac_done = true;
                            }
                            // (4.42)-(4.43): ψ_k = −c (X_sk − X_o)ᵀ ∂X_sk/∂q.
                            for j in 0..n {
                                let mut s = 0.0;
                                for k in 0..self.nt {
                                    s += (self.base[k] + self.pt[k] - o.center_m[k])
                                        * self.pj[(k, j)];
                                }
                                out[j] -= w * c * s;
                            }
                        }
                    }
                }
            }
        }
    }

    /// [`SubTaskSet::psi`] into `psi` and its rate `ψ̇_s = (∂ψ_s/∂q) q̇` into `psid` (length
    /// n each): exact for joint limits, joint targets and collision avoidance; for singularity
    /// avoidance [`Robot::manipulability_gradient_at`]'s rate (exact for planar arms, a central
    /// difference of the exact gradient for other models).
    pub fn psi_and_rate(
        &mut self,
        robot: &dyn Robot,
        q: &[f64],
        qd: &[f64],
        psi: &mut [f64],
        psid: &mut [f64],
    ) {
        self.psi(robot, q, psi);
        let (n, nt) = (self.n, self.nt);
        psid[..n].fill(0.0);
        for wt in &self.tasks {
            let w = wt.weight;
            match &wt.task {
                SubTask::SingularityAvoidance => {
                    // d/dt ∂w/∂q at the prepared point (exact for planar arms).
                    robot.prepare(q, qd, &mut self.ws);
                    robot.manipulability_gradient_at(
                        &mut self.ws,
                        &mut self.grad_m,
                        Some(&mut self.grad),
                    );
                    for i in 0..n {
                        psid[i] += w * self.grad[i];
                    }
                }
                SubTask::JointLimits(lims) => {
                    // ψ_a = h_a'(q_a) Π_{b≠a} h_b, h'' = 2 / (q_min q_max):
                    // ψ̇_a = h_a'' q̇_a Π_{b≠a} h_b + h_a' Σ_{b≠a} h_b' q̇_b Π_{c≠a,b} h_c.
                    let h = |l: &JointLimit, x: f64| (1.0 - x / l.max_rad) * (1.0 - x / l.min_rad);
                    let dh = |l: &JointLimit, x: f64| {
                        -(1.0 - x / l.min_rad) / l.max_rad - (1.0 - x / l.max_rad) / l.min_rad
                    };
                    for (a, la) in lims.iter().enumerate() {
                        let qa = q[la.joint];
                        let mut prod = 1.0;
                        let mut prod_rate = 0.0;
                        for (b, lb) in lims.iter().enumerate() {
                            if b == a {
                                continue;
                            }
                            let qb = q[lb.joint];
                            // d/dt of the running product: (Π h)' = Π' h_b + Π h_b'.
                            prod_rate = prod_rate * h(lb, qb) + prod * dh(lb, qb) * qd[lb.joint];
                            prod *= h(lb, qb);
                        }
                        let d2h = 2.0 / (la.min_rad * la.max_rad);
                        psid[la.joint] += w * (d2h * qd[la.joint] * prod + dh(la, qa) * prod_rate);
                    }
                }
                SubTask::JointTargets(ts) => {
                    for t in ts {
                        psid[t.joint] -= w * 2.0 * t.coefficient * qd[t.joint];
                    }
                }
                SubTask::CollisionAvoidance { points, obstacles } => {
                    // ψ = −c(d²) J_pᵀ d with d = X_p − X_o: ψ̇ = −ċ J_pᵀ d − c (J̇_pᵀ d + J_pᵀ ḋ),
                    // ḋ = J_p q̇, ċ = c'(d²) 2 dᵀḋ.
                    for p in points {
                        robot.point(q, p.link, p.at_m, &mut self.pt);
                        let mut jac_done = false;
                        let mut dd = [0.0; netrobots_dynamics::MAX_TASK];
                        for o in obstacles {
                            let d2 = self.dist2(o);
                            let c = avoidance_coefficient(d2, o.avoid_radius_m, o.safe_radius_m);
                            if c == 0.0 {
                                continue;
                            }
                            if !jac_done {
                                robot.point_jacobian(q, p.link, p.at_m, self.pj.as_view_mut());
                                robot.point_jacobian_dot(
                                    q,
                                    qd,
                                    p.link,
                                    p.at_m,
                                    self.pjd.as_view_mut(),
                                );
                                for k in 0..nt {
                                    dd[k] = (0..n).map(|j| self.pj[(k, j)] * qd[j]).sum();
                                }
                                jac_done = true;
                            }
                            let mut d2_rate = 0.0;
                            for k in 0..nt {
                                d2_rate +=
                                    2.0 * (self.base[k] + self.pt[k] - o.center_m[k]) * dd[k];
                            }
                            let c_rate =
                                avoidance_coefficient_slope(d2, o.avoid_radius_m, o.safe_radius_m)
                                    * d2_rate;
                            for j in 0..n {
                                let (mut g, mut g_rate) = (0.0, 0.0);
                                for k in 0..nt {
                                    let dk = self.base[k] + self.pt[k] - o.center_m[k];
                                    g += dk * self.pj[(k, j)];
                                    g_rate += dk * self.pjd[(k, j)] + dd[k] * self.pj[(k, j)];
                                }
                                psid[j] -= w * (c_rate * g + c * g_rate);
                            }
                        }
                    }
                }
            }
        }
    }

    /// The weighted objective `Σ w_k f_k(q)` (for checks of the gradient; not used by the
    /// controller).
    pub fn objective(&mut self, robot: &dyn Robot, q: &[f64]) -> f64 {
        let mut f = 0.0;
        for wt in &self.tasks {
            let w = wt.weight;
            f += w * match &wt.task {
                SubTask::SingularityAvoidance => -robot.manipulability(q, &mut self.ws),
                SubTask::JointLimits(lims) => -lims
                    .iter()
                    .map(|l| (1.0 - q[l.joint] / l.max_rad) * (1.0 - q[l.joint] / l.min_rad))
                    .product::<f64>(),
                SubTask::JointTargets(ts) => ts
                    .iter()
                    .map(|t| t.coefficient * (q[t.joint] - t.target_rad).powi(2))
                    .sum(),
                SubTask::CollisionAvoidance { points, obstacles } => {
                    let mut s = 0.0;
                    for p in points {
                        robot.point(q, p.link, p.at_m, &mut self.pt);
                        for o in obstacles {
                            let d2 = self.dist2(o);
                            s += avoidance_value(d2, o.avoid_radius_m, o.safe_radius_m);
                        }
                    }
                    s
                }
            };
        }
        f
    }

    fn dist2(&self, o: &Obstacle) -> f64 {
        (0..self.nt)
            .map(|k| (self.base[k] + self.pt[k] - o.center_m[k]).powi(2))
            .sum()
    }

    /// Smallest `d_ko − r` over the protected points and obstacles of all collision-avoidance
    /// sub-tasks (`+inf` without any), metres. Negative: a point is inside a safe circle.
    pub fn min_clearance(&mut self, robot: &dyn Robot, q: &[f64]) -> f64 {
        let mut best = f64::INFINITY;
        for wt in &self.tasks {
            if let SubTask::CollisionAvoidance { points, obstacles } = &wt.task {
                for p in points {
                    robot.point(q, p.link, p.at_m, &mut self.pt);
                    for o in obstacles {
                        best = best.min(self.dist2(o).sqrt() - o.safe_radius_m);
                    }
                }
            }
        }
        best
    }
}

/// Smallest `d − r` of the given points against the obstacles for an arm with base `base_m`
/// (a measurement helper for runs *without* the avoidance sub-task, e.g. `ch4.teleop_obstacle_off`).
pub fn clearance(
    robot: &dyn Robot,
    base_m: &[f64],
    q: &[f64],
    points: &[ProtectedPoint],
    obstacles: &[Obstacle],
) -> f64 {
    let mut pt = [0.0; netrobots_dynamics::MAX_TASK];
    let nt = robot.task_dim();
    let mut best = f64::INFINITY;
    for p in points {
        robot.point(q, p.link, p.at_m, &mut pt[..nt]);
        for o in obstacles {
            let d: f64 = (0..nt)
                .map(|k| (base_m[k] + pt[k] - o.center_m[k]).powi(2))
                .sum::<f64>()
                .sqrt();
            best = best.min(d - o.safe_radius_m);
        }
    }
    best
}
