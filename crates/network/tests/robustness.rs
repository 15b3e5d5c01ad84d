//! Never a panic on user data: absurd gains diverge with a status, a task arm sent out of
//! reach reports its singular Jacobian, and a few thousand random mutations of valid
//! scenarios either run to a status or fail with a path-naming error.

mod common;

use netrobots_experiment::Status;
use netrobots_network::{Scenario, simulate, validate_value};
use serde_json::{Value, json};

#[test]
fn absurd_gain_diverges_with_a_status() {
    let mut v = common::joint_net(2, "2.14", false, 1.0, 1e-3);
    v["robots"][0]["controller"]["K_t"] = json!(1e9);
    let r = simulate(&Scenario::from_value(&v).unwrap()).unwrap();
    match &r.status {
        Status::Diverged { t_secs: t, reason } => {
            eprintln!("diverged at {t}: {reason}");
            assert!(*t < 1.0 && reason.contains("robot 0"), "{reason}");
        }
        s => panic!("{s:?}"),
    }
    assert!(r.warnings.iter().any(|w| w.contains("likely too large")));
}

#[test]
fn out_of_reach_target_reports_the_singular_jacobian() {
    // A two-link arm of reach 2.9 m asked to hold a point 3.24 m away stretches out until J is
    // singular; the run must stop with a reason, not report NaNs as finished.
    let mut v = common::task_net("none", 0.0, 6.0, 1e-3);
    v["robots"] = json!([v["robots"][1].clone()]);
    v["edges"] = json!({});
    v["trajectory"] = json!({"space": "task", "offset": [3.2, 0.5], "terms": []});
    v["robots"][0]["controller"]["Lambda"] = json!(1.0);
    let r = simulate(&Scenario::from_value(&v).unwrap()).unwrap();
    eprintln!("{:?} {:?}", r.status, r.warnings);
    match &r.status {
        Status::Diverged { reason, .. } => assert!(reason.contains("singular"), "{reason}"),
        Status::Finished => assert!(r.warnings.iter().any(|w| w.contains("singular"))),
        s => panic!("{s:?}"),
    }
}

/// xorshift64*.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545F4914F6CDD1D)
    }
    fn pick<T: Clone>(&mut self, v: &[T]) -> T {
        v[(self.next() % v.len() as u64) as usize].clone()
    }
}

/// Every (path, leaf) of a JSON value.
fn leaves(v: &Value, path: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                path.push(k.clone());
                leaves(x, path, out);
                path.pop();
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                path.push(i.to_string());
                leaves(x, path, out);
                path.pop();
            }
        }
        _ => out.push(path.clone()),
    }
}

fn at<'a>(v: &'a mut Value, path: &[String]) -> &'a mut Value {
    let mut v = v;
    for p in path {
        v = match v {
            Value::Object(m) => m.get_mut(p).unwrap(),
            Value::Array(a) => &mut a[p.parse::<usize>().unwrap()],
            _ => unreachable!(),
        };
    }
    v
}

#[test]
fn random_mutations_never_panic() {
    let bases = [
        common::joint_net(3, "2.20", true, 0.3, 2e-3),
        common::task_net("3.22", 5.0, 0.3, 2e-3),
    ];
    let replacements = [
        json!(0),
        json!(-1.0),
        json!(1e300),
        json!(-1e300),
        json!(1e-300),
        json!("x"),
        json!(null),
        json!([]),
        json!([1.0]),
        json!([1.0, 2.0, 3.0]),
        json!({}),
        json!(true),
        json!(2.5e-3),
        json!({"kind": "sinusoid", "mean": 0.01, "amplitude": 0.009, "omega": 100.0}),
        json!({"kind": "constant", "value": 1e-3}),
        json!(1e6),
        json!(7),
    ];
    let mut rng = Rng(0x9E3779B97F4A7C15);
    let (mut ran, mut refused) = (0, 0);
    for k in 0..1500 {
        let mut v = bases[k % 2].clone();
        for _ in 0..1 + rng.next() % 2 {
            let mut paths = Vec::new();
            leaves(&v, &mut Vec::new(), &mut paths);
            let p = rng.pick(&paths);
            *at(&mut v, &p) = rng.pick(&replacements);
        }
        let outcome = std::panic::catch_unwind(|| match validate_value(&v) {
            Err(e) if e.is_invalid_input() => Err(e.path().to_owned()),
            Err(e) => panic!("not a field error: {e}"),
            Ok(plan) => {
                // keep runs short
                if plan.scenario().t_final / plan.scenario().dt > 2000.0 {
                    return Ok(None);
                }
                let r = simulate(plan.scenario()).expect("a validated scenario runs");
                if r.status == Status::Finished {
                    assert!(
                        common::storage(&r).iter().all(|x| x.is_finite()),
                        "NaN reported as finished"
                    );
                    assert!(
                        r.metrics.values().all(|x| !x.is_nan()),
                        "NaN metric: {:?}",
                        r.metrics
                    );
                }
                Ok(Some(r.status))
            }
        });
        match outcome {
            Ok(Err(path)) => {
                assert!(!path.is_empty());
                refused += 1;
            }
            Ok(Ok(_)) => ran += 1,
            Err(_) => panic!("panic on mutation {k}: {v}"),
        }
    }
    eprintln!("random mutations: {ran} ran, {refused} refused");
    assert!(ran > 50 && refused > 50);
}
