//! Only some robots know the trajectory (issue 17; the dissertation's Section 6.1: "only a
//! subset of the robots in the network can receive the desired trajectory, and signals of the
//! desired trajectory are probably subjected to time delays").
//!
//! The `[reference]` table makes the desired trajectory a node of the graph with edges to the
//! *informed* robots only, each through its own delay `T_i0(t)` (any delay of the format,
//! checked like an edge's: [`netrobots_experiment::delay::channel_delay`]). Every robot keeps
//! the Slotine–Li controller (2.3)–(2.6) and the coupling of its law ((2.14), (2.20), (2.33) or
//! (2.36), on `s_j` as in the dissertation) but tracks *its own reference* `ρ_i` in place of
//! `q_d`:
//!
//! - informed robot i: what the reference node sent `T_i0` ago,
//!   `ρ_i = q_d(t − T_i0)`, `ρ̇_i = q̇_d(t − T_i0)`, `ρ̈_i = q̈_d(t − T_i0)` (the generator is
//!   defined at all times, so before `T_i0` has passed it reads `q_d` at a negative time);
//!   without a delay it reads `q_d(t)` itself, through the same code as the dissertation's
//!   runs, so a table informing every robot without delay runs bit-identically to no table;
//! - uninformed robot i (no tracking term: it never sees `q_d`): the weighted mean of the
//!   positions its neighbours sent,
//!   `ρ_i = Σ_{j→i} c_ji q_j(t − T_ji)`, `ρ̇_i = Σ c_ji q̇_j(t − T_ji)`,
//!   `ρ̈_i = Σ c_ji q̈_j(t − T_ji)`, `c_ji = w_ji / Σ_{k→i} w_ki` (`w = 1` for the unweighted
//!   laws (2.14)/(2.20)). Each sender's `(q_j, q̇_j)` is a state channel read through the edge's
//!   delay; `q̈_j(t − T_ji)` is the time derivative of the stored interpolant of `q̇_j` (a cubic
//!   per step, [`netrobots_dde::Delayed::read_rate_into`]). A delay-free edge could give only
//!   the current `q̈_j`, which the right-hand side computes after `ρ̈_i` is needed (an
//!   algebraic loop): every edge into an uninformed robot must carry a delay.
//!
//! Then with `q̃ = q − ρ_i` (2.3)–(2.6) read `v = ρ̇_i − Λ q̃`, `a = ρ̈_i − Λ (q̇ − ρ̇_i)`,
//! `s = q̇ − v`, `u = Y(q, q̇, v, a) Θ̂ − K_t s + τ_s`, `Θ̂' = −Γ⁻¹ Yᵀ s`.
//!
//! # What follows, and what does not
//! The closed loop of each robot is the dissertation's: `M ṡ + C s + K_t s = Y Θ̃ + τ_s`
//! whenever `a = v̇`, i.e. `ρ̇_i = dρ_i/dt` and `ρ̈_i = dρ̇_i/dt` — true for constant delays
//! (up to the interpolant's derivative, `O(dt³)`), not for time-varying ones (the received
//! `q̇_j(t − T)` lacks the factor `1 − Ṫ`). Then `V_i = ½ (sᵀMs + 2 q̃ᵀΛK_t q̃ + Θ̃ᵀΓΘ̃)` with
//! `q̃` against `ρ_i` has `V̇_i = −q̃̇ᵀK_t q̃̇ − q̃ᵀΛK_tΛq̃ + sᵀτ_s` whatever `ρ_i` is (the
//! computation of (2.15)), so Theorem 2.2's/2.6's sums (the storage `2.21` / `2.34-delayed`
//! recorded here, `q̃` against each robot's own `ρ_i`) stay nonincreasing and every
//! `q_i − ρ_i → 0`. This is this module's derivation, not a theorem of the dissertation or of
//! a paper: the runs measure it. It says nothing of `q_i − q_d(t)` directly: in the limit the
//! positions solve `q_i = q_d(t − T_i0)` (informed) and `q_i = Σ c_ji q_j(t − T_ji)`
//! (uninformed), so with no delays every robot tracks `q_d` (row-stochastic weights), and with
//! delays a robot lags `q_d` by the delays along its paths from the reference, a tracking error
//! of order `|q̇_d| T` (for a chain reference → 1 → 2: `q_2 → q_d(t − T_10 − T_12)`).
//!
//! Refused with a reference table: task space (Chapter 3), `history = "constant_state"` (its
//! past is built on `q_d`), human torques ((2.24)/(2.30) measure against `q_d`), and an
//! uninformed robot without a coupling law or with an incoming edge without delay.

use netrobots_dde::{ChannelId, Delay, DelayModel, Delayed, History, Layout, ReaderId};
use netrobots_experiment::SimError;
use netrobots_experiment::delay::channel_delay;

use crate::network::Agent;
use crate::scenario::{DelaySpec, HistorySpec, Law, Scenario, Space};
use crate::trajectory::Sinusoids;
use crate::validate::{EdgePlan, RobotPlan};

/// What a robot receives of the reference.
#[derive(Debug, Clone)]
pub enum Role {
    /// It receives `q_d` through this delay (`None`: undelayed, the dissertation's case).
    Informed(Option<Delay>),
    /// It does not: it follows its neighbours' positions.
    Uninformed,
}

/// The checked `[reference]` table: each robot's [`Role`].
#[derive(Debug, Clone)]
pub struct LeaderPlan {
    roles: Vec<Role>,
}

impl LeaderPlan {
    /// Robot `i`'s role (agent `i + 1`).
    pub fn role(&self, i: usize) -> &Role {
        &self.roles[i]
    }

    /// Whether robot `i` receives the reference.
    pub fn informed(&self, i: usize) -> bool {
        matches!(self.roles[i], Role::Informed(_))
    }

    /// Whether robot `i` computes its own reference (a delayed `q_d`, or its neighbours'),
    /// rather than reading the shared `q_d(t)`.
    pub fn own_reference(&self, i: usize) -> bool {
        !matches!(self.roles[i], Role::Informed(None))
    }
}

/// Checks the scenario's `[reference]` table (if any) against the checked robots and edges
/// (sorted by receiver) and the law: errors name the user's path (`reference.informed.2`,
/// `reference.delays.0.value`, `edges.1->2.delay`, …).
pub(crate) fn check(
    sc: &Scenario,
    robots: &[RobotPlan],
    edges: &[EdgePlan],
    law: Law,
) -> Result<Option<LeaderPlan>, SimError> {
    let Some(spec) = &sc.reference else {
        return Ok(None);
    };
    if sc.trajectory.space != Space::Joint {
        return Err(SimError::invalid(
            "reference",
            "trajectory.space = \"task\"",
            "a reference table is for joint space (Chapter 2's controllers) only",
        ));
    }
    if sc.history == HistorySpec::ConstantState {
        return Err(SimError::invalid(
            "history",
            "\"constant_state\"",
            "with a [reference] table the past is \"initial_state\" or \"zero\" (constant_state \
             builds every robot's past on q_d)",
        ));
    }
    if let Some(i) = robots.iter().position(|r| r.human.is_some()) {
        return Err(SimError::invalid(
            format!("robots.{i}.human"),
            "a human torque",
            "not with a [reference] table ((2.24)/(2.30) measure against q_d)",
        ));
    }
    let nr = robots.len();
    if spec.informed.is_empty() {
        return Err(SimError::invalid(
            "reference.informed",
            "[]",
            "at least one robot must receive the trajectory",
        ));
    }
    let mut slot = vec![None; nr];
    for (k, &a) in spec.informed.iter().enumerate() {
        let path = format!("reference.informed.{k}");
        if a == 0 || a > nr {
            return Err(SimError::invalid(
                path,
                a,
                format!("an agent number from 1 to {nr} (as in the edge keys \"j->i\")"),
            ));
        }
        if slot[a - 1].is_some() {
            return Err(SimError::invalid(path, a, "listed twice"));
        }
        slot[a - 1] = Some(k);
    }
    let delays: Vec<Option<Delay>> = match &spec.delays {
        None => {
            let d = channel_delay("reference.delay", &spec.delay, sc.dt)?;
            vec![d; spec.informed.len()]
        }
        Some(list) => {
            if spec.delay != DelaySpec::None {
                return Err(SimError::invalid(
                    "reference.delays",
                    format!("{} delays", list.len()),
                    "give either reference.delay (every informed robot) or reference.delays \
                     (one per informed robot), not both",
                ));
            }
            if list.len() != spec.informed.len() {
                return Err(SimError::invalid(
                    "reference.delays",
                    format!("{} delays", list.len()),
                    format!(
                        "one per informed robot: reference.informed has {}",
                        spec.informed.len()
                    ),
                ));
            }
            list.iter()
                .enumerate()
                .map(|(k, d)| channel_delay(&format!("reference.delays.{k}"), d, sc.dt))
                .collect::<Result<_, _>>()?
        }
    };
    let roles: Vec<Role> = slot
        .iter()
        .map(|s| match s {
            Some(k) => Role::Informed(delays[*k].clone()),
            None => Role::Uninformed,
        })
        .collect();
    for (i, _) in roles
        .iter()
        .enumerate()
        .filter(|(_, r)| matches!(r, Role::Uninformed))
    {
        if !law.joint_space() {
            return Err(SimError::invalid(
                "coupling.law",
                law.as_str(),
                format!(
                    "agent {} is not informed and can follow only through a joint-space \
                     coupling law (2.14, 2.20, 2.33, 2.36)",
                    i + 1
                ),
            ));
        }
        let mut incoming = edges.iter().filter(|e| e.to == i).peekable();
        if incoming.peek().is_none() {
            return Err(SimError::invalid(
                "reference.informed",
                format!("agent {} has no incoming edge", i + 1),
                "an uninformed robot needs a neighbour to follow",
            ));
        }
        if let Some(e) = incoming.find(|e| e.delay.is_none()) {
            return Err(SimError::invalid(
                format!("edges.{}.delay", e.key),
                "{kind = \"none\"}",
                format!(
                    "agent {} is not informed: it reads its neighbours' accelerations from their \
                     delayed histories, so every edge into it needs a delay (≥ dt)",
                    i + 1
                ),
            ));
        }
    }
    Ok(Some(LeaderPlan { roles }))
}

/// Where a robot's own reference comes from.
#[derive(Debug)]
enum Source {
    /// `q_d` at `t − T(t)`.
    Delayed(Delay),
    /// The neighbours' `(q_j, q̇_j)` channels: a reader per incoming edge with its `c_ji` and
    /// the sender's state offset.
    Neighbours(Vec<(ReaderId, f64, usize)>),
}

/// A robot's own reference `ρ_i`, `ρ̇_i`, `ρ̈_i` (module docs) at the current evaluation
/// point, with its scratch.
#[derive(Debug)]
pub(crate) struct Lead {
    pub(crate) y: Vec<f64>,
    pub(crate) yd: Vec<f64>,
    pub(crate) ydd: Vec<f64>,
    source: Source,
    /// A received `(q_j, q̇_j)` and its rate `(q̇_j, q̈_j)`.
    buf: Vec<f64>,
    rate: Vec<f64>,
}

impl Lead {
    /// Evaluates the reference at `t` (no allocation: it runs inside a step).
    fn update(&mut self, t: f64, traj: &Sinusoids, delayed: &Delayed<'_>) {
        match &self.source {
            Source::Delayed(d) => traj.eval(
                t - d.delay_secs(t),
                &mut self.y,
                &mut self.yd,
                &mut self.ydd,
            ),
            Source::Neighbours(readers) => {
                let n = self.y.len();
                self.y.fill(0.0);
                self.yd.fill(0.0);
                self.ydd.fill(0.0);
                for &(r, c, _) in readers {
                    delayed.read_into(r, &mut self.buf);
                    delayed.read_rate_into(r, &mut self.rate);
                    for k in 0..n {
                        self.y[k] += c * self.buf[k];
                        self.yd[k] += c * self.buf[n + k];
                        self.ydd[k] += c * self.rate[n + k];
                    }
                }
            }
        }
    }
}

/// Gives each robot of `plan` that computes its own reference its [`Lead`]: a state channel
/// `qv<j>` of `(q_j, q̇_j)` for every sender to an uninformed robot and a reader per such edge
/// (the edge's delay). `weighted`: the law's weights `w_ji` enter `c_ji`.
pub(crate) fn attach(
    lp: &LeaderPlan,
    edges: &[EdgePlan],
    weighted: bool,
    history: HistorySpec,
    agents: &mut [Agent],
    layout: &mut Layout,
    channel_names: &mut Vec<String>,
) -> Result<(), SimError> {
    let mut qv: Vec<Option<ChannelId>> = vec![None; agents.len()];
    for i in 0..agents.len() {
        let n = agents[i].n;
        let source = match &lp.roles[i] {
            Role::Informed(None) => continue,
            Role::Informed(Some(d)) => Source::Delayed(d.clone()),
            Role::Uninformed => {
                let incoming: Vec<&EdgePlan> = edges.iter().filter(|e| e.to == i).collect();
                let w = |e: &EdgePlan| if weighted { e.weight } else { 1.0 };
                let total: f64 = incoming.iter().map(|e| w(e)).sum();
                let mut readers = Vec::with_capacity(incoming.len());
                for e in incoming {
                    let j = e.from;
                    let ch = match qv[j] {
                        Some(c) => c,
                        None => {
                            let name = format!("qv{}", j + 1);
                            let past = match history {
                                HistorySpec::Zero => History::Zero,
                                _ => History::InitialState,
                            };
                            let (off, nj) = (agents[j].off, agents[j].n);
                            let c = layout.add_state_channel(&name, off, 2 * nj, past)?;
                            channel_names.push(name);
                            qv[j] = Some(c);
                            c
                        }
                    };
                    let delay = e
                        .delay
                        .clone()
                        .expect("checked: edges into uninformed robots are delayed");
                    let r = layout.add_reader(ch, delay)?;
                    layout.set_reader_feeds(r, &[])?;
                    readers.push((r, w(e) / total, agents[j].off));
                }
                Source::Neighbours(readers)
            }
        };
        agents[i].lead = Some(Box::new(Lead {
            y: vec![0.0; n],
            yd: vec![0.0; n],
            ydd: vec![0.0; n],
            source,
            buf: vec![0.0; 2 * n],
            rate: vec![0.0; 2 * n],
        }));
    }
    Ok(())
}

/// Every robot's own reference at `t = 0` from the initial state `x0`, where every delayed read
/// falls in the history (delays are at least `dt`): the sender's `(q_j, q̇_j)(0)` held (rate
/// zero), or zero under `history = "zero"`.
pub(crate) fn start(agents: &mut [Agent], traj: &Sinusoids, history: HistorySpec, x0: &[f64]) {
    for a in agents {
        let Some(l) = &mut a.lead else { continue };
        match &l.source {
            Source::Delayed(d) => traj.eval(-d.delay_secs(0.0), &mut l.y, &mut l.yd, &mut l.ydd),
            Source::Neighbours(readers) => {
                let n = l.y.len();
                l.y.fill(0.0);
                l.yd.fill(0.0);
                l.ydd.fill(0.0);
                if history == HistorySpec::Zero {
                    continue;
                }
                for &(_, c, off) in readers {
                    for k in 0..n {
                        l.y[k] += c * x0[off + k];
                        l.yd[k] += c * x0[off + n + k];
                    }
                }
            }
        }
    }
}

/// Every robot's own reference at `t` (before the first phase of a right-hand side or of the
/// outputs).
pub(crate) fn update(agents: &mut [Agent], traj: &Sinusoids, t: f64, delayed: &Delayed<'_>) {
    for a in agents {
        if let Some(l) = &mut a.lead {
            l.update(t, traj, delayed);
        }
    }
}

/// The tracking error against `q_d(t)` of each group: `tracking_error_informed_*` and
/// `tracking_error_uninformed_*` (`final`, `peak_after_transient`: the max over the group's
/// robots of `|q_i − q_d(t)|`, rad; 0 for an empty group), added to `metrics`. `outputs`: each
/// robot's `q`, row-major with its width.
pub(crate) fn group_metrics(
    plan: &crate::validate::Plan,
    lp: &LeaderPlan,
    t: &[f64],
    outputs: &[(Vec<f64>, usize)],
    metrics: &mut std::collections::BTreeMap<String, f64>,
) {
    let tr = plan.scenario().transient;
    let mut yd = vec![0.0; plan.trajectory().dim()];
    for (name, informed) in [("informed", true), ("uninformed", false)] {
        let (mut last, mut peak, mut any_after) = (0.0, 0.0_f64, false);
        for (s, &ts) in t.iter().enumerate() {
            plan.trajectory().value(ts, &mut yd);
            let e = outputs
                .iter()
                .enumerate()
                .filter(|(i, _)| lp.informed(*i) == informed)
                .map(|(_, (y, w))| {
                    let q = &y[s * w..(s + 1) * w];
                    q.iter()
                        .zip(&yd)
                        .map(|(a, b)| (a - b) * (a - b))
                        .sum::<f64>()
                        .sqrt()
                })
                .fold(0.0, f64::max);
            last = e;
            if ts >= tr {
                peak = peak.max(e);
                any_after = true;
            }
        }
        metrics.insert(format!("tracking_error_{name}_final"), last);
        metrics.insert(
            format!("tracking_error_{name}_peak_after_transient"),
            if any_after { peak } else { last },
        );
    }
}
