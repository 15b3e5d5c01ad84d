//! One queue shared by N channels (`share`, issue 19) against the D/D/1 queue in closed form:
//! N periodic streams of period `T_s` sampling at the same instants into one server of rate
//! `B` (`ρ = N / (T_s B) < 1`, `Q ≥ N − 1` places): the `k`-th packet of a burst (channels in
//! name order) waits exactly `k/B`, so the mean wait is `(N − 1) / (2B)` and the mean latency
//! over a constant delay `T` is `T + (N − 1) / (2B)`; with offsets staggered by `1/B` nobody
//! waits; with `ρ > 1` the server never idles and the accepted packets are counted exactly.

mod common;

use std::sync::Arc;

use netrobots_links::shared::{MAX_SHARED_PACKETS, SharedMember, share_queues};
use netrobots_links::{ConstantDelay, Link, LinkConfig, LinkSpec, Loss, Side};

const TS: f64 = 1e-3;
const B: f64 = 20_000.0;

fn spec(offset: f64, bandwidth: f64, queue: usize) -> LinkSpec {
    LinkSpec {
        sample_period_secs: TS,
        offset_secs: offset,
        bandwidth_pkts_per_sec: Some(bandwidth),
        queue_pkts: Some(queue),
        share: Some("uplink".into()),
        ..LinkSpec::default()
    }
}

fn names(n: usize) -> Vec<String> {
    (0..n).map(|i| format!("c{i:02}")).collect()
}

/// The configs of `specs` (channels `c00`, `c01`, … in that order) with their shared schedule
/// up to `horizon`.
fn scheduled(specs: &[LinkSpec], horizon: f64) -> Vec<LinkConfig> {
    let names = names(specs.len());
    let mut configs: Vec<LinkConfig> = specs
        .iter()
        .map(|s| s.validate("link", 1e-3).unwrap().unwrap())
        .collect();
    let mut members: Vec<SharedMember<'_>> = configs
        .iter_mut()
        .zip(&names)
        .map(|(config, name)| SharedMember {
            path: "link",
            channel: name,
            config,
        })
        .collect();
    share_queues(&mut members, horizon).unwrap();
    configs
}

#[test]
fn a_synchronous_burst_waits_k_over_b_and_the_mean_is_n_minus_1_over_2b() {
    let t_delay = 0.0101;
    let t_end = 0.5; // burst m arrives in [m ms + 10.1 ms, m ms + 10.85 ms]: none cut by the end
    for n in [2usize, 4, 8, 16] {
        let configs = scheduled(&vec![spec(0.0, B, 16); n], t_end + TS);
        let mut wait_sum = 0.0;
        let mut count = 0usize;
        for (rank, c) in configs.iter().enumerate() {
            let d = c.departures().unwrap();
            for (k, &dk) in d.iter().enumerate() {
                let s = k as f64 * TS;
                assert!(
                    (dk - (s + rank as f64 / B)).abs() < 1e-12,
                    "N = {n}, channel {rank}, packet {k}: departs {dk}"
                );
                wait_sum += dk - s;
                count += 1;
            }
        }
        let mean_wait = wait_sum / count as f64;
        let truth = (n as f64 - 1.0) / (2.0 * B);
        assert!(
            (mean_wait - truth).abs() < 1e-12,
            "N = {n}: {mean_wait} vs {truth}"
        );

        // The links over a constant delay: latency a − s = T + wait, every packet delivered.
        let (mut delivered, mut latency_sum, mut dropped) = (0u64, 0.0, 0u64);
        for (rank, c) in configs.iter().enumerate() {
            let mut link = Link::new("link", c, Arc::new(ConstantDelay(t_delay)), 1).unwrap();
            common::walk(&mut link, t_end, 1e-3);
            link.read(t_end, Side::Right);
            let k = link.counters();
            delivered += k.delivered;
            latency_sum += k.latency_sum_secs;
            dropped += k.dropped;
            assert!((k.latency_max_secs - (t_delay + rank as f64 / B)).abs() < 1e-12);
        }
        assert_eq!(dropped, 0);
        assert_eq!(delivered % n as u64, 0, "whole bursts delivered");
        let mean_latency = latency_sum / delivered as f64;
        assert!(
            (mean_latency - (t_delay + truth)).abs() < 1e-12,
            "N = {n}: mean latency {mean_latency} vs T + (N-1)/(2B) = {}",
            t_delay + truth
        );
    }
}

#[test]
fn offsets_staggered_by_one_service_time_never_wait() {
    let n = 16;
    let specs: Vec<LinkSpec> = (0..n).map(|i| spec(i as f64 / B, B, 0)).collect();
    let configs = scheduled(&specs, 1.0);
    for (i, c) in configs.iter().enumerate() {
        for (k, &d) in c.departures().unwrap().iter().enumerate() {
            assert_eq!(d, i as f64 / B + k as f64 * TS, "channel {i}, packet {k}");
        }
    }
}

#[test]
fn an_overloaded_server_never_idles_and_accepts_c_m_plus_q_plus_1_by_burst_m() {
    // N = 6 channels, c = B T_s = 4 services per period, Q = 8: the j-th accepted packet
    // departs at j/B; one sent at m T_s is accepted iff its slot j <= 4m + Q, so by burst m
    // (inclusive) min(6 (m + 1), 4m + Q + 1) are accepted.
    let (n, b, q) = (6usize, 4000.0, 8usize);
    let bursts = 3000u64; // long enough for a drifting sum of 1/B to miss a tie
    let configs = scheduled(&vec![spec(0.0, b, q); n], (bursts - 1) as f64 * TS + 1e-4);
    let mut accepted: Vec<f64> = Vec::new();
    let mut dropped = 0u64;
    for c in &configs {
        let d = c.departures().unwrap();
        assert_eq!(d.len() as u64, bursts);
        dropped += d.iter().filter(|x| x.is_nan()).count() as u64;
        accepted.extend(d.iter().filter(|x| !x.is_nan()));
    }
    let m = bursts - 1;
    let acc = (n as u64 * bursts).min(4 * m + q as u64 + 1);
    assert_eq!(accepted.len() as u64, acc);
    assert_eq!(dropped, n as u64 * bursts - acc);
    accepted.sort_by(f64::total_cmp);
    for (j, d) in accepted.iter().enumerate() {
        assert!((d - j as f64 / b).abs() < 1e-12, "slot {j}: {d}");
    }
    // The links count the same drops.
    let mut counted = 0;
    for c in &configs {
        let mut link = Link::new("link", c, Arc::new(ConstantDelay(0.01)), 3).unwrap();
        common::walk(&mut link, m as f64 * TS + 1e-4, 1e-3);
        link.read(m as f64 * TS + 1e-4, Side::Right);
        counted += link.counters().dropped;
        assert!(link.counters().latency_max_secs <= 0.01 + q as f64 / b + 1e-12);
    }
    assert_eq!(counted, dropped);
}

#[test]
fn a_share_of_one_channel_is_its_own_queue_and_losses_come_after_it() {
    let own = LinkSpec {
        share: None,
        loss: Loss::Bernoulli { p: 0.3 },
        ..spec(0.0, 700.0, 2)
    };
    let shared = LinkSpec {
        share: Some("solo".into()),
        ..own.clone()
    };
    let configs = scheduled(std::slice::from_ref(&shared), 3.0 + TS);
    let mut a = common::build(&own, 1e-3, ConstantDelay(0.02), 9);
    let mut b = Link::new("link", &configs[0], Arc::new(ConstantDelay(0.02)), 9).unwrap();
    assert_eq!(
        common::walk(&mut a, 3.0, 1e-3),
        common::walk(&mut b, 3.0, 1e-3)
    );
    assert_eq!(a.counters(), b.counters());
    assert!(a.counters().dropped > 0 && a.counters().lost > 0);
    // the schedule does not depend on the loss model
    let lossless = scheduled(
        &[LinkSpec {
            loss: Loss::None,
            ..shared
        }],
        3.0 + TS,
    );
    let (x, y) = (
        configs[0].departures().unwrap(),
        lossless[0].departures().unwrap(),
    );
    assert!(
        x.iter()
            .zip(y.iter())
            .all(|(p, q)| p.to_bits() == q.to_bits())
    );
}

#[test]
fn disagreeing_links_and_bad_shares_are_refused_naming_the_field() {
    let ok = spec(0.0, B, 4).validate("a.link", 1e-3).unwrap().unwrap();
    let other_b = spec(0.0, B / 2.0, 4)
        .validate("b.link", 1e-3)
        .unwrap()
        .unwrap();
    let other_q = spec(0.0, B, 5).validate("b.link", 1e-3).unwrap().unwrap();
    for (other, field) in [(other_b, "b.link.bandwidth"), (other_q, "b.link.queue")] {
        let (mut x, mut y) = (ok.clone(), other);
        let e = share_queues(
            &mut [
                SharedMember {
                    path: "a.link",
                    channel: "a",
                    config: &mut x,
                },
                SharedMember {
                    path: "b.link",
                    channel: "b",
                    config: &mut y,
                },
            ],
            1.0,
        )
        .unwrap_err();
        assert_eq!(e.path(), field, "{e}");
    }
    // A share needs a bandwidth; a name; not with a trace or a continuous channel.
    let no_b = LinkSpec {
        bandwidth_pkts_per_sec: None,
        queue_pkts: None,
        ..spec(0.0, B, 0)
    };
    assert_eq!(no_b.validate("l", 1e-3).unwrap_err().path(), "l.share");
    let empty = LinkSpec {
        share: Some(" ".into()),
        ..spec(0.0, B, 0)
    };
    assert_eq!(empty.validate("l", 1e-3).unwrap_err().path(), "l.share");
    let continuous = LinkSpec {
        sample_period_secs: 0.0,
        bandwidth_pkts_per_sec: None,
        queue_pkts: None,
        share: Some("u".into()),
        ..LinkSpec::default()
    };
    assert_eq!(
        continuous.validate("l", 1e-3).unwrap_err().path(),
        "l.share"
    );
    // A link whose share was never scheduled (a chapter without shares) is refused.
    let e = Link::new("l", &ok, Arc::new(ConstantDelay(0.01)), 0).unwrap_err();
    assert_eq!(e.path(), "l.share");
    // The schedule's memory is bounded.
    let mut x = ok.clone();
    let horizon = MAX_SHARED_PACKETS as f64 * TS;
    let e = share_queues(
        &mut [SharedMember {
            path: "a.link",
            channel: "a",
            config: &mut x,
        }],
        horizon,
    )
    .unwrap_err();
    assert_eq!(e.path(), "a.link.share");
}
