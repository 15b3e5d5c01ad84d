//! Every refusal names the field path (caller's prefix + field) and the value as given.

use std::sync::Arc;

use netrobots_links::{
    ConstantDelay, FnDelay, Hold, Jitter, Link, LinkSpec, Loss, Order, TraceSource,
};

const P: &str = "edges.\"1->2\".link";

fn packets() -> LinkSpec {
    LinkSpec {
        sample_period_secs: 1e-3,
        ..LinkSpec::default()
    }
}

#[test]
fn every_bad_field_is_named_with_its_value() {
    let ge = |p_good_bad, p_bad_good, loss_good, loss_bad| LinkSpec {
        loss: Loss::GilbertElliott {
            p_good_bad,
            p_bad_good,
            loss_good,
            loss_bad,
        },
        ..packets()
    };
    let trace = Some(TraceSource::Inline {
        label: "t.csv".into(),
        text: "0,0,0.1\n".into(),
    });
    let cases: Vec<(LinkSpec, &str, &str)> = vec![
        (
            LinkSpec {
                sample_period_secs: -1e-3,
                ..packets()
            },
            "sample_period",
            "-0.001",
        ),
        (
            LinkSpec {
                sample_period_secs: f64::NAN,
                ..packets()
            },
            "sample_period",
            "NaN",
        ),
        (
            LinkSpec {
                sample_period_secs: f64::INFINITY,
                ..packets()
            },
            "sample_period",
            "inf",
        ),
        (
            LinkSpec {
                sample_period_secs: 5e-4,
                ..packets()
            },
            "sample_period",
            "0.0005",
        ),
        (
            LinkSpec {
                offset_secs: -0.5,
                ..packets()
            },
            "offset",
            "-0.5",
        ),
        (
            LinkSpec {
                loss: Loss::Bernoulli { p: 1.5 },
                ..packets()
            },
            "loss.p",
            "1.5",
        ),
        (
            LinkSpec {
                loss: Loss::Bernoulli { p: -0.1 },
                ..packets()
            },
            "loss.p",
            "-0.1",
        ),
        (
            LinkSpec {
                loss: Loss::Bernoulli { p: f64::NAN },
                ..packets()
            },
            "loss.p",
            "NaN",
        ),
        (ge(1.2, 0.1, 0.0, 1.0), "loss.p_good_bad", "1.2"),
        (ge(0.1, -2.0, 0.0, 1.0), "loss.p_bad_good", "-2"),
        (ge(0.1, 0.1, 7.0, 1.0), "loss.loss_good", "7"),
        (ge(0.1, 0.1, 0.0, 1.01), "loss.loss_bad", "1.01"),
        (
            LinkSpec {
                jitter: Jitter::Uniform { max_secs: -1e-3 },
                ..packets()
            },
            "jitter.max",
            "-0.001",
        ),
        (
            LinkSpec {
                jitter: Jitter::Exponential {
                    mean_secs: 0.0,
                    max_secs: 1.0,
                },
                ..packets()
            },
            "jitter.mean",
            "0",
        ),
        (
            LinkSpec {
                jitter: Jitter::Exponential {
                    mean_secs: 1e-3,
                    max_secs: -1.0,
                },
                ..packets()
            },
            "jitter.max",
            "-1",
        ),
        (
            LinkSpec {
                jitter: Jitter::Table {
                    samples_secs: vec![],
                },
                ..packets()
            },
            "jitter.samples",
            "[]",
        ),
        (
            LinkSpec {
                jitter: Jitter::Table {
                    samples_secs: vec![0.0, -1e-3],
                },
                ..packets()
            },
            "jitter.samples.1",
            "-0.001",
        ),
        (
            LinkSpec {
                bandwidth_pkts_per_sec: Some(0.0),
                ..packets()
            },
            "bandwidth",
            "0",
        ),
        (
            LinkSpec {
                queue_pkts: Some(8),
                ..packets()
            },
            "queue",
            "8",
        ),
        // packet fields on a continuous channel would do nothing
        (
            LinkSpec {
                loss: Loss::Bernoulli { p: 0.1 },
                ..LinkSpec::default()
            },
            "loss",
            "a loss model",
        ),
        (
            LinkSpec {
                order: Some(Order::Arrival),
                ..LinkSpec::default()
            },
            "order",
            "Some(Arrival)",
        ),
        (
            LinkSpec {
                seed: Some(3),
                ..LinkSpec::default()
            },
            "seed",
            "Some(3)",
        ),
        // random models beside a trace would do nothing
        (
            LinkSpec {
                loss: Loss::Bernoulli { p: 0.1 },
                trace: trace.clone(),
                ..packets()
            },
            "loss",
            "a loss model",
        ),
        (
            LinkSpec {
                bandwidth_pkts_per_sec: Some(9.0),
                trace: trace.clone(),
                ..packets()
            },
            "bandwidth",
            "9",
        ),
        (
            LinkSpec {
                hold: Some(Hold::Zero),
                trace: trace.clone(),
                ..LinkSpec::default()
            },
            "hold",
            "\"zero\"",
        ),
    ];
    for (spec, field, value) in cases {
        let e = spec.validate(P, 1e-3).unwrap_err();
        assert_eq!(e.path(), format!("{P}.{field}"), "{spec:?}");
        assert_eq!(e.value(), value, "{spec:?}");
        assert!(
            e.to_string()
                .starts_with(&format!("{P}.{field}: {value}: ")),
            "{e}"
        );
    }
}

#[test]
fn good_specs_pass() {
    assert!(LinkSpec::default().validate(P, 1e-3).unwrap().is_none());
    // a sample period equal to the step is allowed, up to round-off
    assert!(
        LinkSpec {
            sample_period_secs: 1e-3,
            ..packets()
        }
        .validate(P, 1e-3)
        .unwrap()
        .is_some()
    );
    let full = LinkSpec {
        sample_period_secs: 2e-3,
        offset_secs: 1e-4,
        loss: Loss::Bernoulli { p: 1.0 },
        jitter: Jitter::Table {
            samples_secs: vec![0.0],
        },
        order: Some(Order::Arrival),
        hold: Some(Hold::EnergyBounded),
        bandwidth_pkts_per_sec: Some(400.0),
        queue_pkts: Some(0),
        share: None,
        seed: Some(1),
        trace: None,
    };
    let c = full.validate(P, 1e-3).unwrap().unwrap();
    assert_eq!(
        (c.order(), c.hold(), c.queue_pkts()),
        (Order::Arrival, Hold::EnergyBounded, 0)
    );
}

#[test]
fn links_refuse_delays_they_cannot_solve() {
    let c = packets().validate(P, 1e-3).unwrap().unwrap();
    let fast = FnDelay::new(|t| 0.5 + 0.4 * (3.0 * t).sin(), 0.1, 0.9, 1.2);
    let e = Link::new(P, &c, Arc::new(fast), 0).unwrap_err();
    assert_eq!(e.path(), P);
    assert!(e.value().contains("rate 1.2"), "{e}");
    let e = Link::new(P, &c, Arc::new(ConstantDelay(0.0)), 0).unwrap_err();
    assert!(e.value().contains("min 0 s"), "{e}");
    // a buffer of more than MAX_IN_FLIGHT packets
    let slow = LinkSpec {
        sample_period_secs: 1e-6,
        ..LinkSpec::default()
    }
    .validate(P, 1e-6)
    .unwrap()
    .unwrap();
    let e = Link::new(P, &slow, Arc::new(ConstantDelay(100.0)), 0).unwrap_err();
    assert_eq!(
        (e.path(), e.value().as_str()),
        (format!("{P}.sample_period").as_str(), "0.000001")
    );
}
