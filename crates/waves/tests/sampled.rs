//! The remote controller as a sampled-data controller (`setpoint.controller`, issue 16):
//! absent = the continuous law; the sampled run tends to the continuous one at first order in
//! `T_s`; a law written here from (5.28)–(5.31) gives the built-in sampled run; a law's errors
//! and non-finite outputs stop the run at the tick with what was recorded; format errors name
//! their paths; every tick and every arrival of the held wave is landed on.

use netrobots_dde::DelayModel;
use netrobots_experiment::law::{Law, LawError, LawInfo, Sample};
use netrobots_experiment::{Control, Experiment, Laws, Run, Status};
use netrobots_waves::doc::validate_setpoint_value;
use netrobots_waves::{SetpointResult, SetpointScenario};
use serde_json::{Value, json};

mod common;
use common::document;

/// A preset's document with its run shortened to `t_final` and the controller table given.
fn doc(name: &str, t_final: f64, controller: Option<Value>) -> Value {
    let mut v = document(name);
    v["t_final"] = json!(t_final);
    if let Some(c) = controller {
        v["setpoint"]["controller"] = c;
    }
    v
}

fn run(v: &Value, laws: Laws) -> Run {
    let plan = validate_setpoint_value(v).unwrap();
    plan.run_with(laws, &mut Control::default()).unwrap()
}

fn scenario(v: &Value) -> SetpointScenario {
    validate_setpoint_value(v).unwrap().scenario().clone()
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn an_absent_sample_period_is_the_continuous_law_bit_for_bit() {
    for name in ["ch5.scattering", "ch5.position_feedback", "ch5.direct"] {
        let plain = run(&doc(name, 1.0, None), Laws::none());
        let builtin = run(
            &doc(name, 1.0, Some(json!({"kind": "builtin"}))),
            Laws::none(),
        );
        assert_eq!(plain.steps, builtin.steps, "{name}");
        for (a, b) in plain.signals.iter().zip(&builtin.signals) {
            assert_eq!(a.name, b.name);
            let same = a
                .data
                .iter()
                .zip(&b.data)
                .all(|(x, y)| x.to_bits() == y.to_bits());
            assert!(same, "{name}: {} differs", a.name);
        }
    }
}

/// `max |q_sampled − q_continuous|` over the recorded nodes (the same dt, the same grid).
fn sampled_error(name: &str, dt: f64, ts: f64, t_final: f64) -> f64 {
    let mut c = scenario(&doc(name, t_final, None));
    c.dt_secs = dt;
    c.record_every = 1;
    let mut s = c.clone();
    s.sample_period_secs = Some(ts);
    let (rc, rs) = (c.run().unwrap(), s.run().unwrap());
    assert_eq!(rs.status, netrobots_waves::Status::Finished);
    // Compare at the grid's nodes (the sampled run lands more steps: its tick arrivals).
    let at = |r: &SetpointResult, t: f64| {
        let i = r.t_secs.iter().position(|&x| (x - t).abs() < 1e-9).unwrap();
        r.row(&r.q, i).to_vec()
    };
    let mut worst = 0.0f64;
    for k in 1..=(t_final / (4.0 * ts)).round() as usize {
        let t = k as f64 * 4.0 * ts;
        worst = worst.max(max_diff(&at(&rc, t), &at(&rs, t)));
    }
    worst
}

#[test]
fn the_sampled_run_tends_to_the_continuous_one_at_first_order_in_the_sample_period() {
    // The continuous law sampled at t_k and held is an O(T_s) perturbation of the torque:
    // halving T_s halves the deviation.
    for name in ["ch5.scattering", "ch5.position_feedback"] {
        let h = 1e-3;
        let e: Vec<f64> = [4.0 * h, 2.0 * h, h]
            .iter()
            .map(|&ts| sampled_error(name, 2.5e-4, ts, 2.0))
            .collect();
        let (r1, r2) = (e[0] / e[1], e[1] / e[2]);
        eprintln!("{name}: errors {e:?}, ratios {r1:.3} {r2:.3}");
        for r in [r1, r2] {
            assert!((r - 2.0).abs() < 0.25, "{name}: ratio {r}");
        }
    }
}

/// Chapter 5's position-feedback controller written from the dissertation's equations:
/// (5.28) `y_c = K1 u_c + K2 (q(t − T1) − q_d)`, the scattering (5.4) at the controller,
/// `v2 = (y_c + b u_c)/√(2b)` and `z2 = (y_c − b u_c)/√(2b)`, solved for the wave it sends.
struct PositionFeedback {
    k1: Vec<f64>,
    k2: Vec<f64>,
    b: f64,
    q_d: Vec<f64>,
    n: usize,
}

impl PositionFeedback {
    fn new() -> Self {
        Self {
            k1: vec![],
            k2: vec![],
            b: 0.0,
            q_d: vec![],
            n: 0,
        }
    }
}

fn nums(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

impl Law for PositionFeedback {
    fn reset(&mut self, info: &LawInfo) -> Result<(), LawError> {
        assert_eq!(info.role, "controller");
        assert_eq!(info.output, ("z2", info.dof));
        let names: Vec<&str> = info.received.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["v2", "q"]);
        let e = &info.extra;
        assert_eq!(e["architecture"], "position_feedback");
        assert_eq!(e["model"]["kind"], "omni");
        assert_eq!(e["model"]["theta"].as_array().unwrap().len(), 8);
        assert_eq!(e["controller"]["kind"], "python");
        assert!(e["scenario"].is_string() && e["delay_forward"]["kind"] == "sinusoid");
        self.k1 = nums(&e["K1"]);
        self.k2 = nums(&e["K2"]);
        self.b = e["b"].as_f64().unwrap();
        self.q_d = nums(&e["q_d"]);
        self.n = info.dof;
        Ok(())
    }

    fn sample(&mut self, s: &Sample<'_>, out: &mut [f64]) -> Result<(), LawError> {
        let n = self.n;
        let (v2, q) = (&s.received[..n], &s.received[n..2 * n]);
        let r = (2.0 * self.b).sqrt();
        for i in 0..n {
            // √(2b) v2 = y_c + b u_c = (K1 + b) u_c + K2 (q − q_d): the controller's input.
            let spring = self.k2[i] * (q[i] - self.q_d[i]);
            let u_c = (r * v2[i] - spring) / (self.k1[i] + self.b);
            // v2 − z2 = √(2b) u_c.
            out[i] = v2[i] - r * u_c;
        }
        Ok(())
    }
}

fn signal<'a>(r: &'a Run, name: &str) -> &'a [f64] {
    &r.signals.iter().find(|s| s.name == name).unwrap().data
}

#[test]
fn a_law_written_from_5_28_to_5_31_gives_the_built_in_sampled_controller() {
    let built_in = run(
        &doc(
            "ch5.position_feedback",
            20.0,
            Some(json!({"sample_period": 1e-3})),
        ),
        Laws::none(),
    );
    let v = doc(
        "ch5.position_feedback",
        20.0,
        Some(json!({"kind": "python", "sample_period": 1e-3})),
    );
    let mut laws = Laws::none();
    laws.0.insert(0, Box::new(PositionFeedback::new()));
    let law = run(&v, laws);
    assert_eq!(
        (&built_in.status, &law.status),
        (&Status::Finished, &Status::Finished)
    );
    assert_eq!(built_in.steps, law.steps);
    let mut worst = 0.0f64;
    for name in [
        "q", "qd", "tau", "x_c", "u_c", "y_c", "v1", "z1", "z2", "v2",
    ] {
        let d = max_diff(signal(&built_in, name), signal(&law, name));
        worst = worst.max(d);
        assert!(d <= 1e-9, "{name}: {d:e}");
    }
    eprintln!("law vs built-in sampled, 20 s at 1 kHz: max difference {worst:e}");
    assert!(built_in.metrics["final_error"] < 1e-2);
    // The storage terms that need the controller's gains are NaN with an external law, the
    // others are the built-in run's.
    for name in [
        "storage",
        "storage.potential",
        "storage.dissipated_control",
        "storage.balance",
    ] {
        assert!(signal(&law, name).iter().all(|x| x.is_nan()), "{name}");
    }
    for name in [
        "storage.kinetic",
        "storage.channel",
        "storage.dissipated_natural",
    ] {
        assert!(
            max_diff(signal(&built_in, name), signal(&law, name)) < 1e-9,
            "{name}"
        );
    }
}

#[test]
fn the_held_signals_obey_the_scattering_identities_and_x_c_is_forward_euler() {
    // Scattering, T_s = dt, every step recorded: each node is a tick.
    let mut v = doc("ch5.scattering", 2.0, Some(json!({"sample_period": 2e-3})));
    v["dt"] = json!(2e-3);
    v["record_every"] = json!(1);
    let r = run(&v, Laws::none());
    let b = validate_setpoint_value(&v).unwrap().scenario().b;
    let s2b = (2.0 * b).sqrt();
    let (uc, yc, z2, v2, xc) = (
        signal(&r, "u_c"),
        signal(&r, "y_c"),
        signal(&r, "z2"),
        signal(&r, "v2"),
        signal(&r, "x_c"),
    );
    for i in 0..uc.len() {
        // (5.4): v2 − z2 = √(2b) u_c, v2 + z2 = √(2/b) y_c.
        assert!((v2[i] - z2[i] - s2b * uc[i]).abs() < 1e-9 * (1.0 + v2[i].abs()));
        assert!((v2[i] + z2[i] - (2.0 / b).sqrt() * yc[i]).abs() < 1e-9 * (1.0 + yc[i].abs()));
    }
    // x_c(t_{k+1}) = x_c(t_k) + T_s u_c,k on every tick interval.
    let n = 3;
    let t = &r.t_secs;
    for k in 0..t.len() - 1 {
        for j in 0..n {
            let h = t[k + 1] - t[k];
            let want = xc[k * n + j] + h * uc[k * n + j];
            assert!((xc[(k + 1) * n + j] - want).abs() < 1e-12, "t = {}", t[k]);
        }
    }
}

/// A law that returns its wave, or NaN / an error from the `k`-th sample on.
struct Faulty {
    from: usize,
    nan: bool,
    calls: usize,
}

impl Law for Faulty {
    fn reset(&mut self, _: &LawInfo) -> Result<(), LawError> {
        Ok(())
    }
    fn sample(&mut self, _: &Sample<'_>, out: &mut [f64]) -> Result<(), LawError> {
        self.calls += 1;
        out.fill(0.0);
        if self.calls > self.from {
            if self.nan {
                out[1] = f64::NAN;
            } else {
                return Err(LawError("ZeroDivisionError: boom".into()));
            }
        }
        Ok(())
    }
}

#[test]
fn a_law_returning_nan_or_raising_stops_the_run_at_that_tick_with_the_recording_kept() {
    for nan in [true, false] {
        let v = doc(
            "ch5.scattering",
            2.0,
            Some(json!({"kind": "python", "sample_period": 1e-3})),
        );
        let mut laws = Laws::none();
        laws.0.insert(
            0,
            Box::new(Faulty {
                from: 513,
                nan,
                calls: 0,
            }),
        );
        let r = run(&v, laws);
        let Status::Failed { t_secs, reason } = &r.status else {
            panic!("{:?}", r.status)
        };
        assert!((t_secs - 0.513).abs() < 1e-12, "{t_secs}");
        let want = if nan {
            "controllers[0] returned z2[1] = NaN at t = 0.513 s"
        } else {
            "controllers[0] raised at t = 0.513 s: ZeroDivisionError: boom"
        };
        assert_eq!(reason, want);
        let last = *r.t_secs.last().unwrap();
        assert!(
            (last - 0.513).abs() < 1e-12 && r.t_secs.len() > 10,
            "{last}"
        );
    }
}

#[test]
fn format_errors_name_their_paths() {
    let path = "setpoint.controller.sample_period";
    let cases = [
        (json!({"sample_period": 5e-4}), path),
        (json!({"sample_period": -1e-3}), path),
        (json!({"sample_period": 0.0}), path),
        (json!({"kind": "python"}), path),
        (json!({"kind": "matlab"}), "setpoint.controller.kind"),
        (json!({"period": 1e-3}), "setpoint.controller.period"),
        (json!({"sample_period": "1 ms"}), path),
    ];
    for (c, want) in cases {
        let v = doc("ch5.scattering", 1.0, Some(c.clone()));
        let err = validate_setpoint_value(&v).unwrap_err();
        assert_eq!(err.path(), want, "{c}: {err}");
    }
    // A Python controller without its object, an object for a built-in controller.
    let v = doc(
        "ch5.scattering",
        1.0,
        Some(json!({"kind": "python", "sample_period": 1e-3})),
    );
    let plan = validate_setpoint_value(&v).unwrap();
    let err = plan.start_with(Laws::none()).err().unwrap();
    assert_eq!(err.path(), "setpoint.controller.kind");
    let v = doc("ch5.scattering", 1.0, Some(json!({"sample_period": 1e-3})));
    let plan = validate_setpoint_value(&v).unwrap();
    let mut laws = Laws::none();
    laws.0.insert(0, Box::new(PositionFeedback::new()));
    assert_eq!(
        plan.start_with(laws).err().unwrap().path(),
        "controllers[0]"
    );
}

#[test]
fn every_tick_and_every_arrival_of_the_held_wave_is_landed_off_the_grid() {
    // dt = 1 ms, T_s = 1.3 ms (off the grid), constant delays: the steps end on the grid, on
    // every tick k T_s and on every arrival k T_s + T2 of the held z2 at the robot.
    let mut s = scenario(&doc("ch5.scattering", 0.6, None));
    let (ts, dt) = (1.3e-3, 1e-3);
    s.sample_period_secs = Some(ts);
    s.dt_secs = dt;
    let t2 = s.t2.max_delay_secs();
    let r = s.run().unwrap();
    let mut events: Vec<f64> = (1..=600).map(|k| k as f64 * dt).collect();
    for k in 0.. {
        let t = k as f64 * ts;
        if t >= 0.6 {
            break;
        }
        events.push(t);
        if t + t2 < 0.6 {
            events.push(t + t2);
        }
    }
    events.sort_by(f64::total_cmp);
    events.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    events.retain(|&t| t > 1e-9);
    // One step ends on each (the regular nodes alone are recorded).
    assert_eq!(r.steps, events.len());
    assert!(events.len() > 600 + 600 / 2, "{}", events.len());
}
