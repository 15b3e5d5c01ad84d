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
