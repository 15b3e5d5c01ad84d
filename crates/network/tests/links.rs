//! Packet links on the edges of a Chapter 2 network (`edges."j->i".link`, issue 19): the format's
//! errors name the field; without loss the packet channel tends to the continuous one as
//! T_s → 0 at first order (a zero-order hold lags by T_s / 2); a lossy, jittery link still
//! synchronizes the network and counts its packets as the loss model says; the same seed gives
//! the same run and another seed another.

mod common;

use netrobots_experiment::{Run, Status};
use netrobots_network::{Scenario, simulate};
use serde_json::{Value, json};

fn net(link: Option<Value>) -> Value {
    let mut v = common::joint_net(2, "2.20", false, 6.0, 1e-3);
    common::set_delays(
        &mut v,
        &[
            ("1->2", json!({"kind": "constant", "value": 0.2})),
            ("2->1", json!({"kind": "constant", "value": 0.15})),
        ],
    );
    if let Some(l) = link {
        for key in ["1->2", "2->1"] {
            v["edges"][key]["link"] = l.clone();
        }
    }
    v
}

fn run(v: &Value) -> Run {
    let r = simulate(&Scenario::from_value(v).unwrap()).unwrap();
    assert_eq!(r.status, Status::Finished, "{:?}", r.warnings);
    r
}

fn final_q(r: &Run) -> Vec<f64> {
    (0..2)
        .flat_map(|i| {
            common::sig(r, "q", i)
                .iter()
                .rev()
                .take(2)
                .copied()
                .collect::<Vec<_>>()
        })
        .collect()
}

fn err(v: &Value) -> netrobots_experiment::SimError {
    netrobots_network::validate_value(v).unwrap_err()
}

#[test]
fn link_fields_are_checked_naming_their_path() {
    let mut v = net(Some(
        json!({"sample_period": 1e-3, "loss": {"kind": "bernoulli", "p": 1.5}}),
    ));
    assert_eq!(err(&v).path(), "edges.1->2.link.loss.p");
    v = net(Some(json!({"sample_period": 1e-4})));
    assert_eq!(err(&v).path(), "edges.1->2.link.sample_period");
    v = net(Some(json!({"sample_period": 1e-3, "queue": 3})));
    assert_eq!(err(&v).path(), "edges.1->2.link.queue");
    // A link on an edge without delay.
    v = common::joint_net(2, "2.20", false, 1.0, 1e-3);
    v["edges"]["1->2"]["link"] = json!({"sample_period": 1e-3});
    assert_eq!(err(&v).path(), "edges.1->2.link");
}

#[test]
fn the_packet_channel_tends_to_the_continuous_one_at_first_order() {
    let cont = final_q(&run(&net(None)));
    let mut errs = Vec::new();
    for ts in [8e-3, 4e-3, 2e-3] {
        let q = final_q(&run(&net(Some(json!({"sample_period": ts})))));
        errs.push(
            q.iter()
                .zip(&cont)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max),
        );
    }
    for w in errs.windows(2) {
        let ratio = w[0] / w[1];
        assert!((1.7..2.3).contains(&ratio), "first order in T_s: {errs:?}");
    }
}

#[test]
fn a_lossy_jittery_link_still_synchronizes_and_counts_its_packets() {
    let lossy = json!({"sample_period": 1e-3, "loss": {"kind": "bernoulli", "p": 0.1},
                       "jitter": {"kind": "uniform", "max": 0.01}});
    let mut v = net(Some(lossy));
    v["t_final"] = json!(20.0);
    let r = run(&v);
    let m = &r.metrics;
    // 2 links × 20 000 samples, 10 % lost: binomial sd ≈ 60.
    assert_eq!(m["packets_sent"], 40_000.0);
    let lost = m["packets_lost"];
    assert!((lost - 4_000.0).abs() < 300.0, "{lost}");
    assert!(
        m["packets_reordered"] > 0.0,
        "uniform jitter of 10 periods reorders"
    );
    assert!(m["sync_error_final"] < 1e-2, "{}", m["sync_error_final"]);
    assert!(r.info["links"]["1->2"]["sent"].as_u64() == Some(20_000));
}

#[test]
fn the_same_seed_gives_the_same_run_and_another_seed_another() {
    let lossy = json!({"sample_period": 2e-3, "loss": {"kind": "bernoulli", "p": 0.2}});
    let v = net(Some(lossy));
    let (a, b) = (final_q(&run(&v)), final_q(&run(&v)));
    assert_eq!(a, b);
    let mut w = v.clone();
    w["seed"] = json!(1);
    assert_ne!(final_q(&run(&w)), a);
}
