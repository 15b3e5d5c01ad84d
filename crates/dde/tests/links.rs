//! Packet links on readers (`Layout::set_reader_link`, issue 19): the reader sees the value of
//! the packet in use, latched from the sender's history at its send time; the integrator lands
//! a step on every arrival and expiry, so a piecewise-constant reading is integrated exactly.
//! Truth: a sender `y = sin t` (exact state of `y' = cos t`), a receiver `z' = read(y)` (and a
//! second component for the hold rules), with packet times known independently: from the
//! constant delay (`a_k = k T_s + T`), or from a replayed trace (lost packets named in it).

use netrobots_dde::links::{Hold, LinkSpec, Loss, TraceSource};
use netrobots_dde::{
    ChannelId, ChannelKind, Delay, Delayed, History, Integrator, Layout, Outputs, Params, ReaderId,
    ReaderLink, Status, System,
};

/// `y' = cos t` (y = sin t), channel `[y, y]`; `z_i' = read(y)_i`. State `[y, z0, z1]`.
struct Receiver {
    ch: ChannelId,
    r: ReaderId,
}

impl System for Receiver {
    fn state_dim(&self) -> usize {
        3
    }
    fn rhs(&mut self, t: f64, _x: &[f64], d: &Delayed<'_>, dxdt: &mut [f64]) {
        let mut v = [0.0; 2];
        d.read_into(self.r, &mut v);
        dxdt[0] = t.cos();
        dxdt[1] = v[0];
        dxdt[2] = v[1];
    }
    fn outputs(&mut self, _t: f64, x: &[f64], _d: &Delayed<'_>, out: &mut Outputs<'_>) {
        out.set(self.ch, &[x[0], x[0]]);
    }
}

fn run(spec: LinkSpec, delay: f64, dt: f64, t_end: f64) -> (Integrator, Receiver) {
    let mut layout = Layout::new();
    let ch = layout
        .add_channel("y", 2, ChannelKind::State, History::Zero)
        .unwrap();
    let r = layout
        .add_reader(ch, Delay::constant(delay).unwrap())
        .unwrap();
    let path = "edges.\"0->1\".link";
    let config = spec.validate(path, dt).unwrap().expect("a packet link");
    let seed = config.seed_for(0, "0->1");
    layout
        .set_reader_link(
            r,
            ReaderLink {
                config,
                seed,
                path: path.into(),
                zero_on_expiry: vec![true, false],
            },
        )
        .unwrap();
    let mut sys = Receiver { ch, r };
    let integ = run_to_end(layout, &mut sys, dt, t_end);
    (integ, sys)
}

/// Runs `sys` on `layout` from the zero state at step `dt` to `t_end`, which it must reach.
fn run_to_end(layout: Layout, sys: &mut impl System, dt: f64, t_end: f64) -> Integrator {
    let params = Params {
        dt_secs: dt,
        ..Params::default()
    };
    let mut integ = Integrator::new(layout, params).unwrap();
    let x0 = vec![0.0; sys.state_dim()];
    assert_eq!(integ.run(sys, &x0, t_end).unwrap(), Status::Finished);
    integ
}

/// `∫_0^t` of the reading that packets `(send, arrival)` (sorted by arrival, none reordered)
/// give: `sin(s_k)` from `a_k` until the next arrival, and, with `expire = Some(T_s)`, zero
/// from `a_k + T_s` on until then.
fn exact(packets: &[(f64, f64)], t: f64, expire: Option<f64>) -> f64 {
    let mut z = 0.0;
    for (k, &(s, a)) in packets.iter().enumerate() {
        if a >= t {
            break;
        }
        let mut end = packets.get(k + 1).map_or(t, |p| p.1).min(t);
        if let Some(ts) = expire {
            end = end.min(a + ts);
        }
        z += s.sin() * (end - a).max(0.0);
    }
    z
}

#[test]
fn a_sampled_link_without_loss_is_a_zero_order_hold_of_the_delayed_samples() {
    let (ts, delay) = (0.01, 0.1);
    let spec = LinkSpec {
        sample_period_secs: ts,
        ..LinkSpec::default()
    };
    let (integ, _) = run(spec, delay, 1e-3, 2.0);
    let packets: Vec<(f64, f64)> = (0..200)
        .map(|k| (k as f64 * ts, k as f64 * ts + delay))
        .collect();
    let rec = integ.recording();
    let worst = (0..rec.len())
        .map(|i| (rec.state(i)[1] - exact(&packets, rec.times_secs()[i], None)).abs())
        .fold(0.0, f64::max);
    // The latched value is the sender's RK4 solution at s_k (error ~1e-13): nothing else.
    assert!(worst < 1e-11, "{worst:e}");
}

#[test]
fn the_recording_shows_what_was_sent_what_is_used_and_its_age() {
    // Packets k T_s arrive at k T_s + T; at a recorded t the one in use is the last with
    // k T_s + T <= t (arrival first): received = sin(k T_s) (component 0 zeroed from its
    // arrival + T_s on, never here: the next one arrives then), age = t − k T_s; sent = sin t.
    let (ts, delay) = (0.01, 0.1);
    let spec = LinkSpec {
        sample_period_secs: ts,
        hold: Some(Hold::Zero),
        ..LinkSpec::default()
    };
    let (integ, sys) = run(spec, delay, 1e-3, 1.0);
    let rec = integ.recording();
    assert_eq!(rec.link_columns().len(), 1);
    let mut seen = 0;
    for i in 0..rec.len() {
        let t = rec.times_secs()[i];
        let s = rec.link_sample(i, sys.r).unwrap();
        assert!((s.sent[0] - t.sin()).abs() < 1e-12 && s.sent[1] == s.sent[0]);
        let k = ((t - delay) / ts + 1e-6).floor();
        if k < 0.0 {
            assert!(s.received[0].is_nan() && s.age_secs.is_nan(), "t = {t}");
            continue;
        }
        let send = k * ts;
        assert!(
            (s.age_secs - (t - send)).abs() < 1e-9,
            "t = {t}: {}",
            s.age_secs
        );
        assert!((s.received[1] - send.sin()).abs() < 1e-12, "t = {t}");
        assert_eq!(s.received[0], s.received[1]);
        seen += 1;
    }
    assert!(seen > 800, "{seen}");
}

#[test]
fn as_the_sample_period_shrinks_the_link_tends_to_the_continuous_channel() {
    // Continuous: z(t) = ∫_T^t sin(σ − T) dσ = 1 − cos(t − T). ZOH of period T_s lags by
    // T_s/2 on average: the error is O(T_s).
    let (delay, t) = (0.1, 2.0);
    let mut errs = Vec::new();
    for ts in [0.04, 0.02, 0.01] {
        let spec = LinkSpec {
            sample_period_secs: ts,
            ..LinkSpec::default()
        };
        let (integ, _) = run(spec, delay, 1e-3, t);
        let z = integ.state()[1];
        errs.push((z - (1.0 - (t - delay).cos())).abs());
    }
    for w in errs.windows(2) {
        let ratio = w[0] / w[1];
        assert!((1.8..2.2).contains(&ratio), "first order in T_s: {errs:?}");
    }
}

fn trace_spec(rows: &str, hold: Hold, ts: f64) -> LinkSpec {
    LinkSpec {
        sample_period_secs: ts,
        hold: Some(hold),
        trace: Some(TraceSource::Inline {
            label: "test.csv".into(),
            text: rows.into(),
        }),
        ..LinkSpec::default()
    }
}

const TRACE: &str = "0,0.00,0.10\n1,0.02,0.13\n2,0.04,\n3,0.06,\n4,0.08,0.19\n5,0.10,0.21\n";

#[test]
fn a_replayed_trace_with_losses_is_integrated_exactly_under_both_holds() {
    let packets = [(0.0, 0.10), (0.02, 0.13), (0.08, 0.19), (0.10, 0.21)];
    // hold = "last": the packet sent at 0.02 stays in use through the two losses.
    let (integ, _) = run(trace_spec(TRACE, Hold::Last, 0.02), 0.1, 1e-3, 0.3);
    let got = integ.state();
    assert!(
        (got[1] - exact(&packets, 0.3, None)).abs() < 1e-12,
        "{got:?}"
    );
    assert!((got[2] - got[1]).abs() < 1e-15, "both components held");
    // hold = "zero": component 0 (a wave, a torque) reads zero T_s after each arrival;
    // component 1 (a position in the same packet) keeps the value.
    let (integ, sys) = run(trace_spec(TRACE, Hold::Zero, 0.02), 0.1, 1e-3, 0.3);
    let got = integ.state();
    // (The link holds for T_s (1 + 1e-9), so a regular stream's next packet comes first.)
    let want0 = exact(&packets, 0.3, Some(0.02 * (1.0 + 1e-9)));
    assert!((got[1] - want0).abs() < 1e-12, "{} vs {want0}", got[1]);
    assert!((got[2] - exact(&packets, 0.3, None)).abs() < 1e-12);
    let c = integ.link_counters(sys.r).unwrap();
    assert_eq!((c.sent, c.lost, c.delivered), (6, 2, 4));
}

#[test]
fn the_log_lists_each_change_of_the_value_in_use() {
    // The trace's four delivered packets under hold = "zero": each arrival a_k brings
    // [sin s_k, sin s_k]; component 0 reads zero from a_k + T_s on unless the next packet came
    // first (0.10 → 0.13, 0.13 → 0.15 expires, 0.19 → 0.21 arrives at 0.21 ≈ 0.19 + T_s: the
    // hold lasts T_s (1 + 1e-9), so the arrival comes first, then 0.21 → 0.23 expires).
    let (integ, sys) = run(trace_spec(TRACE, Hold::Zero, 0.02), 0.1, 1e-3, 0.3);
    let log = integ.link_log(sys.r).unwrap();
    let want: [(f64, f64, f64); 6] = [
        (0.10, 0.00, 0.00f64.sin()),
        (0.12, 0.00, 0.0),
        (0.13, 0.02, 0.02f64.sin()),
        (0.15, 0.02, 0.0),
        (0.19, 0.08, 0.08f64.sin()),
        (0.21, 0.10, 0.10f64.sin()),
    ];
    let got: Vec<_> = (0..log.len()).map(|k| log.change(k)).collect();
    assert_eq!(got.len(), want.len() + 1, "{got:?}");
    for ((t, s, v), (wt, ws, w0)) in got.iter().zip(&want) {
        assert!((t - wt).abs() < 1e-9 && (s - ws).abs() < 1e-12, "{got:?}");
        assert!((v[0] - w0).abs() < 1e-12, "{got:?}");
        assert!(
            (v[1] - ws.sin()).abs() < 1e-12,
            "the position is held: {got:?}"
        );
    }
    let (t, _, v) = got[6];
    assert!((t - 0.23).abs() < 1e-9 && v[0] == 0.0 && (v[1] - 0.1f64.sin()).abs() < 1e-12);
}

#[test]
fn the_energy_hold_without_loss_is_the_zero_order_hold() {
    // Each packet's tank runs dry exactly when the next one arrives (hold.rs).
    let (ts, delay) = (0.01, 0.1);
    let last = LinkSpec {
        sample_period_secs: ts,
        ..LinkSpec::default()
    };
    let energy = LinkSpec {
        hold: Some(Hold::EnergyBounded),
        ..last.clone()
    };
    let (a, _) = run(last, delay, 1e-3, 1.0);
    let (b, _) = run(energy, delay, 1e-3, 1.0);
    assert!((a.state()[1] - b.state()[1]).abs() < 1e-12);
}

#[test]
fn the_same_seed_gives_the_same_packets_and_another_seed_others() {
    let lossy = |seed: Option<u64>| LinkSpec {
        sample_period_secs: 0.01,
        loss: Loss::Bernoulli { p: 0.3 },
        seed,
        ..LinkSpec::default()
    };
    let (a, sys) = run(lossy(Some(7)), 0.1, 1e-3, 2.0);
    let (b, _) = run(lossy(Some(7)), 0.1, 1e-3, 2.0);
    let (c, _) = run(lossy(Some(8)), 0.1, 1e-3, 2.0);
    assert_eq!(a.state()[1].to_bits(), b.state()[1].to_bits());
    assert_ne!(a.state()[1].to_bits(), c.state()[1].to_bits());
    let k = a.link_counters(sys.r).unwrap();
    assert!(k.lost > 30 && k.lost < 90, "{k:?}");
}

/// `y' = cos t` sent; `z' = −z + u(t)` with `u` the packet in use: smooth between events.
struct Filtered {
    r: ReaderId,
}

impl System for Filtered {
    fn state_dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, t: f64, x: &[f64], d: &Delayed<'_>, dxdt: &mut [f64]) {
        dxdt[0] = t.cos();
        dxdt[1] = -x[1] + d.read(self.r);
    }
}

/// `z(t_end)` for `z' = −z + u`, `z(0) = 0`, with `u` the packets' `send(s_k)` from each arrival
/// `a_k` on (sorted, none reordered): `z = e^{−(t − a)} z(a) + u (1 − e^{−(t − a)})` per piece.
fn filtered_exact(packets: &[(f64, f64)], t_end: f64, send: impl Fn(f64) -> f64) -> f64 {
    let (mut z, mut prev, mut u) = (0.0_f64, 0.0_f64, 0.0_f64);
    for &(s, a) in packets {
        z = (-(a - prev)).exp() * z + u * (1.0 - (-(a - prev)).exp());
        prev = a;
        u = send(s);
    }
    (-(t_end - prev)).exp() * z + u * (1.0 - (-(t_end - prev)).exp())
}

/// The replayed trace `rows` as a one-component link (held, zeroed on expiry), validated at `dt`.
fn trace_link(rows: &str, dt: f64) -> ReaderLink {
    let config = trace_spec(rows, Hold::Last, 0.0)
        .validate("link", dt)
        .unwrap()
        .unwrap();
    ReaderLink {
        config,
        seed: 0,
        path: "link".into(),
        zero_on_expiry: vec![true],
    }
}

#[test]
fn between_packet_events_rk4_keeps_fourth_order() {
    // Arrivals off every grid (a trace with irregular latencies and a loss): with each event
    // landed, halving dt divides the error by 2^4.
    let rows =
        "0,0.00,0.1037\n1,0.04,0.1411\n2,0.08,\n3,0.12,0.2333\n4,0.16,0.2719\n5,0.20,0.3188\n";
    let packets = [
        (0.0, 0.1037),
        (0.04, 0.1411),
        (0.12, 0.2333),
        (0.16, 0.2719),
        (0.20, 0.3188),
    ];
    let t_end: f64 = 0.5;
    let exact = filtered_exact(&packets, t_end, f64::sin);
    let mut errs = Vec::new();
    for dt in [0.02, 0.01, 0.005] {
        let mut layout = Layout::new();
        let ch = layout.add_state_channel("y", 0, 1, History::Zero).unwrap();
        let r = layout
            .add_reader(ch, Delay::constant(0.1).unwrap())
            .unwrap();
        layout.set_reader_link(r, trace_link(rows, dt)).unwrap();
        let mut sys = Filtered { r };
        let mut integ = Integrator::new(
            layout,
            Params {
                dt_secs: dt,
                ..Params::default()
            },
        )
        .unwrap();
        assert_eq!(
            integ.run(&mut sys, &[0.0, 0.0], t_end).unwrap(),
            Status::Finished
        );
        errs.push((integ.state()[1] - exact).abs());
    }
    eprintln!("errors at dt = 0.02, 0.01, 0.005: {errs:?}");
    for w in errs.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!(order >= 3.7, "order {order:.2} between events: {errs:?}");
    }
}

/// `y = sin(W t)` (`y' = W cos(W t)`) sent as an output channel (not a state slice) over a
/// packet link and read
/// continuously through an off-grid delay `D` as well: `z' = −z + u(t)` with `u` the packet
/// in use, `w' = y(t − D)`. State `[y, z, w]`.
const W: f64 = 8.0;

struct FilteredEcho {
    y: ChannelId,
    z: ChannelId,
    r_link: ReaderId,
    r_echo: ReaderId,
    /// What [`System::outputs_free_of_delays`] answers (true: the channels are the state's).
    free: bool,
}

impl System for FilteredEcho {
    fn state_dim(&self) -> usize {
        3
    }
    fn rhs(&mut self, t: f64, x: &[f64], d: &Delayed<'_>, dxdt: &mut [f64]) {
        dxdt[0] = W * (W * t).cos();
        dxdt[1] = -x[1] + d.read(self.r_link);
        dxdt[2] = d.read(self.r_echo);
    }
    fn outputs(&mut self, _t: f64, x: &[f64], _d: &Delayed<'_>, out: &mut Outputs<'_>) {
        out.set(self.y, &[x[0]]);
        out.set(self.z, &[x[1]]);
    }
    fn outputs_free_of_delays(&self) -> bool {
        self.free
    }
}

/// [`FilteredEcho`] over the trace `rows` at step `dt`, the link's constant delay `link_delay`:
/// the final state and every recorded channel value.
fn filtered_echo(
    rows: &str,
    dt: f64,
    link_delay: f64,
    echo: f64,
    t_end: f64,
    free: bool,
) -> (Vec<f64>, Vec<f64>) {
    let mut layout = Layout::new();
    let y = layout
        .add_channel("y", 1, ChannelKind::State, History::Zero)
        .unwrap();
    let z = layout
        .add_channel("z", 1, ChannelKind::State, History::Zero)
        .unwrap();
    let r_link = layout
        .add_reader(y, Delay::constant(link_delay).unwrap())
        .unwrap();
    let r_echo = layout
        .add_reader(y, Delay::constant(echo).unwrap())
        .unwrap();
    layout
        .set_reader_link(r_link, trace_link(rows, dt))
        .unwrap();
    let mut sys = FilteredEcho {
        y,
        z,
        r_link,
        r_echo,
        free,
    };
    let integ = run_to_end(layout, &mut sys, dt, t_end);
    (
        integ.state().to_vec(),
        integ.recording().channels().to_vec(),
    )
}

#[test]
fn channels_sampled_inside_steps_that_end_on_arrivals_keep_fourth_order() {
    // The steps ending on an arrival use RK4's dense output for the channel samples inside
    // them (no f(t_b−)): a continuous reader of y through an off-grid delay reads those
    // samples, and w = ∫ y(σ − D) dσ = (1 − cos W(t − D)) / W still converges at fourth order, as
    // z does. (A reader of z itself would meet z's kinks at a_k + D, not landed: second
    // order, the limit the docs name.)
    let rows =
        "0,0.00,0.1037\n1,0.04,0.1411\n2,0.08,\n3,0.12,0.2333\n4,0.16,0.2719\n5,0.20,0.3188\n";
    let packets: [(f64, f64); 5] = [
        (0.0, 0.1037),
        (0.04, 0.1411),
        (0.12, 0.2333),
        (0.16, 0.2719),
        (0.20, 0.3188),
    ];
    let (t_end, echo): (f64, f64) = (0.5, 0.0737);
    let z_end = filtered_exact(&packets, t_end, |s| (W * s).sin());
    let w_end = (1.0 - (W * (t_end - echo)).cos()) / W;
    let mut errs = Vec::new();
    for dt in [0.005, 0.0025, 0.00125] {
        let (x, _) = filtered_echo(rows, dt, 0.1, echo, t_end, true);
        errs.push(((x[1] - z_end).abs(), (x[2] - w_end).abs()));
    }
    eprintln!("errors (z, w) at dt = 0.005, 0.0025, 0.00125: {errs:?}");
    for w in errs.windows(2) {
        let (oz, ow) = ((w[0].0 / w[1].0).log2(), (w[0].1 / w[1].1).log2());
        assert!(
            oz >= 3.7 && ow >= 3.7,
            "orders z {oz:.2}, w {ow:.2}: {errs:?}"
        );
    }
}

#[test]
fn channels_free_of_delays_are_taken_from_the_right_limits_at_arrivals_unchanged() {
    // A system whose channels are functions of the state declares it: at an arrival the
    // integrator stores the step's interval with the right-limit evaluation's channel values
    // instead of evaluating the channels once more for the left limits. The two are the same
    // function at the same (t_b, x_b), so the run is the same to the bit; with the link's delay
    // equal to the step (a read at t_a itself) the integrator keeps the left limits, and the
    // run is the same too.
    let rows = "0,0.00,0.1037\n1,0.04,0.1411\n2,0.08,\n3,0.12,0.2333\n4,0.16,0.2719\n";
    for (dt, link_delay, echo) in [(0.005, 0.1, 0.0737), (0.0025, 0.1, 0.0737)] {
        let late = filtered_echo(rows, dt, link_delay, echo, 0.4, true);
        let left = filtered_echo(rows, dt, link_delay, echo, 0.4, false);
        assert_eq!(late, left, "dt = {dt}");
    }
    // Packets every step over a delay of one step: each send time is the start of the step
    // that ends on its arrival.
    let dt = 0.01;
    let rows: String = (0..30)
        .map(|k| format!("{k},{:.2},{:.2}\n", k as f64 * dt, (k + 1) as f64 * dt))
        .collect();
    let late = filtered_echo(&rows, dt, dt, 0.05, 0.3, true);
    let left = filtered_echo(&rows, dt, dt, 0.05, 0.3, false);
    assert_eq!(late, left);
    assert!(
        late.0[1].abs() > 0.1,
        "the link delivered: z = {}",
        late.0[1]
    );
}
