//! The sweep engine without Python: outcomes independent of threads and chunking, per-run
//! statuses for bad paths and values, cancellation, and the progress counter.

use std::sync::atomic::Ordering;

use netrobots_sweep::{RunOutcome, RunSpec, SweepControl, SweepOptions, run_seed, sweep};
use serde_json::{Value, json};

/// `sweep` with the default options and a control nobody cancels.
fn sweep_defaults(base: &Value, runs: &[RunSpec], threads: Option<usize>) -> Vec<RunOutcome> {
    sweep(
        base,
        runs,
        &SweepOptions::default(),
        &SweepControl::default(),
        threads,
    )
    .unwrap()
}

fn base() -> Value {
    let arm = json!({"kind": "planar", "lengths": [1.0, 1.0], "masses": [1.0, 1.0],
                     "inertias": [0.01, 0.01]});
    let ctrl = json!({"kind": "joint", "Lambda": 2.0, "K_t": 3.0, "K_s": 1.0, "adapt": true,
                      "Gamma_inv": 0.05});
    json!({
        "name": "three arms, (2.20)", "t_final": 0.4, "dt": 1e-3, "divergence_limit": 1e8,
        "coupling": {"law": "2.20"},
        "trajectory": {"space": "joint", "offset": [0.2, 0.3],
                       "terms": [{"amplitude": [0.2, 0.1], "omega": [1.0, 2.0]}]},
        "robots": [{"model": arm, "controller": ctrl, "q0": [0.1, 0.0]},
                   {"model": arm, "controller": ctrl},
                   {"model": arm, "controller": ctrl, "q0": [-0.3, 0.2]}],
        "edges": {"1->2": {"delay": {"kind": "constant", "value": 0.1}},
                  "2->3": {"delay": {"kind": "sinusoid", "mean": 0.2, "amplitude": 0.05,
                                     "omega": 1.0}},
                  "3->1": {"delay": {"kind": "constant", "value": 0.1}}},
    })
}

fn runs(n: u64) -> Vec<RunSpec> {
    (0..n)
        .map(|i| RunSpec {
            index: i,
            assignments: vec![
                (
                    "robots.1.controller.K_s".into(),
                    json!(0.5 + 0.25 * i as f64),
                ),
                (
                    "edges.2->3.delay.mean".into(),
                    json!(0.06 + 0.02 * i as f64),
                ),
                ("robots.2.q0.1".into(), json!(0.1 * i as f64)),
            ],
        })
        .collect()
}

#[test]
fn outcomes_do_not_depend_on_threads_or_chunks() {
    let base = base();
    let runs = runs(10);
    let opts = SweepOptions {
        seed: 42,
        trace_every: Some(50),
    };
    let one = sweep(&base, &runs, &opts, &SweepControl::default(), Some(1)).unwrap();
    let two = sweep(&base, &runs, &opts, &SweepControl::default(), Some(2)).unwrap();
    let mut chunked = Vec::new();
    for part in runs.chunks(3) {
        chunked.extend(sweep(&base, part, &opts, &SweepControl::default(), Some(2)).unwrap());
    }
    for ((a, b), c) in one.iter().zip(&two).zip(&chunked) {
        assert_eq!(a.status, "finished");
        for (x, y) in [(a, b), (a, c)] {
            assert_eq!(x.index, y.index);
            assert_eq!(x.seed, y.seed);
            assert_eq!(x.seed, run_seed(42, x.index));
            assert_eq!(x.status, y.status);
            assert_eq!(x.steps, y.steps);
            assert_eq!(x.trace, y.trace);
            assert_eq!(x.metrics.len(), y.metrics.len());
            for (k, v) in &x.metrics {
                assert_eq!(v.to_bits(), y.metrics[k].to_bits(), "{k}");
            }
        }
    }
    // the runs really differ, and the trace is decimated (401 samples → every 50th)
    assert_ne!(one[0].metrics, one[9].metrics);
    assert_eq!(one[0].trace.as_ref().unwrap().t_secs.len(), 9);
}

#[test]
fn bad_runs_get_a_status_and_the_others_finish() {
    let base = base();
    let mut rs = runs(5);
    rs[1]
        .assignments
        .push(("edges.1->3.delay.value".into(), json!(0.1)));
    rs[2]
        .assignments
        .push(("edges.1->2.delay.value".into(), json!(-0.1)));
    rs[3].assignments.push(("robots.0.q0.7".into(), json!(0.0)));
    rs[4].assignments.push(("dt.x".into(), json!(0.0)));
    let control = SweepControl::default();
    let out = sweep(&base, &rs, &SweepOptions::default(), &control, Some(2)).unwrap();
    assert_eq!(control.done.load(Ordering::Relaxed), 5);
    assert_eq!(out[0].status, "finished");
    // Every bad run is "invalid" (one of the fixed words), its message in `reason`.
    assert!(out[1..].iter().all(|o| o.status == "invalid"), "{out:?}");
    let reason = |i: usize| out[i].reason.clone().unwrap_or_default();
    assert_eq!(
        reason(1),
        "path edges.1->3.delay.value does not exist (no field 1->3 in edges)"
    );
    assert!(
        reason(2).starts_with("edges.1->2.delay.value: -0.1"),
        "{}",
        reason(2)
    );
    assert!(
        reason(3).contains("index 7 out of range: robots.0.q0 has 2"),
        "{}",
        reason(3)
    );
    assert!(
        reason(4).contains("dt is 0.001, it has no fields"),
        "{}",
        reason(4)
    );
    assert!(
        out[1..]
            .iter()
            .all(|o| o.metrics.is_empty() && o.steps == 0)
    );
}

#[test]
fn a_diverging_run_is_reported_with_its_time() {
    let base = base();
    let rs = vec![RunSpec {
        index: 0,
        assignments: vec![("divergence_limit".into(), json!(0.5))],
    }];
    let out = sweep_defaults(&base, &rs, None);
    assert_eq!(out[0].status, "diverged");
    assert!(out[0].diverged_at.unwrap() >= 0.0);
    assert!(
        out[0]
            .reason
            .as_deref()
            .unwrap()
            .contains("divergence_limit")
    );
}

#[test]
fn cancel_skips_the_remaining_runs() {
    let base = base();
    let control = SweepControl::default();
    control.cancel.store(true, Ordering::Relaxed);
    let out = sweep(&base, &runs(4), &SweepOptions::default(), &control, Some(2)).unwrap();
    assert!(out.iter().all(|o| o.status == "cancelled"));
}

/// Chapter 5 documents go through the same sweep: the direct loop of Section 5.3 diverges,
/// while the same gains and delays through scattering variables (Theorem 5.1) converge to q_d.
#[test]
fn set_point_documents_sweep_over_the_architecture() {
    let base = json!({
        "name": "omni over T1 = 0.3 s, T2 = 0.2 s", "t_final": 20.0, "dt": 1e-3,
        "record_every": 10, "divergence_limit": 1e3,
        "robots": [{"model": {"kind": "omni"}, "q0": [0.0, 0.0, 0.0]}],
        "setpoint": {"architecture": "direct", "K1": 40.0, "K2": [400.0, 600.0, 600.0],
                     "b": 40.0, "q_d": [0.4, 0.5, 0.3],
                     "delay_forward": {"kind": "constant", "value": 0.3},
                     "delay_backward": {"kind": "constant", "value": 0.2}},
    });
    let runs: Vec<RunSpec> = ["direct", "scattering", "no such architecture"]
        .iter()
        .enumerate()
        .map(|(i, a)| RunSpec {
            index: i as u64,
            assignments: vec![("setpoint.architecture".into(), json!(a))],
        })
        .collect();
    let out = sweep_defaults(&base, &runs, Some(2));
    assert_eq!(out[0].status, "diverged", "{:?}", out[0]);
    assert!(out[0].diverged_at.unwrap() < 20.0);
    assert_eq!(out[1].status, "finished", "{:?}", out[1]);
    assert!(out[1].metrics["final_error"] < 1e-2, "{:?}", out[1].metrics);
    assert_eq!(out[2].status, "invalid");
    let reason = out[2].reason.as_deref().unwrap_or_default();
    assert!(reason.starts_with("setpoint.architecture"), "{reason}");
}

/// Chapter 4 documents too: the `ch4.teleop_damping` pair (human damping, free space) keeps
/// Theorem 4.2's storage at or below its initial value, whatever the swept channel delays.
#[test]
fn teleop_documents_sweep_over_the_delays() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../python/netrobots/presets/ch4.teleop_damping.toml"
    ))
    .unwrap();
    let mut base: Value = toml::from_str(&text).unwrap();
    base["t_final"] = json!(4.0);
    let runs: Vec<RunSpec> = [(0.1, 0.2), (0.3, 0.4), (0.05, 0.5)]
        .iter()
        .enumerate()
        .map(|(i, &(t1, t2))| RunSpec {
            index: i as u64,
            assignments: vec![
                ("teleop.delay_master_to_slave.value".into(), json!(t1)),
                ("teleop.delay_slave_to_master.value".into(), json!(t2)),
            ],
        })
        .collect();
    let out = sweep_defaults(&base, &runs, Some(2));
    for o in &out {
        assert_eq!(o.status, "finished", "{o:?}");
        assert_eq!(o.steps, 2000);
        assert!(
            o.metrics["storage_max_over_initial"] <= 1.0 + 1e-9,
            "{:?}",
            o.metrics
        );
    }
}
