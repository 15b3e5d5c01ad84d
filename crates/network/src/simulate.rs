//! Running a Chapter 2–3 plan: [`Plan`] is the chapter's [`Experiment`]; its stepper builds the
//! [`Network`], steps the RK4 delay integrator (the driver loop of `netrobots-experiment` owns
//! chunks, Ctrl-C and cancellation) and turns the recording into a [`Run`] with the metrics
//! named in docs/scenario.md.
//!
//! Signals, per robot i: `q` (rad), `qd` (rad/s), `X` (task position as the controller sees it,
//! `task_scale × tip(q)`), `tau` (the control torque u of (2.3)/(3.3), human torque excluded),
//! `theta_hat` (NaN for a `kind = "python"` robot: its law's own), and the exchanged output `s`
//! (joint space) or `r` (task space); of the run:
//! `storage`, the theorem's storage function (its name in [`Run::storage_name`]).

use std::collections::BTreeMap;

use netrobots_dde::{Divergence, Integrator, Params, StepOutcome};
use netrobots_experiment::law::check_laws;
use netrobots_experiment::model::{energy_unit, torque_unit};
use netrobots_experiment::{
    Control, Experiment, Kind, Laws, Run, Signal, SimError, Status, Stepper, step_to,
};

use crate::network::Network;
use crate::scenario::{ControllerKind, Scenario, Space};
use crate::validate::{Plan, validate};

/// Validates and runs a scenario to its end.
pub fn simulate(sc: &Scenario) -> Result<Run, SimError> {
    validate(sc)?.run(&mut Control::default())
}

impl Experiment for Plan {
    type Stepper<'a> = NetworkRun<'a>;

    fn kind(&self) -> Kind {
        Kind::Network
    }

    fn start_with(&self, laws: Laws) -> Result<NetworkRun<'_>, SimError> {
        check_laws(&laws, &crate::network::python_paths(self))?;
        NetworkRun::new(self, laws)
    }

    fn warnings(&self) -> &[String] {
        &self.warnings
    }

    fn normalized(&self) -> serde_json::Value {
        crate::normalize::normalized(self).to_value()
    }
}

/// A Chapter 2–3 run in progress.
pub struct NetworkRun<'a> {
    plan: &'a Plan,
    net: Network,
    integ: Integrator,
    /// Per robot, the control torque at each recorded sample (the recording holds states and
    /// channels only).
    taus: Vec<Vec<f64>>,
    /// Where the storage channel sits in a recorded sample's channel values.
    storage_offset: usize,
    /// Per robot with its own reference ([`crate::leader`]), where its exchanged output sits
    /// in a recorded sample's channel values (its `s` needs the delayed reads of the run).
    own_sig_offset: Vec<Option<usize>>,
}

impl<'a> NetworkRun<'a> {
    fn new(plan: &'a Plan, laws: Laws) -> Result<Self, SimError> {
        let sc = &plan.scenario;
        let (mut net, layout) = Network::build(plan)?;
        net.install_laws(plan, laws);
        let storage_offset = layout
            .channel_offset(net.storage_channel())
            .expect("storage channel exists");
        let own_sig_offset = (0..plan.robots.len())
            .map(|i| match &plan.leader {
                Some(lp) if lp.own_reference(i) => {
                    net.signal_channel(i).and_then(|c| layout.channel_offset(c))
                }
                _ => None,
            })
            .collect();
        let params = Params {
            dt_secs: sc.dt,
            record_every: sc.record_every as usize,
            max_abs_state: sc.divergence_limit,
            tolerance: plan.tolerance,
            ..Params::default()
        };
        let mut integ = Integrator::new(layout, params)?;
        let x0 = net.initial_state().to_vec();
        integ.reset(&mut net, &x0, sc.t_final).map_err(|e| match e {
            netrobots_dde::DdeError::TooManyBreakingPoints { limit } => SimError::invalid(
                "edges",
                format!("more than {limit} breaking points"),
                "the delays propagate too many discontinuities before t_final; use fewer distinct or longer delays, or a shorter run",
            ),
            e => SimError::Integrator(e),
        })?;
        let cap = ((sc.t_final / sc.dt) / sc.record_every as f64) as usize + 3;
        let taus = net
            .agents
            .iter()
            .map(|a| Vec::with_capacity(cap * a.n))
            .collect();
        let mut run = Self {
            plan,
            net,
            integ,
            taus,
            storage_offset,
            own_sig_offset,
        };
        if run.integ.recording().len() == 1 {
            run.capture();
        }
        Ok(run)
    }

    fn capture(&mut self) {
        for (i, tau) in self.taus.iter_mut().enumerate() {
            tau.extend_from_slice(self.net.torque(i));
        }
    }
}

impl Stepper for NetworkRun<'_> {
    fn time_secs(&self) -> f64 {
        self.integ.time_secs()
    }

    /// A network whose robots run on rayon's threads steps each chunk on one of them (a user's
    /// Python controller stays on the caller's thread).
    fn steps_until(&mut self, t_secs: f64) -> Result<Option<Status>, SimError> {
        if self.net.parallel() && !self.plan.robots.iter().any(|r| r.python) {
            rayon::scope(|_| step_to(self, t_secs))
        } else {
            step_to(self, t_secs)
        }
    }

    fn step(&mut self) -> Result<Option<Status>, SimError> {
        let before = self.integ.recording().len();
        let outcome = self.integ.step(&mut self.net)?;
        if self.integ.recording().len() > before {
            self.capture();
        }
        Ok(match outcome {
            StepOutcome::Continue => None,
            StepOutcome::Done(netrobots_dde::Status::Finished) => Some(Status::Finished),
            StepOutcome::Done(netrobots_dde::Status::Diverged { t_secs, reason }) => {
                Some(Status::Diverged {
                    t_secs,
                    reason: describe_divergence(&self.net, reason),
                })
            }
            StepOutcome::Done(netrobots_dde::Status::Stopped { t_secs }) => Some(Status::Failed {
                t_secs,
                reason: self
                    .net
                    .failure
                    .clone()
                    .unwrap_or_else(|| "a controller stopped the run".into()),
            }),
        })
    }

    fn finish(mut self, status: Status) -> Result<Run, SimError> {
        let plan = self.plan;
        let net = &mut self.net;
        let v_off = self.storage_offset;
        let steps = self.integ.steps_taken();
        let stopped_at_secs = self.integ.time_secs();
        let rec = self.integ.recording();
        let t: Vec<f64> = rec.times_secs().to_vec();
        let ns = t.len();
        // With a python robot the storage function is unknown (its K_t and Θ̂ are its law's).
        let storage: Vec<f64> = if net.storage_nan {
            vec![f64::NAN; ns]
        } else {
            (0..ns).map(|k| rec.channel_values(k)[v_off]).collect()
        };
        let unit = |i: usize| torque_unit(&*plan.robots[i].model);
        let mut signals = Vec::with_capacity(6 * plan.robots.len() + 1);
        let mut outputs = Vec::with_capacity(plan.robots.len());
        for (i, rp) in plan.robots.iter().enumerate() {
            let (n, m, p, k, off, off_th) = {
                let a = &net.agents[i];
                (a.n, a.m, a.p, a.k, a.off, a.off_th)
            };
            let mut q = Vec::with_capacity(ns * n);
            let mut qd = Vec::with_capacity(ns * n);
            let mut x = Vec::with_capacity(ns * m);
            let mut theta_hat = Vec::with_capacity(ns * p);
            let mut signal = vec![0.0; ns * k];
            let mut tau = std::mem::take(&mut self.taus[i]);
            tau.resize(ns * n, f64::NAN);
            let mut tip = vec![0.0; m];
            for s in 0..ns {
                let xs = rec.state(s);
                let qs = &xs[off..off + n];
                q.extend_from_slice(qs);
                qd.extend_from_slice(&xs[off + n..off + 2 * n]);
                rp.model.tip(qs, &mut tip);
                x.extend(tip.iter().map(|v| v * rp.task_scale));
                match off_th {
                    Some(o) => theta_hat.extend_from_slice(&xs[o..o + p]),
                    // A python robot's estimate, if any, is its law's.
                    None if rp.python => theta_hat.extend(std::iter::repeat_n(f64::NAN, p)),
                    None => theta_hat.extend_from_slice(&rp.theta0),
                }
                let out = &mut signal[s * k..(s + 1) * k];
                match self.own_sig_offset[i] {
                    Some(o) => out.copy_from_slice(&rec.channel_values(s)[o..o + k]),
                    None => net.signal_at(i, t[s], xs, out),
                }
            }
            outputs.push(match plan.space {
                Space::Joint => (q.clone(), n),
                Space::Task => (x.clone(), m),
            });
            let r = Some(i);
            signals.push(Signal::new("q", r, "rad", n, q));
            signals.push(Signal::new("qd", r, "rad/s", n, qd));
            signals.push(Signal::new("X", r, "task units", m, x));
            signals.push(Signal::new("tau", r, unit(i), n, tau));
            signals.push(Signal::new("theta_hat", r, "", p, theta_hat));
            signals.push(Signal::new(signal_name(rp.kind), r, "", k, signal));
        }
        let units: Vec<&str> = plan.robots.iter().map(|r| energy_unit(&*r.model)).collect();
        let joule = if units.windows(2).all(|w| w[0] == w[1]) {
            units.first().copied().unwrap_or("J")
        } else {
            "J and mJ (mixed models)"
        };
        signals.push(Signal::new("storage", None, joule, 0, storage.clone()));
        let mut warnings = plan.warnings.clone();
        if let (Status::Finished, Some((i, c, ts))) = (&status, net.worst_conditioning(1e-4)) {
            warnings.push(format!(
                "robot {i}'s Jacobian was nearly singular (det(JJᵀ)/(tr(JJᵀ)/m)^m = {c:.2e} at t = {ts:.6} s): the task controller is ill-conditioned there"
            ));
        }
        let mut metrics = metrics(plan, &t, &outputs, &storage);
        if let Some(lp) = &plan.leader {
            crate::leader::group_metrics(plan, lp, &t, &outputs, &mut metrics);
        }
        let signal_name = plan.robots.first().map_or("s", |r| signal_name(r.kind));
        let mut info = serde_json::json!({ "signal_name": signal_name });
        if plan.tolerance.is_some() {
            // Error control: the steps the error test refused (tried again shorter).
            info["steps_rejected"] = self.integ.steps_rejected().into();
        }
        if !net.linked.is_empty() {
            let counts: Vec<_> = net
                .linked
                .iter()
                .filter_map(|(key, r, _)| Some((key.as_str(), self.integ.link_counters(*r)?)))
                .collect();
            netrobots_experiment::link::link_metrics(&counts, &mut metrics, &mut info);
            let links: Vec<_> = net
                .linked
                .iter()
                .map(|(key, r, i)| netrobots_experiment::link::LinkSignal {
                    key,
                    reader: *r,
                    robot: Some(*i),
                    unit: "",
                })
                .collect();
            netrobots_experiment::link::link_signals(self.integ.recording(), &links, &mut signals);
            for (key, log) in netrobots_experiment::link::link_logs(&self.integ, &links) {
                info["links"][key]["log"] = log;
            }
        }
        if !plan.shares().is_empty() {
            info["shares"] = plan
                .shares()
                .iter()
                .map(|r| {
                    (
                        r.name.clone(),
                        serde_json::json!({"channels": r.channels, "bandwidth": r.bandwidth_pkts_per_sec,
                                           "queue": r.queue_pkts, "load": r.load,
                                           "packets_scheduled": r.packets, "dropped_scheduled": r.dropped}),
                    )
                })
                .collect::<serde_json::Map<_, _>>()
                .into();
        }
        Ok(Run {
            kind: Kind::Network,
            t_secs: t,
            signals,
            storage_name: net.storage_kind().name(),
            status,
            stopped_at_secs,
            metrics,
            warnings,
            steps,
            info,
        })
    }
}

/// `"s"` (joint space, (2.4)) or `"r"` (task space, (3.5)).
fn signal_name(kind: ControllerKind) -> &'static str {
    match kind {
        ControllerKind::Joint => "s",
        ControllerKind::Task => "r",
    }
}

fn describe_divergence(net: &Network, reason: Divergence) -> String {
    let locate = |index: usize| -> String {
        for (i, a) in net.agents.iter().enumerate() {
            let n = a.n;
            if index < a.off {
                continue;
            }
            let rel = index - a.off;
            if rel < n {
                return format!("robot {i} q[{rel}]");
            }
            if rel < 2 * n {
                return format!("robot {i} qd[{}]", rel - n);
            }
            if let Some(o) = a.off_th {
                if index >= o && index < o + a.p {
                    return format!("robot {i} theta_hat[{}]", index - o);
                }
            }
            if a.off_int == Some(index) {
                return format!("robot {i} delay integral");
            }
        }
        format!("state[{index}]")
    };
    let mut s = match reason {
        Divergence::NonFiniteState { index } => format!("{} is not finite", locate(index)),
        Divergence::BoundExceeded { index, value } => format!(
            "|{}| = {:.3e} exceeds divergence_limit",
            locate(index),
            value.abs()
        ),
        Divergence::NonFiniteChannel { channel } => format!(
            "channel {} is not finite",
            net.channel_names
                .get(channel)
                .cloned()
                .unwrap_or_else(|| channel.to_string())
        ),
    };
    if let Some((i, c, t)) = net.worst_conditioning(1e-3) {
        s.push_str(&format!(
            "; robot {i}'s Jacobian was nearly singular (det(JJᵀ)/(tr(JJᵀ)/m)^m = {c:.2e} at t = {t:.6} s)"
        ));
    }
    s
}

fn norm_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// The metrics of docs/scenario.md over the recorded samples; `outputs` holds each robot's
/// tracked output (q in joint space, X in task space) row-major with its width.
fn metrics(
    plan: &Plan,
    t: &[f64],
    outputs: &[(Vec<f64>, usize)],
    storage: &[f64],
) -> BTreeMap<String, f64> {
    let ns = t.len();
    let dim = plan.trajectory.dim();
    let mut yd = vec![0.0; dim];
    let pos = |(y, w): &(Vec<f64>, usize), s: usize| -> Vec<f64> { y[s * w..(s + 1) * w].to_vec() };
    let pairs: Vec<(usize, usize)> = if plan.edges.is_empty() {
        let nr = outputs.len();
        (0..nr)
            .flat_map(|i| (0..nr).filter(move |&j| j != i).map(move |j| (j, i)))
            .collect()
    } else {
        plan.edges.iter().map(|e| (e.from, e.to)).collect()
    };
    let mut track = Vec::with_capacity(ns);
    let mut sync = Vec::with_capacity(ns);
    for s in 0..ns {
        plan.trajectory.value(t[s], &mut yd);
        let p: Vec<Vec<f64>> = outputs.iter().map(|o| pos(o, s)).collect();
        track.push(p.iter().map(|x| norm_diff(x, &yd)).fold(0.0, f64::max));
        sync.push(
            pairs
                .iter()
                .map(|&(j, i)| norm_diff(&p[j], &p[i]))
                .fold(0.0, f64::max),
        );
    }
    let tr = plan.scenario.transient;
    let peak = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
    let peak_after = |v: &[f64]| {
        let vals: Vec<f64> = v
            .iter()
            .zip(t)
            .filter(|(_, ti)| **ti >= tr)
            .map(|(x, _)| *x)
            .collect();
        if vals.is_empty() {
            v.last().copied().unwrap_or(0.0)
        } else {
            peak(&vals)
        }
    };
    let mut m = BTreeMap::new();
    m.insert(
        "tracking_error_final".into(),
        track.last().copied().unwrap_or(0.0),
    );
    m.insert("tracking_error_peak".into(), peak(&track));
    m.insert(
        "tracking_error_peak_after_transient".into(),
        peak_after(&track),
    );
    m.insert(
        "sync_error_final".into(),
        sync.last().copied().unwrap_or(0.0),
    );
    m.insert("sync_error_peak".into(), peak(&sync));
    m.insert("sync_error_peak_after_transient".into(), peak_after(&sync));
    let pk = peak(&track);
    let ttc = if pk == 0.0 {
        0.0
    } else {
        // first time after which the error stays below 1 % of its peak
        match track.iter().rposition(|e| e.is_nan() || *e >= 0.01 * pk) {
            None => t.first().copied().unwrap_or(0.0),
            Some(k) if k + 1 < ns => t[k + 1],
            Some(_) => f64::INFINITY,
        }
    };
    m.insert("time_to_converge".into(), ttc);
    let rise = if storage.iter().any(|v| v.is_nan()) {
        f64::NAN
    } else {
        netrobots_experiment::check::max_rise(storage)
    };
    m.insert("storage_max_increase".into(), rise);
    orientation_metrics(plan, t, outputs, &mut m);
    m
}

/// With pose tasks (`controller.task = "pose"`): `orientation_error_final` and
/// `orientation_error_peak_after_transient`, the largest `|φ_i − φ_d|` (rad) over the robots
/// with a pose, `φ` the third task coordinate. Nothing otherwise.
fn orientation_metrics(
    plan: &Plan,
    t: &[f64],
    outputs: &[(Vec<f64>, usize)],
    m: &mut BTreeMap<String, f64>,
) {
    let pose: Vec<usize> = (0..plan.robots.len())
        .filter(|&i| plan.robots[i].is_pose())
        .collect();
    if pose.is_empty() {
        return;
    }
    let mut yd = vec![0.0; plan.trajectory.dim()];
    let err: Vec<f64> = (0..t.len())
        .map(|s| {
            plan.trajectory.value(t[s], &mut yd);
            pose.iter()
                .map(|&i| (outputs[i].0[s * 3 + 2] - yd[2]).abs())
                .fold(0.0, f64::max)
        })
        .collect();
    let tr = plan.scenario.transient;
    let late = err
        .iter()
        .zip(t)
        .filter(|(_, ti)| **ti >= tr)
        .map(|(e, _)| *e)
        .fold(f64::NAN, f64::max);
    let last = err.last().copied().unwrap_or(0.0);
    m.insert("orientation_error_final".into(), last);
    m.insert(
        "orientation_error_peak_after_transient".into(),
        if late.is_nan() { last } else { late },
    );
}
