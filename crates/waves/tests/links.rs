//! Packet links on Chapter 5's channels (`setpoint.link_forward` / `link_backward`, issue 19):
//! errors name the field; without loss the packet loop tends to the continuous one as T_s → 0 at
//! first order; a lossy link is counted and reproducible from the scenario's seed.

mod common;

use netrobots_experiment::{Control, Experiment, Run, Status};
use netrobots_waves::doc::validate_setpoint_value;
use serde_json::{Value, json};

fn doc(link: Option<Value>, t_final: f64) -> Value {
    let mut v = common::document("ch5.position_feedback");
    v["t_final"] = json!(t_final);
    if let Some(l) = link {
        v["setpoint"]["link_forward"] = l.clone();
        v["setpoint"]["link_backward"] = l;
    }
    v
}

fn run(v: &Value) -> Run {
    let plan = validate_setpoint_value(v).unwrap_or_else(|e| panic!("{e}"));
    let r = plan.run(&mut Control::default()).unwrap();
    assert_eq!(r.status, Status::Finished);
    r
}

fn q(r: &Run) -> Vec<f64> {
    r.signal("q", Some(0)).unwrap().data.clone()
}

#[test]
fn link_fields_are_checked_naming_their_path() {
    let v = doc(
        Some(json!({"sample_period": 1e-3, "loss": {"kind": "bernoulli", "p": -0.1}})),
        1.0,
    );
    let e = validate_setpoint_value(&v).unwrap_err();
    assert_eq!(e.path(), "setpoint.link_forward.loss.p");
    let v = doc(Some(json!({"sample_period": 1e-4})), 1.0);
    assert_eq!(
        validate_setpoint_value(&v).unwrap_err().path(),
        "setpoint.link_forward.sample_period"
    );
}

#[test]
fn the_packet_loop_tends_to_the_continuous_one_at_first_order() {
    let cont = q(&run(&doc(None, 3.0)));
    let mut errs = Vec::new();
    for ts in [8e-3, 4e-3, 2e-3] {
        let got = q(&run(&doc(Some(json!({"sample_period": ts})), 3.0)));
        errs.push(
            got.iter()
                .zip(&cont)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max),
        );
    }
    for w in errs.windows(2) {
        let ratio = w[0] / w[1];
        assert!((1.6..2.4).contains(&ratio), "first order in T_s: {errs:?}");
    }
}

#[test]
fn a_lossy_link_is_counted_and_reproducible() {
    let lossy = json!({"sample_period": 1e-3, "loss": {"kind": "bernoulli", "p": 0.2},
                       "jitter": {"kind": "uniform", "max": 0.004}});
    let v = doc(Some(lossy), 4.0);
    let (a, b) = (run(&v), run(&v));
    assert_eq!(q(&a), q(&b));
    // 2 links × 4000 samples, 20 % lost: binomial sd ≈ 36.
    let lost = a.metrics["packets_lost"];
    assert_eq!(a.metrics["packets_sent"], 8000.0);
    assert!((lost - 1600.0).abs() < 200.0, "{lost}");
    let mut w = v.clone();
    w["seed"] = json!(3);
    assert_ne!(q(&run(&w)), q(&a));
}

#[test]
fn a_linked_channel_records_its_energy_terms() {
    // Without a link there are no per-channel terms; with one they add up to storage.channel,
    // and over a lossless 1 kHz link with jitter the pair is sent minus delivered: at t = 0
    // nothing was sent (0); at 0.1 s, before z2 reaches the robot (T2(0) = 0.15 s under (5.40)),
    // the backward channel holds all it was sent and the robot has sent nothing.
    let plain = run(&doc(None, 1.0));
    assert!(plain.signal("storage.channel_forward", None).is_none());
    let link = json!({"sample_period": 1e-3, "jitter": {"kind": "uniform", "max": 0.002}});
    let r = run(&doc(Some(link), 1.0));
    let f = &r.signal("storage.channel_forward", None).unwrap().data;
    let b = &r.signal("storage.channel_backward", None).unwrap().data;
    let c = &r.signal("storage.channel", None).unwrap().data;
    for i in 0..c.len() {
        assert!(
            (f[i] + b[i] - c[i]).abs() <= 1e-12 * (1.0 + c[i].abs()),
            "{i}"
        );
    }
    assert_eq!(c[0], 0.0);
    let t = &r.t_secs;
    let before = t.iter().position(|&s| s >= 0.1).unwrap();
    assert!(
        b[before] > 1.0 && f[before].abs() < 1e-12,
        "{} {}",
        b[before],
        f[before]
    );
}
