//! Running a scenario: [`simulate`] validates, builds the [`Network`], drives the RK4 delay
//! integrator in chunks (so a caller can report progress or stop), and collects a
//! [`SimResult`] with the metrics named in docs/scenario.md.

use std::collections::BTreeMap;

use netrobots_dde::{Divergence, Integrator, Params, StepOutcome};

use crate::error::SimError;
use crate::network::Network;
use crate::scenario::{ControllerKind, Scenario, Space};
use crate::validate::{Plan, validate};

/// Recorded signals of one robot; every matrix is row-major with one row per sample.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotResult {
    /// Joints n.
    pub n: usize,
    /// Task dimension m.
    pub m: usize,
    /// Parameters p.
    pub p: usize,
    /// Exchanged-signal dimension k (n for `s`, m for `r`).
    pub k: usize,
    /// `q`, rad (T × n).
    pub q: Vec<f64>,
    /// `q̇`, rad/s (T × n).
    pub qd: Vec<f64>,
    /// Task position as the controller sees it: `task_scale × tip(q)` (T × m).
    pub x: Vec<f64>,
    /// Applied control torque `u` of (2.3)/(3.3), human torque excluded (T × n).
    pub tau: Vec<f64>,
    /// `Θ̂` (T × p; constant rows without adaptation).
    pub theta_hat: Vec<f64>,
    /// The exchanged signal (T × k).
    pub signal: Vec<f64>,
    /// `"s"` (joint) or `"r"` (task).
    pub signal_name: &'static str,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum RunStatus {
    /// Reached `t_final`.
    Finished,
    /// Stopped early.
    Diverged {
        /// Time, s.
        t: f64,
        /// What happened, in words.
        reason: String,
    },
}

impl RunStatus {
    /// `None` when finished, else the time and the reason (the shape every chapter's result
    /// reports in: see also `SetpointRun::divergence`, `TeleopRun::divergence`).
    pub fn divergence(&self) -> Option<(f64, String)> {
        match self {
            Self::Finished => None,
            Self::Diverged { t, reason } => Some((*t, reason.clone())),
        }
    }
}

/// Everything a run returns.
#[derive(Debug, Clone, PartialEq)]
pub struct SimResult {
    /// Recorded times, s.
    pub t: Vec<f64>,
    /// Per robot.
    pub robots: Vec<RobotResult>,
    /// The storage function along the run.
    pub storage: Vec<f64>,
    /// Its name (`"2.15"`, `"2.21"`, `"2.24"`, `"2.34"`, `"2.34-delayed"`, `"3.16"`,
    /// `"3.16-delayed"`, `"theorem-3.2"`).
    pub storage_name: &'static str,
    /// Finished or diverged.
    pub status: RunStatus,
    /// The metrics of docs/scenario.md.
    pub metrics: BTreeMap<String, f64>,
    /// Validation and run warnings.
    pub warnings: Vec<String>,
    /// Integration steps taken.
    pub steps: usize,
}

/// Options for driving a run in chunks.
pub struct RunControl<'a> {
    /// Simulated seconds between calls of `on_chunk`. Default 0.5.
    pub chunk_secs: f64,
    /// Called with the current time after each chunk; returning `false` stops the run with
    /// [`SimError::Interrupted`].
    pub on_chunk: Option<&'a mut dyn FnMut(f64) -> bool>,
}

impl Default for RunControl<'_> {
    fn default() -> Self {
        Self {
            chunk_secs: 0.5,
            on_chunk: None,
        }
    }
}

/// Validates and runs a scenario.
pub fn simulate(sc: &Scenario) -> Result<SimResult, SimError> {
    let plan = validate(sc)?;
    simulate_plan(&plan, &mut RunControl::default())
}

fn describe_divergence(
    net: &Network,
    plan: &Plan,
    reason: Divergence,
    layout_names: &[String],
) -> String {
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
    let _ = plan;
    let mut s = match reason {
        Divergence::NonFiniteState { index } => format!("{} is not finite", locate(index)),
        Divergence::BoundExceeded { index, value } => {
            format!("{} = {value:.3e} exceeds max_abs_state", locate(index))
        }
        Divergence::NonFiniteChannel { channel } => format!(
            "channel {} is not finite",
            layout_names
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

/// Runs a validated plan.
pub fn simulate_plan(plan: &Plan, control: &mut RunControl<'_>) -> Result<SimResult, SimError> {
    let sc = &plan.scenario;
    let (mut net, layout) = Network::build(plan)?;
    let names = net.channel_names.clone();
    let v_off = layout
        .channel_offset(net.storage_channel())
        .expect("storage channel exists");
    let params = Params {
        dt_secs: sc.dt,
        record_every: sc.record_every as usize,
        max_abs_state: sc.max_abs_state,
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
    let nr = net.agents.len();
    let cap = ((sc.t_final / sc.dt) / sc.record_every as f64) as usize + 3;
    let mut taus: Vec<Vec<f64>> = net
        .agents
        .iter()
        .map(|a| Vec::with_capacity(cap * a.n))
        .collect();
    let capture = |net: &Network, taus: &mut Vec<Vec<f64>>| {
        for (i, tau) in taus.iter_mut().enumerate() {
            tau.extend_from_slice(net.torque(i));
        }
    };
    let mut status = None;
    if integ.recording().len() == 1 {
        capture(&net, &mut taus);
    }
    let chunk = if control.chunk_secs > 0.0 {
        control.chunk_secs
    } else {
        0.5
    };
    let mut next_chunk = chunk;
    while status.is_none() {
        let before = integ.recording().len();
        match integ.step(&mut net)? {
            StepOutcome::Continue => {}
            StepOutcome::Done(st) => status = Some(st),
        }
        if integ.recording().len() > before {
            capture(&net, &mut taus);
        }
        if integ.time_secs() >= next_chunk {
            next_chunk += chunk;
            if let Some(cb) = control.on_chunk.as_mut() {
                if !cb(integ.time_secs()) {
                    return Err(SimError::Interrupted {
                        t: integ.time_secs(),
                    });
                }
            }
        }
    }
    let status = match status.expect("loop ends with a status") {
        netrobots_dde::Status::Finished => RunStatus::Finished,
        netrobots_dde::Status::Diverged { t_secs, reason } => RunStatus::Diverged {
            t: t_secs,
            reason: describe_divergence(&net, plan, reason, &names),
        },
    };
    let steps = integ.steps_taken();
    let rec = integ.recording();
    let t: Vec<f64> = rec.times_secs().to_vec();
    let ns = t.len();
    let storage: Vec<f64> = (0..ns).map(|k| rec.channel_values(k)[v_off]).collect();
    let mut robots = Vec::with_capacity(nr);
    for i in 0..nr {
        let (n, m, p, k) = {
            let a = &net.agents[i];
            (a.n, a.m, a.p, a.k)
        };
        let rp = &plan.robots[i];
        let mut rr = RobotResult {
            n,
            m,
            p,
            k,
            q: Vec::with_capacity(ns * n),
            qd: Vec::with_capacity(ns * n),
            x: Vec::with_capacity(ns * m),
            tau: std::mem::take(&mut taus[i]),
            theta_hat: Vec::with_capacity(ns * p),
            signal: vec![0.0; ns * k],
            signal_name: match rp.kind {
                ControllerKind::Joint => "s",
                ControllerKind::Task => "r",
            },
        };
        rr.tau.resize(ns * n, f64::NAN);
        let mut tip = vec![0.0; m];
        for s in 0..ns {
            let x = rec.state(s);
            let a = &net.agents[i];
            let q = &x[a.off..a.off + n];
            rr.q.extend_from_slice(q);
            rr.qd.extend_from_slice(&x[a.off + n..a.off + 2 * n]);
            rp.model.tip(q, &mut tip);
            rr.x.extend(tip.iter().map(|v| v * rp.task_scale));
            match a.off_th {
                Some(o) => rr.theta_hat.extend_from_slice(&x[o..o + p]),
                None => rr.theta_hat.extend_from_slice(&rp.theta0),
            }
            let x = x.to_vec();
            net.signal_at(i, t[s], &x, &mut rr.signal[s * k..(s + 1) * k]);
        }
        robots.push(rr);
    }
    let mut warnings = plan.warnings.clone();
    if let (RunStatus::Finished, Some((i, c, ts))) = (&status, net.worst_conditioning(1e-4)) {
        warnings.push(format!(
            "robot {i}'s Jacobian was nearly singular (det(JJᵀ)/(tr(JJᵀ)/m)^m = {c:.2e} at t = {ts:.6} s): the task controller is ill-conditioned there"
        ));
    }
    let metrics = metrics(plan, &t, &robots, &storage);
    Ok(SimResult {
        t,
        robots,
        storage,
        storage_name: net.storage_kind().name(),
        status,
        metrics,
        warnings,
        steps,
    })
}

fn norm_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// The metrics of docs/scenario.md over the recorded samples.
fn metrics(
    plan: &Plan,
    t: &[f64],
    robots: &[RobotResult],
    storage: &[f64],
) -> BTreeMap<String, f64> {
    let ns = t.len();
    let dim = plan.trajectory.dim();
    let mut yd = vec![0.0; dim];
    let pos = |r: &RobotResult, s: usize| -> Vec<f64> {
        match plan.space {
            Space::Joint => r.q[s * r.n..(s + 1) * r.n].to_vec(),
            Space::Task => r.x[s * r.m..(s + 1) * r.m].to_vec(),
        }
    };
    let pairs: Vec<(usize, usize)> = if plan.edges.is_empty() {
        let nr = robots.len();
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
        let p: Vec<Vec<f64>> = robots.iter().map(|r| pos(r, s)).collect();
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
    m.insert(
        "storage_max_increase".into(),
        crate::check::max_rise(storage),
    );
    m
}
