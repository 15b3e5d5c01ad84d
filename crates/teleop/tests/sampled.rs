//! Sampled arms (`robots.<i>.controller`, issue 16): the built-in law held between the ticks of
//! each arm's clock, and laws given at run time (`netrobots_experiment::Law`).
//!
//! Checked against truths built apart from the engine: the continuous run as `T_s → 0` (first
//! order), a law re-derived here from (4.3)–(4.11) with the dynamics crate's public model API
//! (its own pseudo-inverse formulas: `J⁻¹` and `−J⁻¹ J̇ J⁻¹` for the square master), the tick
//! count of the clocks, and the refusals naming their paths.

mod common;

use common::document;
use nalgebra::{DMatrix, DVector};
use netrobots_dynamics::Robot;
use netrobots_experiment::law::{Law, LawError, LawInfo, Laws, Sample};
use netrobots_experiment::model::build_model_at;
use netrobots_experiment::spec::ModelSpec;
use netrobots_experiment::{Control, Experiment, Run, Status};
use netrobots_teleop::ControllerMode;
use netrobots_teleop::doc::{TeleopDoc, validate_teleop, validate_teleop_value};
use serde_json::{Value, json};

/// `ch4.teleop_damping` (adaptive, printed Θ(0)) over `t_final` s with step `dt`, the arms'
/// controller tables `c0`, `c1` (None: absent).
fn damping(t_final: f64, dt: f64, c0: Option<Value>, c1: Option<Value>) -> Value {
    let mut v = document("ch4.teleop_damping");
    v["t_final"] = json!(t_final);
    v["dt"] = json!(dt);
    v["record_every"] = json!(1);
    for (i, c) in [c0, c1].into_iter().enumerate() {
        if let Some(c) = c {
            v["robots"][i]["controller"] = c;
        }
    }
    v
}

fn sampled(ts: f64) -> Option<Value> {
    Some(json!({"kind": "builtin", "sample_period": ts}))
}

fn python(ts: f64) -> Option<Value> {
    Some(json!({"kind": "python", "sample_period": ts}))
}

fn run(doc: &Value) -> Run {
    validate_teleop_value(doc)
        .unwrap_or_else(|e| panic!("{e}"))
        .run(&mut Control::default())
        .unwrap()
}

fn run_with(doc: &Value, laws: Laws) -> Run {
    validate_teleop_value(doc)
        .unwrap_or_else(|e| panic!("{e}"))
        .run_with(laws, &mut Control::default())
        .unwrap()
}

fn signal<'a>(r: &'a Run, name: &str, robot: usize) -> &'a [f64] {
    &r.signal(name, Some(robot)).unwrap().data
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn without_a_sample_period_the_law_is_the_continuous_one_bit_for_bit() {
    let none = run(&damping(1.0, 2e-3, None, None));
    for table in [json!({"kind": "builtin"}), json!({})] {
        let doc = damping(1.0, 2e-3, Some(table.clone()), Some(table));
        let plan = validate_teleop_value(&doc).unwrap();
        assert_eq!(plan.controllers(), [ControllerMode::Continuous; 2]);
        let r = plan.run(&mut Control::default()).unwrap();
        assert_eq!(r.t_secs, none.t_secs);
        assert_eq!(r.steps, none.steps);
        for (a, b) in r.signals.iter().zip(&none.signals) {
            let bits = |s: &[f64]| s.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&a.data), bits(&b.data), "{}", a.name);
        }
    }
}

/// max over the run of |q − q_cont| of both arms.
fn q_error(r: &Run, reference: &Run) -> f64 {
    assert_eq!(r.t_secs, reference.t_secs);
    (0..2)
        .map(|i| max_diff(signal(r, "q", i), signal(reference, "q", i)))
        .fold(0.0, f64::max)
}

#[test]
fn the_sampled_run_tends_to_the_continuous_one_at_first_order() {
    // dt = 0.25 ms for all; T_s = 1, 0.5, 0.25 ms: RK4's own error (dt⁴) is far below the
    // sampling's, and T_s is small against the loop's fastest time constant (≈ 7 ms: a velocity
    // gain of k_r + K_J per unit of |J|², over the distal links' inertia), where first order shows.
    let (t_final, dt) = (1.0, 2.5e-4);
    let continuous = run(&damping(t_final, dt, None, None));
    let errors: Vec<f64> = [1e-3, 5e-4, 2.5e-4]
        .iter()
        .map(|&ts| {
            q_error(
                &run(&damping(t_final, dt, sampled(ts), sampled(ts))),
                &continuous,
            )
        })
        .collect();
    let ratios = [errors[0] / errors[1], errors[1] / errors[2]];
    for r in ratios {
        assert!(
            (1.8..2.2).contains(&r),
            "errors {errors:?}, ratios {ratios:?}"
        );
    }
    // A zero-order hold acts as a delay of T_s / 2: |Δq| ≈ (T_s / 2) max |q̇| in size.
    let qd_max = (0..2)
        .flat_map(|i| signal(&continuous, "qd", i).iter().map(|x| x.abs()))
        .fold(0.0, f64::max);
    let zoh = 2.5e-4 / 2.0 * qd_max;
    assert!(
        errors[2] > 0.3 * zoh && errors[2] < 5.0 * zoh,
        "{errors:?} vs {zoh:e}"
    );
}

/// The built-in sampled law re-derived from the dissertation's equations, for either arm
/// without sub-tasks: (4.3) `e = X_j(t − T) − X_i`, (4.7) `v = J⁺ λ e`,
/// `a = (d/dt J⁺) λ e + J⁺ λ ė`, `s = q̇ − v`, (4.8) `r = −λ e + Ẋ`, (4.10)
/// `τ̄ = k_r r − K_J ė`, (4.5) `τ = Y(q, q̇, v, a) Θ̂ − K s − Jᵀ τ̄`, and (4.11) `Θ̂' = −Γ Yᵀ s`
/// held over the sample interval (forward Euler). Everything it knows comes from its
/// `LawInfo`; dense nalgebra throughout (a test may allocate).
#[derive(Default)]
struct Rebuilt {
    robot: Option<std::sync::Arc<dyn Robot>>,
    lambda: f64,
    k_r: f64,
    k_j: Vec<f64>,
    k: Vec<f64>,
    gamma: Option<Vec<f64>>,
    base: Vec<f64>,
    theta: Vec<f64>,
    /// The previous tick and the rate held since.
    pending: Option<(f64, Vec<f64>)>,
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("{v}"))
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

impl Law for Rebuilt {
    fn reset(&mut self, info: &LawInfo) -> Result<(), LawError> {
        let x = &info.extra;
        let mut model = x["model"].clone();
        let theta_true = floats(&model["theta"]);
        model.as_object_mut().unwrap().remove("theta");
        let spec: ModelSpec = serde_json::from_value(model).unwrap();
        let robot = build_model_at("model", &spec).unwrap();
        let mut truth = vec![0.0; robot.n_params()];
        robot.params(&mut truth);
        assert_eq!(truth, theta_true, "extra.model.theta is the model's Θ");
        assert_eq!(info.received, [("X".into(), 2), ("Xdot".into(), 2)]);
        assert_eq!(info.output, ("tau", robot.dof()));
        assert_eq!(info.role, ["master", "slave"][info.index]);
        self.lambda = x["lambda"].as_f64().unwrap();
        self.k_r = x["k_r"].as_f64().unwrap();
        self.k_j = floats(&x["K_J"]);
        self.k = floats(&x["K"]);
        self.gamma = x["adapt"].as_bool().unwrap().then(|| floats(&x["Gamma"]));
        self.base = floats(&x["base"]);
        self.theta = floats(&x["theta0"]);
        self.robot = Some(robot);
        Ok(())
    }

    fn sample(&mut self, s: &Sample<'_>, out: &mut [f64]) -> Result<(), LawError> {
        let robot = self.robot.as_ref().unwrap();
        let (n, m, p) = (robot.dof(), robot.task_dim(), robot.n_params());
        if let Some((t_prev, rate)) = self.pending.take() {
            for (th, r) in self.theta.iter_mut().zip(&rate) {
                *th += (s.t_secs - t_prev) * r;
            }
        }
        let q = s.q;
        let qd = DVector::from_column_slice(s.qd);
        let mut tip = vec![0.0; m];
        robot.tip(q, &mut tip);
        let x = DVector::from_iterator(m, tip.iter().zip(&self.base).map(|(a, b)| a + b));
        let mut j = DMatrix::zeros(m, n);
        robot.jacobian(q, j.as_view_mut());
        let mut jd = DMatrix::zeros(m, n);
        robot.jacobian_dot(q, s.qd, jd.as_view_mut());
        let xd = &j * &qd;
        let xj = DVector::from_column_slice(&s.received[..m]);
        let xdj = DVector::from_column_slice(&s.received[m..2 * m]);
        let (e, ed) = (&xj - &x, &xdj - &xd);
        let (jp, jpd) = if n == m {
            let ji = j.clone().try_inverse().unwrap();
            let jid = -&ji * &jd * &ji;
            (ji, jid)
        } else {
            let a = (&j * j.transpose()).try_inverse().unwrap();
            let ad = -&a * (&jd * j.transpose() + &j * jd.transpose()) * &a;
            (j.transpose() * &a, jd.transpose() * &a + j.transpose() * ad)
        };
        let v = &jp * (self.lambda * &e);
        let acc = &jpd * (self.lambda * &e) + &jp * (self.lambda * &ed);
        let sv = &qd - &v;
        let r = -self.lambda * &e + &xd;
        let kj = DMatrix::from_diagonal(&DVector::from_column_slice(&self.k_j));
        let taubar = self.k_r * &r - kj * &ed;
        let mut y = DMatrix::zeros(n, p);
        robot.regressor(q, s.qd, v.as_slice(), acc.as_slice(), y.as_view_mut());
        let kk = DMatrix::from_diagonal(&DVector::from_column_slice(&self.k));
        let tau = &y * DVector::from_column_slice(&self.theta) - kk * &sv - j.transpose() * taubar;
        out.copy_from_slice(tau.as_slice());
        if let Some(g) = &self.gamma {
            let ys = y.transpose() * &sv;
            let rate = (0..p).map(|c| -g[c] * ys[c]).collect();
            self.pending = Some((s.t_secs, rate));
        }
        Ok(())
    }
}

fn rebuilt_laws() -> Laws {
    let mut laws = Laws::none();
    laws.0.insert(0, Box::new(Rebuilt::default()));
    laws.0.insert(1, Box::new(Rebuilt::default()));
    laws
}

#[test]
fn a_law_rederived_from_the_equations_is_the_built_in_sampled_law() {
    // The master at 2 ms, the slave at 3 ms on a 1 ms grid; adaptive (printed Θ(0)).
    let (t_final, dt) = (3.0, 1e-3);
    let builtin = run(&damping(t_final, dt, sampled(2e-3), sampled(3e-3)));
    let external = run_with(
        &damping(t_final, dt, python(2e-3), python(3e-3)),
        rebuilt_laws(),
    );
    assert_eq!(builtin.status, Status::Finished);
    assert_eq!(external.status, Status::Finished);
    assert_eq!(builtin.steps, external.steps);
    for name in ["q", "qd", "tau", "X", "Xd", "F", "e", "ed"] {
        for i in 0..2 {
            let d = max_diff(signal(&builtin, name, i), signal(&external, name, i));
            assert!(d <= 1e-9, "{name} of robot {i}: {d:e}");
        }
    }
    // The torque really is held: constant between the master's ticks (t = 0.002 k).
    let tau = signal(&builtin, "tau", 0);
    let t = &builtin.t_secs;
    let at = |s: f64| t.iter().position(|&x| (x - s).abs() < 1e-12).unwrap();
    let (a, b) = (at(1.0), at(1.001));
    assert_eq!(&tau[2 * a..2 * a + 2], &tau[2 * b..2 * b + 2]);
    assert_ne!(
        &tau[2 * b..2 * b + 2],
        &tau[2 * at(1.002)..2 * at(1.002) + 2]
    );
    // A law's internals are NaN (never a wrong number); the built-in's are recorded.
    for i in 0..2 {
        assert!(signal(&external, "theta_hat", i).iter().all(|x| x.is_nan()));
        assert!(signal(&external, "s", i).iter().all(|x| x.is_nan()));
        assert!(
            signal(&builtin, "theta_hat", i)
                .iter()
                .all(|x| x.is_finite())
        );
    }
    let storage = &external.signal("storage", None).unwrap().data;
    assert!(storage.iter().all(|x| x.is_nan()));
    // The built-in adaptation moved Θ̂ (so the Euler rate was exercised).
    let th = signal(&builtin, "theta_hat", 1);
    assert!((th[th.len() - 9] - th[0]).abs() > 1e-3);
}

/// A law returning `tau = [0, 0]` until `at_secs`, then NaN in entry 1 (`nan`) or an error.
struct Faulty {
    at_secs: f64,
    nan: bool,
    in_reset: bool,
    n: usize,
}

impl Law for Faulty {
    fn reset(&mut self, info: &LawInfo) -> Result<(), LawError> {
        self.n = info.dof;
        if self.in_reset {
            return Err(LawError("no gains".into()));
        }
        Ok(())
    }
    fn sample(&mut self, s: &Sample<'_>, out: &mut [f64]) -> Result<(), LawError> {
        assert_eq!(out.len(), self.n);
        out.fill(0.0);
        if s.t_secs >= self.at_secs {
            if self.nan {
                out[1] = f64::NAN;
            } else {
                return Err(LawError("ValueError: boom".into()));
            }
        }
        Ok(())
    }
}

fn faulty(i: usize, at_secs: f64, nan: bool, in_reset: bool) -> Laws {
    let mut laws = Laws::none();
    let law = Faulty {
        at_secs,
        nan,
        in_reset,
        n: 0,
    };
    laws.0.insert(i, Box::new(law));
    laws
}

#[test]
fn a_law_returning_nan_or_an_error_fails_the_run_at_that_tick_keeping_the_recording() {
    let doc = damping(1.0, 1e-3, python(0.01), None);
    let r = run_with(&doc, faulty(0, 0.5, true, false));
    assert_eq!(
        r.status,
        Status::Failed {
            t_secs: 0.5,
            reason: "controllers[0] returned tau[1] = nan at t = 0.5 s".into()
        }
    );
    assert_eq!(r.status.word(), "failed");
    let last = *r.t_secs.last().unwrap();
    assert!((0.49..0.5).contains(&last), "{last}");
    assert!(signal(&r, "q", 0).iter().all(|x| x.is_finite()));
    // Human and contact forces still act on a python arm: F1 = −12 Ẋ1 is recorded.
    let (f, xd) = (signal(&r, "F", 0), signal(&r, "Xd", 0));
    assert!(f.iter().zip(xd).all(|(f, v)| (f + 12.0 * v).abs() < 1e-12));

    let doc = damping(1.0, 1e-3, None, python(0.02));
    let r = run_with(&doc, faulty(1, 0.3, false, false));
    let Status::Failed { t_secs, reason } = &r.status else {
        panic!("{:?}", r.status)
    };
    assert!((t_secs - 0.3).abs() < 1e-12);
    assert!(
        reason.starts_with("controllers[1] failed at t = 0.3 s"),
        "{reason}"
    );
    assert!(reason.ends_with("ValueError: boom"), "{reason}");
    assert!(r.t_secs.last().unwrap() < t_secs);

    // An error before the first sample: failed at 0, nothing recorded.
    let r = run_with(&doc, faulty(1, 0.3, false, true));
    let Status::Failed { t_secs, reason } = &r.status else {
        panic!("{:?}", r.status)
    };
    assert_eq!(*t_secs, 0.0);
    assert!(reason.contains("no gains"), "{reason}");
    assert!(r.t_secs.is_empty());
}

#[test]
fn bad_controller_tables_and_laws_are_refused_naming_their_paths() {
    let path = |doc: &Value| validate_teleop_value(doc).unwrap_err().path().to_owned();
    let p0 = "robots.0.controller.sample_period";
    for bad in [json!(5e-4), json!(0.0), json!(-1e-3)] {
        let doc = damping(1.0, 1e-3, Some(json!({"sample_period": bad})), None);
        assert_eq!(path(&doc), p0, "{bad}");
    }
    let e = validate_teleop_value(&damping(1.0, 1e-3, sampled(5e-4), None)).unwrap_err();
    assert!(e.to_string().contains("at most one sample per step"), "{e}");
    let doc = damping(1.0, 1e-3, None, Some(json!({"kind": "python"})));
    assert_eq!(path(&doc), "robots.1.controller.sample_period");
    let doc = damping(1.0, 1e-3, None, Some(json!({"kind": "matlab"})));
    assert_eq!(path(&doc), "robots.1.controller.kind");
    let doc = damping(1.0, 1e-3, Some(json!({"K": 2.0})), None);
    assert_eq!(path(&doc), "robots.0.controller.K");
    // NaN and inf have no JSON literal: set them on the read document.
    for bad in [f64::NAN, f64::INFINITY] {
        let mut d = TeleopDoc::from_value(&damping(1.0, 1e-3, sampled(1e-3), None)).unwrap();
        d.robots[0].controller.as_mut().unwrap().sample_period = Some(bad);
        assert_eq!(validate_teleop(&d).unwrap_err().path(), p0, "{bad}");
    }
    // A python arm without its law, a law for a built-in arm.
    let plan = validate_teleop_value(&damping(1.0, 1e-3, python(1e-3), None)).unwrap();
    let e = plan.start().err().unwrap();
    assert_eq!(e.path(), "robots.0.controller.kind");
    let mut laws = faulty(1, 1.0, true, false);
    laws.0.insert(0, Box::new(Rebuilt::default()));
    let e = plan.start_with(laws).err().unwrap();
    assert_eq!(e.path(), "controllers[1]");
}

#[test]
fn every_tick_is_landed_when_the_period_is_not_a_multiple_of_dt() {
    // dt = 2 ms; the master at 2.7 ms, the slave at 3.1 ms (the delays' breaking points,
    // multiples of 0.1 s, are on the grid).
    let (t_final, dt, periods) = (1.0, 2e-3, [2.7e-3, 3.1e-3]);
    let doc = damping(t_final, dt, sampled(periods[0]), sampled(periods[1]));
    let r = run(&doc);
    assert_eq!(r.status, Status::Finished);
    let mut off_grid: Vec<f64> = Vec::new();
    for ts in periods {
        for k in 0.. {
            let t = k as f64 * ts;
            if t >= t_final - 1e-12 {
                break;
            }
            let on_grid = ((t / dt).round() * dt - t).abs() <= 1e-12;
            if !on_grid && !off_grid.iter().any(|s| (s - t).abs() <= 1e-12) {
                off_grid.push(t);
            }
        }
    }
    let regular = (t_final / dt).round() as usize;
    assert_eq!(r.steps, regular + off_grid.len());
    // Only the regular nodes are recorded (record_every = 1).
    assert_eq!(r.t_secs.len(), regular + 1);
    // The torque changes at each master tick only: on a grid step with no tick inside, held.
    // t = 0.500, 0.502 s lie between the master's ticks 0.4995 and 0.5022 s; 0.504 s after.
    let tau = signal(&r, "tau", 0);
    let row = |k: usize| &tau[2 * k..2 * k + 2];
    assert_eq!(row(250), row(251));
    assert_ne!(row(251), row(252));
}
