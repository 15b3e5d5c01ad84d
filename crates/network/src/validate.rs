//! Semantic validation of a [`Scenario`]: every check of docs/scenario.md, each failure a
//! [`SimError`] naming the field path and the value. The result is a [`Plan`]: the scenario
//! with its models built, gains expanded to diagonals, edges parsed and delays converted,
//! plus the warnings for assumptions the user chose to bypass.

use std::sync::Arc;

use netrobots_dde::{Delay, DelayModel};
use netrobots_dynamics::Robot;
use netrobots_experiment::check::{
    careless_warnings, finite, finite_vec, gain, non_negative, positive, recording_size, time_span,
    torque_table,
};
use netrobots_experiment::delay::channel_delay;
use netrobots_experiment::model::build_model;

use crate::graph::{Edge, Graph, GraphError};
use crate::scenario::{
    ControllerKind, EdgeSpec, HistorySpec, Law, RobotSpec, Scenario, Space, Subtask, Weights,
};
use crate::trajectory::{Sinusoids, Table};
use netrobots_experiment::error::Errors;
use netrobots_experiment::{SimError, show_vec};

/// Largest edge weight (so that the weighted Laplacian and γ stay finite).
pub const MAX_WEIGHT: f64 = 1e100;
/// Most robots in one scenario.
pub const MAX_ROBOTS: usize = 1000;

/// The sub-task of (3.17), checked.
#[derive(Debug, Clone)]
pub enum SubtaskPlan {
    /// `ψ_k = −gain (q_k − target_k)` for `(k, target_k)` in `joints`.
    JointTarget {
        /// 1/s.
        gain: f64,
        /// `(joint, target)` pairs.
        joints: Vec<(usize, f64)>,
    },
    /// `ψ = gain ∂w/∂q`.
    Manipulability {
        /// Gain.
        gain: f64,
    },
    /// `ψ = gain ∂det(JJᵀ)/∂q`.
    DetJjt {
        /// Gain.
        gain: f64,
    },
    /// `ψ = −gain W (q − center)`, W symmetric (n × n, row-major).
    Quadratic {
        /// Gain.
        gain: f64,
        /// Symmetric weights, row-major.
        w: Vec<f64>,
        /// Preferred configuration.
        center: Vec<f64>,
    },
    /// A sub-task velocity given in Rust: `ψ = gain · ψ_user(q)`.
    Custom {
        /// Gain.
        gain: f64,
        /// The user's ψ.
        psi: Arc<dyn SubtaskPsi>,
    },
}

/// A user-defined sub-task velocity ψ(q) of (3.17) (typically the negative gradient of a cost),
/// for Rust callers, given to a validated [`Plan`] with [`Plan::set_custom_subtask`].
/// Evaluated inside integration steps: it must not allocate.
pub trait SubtaskPsi: Send + Sync + std::fmt::Debug {
    /// Writes ψ(q) (length n).
    fn psi(&self, q: &[f64], out: &mut [f64]);
    /// Writes dψ/dt = (∂ψ/∂q) q̇ and returns true, or returns false to let the engine take a
    /// central difference of [`SubtaskPsi::psi`] along q̇ (the default).
    fn psi_dot(&self, q: &[f64], qd: &[f64], out: &mut [f64]) -> bool {
        let _ = (q, qd, out);
        false
    }
}

/// One robot, checked and built.
#[derive(Debug, Clone)]
pub struct RobotPlan {
    /// The plant.
    pub model: Arc<dyn Robot>,
    /// Joint or task controller.
    pub kind: ControllerKind,
    /// Joints n, task dimension m, parameters p.
    pub n: usize,
    /// Task dimension.
    pub m: usize,
    /// Number of parameters.
    pub p: usize,
    /// Initial state.
    pub q0: Vec<f64>,
    /// Initial velocity.
    pub qd0: Vec<f64>,
    /// Λ diagonal (n entries for joint, m for task).
    pub lambda: Vec<f64>,
    /// K_t diagonal (n).
    pub k_t: Vec<f64>,
    /// K_J diagonal (m; task only, empty otherwise).
    pub k_j: Vec<f64>,
    /// K_s.
    pub k_s: f64,
    /// Whether Θ̂ is integrated.
    pub adapt: bool,
    /// Γ⁻¹ diagonal (p; empty without adaptation).
    pub gamma_inv: Vec<f64>,
    /// Θ̂(0).
    pub theta0: Vec<f64>,
    /// The model's true Θ.
    pub theta_true: Vec<f64>,
    /// Controller X = task_scale × model X.
    pub task_scale: f64,
    /// ψ of (3.17).
    pub subtask: Option<SubtaskPlan>,
    /// τ_h(t) of (2.22).
    pub human: Option<Table>,
}

impl RobotPlan {
    /// Dimension of the exchanged signal (`s`: n, `r`: m).
    pub fn signal_dim(&self) -> usize {
        match self.kind {
            ControllerKind::Joint => self.n,
            ControllerKind::Task => self.m,
        }
    }
}

/// One edge `from → to` (0-based), checked.
#[derive(Debug, Clone)]
pub struct EdgePlan {
    /// The key as written (`"1->2"`).
    pub key: String,
    /// Sender j (0-based).
    pub from: usize,
    /// Receiver i (0-based).
    pub to: usize,
    /// w_ji.
    pub weight: f64,
    /// d_ji of (3.22).
    pub d: f64,
    /// `None`: no delay (read the sender's current value).
    pub delay: Option<Delay>,
}

/// A validated scenario, ready to be built into a delay system. Valid by construction: built
/// only by [`validate`] (every check naming the user's path), read through its accessors; the
/// one change it takes after, a Rust ψ for a robot's sub-task, goes through
/// [`Plan::set_custom_subtask`], which checks it as the document's subtask field is checked.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The scenario as given.
    pub(crate) scenario: Scenario,
    /// Robots.
    pub(crate) robots: Vec<RobotPlan>,
    /// Edges, sorted by receiver then sender.
    pub(crate) edges: Vec<EdgePlan>,
    /// The law.
    pub(crate) law: Law,
    /// Joint or task trajectory.
    pub(crate) space: Space,
    /// The desired trajectory.
    pub(crate) trajectory: Sinusoids,
    /// γ of Lemma A.1 for the weighted laws (2.33)/(2.36) (`None` otherwise).
    pub(crate) gamma: Option<Vec<f64>>,
    /// What a receiver reads for `t − T < 0` (the document's `history`).
    pub(crate) history: HistorySpec,
    /// Warnings (assumptions bypassed, a step that is likely too long, …).
    pub(crate) warnings: Vec<String>,
}

impl Plan {
    /// The scenario as given.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }
    /// The robots, checked and built.
    pub fn robots(&self) -> &[RobotPlan] {
        &self.robots
    }
    /// The edges, sorted by receiver then sender.
    pub fn edges(&self) -> &[EdgePlan] {
        &self.edges
    }
    /// The coupling law.
    pub fn law(&self) -> Law {
        self.law
    }
    /// Joint or task trajectory.
    pub fn space(&self) -> Space {
        self.space
    }
    /// The desired trajectory.
    pub fn trajectory(&self) -> &Sinusoids {
        &self.trajectory
    }
    /// γ of Lemma A.1 for the weighted laws (2.33)/(2.36) (`None` otherwise).
    pub fn gamma(&self) -> Option<&[f64]> {
        self.gamma.as_deref()
    }
    /// What a receiver reads for `t − T < 0`.
    pub fn history(&self) -> HistorySpec {
        self.history
    }
    /// Validation warnings.
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Gives robot `robot` (0-based) the sub-task velocity `gain · ψ(q)` of (3.17) computed
    /// by Rust code: as the document's `robots.<i>.controller.subtask`, only a task-space
    /// controller takes one (the gain must be finite).
    pub fn set_custom_subtask(
        &mut self,
        robot: usize,
        gain: f64,
        psi: Arc<dyn SubtaskPsi>,
    ) -> Result<(), SimError> {
        let path = format!("robots.{robot}.controller.subtask");
        let n = self.robots.len();
        let Some(r) = self.robots.get_mut(robot) else {
            return Err(SimError::invalid(
                path,
                robot,
                format!("the scenario has {n} robots"),
            ));
        };
        if r.kind != ControllerKind::Task {
            return Err(SimError::invalid(
                path,
                "(custom)",
                "only task controllers of redundant arms take a subtask",
            ));
        }
        let gain = finite(&format!("{path}.gain"), gain)?;
        r.subtask = Some(SubtaskPlan::Custom { gain, psi });
        Ok(())
    }

    /// Whether any edge has a delay.
    pub fn has_delays(&self) -> bool {
        self.edges.iter().any(|e| e.delay.is_some())
    }
    /// Whether any robot has a human torque.
    pub fn has_human(&self) -> bool {
        self.robots.iter().any(|r| r.human.is_some())
    }
}

fn parse_edge_key(key: &str, n: usize) -> Result<(usize, usize), SimError> {
    let path = format!("edges.{key}");
    let bad = |why: String| SimError::invalid(path.clone(), format!("{key:?}"), why);
    let Some((a, b)) = key.split_once("->") else {
        return Err(bad(
            "an edge is named \"j->i\" (agent i receives agent j's output)".into(),
        ));
    };
    let (Ok(j), Ok(i)) = (a.trim().parse::<usize>(), b.trim().parse::<usize>()) else {
        return Err(bad("agents are numbered 1, 2, … in edge names".into()));
    };
    if j == 0 || i == 0 || j > n || i > n {
        return Err(bad(format!("agents are numbered 1 to {n}")));
    }
    if i == j {
        return Err(bad("a self-loop carries no information".into()));
    }
    Ok((j - 1, i - 1))
}

fn graph_error(e: GraphError) -> SimError {
    match e {
        GraphError::Invalid {
            field,
            value,
            reason,
        } => SimError::Invalid {
            path: field,
            value,
            reason,
        },
        GraphError::NotStronglyConnected { from, to } => SimError::invalid(
            "edges",
            format!("agent {} cannot reach agent {}", from + 1, to + 1),
            "the graph must be strongly connected",
        ),
    }
}

/// Validates a scenario into a [`Plan`].
pub fn validate(sc: &Scenario) -> Result<Plan, SimError> {
    let mut warnings = Vec::new();
    let steps = time_span(sc.t_final, sc.dt, sc.record_every)?;
    if sc.divergence_limit.is_nan() || sc.divergence_limit <= 0.0 {
        return Err(SimError::invalid(
            "divergence_limit",
            sc.divergence_limit,
            "must be positive",
        ));
    }
    non_negative("transient", sc.transient)?;
    let law = sc.coupling.law;
    let space = sc.trajectory.space;

    let nr = sc.robots.len();
    if nr == 0 {
        return Err(SimError::invalid(
            "robots",
            "[]",
            "a scenario needs at least one robot",
        ));
    }
    if nr > MAX_ROBOTS {
        return Err(SimError::invalid(
            "robots",
            format!("{nr} robots"),
            format!("at most {MAX_ROBOTS}"),
        ));
    }

    // Trajectory.
    let dim = sc.trajectory.offset.len();
    if dim == 0 {
        return Err(SimError::invalid(
            "trajectory.offset",
            "[]",
            "must not be empty",
        ));
    }
    finite_vec(
        "trajectory.offset",
        &sc.trajectory.offset,
        dim,
        "the trajectory's dimension",
    )?;
    // Robots, the trajectory and the edges do not depend on each other: all are checked, and
    // every wrong field of them is reported at once.
    let mut errors = Errors::default();
    let robots: Vec<RobotPlan> = sc
        .robots
        .iter()
        .enumerate()
        .filter_map(|(i, r)| errors.keep(check_robot(i, r, sc, &mut warnings)))
        .collect();
    let trajectory = errors.keep(check_trajectory(sc));
    let mut edges: Vec<EdgePlan> = sc
        .edges
        .iter()
        .filter_map(|(key, e)| errors.keep(check_edge(key, e, sc, &mut warnings)))
        .collect();
    errors.finish()?;
    let trajectory = trajectory.expect("checked");
    edges.sort_by_key(|e| (e.to, e.from));

    // The graph.
    let mut gamma = None;
    if law != Law::None && nr > 1 {
        let graph = Graph::from_edges(
            nr,
            edges.iter().map(|e| Edge {
                from: e.from,
                to: e.to,
                weight: if law.weighted() { e.weight } else { 1.0 },
            }),
        )
        .map_err(graph_error)?;
        if edges.is_empty() {
            return Err(SimError::invalid(
                "edges",
                "{}",
                format!("coupling law {} needs a communication graph", law.as_str()),
            ));
        }
        graph.check_strongly_connected().map_err(graph_error)?;
        if law.needs_balanced() && !graph.is_balanced() {
            let mut din = vec![0usize; nr];
            let mut dout = vec![0usize; nr];
            for e in &edges {
                din[e.to] += 1;
                dout[e.from] += 1;
            }
            let k = (0..nr).find(|&k| din[k] != dout[k]).unwrap_or(0);
            let what = format!(
                "agent {}: in-degree {}, out-degree {}",
                k + 1,
                din[k],
                dout[k]
            );
            if sc.coupling.allow_unbalanced {
                warnings.push(format!(
                    "the graph is not balanced ({what}); law {} assumes a balanced graph, running anyway (coupling.allow_unbalanced): the storage function need not decrease",
                    law.as_str()
                ));
            } else {
                return Err(SimError::invalid(
                    "edges",
                    what,
                    format!(
                        "coupling law {} assumes a balanced graph; use 2.33/2.36 or set coupling.allow_unbalanced = true",
                        law.as_str()
                    ),
                ));
            }
        }
        if law.weighted() {
            gamma = Some(
                graph
                    .left_null_vector()
                    .map_err(graph_error)?
                    .iter()
                    .copied()
                    .collect(),
            );
        }
        if robots.iter().any(|r| r.k_s != robots[0].k_s) {
            warnings
                .push("the robots' K_s differ: the theorems assume one synchronizing gain".into());
        }
    }
    let any_delay = edges.iter().any(|e| e.delay.is_some());
    match law {
        Law::L2_14 | Law::L2_33 if any_delay => warnings.push(format!(
            "law {} is the delay-free law; with delays on the edges it reads the delayed outputs as {} does",
            law.as_str(),
            if law == Law::L2_14 { "(2.20)" } else { "(2.36)" }
        )),
        Law::L3_15 if edges.iter().any(|e| e.delay.as_ref().is_some_and(|d| d.max_rate() > 0.0)) => warnings.push(
            "law 3.15 under time-varying delays: no theorem covers it (Theorem 3.2 needs law 3.22)".into(),
        ),
        _ => {}
    }

    // Recording size.
    let state_per: usize = robots
        .iter()
        .map(|r| 2 * r.n + if r.adapt { r.p } else { 0 } + 1)
        .sum();
    let chan_per: usize = robots.iter().map(|r| r.signal_dim() + 1).sum::<usize>() + 1;
    let extras: usize = robots.iter().map(|r| r.n + r.m).sum::<usize>() + 1;
    recording_size(
        steps / sc.record_every as f64 + 2.0,
        state_per + chan_per + extras,
        sc.record_every,
    )?;

    // Legal but almost certainly a mistake (issue 18): said, not refused.
    let delays: Vec<(String, f64)> = edges
        .iter()
        .filter_map(|e| {
            let d = e.delay.as_ref()?;
            Some((format!("edges.{}.delay", e.key), d.max_delay_secs()))
        })
        .collect();
    warnings.extend(careless_warnings(
        sc.t_final,
        sc.dt,
        sc.record_every,
        &delays,
    ));
    if sc.transient >= sc.t_final {
        warnings.push(format!(
            "transient = {} s is not shorter than t_final = {} s: the *_after_transient metrics \
             read the last sample only",
            sc.transient, sc.t_final
        ));
    }

    let mut plan = Plan {
        scenario: sc.clone(),
        robots,
        edges,
        law,
        space,
        trajectory,
        gamma,
        history: sc.history,
        warnings,
    };
    stiffness_warning(&mut plan, sc.dt);
    Ok(plan)
}

/// `robots.<i>`: its model, initial state, controller gains, sub-task and human torque, checked
/// against the trajectory's space and the coupling law.
fn check_robot(
    i: usize,
    r: &RobotSpec,
    sc: &Scenario,
    warnings: &mut Vec<String>,
) -> Result<RobotPlan, SimError> {
    let (law, space) = (sc.coupling.law, sc.trajectory.space);
    let dim = sc.trajectory.offset.len();
    let pre = format!("robots.{i}");
    let model = build_model(i, &r.model)?;
    let (n, m, p) = (model.dof(), model.task_dim(), model.n_params());
    let q0 = r.q0.clone().unwrap_or_else(|| vec![0.0; n]);
    finite_vec(&format!("{pre}.q0"), &q0, n, "one per joint")?;
    let qd0 = r.qd0.clone().unwrap_or_else(|| vec![0.0; n]);
    finite_vec(&format!("{pre}.qd0"), &qd0, n, "one per joint")?;
    let c = &r.controller;
    let cp = format!("{pre}.controller");
    let want = match space {
        Space::Joint => ControllerKind::Joint,
        Space::Task => ControllerKind::Task,
    };
    if c.kind != want {
        return Err(SimError::invalid(
            format!("{cp}.kind"),
            format!("{:?}", c.kind).to_lowercase(),
            format!(
                "the trajectory is in {} space, so every controller must be \"{}\"",
                if space == Space::Joint {
                    "joint"
                } else {
                    "task"
                },
                if space == Space::Joint {
                    "joint"
                } else {
                    "task"
                }
            ),
        ));
    }
    if (law.joint_space() && c.kind != ControllerKind::Joint)
        || (law.task_space() && c.kind != ControllerKind::Task)
    {
        return Err(SimError::invalid(
            format!("{cp}.kind"),
            format!("{:?}", c.kind).to_lowercase(),
            format!(
                "coupling law {} needs {} controllers",
                law.as_str(),
                if law.task_space() { "task" } else { "joint" }
            ),
        ));
    }
    if c.kind == ControllerKind::Task && n < m {
        return Err(SimError::invalid(
            format!("{cp}.kind"),
            "task",
            format!(
                "a task controller needs at least as many joints ({n}) as task coordinates ({m})"
            ),
        ));
    }
    let sig = match c.kind {
        ControllerKind::Joint => n,
        ControllerKind::Task => m,
    };
    if dim != sig {
        return Err(SimError::invalid(
            "trajectory.offset",
            show_vec(&sc.trajectory.offset),
            format!(
                "has {dim} entries but robot {i} has {} {sig}",
                if c.kind == ControllerKind::Joint {
                    "DOF"
                } else {
                    "task dimension"
                }
            ),
        ));
    }
    let lambda = gain(
        &format!("{cp}.Lambda"),
        &c.lambda,
        sig,
        if c.kind == ControllerKind::Joint {
            "one per joint"
        } else {
            "one per task coordinate"
        },
        true,
    )?;
    let k_t = gain(&format!("{cp}.K_t"), &c.k_t, n, "one per joint", true)?;
    let k_j = match (c.kind, &c.k_j) {
        (ControllerKind::Task, Some(g)) => {
            gain(&format!("{cp}.K_J"), g, m, "one per task coordinate", true)?
        }
        (ControllerKind::Task, None) => {
            return Err(SimError::invalid(
                format!("{cp}.K_J"),
                "(missing)",
                "a task controller needs K_J",
            ));
        }
        (ControllerKind::Joint, Some(g)) => {
            return Err(SimError::invalid(
                format!("{cp}.K_J"),
                show_vec(g.entries()),
                "only task controllers take K_J",
            ));
        }
        (ControllerKind::Joint, None) => Vec::new(),
    };
    let k_s = non_negative(&format!("{cp}.K_s"), c.k_s)?;
    let mut theta_true = vec![0.0; p];
    model.params(&mut theta_true);
    let theta0 = c.theta0.clone().unwrap_or_else(|| theta_true.clone());
    finite_vec(
        &format!("{cp}.theta0"),
        &theta0,
        p,
        "one per model parameter",
    )?;
    let gamma_inv = match (&c.gamma_inv, c.adapt) {
        (Some(g), _) => gain(
            &format!("{cp}.Gamma_inv"),
            g,
            p,
            "one per model parameter",
            true,
        )?,
        (None, true) => {
            return Err(SimError::invalid(
                format!("{cp}.Gamma_inv"),
                "(missing)",
                "adapt = true needs the adaptation gain Gamma_inv (ERRATA 6: Θ̂' = −Γ⁻¹ Yᵀ s)",
            ));
        }
        (None, false) => Vec::new(),
    };
    if !c.adapt
        && theta0
            .iter()
            .zip(&theta_true)
            .any(|(a, b)| (a - b).abs() > 1e-12 * b.abs().max(1.0))
    {
        warnings.push(format!(
            "robot {i}: adapt = false with theta0 different from the model's Θ: the storage function need not decrease"
        ));
    }
    let task_scale = positive(&format!("{cp}.task_scale"), c.task_scale)?;
    if c.kind == ControllerKind::Joint && task_scale != 1.0 {
        return Err(SimError::invalid(
            format!("{cp}.task_scale"),
            task_scale,
            "only task controllers take task_scale",
        ));
    }
    let subtask = match &c.subtask {
        None => None,
        Some(st) => {
            let sp = format!("{cp}.subtask");
            if c.kind != ControllerKind::Task {
                return Err(SimError::invalid(
                    sp,
                    "(given)",
                    "only task controllers of redundant arms take a subtask",
                ));
            }
            if n <= m {
                warnings.push(format!(
                    "robot {i}: a subtask on a non-redundant arm (n = {n}, m = {m}) has no effect"
                ));
            }
            Some(match st {
                Subtask::JointTarget {
                    gain,
                    joints,
                    target,
                } => {
                    finite(&format!("{sp}.gain"), *gain)?;
                    finite_vec(
                        &format!("{sp}.target"),
                        target,
                        joints.len(),
                        "one per entry of joints",
                    )?;
                    let mut pairs = Vec::new();
                    for (k, &j) in joints.iter().enumerate() {
                        if j >= n {
                            return Err(SimError::invalid(
                                format!("{sp}.joints.{k}"),
                                j,
                                format!("joint indices are 0-based and below the DOF {n}"),
                            ));
                        }
                        pairs.push((j, target[k]));
                    }
                    SubtaskPlan::JointTarget {
                        gain: *gain,
                        joints: pairs,
                    }
                }
                Subtask::Manipulability { gain } => SubtaskPlan::Manipulability {
                    gain: finite(&format!("{sp}.gain"), *gain)?,
                },
                Subtask::DetJjt { gain } => SubtaskPlan::DetJjt {
                    gain: finite(&format!("{sp}.gain"), *gain)?,
                },
                Subtask::Quadratic {
                    gain,
                    weights,
                    center,
                } => {
                    let gain = finite(&format!("{sp}.gain"), *gain)?;
                    finite_vec(&format!("{sp}.center"), center, n, "one per joint")?;
                    let wp = format!("{sp}.weights");
                    let mut w = vec![0.0; n * n];
                    match weights {
                        Weights::Scalar(c) => {
                            finite(&wp, *c)?;
                            (0..n).for_each(|k| w[k * n + k] = *c);
                        }
                        Weights::Diagonal(d) => {
                            finite_vec(&wp, d, n, "one per joint (or a number, or n rows)")?;
                            (0..n).for_each(|k| w[k * n + k] = d[k]);
                        }
                        Weights::Matrix(rows) => {
                            if rows.len() != n {
                                return Err(SimError::invalid(
                                    wp,
                                    format!("{} rows", rows.len()),
                                    format!("a full weight matrix has {n} rows of {n}"),
                                ));
                            }
                            for (a, row) in rows.iter().enumerate() {
                                finite_vec(&format!("{wp}.{a}"), row, n, "one per joint")?;
                            }
                            for a in 0..n {
                                for b in 0..n {
                                    w[a * n + b] = 0.5 * (rows[a][b] + rows[b][a]);
                                }
                            }
                        }
                    }
                    SubtaskPlan::Quadratic {
                        gain,
                        w,
                        center: center.clone(),
                    }
                }
            })
        }
    };
    let human = match &r.human {
        None => None,
        Some(h) => {
            let p = format!("{pre}.human");
            torque_table(&p, h, n)?;
            // Checked just above, naming the fields: the table cannot refuse it.
            Some(
                Table::new(h.times.clone(), h.values.clone())
                    .map_err(|e| SimError::invalid(p, "(table)", e.to_string()))?,
            )
        }
    };
    Ok(RobotPlan {
        model,
        kind: c.kind,
        n,
        m,
        p,
        q0,
        qd0,
        lambda,
        k_t,
        k_j,
        k_s,
        adapt: c.adapt,
        gamma_inv,
        theta0,
        theta_true,
        task_scale,
        subtask,
        human,
    })
}

/// `trajectory.terms`: one amplitude, angular frequency and phase per dimension each.
fn check_trajectory(sc: &Scenario) -> Result<Sinusoids, SimError> {
    let dim = sc.trajectory.offset.len();
    let mut terms = Vec::new();
    for (k, t) in sc.trajectory.terms.iter().enumerate() {
        let p = format!("trajectory.terms.{k}");
        finite_vec(
            &format!("{p}.amplitude"),
            &t.amplitude,
            dim,
            "the trajectory's dimension",
        )?;
        finite_vec(
            &format!("{p}.omega"),
            &t.omega,
            dim,
            "the trajectory's dimension",
        )?;
        let phase = match &t.phase {
            Some(ph) => {
                finite_vec(&format!("{p}.phase"), ph, dim, "the trajectory's dimension")?;
                ph.clone()
            }
            None => vec![0.0; dim],
        };
        terms.push((t.amplitude.clone(), t.omega.clone(), phase));
    }
    let trajectory = Sinusoids {
        offset: sc.trajectory.offset.clone(),
        terms,
    };
    Ok(trajectory)
}

/// `edges.<key>`: its agents, weight, `d` and delay (the one delay rule; (3.21) for (3.22)).
fn check_edge(
    key: &str,
    e: &EdgeSpec,
    sc: &Scenario,
    warnings: &mut Vec<String>,
) -> Result<EdgePlan, SimError> {
    let (law, nr) = (sc.coupling.law, sc.robots.len());
    let (from, to) = parse_edge_key(key, nr)?;
    let ep = format!("edges.{key}");
    let weight = positive(&format!("{ep}.weight"), e.weight)?;
    if weight > MAX_WEIGHT {
        return Err(SimError::invalid(
            format!("{ep}.weight"),
            weight,
            format!("must be at most {MAX_WEIGHT:e} (the Laplacian must stay finite)"),
        ));
    }
    let d = finite(&format!("{ep}.d"), e.d)?;
    let delay = channel_delay(&format!("{ep}.delay"), &e.delay, sc.dt)?;
    if let Some(dl) = &delay {
        let rate = dl.max_rate();
        if law == Law::L3_22 {
            let bound = 1.0 - rate;
            if d * d > bound * (1.0 + 1e-12) {
                let msg = format!("(3.21) needs d² ≤ 1 − max dT/dt = {bound}");
                if sc.coupling.allow_d_violation {
                    warnings.push(format!(
                        "edges.{key}.d = {d}: {msg}; running anyway (coupling.allow_d_violation)"
                    ));
                } else {
                    return Err(SimError::invalid(
                        format!("{ep}.d"),
                        d,
                        format!("{msg}; set coupling.allow_d_violation = true to run anyway"),
                    ));
                }
            }
        }
    }
    if law == Law::L3_22 && d == 0.0 {
        return Err(SimError::invalid(
            format!("{ep}.d"),
            d,
            "(3.22) needs d_ji > 0",
        ));
    }
    Ok(EdgePlan {
        key: key.to_owned(),
        from,
        to,
        weight,
        d,
        delay,
    })
}

/// Largest generalized eigenvalue of `B v = λ M v` (M symmetric positive definite), i.e.
/// the fastest decay rate of `M ṡ = −B s`; infinite when M cannot be factored.
fn fastest_rate(m: &nalgebra::DMatrix<f64>, b: &nalgebra::DMatrix<f64>) -> f64 {
    let Some(ch) = m.clone().cholesky() else {
        return f64::INFINITY;
    };
    let l = ch.l();
    let Some(linv) = l.clone().try_inverse() else {
        return f64::INFINITY;
    };
    let c = &linv * b * linv.transpose();
    let c = 0.5 * (&c + c.transpose());
    if c.iter().any(|x| !x.is_finite()) {
        return f64::INFINITY;
    }
    c.symmetric_eigen()
        .eigenvalues
        .iter()
        .copied()
        .fold(0.0, f64::max)
}

/// Warns when the fixed RK4 step is likely too long for the network's fastest mode: per
/// robot, the largest eigenvalue of `M⁻¹ (K_t + K_s Σ_j w_ji · I)` (joint) or
/// `M⁻¹ (K_t + K_s Σ_j w_ji · JᵀJ)` (task: the coupling acts through `Jᵀ … J`), at `q0` and
/// at the stretched configuration, against `max Λ`. RK4 is stable on the negative real axis
/// up to `h λ ≈ 2.785`; above `h λ = 1` it is inaccurate. (Section 2.5's network: about
/// 1.9e3 1/s from robot 4, as SCENARIOS.md estimates.)
fn stiffness_warning(plan: &mut Plan, dt: f64) {
    let mut worst = (0.0_f64, 0usize);
    for (i, r) in plan.robots.iter().enumerate() {
        let w_in: f64 = plan
            .edges
            .iter()
            .filter(|e| e.to == i)
            .map(|e| match plan.law {
                Law::None => 0.0,
                Law::L2_33 | Law::L2_36 => e.weight,
                Law::L3_22 => 0.5 * e.d * e.d + 0.5,
                _ => 1.0,
            })
            .sum();
        let mut mm = nalgebra::DMatrix::zeros(r.n, r.n);
        let mut jj = nalgebra::DMatrix::zeros(r.m, r.n);
        for q in [r.q0.clone(), vec![0.0; r.n]] {
            r.model.mass_matrix(&q, mm.as_view_mut());
            let mut b =
                nalgebra::DMatrix::from_diagonal(&nalgebra::DVector::from_vec(r.k_t.clone()));
            match r.kind {
                ControllerKind::Joint => {
                    for d in 0..r.n {
                        b[(d, d)] += r.k_s * w_in;
                    }
                }
                ControllerKind::Task => {
                    r.model.jacobian(&q, jj.as_view_mut());
                    let c = r.task_scale * r.task_scale * r.k_s * w_in;
                    b += c * jj.transpose() * &jj;
                }
            }
            let lam = r.lambda.iter().copied().fold(0.0, f64::max);
            let rate = fastest_rate(&mm, &b).max(lam);
            if rate > worst.0 {
                worst = (rate, i);
            }
        }
    }
    let (rate, i) = worst;
    if rate * dt > 1.0 {
        plan.warnings.push(format!(
            "dt = {dt} s is likely too large: the fastest mode is about {rate:.3e} 1/s (robot {i}), so h·λ ≈ {:.2} (RK4 is inaccurate above 1 and unstable above 2.8); use dt ≤ {:.2e} s",
            rate * dt,
            1.0 / rate
        ));
    }
}
