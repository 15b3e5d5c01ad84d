//! Observed orders of convergence against exact solutions (issue 3, "Tests").
//!
//! Errors are the maximum absolute error over all recorded nodes; the observed order between
//! two steps is `log2(e(dt) / e(dt/2))`.

use netrobots_dde::test_problems::{Manufactured, ScalarLag, SwitchOnLoop};
use netrobots_dde::{Integrator, Layout, Params, Status, System};

fn max_error<S: System>(
    layout: Layout,
    sys: &mut S,
    x0: &[f64],
    t_end: f64,
    params: Params,
    exact: impl Fn(f64, &[f64]) -> f64,
) -> f64 {
    let mut integ = Integrator::new(layout, params).expect("setup");
    let st = integ.run(sys, x0, t_end).expect("run");
    assert_eq!(st, Status::Finished);
    let rec = integ.recording();
    assert!((rec.times_secs()[rec.len() - 1] - t_end).abs() < 1e-12);
    (0..rec.len())
        .map(|i| exact(rec.times_secs()[i], rec.state(i)))
        .fold(0.0, f64::max)
}

fn orders(errs: &[f64]) -> Vec<f64> {
    errs.windows(2).map(|w| (w[0] / w[1]).log2()).collect()
}

const DTS: [f64; 3] = [0.02, 0.01, 0.005];

fn lag_errors(tau: f64) -> Vec<f64> {
    DTS.iter()
        .map(|&dt| {
            let mut p = ScalarLag::new(tau, 10.0).unwrap();
            let exact = p.clone();
            let params = Params {
                dt_secs: dt,
                ..Params::default()
            };
            max_error(p.layout(), &mut p, &[1.0], 10.0, params, |t, x| {
                (x[0] - exact.exact(t)).abs()
            })
        })
        .collect()
}

#[test]
fn method_of_steps_reference_is_right() {
    let p = ScalarLag::new(1.0, 10.0).unwrap();
    // x = 1 - t on [0, 1]; 1 - t + (t-1)^2/2 on [1, 2]
    assert!((p.exact(0.5) - 0.5).abs() < 1e-15);
    assert!((p.exact(1.5) - (1.0 - 1.5 + 0.125)).abs() < 1e-15);
    // derivative check by central differences: x'(t) = -x(t - 1)
    for &t in &[2.3, 5.7, 9.1] {
        let d = (p.exact(t + 1e-5) - p.exact(t - 1e-5)) / 2e-5;
        assert!((d + p.exact(t - 1.0)).abs() < 1e-8, "t={t}");
    }
}

#[test]
fn scalar_lag_tau_one_is_fourth_order() {
    let e = lag_errors(1.0);
    let o = orders(&e);
    eprintln!("x' = -x(t-1): errors {e:?}, orders {o:?}");
    assert!(o.iter().all(|&q| q >= 3.7), "{o:?}");
}

#[test]
fn scalar_lag_off_grid_tau_is_fourth_order() {
    let e = lag_errors(0.3137);
    let o = orders(&e);
    eprintln!("x' = -x(t-0.3137): errors {e:?}, orders {o:?}");
    assert!(o.iter().all(|&q| q >= 3.7), "{o:?}");
}

#[test]
fn manufactured_time_varying_delay_is_fourth_order() {
    let e: Vec<f64> = DTS
        .iter()
        .map(|&dt| {
            let mut p = Manufactured::new().unwrap();
            let x0 = p.initial_state();
            let params = Params {
                dt_secs: dt,
                ..Params::default()
            };
            max_error(p.layout(), &mut p, &x0, 10.0, params, |t, x| {
                (x[0] - Manufactured::exact(t)).abs()
            })
        })
        .collect();
    let o = orders(&e);
    eprintln!("manufactured, T = 1 + 0.45 sin 2t: errors {e:?}, orders {o:?}");
    assert!(o.iter().all(|&q| q >= 3.7), "{o:?}");
}

fn loop_errors(max_break_order: Option<u32>, dts: &[f64]) -> Vec<f64> {
    dts.iter()
        .map(|&dt| {
            let mut p = SwitchOnLoop::new().unwrap();
            let exact = p.clone();
            let x0 = p.initial_state();
            let t_end = p.exact_until_secs();
            let params = Params {
                dt_secs: dt,
                max_break_order,
                ..Params::default()
            };
            max_error(p.layout(), &mut p, &x0, t_end, params, |t, x| {
                let e = exact.exact(t);
                (x[0] - e[0]).abs().max((x[1] - e[1]).abs())
            })
        })
        .collect()
}

#[test]
fn switch_on_loop_reference_is_right() {
    let p = SwitchOnLoop::new().unwrap();
    let [xi1, xi2] = p.switch_on_secs();
    assert!(xi1 > 0.5 && xi2 > 0.75 && p.exact_until_secs() > xi1.max(xi2));
    // x1' = -x1 + x2(t - T2(t)) after the switch-on, with x2 = e^{-s}/2 before ξ1.
    let t = 0.5 * (xi2 + p.exact_until_secs());
    let h = 1e-5;
    let d = (p.exact(t + h)[0] - p.exact(t - h)[0]) / (2.0 * h);
    let s = t - (0.9 + 0.15 * (2.0 * t + 1.0).sin());
    assert!(s < xi1);
    assert!((d - (-p.exact(t)[0] + 0.5 * (-s).exp())).abs() < 1e-8);
}

#[test]
fn switch_on_loop_needs_breaking_points() {
    let with = loop_errors(Some(3), &DTS);
    let ow = orders(&with);
    // Without breaking points the error constant depends on where the jump falls in its
    // step; compare the worst error over a band of steps near 0.02 with that near 0.005.
    let band = |d0: f64| -> Vec<f64> { (0..8).map(|k| d0 * (1.0 - 0.025 * k as f64)).collect() };
    let worst = |d0: f64| loop_errors(None, &band(d0)).into_iter().fold(0.0, f64::max);
    let (wa, wb) = (worst(0.02), worst(0.005));
    let fitted = (wa / wb).log2() / 2.0;
    eprintln!(
        "switch-on loop: with breaks {with:?} orders {ow:?}; without: worst {wa:e} / {wb:e}, order {fitted}"
    );
    assert!(ow.iter().all(|&q| q >= 3.0), "{ow:?}");
    assert!(
        fitted < 1.6,
        "fitted order without breaking points {fitted}"
    );
    assert!(wb > 1e4 * with[2]);
}
