//! Test problems with their reference solutions, shared by the tests and the benchmarks.
//!
//! Each problem builds its own [`Layout`], implements [`System`], and (where one exists) knows
//! its exact solution, computed independently of the integrator: by the method of steps
//! (Bellen & Zennaro, *Numerical Methods for DDEs*, §2.1), by construction (manufactured
//! solutions), or by closed forms evaluated with Gauss–Legendre quadrature on the pieces
//! between breaking points.
//!
//! | problem | what it exercises |
//! |---|---|
//! | [`ScalarLag`] | `x' = -x(t - τ)`, `x = 1` for `t <= 0`; exact by the method of steps |
//! | [`ScalarDecay`] | `x' = -x`, the same RHS without delay (bench baseline) |
//! | [`Manufactured`] | time-varying delay with rate 0.9, forcing chosen so `x = x_e(t)` |
//! | [`SwitchOnLoop`] | two state channels in a loop, zero history, sinusoidal delays |
//! | [`DelayLine`] | wave variables on a lossless line with a resistor: algebraic loop with jumps |
//! | [`OscillatorChain`] | `n` coupled damped oscillators, neighbours seen with or without delay |
//! | [`SampledScalar`] | `x' = a x + b u_k`, `u_k = −K x(t_k)` held between ticks: exact discretisation |
//! | [`HeldDelayLine`] | a held channel read through a delay: `x' = u(t − T(t))`, piecewise linear |

use std::ops::ControlFlow;

use crate::{
    ChannelId, ChannelKind, ClockId, DdeError, Delay, DelayModel, Delayed, History, Layout,
    Outputs, ReaderId, System,
};

/// Gauss–Legendre nodes and weights on `[-1, 1]` (Newton on `P_n`; Abramowitz & Stegun 25.4.29).
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n {
        let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, z);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * z * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            dp = n as f64 * (z * p1 - p0) / (z * z - 1.0);
            let dz = p1 / dp;
            z -= dz;
            if dz.abs() < 1e-16 {
                break;
            }
        }
        x[i] = z;
        w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
    }
    (x, w)
}

/// `∫_a^b f` by 20-point Gauss–Legendre on `panels` equal panels (for smooth `f`).
pub fn integrate(f: impl Fn(f64) -> f64, a: f64, b: f64, panels: usize) -> f64 {
    let (x, w) = gauss_legendre(20);
    let h = (b - a) / panels as f64;
    let mut s = 0.0;
    for p in 0..panels {
        let (lo, hi) = (a + p as f64 * h, a + (p + 1) as f64 * h);
        let (c, r) = (0.5 * (lo + hi), 0.5 * (hi - lo));
        for (xi, wi) in x.iter().zip(&w) {
            s += wi * r * f(c + r * xi);
        }
    }
    s
}

/// Root of the increasing function `g` on `[a, b]` by bisection.
fn bisect(g: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            break;
        }
        if g(m) < 0.0 { a = m } else { b = m }
    }
    0.5 * (a + b)
}

// ---------------------------------------------------------------------------------------------

/// `x'(t) = -x(t - τ)` with `x(t) = 1` for `t <= 0` (channel history: initial state).
#[derive(Debug, Clone)]
pub struct ScalarLag {
    /// The delay τ, seconds.
    pub tau_secs: f64,
    layout: Layout,
    ch: ChannelId,
    reader: ReaderId,
    /// Method-of-steps polynomials: piece `k` covers `[kτ, (k+1)τ]`, in `u = t - kτ`.
    pieces: Vec<Vec<f64>>,
}

impl ScalarLag {
    /// Builds the problem with exact solution available on `[0, t_max_secs]`.
    pub fn new(tau_secs: f64, t_max_secs: f64) -> Result<Self, DdeError> {
        let mut layout = Layout::new();
        let ch = layout.add_channel("x", 1, ChannelKind::State, History::InitialState)?;
        let reader = layout.add_reader(ch, Delay::constant(tau_secs)?)?;
        // Method of steps: p_k(u) = p_{k-1}(τ) - ∫_0^u p_{k-1}, with p_{-1} = 1.
        let mut pieces = Vec::new();
        let mut prev = vec![1.0];
        let n = (t_max_secs / tau_secs).ceil() as usize + 1;
        for _ in 0..n {
            let at_tau: f64 = prev.iter().rev().fold(0.0, |acc, c| acc * tau_secs + c);
            let mut p = vec![at_tau];
            for (j, c) in prev.iter().enumerate() {
                p.push(-c / (j + 1) as f64);
            }
            pieces.push(p.clone());
            prev = p;
        }
        Ok(Self {
            tau_secs,
            layout,
            ch,
            reader,
            pieces,
        })
    }

    /// The layout to hand to [`crate::Integrator::new`].
    pub fn layout(&self) -> Layout {
        self.layout.clone()
    }

    /// Initial state `[1]`.
    pub fn initial_state(&self) -> Vec<f64> {
        vec![1.0]
    }

    /// Exact `x(t)` for `0 <= t <= t_max`.
    pub fn exact(&self, t: f64) -> f64 {
        let k = ((t / self.tau_secs).floor() as usize).min(self.pieces.len() - 1);
        let u = t - k as f64 * self.tau_secs;
        self.pieces[k].iter().rev().fold(0.0, |acc, c| acc * u + c)
    }
}

impl System for ScalarLag {
    fn state_dim(&self) -> usize {
        1
    }
    #[inline]
    fn rhs(&mut self, _t: f64, _x: &[f64], d: &Delayed<'_>, dxdt: &mut [f64]) {
        dxdt[0] = -d.read(self.reader);
    }
    #[inline]
    fn outputs(&mut self, _t: f64, x: &[f64], _d: &Delayed<'_>, out: &mut Outputs<'_>) {
        out.set_scalar(self.ch, x[0]);
    }
}

/// `x' = -x`, the [`ScalarLag`] right-hand side without the delay; exact `e^{-t}`.
#[derive(Debug, Clone, Default)]
pub struct ScalarDecay;

impl System for ScalarDecay {
    fn state_dim(&self) -> usize {
        1
    }
    #[inline]
    fn rhs(&mut self, _t: f64, x: &[f64], _d: &Delayed<'_>, dxdt: &mut [f64]) {
        dxdt[0] = -x[0];
    }
}

// ---------------------------------------------------------------------------------------------

/// Manufactured solution with a time-varying delay:
/// `x'(t) = -x(t - T(t)) - x(t)/2 + g(t)`, `T(t) = 1 + 0.45 sin(2t)` (rate bound 0.9), with
/// `g` chosen so that `x(t) = x_e(t) = cos t + 0.5 sin 2t` exactly; history: initial state
/// (`x = x_e(0)` for `t < 0`), which `g` accounts for.
#[derive(Debug, Clone)]
pub struct Manufactured {
    layout: Layout,
    ch: ChannelId,
    reader: ReaderId,
}

impl Manufactured {
    /// Builds the problem.
    pub fn new() -> Result<Self, DdeError> {
        let mut layout = Layout::new();
        let ch = layout.add_channel("x", 1, ChannelKind::State, History::InitialState)?;
        let reader = layout.add_reader(ch, Self::delay()?)?;
        Ok(Self { layout, ch, reader })
    }
    /// The delay model `1 + 0.45 sin(2t)`.
    pub fn delay() -> Result<Delay, DdeError> {
        Delay::sinusoid(1.0, 0.45, 2.0, 0.0)
    }
    /// The layout.
    pub fn layout(&self) -> Layout {
        self.layout.clone()
    }
    /// Initial state `[x_e(0)]`.
    pub fn initial_state(&self) -> Vec<f64> {
        vec![Self::exact(0.0)]
    }
    /// `x_e(t)`.
    pub fn exact(t: f64) -> f64 {
        t.cos() + 0.5 * (2.0 * t).sin()
    }
    fn exact_rate(t: f64) -> f64 {
        -t.sin() + (2.0 * t).cos()
    }
    fn hist(s: f64) -> f64 {
        Self::exact(s.max(0.0))
    }
}

impl System for Manufactured {
    fn state_dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, t: f64, x: &[f64], d: &Delayed<'_>, dxdt: &mut [f64]) {
        let tt = 1.0 + 0.45 * (2.0 * t).sin();
        let g = Self::exact_rate(t) + Self::hist(t - tt) + 0.5 * Self::exact(t);
        dxdt[0] = -d.read(self.reader) - 0.5 * x[0] + g;
    }
    fn outputs(&mut self, _t: f64, x: &[f64], _d: &Delayed<'_>, out: &mut Outputs<'_>) {
        out.set_scalar(self.ch, x[0]);
    }
}

// ---------------------------------------------------------------------------------------------

/// Two state channels in a loop with zero history and sinusoidal delays:
/// `x1' = -x1 + x2(t - T2(t))`, `x2' = -x2 + x1(t - T1(t))`, `x(0) = (1, 1/2)`,
/// `T1 = 0.7 + 0.2 sin 3t`, `T2 = 0.9 + 0.15 sin(2t + 1)`.
///
/// Each received signal switches on with a jump when the first transmission arrives
/// (`t = ξ_i`, the root of `t - T_i(t) = 0`), so `x'` jumps there. Up to the second arrivals
/// ([`SwitchOnLoop::exact_until_secs`]) the solution is
/// `x1 = e^{-t} (1 + ½ ∫_{ξ2}^t e^{T2})` and `x2 = e^{-t} (½ + ∫_{ξ1}^t e^{T1})`.
#[derive(Debug, Clone)]
pub struct SwitchOnLoop {
    layout: Layout,
    ch: [ChannelId; 2],
    /// `r[0]` reads x1 (used by x2), `r[1]` reads x2 (used by x1).
    r: [ReaderId; 2],
    xi: [f64; 2],
    valid_until: f64,
}

impl SwitchOnLoop {
    fn t1(t: f64) -> f64 {
        0.7 + 0.2 * (3.0 * t).sin()
    }
    fn t2(t: f64) -> f64 {
        0.9 + 0.15 * (2.0 * t + 1.0).sin()
    }
    /// Builds the problem.
    pub fn new() -> Result<Self, DdeError> {
        let mut layout = Layout::new();
        let c1 = layout.add_channel("x1", 1, ChannelKind::State, History::Zero)?;
        let c2 = layout.add_channel("x2", 1, ChannelKind::State, History::Zero)?;
        let r1 = layout.add_reader(c1, Delay::sinusoid(0.7, 0.2, 3.0, 0.0)?)?;
        let r2 = layout.add_reader(c2, Delay::sinusoid(0.9, 0.15, 2.0, 1.0)?)?;
        let arrive = |tf: fn(f64) -> f64, xi: f64| bisect(|t| t - tf(t) - xi, xi, xi + 2.0);
        let xi1 = arrive(Self::t1, 0.0);
        let xi2 = arrive(Self::t2, 0.0);
        let valid_until = arrive(Self::t2, xi1).min(arrive(Self::t1, xi2));
        Ok(Self {
            layout,
            ch: [c1, c2],
            r: [r1, r2],
            xi: [xi1, xi2],
            valid_until,
        })
    }
    /// The layout.
    pub fn layout(&self) -> Layout {
        self.layout.clone()
    }
    /// Initial state.
    pub fn initial_state(&self) -> Vec<f64> {
        vec![1.0, 0.5]
    }
    /// First arrival times `[ξ1, ξ2]` (where x2' and x1' jump).
    pub fn switch_on_secs(&self) -> [f64; 2] {
        self.xi
    }
    /// The closed form holds on `[0, exact_until_secs]`.
    pub fn exact_until_secs(&self) -> f64 {
        self.valid_until
    }
    /// Exact `(x1, x2)` at `t <= exact_until_secs()`.
    pub fn exact(&self, t: f64) -> [f64; 2] {
        let [xi1, xi2] = self.xi;
        let i2 = if t > xi2 {
            integrate(|s| Self::t2(s).exp(), xi2, t, 4)
        } else {
            0.0
        };
        let i1 = if t > xi1 {
            integrate(|s| Self::t1(s).exp(), xi1, t, 4)
        } else {
            0.0
        };
        let e = (-t).exp();
        [e * (1.0 + 0.5 * i2), e * (0.5 + i1)]
    }
}

impl System for SwitchOnLoop {
    fn state_dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, x: &[f64], d: &Delayed<'_>, dxdt: &mut [f64]) {
        dxdt[0] = -x[0] + d.read(self.r[1]);
        dxdt[1] = -x[1] + d.read(self.r[0]);
    }
    fn outputs(&mut self, _t: f64, x: &[f64], _d: &Delayed<'_>, out: &mut Outputs<'_>) {
        out.set_scalar(self.ch[0], x[0]);
        out.set_scalar(self.ch[1], x[1]);
    }
}

// ---------------------------------------------------------------------------------------------

/// A lossless delay line in wave variables (Niemeyer & Slotine), driven by a velocity source
/// `V(t) = 1 + ½ sin 2t` at the master end and terminated by a resistor `R` (force `R ẋ_s`) at
/// the slave end; zero history, so the waves switch on with a jump and keep bouncing.
///
/// Master: `u_m = √(2b) V − v_m`, `v_m(t) = v_s(t − T)`, force `F_m = b V − √(2b) v_m`.
/// Slave: `u_s(t) = u_m(t − T)`, `v_s = Γ u_s`, `Γ = (b − R)/(b + R)`.
/// Both waves are algebraic channels reading each other: a loop with total delay `2T`.
///
/// State `[E_in, E_out, S]`: `E_in' = ½(u_m² − v_m²) = F_m V` (power into the line),
/// `E_out' = ½(u_s² − v_s²) = R ẋ_s²` (power into the resistor), `S' = ½(u_m² + v_s²)`.
/// The energy stored in the line is `E_line(t) = S(t) − S(t − T)`, and exactly
/// `E_in = E_line + E_out`.
#[derive(Debug, Clone)]
pub struct DelayLine {
    /// Wave impedance `b`, N·s/m.
    pub b: f64,
    /// Terminating resistance `R`, N·s/m.
    pub r: f64,
    /// One-way delay `T`, seconds.
    pub delay_secs: f64,
    layout: Layout,
    um: ChannelId,
    vs: ChannelId,
    read_vs: ReaderId,
    read_um: ReaderId,
}

impl DelayLine {
    /// Builds the line.
    pub fn new(b: f64, r: f64, delay_secs: f64) -> Result<Self, DdeError> {
        let mut layout = Layout::new();
        let um = layout.add_channel("u_m", 1, ChannelKind::Algebraic, History::Zero)?;
        let vs = layout.add_channel("v_s", 1, ChannelKind::Algebraic, History::Zero)?;
        let read_vs = layout.add_reader(vs, Delay::constant(delay_secs)?)?;
        let read_um = layout.add_reader(um, Delay::constant(delay_secs)?)?;
        // The master's wave depends on the returning wave, the slave's on the forward one.
        layout.set_reader_feeds(read_vs, &[um])?;
        layout.set_reader_feeds(read_um, &[vs])?;
        Ok(Self {
            b,
            r,
            delay_secs,
            layout,
            um,
            vs,
            read_vs,
            read_um,
        })
    }
    /// The layout.
    pub fn layout(&self) -> Layout {
        self.layout.clone()
    }
    /// The master wave channel `u_m`.
    pub fn u_m(&self) -> ChannelId {
        self.um
    }
    /// Initial state (all energies zero).
    pub fn initial_state(&self) -> Vec<f64> {
        vec![0.0; 3]
    }
    /// The source velocity `V(t)`, m/s.
    pub fn velocity(t: f64) -> f64 {
        1.0 + 0.5 * (2.0 * t).sin()
    }
    /// Reflection coefficient `Γ`.
    pub fn gamma(&self) -> f64 {
        (self.b - self.r) / (self.b + self.r)
    }
    /// Exact `u_m(t)` for `t >= 0`: `√(2b) Σ_k (−Γ)^k V(t − 2kT)` over `t − 2kT >= 0`.
    pub fn exact_u_m(&self, t: f64) -> f64 {
        let mut s = 0.0;
        let mut c = 1.0;
        let mut k = 0.0;
        while t - 2.0 * k * self.delay_secs >= 0.0 {
            s += c * Self::velocity(t - 2.0 * k * self.delay_secs);
            c *= -self.gamma();
            k += 1.0;
        }
        (2.0 * self.b).sqrt() * s
    }
    fn exact_um0(&self, t: f64) -> f64 {
        if t < 0.0 { 0.0 } else { self.exact_u_m(t) }
    }
    /// Exact `[E_in, E_out, S]` at `t`, by Gauss–Legendre on the pieces between multiples of `T`.
    pub fn exact_energies(&self, t: f64) -> [f64; 3] {
        let tau = self.delay_secs;
        let g = self.gamma();
        let p_in = |s: f64| {
            let vm = g * self.exact_um0(s - 2.0 * tau);
            let um = self.exact_u_m(s);
            0.5 * (um * um - vm * vm)
        };
        let p_out = |s: f64| {
            let us = self.exact_um0(s - tau);
            0.5 * us * us * (1.0 - g * g)
        };
        let p_s = |s: f64| {
            let um = self.exact_u_m(s);
            let vs = g * self.exact_um0(s - tau);
            0.5 * (um * um + vs * vs)
        };
        let mut e = [0.0; 3];
        let mut a = 0.0;
        while a < t {
            let b = ((a / tau + 1e-9).floor() + 1.0) * tau;
            let b = b.min(t);
            e[0] += integrate(p_in, a, b, 2);
            e[1] += integrate(p_out, a, b, 2);
            e[2] += integrate(p_s, a, b, 2);
            a = b;
        }
        e
    }
}

impl System for DelayLine {
    fn state_dim(&self) -> usize {
        3
    }
    fn rhs(&mut self, t: f64, _x: &[f64], d: &Delayed<'_>, dxdt: &mut [f64]) {
        let vm = d.read(self.read_vs);
        let um = (2.0 * self.b).sqrt() * Self::velocity(t) - vm;
        let us = d.read(self.read_um);
        let vs = self.gamma() * us;
        dxdt[0] = 0.5 * (um * um - vm * vm);
        dxdt[1] = 0.5 * (us * us - vs * vs);
        dxdt[2] = 0.5 * (um * um + vs * vs);
    }
    fn outputs(&mut self, t: f64, _x: &[f64], d: &Delayed<'_>, out: &mut Outputs<'_>) {
        let vm = d.read(self.read_vs);
        out.set_scalar(self.um, (2.0 * self.b).sqrt() * Self::velocity(t) - vm);
        out.set_scalar(self.vs, self.gamma() * d.read(self.read_um));
    }
}

// ---------------------------------------------------------------------------------------------

/// A chain of `n` damped oscillators coupled to their neighbours' positions:
/// `x_i'' = −ω² x_i − c x_i' + κ (x_{i−1}(t − T) + x_{i+1}(t − T) − 2 x_i)` (missing neighbours
/// count as zero), `ω = 1`, `c = 0.1`, `κ = 0.3`; state `[x_1..x_n, v_1..v_n]`, `x_1(0) = 1`.
///
/// With `delay_secs = None` the neighbours are read at `t` directly (a plain ODE, no
/// channels); with `Some(T)` each oscillator publishes its position on a channel and each
/// directed edge has its own reader with delay `T`.
#[derive(Debug, Clone)]
pub struct OscillatorChain {
    n: usize,
    layout: Layout,
    ch: Vec<ChannelId>,
    /// `(left, right)` neighbour readers of oscillator `i`.
    readers: Vec<(Option<ReaderId>, Option<ReaderId>)>,
    delayed: bool,
}

impl OscillatorChain {
    const OMEGA2: f64 = 1.0;
    const DAMP: f64 = 0.1;
    const KAPPA: f64 = 0.3;

    /// Builds a chain of `n >= 1` oscillators.
    pub fn new(n: usize, delay_secs: Option<f64>) -> Result<Self, DdeError> {
        if n == 0 {
            return Err(DdeError::InvalidParameter {
                name: "n",
                value: 0.0,
                why: "need at least one oscillator",
            });
        }
        let mut layout = Layout::new();
        let mut ch = Vec::new();
        let mut readers = vec![(None, None); n];
        if let Some(t) = delay_secs {
            for i in 0..n {
                ch.push(layout.add_channel(
                    &format!("x{i}"),
                    1,
                    ChannelKind::State,
                    History::InitialState,
                )?);
            }
            for (i, r) in readers.iter_mut().enumerate() {
                if i > 0 {
                    r.0 = Some(layout.add_reader(ch[i - 1], Delay::constant(t)?)?);
                }
                if i + 1 < n {
                    r.1 = Some(layout.add_reader(ch[i + 1], Delay::constant(t)?)?);
                }
            }
        }
        Ok(Self {
            n,
            layout,
            ch,
            readers,
            delayed: delay_secs.is_some(),
        })
    }
    /// The layout (empty without delay).
    pub fn layout(&self) -> Layout {
        self.layout.clone()
    }
    /// Initial state: first oscillator displaced by 1, everything else at rest.
    pub fn initial_state(&self) -> Vec<f64> {
        let mut x = vec![0.0; 2 * self.n];
        x[0] = 1.0;
        x
    }
}

impl System for OscillatorChain {
    fn state_dim(&self) -> usize {
        2 * self.n
    }
    #[inline]
    fn rhs(&mut self, _t: f64, x: &[f64], d: &Delayed<'_>, dxdt: &mut [f64]) {
        let n = self.n;
        let (pos, vel) = x.split_at(n);
        let (dpos, dvel) = dxdt.split_at_mut(n);
        for i in 0..n {
            let (l, r) = if self.delayed {
                let (rl, rr) = self.readers[i];
                (rl.map_or(0.0, |r| d.read(r)), rr.map_or(0.0, |r| d.read(r)))
            } else {
                (
                    if i > 0 { pos[i - 1] } else { 0.0 },
                    if i + 1 < n { pos[i + 1] } else { 0.0 },
                )
            };
            dpos[i] = vel[i];
            dvel[i] =
                -Self::OMEGA2 * pos[i] - Self::DAMP * vel[i] + Self::KAPPA * (l + r - 2.0 * pos[i]);
        }
    }
    #[inline]
    fn outputs(&mut self, _t: f64, x: &[f64], _d: &Delayed<'_>, out: &mut Outputs<'_>) {
        for (i, c) in self.ch.iter().enumerate() {
            out.set_scalar(*c, x[i]);
        }
    }
}

// ---------------------------------------------------------------------------------------------

/// A sampled-data loop: `x' = a x + b u`, with `u = u_k = −K x(t_k)` computed at the ticks
/// `t_k = offset + k T_s` of a clock and held until the next one (zero before the first).
///
/// Exact: between ticks the ODE is linear with a constant input,
/// `x(t) = e^{a (t − t_k)} x_k + (b u_k / a) (e^{a (t − t_k)} − 1)`; the tick list is built
/// here, independently of the integrator.
#[derive(Debug, Clone)]
pub struct SampledScalar {
    /// `a`, 1/s.
    pub a: f64,
    /// `b`.
    pub b: f64,
    /// `K`.
    pub gain: f64,
    /// `T_s`, s.
    pub period_secs: f64,
    /// The first tick, s.
    pub offset_secs: f64,
    layout: Layout,
    u: f64,
    /// The times at which [`System::sample`] was called, in order.
    pub ticks_seen: Vec<f64>,
    /// Stop the run at the first tick at or after this time (∞: never).
    pub stop_at_secs: f64,
}

impl SampledScalar {
    /// Builds the loop.
    pub fn new(
        a: f64,
        b: f64,
        gain: f64,
        period_secs: f64,
        offset_secs: f64,
    ) -> Result<Self, DdeError> {
        let mut layout = Layout::new();
        layout.add_clock(period_secs, offset_secs, &[])?;
        Ok(Self {
            a,
            b,
            gain,
            period_secs,
            offset_secs,
            layout,
            u: 0.0,
            ticks_seen: Vec::new(),
            stop_at_secs: f64::INFINITY,
        })
    }

    /// The layout to hand to [`crate::Integrator::new`].
    pub fn layout(&self) -> Layout {
        self.layout.clone()
    }

    /// Exact `x(t)` from `x(0) = x0`.
    pub fn exact(&self, x0: f64, t: f64) -> f64 {
        let flow = |x: f64, u: f64, h: f64| {
            let e = (self.a * h).exp();
            e * x + self.b * u / self.a * (e - 1.0)
        };
        let (mut x, mut u, mut s) = (x0, 0.0, 0.0);
        let mut k = 0u64;
        loop {
            let tk = self.offset_secs + k as f64 * self.period_secs;
            if tk > t {
                return flow(x, u, t - s);
            }
            x = flow(x, u, tk - s);
            s = tk;
            u = -self.gain * x;
            k += 1;
        }
    }
}

impl System for SampledScalar {
    fn state_dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, x: &[f64], _d: &Delayed<'_>, dxdt: &mut [f64]) {
        dxdt[0] = self.a * x[0] + self.b * self.u;
    }
    fn sample(&mut self, _c: ClockId, t: f64, x: &[f64], _d: &Delayed<'_>) -> ControlFlow<()> {
        self.ticks_seen.push(t);
        if t >= self.stop_at_secs {
            return ControlFlow::Break(());
        }
        self.u = -self.gain * x[0];
        ControlFlow::Continue(())
    }
}

// ---------------------------------------------------------------------------------------------

/// A held channel through a delay: `u` (algebraic, zero history) is `u_k = sin(ω t_k)` from tick
/// `t_k = k T_s` on, held in between, and `x' = u(t − T(t))`, `x(0) = 0`.
///
/// Exact: `u(t − T(t))` is piecewise constant, `u_k` from the arrival `a_k` of tick `k`
/// (`a_k − T(a_k) = t_k`, found here by bisection) to `a_{k+1}`, so `x(t) = Σ_k u_k |[a_k,
/// a_{k+1}) ∩ [0, t]|`; RK4 integrates it exactly when a step lands on every arrival.
#[derive(Debug, Clone)]
pub struct HeldDelayLine {
    /// `T_s`, s.
    pub period_secs: f64,
    /// `ω`, rad/s.
    pub omega: f64,
    layout: Layout,
    delay: Delay,
    ch: ChannelId,
    reader: ReaderId,
    held: f64,
}

impl HeldDelayLine {
    /// Builds the line with its delay.
    pub fn new(period_secs: f64, omega: f64, delay: Delay) -> Result<Self, DdeError> {
        let mut layout = Layout::new();
        let ch = layout.add_channel("u", 1, ChannelKind::Algebraic, History::Zero)?;
        let reader = layout.add_reader(ch, delay.clone())?;
        layout.add_clock(period_secs, 0.0, &[ch])?;
        Ok(Self {
            period_secs,
            omega,
            layout,
            delay,
            ch,
            reader,
            held: 0.0,
        })
    }

    /// The layout to hand to [`crate::Integrator::new`].
    pub fn layout(&self) -> Layout {
        self.layout.clone()
    }

    /// Exact `x(t)`.
    pub fn exact(&self, t: f64) -> f64 {
        let (lo, hi) = (self.delay.min_delay_secs(), self.delay.max_delay_secs());
        let arrival = |tk: f64| {
            bisect(
                |a| a - self.delay.delay_secs(a) - tk,
                tk + lo,
                tk + hi + 1e-12,
            )
        };
        let mut x = 0.0;
        let mut k = 0u64;
        loop {
            let tk = k as f64 * self.period_secs;
            let a = arrival(tk);
            if a >= t {
                return x;
            }
            let b = arrival(tk + self.period_secs).min(t);
            x += (self.omega * tk).sin() * (b - a);
            k += 1;
        }
    }
}

impl System for HeldDelayLine {
    fn state_dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, _x: &[f64], d: &Delayed<'_>, dxdt: &mut [f64]) {
        dxdt[0] = d.read(self.reader);
    }
    fn outputs(&mut self, _t: f64, _x: &[f64], _d: &Delayed<'_>, out: &mut Outputs<'_>) {
        out.set(self.ch, &[self.held]);
    }
    fn sample(&mut self, _c: ClockId, t: f64, _x: &[f64], _d: &Delayed<'_>) -> ControlFlow<()> {
        self.held = (self.omega * t).sin();
        ControlFlow::Continue(())
    }
}
