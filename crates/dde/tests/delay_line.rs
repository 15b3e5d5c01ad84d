//! Wave variables on a lossless delay line terminated by a resistor: an algebraic loop whose
//! waves switch on with a jump and keep bouncing (issue 3, energy-balance test).

use netrobots_dde::test_problems::DelayLine;
use netrobots_dde::{Integrator, Params, Status};

struct Run {
    /// Largest |E - E_exact| over recorded nodes, for [E_in, E_out, S].
    energy_err: f64,
    /// Largest |u_m - exact| over recorded nodes away from the jumps.
    wave_err: f64,
    /// |E_in - E_out - E_line| at the end.
    balance: f64,
    /// E_in at the end (for scale).
    e_in: f64,
}

fn run(dt: f64, max_break_order: Option<u32>) -> Run {
    let tau = 0.3137;
    let mut line = DelayLine::new(2.0, 0.5, tau).unwrap();
    let exact = line.clone();
    // End one delay after a grid node so S(t_end - T) is a recorded sample.
    let t_end = 4.0 + tau;
    let params = Params {
        dt_secs: dt,
        max_break_order,
        ..Params::default()
    };
    let layout = line.layout();
    let um_off = layout.channel_offset(line.u_m()).unwrap();
    let mut integ = Integrator::new(layout, params).unwrap();
    assert_eq!(
        integ.run(&mut line, &[0.0; 3], t_end).unwrap(),
        Status::Finished
    );
    let rec = integ.recording();
    let mut energy_err: f64 = 0.0;
    let mut wave_err: f64 = 0.0;
    let mut s_back = None;
    for i in 0..rec.len() {
        let t = rec.times_secs()[i];
        let e = exact.exact_energies(t);
        for (x, ex) in rec.state(i).iter().zip(e) {
            energy_err = energy_err.max((x - ex).abs());
        }
        // u_m jumps at multiples of 2T; recorded values there are right limits.
        let phase = (t / (2.0 * tau)).fract();
        if phase > 1e-6 && phase < 1.0 - 1e-6 {
            wave_err = wave_err.max((rec.channel_values(i)[um_off] - exact.exact_u_m(t)).abs());
        }
        if (t - 4.0).abs() < 1e-9 {
            s_back = Some(rec.state(i)[2]);
        }
    }
    let last = rec.state(rec.len() - 1);
    let e_line = last[2] - s_back.expect("t_end - T recorded");
    Run {
        energy_err,
        wave_err,
        balance: (last[0] - last[1] - e_line).abs(),
        e_in: last[0],
    }
}

#[test]
fn reference_energies_balance() {
    // The closed forms themselves: E_in = E_line + E_out with E_line = S(t) - S(t - T).
    let line = DelayLine::new(2.0, 0.5, 0.3137).unwrap();
    let t = 3.1;
    let (a, b) = (line.exact_energies(t), line.exact_energies(t - 0.3137));
    assert!((a[0] - a[1] - (a[2] - b[2])).abs() < 1e-12, "{a:?} {b:?}");
    // Wave recursion: u_m(t) = sqrt(2b) V(t) - Γ u_m(t - 2T).
    let u = line.exact_u_m(2.0);
    let want = (2.0f64 * 2.0).sqrt() * DelayLine::velocity(2.0)
        - line.gamma() * line.exact_u_m(2.0 - 2.0 * 0.3137);
    assert!((u - want).abs() < 1e-12);
}

#[test]
fn energy_in_equals_stored_plus_out() {
    let coarse = run(0.01, Some(3));
    let fine = run(0.005, Some(3));
    eprintln!(
        "delay line: dt=0.01 energy err {:e}, wave err {:e}, balance {:e}; dt=0.005 energy err {:e}, wave err {:e}, balance {:e}; E_in = {}",
        coarse.energy_err,
        coarse.wave_err,
        coarse.balance,
        fine.energy_err,
        fine.wave_err,
        fine.balance,
        fine.e_in
    );
    assert!(coarse.e_in > 1.0);
    for r in [&coarse, &fine] {
        assert!(r.energy_err < 1e-8 && r.wave_err < 1e-8 && r.balance < 1e-8);
    }
    // Fourth order, or already at round-off.
    assert!(fine.energy_err < coarse.energy_err / 8.0 || fine.energy_err < 1e-12);
}

#[test]
fn without_breaking_points_the_jumps_cost_accuracy() {
    let r = run(0.01, None);
    let good = run(0.01, Some(3));
    eprintln!(
        "delay line without breaking points: energy err {:e}, balance {:e}",
        r.energy_err, r.balance
    );
    assert!(r.energy_err > 1e3 * good.energy_err.max(1e-14));
}

/// The same line with time-varying delays each way, `T1(t)` forward and `T2(t)` back: the
/// master wave obeys `u_m(t) = √(2b) V(t) − Γ u_m(φ(t))` with `φ(t) = s − T1(s)`,
/// `s = t − T2(t)` (zero for negative arguments), which gives the exact answer by recursion.
mod varying {
    use netrobots_dde::test_problems::DelayLine;
    use netrobots_dde::{
        ChannelId, ChannelKind, Delay, DelayModel, Delayed, History, Integrator, Layout, Outputs,
        Params, ReaderId, Status, System,
    };

    const B: f64 = 2.0;
    const R: f64 = 0.5;
    const GAMMA: f64 = (B - R) / (B + R);

    fn t1() -> Delay {
        Delay::sinusoid(0.31, 0.08, 2.0, 0.3).unwrap()
    }
    fn t2() -> Delay {
        Delay::sinusoid(0.27, 0.05, 3.0, 1.1).unwrap()
    }

    fn exact_um(t: f64) -> f64 {
        if t < 0.0 {
            return 0.0;
        }
        let s = t - t2().delay_secs(t);
        let vm = if s < 0.0 {
            0.0
        } else {
            GAMMA * exact_um(s - t1().delay_secs(s))
        };
        (2.0 * B).sqrt() * DelayLine::velocity(t) - vm
    }

    struct Line {
        um: ChannelId,
        vs: ChannelId,
        read_vs: ReaderId,
        read_um: ReaderId,
    }

    impl System for Line {
        fn state_dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, _t: f64, _x: &[f64], d: &Delayed<'_>, dx: &mut [f64]) {
            // energy delivered to the resistor
            let us = d.read(self.read_um);
            dx[0] = 0.5 * us * us * (1.0 - GAMMA * GAMMA);
        }
        fn outputs(&mut self, t: f64, _x: &[f64], d: &Delayed<'_>, out: &mut Outputs<'_>) {
            out.set_scalar(
                self.um,
                (2.0 * B).sqrt() * DelayLine::velocity(t) - d.read(self.read_vs),
            );
            out.set_scalar(self.vs, GAMMA * d.read(self.read_um));
        }
    }

    fn max_wave_error(dt: f64) -> (f64, usize) {
        let mut layout = Layout::new();
        let um = layout
            .add_channel("u_m", 1, ChannelKind::Algebraic, History::Zero)
            .unwrap();
        let vs = layout
            .add_channel("v_s", 1, ChannelKind::Algebraic, History::Zero)
            .unwrap();
        let read_vs = layout.add_reader(vs, t2()).unwrap();
        let read_um = layout.add_reader(um, t1()).unwrap();
        layout.set_reader_feeds(read_vs, &[um]).unwrap();
        layout.set_reader_feeds(read_um, &[vs]).unwrap();
        let mut sys = Line {
            um,
            vs,
            read_vs,
            read_um,
        };
        let mut integ = Integrator::new(
            layout,
            Params {
                dt_secs: dt,
                ..Params::default()
            },
        )
        .unwrap();
        assert_eq!(integ.run(&mut sys, &[0.0], 6.0).unwrap(), Status::Finished);
        let rec = integ.recording();
        let err = (0..rec.len())
            .map(|i| (rec.channel_values(i)[0] - exact_um(rec.times_secs()[i])).abs())
            .fold(0.0, f64::max);
        (err, integ.breaking_points().len())
    }

    #[test]
    fn time_varying_wave_loop_keeps_fourth_order() {
        let runs: Vec<(f64, usize)> = [0.02, 0.01, 0.005]
            .iter()
            .map(|&dt| max_wave_error(dt))
            .collect();
        let orders: Vec<f64> = runs.windows(2).map(|w| (w[0].0 / w[1].0).log2()).collect();
        eprintln!("time-varying wave loop: (error, breaking points) {runs:?}, orders {orders:?}");
        assert!(
            runs[0].1 < 200,
            "schedule should grow linearly along the loop"
        );
        assert!(orders.iter().all(|&q| q >= 3.5), "{orders:?}");
    }
}
