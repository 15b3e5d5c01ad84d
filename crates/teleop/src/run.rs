//! Running a [`TeleopScenario`]: [`TeleopSim`] (step by step, for a caller that drives the
//! clock) and [`run`] (to the end), producing a [`TeleopResult`] with every recorded signal, the
//! storage functionals of Theorems 4.1–4.3, the [`GainReport`] and a `Status`.
//!
//! Setup allocates (history, recording capacity); a step does not (tested with a counting
//! allocator). A run that goes wrong numerically ends as `Diverged { t_secs, reason }` and keeps
//! every finite sample recorded before; nothing NaN is ever recorded.
//!
//! # Singularities
//! After every step both arms' manipulability `sqrt(det(J Jᵀ))` is checked against
//! [`TeleopScenario::min_manipulability`]: below it the run stops with
//! `Status::Diverged` whose reason names the arm at its singularity — the literal Section 4.5 data (both bases at
//! the origin) ends so, with the master stretched out (SCENARIOS.md, "Not given").

use nalgebra::DMatrix;
use netrobots_dde::{ChannelKind, DelayModel, History, Integrator, Layout, Params, StepOutcome};

use netrobots_experiment::Signal;
use netrobots_experiment::spec::HistorySpec;

use crate::error::TeleopError;
use crate::gains::{GainReport, check_gains};
use crate::scenario::{ArmConfig, Environment, HumanModel, TeleopScenario, check_spd, check_vec};
use netrobots_experiment::Status;

use crate::sampled::{ArmController, Sampler};
use crate::subtask::SubTaskSet;
use crate::system::{Arm, Coupling, Diag, Gain, Kernel, TeleopSystem};

/// The reason of a stop on a non-finite control or force signal.
const NON_FINITE: &str = "a control or force signal became non-finite";

/// A recorded vector signal: one row of `dim` values per sample, row-major.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Series {
    /// Components per sample.
    pub dim: usize,
    /// `len × dim` values.
    pub data: Vec<f64>,
}

impl Series {
    fn with_capacity(dim: usize, n: usize) -> Self {
        Self {
            dim,
            data: Vec::with_capacity(dim * n),
        }
    }
    /// Sample `i`.
    pub fn row(&self, i: usize) -> &[f64] {
        &self.data[i * self.dim..(i + 1) * self.dim]
    }
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.data.len().checked_div(self.dim).unwrap_or(0)
    }
    /// Whether empty.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }
    /// Euclidean norm of sample `i`.
    pub fn norm(&self, i: usize) -> f64 {
        self.row(i).iter().map(|x| x * x).sum::<f64>().sqrt()
    }
}

/// The storage functionals along the run (one value per sample).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StorageSeries {
    /// Theorem 4.1: `½ Σ (sᵀMs + Θ̃ᵀΓ⁻¹Θ̃ + λ eᵀK_J e + ∫_{t−T_i}^t Ẋᵀ K_J Ẋ)` (the Θ̃ term
    /// only for adaptive arms).
    pub thm_4_1: Vec<f64>,
    /// Theorem 4.2, (4.22): `thm_4_1 + λ k_r |X1 − X2|²`.
    pub thm_4_2: Vec<f64>,
    /// Theorem 4.3: `½ Σ (sᵀMs + λ eᵀK_J e + ∫ Ẋᵀ K_J Ẋ) + λ k_r Σ ∫_{t−T_i}^t (θ − t + T_i)|Ẋ|² dθ
    /// + λ k_r |X1 − X2|²` (no Θ̃: no uncertainty in that theorem).
    pub thm_4_3: Vec<f64>,
}

/// Everything a run produces. Task-space signals are in the world frame; `F1`, `F2` in the
/// conventions of (4.1) (see [`crate::scenario`]).
#[derive(Debug, Clone, PartialEq)]
pub struct TeleopResult {
    /// Sample times, seconds.
    pub t_secs: Vec<f64>,
    /// Master joints `q_1`, rad.
    pub q1: Series,
    /// Master rates, rad/s.
    pub qd1: Series,
    /// Slave joints `q_2`, rad.
    pub q2: Series,
    /// Slave rates, rad/s.
    pub qd2: Series,
    /// Master tip `X_1`, m.
    pub x1: Series,
    /// Slave tip `X_2`, m.
    pub x2: Series,
    /// Master tip velocity, m/s.
    pub xd1: Series,
    /// Slave tip velocity, m/s.
    pub xd2: Series,
    /// Master torques τ_1 of (4.5), N·m.
    pub tau1: Series,
    /// Slave torques τ_2, N·m.
    pub tau2: Series,
    /// Human force `F1`, N.
    pub f1: Series,
    /// Environment force `F2` (slave on environment), N.
    pub f2: Series,
    /// Master estimate Θ̂_1 (canonical ordering).
    pub theta_hat1: Series,
    /// Slave estimate Θ̂_2.
    pub theta_hat2: Series,
    /// `s_1` of (4.7), rad/s.
    pub s1: Series,
    /// `s_2` of (4.7), rad/s.
    pub s2: Series,
    /// `e_1` of (4.3), m.
    pub e1: Series,
    /// `e_2`, m.
    pub e2: Series,
    /// `ė_1`, m/s.
    pub ed1: Series,
    /// `ė_2`, m/s.
    pub ed2: Series,
    /// Slave manipulability `sqrt(det(J2 J2ᵀ))`.
    pub manipulability_slave: Vec<f64>,
    /// Master manipulability.
    pub manipulability_master: Vec<f64>,
    /// Smallest `d − r` of the slave's collision-avoidance points (`+inf` without that
    /// sub-task), m.
    pub min_clearance_m: Vec<f64>,
    /// Storage functionals.
    pub storage: StorageSeries,
    /// How the run ended.
    pub status: Status,
    /// Gain checks of Theorems 4.2/4.3 and (4.29).
    pub gains: GainReport,
    /// Gain warnings and events of the run (singular stop, a protected point inside `r`).
    pub warnings: Vec<String>,
    /// The packet counts of the channels with a link (`"master_to_slave"`,
    /// `"slave_to_master"`), as of the end of what was recorded; empty without links.
    pub links: Vec<(&'static str, netrobots_dde::links::Counters)>,
    /// Their recorded samples, `link.<key>.sent`, `.received`, `.age` of the receiving robot
    /// (see [`netrobots_experiment::link::link_signals`]).
    pub link_signals: Vec<Signal>,
    /// Their first value changes ([`netrobots_experiment::link::link_log_json`]) by channel.
    pub link_logs: Vec<(&'static str, serde_json::Value)>,
}

/// The gain checks of Theorems 4.2/4.3 and (4.29) for a scenario (`T̄ = max T1 + max T2`;
/// Theorem 4.3 is the one that matters with walls, a passive environment or a non-passive
/// operator).
pub fn gain_report(sc: &TeleopScenario) -> GainReport {
    let t_bar =
        sc.delay_master_to_slave.max_delay_secs() + sc.delay_slave_to_master.max_delay_secs();
    let k_d = match &sc.human {
        HumanModel::Damping { k_d } => Some(*k_d),
        _ => None,
    };
    let hard = matches!(
        sc.environment,
        Environment::Walls(_) | Environment::Passive { .. }
    ) || matches!(sc.human, HumanModel::NonPassive { .. });
    check_gains(sc.lambda, sc.k_r, k_d, t_bar, hard)
}

/// Static reachability warnings: set-points, and the other arm's initial tip, farther from
/// an arm's base than the sum of its link lengths (the literal Section 4.5 data). None for an
/// arm whose `q0_rad` or `base_m` has the wrong length (the arm's setup refuses it).
pub fn reach_warnings(sc: &TeleopScenario) -> Vec<String> {
    let (m, s) = (&sc.master, &sc.slave);
    let consistent =
        |a: &ArmConfig| a.q0_rad.len() == a.robot.dof() && a.base_m.len() == a.robot.task_dim();
    if !(consistent(m) && consistent(s)) {
        return Vec::new();
    }
    let reach = |a: &ArmConfig| {
        (0..a.robot.n_links())
            .map(|k| a.robot.link_length(k))
            .sum::<f64>()
    };
    let tip = |a: &ArmConfig| {
        let mut x = vec![0.0; a.robot.task_dim()];
        a.robot.tip(&a.q0_rad, &mut x);
        for (xk, bk) in x.iter_mut().zip(&a.base_m) {
            *xk += bk;
        }
        x
    };
    // Distances of positions: a pose's third coordinate, φ (rad), is not part of the reach.
    let dims = if m.robot.name() == "PlanarPose" {
        2
    } else {
        m.robot.task_dim()
    };
    let dist = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .take(dims)
            .map(|(x, y)| (x - y).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let (rm, rs) = (reach(m), reach(s));
    let mut w = Vec::new();
    if let HumanModel::SpringDamper { schedule, .. } = &sc.human {
        for (k, sp) in schedule.iter().enumerate() {
            let d = dist(&sp.target_m, &m.base_m);
            if d > rm {
                w.push(format!(
                    "human set-point {k} {:?} is {d:.3} m from the master base, beyond its reach {rm:.3} m: the master will be driven into its stretched-out singularity",
                    sp.target_m
                ));
            }
        }
    }
    let d = dist(&tip(s), &m.base_m);
    if d > rm {
        w.push(format!("the slave's initial tip is {d:.3} m from the master base, beyond the master's reach {rm:.3} m"));
    }
    let d = dist(&tip(m), &s.base_m);
    if d > rs {
        w.push(format!("the master's initial tip is {d:.3} m from the slave base, beyond the slave's reach {rs:.3} m"));
    }
    w
}

/// A run in progress.
#[derive(Debug)]
pub struct TeleopSim {
    sys: TeleopSystem,
    integ: Integrator,
    res: TeleopResult,
    dt: f64,
    t_final: f64,
    record_every: usize,
    min_manip: f64,
    warn_manip: f64,
    done: Option<Status>,
    warned_clearance: bool,
    warned_manip: [bool; 2],
    /// Per channel with a packet link: its name, reader, receiving robot, and its recorded
    /// rows `[sent, received, age]` ([`netrobots_dde::Integrator::link_now`]).
    link_rec: Vec<LinkRec>,
}

/// A linked channel's recorded rows.
#[derive(Debug)]
struct LinkRec {
    key: &'static str,
    reader: netrobots_dde::ReaderId,
    robot: usize,
    dim: usize,
    rows: Vec<f64>,
}

fn build_arm(
    cfg: ArmConfig,
    field: &str,
    off: usize,
) -> Result<(Arm, Kernel, Vec<f64>), TeleopError> {
    let r = &*cfg.robot;
    let (n, nt, p) = (r.dof(), r.task_dim(), r.n_params());
    check_vec(&format!("{field}.base_m"), &cfg.base_m, nt)?;
    check_vec(&format!("{field}.q0_rad"), &cfg.q0_rad, n)?;
    check_vec(&format!("{field}.qd0_radps"), &cfg.qd0_radps, n)?;
    check_vec(&format!("{field}.theta_hat0"), &cfg.theta_hat0, p)?;
    check_spd(&format!("{field}.k_s"), &cfg.k_s, n, true)?;
    if let Some(g) = &cfg.gamma {
        check_spd(&format!("{field}.gamma"), g, p, false)?;
    }
    let subtasks = SubTaskSet::new(r, &cfg.base_m, cfg.subtasks, field)?;
    let mut x0 = Vec::with_capacity(2 * n + p + 3);
    x0.extend_from_slice(&cfg.q0_rad);
    x0.extend_from_slice(&cfg.qd0_radps);
    x0.extend_from_slice(&cfg.theta_hat0);
    x0.extend_from_slice(&[0.0; 3]);
    let mut jac = DMatrix::zeros(nt, n);
    r.jacobian(&cfg.q0_rad, jac.as_view_mut());
    let xd0: Vec<f64> = (0..nt)
        .map(|k| (0..n).map(|i| jac[(k, i)] * cfg.qd0_radps[i]).sum())
        .collect();
    let kernel = Kernel::new(&cfg.robot);
    let robot = cfg.robot.to_robot();
    let mut arm = Arm::new(robot, cfg.base_m, cfg.k_s, cfg.gamma, subtasks, off);
    arm.xd0 = xd0;
    Ok((arm, kernel, x0))
}

impl TeleopSim {
    /// Validates the scenario, builds the delay system and evaluates `t = 0`, with the
    /// channels held at their `t = 0` values before the start (`history = "initial_state"`).
    pub fn new(scenario: TeleopScenario) -> Result<Self, TeleopError> {
        Self::with_history(scenario, HistorySpec::InitialState)
    }

    /// [`TeleopSim::new`] with what each arm reads of the other before `t = 0`: its channel
    /// `[X, Ẋ, W, P, Q]` held at its `t = 0` value (`InitialState`, and `ConstantState`, which
    /// is the same here: the channel is a function of the state only) or zero (`Zero`).
    ///
    /// ```
    /// use netrobots_experiment::{Control, Experiment};
    /// use netrobots_teleop::doc::validate_teleop_value;
    /// let arm = |l: [f64; 2]| serde_json::json!({"kind": "planar", "lengths": l,
    ///     "masses": [3.0, 2.0], "inertias": [0.16, 0.07]});
    /// let doc = |history: &str| serde_json::json!({
    ///     "name": "h", "t_final": 0.6, "dt": 5e-3, "history": history,
    ///     "robots": [{"model": arm([1.0, 0.9]), "q0": [1.2, 0.8], "qd0": [0.3, -0.2], "K": 2.0},
    ///                {"model": arm([1.1, 0.9]), "q0": [0.9, 0.6], "K": 2.0}],
    ///     "teleop": {"lambda": 0.8, "k_r": 8.0, "K_J": 5.0,
    ///                "delay_master_to_slave": {"kind": "constant", "value": 0.3},
    ///                "delay_slave_to_master": {"kind": "constant", "value": 0.4}},
    /// });
    /// let run = |h: &str| validate_teleop_value(&doc(h))?.run(&mut Control::default());
    /// let (held, constant, zero) = (run("initial_state")?, run("constant_state")?, run("zero")?);
    /// let q = |r: &netrobots_experiment::Run| r.signal("q", Some(1)).unwrap().data.clone();
    /// assert_eq!(q(&held), q(&constant)); // the same past: bit for bit
    /// assert_ne!(q(&held), q(&zero));
    /// # Ok::<(), netrobots_experiment::SimError>(())
    /// ```
    pub fn with_history(
        scenario: TeleopScenario,
        history: HistorySpec,
    ) -> Result<Self, TeleopError> {
        scenario.validate_common()?;
        let gains = gain_report(&scenario);
        let static_warnings = reach_warnings(&scenario);
        Self::start_checked(scenario, history, gains, static_warnings)
    }

    /// [`TeleopSim::with_history`] for a scenario whose every field was already checked (the
    /// document's validation, [`crate::doc`], which names the user's paths) with its gain
    /// report and reachability warnings computed then ([`gain_report`], [`reach_warnings`]):
    /// nothing is checked or computed twice.
    pub fn start_checked(
        scenario: TeleopScenario,
        history: HistorySpec,
        gains: GainReport,
        static_warnings: Vec<String>,
    ) -> Result<Self, TeleopError> {
        let continuous = [ArmController::Continuous, ArmController::Continuous];
        Self::start_with_controllers(scenario, history, gains, static_warnings, continuous)
    }

    /// [`TeleopSim::start_checked`] with each arm's controller (master first): continuous,
    /// sampled, or a law given at run time ([`crate::sampled`]; each period ≥ dt, checked by
    /// the document's validation). A law's failure in [`netrobots_experiment::Law::reset`]
    /// or at `t = 0` ends the run there as `Status::Failed`, with nothing recorded.
    pub fn start_with_controllers(
        scenario: TeleopScenario,
        history: HistorySpec,
        gains: GainReport,
        static_warnings: Vec<String>,
        controllers: [ArmController; 2],
    ) -> Result<Self, TeleopError> {
        debug_assert!(
            scenario.validate_common().is_ok(),
            "{:?}",
            scenario.validate_common()
        );
        let TeleopScenario {
            master,
            slave,
            lambda,
            k_r,
            k_j,
            delay_master_to_slave,
            delay_slave_to_master,
            human,
            mut environment,
            dt_secs,
            t_final_secs,
            record_every,
            min_manipulability,
            warn_manipulability,
            max_abs_state,
            link_master_to_slave,
            link_slave_to_master,
        } = scenario;
        if let Environment::Walls(ws) = &mut environment {
            for w in ws {
                let nrm = w.normal.iter().map(|x| x * x).sum::<f64>().sqrt();
                w.normal.iter_mut().for_each(|x| *x /= nrm);
            }
        }
        let (mut m, km, mut x0) = build_arm(master, "master", 0)?;
        let (mut s, ks, xs0) = build_arm(slave, "slave", m.state_len())?;
        x0.extend_from_slice(&xs0);
        let nt = m.nt;
        let mut layout = Layout::new();
        let zero_past = history == HistorySpec::Zero;
        let past = || {
            if zero_past {
                History::Zero
            } else {
                History::InitialState
            }
        };
        let chm = layout.add_channel("master", 2 * nt + 3, ChannelKind::State, past())?;
        let chs = layout.add_channel("slave", 2 * nt + 3, ChannelKind::State, past())?;
        let rd_m = layout.add_reader(chs, delay_slave_to_master)?;
        let rd_s = layout.add_reader(chm, delay_master_to_slave)?;
        // Packet links (issue 19) on the channels [X, Ẋ, W, P, Q]: after an expiry
        // (`hold = "zero"`) the velocity Ẋ, which enters (4.3)'s ė and (4.10)'s K_J ė, reads
        // zero; the position X of (4.3) and the quadratures of the storage are held.
        for (r, link) in [(rd_m, link_slave_to_master), (rd_s, link_master_to_slave)] {
            if let Some(l) = link {
                let zero_on_expiry = crate::system::zero_on_expiry(nt);
                layout.set_reader_link(
                    r,
                    netrobots_dde::ReaderLink {
                        zero_on_expiry,
                        ..l
                    },
                )?;
            }
        }
        let state_dim = x0.len();
        let dims = [(m.n, m.p), (s.n, s.p)];
        let (sampler, [held_m, held_s]) = Sampler::new(&mut layout, controllers, dims, state_dim)?;
        (m.held, s.held) = (held_m, held_s);
        let params = Params {
            dt_secs,
            record_every: usize::MAX,
            max_abs_state,
            record_channels: false,
            ..Params::default()
        };
        let mut integ = Integrator::new(layout, params)?;
        let (nm, ns, pm, ps) = (m.n, s.n, m.p, s.p);
        let mut sys = TeleopSystem {
            arms: [m, s],
            kernels: [km, ks],
            coupling: Coupling {
                lambda,
                k_r,
                k_j: Gain::new(&k_j),
            },
            human,
            environment,
            ch: [chm, chs],
            rd: [rd_m, rd_s],
            remote: [vec![0.0; 2 * nt + 3], vec![0.0; 2 * nt + 3]],
            state_dim,
            diag: Diag::default(),
            zero_past,
            last_t: 0.0,
            last_delays: [0.0; 2],
            sampler,
        };
        integ.reset(&mut sys, &x0, t_final_secs)?;
        sys.storage(integ.state());
        let cap = ((t_final_secs / dt_secs).ceil() as usize) / record_every + 3;
        let res = TeleopResult {
            t_secs: Vec::with_capacity(cap),
            q1: Series::with_capacity(nm, cap),
            qd1: Series::with_capacity(nm, cap),
            q2: Series::with_capacity(ns, cap),
            qd2: Series::with_capacity(ns, cap),
            x1: Series::with_capacity(nt, cap),
            x2: Series::with_capacity(nt, cap),
            xd1: Series::with_capacity(nt, cap),
            xd2: Series::with_capacity(nt, cap),
            tau1: Series::with_capacity(nm, cap),
            tau2: Series::with_capacity(ns, cap),
            f1: Series::with_capacity(nt, cap),
            f2: Series::with_capacity(nt, cap),
            theta_hat1: Series::with_capacity(pm, cap),
            theta_hat2: Series::with_capacity(ps, cap),
            s1: Series::with_capacity(nm, cap),
            s2: Series::with_capacity(ns, cap),
            e1: Series::with_capacity(nt, cap),
            e2: Series::with_capacity(nt, cap),
            ed1: Series::with_capacity(nt, cap),
            ed2: Series::with_capacity(nt, cap),
            manipulability_slave: Vec::with_capacity(cap),
            manipulability_master: Vec::with_capacity(cap),
            min_clearance_m: Vec::with_capacity(cap),
            storage: StorageSeries {
                thm_4_1: Vec::with_capacity(cap),
                thm_4_2: Vec::with_capacity(cap),
                thm_4_3: Vec::with_capacity(cap),
            },
            status: Status::Finished,
            warnings: gains.warnings.clone(),
            gains,
            links: Vec::new(),
            link_signals: Vec::new(),
            link_logs: Vec::new(),
        };
        let mut sim = Self {
            sys,
            integ,
            res,
            dt: dt_secs,
            t_final: t_final_secs,
            record_every,
            min_manip: min_manipulability,
            warn_manip: warn_manipulability,
            done: None,
            warned_clearance: false,
            warned_manip: [false; 2],
            link_rec: Vec::new(),
        };
        let dim = 2 * nt + 3;
        let [rd_m, rd_s] = sim.sys.rd;
        for (key, reader, robot) in [("master_to_slave", rd_s, 1), ("slave_to_master", rd_m, 0)] {
            if sim.integ.link_counters(reader).is_some() {
                sim.link_rec.push(LinkRec {
                    key,
                    reader,
                    robot,
                    dim,
                    rows: Vec::with_capacity(cap * (2 * dim + 1)),
                });
            }
        }
        sim.res.warnings.extend(static_warnings);
        if let Some(st) = sim.failed(0.0) {
            sim.done = Some(st);
        } else if let Some(st) = sim.check(0.0) {
            sim.done = Some(st);
        } else {
            sim.record(0.0);
        }
        Ok(sim)
    }

    /// The gain checks.
    pub fn gains(&self) -> &GainReport {
        &self.res.gains
    }

    /// Current time, seconds.
    pub fn time_secs(&self) -> f64 {
        self.integ.time_secs()
    }

    /// The samples recorded so far.
    pub fn result(&self) -> &TeleopResult {
        &self.res
    }

    /// Integration steps taken so far.
    pub fn steps_taken(&self) -> usize {
        self.integ.steps_taken()
    }

    /// What was recorded so far (the status field as set by [`TeleopSim::run`]: call that to
    /// run to the end), with the links' packet counts.
    pub fn into_result(mut self) -> TeleopResult {
        self.res.links = self.link_counts();
        for l in std::mem::take(&mut self.link_rec) {
            let (d, w) = (l.dim, 2 * l.dim + 1);
            let rows = l.rows.chunks_exact(w);
            let col = |range: std::ops::Range<usize>| -> Vec<f64> {
                rows.clone()
                    .flat_map(|r| r[range.clone()].to_vec())
                    .collect()
            };
            let robot = Some(l.robot);
            let name = |what: &str| format!("link.{}.{what}", l.key);
            let sig = &mut self.res.link_signals;
            sig.push(Signal::new(name("sent"), robot, "", d, col(0..d)));
            sig.push(Signal::new(name("received"), robot, "", d, col(d..2 * d)));
            sig.push(Signal::new(name("age"), robot, "s", 0, col(2 * d..w)));
            if let Some(log) = self.integ.link_log(l.reader) {
                let json = netrobots_experiment::link::link_log_json(log);
                self.res.link_logs.push((l.key, json));
            }
        }
        self.res
    }

    /// The packet counts of the channels with a link, master → slave first.
    fn link_counts(&self) -> Vec<(&'static str, netrobots_dde::links::Counters)> {
        let [rd_m, rd_s] = self.sys.rd;
        [("master_to_slave", rd_s), ("slave_to_master", rd_m)]
            .into_iter()
            .filter_map(|(name, r)| Some((name, self.integ.link_counters(r)?)))
            .collect()
    }

    /// Whether a status has been reached.
    pub fn status(&self) -> Option<&Status> {
        self.done.as_ref()
    }

    /// The stop, if any, at `t`: an arm at (numerically) a kinematic singularity (its
    /// manipulability below `min_manipulability`), or a non-finite control or force signal
    /// (the storage functionals: as of the last recorded step, where they are evaluated).
    /// (The reason's text is the only allocation, once, at the stop.)
    fn check(&self, t: f64) -> Option<Status> {
        let stop = |reason: String| Some(Status::Diverged { t_secs: t, reason });
        for (i, a) in self.sys.arms.iter().enumerate() {
            if a.manip < self.min_manip {
                let arm = if i == 0 { "master" } else { "slave" };
                return stop(format!(
                    "{arm} reached its kinematic singularity: manipulability {:.4e} < \
                     teleop.min_manipulability",
                    a.manip
                ));
            }
            if !a.manip.is_finite() || a.tau[..a.n].iter().any(|x| !x.is_finite()) {
                return stop(NON_FINITE.into());
            }
        }
        // With a law given at run time the storage is NaN by design (crate::sampled).
        let external = self.sys.sampler.external();
        if !external.contains(&true) && self.sys.diag.v.iter().any(|x| !x.is_finite()) {
            return stop(NON_FINITE.into());
        }
        None
    }

    /// `Status::Failed` at `t` when a law stopped the run (its message).
    fn failed(&mut self, t: f64) -> Option<Status> {
        let reason = self.sys.sampler.failure.take()?;
        Some(Status::Failed { t_secs: t, reason })
    }

    fn record(&mut self, t: f64) {
        for l in &mut self.link_rec {
            // Within the capacity reserved at construction: no allocation.
            let at = l.rows.len();
            if at + 2 * l.dim < l.rows.capacity() {
                l.rows.resize(at + 2 * l.dim + 1, f64::NAN);
                self.integ.link_now(l.reader, &mut l.rows[at..]);
            }
        }
        let x = self.integ.state();
        let r = &mut self.res;
        let [m, s] = &mut self.sys.arms;
        let nt = m.nt;
        r.t_secs.push(t);
        r.q1.data.extend_from_slice(&x[m.off..m.off + m.n]);
        r.qd1
            .data
            .extend_from_slice(&x[m.off + m.n..m.off + 2 * m.n]);
        r.theta_hat1
            .data
            .extend_from_slice(&x[m.off + 2 * m.n..m.off + 2 * m.n + m.p]);
        r.q2.data.extend_from_slice(&x[s.off..s.off + s.n]);
        r.qd2
            .data
            .extend_from_slice(&x[s.off + s.n..s.off + 2 * s.n]);
        r.theta_hat2
            .data
            .extend_from_slice(&x[s.off + 2 * s.n..s.off + 2 * s.n + s.p]);
        r.x1.data.extend_from_slice(&m.x_tip[..nt]);
        r.x2.data.extend_from_slice(&s.x_tip[..nt]);
        r.xd1.data.extend_from_slice(&m.xd[..nt]);
        r.xd2.data.extend_from_slice(&s.xd[..nt]);
        r.tau1.data.extend_from_slice(&m.tau[..m.n]);
        r.tau2.data.extend_from_slice(&s.tau[..s.n]);
        r.s1.data.extend_from_slice(&m.s[..m.n]);
        r.s2.data.extend_from_slice(&s.s[..s.n]);
        r.e1.data.extend_from_slice(&m.e[..nt]);
        r.e2.data.extend_from_slice(&s.e[..nt]);
        r.ed1.data.extend_from_slice(&m.ed[..nt]);
        r.ed2.data.extend_from_slice(&s.ed[..nt]);
        r.f1.data.extend_from_slice(&self.sys.diag.f1[..nt]);
        r.f2.data.extend_from_slice(&self.sys.diag.f2[..nt]);
        r.manipulability_master.push(m.manip);
        r.manipulability_slave.push(s.manip);
        let q2 = &x[s.off..s.off + s.n];
        let c = s.subtasks.min_clearance(&*s.robot, q2);
        r.min_clearance_m.push(c);
        if c < 0.0 && !self.warned_clearance {
            self.warned_clearance = true;
            // The only allocation outside setup: a one-time warning text.
            r.warnings.push(format!(
                "a protected point entered a safe circle (d − r = {c:.4} m) at t = {t:.3} s"
            ));
        }
        for (i, w) in [m.manip, s.manip].into_iter().enumerate() {
            if w < self.warn_manip && !self.warned_manip[i] {
                self.warned_manip[i] = true;
                let who = if i == 0 { "master" } else { "slave" };
                // One-time warning text.
                r.warnings.push(format!(
                    "{who} near its kinematic singularity: manipulability {w:.4} < {} at t = {t:.3} s", self.warn_manip
                ));
            }
        }
        // A law given at run time: its Θ̂ and s are its own (crate::sampled).
        let external = self.sys.sampler.external();
        for (i, (th, s)) in [
            (&mut r.theta_hat1, &mut r.s1),
            (&mut r.theta_hat2, &mut r.s2),
        ]
        .into_iter()
        .enumerate()
        {
            if external[i] {
                let (a, b) = (th.data.len() - th.dim, s.data.len() - s.dim);
                th.data[a..].fill(f64::NAN);
                s.data[b..].fill(f64::NAN);
            }
        }
        r.storage.thm_4_1.push(self.sys.diag.v[0]);
        r.storage.thm_4_2.push(self.sys.diag.v[1]);
        r.storage.thm_4_3.push(self.sys.diag.v[2]);
    }

    /// Advances one step. Returns the status once the run is over (then further calls return
    /// it again). Never allocates (except the one-time text of a clearance warning).
    pub fn step(&mut self) -> Result<Option<Status>, TeleopError> {
        if let Some(st) = &self.done {
            return Ok(Some(st.clone()));
        }
        let outcome = self.integ.step(&mut self.sys)?;
        let t = self.integ.time_secs();
        if let StepOutcome::Done(netrobots_dde::Status::Stopped { t_secs }) = outcome {
            // A law stopped the run at its tick: nothing of that tick is recorded.
            self.done = self.failed(t_secs);
            debug_assert!(self.done.is_some(), "only a law stops a run");
            return Ok(self.done.clone());
        }
        let k = (t / self.dt).round();
        let regular = (t - k * self.dt).abs() <= 1e-9 * self.dt;
        let last = matches!(outcome, StepOutcome::Done(_)) || t >= self.t_final - 1e-9 * self.dt;
        let recorded = last || (regular && (k as usize) % self.record_every == 0);
        if recorded {
            // The storage at the step's last evaluation point (its new node), only where it is
            // recorded: nothing else reads it.
            self.sys.storage(self.integ.state());
        }
        if let Some(st) = self.check(t) {
            self.done = Some(st);
            return Ok(self.done.clone());
        }
        if let StepOutcome::Done(netrobots_dde::Status::Diverged { t_secs, reason }) = outcome {
            self.done = Some(Status::Diverged {
                t_secs,
                reason: format!("integrator: {reason}"),
            });
            return Ok(self.done.clone());
        }
        if recorded {
            self.record(t);
        }
        if let StepOutcome::Done(_) = outcome {
            self.done = Some(Status::Finished);
        }
        Ok(self.done.clone())
    }

    /// Runs to the end and returns the result.
    pub fn run(mut self) -> Result<TeleopResult, TeleopError> {
        let st = loop {
            if let Some(st) = self.step()? {
                break st;
            }
        };
        if let Status::Diverged { t_secs, reason } = &st {
            self.res
                .warnings
                .push(format!("run stopped at t = {t_secs:.3} s: {reason}"));
        }
        self.res.status = st;
        self.res.links = self.link_counts();
        Ok(self.res)
    }
}

/// Runs `scenario` to its end.
pub fn run(scenario: TeleopScenario) -> Result<TeleopResult, TeleopError> {
    TeleopSim::new(scenario)?.run()
}
