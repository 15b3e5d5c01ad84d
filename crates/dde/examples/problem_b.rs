//! "Problem B" of the benchmarks (issue 8): two damped pendulums coupled through delayed
//! position and velocity feedback,
//!
//! ```text
//! q̈1 = −9.81 sin q1 − 0.5 q̇1 + 2 (q2(t − T1) − q1) + (q̇2(t − T1) − q̇1) + sin(1.3 t)
//! q̈2 = −9.81 sin q2 − 0.5 q̇2 + 2 (q1(t − T2) − q2) + (q̇1(t − T2) − q̇2)
//! ```
//!
//! with the constant past `(q1, q̇1, q2, q̇2) = (0.5, 0, −0.3, 0)` on `[0, t_end]`, integrated
//! by the crate's RK4 (breaking points on, default depth). Used by `benches/problem_b.py`.
//!
//! ```text
//! cargo run --release -p netrobots-dde --example problem_b -- \
//!     --dt 0.01,0.001 --delays 0.3,0.5 [--t-end 20] [--every 0.05] [--repeat 7] \
//!     [--min-batch 0.005] [--warm-up 0.1] [--variant full|nobreaks|ode|cheap|ode-cheap]
//! ```
//!
//! `--variant nobreaks` turns breaking points off (`max_break_order: None`); `--variant ode`
//! couples the pendulums without delay through an empty layout (plain RK4 of the same
//! right-hand side), so the difference is the cost of the history; `cheap` and `ode-cheap`
//! replace `sin` by its argument (timing only: the cost of the three `sin` per evaluation).
//! Prints one JSON object:
//! `{"variant", "delays": [T1, T2], "t_end": .., "runs": [{"dt", "steps",
//! "breaks", "median_secs", "secs": [..], "t": [..], "x": [[q1, q̇1, q2, q̇2], ..]}, ..]}` with
//! samples every `--every` seconds (which must be a multiple of each `dt`). The timed part is
//! `Integrator::run` (reset — breaking-point schedule, history sizing — plus all steps); each
//! timing sample runs the problem as many times as needed to last `--min-batch` seconds and
//! reports the time per run; `median_secs` is the median over `--repeat` samples. Before the
//! first sample of each `dt` the problem runs untimed for `--warm-up` seconds (without it the
//! first sample of a fresh process was often the slowest of its call here).

use std::hint::black_box;
use std::time::Instant;

use netrobots_dde::{
    DdeError, Delay, Delayed, History, Integrator, Layout, Params, ReaderId, Status, System,
};

const X0: [f64; 4] = [0.5, 0.0, -0.3, 0.0];

/// Problem B; `ODE` couples the pendulums without delay (reads the other pendulum's current
/// state; no channels, no readers: the plain RK4 cost of the same right-hand side, for
/// `--variant ode`); `CHEAP` replaces `sin` by its argument (`--variant cheap`, a linear
/// system: for timing only). Constant parameters, so each variant compiles to its own code.
struct ProblemB<const ODE: bool, const CHEAP: bool> {
    /// Pendulum 1 reads pendulum 2 through `T1`.
    r1: ReaderId,
    /// Pendulum 2 reads pendulum 1 through `T2`.
    r2: ReaderId,
}

impl<const ODE: bool, const CHEAP: bool> ProblemB<ODE, CHEAP> {
    /// The system and its layout (empty for `ODE`).
    fn new(t1: f64, t2: f64) -> Result<(Self, Layout), DdeError> {
        let mut layout = Layout::new();
        // Channels (q_i, q̇_i) = state slices x[0..2], x[2..4] (the integrator fills them, so
        // the system has no `outputs`); their past is the initial state, held constant.
        let ch1 = layout.add_state_channel("p1", 0, 2, History::InitialState)?;
        let ch2 = layout.add_state_channel("p2", 2, 2, History::InitialState)?;
        let r1 = layout.add_reader(ch2, Delay::constant(t1)?)?;
        let r2 = layout.add_reader(ch1, Delay::constant(t2)?)?;
        let sys = Self { r1, r2 };
        Ok((sys, if ODE { Layout::new() } else { layout }))
    }

    #[inline]
    fn sin(a: f64) -> f64 {
        if CHEAP { a } else { a.sin() }
    }
}

impl<const ODE: bool, const CHEAP: bool> System for ProblemB<ODE, CHEAP> {
    fn state_dim(&self) -> usize {
        4
    }

    // Inlined into the step (see `System::rhs`): the call itself, its register saves and the
    // checks it cannot share with the caller were about a tenth of a step's instructions here.
    #[inline(always)]
    fn rhs(&mut self, t: f64, x: &[f64], d: &Delayed<'_>, dx: &mut [f64]) {
        let mut z1 = [0.0; 2];
        let mut z2 = [0.0; 2];
        if ODE {
            z1.copy_from_slice(&x[2..4]);
            z2.copy_from_slice(&x[0..2]);
        } else {
            d.read_into(self.r1, &mut z1);
            d.read_into(self.r2, &mut z2);
        }
        let (q1, v1, q2, v2) = (x[0], x[1], x[2], x[3]);
        let tau1 = 2.0 * (z1[0] - q1) + (z1[1] - v1) + Self::sin(1.3 * t);
        let tau2 = 2.0 * (z2[0] - q2) + (z2[1] - v2);
        dx[0] = v1;
        dx[1] = -9.81 * Self::sin(q1) - 0.5 * v1 + tau1;
        dx[2] = v2;
        dx[3] = -9.81 * Self::sin(q2) - 0.5 * v2 + tau2;
    }
}

struct Args {
    dts: Vec<f64>,
    delays: (f64, f64),
    t_end: f64,
    every: f64,
    repeat: usize,
    min_batch: f64,
    warm_up: f64,
    variant: String,
}

fn parse_list(s: &str) -> Vec<f64> {
    s.split(',')
        .map(|v| {
            v.trim()
                .parse::<f64>()
                .unwrap_or_else(|e| panic!("bad number {v:?}: {e}"))
        })
        .collect()
}

fn parse_args() -> Args {
    let mut a = Args {
        dts: vec![0.01],
        delays: (0.3, 0.5),
        t_end: 20.0,
        every: 0.05,
        repeat: 7,
        min_batch: 0.005,
        warm_up: 0.1,
        variant: "full".into(),
    };
    let argv: Vec<String> = std::env::args().skip(1).collect();
    let mut i = 0;
    while i < argv.len() {
        let val = argv
            .get(i + 1)
            .unwrap_or_else(|| panic!("{} needs a value", argv[i]));
        match argv[i].as_str() {
            "--dt" => a.dts = parse_list(val),
            "--delays" => {
                let d = parse_list(val);
                assert_eq!(d.len(), 2, "--delays takes T1,T2");
                a.delays = (d[0], d[1]);
            }
            "--t-end" => a.t_end = val.parse().expect("--t-end"),
            "--every" => a.every = val.parse().expect("--every"),
            "--repeat" => a.repeat = val.parse().expect("--repeat"),
            "--min-batch" => a.min_batch = val.parse().expect("--min-batch"),
            "--warm-up" => a.warm_up = val.parse().expect("--warm-up"),
            "--variant" => a.variant = val.clone(),
            other => panic!("unknown argument {other}"),
        }
        i += 2;
    }
    assert!(a.repeat >= 1, "--repeat must be >= 1");
    a
}

fn fmt_list(v: impl IntoIterator<Item = f64>) -> String {
    let items: Vec<String> = v.into_iter().map(|x| format!("{x:e}")).collect();
    format!("[{}]", items.join(","))
}

fn one_dt(args: &Args, dt: f64) -> Result<String, DdeError> {
    let ratio = args.every / dt;
    let record_every = ratio.round() as usize;
    assert!(
        record_every >= 1 && (ratio - record_every as f64).abs() < 1e-6,
        "--every {} is not a multiple of dt {dt}",
        args.every
    );
    let (t1, t2) = args.delays;
    match args.variant.as_str() {
        "full" | "nobreaks" => timed(
            args,
            dt,
            record_every,
            ProblemB::<false, false>::new(t1, t2)?,
        ),
        "ode" => timed(
            args,
            dt,
            record_every,
            ProblemB::<true, false>::new(t1, t2)?,
        ),
        "cheap" => timed(
            args,
            dt,
            record_every,
            ProblemB::<false, true>::new(t1, t2)?,
        ),
        "ode-cheap" => timed(args, dt, record_every, ProblemB::<true, true>::new(t1, t2)?),
        other => panic!("unknown --variant {other} (full, nobreaks, ode, cheap, ode-cheap)"),
    }
}

/// Runs one variant at one `dt`: the warm-up run (whose samples are printed), then the timing.
fn timed<S: System>(
    args: &Args,
    dt: f64,
    record_every: usize,
    (mut sys, layout): (S, Layout),
) -> Result<String, DdeError> {
    let params = Params {
        dt_secs: dt,
        record_every,
        record_channels: false,
        max_break_order: if args.variant == "nobreaks" {
            None
        } else {
            Params::default().max_break_order
        },
        ..Params::default()
    };
    let mut integ = Integrator::new(layout, params)?;
    // Warm-up run (also the one whose samples are printed).
    let st = integ.run(&mut sys, &X0, args.t_end)?;
    assert_eq!(st, Status::Finished, "dt = {dt}: {st:?}");
    let rec = integ.recording();
    let t = fmt_list(rec.times_secs().iter().copied());
    let x: Vec<String> = (0..rec.len())
        .map(|i| fmt_list(rec.state(i).iter().copied()))
        .collect();
    let steps = integ.steps_taken();
    let breaks = integ.breaking_points().len();

    // Untimed runs for `warm_up` seconds, then runs per timing sample, so that one sample
    // lasts about `min_batch` seconds.
    let start = Instant::now();
    let mut runs = 0usize;
    loop {
        black_box(integ.run(&mut sys, black_box(&X0), args.t_end)?);
        runs += 1;
        if start.elapsed().as_secs_f64() >= args.warm_up {
            break;
        }
    }
    let once = (start.elapsed().as_secs_f64() / runs as f64).max(1e-9);
    let inner = ((args.min_batch / once).ceil() as usize).max(1);
    let mut secs = Vec::with_capacity(args.repeat);
    for _ in 0..args.repeat {
        let start = Instant::now();
        for _ in 0..inner {
            black_box(integ.run(&mut sys, black_box(&X0), args.t_end)?);
            black_box(integ.state());
        }
        secs.push(start.elapsed().as_secs_f64() / inner as f64);
    }
    let mut sorted = secs.clone();
    sorted.sort_by(f64::total_cmp);
    let median = if sorted.len() % 2 == 1 {
        sorted[sorted.len() / 2]
    } else {
        0.5 * (sorted[sorted.len() / 2 - 1] + sorted[sorted.len() / 2])
    };
    Ok(format!(
        "{{\"dt\":{dt:e},\"steps\":{steps},\"breaks\":{breaks},\"inner\":{inner},\"median_secs\":{median:e},\"secs\":{},\"t\":{t},\"x\":[{}]}}",
        fmt_list(secs),
        x.join(",")
    ))
}

fn main() -> Result<(), DdeError> {
    let args = parse_args();
    let mut runs = Vec::new();
    for &dt in &args.dts {
        runs.push(one_dt(&args, dt)?);
    }
    println!(
        "{{\"variant\":\"{}\",\"delays\":[{:e},{:e}],\"t_end\":{:e},\"runs\":[{}]}}",
        args.variant,
        args.delays.0,
        args.delays.1,
        args.t_end,
        runs.join(",")
    );
    Ok(())
}
