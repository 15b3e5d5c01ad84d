//! Clocks (sampled-data systems, `Layout::add_clock`): the integrator lands a step on every
//! tick and on every arrival of a held channel's tick, calls `System::sample` once per tick,
//! and keeps RK4's order between events. Checked against exact solutions built independently
//! (`test_problems::{SampledScalar, HeldDelayLine}`).

use netrobots_dde::test_problems::{HeldDelayLine, SampledScalar};
use netrobots_dde::{Delay, Integrator, Params, Status};

fn run_scalar(period: f64, offset: f64, dt: f64, t_end: f64) -> (SampledScalar, Integrator) {
    let mut p = SampledScalar::new(-0.7, 2.0, 1.5, period, offset).unwrap();
    let mut integ = Integrator::new(
        p.layout(),
        Params {
            dt_secs: dt,
            ..Params::default()
        },
    )
    .unwrap();
    assert_eq!(integ.run(&mut p, &[1.0], t_end).unwrap(), Status::Finished);
    (p, integ)
}

#[test]
fn a_zero_order_hold_loop_matches_its_exact_discretisation() {
    // Ticks on the grid (T_s = 4 dt) and off it (T_s = 0.0137 s, dt = 5 ms, offset 3 ms).
    for (period, offset, dt) in [
        (0.02, 0.0, 0.005),
        (0.0137, 0.003, 0.005),
        (0.05, 0.0, 0.01),
    ] {
        let (p, integ) = run_scalar(period, offset, dt, 3.0);
        let exact = p.exact(1.0, 3.0);
        let err = (integ.state()[0] - exact).abs();
        // RK4 between ticks on x' = a x + b u: local error (a h)^5 / 120 per step.
        assert!(
            err < 1e-9 * exact.abs().max(1.0),
            "T_s {period}, dt {dt}: error {err:e}"
        );
        // Every recorded node equals the exact solution too.
        let rec = integ.recording();
        for (i, &t) in rec.times_secs().iter().enumerate() {
            let e = (rec.state(i)[0] - p.exact(1.0, t)).abs();
            assert!(e < 1e-9, "t = {t}: {e:e}");
        }
    }
}

#[test]
fn a_missed_tick_would_cost_first_order_so_every_tick_is_landed() {
    // Off-grid ticks: each one inside a regular step adds a step ending on it.
    let (p, integ) = run_scalar(0.0137, 0.003, 0.005, 1.0);
    let ticks: Vec<f64> = (0..)
        .map(|k| 0.003 + k as f64 * 0.0137)
        .take_while(|&t| t < 1.0 - 1e-12)
        .collect();
    assert_eq!(p.ticks_seen.len(), ticks.len());
    for (seen, want) in p.ticks_seen.iter().zip(&ticks) {
        assert_eq!(
            seen.to_bits(),
            want.to_bits(),
            "ticks are offset + k T_s exactly"
        );
    }
    let off_grid = ticks
        .iter()
        .filter(|&&t| ((t / 0.005).round() * 0.005 - t).abs() > 1e-12)
        .count();
    assert_eq!(integ.steps_taken(), 200 + off_grid);
}

#[test]
fn a_held_channel_through_a_delay_is_integrated_exactly() {
    let delays = [
        Delay::constant(0.137).unwrap(),
        Delay::sinusoid(0.2, 0.08, 3.0, 0.4).unwrap(),
    ];
    for delay in delays {
        for (period, dt) in [(0.01, 0.01), (0.013, 0.004)] {
            let mut p = HeldDelayLine::new(period, 2.3, delay.clone()).unwrap();
            let mut integ = Integrator::new(
                p.layout(),
                Params {
                    dt_secs: dt,
                    ..Params::default()
                },
            )
            .unwrap();
            assert_eq!(integ.run(&mut p, &[0.0], 2.0).unwrap(), Status::Finished);
            let rec = integ.recording();
            let worst = rec
                .times_secs()
                .iter()
                .enumerate()
                .map(|(i, &t)| (rec.state(i)[0] - p.exact(t)).abs())
                .fold(0.0, f64::max);
            // Piecewise linear: exact up to rounding and the arrivals' bisection (1e-15 s).
            assert!(worst < 1e-11, "{delay:?}, T_s {period}, dt {dt}: {worst:e}");
        }
    }
}

#[test]
fn a_system_stops_the_run_at_a_tick_and_keeps_what_was_recorded() {
    let mut p = SampledScalar::new(-0.7, 2.0, 1.5, 0.1, 0.0).unwrap();
    p.stop_at_secs = 0.45;
    let mut integ = Integrator::new(
        p.layout(),
        Params {
            dt_secs: 0.01,
            ..Params::default()
        },
    )
    .unwrap();
    let st = integ.run(&mut p, &[1.0], 3.0).unwrap();
    let Status::Stopped { t_secs } = st else {
        panic!("{st:?}")
    };
    assert!((t_secs - 0.5).abs() < 1e-12);
    assert_eq!(integ.recording().times_secs().last().copied(), Some(0.5));
    let e = (integ.state()[0] - p.exact(1.0, 0.5)).abs();
    assert!(e < 1e-9);
    // A stop at t = 0: the run ends before the first step.
    let mut p = SampledScalar::new(-0.7, 2.0, 1.5, 0.1, 0.0).unwrap();
    p.stop_at_secs = 0.0;
    let mut integ = Integrator::new(
        p.layout(),
        Params {
            dt_secs: 0.01,
            ..Params::default()
        },
    )
    .unwrap();
    assert_eq!(
        integ.run(&mut p, &[1.0], 3.0).unwrap(),
        Status::Stopped { t_secs: 0.0 }
    );
    assert_eq!(integ.steps_taken(), 0);
    assert_eq!(p.ticks_seen, vec![0.0]);
}
