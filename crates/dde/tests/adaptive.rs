//! Error control (`Params::tolerance`, issue 15) against exact solutions: the global error
//! follows the tolerance, a fast transient then slow motion takes fewer steps than the fixed
//! step at equal error, breaking points and clock ticks are still landed on, rejections are
//! counted, the recording keeps the fixed-step grid (grid times passed by a step recorded by
//! interpolation), bad tolerances are refused.

use netrobots_dde::test_problems::{Manufactured, SampledScalar, ScalarLag};
use netrobots_dde::{
    ChannelKind, DdeError, Delay, Delayed, History, Integrator, Layout, Outputs, Params, ReaderId,
    Status, StepOutcome, System, Tolerance,
};

fn tol(t: f64) -> Option<Tolerance> {
    Some(Tolerance::new(t, t))
}

/// Runs to the end; returns the integrator (its recording, counters) and the accepted nodes.
fn run<S: System>(
    layout: Layout,
    sys: &mut S,
    x0: &[f64],
    t_end: f64,
    p: Params,
) -> (Integrator, Vec<f64>) {
    let mut integ = Integrator::new(layout, p).expect("setup");
    integ.reset(sys, x0, t_end).expect("reset");
    let mut nodes = vec![0.0];
    loop {
        let out = integ.step(sys).expect("step");
        nodes.push(integ.time_secs());
        if let StepOutcome::Done(st) = out {
            assert_eq!(st, Status::Finished);
            break;
        }
    }
    (integ, nodes)
}

/// Largest |x_i − exact_i(t)| over the recording.
fn max_error(integ: &Integrator, exact: impl Fn(f64) -> Vec<f64>) -> f64 {
    let rec = integ.recording();
    let mut worst = 0.0f64;
    for i in 0..rec.len() {
        let want = exact(rec.times_secs()[i]);
        for (a, b) in rec.state(i).iter().zip(&want) {
            worst = worst.max((a - b).abs());
        }
    }
    worst
}

/// Least-squares slope of log(error) against log(tolerance).
fn slope(tols: &[f64], errs: &[f64]) -> f64 {
    let (x, y): (Vec<f64>, Vec<f64>) = tols.iter().zip(errs).map(|(t, e)| (t.ln(), e.ln())).unzip();
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

const TOLS: [f64; 4] = [1e-5, 1e-6, 1e-7, 1e-8];

/// Error per unit of tolerance along three decades: error/tol within a factor 8 and between
/// 0.05 and 10, the log-log slope within 0.3 of 1 (control of the error per step gives
/// `tol^{3/4}` where the estimate is of the step's own order, as the quadrature check on a pure
/// delay equation is; the embedded estimate, one order low, gives `tol^1`).
fn check_tracks(name: &str, tols: &[f64], errs: &[f64]) {
    let ratios: Vec<f64> = tols.iter().zip(errs).map(|(t, e)| e / t).collect();
    let (lo, hi) = ratios
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(l, h), &r| (l.min(r), h.max(r)));
    let s = slope(tols, errs);
    eprintln!("{name}: error/tol {ratios:.3?}, slope {s:.3}");
    assert!(
        hi / lo < 8.0 && (0.7..=1.3).contains(&s) && hi < 10.0 && lo > 0.05,
        "{name}: error/tol {ratios:?}, slope {s:.3}"
    );
}

#[test]
fn global_error_follows_the_tolerance_constant_delay() {
    // x' = −x(t − 1): breaking points at 1, 2, 3; exact by the method of steps.
    let exact = ScalarLag::new(1.0, 10.0).unwrap();
    let mut errs = Vec::new();
    for &t in &TOLS {
        let mut p = ScalarLag::new(1.0, 10.0).unwrap();
        let params = Params {
            dt_secs: 0.01,
            record_every: 100,
            tolerance: tol(t),
            ..Params::default()
        };
        let (integ, _) = run(p.layout(), &mut p, &[1.0], 10.0, params);
        errs.push(max_error(&integ, |t| vec![exact.exact(t)]));
    }
    check_tracks("ScalarLag", &TOLS, &errs);
}

#[test]
fn global_error_follows_the_tolerance_time_varying_delay() {
    // Delay 1 + 0.45 sin 2t (rate 0.9), manufactured exact solution cos t + ½ sin 2t.
    let mut errs = Vec::new();
    for &t in &TOLS {
        let mut p = Manufactured::new().unwrap();
        let x0 = p.initial_state();
        let params = Params {
            dt_secs: 0.01,
            record_every: 100,
            tolerance: tol(t),
            ..Params::default()
        };
        let (integ, _) = run(p.layout(), &mut p, &x0, 10.0, params);
        errs.push(max_error(&integ, |t| vec![Manufactured::exact(t)]));
    }
    check_tracks("Manufactured", &TOLS, &errs);
}

/// A fast transient, then slow motion: `y' = −λ y` (exact `e^{−λt}`) beside the delayed
/// `x' = −x(t − 1)` (exact by the method of steps).
struct FastSlow {
    lambda: f64,
    r: ReaderId,
    ch: netrobots_dde::ChannelId,
    lag: ScalarLag,
}

impl FastSlow {
    fn new(lambda: f64) -> (Layout, Self) {
        let mut layout = Layout::new();
        let ch = layout
            .add_channel("x", 1, ChannelKind::State, History::InitialState)
            .unwrap();
        let r = layout
            .add_reader(ch, Delay::constant(1.0).unwrap())
            .unwrap();
        (
            layout,
            Self {
                lambda,
                r,
                ch,
                lag: ScalarLag::new(1.0, 20.0).unwrap(),
            },
        )
    }
    fn exact(&self, t: f64) -> Vec<f64> {
        vec![(-self.lambda * t).exp(), self.lag.exact(t)]
    }
}

impl System for FastSlow {
    fn state_dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, x: &[f64], d: &Delayed<'_>, dxdt: &mut [f64]) {
        dxdt[0] = -self.lambda * x[0];
        dxdt[1] = -d.read(self.r);
    }
    fn outputs(&mut self, _t: f64, x: &[f64], _d: &Delayed<'_>, out: &mut Outputs<'_>) {
        out.set_scalar(self.ch, x[1]);
    }
}

#[test]
fn fewer_steps_than_the_fixed_step_at_equal_error() {
    let t_end = 20.0;
    let (layout, mut p) = FastSlow::new(20.0);
    let params = Params {
        dt_secs: 1e-3,
        record_every: 500,
        tolerance: tol(1e-7),
        ..Params::default()
    };
    let (integ, _) = run(layout.clone(), &mut p, &[1.0, 1.0], t_end, params);
    let err_a = max_error(&integ, |t| p.exact(t));
    let steps_a = integ.steps_taken() + integ.steps_rejected();
    assert!(err_a < 1e-5, "adaptive error {err_a:e}");
    // The fixed step needed for the same error (halving from 1e-2 until it is reached), on the
    // same 0.5 s recording grid.
    let mut dt = 1e-2;
    let steps_f = loop {
        let params = Params {
            dt_secs: dt,
            record_every: (0.5 / dt).round() as usize,
            ..Params::default()
        };
        let (fixed, _) = run(layout.clone(), &mut p, &[1.0, 1.0], t_end, params);
        assert_eq!(
            fixed.recording().times_secs(),
            integ.recording().times_secs(),
            "same grid"
        );
        if max_error(&fixed, |t| p.exact(t)) <= err_a {
            break fixed.steps_taken();
        }
        dt /= 2.0;
        assert!(dt > 1e-6, "the fixed step never reached {err_a:e}");
    };
    assert!(
        steps_a * 5 < steps_f,
        "adaptive {steps_a} steps (with rejections) vs fixed {steps_f} at error {err_a:e}"
    );
}

#[test]
fn breaking_points_grid_nodes_and_ticks_are_landed() {
    let mut p = ScalarLag::new(0.7, 6.0).unwrap();
    let params = Params {
        dt_secs: 0.25,
        record_every: 2,
        tolerance: tol(1e-6),
        ..Params::default()
    };
    let (integ, nodes) = run(p.layout(), &mut p, &[1.0], 6.0, params);
    let want = [0.7, 1.4, 2.1];
    assert_eq!(integ.breaking_points().len(), 3);
    assert!(
        integ
            .breaking_points()
            .iter()
            .zip(want)
            .all(|(a, b)| (a - b).abs() < 1e-12)
    );
    for b in integ.breaking_points() {
        assert!(
            nodes.iter().any(|t| (t - b).abs() < 1e-12),
            "break {b} not landed: {nodes:?}"
        );
    }
    // Recorded on the grid record_every × dt = 0.5 s; the steps pass grid times instead of
    // landing on them (the breaking points and t_end are landed), and the rows they record by
    // interpolation are as accurate as the nodes' (the method of steps' exact solution).
    let rec = integ.recording().times_secs();
    assert_eq!(rec.len(), 13);
    for (j, t) in rec.iter().enumerate() {
        assert_eq!(*t, (2 * j) as f64 * 0.25);
    }
    let passed = rec.iter().filter(|t| !nodes.contains(t)).count();
    assert!(passed >= 5, "{passed} grid times passed: {nodes:?}");
    assert!(nodes.contains(&6.0));
    let err = max_error(&integ, |t| vec![p.exact(t)]);
    assert!(err < 1e-5, "recorded error {err:e}");
    // More nodes than the landings: the controller chose its own steps in between.
    assert!(nodes.len() > 3 + 3);

    // A sampled loop: every tick is landed on, so the held input is exact between ticks and
    // the solution matches the exact discretisation to the tolerance.
    let mut s = SampledScalar::new(-1.0, 2.0, 1.5, 0.013, 0.004).unwrap();
    let mut t = Tolerance::new(1e-8, 1e-8);
    t.max_step_secs = 0.1;
    let params = Params {
        dt_secs: 0.1,
        tolerance: Some(t),
        ..Params::default()
    };
    let (integ, nodes) = run(s.layout(), &mut s, &[1.0], 2.0, params);
    assert_eq!(s.ticks_seen.len(), 154);
    for tk in &s.ticks_seen {
        assert!(
            nodes.iter().any(|t| (t - tk).abs() < 1e-12),
            "tick {tk} not landed"
        );
    }
    let err = max_error(&integ, |t| vec![s.exact(1.0, t)]);
    assert!(err < 1e-8, "sampled loop error {err:e}");
}

/// `x' = −x + A e^{−((t − t0)/σ)²}`: a narrow pulse no breaking point announces; counts the
/// steps begun (tried).
struct Pulse {
    tried: usize,
}

impl System for Pulse {
    fn state_dim(&self) -> usize {
        1
    }
    fn begin_step(&mut self, _t: f64, _h: f64) {
        self.tried += 1;
    }
    fn rhs(&mut self, t: f64, x: &[f64], _d: &Delayed<'_>, dxdt: &mut [f64]) {
        let u = (t - 3.0) / 0.02;
        dxdt[0] = -x[0] + 50.0 * (-u * u).exp();
    }
}

#[test]
fn rejected_steps_are_counted_and_tried_again() {
    let mut p = Pulse { tried: 0 };
    let mut t = Tolerance::new(1e-6, 1e-6);
    t.max_step_secs = 0.5;
    let params = Params {
        dt_secs: 1.0,
        tolerance: Some(t),
        ..Params::default()
    };
    let (integ, _) = run(Layout::new(), &mut p, &[1.0], 6.0, params);
    assert!(
        integ.steps_rejected() > 0,
        "the pulse was stepped over without a rejection"
    );
    assert_eq!(p.tried, integ.steps_taken() + integ.steps_rejected());
    // Exact: x = e^{−t} + 50 ∫_0^t e^{−(t − s)} e^{−((s − 3)/σ)²} ds.
    let exact = |tt: f64| {
        let g = |s: f64| (-(tt - s)).exp() * 50.0 * (-((s - 3.0) / 0.02).powi(2)).exp();
        (-tt).exp() + netrobots_dde::test_problems::integrate(g, 0.0, tt, 400)
    };
    let err = max_error(&integ, |tt| vec![exact(tt)]);
    assert!(err < 1e-5, "error {err:e}");
}

/// `x' = x²` from `x(0) = 1`: blows up at `t = 1`.
struct BlowUp;

impl System for BlowUp {
    fn state_dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, x: &[f64], _d: &Delayed<'_>, dxdt: &mut [f64]) {
        dxdt[0] = x[0] * x[0];
    }
}

#[test]
fn a_singularity_ends_the_run_with_step_too_small() {
    let mut t = Tolerance::new(1e-6, 1e-6);
    t.max_step_secs = 0.1;
    t.min_step_secs = 1e-6;
    let params = Params {
        dt_secs: 0.1,
        tolerance: Some(t),
        ..Params::default()
    };
    let mut integ = Integrator::new(Layout::new(), params).unwrap();
    match integ.run(&mut BlowUp, &[1.0], 2.0) {
        Err(DdeError::StepTooSmall {
            t_secs,
            h_secs,
            min_step_secs,
        }) => {
            assert!(t_secs < 1.0 && t_secs > 0.99, "stopped at {t_secs}");
            assert!(h_secs < min_step_secs && min_step_secs == 1e-6);
            // Up to there the solution is 1 / (1 − t).
            assert!(
                (integ.state()[0] - 1.0 / (1.0 - t_secs)).abs() < 1e-4 / (1.0 - t_secs).powi(2)
            );
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn bad_tolerances_are_refused_by_name() {
    let lag = ScalarLag::new(1.0, 2.0).unwrap();
    let cases = [
        (Tolerance::new(0.0, 1e-6), "tolerance.rtol"),
        (Tolerance::new(f64::NAN, 1e-6), "tolerance.rtol"),
        (Tolerance::new(1e-6, 0.0), "tolerance.atol"),
        (Tolerance::new(1e-6, -1.0), "tolerance.atol"),
        (
            Tolerance {
                max_step_secs: 0.0,
                ..Tolerance::new(1e-6, 1e-6)
            },
            "tolerance.max_step_secs",
        ),
        (
            Tolerance {
                min_step_secs: 2.0,
                ..Tolerance::new(1e-6, 1e-6)
            },
            "tolerance.min_step_secs",
        ),
    ];
    for (t, want) in cases {
        let params = Params {
            tolerance: Some(t),
            ..Params::default()
        };
        match Integrator::new(lag.layout(), params) {
            Err(DdeError::InvalidParameter { name, .. }) => assert_eq!(name, want),
            other => panic!("{want}: {other:?}"),
        }
    }
    // No reader bounds the step: a largest step is required.
    let params = Params {
        tolerance: tol(1e-6),
        ..Params::default()
    };
    assert!(matches!(
        Integrator::new(Layout::new(), params),
        Err(DdeError::InvalidParameter {
            name: "tolerance.max_step_secs",
            ..
        })
    ));
    // The step is capped at the shortest delay, whatever dt says.
    let params = Params {
        dt_secs: 5.0,
        tolerance: tol(1e-6),
        ..Params::default()
    };
    let integ = Integrator::new(lag.layout(), params).unwrap();
    assert_eq!(integ.step_limits_secs(), Some((1.0, 1e-6)));
}

#[test]
fn the_same_inputs_give_the_same_steps() {
    let go = || {
        let mut p = Manufactured::new().unwrap();
        let x0 = p.initial_state();
        let params = Params {
            dt_secs: 0.1,
            tolerance: tol(1e-6),
            ..Params::default()
        };
        let (integ, nodes) = run(p.layout(), &mut p, &x0, 5.0, params);
        (
            nodes,
            integ.recording().states().to_vec(),
            integ.steps_rejected(),
        )
    };
    let (a, b) = (go(), go());
    assert!(
        a.0.iter()
            .zip(&b.0)
            .all(|(x, y)| x.to_bits() == y.to_bits())
            && a.0.len() == b.0.len()
    );
    assert!(
        a.1.iter()
            .zip(&b.1)
            .all(|(x, y)| x.to_bits() == y.to_bits())
    );
    assert_eq!(a.2, b.2);
}
