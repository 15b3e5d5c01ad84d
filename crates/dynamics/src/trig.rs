//! `sin_cos` without libm: fdlibm's argument reduction and kernels (Sun Microsystems, 1993;
//! `__rem_pio2` medium case, `__kernel_sin`, `__kernel_cos`), branch-light, for the
//! trigonometry every model evaluates per robot per right-hand side.
//!
//! For `|x| ≤ 2^19 · π/2` (≈ 8.2e5 rad) the argument is reduced to `r ∈ [−π/4, π/4]` with the
//! three-part Cody–Waite split of π/2 (each product `k · pio2_i` exact), then the kernels'
//! minimax polynomials (error < 1 ulp each); larger arguments go to the standard library. The
//! result is within one ulp of the standard library's (tested from 1e-6 to 8e5 rad: the same
//! bits on about 94 % of arguments), takes fewer instructions than glibc's `sincos` (a planar
//! preset's step 4–6 % fewer, benches/README.md), and does not depend on the platform's C
//! library. The planar arms' angles, the Chapter 2–3 trajectory and Chapter 5's Omni
//! (`OmniDynamics`) use it; the Omni's `Robot` methods (Chapters 2–4), the delay models and
//! Chapter 4's own terms still call the standard library, so runs of those on machines with
//! different C libraries may differ in the last bits.

// fdlibm's constants as published (more digits than a double holds; they round to it).
#![allow(clippy::excessive_precision)]

const FRAC_2_PI: f64 = std::f64::consts::FRAC_2_PI;
/// π/2 = PIO2_1 + PIO2_2 + PIO2_3 (+ tail): 33 + 33 + 53 bits (fdlibm `pio2_1`, `pio2_2`,
/// `pio2_3`), so `k · PIO2_1` and `k · PIO2_2` are exact for `|k| < 2^20`.
const PIO2_1: f64 = 1.570_796_326_734_125_614_17e0;
const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
const PIO2_3: f64 = 2.022_266_248_711_166_455_80e-21;
/// 1.5 · 2^52: adding and subtracting it rounds to the nearest integer (ties to even).
const ROUND: f64 = 6_755_399_441_055_744.0;
const LIMIT: f64 = 524_288.0 * std::f64::consts::FRAC_PI_2;
/// 2^-27: below it `sin x = x` and `cos x = 1` to rounding.
const TINY: f64 = 7.450_580_596_923_828e-9;

const S1: f64 = -1.666_666_666_666_663_243_48e-1;
const S2: f64 = 8.333_333_333_322_489_461_24e-3;
const S3: f64 = -1.984_126_982_985_794_931_34e-4;
const S4: f64 = 2.755_731_370_707_006_767_89e-6;
const S5: f64 = -2.505_076_025_340_686_341_95e-8;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;

const C1: f64 = 4.166_666_666_666_660_190_37e-2;
const C2: f64 = -1.388_888_888_887_410_957_49e-3;
const C3: f64 = 2.480_158_728_947_672_941_78e-5;
const C4: f64 = -2.755_731_435_139_066_330_35e-7;
const C5: f64 = 2.087_572_321_298_174_827_90e-9;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// `(sin x, cos x)`, within 1 ulp (module docs).
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.is_nan() || x.abs() > LIMIT {
        return x.sin_cos(); // large, infinite or NaN
    }
    if x.abs() < TINY {
        return (x, 1.0); // exact to rounding (fdlibm's |x| < 2^-27 case), keeps the sign of 0
    }
    let k = (x * FRAC_2_PI + ROUND) - ROUND;
    // r = x − k π/2 in two parts (fdlibm's `y[0]`, `y[1]`).
    let w = k * PIO2_1;
    let r0 = x - w;
    let t = k * PIO2_2;
    let r1 = r0 - t;
    let tail = ((r0 - r1) - t) - k * PIO2_3;
    let (y, yy) = {
        let y = r1 + tail;
        (y, (r1 - y) + tail)
    };
    let s = kernel_sin(y, yy);
    let c = kernel_cos(y, yy);
    match (k as i64) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// The largest step `|φ − φ_base|` [`NearAngle`] turns by angle addition, rad.
pub const NEAR: f64 = 1.0 / 128.0;

/// `sin φ`, `cos φ` of an angle that moves little between evaluations (a joint angle across
/// the stages of a step): from a base angle's values, computed by [`sin_cos`], by angle addition,
/// `sin(φ_b + δ) = sin φ_b cos δ + cos φ_b sin δ`, `cos(φ_b + δ) = cos φ_b cos δ − sin φ_b sin δ`,
/// with `sin δ`, `cos δ` from their Taylor series to `δ⁷`, `δ⁶`, by Horner's rule in `δ²` (for
/// `|δ| ≤ 1/128` the first omitted terms are below `3e-19 |δ|` and `4e-22`: under a tenth of an
/// ulp; the coefficients' rounding adds below `1e-21 |δ|`). A step beyond
/// [`NEAR`] (or the first call) computes directly and makes that the new base, so rounding
/// never accumulates: each value is at most two angle-addition roundings (≈ 2 ulp) from the
/// direct one.
///
/// ```
/// use netrobots_dynamics::trig::{sin_cos, NearAngle};
/// let mut near = NearAngle::new();
/// for k in 0..1000 {
///     let phi = 0.3 + 1e-4 * k as f64;
///     let ((s, c), (s0, c0)) = (near.sin_cos(phi), sin_cos(phi));
///     assert!((s - s0).abs() <= 4.0 * f64::EPSILON && (c - c0).abs() <= 4.0 * f64::EPSILON);
/// }
/// ```
#[derive(Debug, Clone, Copy)]
pub struct NearAngle {
    phi: f64,
    s: f64,
    c: f64,
}

impl Default for NearAngle {
    fn default() -> Self {
        Self::new()
    }
}

impl NearAngle {
    /// No base yet: the first evaluation is direct.
    pub const fn new() -> Self {
        Self {
            phi: f64::NAN,
            s: 0.0,
            c: 1.0,
        }
    }

    /// `(sin φ, cos φ)` (see the type's docs).
    #[inline(always)]
    pub fn sin_cos(&mut self, phi: f64) -> (f64, f64) {
        let d = self.step(phi);
        if d.abs() <= NEAR {
            return self.turned(d);
        }
        self.direct(phi)
    }

    /// `φ − φ_base`: [`NearAngle::turned`] by it when its magnitude is at most [`NEAR`], else
    /// [`NearAngle::direct`] (what [`NearAngle::sin_cos`] does; callers that turn several
    /// angles at once test them all first, then turn them without a branch between).
    #[inline(always)]
    pub fn step(&self, phi: f64) -> f64 {
        phi - self.phi
    }

    /// `(sin, cos)` of the base turned by `d` (`|d| ≤` [`NEAR`]): the series in Horner form,
    /// each term added to the one before (no `1 − x`, which costs a copy of the constant per
    /// term).
    #[inline(always)]
    pub fn turned(&self, d: f64) -> (f64, f64) {
        let d2 = d * d;
        let sd = d + (d * d2) * (-1.0 / 6.0 + d2 * (1.0 / 120.0 + d2 * (-1.0 / 5040.0)));
        let cd = 1.0 + d2 * (-0.5 + d2 * (1.0 / 24.0 + d2 * (-1.0 / 720.0)));
        (self.s * cd + self.c * sd, self.c * cd - self.s * sd)
    }

    /// `(sin φ, cos φ)` computed directly, `φ` the new base.
    #[inline(always)]
    pub fn direct(&mut self, phi: f64) -> (f64, f64) {
        let (s, c) = sin_cos(phi);
        *self = Self { phi, s, c };
        (s, c)
    }
}

/// fdlibm `__kernel_sin(x, y, 1)`: sin(x + y) for |x| ≤ π/4, y the tail of x.
#[inline(always)]
fn kernel_sin(x: f64, y: f64) -> f64 {
    let z = x * x;
    let v = z * x;
    let r = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
    x - ((z * (0.5 * y - v * r) - y) - v * S1)
}

/// fdlibm `__kernel_cos(x, y)`: cos(x + y) for |x| ≤ π/4.
#[inline(always)]
fn kernel_cos(x: f64, y: f64) -> f64 {
    let z = x * x;
    let r = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + (z * r - x * y))
}

#[cfg(test)]
mod tests {
    use super::sin_cos;

    /// Uniform numbers in [0, 1) from xorshift64 seeded with `s`.
    fn uniform(mut s: u64) -> impl FnMut() -> f64 {
        move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    fn ulps(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    /// Against the standard library (glibc's correctly rounded-in-practice `sincos`): within one
    /// ulp everywhere sampled, and the same bits on most arguments.
    #[test]
    fn within_one_ulp_of_the_standard_library() {
        let mut next = uniform(0x9E37_79B9_7F4A_7C15);
        let (mut same, mut n) = (0, 0);
        for scale in [1e-6, 1.0, 10.0, 1e3, 1e5, 8e5] {
            for _ in 0..100_000 {
                let x = (2.0 * next() - 1.0) * scale;
                let ((s1, c1), (s2, c2)) = (sin_cos(x), x.sin_cos());
                assert!(
                    ulps(s1, s2) <= 1 && ulps(c1, c2) <= 1,
                    "x = {x:e}: ({s1:e}, {c1:e}) against ({s2:e}, {c2:e})"
                );
                same += usize::from(s1 == s2 && c1 == c2);
                n += 1;
            }
        }
        assert!(same as f64 > 0.85 * n as f64, "{same} of {n} identical");
    }

    #[test]
    fn exact_values_identities_and_the_fallback() {
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        assert_eq!(sin_cos(-0.0).0.to_bits(), (-0.0f64).to_bits());
        for k in -40..=40 {
            let x = f64::from(k) * 0.37;
            let (s, c) = sin_cos(x);
            assert!((s * s + c * c - 1.0).abs() < 4.0 * f64::EPSILON);
            let (s2, c2) = sin_cos(2.0 * x);
            assert!((s2 - 2.0 * s * c).abs() < 1e-15 && (c2 - (c * c - s * s)).abs() < 1e-15);
        }
        // beyond the reduction's range, infinities and NaN: the standard library's answer
        for x in [1e7, -3e9, 1e300] {
            assert_eq!(sin_cos(x), x.sin_cos());
        }
        assert!(sin_cos(f64::INFINITY).0.is_nan() && sin_cos(f64::NAN).1.is_nan());
    }

    /// Angle addition against the standard library, from random bases by random turns up to
    /// `NEAR` (and, beyond it, the direct value): within two ulps of the result's magnitude
    /// (a unit), everywhere sampled, small angles included.
    #[test]
    fn near_angle_within_two_ulps_of_the_standard_library() {
        let mut next = uniform(0x2545_F491_4F6C_DD1D);
        let mut worst = 0.0f64;
        for scale in [1e-3, 1.0, 4.0] {
            for _ in 0..20_000 {
                let mut near = super::NearAngle::new();
                let base = (2.0 * next() - 1.0) * scale;
                near.sin_cos(base);
                let phi = base + (2.0 * next() - 1.0) * 1.2 * super::NEAR;
                let ((s1, c1), (s2, c2)) = (near.sin_cos(phi), phi.sin_cos());
                worst = worst.max((s1 - s2).abs()).max((c1 - c2).abs());
            }
        }
        assert!(worst <= 2.0 * f64::EPSILON, "worst {worst:e}");
    }
}
