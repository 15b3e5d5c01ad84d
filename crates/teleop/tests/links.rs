//! Packet links on Chapter 4's channels (`teleop.link_master_to_slave` /
//! `teleop.link_slave_to_master`, issue 19): errors name the field; an absent link and a
//! `sample_period = 0` link are the continuous channel bit for bit; without loss or jitter the
//! packet loop tends to the continuous one as T_s → 0 at first order (a zero-order hold lags by
//! T_s / 2 on average); a Bernoulli loss is counted (one packet per sample, the losses within
//! binomial bounds) and reproducible from the scenario's seed; with `hold = "zero"` an expired
//! packet's `Ẋ` reads zero while its `X` is held.

mod common;

use netrobots_experiment::{Control, Experiment, Run, Status};
use netrobots_teleop::doc::validate_teleop_value;
use serde_json::{Value, json};

/// `ch4.teleop_damping` (Theorem 4.2: damping operator, free space) cut to `t_final`, with
/// `link` on both channels.
fn doc(link: Option<Value>, t_final: f64, dt: f64) -> Value {
    let mut v = common::document("ch4.teleop_damping");
    v["t_final"] = json!(t_final);
    v["dt"] = json!(dt);
    v["record_every"] = json!(1);
    if let Some(l) = link {
        v["teleop"]["link_master_to_slave"] = l.clone();
        v["teleop"]["link_slave_to_master"] = l;
    }
    v
}

fn run(v: &Value) -> Run {
    let plan = validate_teleop_value(v).unwrap_or_else(|e| panic!("{e}"));
    let r = plan.run(&mut Control::default()).unwrap();
    assert_eq!(r.status, Status::Finished);
    r
}

fn sig(r: &Run, name: &str, robot: usize) -> Vec<f64> {
    r.signal(name, Some(robot)).unwrap().data.clone()
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn link_fields_are_checked_naming_their_path() {
    let path = |link: Value, which: &str| {
        let mut v = doc(None, 1.0, 2e-3);
        v["teleop"][which] = link;
        validate_teleop_value(&v).unwrap_err().path().to_owned()
    };
    let m2s = "link_master_to_slave";
    let s2m = "link_slave_to_master";
    let bad_p = json!({"sample_period": 1e-2, "loss": {"kind": "bernoulli", "p": 1.5}});
    assert_eq!(path(bad_p, m2s), "teleop.link_master_to_slave.loss.p");
    // T_s below dt = 2 ms.
    assert_eq!(
        path(json!({"sample_period": 1e-3}), s2m),
        "teleop.link_slave_to_master.sample_period"
    );
    let ge = json!({"sample_period": 1e-2, "loss": {"kind": "gilbert_elliott", "p_good_bad": 0.1,
                    "p_bad_good": -0.2, "loss_good": 0.0, "loss_bad": 1.0}});
    assert_eq!(path(ge, s2m), "teleop.link_slave_to_master.loss.p_bad_good");
    assert_eq!(
        path(
            json!({"sample_period": 1e-2, "jitter": {"kind": "uniform", "max": -1.0}}),
            m2s
        ),
        "teleop.link_master_to_slave.jitter.max"
    );
    assert_eq!(
        path(json!({"sample_period": 1e-2, "queue": 3}), m2s),
        "teleop.link_master_to_slave.queue"
    );
    // The energy-bounded hold is for wave variables (Chapter 5).
    assert_eq!(
        path(json!({"sample_period": 1e-2, "hold": "energy"}), m2s),
        "teleop.link_master_to_slave.hold"
    );
    // Chapter 4 does not schedule shared queues: a share is refused, naming it.
    let share = json!({"sample_period": 1e-2, "bandwidth": 1000.0, "queue": 2, "share": "up"});
    assert_eq!(path(share, s2m), "teleop.link_slave_to_master.share");
    assert_eq!(
        path(json!({"sample_period": 1e-2, "bogus": 1}), m2s),
        "teleop.link_master_to_slave.bogus"
    );
}

#[test]
fn an_absent_or_continuous_link_is_the_continuous_channel_bit_for_bit() {
    let none = run(&doc(None, 2.0, 2e-3));
    let zero = run(&doc(Some(json!({"sample_period": 0.0})), 2.0, 2e-3));
    for (name, robot) in [("q", 0), ("q", 1), ("e", 1), ("ed", 0)] {
        assert_eq!(sig(&none, name, robot), sig(&zero, name, robot));
    }
    assert_eq!(
        none.signal("storage", None).unwrap().data,
        zero.signal("storage", None).unwrap().data
    );
    assert!(!none.metrics.contains_key("packets_sent"));
}

#[test]
fn the_packet_loop_tends_to_the_continuous_one_at_first_order() {
    // Sampled and held (zero-order), no loss, no jitter: the received signal lags the
    // continuous channel's by T_s / 2 on average, so the tips' difference halves with T_s.
    let dt = 1e-3;
    let cont = run(&doc(None, 3.0, dt));
    let mut errs = Vec::new();
    for ts in [8e-3, 4e-3, 2e-3] {
        let got = run(&doc(Some(json!({"sample_period": ts})), 3.0, dt));
        // Recorded on the dt grid in both runs (the packet run's extra landed steps are not
        // recorded): the same sample times.
        assert_eq!(got.t_secs.len(), cont.t_secs.len());
        errs.push(max_diff(&sig(&got, "X", 1), &sig(&cont, "X", 1)));
    }
    for w in errs.windows(2) {
        let ratio = w[0] / w[1];
        assert!((1.6..2.4).contains(&ratio), "first order in T_s: {errs:?}");
    }
}

#[test]
fn a_bernoulli_loss_is_counted_and_reproducible() {
    let (t_final, ts, p) = (4.0, 4e-3, 0.2);
    let lossy = json!({"sample_period": ts, "loss": {"kind": "bernoulli", "p": p},
                       "jitter": {"kind": "uniform", "max": 0.004}});
    let v = doc(Some(lossy), t_final, 2e-3);
    let (a, b) = (run(&v), run(&v));
    assert_eq!(sig(&a, "q", 1), sig(&b, "q", 1));
    // One packet per sample at k T_s, k = 0, 1, … while k T_s < t_final: 1000 per channel.
    let per_channel = (t_final / ts).ceil();
    assert_eq!(a.metrics["packets_sent"], 2.0 * per_channel);
    for key in ["master_to_slave", "slave_to_master"] {
        assert_eq!(a.info["links"][key]["sent"], json!(per_channel as u64));
    }
    // Binomial(2000, 0.2): mean 400, sd 17.9; within 4 sd.
    let n = 2.0 * per_channel;
    let (lost, sd) = (a.metrics["packets_lost"], (n * p * (1.0 - p)).sqrt());
    assert!((lost - n * p).abs() < 4.0 * sd, "{lost} lost of {n}");
    // Every packet is lost or (except those still in flight at the end) delivered.
    let delivered = a.metrics["packets_delivered"];
    let in_flight = n - lost - delivered;
    // In flight: sent within the last T + jitter (0.3–0.4 s + 4 ms) of the run: at most
    // (0.404 / T_s + 1) per channel.
    assert!(
        (0.0..=2.0 * (0.404 / ts + 1.0)).contains(&in_flight),
        "{in_flight}"
    );
    let mut w = v.clone();
    w["seed"] = json!(3);
    assert_ne!(sig(&run(&w), "q", 1), sig(&a, "q", 1));
}

#[test]
fn with_zero_hold_an_expired_packet_reads_zero_velocity_and_held_position() {
    // Half the packets lost at 50 Hz: the packet in use often expires (one period after its
    // arrival) before the next one arrives.
    let link = json!({"sample_period": 2e-2, "loss": {"kind": "bernoulli", "p": 0.5},
                      "hold": "zero"});
    let r = run(&doc(Some(link), 6.0, 2e-3));
    let (e, ed, x, xd) = (
        sig(&r, "e", 1),
        sig(&r, "ed", 1),
        sig(&r, "X", 1),
        sig(&r, "Xd", 1),
    );
    let x_master = sig(&r, "X", 0);
    let (mut expired, mut held) = (0, 0);
    let t = &r.t_secs;
    for i in 0..t.len() {
        // (4.3) on the slave: e2 = X1(received) − X2, ė2 = Ẋ1(received) − Ẋ2.
        let received_xd = [ed[2 * i] + xd[2 * i], ed[2 * i + 1] + xd[2 * i + 1]];
        let received_x = [e[2 * i] + x[2 * i], e[2 * i + 1] + x[2 * i + 1]];
        if t[i] > 0.5 && received_xd == [0.0, 0.0] {
            expired += 1;
            // The position is the master's tip (at some send time), about 1.5 m from the
            // origin: not zeroed.
            let norm = received_x[0].hypot(received_x[1]);
            let x0 = x_master[0].hypot(x_master[1]);
            if norm > 0.5 * x0 {
                held += 1;
            }
        }
    }
    assert!(expired > 20, "{expired} samples with an expired packet");
    assert_eq!(held, expired);
}
