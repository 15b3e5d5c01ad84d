//! N robots sharing one queued link (`share`, issue 19), end to end: a generated ring of N
//! two-link arms whose every edge samples at 1 kHz into one server of `B` packets/s. With
//! `ρ = N / (T_s B) < 1` the D/D/1 queue gives the mean latency exactly, `T + (N − 1) / (2B)`
//! (the `k`-th packet of a burst waits `k/B`; nothing dropped); with `ρ > 1` the server never
//! idles and the drops are counted in closed form; edges that disagree on the server are
//! refused naming the field; staggered offsets do not wait.

mod common;

use netrobots_experiment::{Run, Status};
use netrobots_network::{Scenario, simulate, validate_value};
use serde_json::{Value, json};

const T: f64 = 0.0101; // s: burst m arrives in [m ms + 10.1 ms, m ms + 10.1 ms + (N − 1)/B]
const TS: f64 = 1e-3;

fn ring(n: usize, bandwidth: f64, queue: usize) -> Value {
    json!({
        "name": "shared", "t_final": 0.5, "dt": 1e-3, "record_every": 10,
        "coupling": {"law": "2.20"},
        "trajectory": {"space": "joint", "offset": [0.0, 0.3],
                       "terms": [{"amplitude": [0.25, 0.15], "omega": [0.5, 0.8]}]},
        "network": {
            "topology": "ring", "n": n, "seed": 3, "q0_spread": 0.4,
            "robot": {"q0": [0.0, 0.3],
                      "model": {"kind": "planar", "lengths": [1.2, 1.2], "masses": [1.1, 1.1],
                                "inertias": [0.01, 0.02]},
                      "controller": {"kind": "joint", "Lambda": 2.0, "K_t": 3.0, "K_s": 1.0,
                                     "adapt": true, "Gamma_inv": 0.05,
                                     "theta0": [2.647, 0.871, 0.458, 2.178, 0.726]}},
            "edge": {"delay": {"kind": "constant", "value": T},
                     "link": {"sample_period": TS, "bandwidth": bandwidth, "queue": queue,
                              "share": "uplink"}},
        },
    })
}

fn run(v: &Value) -> Run {
    let r = simulate(&Scenario::from_value(v).unwrap()).unwrap();
    assert_eq!(r.status, Status::Finished, "{:?}", r.warnings);
    r
}

#[test]
fn the_mean_latency_grows_as_n_minus_1_over_2b_below_saturation() {
    let b = 20_000.0;
    for n in [2usize, 4, 8, 16] {
        let r = run(&ring(n, b, 16));
        let m = &r.metrics;
        assert_eq!(m["packets_dropped"], 0.0, "N = {n}");
        assert_eq!(m["packets_lost"], 0.0);
        // t_final = 0.5 s falls between bursts: every delivered burst is whole
        assert_eq!(m["packets_delivered"] % n as f64, 0.0);
        let truth = T + (n as f64 - 1.0) / (2.0 * b);
        let mean = m["packet_latency_mean"];
        assert!(
            (mean - truth).abs() < 1e-12,
            "N = {n}: mean latency {mean} s vs T + (N - 1)/(2B) = {truth} s"
        );
        assert!((m["packet_latency_max"] - (T + (n as f64 - 1.0) / b)).abs() < 1e-12);
        let share = &r.info["shares"]["uplink"];
        assert_eq!(share["channels"].as_array().unwrap().len(), n);
        assert!((share["load"].as_f64().unwrap() - n as f64 / (TS * b)).abs() < 1e-12);
    }
}

#[test]
fn an_overloaded_share_drops_what_the_d_d_1_count_says_and_warns() {
    // N = 16 channels, c = B T_s = 8 services per period, Q = 8 places: the server never
    // idles, the j-th accepted packet departs at j/B and one sent at m T_s is accepted iff
    // j ≤ c m + Q, so M bursts accept c (M − 1) + Q + 1 packets.
    let (n, b, q) = (16usize, 8_000.0, 8usize);
    let r = run(&ring(n, b, q));
    let m = &r.metrics;
    let sent = m["packets_sent"];
    assert_eq!(sent % n as f64, 0.0);
    let bursts = sent / n as f64;
    let accepted = 8.0 * (bursts - 1.0) + q as f64 + 1.0;
    assert_eq!(m["packets_dropped"], sent - accepted);
    assert!(m["packet_latency_max"] <= T + q as f64 / b + 1e-12);
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("share \"uplink\"") && w.contains("ρ = 2.000")),
        "{:?}",
        r.warnings
    );
}

fn pair(offset_2_1: f64, bandwidth_2_1: f64, queue_2_1: usize) -> Value {
    let mut v = common::joint_net(2, "2.20", false, 2.0, 1e-3);
    common::set_delays(
        &mut v,
        &[
            ("1->2", json!({"kind": "constant", "value": 0.2})),
            ("2->1", json!({"kind": "constant", "value": 0.15})),
        ],
    );
    v["edges"]["1->2"]["link"] =
        json!({"sample_period": TS, "bandwidth": 4000.0, "queue": 2, "share": "air"});
    v["edges"]["2->1"]["link"] = json!({"sample_period": TS, "offset": offset_2_1,
        "bandwidth": bandwidth_2_1, "queue": queue_2_1, "share": "air"});
    v
}

#[test]
fn simultaneous_samples_queue_in_name_order_and_staggered_ones_do_not_wait() {
    // "1->2" < "2->1": at each shared instant 1->2 departs at once, 2->1 waits 1/B
    let r = run(&pair(0.0, 4000.0, 2));
    let links = &r.info["links"];
    assert!((links["1->2"]["latency_max"].as_f64().unwrap() - 0.2).abs() < 1e-12);
    assert!((links["2->1"]["latency_max"].as_f64().unwrap() - (0.15 + 1.0 / 4000.0)).abs() < 1e-12);
    let r = run(&pair(1.0 / 4000.0, 4000.0, 2));
    let links = &r.info["links"];
    assert!((links["2->1"]["latency_max"].as_f64().unwrap() - 0.15).abs() < 1e-12);
    assert!((links["2->1"]["latency_mean"].as_f64().unwrap() - 0.15).abs() < 1e-12);
}

#[test]
fn links_of_one_share_must_agree_on_the_server() {
    let e = validate_value(&pair(0.0, 5000.0, 2)).unwrap_err();
    assert_eq!(e.path(), "edges.2->1.link.bandwidth", "{e}");
    let e = validate_value(&pair(0.0, 4000.0, 3)).unwrap_err();
    assert_eq!(e.path(), "edges.2->1.link.queue", "{e}");
    let mut v = pair(0.0, 4000.0, 2);
    v["edges"]["2->1"]["link"] = json!({"sample_period": TS, "share": "air"});
    assert_eq!(
        validate_value(&v).unwrap_err().path(),
        "edges.2->1.link.share"
    );
    // the schedule's memory: 2 channels × t_final / T_s samples, bounded
    let mut v = pair(0.0, 4000.0, 2);
    v["t_final"] = json!(1e4);
    v["record_every"] = json!(100_000);
    let e = validate_value(&v).unwrap_err();
    assert_eq!(e.path(), "edges.1->2.link.share", "{e}");
}
