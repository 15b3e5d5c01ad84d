//! Delay models `T(t)`: constant, sinusoidal, piecewise-linear tables, sums, and a trait for
//! any other model.
//!
//! Each model knows its bounds `T_min <= T(t) <= T_M` and a bound on its rate `|dT/dt|`, so a
//! caller can check stability conditions stated in terms of those numbers (the dissertation's
//! (3.19), (3.21), (5.23), (5.24)) and the integrator can size its history window (`T_M`) and
//! refuse delays shorter than the step (`T_min`).
//!
//! The integrator also needs, for each earlier breaking point `xi`, the time `t` at which the
//! reader's delayed argument reaches it: the root of `t - T(t) = xi`
//! ([`DelayModel::arrival_secs`]). With `|dT/dt| < 1` the function `t - T(t)` is strictly
//! increasing, so the root is unique and lies in `[xi + T_min, xi + T_M]`; the default method
//! brackets it there and bisects to round-off (Bellen & Zennaro, *Numerical Methods for Delay
//! Differential Equations*, OUP 2003, §4.1: breaking points of time-dependent delays).

use std::cell::Cell;
use std::sync::Arc;

use crate::error::DdeError;
use crate::table::Table;

/// Any delay `T(t)` in seconds, with its bounds.
///
/// Implement this for delays the built-in [`Delay`] variants do not cover and wrap the model
/// with [`Delay::custom`]. The bounds must hold for every `t >= 0`; the integrator trusts them
/// when it sizes buffers, and reports [`DdeError::HistoryOutOfRange`] if they turn out wrong.
pub trait DelayModel: std::fmt::Debug + Send + Sync {
    /// The delay `T(t)` at time `t_secs`, in seconds.
    fn delay_secs(&self, t_secs: f64) -> f64;
    /// Upper bound `T_M` of `T(t)` over `t >= 0`, seconds.
    fn max_delay_secs(&self) -> f64;
    /// Lower bound of `T(t)` over `t >= 0`, seconds.
    fn min_delay_secs(&self) -> f64;
    /// Upper bound of `|dT/dt|` (dimensionless); must be `< 1` to be integrable here.
    fn max_rate(&self) -> f64;
    /// The time `t` at which `t - T(t) = xi_secs` (when a value sent at `xi` arrives).
    ///
    /// Default: bisection on `[xi + T_min, xi + T_M]`, to within a few ulps.
    fn arrival_secs(&self, xi_secs: f64) -> f64 {
        bisect_arrival(
            |t| self.delay_secs(t),
            xi_secs,
            self.min_delay_secs(),
            self.max_delay_secs(),
        )
    }
}

/// Root of `t - T(t) = xi` on `[xi + lo, xi + hi]` by Newton's method from `xi + T(xi)`, with
/// `delay(t) = (T(t), Ṫ(t))`: `g(t) = t − T(t) − xi` has `g' = 1 − Ṫ ≥ 1 − max|Ṫ| > 0`, so
/// the iteration converges quadratically (4–5 evaluations for the delays of Chapter 5,
/// against about 55 for [`bisect_arrival`]) and stops when a step no longer moves `t` by more
/// than an ulp or two. `None` when an iterate leaves the bracket or 16 steps do not settle (the
/// caller bisects then).
fn newton_arrival(delay: impl Fn(f64) -> (f64, f64), xi: f64, lo: f64, hi: f64) -> Option<f64> {
    let (a, b) = (xi + lo, xi + hi);
    let mut t = xi + delay(xi).0;
    for _ in 0..16 {
        let (d, rate) = delay(t);
        let next = t - (t - d - xi) / (1.0 - rate);
        if !(a..=b).contains(&next) {
            return None;
        }
        if (next - t).abs() <= 2.0 * f64::EPSILON * t.abs().max(f64::MIN_POSITIVE) {
            return Some(next);
        }
        t = next;
    }
    None
}

/// Root of `t - T(t) = xi` on `[xi + lo, xi + hi]` by bisection (the function is increasing).
fn bisect_arrival(delay: impl Fn(f64) -> f64, xi: f64, lo: f64, hi: f64) -> f64 {
    let g = |t: f64| t - delay(t) - xi;
    let (mut a, mut b) = (xi + lo, xi + hi);
    if g(a) >= 0.0 {
        return a;
    }
    if g(b) <= 0.0 {
        return b;
    }
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            break;
        }
        if g(m) < 0.0 {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

/// A table of `(t, T)` points joined by straight lines, held constant before the first and
/// after the last point.
#[derive(Debug, Clone, PartialEq)]
pub struct PiecewiseLinear {
    table: Table,
    min: f64,
    max: f64,
    rate: f64,
}

impl PiecewiseLinear {
    /// Builds the table; times must be finite and strictly increasing, delays finite and > 0.
    /// Between and beyond the knots it follows [`Table`]'s one edge rule (held outside).
    pub fn new(times_secs: Vec<f64>, delays_secs: Vec<f64>) -> Result<Self, DdeError> {
        if times_secs.is_empty() || times_secs.len() != delays_secs.len() {
            return Err(DdeError::InvalidDelay {
                why: format!(
                    "piecewise-linear table needs as many delays as times, at least one (got {} and {})",
                    times_secs.len(),
                    delays_secs.len()
                ),
            });
        }
        if times_secs.iter().any(|t| !t.is_finite()) || times_secs.windows(2).any(|w| w[1] <= w[0])
        {
            return Err(DdeError::InvalidDelay {
                why: "piecewise-linear times must be finite and strictly increasing".into(),
            });
        }
        if delays_secs.iter().any(|d| !d.is_finite() || *d <= 0.0) {
            return Err(DdeError::InvalidDelay {
                why: "piecewise-linear delays must be finite and positive".into(),
            });
        }
        let min = delays_secs.iter().copied().fold(f64::INFINITY, f64::min);
        let max = delays_secs.iter().copied().fold(0.0, f64::max);
        let rate = times_secs
            .windows(2)
            .zip(delays_secs.windows(2))
            .map(|(t, d)| ((d[1] - d[0]) / (t[1] - t[0])).abs())
            .fold(0.0, f64::max);
        Ok(Self {
            table: Table::from_flat(times_secs, delays_secs, 1)?,
            min,
            max,
            rate,
        })
    }

    fn eval(&self, t: f64) -> f64 {
        self.table.value(t)
    }
}

/// The delay model of one reader.
///
/// ```
/// use netrobots_dde::{Delay, DelayModel};
/// // T(t) = 0.5 + 0.2 sin(3 t + 0.1) s
/// let d = Delay::sinusoid(0.5, 0.2, 3.0, 0.1).unwrap();
/// assert!((d.max_delay_secs() - 0.7).abs() < 1e-15);
/// assert!((d.max_rate() - 0.6).abs() < 1e-15);
/// let sum = Delay::sum(vec![d, Delay::constant(0.25).unwrap()]).unwrap();
/// assert!((sum.min_delay_secs() - 0.55).abs() < 1e-15);
/// ```
#[derive(Debug, Clone)]
pub enum Delay {
    /// `T(t) = delay_secs`.
    Constant {
        /// The delay, seconds, > 0.
        delay_secs: f64,
    },
    /// `T(t) = offset_secs + amplitude_secs * sin(omega_rad_per_s * t + phase_rad)`.
    Sinusoid {
        /// Mean delay `T0`, seconds.
        offset_secs: f64,
        /// Amplitude `A`, seconds; `|A| < T0`.
        amplitude_secs: f64,
        /// Angular frequency `omega`, rad/s.
        omega_rad_per_s: f64,
        /// Phase `phi`, radians.
        phase_rad: f64,
    },
    /// Linear interpolation in a table.
    PiecewiseLinear(PiecewiseLinear),
    /// The sum of several delays (e.g. a constant transport delay plus a varying queueing delay).
    Sum(Vec<Delay>),
    /// Any other model.
    Custom(Arc<dyn DelayModel>),
}

impl Delay {
    /// A constant delay; `delay_secs` must be finite and > 0.
    pub fn constant(delay_secs: f64) -> Result<Self, DdeError> {
        let d = Self::Constant { delay_secs };
        d.validate()?;
        Ok(d)
    }

    /// `T0 + A sin(omega t + phi)`; requires `T0 - |A| > 0` and finite arguments.
    pub fn sinusoid(
        offset_secs: f64,
        amplitude_secs: f64,
        omega_rad_per_s: f64,
        phase_rad: f64,
    ) -> Result<Self, DdeError> {
        let d = Self::Sinusoid {
            offset_secs,
            amplitude_secs,
            omega_rad_per_s,
            phase_rad,
        };
        d.validate()?;
        Ok(d)
    }

    /// A piecewise-linear table (see [`PiecewiseLinear::new`]).
    pub fn piecewise_linear(times_secs: Vec<f64>, delays_secs: Vec<f64>) -> Result<Self, DdeError> {
        Ok(Self::PiecewiseLinear(PiecewiseLinear::new(
            times_secs,
            delays_secs,
        )?))
    }

    /// The sum of `parts` (at least one).
    pub fn sum(parts: Vec<Delay>) -> Result<Self, DdeError> {
        if parts.is_empty() {
            return Err(DdeError::InvalidDelay {
                why: "a sum of delays needs at least one term".into(),
            });
        }
        let d = Self::Sum(parts);
        d.validate()?;
        Ok(d)
    }

    /// Wraps a user model; its bounds are checked for finiteness and positivity.
    pub fn custom(model: Arc<dyn DelayModel>) -> Result<Self, DdeError> {
        let d = Self::Custom(model);
        d.validate()?;
        Ok(d)
    }

    /// Checks that the bounds are finite, positive and ordered.
    pub fn validate(&self) -> Result<(), DdeError> {
        if let Self::Sum(parts) = self {
            for p in parts {
                p.validate()?;
            }
        }
        let (lo, hi, r) = (
            self.min_delay_secs(),
            self.max_delay_secs(),
            self.max_rate(),
        );
        if !(lo.is_finite() && hi.is_finite() && r.is_finite()) {
            return Err(DdeError::InvalidDelay {
                why: format!("bounds must be finite (min {lo}, max {hi}, rate {r})"),
            });
        }
        if lo <= 0.0 {
            return Err(DdeError::InvalidDelay {
                why: format!("minimum delay must be > 0, got {lo} s"),
            });
        }
        if lo > hi || r < 0.0 {
            return Err(DdeError::InvalidDelay {
                why: format!("inconsistent bounds (min {lo}, max {hi}, rate {r})"),
            });
        }
        Ok(())
    }
}

impl Delay {
    /// The rate `dT/dt` at `t_secs` (dimensionless): exact for constants, sinusoids and sums
    /// of them, a central difference (step `1e-7` s) for tables and custom models.
    pub fn rate(&self, t_secs: f64) -> f64 {
        match self {
            Self::Constant { .. } => 0.0,
            Self::Sinusoid {
                amplitude_secs,
                omega_rad_per_s,
                phase_rad,
                ..
            } => amplitude_secs * omega_rad_per_s * (omega_rad_per_s * t_secs + phase_rad).cos(),
            Self::Sum(parts) => parts.iter().map(|p| p.rate(t_secs)).sum(),
            _ => {
                let e = 1e-7;
                (self.delay_secs(t_secs + e) - self.delay_secs(t_secs - e)) / (2.0 * e)
            }
        }
    }
}

/// The distinct arguments `ω t + φ` of a layout's sinusoidal delays, so that readers whose
/// delays share a frequency and a phase (one delay read by several readers, the forward and
/// backward delays of (5.40)) share one `sin_cos` per evaluation time.
///
/// Inside a regular step the integrator also avoids the `sin_cos` at the step's times
/// `t_a + δ` (`δ = h/3, h/2, 2h/3, h`): from the values at the node `t_a` by the angle-addition
/// identities `sin(α + ωδ) = sin α cos ωδ + cos α sin ωδ`, `cos(α + ωδ) = cos α cos ωδ − sin α
/// sin ωδ`, with `sin ωδ, cos ωδ` computed once per step length ([`SineArgs::rotations`]). The
/// result differs from the direct formula by a few ulps of the argument `ω t + φ` (the rounding
/// of the direct formula's own argument). The values at the end `t_b` are the next node's, so
/// rotations chain from node to node; the integrator computes a node's values directly at least
/// every 32 nodes, so the error does not grow along the run.
#[derive(Debug, Clone, Default)]
pub(crate) struct SineArgs {
    /// `(ω, φ)` of each distinct argument, rad/s and rad.
    args: Vec<(f64, f64)>,
}

impl SineArgs {
    /// The index of the argument `ω t + φ`, added when new (compared bit for bit).
    pub(crate) fn index(&mut self, omega_rad_per_s: f64, phase_rad: f64) -> usize {
        let key = (omega_rad_per_s.to_bits(), phase_rad.to_bits());
        match self
            .args
            .iter()
            .position(|(w, p)| (w.to_bits(), p.to_bits()) == key)
        {
            Some(i) => i,
            None => {
                self.args.push((omega_rad_per_s, phase_rad));
                self.args.len() - 1
            }
        }
    }

    /// Number of distinct arguments.
    pub(crate) fn len(&self) -> usize {
        self.args.len()
    }

    /// `(sin, cos)` of every argument at `t_secs`, directly.
    #[inline]
    pub(crate) fn eval(&self, t_secs: f64, out: &[Cell<(f64, f64)>]) {
        for (o, &(w, p)) in out.iter().zip(&self.args) {
            o.set((w * t_secs + p).sin_cos());
        }
    }

    /// `(sin ωδ, cos ωδ)` of every argument for each offset `δ` of `offsets_secs`, argument
    /// by argument (`out[k * offsets.len() + j]` for argument `k` and offset `j`).
    pub(crate) fn rotations(&self, offsets_secs: &[f64], out: &mut [(f64, f64)]) {
        let per = offsets_secs.len();
        for (k, &(w, _)) in self.args.iter().enumerate() {
            for (j, &d) in offsets_secs.iter().enumerate() {
                out[k * per + j] = (w * d).sin_cos();
            }
        }
    }

    /// The `(sin, cos)` at `t + δ_j` from those at `t` (`at`) and the rotations of offset `j`
    /// (laid out as [`SineArgs::rotations`] writes them, `per` offsets per argument).
    #[inline]
    pub(crate) fn rotate(
        at: &[Cell<(f64, f64)>],
        rotations: &[(f64, f64)],
        per: usize,
        j: usize,
        out: &[Cell<(f64, f64)>],
    ) {
        for (k, (o, a)) in out.iter().zip(at).enumerate() {
            let ((s, c), (sd, cd)) = (a.get(), rotations[k * per + j]);
            o.set((s * cd + c * sd, c * cd - s * sd));
        }
    }
}

impl DelayModel for Delay {
    #[inline]
    fn delay_secs(&self, t: f64) -> f64 {
        match self {
            Self::Constant { delay_secs } => *delay_secs,
            Self::Sinusoid {
                offset_secs,
                amplitude_secs,
                omega_rad_per_s,
                phase_rad,
            } => offset_secs + amplitude_secs * (omega_rad_per_s * t + phase_rad).sin(),
            Self::PiecewiseLinear(p) => p.eval(t),
            Self::Sum(parts) => parts.iter().map(|p| p.delay_secs(t)).sum(),
            Self::Custom(m) => m.delay_secs(t),
        }
    }

    fn max_delay_secs(&self) -> f64 {
        match self {
            Self::Constant { delay_secs } => *delay_secs,
            Self::Sinusoid {
                offset_secs,
                amplitude_secs,
                ..
            } => offset_secs + amplitude_secs.abs(),
            Self::PiecewiseLinear(p) => p.max,
            Self::Sum(parts) => parts.iter().map(DelayModel::max_delay_secs).sum(),
            Self::Custom(m) => m.max_delay_secs(),
        }
    }

    fn min_delay_secs(&self) -> f64 {
        match self {
            Self::Constant { delay_secs } => *delay_secs,
            Self::Sinusoid {
                offset_secs,
                amplitude_secs,
                ..
            } => offset_secs - amplitude_secs.abs(),
            Self::PiecewiseLinear(p) => p.min,
            Self::Sum(parts) => parts.iter().map(DelayModel::min_delay_secs).sum(),
            Self::Custom(m) => m.min_delay_secs(),
        }
    }

    fn max_rate(&self) -> f64 {
        match self {
            Self::Constant { .. } => 0.0,
            Self::Sinusoid {
                amplitude_secs,
                omega_rad_per_s,
                ..
            } => (amplitude_secs * omega_rad_per_s).abs(),
            Self::PiecewiseLinear(p) => p.rate,
            Self::Sum(parts) => parts.iter().map(DelayModel::max_rate).sum(),
            Self::Custom(m) => m.max_rate(),
        }
    }

    fn arrival_secs(&self, xi: f64) -> f64 {
        match *self {
            Self::Constant { delay_secs } => xi + delay_secs,
            Self::Sinusoid {
                offset_secs,
                amplitude_secs,
                omega_rad_per_s,
                phase_rad,
            } => newton_arrival(
                |t| {
                    let (s, c) = (omega_rad_per_s * t + phase_rad).sin_cos();
                    (
                        offset_secs + amplitude_secs * s,
                        amplitude_secs * omega_rad_per_s * c,
                    )
                },
                xi,
                self.min_delay_secs(),
                self.max_delay_secs(),
            )
            .unwrap_or_else(|| {
                bisect_arrival(
                    |t| self.delay_secs(t),
                    xi,
                    self.min_delay_secs(),
                    self.max_delay_secs(),
                )
            }),
            Self::Custom(ref m) => m.arrival_secs(xi),
            _ => bisect_arrival(
                |t| self.delay_secs(t),
                xi,
                self.min_delay_secs(),
                self.max_delay_secs(),
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrival_solves_the_delay_equation() {
        let d = Delay::sinusoid(0.8, 0.3, 2.0, 0.4).unwrap();
        for xi in [0.0, 0.37, 2.5] {
            let t = d.arrival_secs(xi);
            assert!((t - d.delay_secs(t) - xi).abs() < 1e-14, "xi={xi}");
        }
        // Newton's root (sinusoids) solves the equation as well as bisection's and is within a
        // few ulps of it (`t − T(t) − ξ` is itself rounded to a few ulps of `t`, the rounding
        // of the sum and of the sine's argument `ω t + φ`), over many arrivals of the delays
        // (5.40) and of a fast one near the rate bound (|Ṫ| = 0.9).
        for d in [
            Delay::sinusoid(0.15, 0.10, 2.0943951023931953, 0.0).unwrap(),
            Delay::sinusoid(0.15, -0.10, 2.0943951023931953, 0.0).unwrap(),
            Delay::sinusoid(0.5, 0.09, 10.0, 1.0).unwrap(),
        ] {
            let (lo, hi) = (d.min_delay_secs(), d.max_delay_secs());
            for k in 0..2000 {
                let xi = 0.0137 * k as f64;
                let t = d.arrival_secs(xi);
                let b = bisect_arrival(|t| d.delay_secs(t), xi, lo, hi);
                let ulp = f64::EPSILON * b;
                assert!((t - b).abs() <= 16.0 * ulp, "xi = {xi}: {t} vs {b}");
                assert!((t - d.delay_secs(t) - xi).abs() <= 8.0 * ulp, "xi = {xi}");
            }
        }
        let p = Delay::piecewise_linear(vec![0.0, 1.0, 2.0], vec![0.5, 1.0, 0.6]).unwrap();
        assert_eq!(p.max_rate(), 0.5);
        assert_eq!(p.delay_secs(1.5), 0.8);
        assert_eq!(p.delay_secs(-1.0), 0.5);
        assert_eq!(p.delay_secs(9.0), 0.6);
        let t = p.arrival_secs(0.3);
        assert!((t - p.delay_secs(t) - 0.3).abs() < 1e-14);
    }

    #[test]
    fn delay_rates_match_finite_differences() {
        let d = [
            Delay::constant(0.3).unwrap(),
            Delay::sinusoid(0.23, -0.19, 5.0 * std::f64::consts::PI / 3.0, 0.0).unwrap(),
            Delay::piecewise_linear(vec![0.0, 1.0, 2.0], vec![0.1, 0.3, 0.2]).unwrap(),
            Delay::sum(vec![
                Delay::constant(0.1).unwrap(),
                Delay::sinusoid(0.2, 0.05, 3.0, 0.4).unwrap(),
            ])
            .unwrap(),
        ];
        for (k, d) in d.iter().enumerate() {
            for t in [0.13, 0.77, 1.5, 3.3] {
                let e = 1e-6;
                let fd = (d.delay_secs(t + e) - d.delay_secs(t - e)) / (2.0 * e);
                assert!((d.rate(t) - fd).abs() < 1e-6, "delay {k} at {t}");
            }
        }
    }

    #[test]
    fn shared_arguments_are_counted_once() {
        let mut args = SineArgs::default();
        assert_eq!(args.index(2.0, 0.0), 0);
        assert_eq!(args.index(3.0, 0.0), 1);
        assert_eq!(args.index(2.0, 0.5), 2);
        assert_eq!(args.index(2.0, 0.0), 0);
        assert_eq!(args.len(), 3);
    }

    /// Angle addition from each node to the inner times of its step equals the direct
    /// `sin_cos` to a few ulps of the argument, at every step of a long run (nothing
    /// accumulates: each step starts from the direct value at its node).
    #[test]
    fn angle_addition_equals_the_direct_formula_over_long_runs() {
        let mut args = SineArgs::default();
        for (w, p) in [
            (2.0943951023931953, 0.0),
            (5.235987755982989, 0.3),
            (0.7, -1.1),
        ] {
            args.index(w, p);
        }
        let n = args.len();
        let dt = 1e-3;
        let offsets = [dt / 3.0, dt / 2.0, 2.0 * dt / 3.0];
        let mut rot = vec![(0.0, 0.0); n * offsets.len()];
        args.rotations(&offsets, &mut rot);
        let cells = || vec![Cell::new((0.0, 0.0)); n];
        let (at, rotated, direct) = (cells(), cells(), cells());
        let mut worst: f64 = 0.0;
        for step in 0..200_000 {
            let ta = step as f64 * dt;
            args.eval(ta, &at);
            for (j, d) in offsets.iter().enumerate() {
                SineArgs::rotate(&at, &rot, offsets.len(), j, &rotated);
                args.eval(ta + d, &direct);
                for k in 0..n {
                    let (w, p) = args.args[k];
                    // a few ulps of the argument: the direct formula's own rounding of ω t + φ
                    let ulps = f64::EPSILON * (w * (ta + d) + p).abs().max(1.0);
                    let ((s1, c1), (s2, c2)) = (rotated[k].get(), direct[k].get());
                    let e = (s1 - s2).abs().max((c1 - c2).abs()) / ulps;
                    worst = worst.max(e);
                }
            }
        }
        assert!(worst < 4.0, "worst difference {worst} ulps of the argument");
    }

    #[test]
    fn bad_delays_are_refused() {
        assert!(Delay::constant(0.0).is_err());
        assert!(Delay::constant(f64::NAN).is_err());
        assert!(Delay::sinusoid(0.5, 0.6, 1.0, 0.0).is_err());
        assert!(Delay::piecewise_linear(vec![0.0, 0.0], vec![1.0, 1.0]).is_err());
        assert!(Delay::sum(vec![]).is_err());
    }
}
