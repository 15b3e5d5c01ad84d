//! History window bound, refusals with typed errors, divergence status, chunked driving, and
//! vector and state-slice channels.

use netrobots_dde::test_problems::{DelayLine, Manufactured, OscillatorChain, ScalarLag};
use netrobots_dde::{
    ChannelKind, DdeError, Delay, DelayModel, Delayed, Divergence, History, Integrator, Layout,
    Outputs, Params, ReaderId, Status, StepOutcome, System,
};

#[test]
fn history_window_stays_bounded() {
    for (dt, layout, mut sys) in [
        (
            0.01,
            Manufactured::new().unwrap().layout(),
            Box::new(Manufactured::new().unwrap()) as Box<dyn System>,
        ),
        (
            0.007,
            ScalarLag::new(0.3137, 30.0).unwrap().layout(),
            Box::new(ScalarLag::new(0.3137, 30.0).unwrap()),
        ),
        (
            0.01,
            DelayLine::new(2.0, 0.5, 0.3137).unwrap().layout(),
            Box::new(DelayLine::new(2.0, 0.5, 0.3137).unwrap()),
        ),
    ] {
        let t_m = layout.max_delay_secs();
        let bound = (t_m / dt).ceil() as usize + 3;
        let x0 = vec![1.0; sys.state_dim()];
        let mut integ = Integrator::new(
            layout,
            Params {
                dt_secs: dt,
                record_every: 50,
                ..Params::default()
            },
        )
        .unwrap();
        integ.reset(sys.as_mut(), &x0, 30.0).unwrap();
        let mut max_len = 0;
        loop {
            let out = integ.step(sys.as_mut()).unwrap();
            max_len = max_len.max(integ.history_len());
            if let Some((from, to)) = integ.history_span_secs() {
                // The window always covers the largest delay once enough time has passed.
                assert!(to - from >= t_m.min(to) - 1e-12);
            }
            if let StepOutcome::Done(st) = out {
                assert_eq!(st, Status::Finished);
                break;
            }
        }
        // "A few samples": the breaking points that can share one window (algebraic waves
        // bounce forever, so the delay line has one per T inside each window).
        let extra = integ.history_capacity() - ((t_m / dt).ceil() as usize + 3);
        eprintln!(
            "T_M = {t_m}, dt = {dt}: max history {max_len} intervals, capacity {}, bound {bound} + {extra}",
            integ.history_capacity()
        );
        assert!(extra <= 4);
        assert!(max_len <= bound + extra);
        assert!(integ.recording().len() <= 30.0f64.div_euclid(dt * 50.0) as usize + 2);
    }
}

#[test]
fn delay_shorter_than_step_is_refused_by_name() {
    let mut layout = Layout::new();
    let c = layout
        .add_channel("edge_3_to_7", 2, ChannelKind::State, History::Zero)
        .unwrap();
    layout
        .add_reader(c, Delay::sinusoid(0.01, 0.005, 1.0, 0.0).unwrap())
        .unwrap();
    let err = Integrator::new(
        layout,
        Params {
            dt_secs: 0.01,
            ..Params::default()
        },
    )
    .unwrap_err();
    assert!(matches!(err, DdeError::DelayShorterThanStep { .. }));
    let msg = err.to_string();
    assert!(
        msg.contains("edge_3_to_7") && msg.contains("0.005"),
        "{msg}"
    );
}

#[test]
fn bad_inputs_are_typed_errors() {
    let mut layout = Layout::new();
    let c = layout
        .add_channel("x", 1, ChannelKind::State, History::Zero)
        .unwrap();
    assert!(matches!(
        layout.add_channel("x", 1, ChannelKind::State, History::Zero),
        Err(DdeError::DuplicateChannel(_))
    ));
    assert!(
        layout
            .add_channel("y", 2, ChannelKind::State, History::Constant(vec![1.0]))
            .is_err()
    );
    // Rate 1.25 is a valid model ...
    assert!(
        layout
            .add_reader(c, Delay::sinusoid(1.0, 0.5, 2.5, 0.0).unwrap())
            .is_ok()
    );
    // ... but not integrable: t - T(t) would run backwards.
    assert!(matches!(
        Integrator::new(
            layout.clone(),
            Params {
                dt_secs: 0.01,
                ..Params::default()
            }
        ),
        Err(DdeError::DelayRateTooHigh { .. })
    ));
    assert!(
        Integrator::new(
            Layout::new(),
            Params {
                dt_secs: -1.0,
                ..Params::default()
            }
        )
        .is_err()
    );
    assert!(
        Integrator::new(
            Layout::new(),
            Params {
                record_every: 0,
                ..Params::default()
            }
        )
        .is_err()
    );
    let mut p = ScalarLag::new(1.0, 2.0).unwrap();
    let mut integ = Integrator::new(
        p.layout(),
        Params {
            dt_secs: 0.1,
            ..Params::default()
        },
    )
    .unwrap();
    assert!(matches!(integ.step(&mut p), Err(DdeError::NotRunning)));
    assert!(matches!(
        integ.reset(&mut p, &[1.0, 2.0], 1.0),
        Err(DdeError::DimensionMismatch { .. })
    ));
    assert!(integ.reset(&mut p, &[1.0], f64::NAN).is_err());
}

/// A system whose delay model lies about its bounds.
#[derive(Debug)]
struct Liar;
impl DelayModel for Liar {
    fn delay_secs(&self, _t: f64) -> f64 {
        5.0
    }
    fn max_delay_secs(&self) -> f64 {
        0.5
    }
    fn min_delay_secs(&self) -> f64 {
        0.5
    }
    fn max_rate(&self) -> f64 {
        0.0
    }
}

struct Reads(ReaderId, netrobots_dde::ChannelId);
impl System for Reads {
    fn state_dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, _x: &[f64], d: &Delayed<'_>, dx: &mut [f64]) {
        dx[0] = -d.read(self.0);
    }
    fn outputs(&mut self, _t: f64, x: &[f64], _d: &Delayed<'_>, out: &mut Outputs<'_>) {
        out.set(self.1, x);
    }
}

#[test]
fn reads_outside_the_window_are_errors_not_panics() {
    // Gathered with the point, or located on its first read (`set_reader_on_demand`).
    for on_demand in [false, true] {
        let mut layout = Layout::new();
        let c = layout
            .add_channel("x", 1, ChannelKind::State, History::InitialState)
            .unwrap();
        let r = layout
            .add_reader(c, Delay::custom(std::sync::Arc::new(Liar)).unwrap())
            .unwrap();
        if on_demand {
            layout.set_reader_on_demand(r).unwrap();
        }
        let mut sys = Reads(r, c);
        let mut integ = Integrator::new(
            layout,
            Params {
                dt_secs: 0.1,
                ..Params::default()
            },
        )
        .unwrap();
        let err = integ.run(&mut sys, &[1.0], 10.0).unwrap_err();
        assert!(
            matches!(err, DdeError::HistoryOutOfRange { ref channel, .. } if channel == "x"),
            "{err}"
        );
    }
}

/// x' = x (t - 0.5) grows without bound.
#[test]
fn divergence_is_a_status() {
    struct Grow(ReaderId, netrobots_dde::ChannelId);
    impl System for Grow {
        fn state_dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, _t: f64, _x: &[f64], d: &Delayed<'_>, dx: &mut [f64]) {
            dx[0] = 3.0 * d.read(self.0);
        }
        fn outputs(&mut self, _t: f64, x: &[f64], _d: &Delayed<'_>, out: &mut Outputs<'_>) {
            out.set(self.1, x);
        }
    }
    let mut layout = Layout::new();
    let c = layout
        .add_channel("x", 1, ChannelKind::State, History::InitialState)
        .unwrap();
    let r = layout.add_reader(c, Delay::constant(0.5).unwrap()).unwrap();
    let params = Params {
        dt_secs: 0.01,
        max_abs_state: 1e3,
        ..Params::default()
    };
    let mut integ = Integrator::new(layout, params).unwrap();
    match integ.run(&mut Grow(r, c), &[1.0], 100.0).unwrap() {
        Status::Diverged {
            t_secs,
            reason: Divergence::BoundExceeded { index: 0, value },
        } => {
            assert!(t_secs > 1.0 && t_secs < 10.0 && value > 1e3);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn chunked_driving_matches_a_single_run() {
    let mut a = OscillatorChain::new(4, Some(0.25)).unwrap();
    let mut b = a.clone();
    let x0 = a.initial_state();
    let params = Params {
        dt_secs: 0.01,
        record_every: 10,
        ..Params::default()
    };
    let mut ia = Integrator::new(a.layout(), params.clone()).unwrap();
    ia.run(&mut a, &x0, 3.0).unwrap();
    let mut ib = Integrator::new(b.layout(), params).unwrap();
    ib.reset(&mut b, &x0, 3.0).unwrap();
    assert_eq!(ib.advance_to(&mut b, 1.234).unwrap(), None);
    assert!(ib.time_secs() >= 1.234 && ib.time_secs() < 1.25);
    assert_eq!(ib.advance_to(&mut b, 10.0).unwrap(), Some(Status::Finished));
    assert_eq!(ia.state(), ib.state());
    assert_eq!(ia.recording().states(), ib.recording().states());
}

/// A 3-vector channel read through a piecewise-linear plus constant delay; the system is
/// linear in the delayed vector, and the exact solution is known: x_i' = -k_i x_i(t - T(t))
/// with x_i = c_i for t <= 0 is the same scalar problem scaled — compare with a scalar run.
#[test]
fn vector_channels_read_componentwise() {
    struct Vec3 {
        r: ReaderId,
        c: netrobots_dde::ChannelId,
        buf: [f64; 3],
    }
    impl System for Vec3 {
        fn state_dim(&self) -> usize {
            3
        }
        fn rhs(&mut self, _t: f64, _x: &[f64], d: &Delayed<'_>, dx: &mut [f64]) {
            d.read_into(self.r, &mut self.buf);
            for (d, b) in dx.iter_mut().zip(self.buf) {
                *d = -b;
            }
        }
        fn outputs(&mut self, _t: f64, x: &[f64], _d: &Delayed<'_>, out: &mut Outputs<'_>) {
            out.channel_mut(self.c).copy_from_slice(x);
        }
    }
    let delay = || {
        Delay::sum(vec![
            Delay::piecewise_linear(vec![0.0, 2.0, 4.0], vec![0.2, 0.6, 0.3]).unwrap(),
            Delay::constant(0.1).unwrap(),
        ])
        .unwrap()
    };
    let mut layout = Layout::new();
    let c = layout
        .add_channel("v", 3, ChannelKind::State, History::InitialState)
        .unwrap();
    let r = layout.add_reader(c, delay()).unwrap();
    let params = Params {
        dt_secs: 0.01,
        ..Params::default()
    };
    let mut iv = Integrator::new(layout, params.clone()).unwrap();
    iv.run(
        &mut Vec3 {
            r,
            c,
            buf: [0.0; 3],
        },
        &[1.0, -2.0, 0.5],
        5.0,
    )
    .unwrap();

    let mut l1 = Layout::new();
    let c1 = l1
        .add_channel("x", 1, ChannelKind::State, History::InitialState)
        .unwrap();
    let r1 = l1.add_reader(c1, delay()).unwrap();
    let mut is = Integrator::new(l1, params).unwrap();
    is.run(&mut Reads(r1, c1), &[1.0], 5.0).unwrap();
    let s = is.state()[0];
    let v = iv.state();
    for (vi, ci) in v.iter().zip([1.0, -2.0, 0.5]) {
        assert!((vi - ci * s).abs() < 1e-13, "{v:?} {s}");
    }
}

#[test]
fn constant_history_and_send() {
    fn assert_send<T: Send>() {}
    assert_send::<Integrator>();
    assert_send::<Layout>();

    // x' = -x(t - 1) with a constant history equal to x(0) is the ScalarLag problem.
    let exact = ScalarLag::new(1.0, 4.0).unwrap();
    let mut layout = Layout::new();
    let c = layout
        .add_channel("x", 1, ChannelKind::State, History::Constant(vec![1.0]))
        .unwrap();
    let r = layout.add_reader(c, Delay::constant(1.0).unwrap()).unwrap();
    let mut integ = Integrator::new(
        layout,
        Params {
            dt_secs: 0.01,
            ..Params::default()
        },
    )
    .unwrap();
    integ.run(&mut Reads(r, c), &[1.0], 4.0).unwrap();
    // Constant history is treated as a possible jump (order 0): breaks at 1, 2, 3 (4 = t_end).
    assert_eq!(integ.breaking_points().len(), 3);
    assert!((integ.state()[0] - exact.exact(4.0)).abs() < 1e-10);
    // A different constant: x = 2 before 0, so x(t) = 1 - 2t on [0, 1].
    let mut layout = Layout::new();
    let c = layout
        .add_channel("x", 1, ChannelKind::State, History::Constant(vec![2.0]))
        .unwrap();
    let r = layout.add_reader(c, Delay::constant(1.0).unwrap()).unwrap();
    let mut integ = Integrator::new(
        layout,
        Params {
            dt_secs: 0.01,
            ..Params::default()
        },
    )
    .unwrap();
    integ.run(&mut Reads(r, c), &[1.0], 0.5).unwrap();
    assert!((integ.state()[0] - 0.0).abs() < 1e-13);
}

/// `u' = 0`, `x' = −x(t − 1)` with `x = 1` for `t ≤ 0`, the delayed `x` taken from the channel
/// `x[1..2]`, filled either by the integrator (a state-slice channel, no `outputs`) or by the
/// system's `outputs`. Method of steps: `x(2) = 1 − 2 + 2²/2 − ... = −1/2` exactly on `[1, 2]`
/// (`x(t) = 1 − t + (t − 1)²/2`).
#[test]
fn state_slice_channels_need_no_outputs() {
    struct Lag {
        r: ReaderId,
        ch: Option<netrobots_dde::ChannelId>,
    }
    impl System for Lag {
        fn state_dim(&self) -> usize {
            2
        }
        fn rhs(&mut self, _t: f64, _x: &[f64], d: &Delayed<'_>, dx: &mut [f64]) {
            dx[0] = 0.0;
            dx[1] = -d.read(self.r);
        }
        fn outputs(&mut self, _t: f64, x: &[f64], _d: &Delayed<'_>, out: &mut Outputs<'_>) {
            // Only the plain-channel variant writes; a state-slice run never calls this.
            match self.ch {
                Some(ch) => out.set(ch, &x[1..2]),
                None => panic!("outputs called although every channel is a state slice"),
            }
        }
    }
    let run = |slice: bool| {
        let mut layout = Layout::new();
        let ch = if slice {
            layout.add_state_channel("x", 1, 1, History::InitialState)
        } else {
            layout.add_channel("x", 1, ChannelKind::State, History::InitialState)
        }
        .unwrap();
        assert_eq!(layout.channel_state_slice(ch), slice.then_some(1..2));
        let r = layout
            .add_reader(ch, Delay::constant(1.0).unwrap())
            .unwrap();
        let mut sys = Lag {
            r,
            ch: (!slice).then_some(ch),
        };
        let params = Params {
            dt_secs: 0.01,
            ..Params::default()
        };
        let mut integ = Integrator::new(layout, params).unwrap();
        assert_eq!(
            integ.run(&mut sys, &[7.0, 1.0], 2.0).unwrap(),
            Status::Finished
        );
        (
            integ.state().to_vec(),
            integ.recording().channels().to_vec(),
        )
    };
    let (x_slice, y_slice) = run(true);
    let (x_plain, y_plain) = run(false);
    assert!((x_slice[1] + 0.5).abs() < 1e-10, "x(2) = {}", x_slice[1]);
    assert_eq!(x_slice[0], 7.0);
    // The same numbers either way but for the stored cubics: a state slice's is sampled at
    // θ = 1/3, 2/3 on the state's quintic Hermite interpolant, a plain channel's, evaluated once
    // per step at its midpoint, from the quartic through five samples (the integrator's module
    // docs); both are within O(h⁴) of the channel and O(h⁵) = 1e-10 of each other here
    // (measured 9e-16). The recorded channel is the state component.
    let apart = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(u, v)| (u - v).abs())
            .fold(0.0, f64::max)
    };
    assert!(apart(&x_slice, &x_plain) < 1e-10, "{x_slice:?} {x_plain:?}");
    assert!(apart(&y_slice, &y_plain) < 1e-10);
    assert_eq!(y_slice.len(), y_plain.len());

    // A slice past the end of the state is refused when the run starts, naming the channel.
    let mut layout = Layout::new();
    let ch = layout
        .add_state_channel("tail", 1, 2, History::InitialState)
        .unwrap();
    let r = layout
        .add_reader(ch, Delay::constant(1.0).unwrap())
        .unwrap();
    let mut integ = Integrator::new(layout, Params::default()).unwrap();
    let err = integ
        .run(&mut Lag { r, ch: None }, &[0.0, 1.0], 1.0)
        .unwrap_err();
    assert!(err.to_string().contains("'tail'"), "{err}");
}

/// `Layout::set_outputs_state`: outputs that read only `x[0]` of `[x, v, e]` (x' = v,
/// v' = −x(t − 1), e' = v², the channel `x` written by `outputs`) give the same bits with the
/// declaration as without (the inner samples interpolate each entry on its own); `x(2)` is the
/// exact −0.5 of the lag equation from a unit rest; a declaration past the state's end is
/// refused; and (debug builds) an entry read against the declaration is NaN at the samples.
#[test]
fn outputs_state_interpolates_only_the_declared_entries() {
    struct Lag {
        r: ReaderId,
        ch: netrobots_dde::ChannelId,
        /// Read `x[2]` in `outputs` (against a `0..1` declaration).
        cheat: bool,
    }
    impl System for Lag {
        fn state_dim(&self) -> usize {
            3
        }
        fn rhs(&mut self, _t: f64, x: &[f64], d: &Delayed<'_>, dx: &mut [f64]) {
            dx[0] = 0.0;
            dx[1] = -d.read(self.r);
            dx[2] = x[1] * x[1];
        }
        fn outputs(&mut self, _t: f64, x: &[f64], _d: &Delayed<'_>, out: &mut Outputs<'_>) {
            let v = if self.cheat { x[1] + 0.0 * x[2] } else { x[1] };
            out.set(self.ch, &[v]);
        }
    }
    let run = |declared: Option<std::ops::Range<usize>>, cheat: bool| {
        let mut layout = Layout::new();
        let ch = layout
            .add_channel("x", 1, ChannelKind::State, History::InitialState)
            .unwrap();
        let r = layout
            .add_reader(ch, Delay::constant(1.0).unwrap())
            .unwrap();
        if let Some(range) = declared {
            layout.set_outputs_state(range);
        }
        let params = Params {
            dt_secs: 0.01,
            ..Params::default()
        };
        let mut integ = Integrator::new(layout, params).unwrap();
        let st = integ.run(&mut Lag { r, ch, cheat }, &[7.0, 1.0, 0.0], 2.0);
        st.map(|st| {
            (
                st,
                integ.state().to_vec(),
                integ.recording().channels().to_vec(),
            )
        })
    };
    let (st, x_all, y_all) = run(None, false).unwrap();
    assert_eq!(st, Status::Finished);
    assert!((x_all[1] + 0.5).abs() < 1e-10, "x(2) = {}", x_all[1]);
    let (_, x_decl, y_decl) = run(Some(1..2), false).unwrap();
    assert_eq!(x_decl, x_all);
    assert_eq!(y_decl, y_all);
    let err = run(Some(1..4), false).unwrap_err();
    assert!(err.to_string().contains("read by the outputs"), "{err}");
    if cfg!(debug_assertions) {
        let (st, _, _) = run(Some(1..2), true).unwrap();
        assert!(
            matches!(st, Status::Diverged { .. }),
            "x[2] read unnoticed: {st:?}"
        );
    }
}

/// `read_rate_into` on x = sin t (x' = cos t, x = 0 before 0): the delayed rate is
/// cos(t − T) once t > T, zero in the history, and a wrong length is an error.
#[test]
fn delayed_rates_follow_the_channel_derivative() {
    struct Rates {
        r: ReaderId,
        c: netrobots_dde::ChannelId,
        seen: Vec<(f64, f64)>,
        wrong_length: bool,
    }
    impl System for Rates {
        fn state_dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, t: f64, _x: &[f64], d: &Delayed<'_>, dx: &mut [f64]) {
            if self.wrong_length {
                d.read_rate_into(self.r, &mut [0.0; 2]);
            }
            let mut rate = [f64::NAN];
            d.read_rate_into(self.r, &mut rate);
            self.seen.push((t, rate[0]));
            dx[0] = t.cos();
        }
        fn outputs(&mut self, _t: f64, x: &[f64], _d: &Delayed<'_>, out: &mut Outputs<'_>) {
            out.set(self.c, x);
        }
    }
    const T: f64 = 0.5;
    let mut layout = Layout::new();
    let c = layout
        .add_channel("x", 1, ChannelKind::State, History::InitialState)
        .unwrap();
    let r = layout.add_reader(c, Delay::constant(T).unwrap()).unwrap();
    let params = Params {
        dt_secs: 0.01,
        ..Params::default()
    };
    let mut sys = Rates {
        r,
        c,
        seen: Vec::new(),
        wrong_length: false,
    };
    let mut integ = Integrator::new(layout.clone(), params.clone()).unwrap();
    assert_eq!(integ.run(&mut sys, &[0.0], 3.0).unwrap(), Status::Finished);
    let (mut max_err, mut checked) = (0.0f64, 0);
    for &(t, rate) in &sys.seen {
        if t < T - 1e-9 {
            assert_eq!(rate, 0.0, "history rate at t = {t}");
        } else if t > T + 1e-9 {
            max_err = max_err.max((rate - (t - T).cos()).abs());
            checked += 1;
        }
    }
    assert!(checked > 500, "{checked} reads checked");
    // The stored cubic's derivative: O(dt^3) against the exact rate.
    assert!(max_err < 1e-5, "max |rate - cos(t - T)| = {max_err:e}");

    sys.wrong_length = true;
    let mut integ = Integrator::new(layout, params).unwrap();
    let err = integ.run(&mut sys, &[0.0], 3.0).unwrap_err();
    assert!(
        matches!(err, DdeError::BadAccess { ref channel, .. } if channel == "x"),
        "{err}"
    );
}

/// Records every right-hand side's point identifier with its time and read.
struct PointLog {
    r: ReaderId,
    c: netrobots_dde::ChannelId,
    seen: Vec<(u64, f64, f64)>,
}

impl System for PointLog {
    fn state_dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, t: f64, _x: &[f64], d: &Delayed<'_>, dx: &mut [f64]) {
        let y = d.read(self.r);
        self.seen.push((d.point_id(), t, y));
        dx[0] = -y;
    }
    fn outputs(&mut self, _t: f64, x: &[f64], _d: &Delayed<'_>, out: &mut Outputs<'_>) {
        out.set(self.c, x);
    }
}

#[test]
fn a_point_identifier_names_one_set_of_reads() {
    let run = || {
        let mut layout = Layout::new();
        let c = layout
            .add_channel("x", 1, ChannelKind::State, History::InitialState)
            .unwrap();
        let r = layout
            .add_reader(c, Delay::sinusoid(0.3, 0.1, 2.0, 0.0).unwrap())
            .unwrap();
        let mut sys = PointLog {
            r,
            c,
            seen: Vec::new(),
        };
        let params = Params {
            dt_secs: 0.01,
            ..Params::default()
        };
        let mut integ = Integrator::new(layout, params).unwrap();
        assert_eq!(integ.run(&mut sys, &[1.0], 3.0).unwrap(), Status::Finished);
        sys.seen
    };
    let (a, b) = (run(), run());
    let mut by_id = std::collections::HashMap::new();
    for &(id, t, y) in &a {
        // The same identifier: the same time and the same read, to the bit.
        let (t0, y0) = *by_id.entry(id).or_insert((t, y));
        assert_eq!((t0.to_bits(), y0.to_bits()), (t.to_bits(), y.to_bits()));
    }
    // RK4's stages 2 and 3, and stage 4 and the new node, share their points: about two
    // evaluations per identifier.
    let shared = a.len() as f64 / by_id.len() as f64;
    assert!(
        shared > 1.9 && shared <= 2.0,
        "{shared} evaluations per point"
    );
    // Another integrator's identifiers are its own.
    assert!(b.iter().all(|(id, _, _)| !by_id.contains_key(id)));
}

/// The divergence bound holds entry by entry: a state whose entries are all within
/// `max_abs_state` runs on however large their sum of squares, and the first entry past it stops
/// the run at the first node after it crosses (`x_2 = 900 + 100 t` crosses 1e3 at t = 1).
#[test]
fn the_state_bound_is_checked_per_entry() {
    struct Drift;
    impl System for Drift {
        fn state_dim(&self) -> usize {
            3
        }
        fn rhs(&mut self, _t: f64, _x: &[f64], _d: &Delayed<'_>, dx: &mut [f64]) {
            dx.copy_from_slice(&[0.0, 0.0, 100.0]);
        }
    }
    let params = Params {
        dt_secs: 0.01,
        max_abs_state: 1e3,
        ..Params::default()
    };
    let mut integ = Integrator::new(Layout::new(), params.clone()).unwrap();
    // Σ x² = 2.43e6 > 1e6 from the start, each entry below 1e3 until t = 1.
    match integ.run(&mut Drift, &[-900.0, 900.0, 900.0], 2.0).unwrap() {
        Status::Diverged {
            t_secs,
            reason: Divergence::BoundExceeded { index: 2, value },
        } => {
            assert!(t_secs > 1.0 && t_secs <= 1.01 + 1e-12, "t = {t_secs}");
            assert!((value - (900.0 + 100.0 * t_secs)).abs() < 1e-9, "{value}");
        }
        other => panic!("{other:?}"),
    }
    let mut integ = Integrator::new(Layout::new(), params).unwrap();
    assert_eq!(
        integ
            .run(&mut Drift, &[-900.0, 900.0, 900.0], 0.99)
            .unwrap(),
        Status::Finished
    );
}

/// Readers through one delay share a lookup per point; each still reads its own channel, and a
/// reader through another delay its own time: with `x = t` (history included), channel `a = x`
/// and `b = 2x`, the reads through `T(t) = 0.3 + 0.1 sin 2t` are `t − T` and `2(t − T)`, and
/// through the constant 0.25 `2(t − 0.25)` (a cubic reproduces these lines to rounding).
#[test]
fn readers_through_one_delay_read_their_own_channels() {
    struct Clock {
        r: [ReaderId; 3],
        b: netrobots_dde::ChannelId,
        worst: f64,
    }
    impl System for Clock {
        fn state_dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, t: f64, _x: &[f64], d: &Delayed<'_>, dx: &mut [f64]) {
            let s = t - (0.3 + 0.1 * (2.0 * t).sin());
            let want = [s, 2.0 * s, 2.0 * (t - 0.25)];
            for (r, w) in self.r.iter().zip(want) {
                self.worst = self.worst.max((d.read(*r) - w).abs());
            }
            dx[0] = 1.0;
        }
        fn outputs(&mut self, _t: f64, x: &[f64], _d: &Delayed<'_>, out: &mut Outputs<'_>) {
            out.set(self.b, &[2.0 * x[0]]);
        }
    }
    let line = |k: f64| History::Function(netrobots_dde::PastFn::new(move |s, o| o[0] = k * s));
    let mut layout = Layout::new();
    let a = layout.add_state_channel("a", 0, 1, line(1.0)).unwrap();
    let b = layout
        .add_channel("b", 1, ChannelKind::State, line(2.0))
        .unwrap();
    let sine = Delay::sinusoid(0.3, 0.1, 2.0, 0.0).unwrap();
    let r = [
        layout.add_reader(a, sine.clone()).unwrap(),
        layout.add_reader(b, sine).unwrap(),
        layout
            .add_reader(b, Delay::constant(0.25).unwrap())
            .unwrap(),
    ];
    let params = Params {
        dt_secs: 0.01,
        ..Params::default()
    };
    let mut integ = Integrator::new(layout, params).unwrap();
    let mut sys = Clock { r, b, worst: 0.0 };
    assert_eq!(integ.run(&mut sys, &[0.0], 3.0).unwrap(), Status::Finished);
    assert!(sys.worst < 1e-12, "largest read error {:e}", sys.worst);
}

/// `Layout::set_reader_on_demand`: a reader located on its first read at a point reads what a
/// gathered one reads (bit for bit, the run's state too), whether it is read at every
/// evaluation or at a few; outside the window it is still a fault.
#[test]
fn on_demand_readers_read_what_gathered_ones_read() {
    struct Lag {
        r: ReaderId,
        /// Read the reader only at evaluations past this time.
        from: f64,
        reads: Vec<f64>,
    }
    impl System for Lag {
        fn state_dim(&self) -> usize {
            2
        }
        fn rhs(&mut self, t: f64, x: &[f64], d: &Delayed<'_>, dx: &mut [f64]) {
            let lagged = if t >= self.from { d.read(self.r) } else { 0.0 };
            self.reads.push(lagged);
            dx[0] = x[1];
            dx[1] = -lagged - 0.1 * x[1];
        }
    }
    let run = |on_demand: bool, from: f64, delay: f64| {
        let mut layout = Layout::new();
        let c = layout
            .add_state_channel("x", 0, 1, History::InitialState)
            .unwrap();
        let r = layout
            .add_reader(c, Delay::constant(delay).unwrap())
            .unwrap();
        if on_demand {
            layout.set_reader_on_demand(r).unwrap();
        }
        let params = Params {
            dt_secs: 0.01,
            ..Params::default()
        };
        let mut integ = Integrator::new(layout, params).unwrap();
        let mut sys = Lag {
            r,
            from,
            reads: Vec::new(),
        };
        let st = integ.run(&mut sys, &[1.0, 0.0], 3.0);
        (st, integ.state().to_vec(), sys.reads)
    };
    for from in [0.0, 1.5] {
        let (st, x, reads) = run(false, from, 0.7);
        assert_eq!(st.unwrap(), Status::Finished);
        let (st_d, x_d, reads_d) = run(true, from, 0.7);
        assert_eq!(st_d.unwrap(), Status::Finished);
        assert_eq!((x_d, reads_d), (x, reads), "from {from}");
    }
    // An id from another layout.
    let mut other = Layout::new();
    let c = other
        .add_state_channel("x", 0, 1, History::InitialState)
        .unwrap();
    let r = other.add_reader(c, Delay::constant(1.0).unwrap()).unwrap();
    assert!(matches!(
        Layout::new().set_reader_on_demand(r),
        Err(DdeError::UnknownId { .. })
    ));
}

#[test]
fn a_neutral_equation_reading_history_rates_stays_stable() {
    // x'(t) = b x(t) + a x'(t − τ), x = 1 before t = 0 (its rate 0), with b < 0 and |a| < 1:
    // asymptotically stable for every delay (the characteristic roots of
    // λ = b + a λ e^{−λτ} have Re λ < 0: for Re λ ≥ 0, |λ − b| > |λ| ≥ |a λ e^{−λτ}|).
    // The rate read is the derivative of the stored cubic, so a history whose cubics are
    // coupled across steps (the quartic of a fixed-step sample at the midpoint) feeds its
    // parasitic modes back with the gain |a|; the integrator keeps the step's own samples then.
    // (Measured with the quartic: x(200) ≈ −1e26 at dt = 0.01, τ = 1. Near |a| = 1 the
    // piecewise cubic's derivative itself amplifies the equation's high-frequency roots, whose
    // decay rate ln|a|/τ goes to zero: a = 0.9 grows with either history.)
    struct Neutral {
        r: ReaderId,
        c: netrobots_dde::ChannelId,
    }
    const A: f64 = 0.7;
    const B: f64 = -1.0;
    impl System for Neutral {
        fn state_dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, _t: f64, x: &[f64], d: &Delayed<'_>, dx: &mut [f64]) {
            let mut rate = [0.0];
            d.read_rate_into(self.r, &mut rate);
            dx[0] = B * x[0] + A * rate[0];
        }
        fn outputs(&mut self, _t: f64, x: &[f64], _d: &Delayed<'_>, out: &mut Outputs<'_>) {
            out.set(self.c, x);
        }
    }
    for (dt, tau) in [(0.01, 1.0), (0.005, 0.5), (0.01, 0.3137)] {
        let mut layout = Layout::new();
        let c = layout
            .add_channel("x", 1, ChannelKind::State, History::InitialState)
            .unwrap();
        let r = layout.add_reader(c, Delay::constant(tau).unwrap()).unwrap();
        let params = Params {
            dt_secs: dt,
            record_every: 1000,
            ..Params::default()
        };
        let mut integ = Integrator::new(layout, params).unwrap();
        let mut sys = Neutral { r, c };
        assert_eq!(
            integ.run(&mut sys, &[1.0], 200.0).unwrap(),
            Status::Finished
        );
        let x = integ.state()[0];
        assert!(x.abs() < 1e-6, "dt {dt} τ {tau}: x(200) = {x:e}");
    }
}
