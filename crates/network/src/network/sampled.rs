//! Sampled-data controllers of Chapters 2–3 (`robots.i.controller.sample_period`) and
//! controllers run by a [`Law`] given at run time (`kind = "python"`).
//!
//! # The built-in laws, sampled
//! At each tick `t_k = k T_s` of its clock the robot's controller (2.3)–(2.6) or
//! (3.3)–(3.7)/(3.17) is evaluated as the continuous law would be at `t_k`, on the values
//! available then: its own state `q(t_k)`, `q̇(t_k)`, `Θ̂_k = Θ̂(t_k)`, the reference at `t_k`,
//! its own output `y_i(t_k)` and the received `y_j(t_k − T_ji)` (right limits, as the channel
//! delivers them; an undelayed edge reads `y_j(t_k)`). Held until the next tick:
//! - the torque `u_k = Y Θ̂_k − K_t s_k + τ_s,k` (joint) or
//!   `Y Θ̂_k − K_t s_k − Jᵀ K_J X̃_k + Jᵀ τ_s,k` (task);
//! - the adaptation's rate `r_k = −Γ⁻¹ Yᵀ s_k` (ERRATA 6): `Θ̂` stays a state with `Θ̂' = r_k`
//!   between ticks, so RK4 integrates `Θ̂_{k+1} = Θ̂_k + T_s r_k` (forward Euler, the standard
//!   discretisation of a digital controller) exactly up to rounding, and a tick never changes
//!   the state.
//!
//! Continuous between ticks: the plant, the human torque τ_h (2.22) (the environment, not the
//! controller), the sent output `s_i` / `r_i` (computed from the state as without sampling) and
//! the delay integrals of the storage functions. Robots with the same `T_s` share one clock
//! of the integrator (which lands a step on every tick); the ticks of a network of many robots
//! are evaluated serially (the same bits on any number of threads).
//!
//! A kink of a sent output at a tick (its rate jumps with the torque) reaches a receiver at
//! `t_k + T_ji` without a landed step there: RK4 is second order over that one step.
//!
//! # `kind = "python"`
//! The robot's torque is what its [`Law`] returns at each tick (plus τ_h, as for any robot); it
//! sends `s_i` of (2.4) with its table's `Lambda` and the scenario's trajectory, computed
//! continuously like a joint controller's. [`LawInfo::received`] has one entry per incoming
//! edge, `"j->i"` (agents from 1), `y_j` as delivered (its length); under `law = "none"` the
//! edges are delivered too (no built-in robot reads them). [`LawInfo::extra`]:
//! `{"model": {kind and parameters as normalized, "theta": Θ}, "controller": <the table>,
//! "scenario": <name>, "trajectory": <as normalized>, "history": …, "coupling": {"law": …},
//! "edges": [{"name", "from", "to" (0-based), "K_s", "weight", "d", "alpha", "beta",
//! "delay": the edge's delay table as normalized}]}`, `alpha`/`beta` the coupling's gains on `y_j(t − T_ji)` and `y_i` of the law
//! (module docs of [`crate::network`]), so a law can rebuild (2.20)/(2.36) itself.
//! The storage function needs a python robot's `K_t` and `Θ̂`: it is NaN throughout (and
//! `storage_max_increase` with it).

use std::ops::ControlFlow;

use netrobots_dde::{Delayed, Layout};
use netrobots_experiment::check::positive;
use netrobots_experiment::{Law, LawInfo, Laws, Sample, SimError};
use serde_json::json;

use super::{Agent, Need, Network};
use crate::scenario::{ControllerKind, ControllerSpec, ControllerType, Law as Coupling, Space};
use crate::validate::Plan;

/// Checks `sample_period` of the controller at path `cp` and, for `kind = "python"`, the fields
/// that do not apply to it; returns the sample period.
pub(crate) fn check_controller(
    cp: &str,
    c: &ControllerSpec,
    space: Space,
    law: Coupling,
    dt: f64,
) -> Result<Option<f64>, SimError> {
    let ts = match c.sample_period {
        None => None,
        Some(ts) => {
            let path = format!("{cp}.sample_period");
            let ts = positive(&path, ts)?;
            if !ts.is_finite() {
                return Err(SimError::invalid(path, ts, "must be finite"));
            }
            if ts < dt {
                return Err(SimError::invalid(
                    path,
                    ts,
                    format!("at most one sample per step: sample_period must be ≥ dt = {dt} s"),
                ));
            }
            Some(ts)
        }
    };
    if c.kind != ControllerType::Python {
        return Ok(ts);
    }
    if space == Space::Task || law.task_space() {
        return Err(SimError::invalid(
            format!("{cp}.kind"),
            "python",
            "a python controller sends s_i of (2.4): joint space only (trajectory.space = \"joint\", a 2.x law)",
        ));
    }
    if ts.is_none() {
        return Err(SimError::invalid(
            format!("{cp}.sample_period"),
            "(missing)",
            "a python controller is evaluated at its samples: give sample_period (s), e.g. 1e-3",
        ));
    }
    let given = [
        ("K_t", c.k_t.is_some()),
        ("K_J", c.k_j.is_some()),
        ("adapt", c.adapt.is_some()),
        ("Gamma_inv", c.gamma_inv.is_some()),
        ("theta0", c.theta0.is_some()),
        ("subtask", c.subtask.is_some()),
    ];
    if let Some((field, _)) = given.iter().find(|(_, g)| *g) {
        return Err(SimError::invalid(
            format!("{cp}.{field}"),
            "(given)",
            "does not apply to a python controller (its law has its own gains): only Lambda (of the s_i it sends), K_s (the edges' gains in the law's info) and sample_period",
        ));
    }
    Ok(ts)
}

/// A law given at run time, with a `Debug` of its own.
pub(crate) struct LawSlot(pub(crate) Box<dyn Law>);

impl std::fmt::Debug for LawSlot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Law")
    }
}

/// What a sampled controller holds between its ticks.
#[derive(Debug)]
pub(crate) struct Held {
    /// The adaptation's rate `r_k` (p entries; empty without adaptation).
    pub(crate) th_rate: Vec<f64>,
    /// The law of a `kind = "python"` robot (installed by [`Network::install_laws`]).
    pub(crate) law: Option<LawSlot>,
    /// The received signals at the tick, flat (python robots).
    pub(crate) recv: Vec<f64>,
    /// A law's failure in its `reset`, reported at the first tick.
    pub(crate) reset_error: Option<String>,
}

impl Held {
    pub(crate) fn new(agent: &Agent, recv_len: usize) -> Box<Self> {
        Box::new(Self {
            th_rate: vec![0.0; if agent.off_th.is_some() { agent.p } else { 0 }],
            law: None,
            recv: vec![0.0; recv_len],
            reset_error: None,
        })
    }
}

/// The clocks of a plan: one per distinct sample period (in the order of the robots), each with
/// the robots it samples.
pub(crate) fn add_clocks(plan: &Plan, layout: &mut Layout) -> Result<Vec<Vec<usize>>, SimError> {
    let mut periods: Vec<f64> = Vec::new();
    let mut clocks: Vec<Vec<usize>> = Vec::new();
    for (i, r) in plan.robots().iter().enumerate() {
        let Some(ts) = r.sample_period else { continue };
        match periods.iter().position(|&p| p.to_bits() == ts.to_bits()) {
            Some(c) => clocks[c].push(i),
            None => {
                let id = layout.add_clock(ts, 0.0, &[])?;
                debug_assert_eq!(id.index(), clocks.len());
                periods.push(ts);
                clocks.push(vec![i]);
            }
        }
    }
    Ok(clocks)
}

/// The controller path of each robot's table when it is `kind = "python"` (for
/// [`netrobots_experiment::law::check_laws`]).
pub(crate) fn python_paths(plan: &Plan) -> Vec<Option<String>> {
    let generated = plan.scenario().network.is_some();
    plan.robots()
        .iter()
        .enumerate()
        .map(|(i, r)| {
            r.python.then(|| {
                if generated {
                    "network.robot.controller".to_owned()
                } else {
                    format!("robots.{i}.controller")
                }
            })
        })
        .collect()
}

impl Network {
    /// Hands each python robot its law and calls its `reset` (an error there stops the run at
    /// its first tick, `t = 0`, with the law's message).
    pub(crate) fn install_laws(&mut self, plan: &Plan, mut laws: Laws) {
        let norm = crate::normalize::normalized(plan);
        let sc = plan.scenario();
        let traj = serde_json::to_value(&norm.trajectory).expect("serializes");
        for i in 0..self.agents.len() {
            let Some(law) = laws.take(i) else { continue };
            let rp = &plan.robots()[i];
            let spec = match &norm.network {
                Some(net) => &net.robot,
                None => &norm.robots[i],
            };
            let mut model = serde_json::to_value(spec.model.with_defaults()).expect("serializes");
            model["theta"] = json!(rp.theta_true);
            let agent = &self.agents[i];
            let edges: Vec<serde_json::Value> = plan
                .edges()
                .iter()
                .filter(|e| e.to == i)
                .zip(&agent.inputs)
                .map(|(e, inp)| {
                    json!({"name": e.key, "from": e.from, "to": e.to, "K_s": rp.k_s,
                           "weight": e.weight, "d": e.d, "alpha": inp.alpha, "beta": inp.beta,
                           "delay": norm.edges.get(&e.key).or(norm.network.as_ref().map(|n| &n.edge))
                               .map(|spec| json!(spec.delay))})
                })
                .collect();
            let received = plan
                .edges()
                .iter()
                .filter(|e| e.to == i)
                .map(|e| (e.key.clone(), self.agents[e.from].k))
                .collect();
            let info = LawInfo {
                role: "robot",
                index: i,
                dof: agent.n,
                dt_secs: sc.dt,
                sample_period_secs: rp.sample_period.expect("a python robot is sampled"),
                output: ("tau", agent.n),
                received,
                extra: json!({
                    "model": model,
                    "controller": spec.controller,
                    "scenario": sc.name,
                    "trajectory": traj,
                    "history": sc.history,
                    "coupling": {"law": plan.law().as_str()},
                    "edges": edges,
                }),
            };
            let mut slot = LawSlot(law);
            let held = self.agents[i]
                .held
                .as_mut()
                .expect("a python robot is sampled");
            if let Err(e) = slot.0.reset(&info) {
                held.reset_error = Some(format!("controllers[{i}].reset failed: {e}"));
            }
            held.law = Some(slot);
        }
    }

    /// A tick of clock `clock` at `t` ([`netrobots_dde::System::sample`]): every robot on it
    /// takes its sample and sets what it holds.
    pub(crate) fn sample_tick(
        &mut self,
        clock: usize,
        t: f64,
        x: &[f64],
        delayed: &Delayed<'_>,
    ) -> ControlFlow<()> {
        // Every output at t_k (the undelayed edges read the senders' current ones) and the
        // sampled robots' v, a, s and evaluation point.
        self.phase1(t, x, Need::Tick);
        let on = std::mem::take(&mut self.clocks[clock]);
        let mut flow = ControlFlow::Continue(());
        for &i in &on {
            if let Err(reason) = self.sample_agent(i, t, x, delayed) {
                self.failure = Some(reason);
                flow = ControlFlow::Break(());
                break;
            }
        }
        self.clocks[clock] = on;
        flow
    }

    fn sample_agent(
        &mut self,
        i: usize,
        t: f64,
        x: &[f64],
        delayed: &Delayed<'_>,
    ) -> Result<(), String> {
        let (sigs, sig_off) = (&self.sigs[..], &self.sig_off[..]);
        let agent = &mut self.agents[i];
        let mut held = agent.held.take().expect("a sampled robot holds");
        let result = if held.law.is_some() {
            python_tick(i, agent, &mut held, t, x, delayed, sigs, sig_off)
        } else {
            let own = sig_off[i];
            by_shape!(agent, n, k => {
                agent.couple(k, delayed, sigs, own, sig_off);
                agent.control(n, x);
            });
            if !held.th_rate.is_empty() {
                agent.theta_rate(&mut held.th_rate);
            }
            Ok(())
        };
        agent.held = Some(held);
        result
    }
}

/// A python robot's tick: the received signals into its buffer, the law, its torque checked.
#[allow(clippy::too_many_arguments)]
fn python_tick(
    i: usize,
    agent: &mut Agent,
    held: &mut Held,
    t: f64,
    x: &[f64],
    delayed: &Delayed<'_>,
    sigs: &[f64],
    sig_off: &[usize],
) -> Result<(), String> {
    if let Some(e) = held.reset_error.take() {
        return Err(e);
    }
    let mut at = 0;
    for inp in &agent.inputs {
        let len = inp.len;
        let dst = &mut held.recv[at..at + len];
        match inp.sig_reader {
            Some(r) => delayed.read_into(r, dst),
            None => dst.copy_from_slice(&sigs[sig_off[inp.from]..sig_off[inp.from] + len]),
        }
        at += len;
    }
    let (o, n) = (agent.off, agent.n);
    let sample = Sample {
        t_secs: t,
        q: &x[o..o + n],
        qd: &x[o + n..o + 2 * n],
        received: &held.recv,
    };
    let law = held.law.as_mut().expect("a python robot has its law");
    let u = &mut agent.u[..n];
    law.0
        .sample(&sample, u)
        .map_err(|e| format!("controllers[{i}] failed at t = {t} s: {e}"))?;
    if let Some((c, v)) = u.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(format!(
            "controllers[{i}] returned tau[{c}] = {v} at t = {t} s"
        ));
    }
    Ok(())
}
