//! Sampled-data controllers (`robots.i.controller.sample_period`) and robots run by a `Law`
//! (`kind = "python"`), checked against independent truths: the continuous law as `T_s → 0`
//! (first order: a zero-order hold's error is `O(T_s)`), an independent re-implementation of
//! Slotine–Li (2.3)–(2.6) with the (2.20) coupling and Θ̂ by forward Euler (the built-in
//! sampled law must be the same numbers), the tick instants `k T_s` exactly, and the paths of
//! the format errors.

use std::sync::{Arc, Mutex};

use nalgebra::DMatrix;
use netrobots_dynamics::Robot;
use netrobots_experiment::model::build_arm_model_at;
use netrobots_experiment::spec::ModelSpec;
use netrobots_experiment::{
    Control, Experiment, Law, LawError, LawInfo, Laws, Run, Sample, Status,
};
use netrobots_network::network::PARALLEL_FROM;
use netrobots_network::validate_value;
use serde_json::{Value, json};

fn arm(l: [f64; 2], m: [f64; 2]) -> Value {
    json!({"kind": "planar", "lengths": l, "masses": m, "inertias": [0.01, 0.02]})
}

/// Three two-link arms on the ring 1→2→3→1 with constant delays, (2.20), adaptation on.
fn joint_doc(ts: Option<f64>, dt: f64, t_final: f64) -> Value {
    let mut ctrl = json!({"kind": "joint", "Lambda": [2.0, 1.5], "K_t": [3.0, 2.5], "K_s": 2.0,
                          "adapt": true, "Gamma_inv": 0.05});
    if let Some(ts) = ts {
        ctrl["sample_period"] = json!(ts);
    }
    let models = [
        arm([1.0, 0.8], [1.2, 0.9]),
        arm([1.2, 1.0], [1.0, 1.1]),
        arm([0.9, 0.9], [0.8, 0.7]),
    ];
    let q0 = [[0.5, -0.2], [-0.3, 0.6], [0.2, 0.9]];
    let robots: Vec<Value> = (0..3)
        .map(|i| {
            let mut c = ctrl.clone();
            // Θ̂(0) 10 % off the model's Θ (filled in below, per model).
            c["theta0"] = json!(null);
            json!({"model": models[i], "controller": c, "q0": q0[i], "qd0": [0.1, -0.1]})
        })
        .collect();
    let mut doc = json!({
        "name": "sampled ring", "t_final": t_final, "dt": dt, "record_every": 4,
        "coupling": {"law": "2.20"},
        "trajectory": {"space": "joint", "offset": [0.1, 0.3],
                       "terms": [{"amplitude": [0.25, 0.15], "omega": [1.5, 2.0]}]},
        "robots": robots,
        "edges": {"1->2": {"delay": {"kind": "constant", "value": 0.05}},
                  "2->3": {"delay": {"kind": "constant", "value": 0.08}},
                  "3->1": {"delay": {"kind": "constant", "value": 0.11}}},
    });
    for i in 0..3 {
        let theta: Vec<f64> = theta_of(&models[i]).iter().map(|t| 1.1 * t).collect();
        doc["robots"][i]["controller"]["theta0"] = json!(theta);
    }
    doc
}

/// Two three-link arms in task space, (3.22) under time-varying delays, adaptation on.
fn task_doc(ts: Option<f64>, dt: f64, t_final: f64) -> Value {
    let model = json!({"kind": "planar", "lengths": [0.6, 0.5, 0.4], "masses": [1.0, 0.8, 0.5],
                       "inertias": [0.02, 0.02, 0.01]});
    let mut ctrl = json!({"kind": "task", "Lambda": 3.0, "K_t": 4.0, "K_J": 5.0, "K_s": 2.0,
                          "adapt": true, "Gamma_inv": 0.05,
                          "subtask": {"kind": "joint_target", "gain": 1.0, "joints": [1],
                                      "target": [0.8]}});
    if let Some(ts) = ts {
        ctrl["sample_period"] = json!(ts);
    }
    let delay = json!({"kind": "sinusoid", "mean": 0.06, "amplitude": 0.02, "omega": 3.0});
    json!({
        "name": "sampled task pair", "t_final": t_final, "dt": dt, "record_every": 4,
        "coupling": {"law": "3.22"},
        "trajectory": {"space": "task", "offset": [0.9, 0.6],
                       "terms": [{"amplitude": [0.1, 0.08], "omega": [1.0, 1.5]}]},
        "robots": [{"model": model, "controller": ctrl, "q0": [0.3, 0.9, 0.4]},
                   {"model": model, "controller": ctrl, "q0": [0.5, 0.6, 0.7]}],
        "edges": {"1->2": {"delay": delay, "d": 0.9}, "2->1": {"delay": delay, "d": 0.9}},
    })
}

fn theta_of(model: &Value) -> Vec<f64> {
    let spec: ModelSpec = serde_json::from_value(model.clone()).unwrap();
    let robot = build_arm_model_at("model", &spec).unwrap().to_robot();
    let mut theta = vec![0.0; robot.n_params()];
    robot.params(&mut theta);
    theta
}

fn run(doc: &Value) -> Run {
    validate_value(doc)
        .unwrap()
        .run(&mut Control::default())
        .unwrap()
}

fn run_with(doc: &Value, laws: Laws) -> Run {
    validate_value(doc)
        .unwrap()
        .run_with(laws, &mut Control::default())
        .unwrap()
}

fn data<'a>(r: &'a Run, name: &str, robot: usize) -> &'a [f64] {
    &r.signal(name, Some(robot)).unwrap().data
}

/// max |a − b| of signal `name` over every robot and recorded sample.
fn max_diff(a: &Run, b: &Run, name: &str, robots: usize) -> f64 {
    assert_eq!(a.t_secs, b.t_secs);
    (0..robots)
        .flat_map(|i| {
            data(a, name, i)
                .iter()
                .zip(data(b, name, i))
                .map(|(x, y)| (x - y).abs())
                .collect::<Vec<_>>()
        })
        .fold(0.0, f64::max)
}

#[test]
fn an_absent_sample_period_is_the_continuous_law_bit_for_bit() {
    // The normalized document (every default written out, `sample_period` still absent) runs
    // to the same bits as the document; the presets' fingerprints check the rest.
    for doc in [joint_doc(None, 1e-3, 0.5), task_doc(None, 1e-3, 0.5)] {
        let plan = validate_value(&doc).unwrap();
        let norm = plan.normalized();
        assert!(
            norm["robots"][0]["controller"]
                .get("sample_period")
                .is_none()
        );
        let (a, b) = (run(&doc), run(&norm));
        assert_eq!(a.steps, b.steps);
        for (x, y) in a.signals.iter().zip(&b.signals) {
            assert!(
                x.data
                    .iter()
                    .zip(&y.data)
                    .all(|(u, v)| u.to_bits() == v.to_bits())
            );
        }
    }
}

#[test]
fn sampled_runs_converge_to_the_continuous_one_at_first_order() {
    // A zero-order hold of the torque deviates by O(T_s) from the continuous law: halving T_s
    // halves the largest deviation of q over the run.
    let dt = 2.5e-4;
    for (name, doc) in [
        ("joint", joint_doc as fn(Option<f64>, f64, f64) -> Value),
        ("task", task_doc),
    ] {
        let cont = run(&doc(None, dt, 2.0));
        assert_eq!(cont.status, Status::Finished);
        let robots = cont.n_robots();
        let errs: Vec<f64> = [4.0 * 1e-3, 2e-3, 1e-3]
            .iter()
            .map(|&ts| {
                let r = run(&doc(Some(ts), dt, 2.0));
                assert_eq!(r.status, Status::Finished);
                max_diff(&r, &cont, "q", robots)
            })
            .collect();
        let ratios = [errs[0] / errs[1], errs[1] / errs[2]];
        eprintln!("{name}: max |q − q_cont| for T_s = 4, 2, 1 ms: {errs:?}, ratios {ratios:?}");
        for ratio in ratios {
            assert!(
                (1.9..2.1).contains(&ratio),
                "{name}: errors {errs:?}, ratios {ratios:?}: not first order"
            );
        }
        assert!(errs[2] > 0.0 && errs[2] < 1e-2, "{name}: {errs:?}");
    }
}

/// Slotine–Li (2.3)–(2.6) with the (2.20) coupling, written from the equations: at `t_k`,
/// `q̃ = q − q_d`, `v = q̇_d − Λ q̃`, `a = q̈_d − Λ (q̇ − q̇_d)`, `s = q̇ − v`,
/// `u = Y(q, q̇, v, a) Θ̂_k − K_t s + K_s Σ_j (s_j(t_k − T_ji) − s)`, and
/// `Θ̂_{k+1} = Θ̂_k − T_s Γ⁻¹ Yᵀ s` (forward Euler of (2.6), ERRATA 6). The model and the
/// trajectory are read from the law's info (the regressor from the dynamics crate's API).
struct SlotineLi {
    k_t: Vec<f64>,
    gamma_inv: f64,
    theta: Vec<f64>,
    lambda: Vec<f64>,
    k_s: f64,
    ts: f64,
    robot: Option<Arc<dyn Robot>>,
    traj: Vec<(Vec<f64>, Vec<f64>, Vec<f64>)>,
    offset: Vec<f64>,
    received: usize,
}

impl SlotineLi {
    fn new(k_t: Vec<f64>, gamma_inv: f64, theta0: Vec<f64>) -> Self {
        Self {
            k_t,
            gamma_inv,
            theta: theta0,
            lambda: Vec::new(),
            k_s: 0.0,
            ts: 0.0,
            robot: None,
            traj: Vec::new(),
            offset: Vec::new(),
            received: 0,
        }
    }
}

impl Law for SlotineLi {
    fn reset(&mut self, info: &LawInfo) -> Result<(), LawError> {
        let x = &info.extra;
        let mut model = x["model"].clone();
        let theta = model.as_object_mut().unwrap().remove("theta").unwrap();
        let spec: ModelSpec = serde_json::from_value(model).unwrap();
        let robot = build_arm_model_at("model", &spec).unwrap().to_robot();
        let mut t = vec![0.0; robot.n_params()];
        robot.params(&mut t);
        assert_eq!(serde_json::to_value(&t).unwrap(), theta);
        self.robot = Some(robot);
        let l = &x["controller"]["Lambda"];
        self.lambda = match l.as_f64() {
            Some(v) => vec![v; info.dof],
            None => serde_json::from_value(l.clone()).unwrap(),
        };
        self.k_s = x["controller"]["K_s"].as_f64().unwrap();
        assert_eq!(x["coupling"]["law"], "2.20");
        for e in x["edges"].as_array().unwrap() {
            assert_eq!(e["alpha"].as_f64(), Some(self.k_s));
            assert_eq!(e["beta"].as_f64(), Some(self.k_s));
        }
        self.ts = info.sample_period_secs;
        self.offset = serde_json::from_value(x["trajectory"]["offset"].clone()).unwrap();
        for term in x["trajectory"]["terms"].as_array().unwrap() {
            let get = |k: &str| -> Vec<f64> { serde_json::from_value(term[k].clone()).unwrap() };
            self.traj
                .push((get("amplitude"), get("omega"), get("phase")));
        }
        self.received = info.received.len();
        assert_eq!(info.output, ("tau", info.dof));
        Ok(())
    }

    fn sample(&mut self, s: &Sample<'_>, out: &mut [f64]) -> Result<(), LawError> {
        let n = s.q.len();
        let robot = self.robot.as_ref().unwrap();
        let (mut sv, mut v, mut a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for i in 0..n {
            let (mut qd, mut qdd, mut qddd) = (self.offset[i], 0.0, 0.0);
            for (amp, w, ph) in &self.traj {
                let arg = w[i] * s.t_secs + ph[i];
                qd += amp[i] * arg.sin();
                qdd += amp[i] * w[i] * arg.cos();
                qddd -= amp[i] * w[i] * w[i] * arg.sin();
            }
            let l = self.lambda[i];
            v[i] = qdd - l * (s.q[i] - qd);
            a[i] = qddd - l * (s.qd[i] - qdd);
            sv[i] = s.qd[i] - v[i];
        }
        let p = self.theta.len();
        let mut y = DMatrix::zeros(n, p);
        robot.regressor(s.q, s.qd, &v, &a, y.as_view_mut());
        for i in 0..n {
            let mut tau_s = 0.0;
            for e in 0..self.received {
                tau_s += self.k_s * (s.received[e * n + i] - sv[i]);
            }
            out[i] = (0..p).map(|c| y[(i, c)] * self.theta[c]).sum::<f64>() - self.k_t[i] * sv[i]
                + tau_s;
        }
        for c in 0..p {
            let yts: f64 = (0..n).map(|i| y[(i, c)] * sv[i]).sum();
            self.theta[c] -= self.ts * self.gamma_inv * yts;
        }
        Ok(())
    }
}

/// Robots `python` of `joint_doc` as `kind = "python"` tables with their own laws.
fn with_python(mut doc: Value, python: &[usize]) -> (Value, Laws) {
    let mut laws = Laws::none();
    for &i in python {
        let c = doc["robots"][i]["controller"].clone();
        let theta0: Vec<f64> = serde_json::from_value(c["theta0"].clone()).unwrap();
        let k_t: Vec<f64> = serde_json::from_value(c["K_t"].clone()).unwrap();
        laws.0.insert(
            i,
            Box::new(SlotineLi::new(
                k_t,
                c["Gamma_inv"].as_f64().unwrap(),
                theta0,
            )),
        );
        doc["robots"][i]["controller"] = json!({"kind": "python", "Lambda": c["Lambda"],
            "K_s": c["K_s"], "sample_period": c["sample_period"]});
    }
    (doc, laws)
}

#[test]
fn a_rust_law_of_the_equations_gives_the_built_in_sampled_run() {
    let doc = joint_doc(Some(1e-3), 5e-4, 3.0);
    let built_in = run(&doc);
    assert_eq!(built_in.status, Status::Finished);
    for python in [&[0][..], &[0, 1, 2]] {
        let (pdoc, laws) = with_python(doc.clone(), python);
        let r = run_with(&pdoc, laws);
        assert_eq!(r.status, Status::Finished);
        let dq = max_diff(&r, &built_in, "q", 3);
        let dtau = max_diff(&r, &built_in, "tau", 3);
        eprintln!("python robots {python:?}: max |Δq| = {dq:e}, max |Δτ| = {dtau:e}");
        assert!(dq <= 1e-9, "python robots {python:?}: max |Δq| = {dq:e}");
        assert!(
            dtau <= 1e-7,
            "python robots {python:?}: max |Δτ| = {dtau:e}"
        );
        // The storage function needs the python robots' K_t and Θ̂: unknown, not made up.
        let v = &r.signal("storage", None).unwrap().data;
        assert!(v.iter().all(|x| x.is_nan()));
        assert!(r.metrics["storage_max_increase"].is_nan());
        assert!(data(&r, "theta_hat", python[0]).iter().all(|x| x.is_nan()));
    }
    // and it is sampled: the continuous law is a different run.
    let cont = run(&joint_doc(None, 5e-4, 3.0));
    assert!(max_diff(&cont, &built_in, "q", 3) > 1e-6);
}

/// A law that returns `tau = (0, 0)` (or whatever `bad` says) and records its ticks.
struct Probe {
    ticks: Arc<Mutex<Vec<f64>>>,
    bad: fn(f64) -> Result<[f64; 2], LawError>,
}

impl Law for Probe {
    fn reset(&mut self, info: &LawInfo) -> Result<(), LawError> {
        assert_eq!(info.role, "robot");
        assert_eq!(info.received.len(), 1);
        assert_eq!(info.received[0], ("2->1".to_owned(), 2));
        Ok(())
    }
    fn sample(&mut self, s: &Sample<'_>, out: &mut [f64]) -> Result<(), LawError> {
        self.ticks.lock().unwrap().push(s.t_secs);
        out.copy_from_slice(&(self.bad)(s.t_secs)?);
        Ok(())
    }
}

/// Two arms, (2.14) without delays, robot 0 a python robot at `ts`.
fn probe_doc(ts: f64, dt: f64, t_final: f64) -> Value {
    let a = arm([1.0, 0.8], [1.2, 0.9]);
    json!({
        "name": "probe", "t_final": t_final, "dt": dt,
        "coupling": {"law": "2.14"},
        "trajectory": {"space": "joint", "offset": [0.1, 0.3]},
        "robots": [{"model": a, "controller": {"kind": "python", "Lambda": 2.0,
                                                "sample_period": ts}},
                   {"model": a, "controller": {"kind": "joint", "Lambda": 2.0, "K_t": 3.0,
                                                "adapt": false}, "q0": [0.4, 0.1]}],
        "edges": {"1->2": {}, "2->1": {}},
    })
}

fn probe_run(
    ts: f64,
    dt: f64,
    t_final: f64,
    bad: fn(f64) -> Result<[f64; 2], LawError>,
) -> (Run, Vec<f64>) {
    let ticks = Arc::new(Mutex::new(Vec::new()));
    let mut laws = Laws::none();
    laws.0.insert(
        0,
        Box::new(Probe {
            ticks: ticks.clone(),
            bad,
        }),
    );
    let r = run_with(&probe_doc(ts, dt, t_final), laws);
    let t = ticks.lock().unwrap().clone();
    (r, t)
}

#[test]
fn every_tick_is_landed_when_the_period_is_off_the_step_grid() {
    let (ts, dt) = (1.5e-3, 1e-3);
    let (r, seen) = probe_run(ts, dt, 0.3, |_| Ok([0.0, 0.0]));
    assert_eq!(r.status, Status::Finished);
    let ticks: Vec<f64> = (0..)
        .map(|k| k as f64 * ts)
        .take_while(|&t| t <= 0.3) // the last, at t_final, too
        .collect();
    assert_eq!(seen.len(), ticks.len(), "last seen {:?}", seen.last());
    for (a, b) in seen.iter().zip(&ticks) {
        assert_eq!(a.to_bits(), b.to_bits(), "ticks are k T_s exactly");
    }
    let off_grid = ticks
        .iter()
        .filter(|&&t| ((t / dt).round() * dt - t).abs() > 1e-12)
        .count();
    assert_eq!(off_grid, 100);
    // Steps end on every node of the grid and on every tick off it (the one at t_final is
    // on the grid).
    assert_eq!(r.steps, 300 + off_grid);
    // The recorded torque of the python robot is what its law returned (held).
    assert!(data(&r, "tau", 0).iter().all(|&u| u == 0.0));
}

#[test]
fn a_law_returning_nan_or_an_error_stops_the_run_at_that_tick() {
    let (r, _) = probe_run(1e-3, 5e-4, 1.0, |t| {
        Ok(if t >= 0.0105 {
            [0.0, f64::NAN]
        } else {
            [0.0, 0.0]
        })
    });
    match &r.status {
        Status::Failed { t_secs, reason } => {
            assert!((t_secs - 0.011).abs() < 1e-12, "{t_secs}");
            assert!(
                reason.contains("controllers[0] returned tau[1] = NaN"),
                "{reason}"
            );
        }
        s => panic!("{s:?}"),
    }
    // The partial recording is kept, up to the tick.
    let t = &r.t_secs;
    assert!(
        (t.last().unwrap() - 0.011).abs() < 1e-12 && t.len() == 23,
        "{:?}",
        t.last()
    );
    assert!(data(&r, "q", 1).iter().all(|v| v.is_finite()));

    let (r, _) = probe_run(1e-3, 5e-4, 1.0, |t| {
        if t >= 0.02 {
            Err(LawError("boom".into()))
        } else {
            Ok([0.0, 0.0])
        }
    });
    match &r.status {
        Status::Failed { t_secs, reason } => {
            assert!((t_secs - 0.02).abs() < 1e-12, "{t_secs}");
            assert!(
                reason.contains("controllers[0]") && reason.contains("boom"),
                "{reason}"
            );
        }
        s => panic!("{s:?}"),
    }
}

#[test]
fn format_errors_name_the_field() {
    let path = |doc: &Value| validate_value(doc).unwrap_err().path().to_owned();
    let mut d = joint_doc(Some(1e-3), 5e-4, 1.0);
    d["robots"][0]["controller"]["sample_period"] = json!(1e-4);
    assert_eq!(path(&d), "robots.0.controller.sample_period");
    d["robots"][0]["controller"]["sample_period"] = json!(-1e-3);
    assert_eq!(path(&d), "robots.0.controller.sample_period");
    d["robots"][0]["controller"]["sample_period"] = json!(0.0);
    assert_eq!(path(&d), "robots.0.controller.sample_period");
    // Any period ≥ dt is taken, on the step grid or off it.
    d["robots"][0]["controller"]["sample_period"] = json!(7.3e-4);
    if let Err(e) = validate_value(&d) {
        panic!("{e:?}");
    }

    let ok = probe_doc(1e-3, 5e-4, 1.0);
    let mut d = ok.clone();
    d["robots"][0]["controller"]
        .as_object_mut()
        .unwrap()
        .remove("sample_period");
    assert_eq!(path(&d), "robots.0.controller.sample_period");
    for (field, value) in [
        ("K_t", json!(3.0)),
        ("adapt", json!(false)),
        ("Gamma_inv", json!(0.05)),
        ("theta0", json!([1.0, 1.0, 1.0, 1.0, 1.0])),
        ("K_J", json!(1.0)),
    ] {
        let mut d = ok.clone();
        d["robots"][0]["controller"][field] = value;
        assert_eq!(path(&d), format!("robots.0.controller.{field}"));
    }
    // A built-in controller still needs K_t.
    let mut d = ok.clone();
    d["robots"][1]["controller"]
        .as_object_mut()
        .unwrap()
        .remove("K_t");
    assert_eq!(path(&d), "robots.1.controller.K_t");
    // Task space: a python robot sends s_i of (2.4), joint space only.
    let mut d = task_doc(None, 1e-3, 1.0);
    d["robots"][0]["controller"] = json!({"kind": "python", "Lambda": 2.0, "sample_period": 1e-3});
    assert_eq!(path(&d), "robots.0.controller.kind");
    // A python robot needs its law at run time; a law for a built-in robot is refused.
    let plan = validate_value(&ok).unwrap();
    let err = plan
        .run_with(Laws::none(), &mut Control::default())
        .unwrap_err();
    assert_eq!(err.path(), "robots.0.controller");
    let mut laws = Laws::none();
    laws.0
        .insert(0, Box::new(SlotineLi::new(vec![], 0.0, vec![])));
    laws.0
        .insert(1, Box::new(SlotineLi::new(vec![], 0.0, vec![])));
    let err = plan.run_with(laws, &mut Control::default()).unwrap_err();
    assert_eq!(err.path(), "controllers[1]");
}

#[test]
fn a_large_sampled_network_gives_the_same_bits_on_any_thread_count() {
    let n = PARALLEL_FROM + 10;
    let doc = json!({
        "name": "parallel sampled", "t_final": 0.03, "dt": 5e-4, "record_every": 5,
        "coupling": {"law": "2.20", "allow_unbalanced": true},
        "trajectory": {"space": "joint", "offset": [0.0, 0.3],
                       "terms": [{"amplitude": [0.25, 0.15], "omega": [0.5, 0.8]}]},
        "network": {
            "topology": "random", "n": n, "degree": 3.0, "seed": 5, "q0_spread": 0.4,
            "robot": {"q0": [0.0, 0.3],
                      "model": {"kind": "planar", "lengths": [1.2, 0.9], "masses": [1.1, 0.7],
                                "inertias": [0.01, 0.02]},
                      "controller": {"kind": "joint", "Lambda": 2.0, "K_t": 3.0, "K_s": 1.0,
                                     "adapt": true, "Gamma_inv": 0.05,
                                     "sample_period": 1.3e-3}},
            "edge": {"delay": {"kind": "constant", "value": 0.01}},
        },
    });
    let plan = validate_value(&doc).unwrap();
    let run_on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| plan.run(&mut Control::default()).unwrap())
    };
    let one = run_on(1);
    assert_eq!(one.status, Status::Finished);
    let many = run_on(2);
    for (a, b) in one.signals.iter().zip(&many.signals) {
        assert!(
            a.data
                .iter()
                .zip(&b.data)
                .all(|(x, y)| x.to_bits() == y.to_bits()),
            "{}[{:?}]",
            a.name,
            a.robot
        );
    }
}

/// A law that records what it receives and returns no torque.
struct Recorder(Arc<Mutex<Vec<Vec<f64>>>>);

impl Law for Recorder {
    fn reset(&mut self, _: &LawInfo) -> Result<(), LawError> {
        Ok(())
    }
    fn sample(&mut self, s: &Sample<'_>, out: &mut [f64]) -> Result<(), LawError> {
        self.0.lock().unwrap().push(s.received.to_vec());
        out.fill(0.0);
        Ok(())
    }
}

#[test]
fn over_a_packet_link_a_python_law_receives_the_last_packet() {
    // Ticks at 1 kHz, packets every 10 ms over a 0.05 s delay: the law sees each packet held
    // until the next arrives, so what it receives changes at most once per packet.
    let t_final = 0.5;
    let changes = |link: Option<Value>| {
        let mut doc = probe_doc(1e-3, 5e-4, t_final);
        doc["edges"]["2->1"] = json!({"delay": {"kind": "constant", "value": 0.05}});
        if let Some(l) = link {
            doc["edges"]["2->1"]["link"] = l;
        }
        let seen = Arc::new(Mutex::new(Vec::new()));
        let mut laws = Laws::none();
        laws.0.insert(0, Box::new(Recorder(seen.clone())));
        assert_eq!(run_with(&doc, laws).status, Status::Finished);
        let seen = seen.lock().unwrap().clone();
        assert_eq!(seen.len(), 501);
        seen.windows(2).filter(|w| w[0] != w[1]).count()
    };
    let continuous = changes(None);
    let packets = changes(Some(json!({"sample_period": 0.01})));
    // (t_final − delay) / 10 ms packets arrive in the run, each one change at most.
    assert!(
        (40..=46).contains(&packets),
        "{packets} changes over the link"
    );
    assert!(continuous > 400, "{continuous} changes without it");
}
