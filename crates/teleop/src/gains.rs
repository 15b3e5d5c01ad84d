//! Gain conditions of Section 4.3, computed for a scenario and reported with warnings:
//!
//! - Theorem 4.2: `Λ > λ > k_d / (2 k_r)` with
//!   `Λ = (sqrt(k_d² + 16 k_r² T̄² + 16 k_r k_d T̄²) − k_d) / (4 k_r T̄²)`;
//! - Remark 4.2, (4.29): `4 (k_r/k_d)² + 4 (k_r/k_d) − 1 > T̄²` (a λ exists);
//! - Theorem 4.3: `k_r > 1 / (2 (1 − λ T̄)) > 1/2` (hence `λ T̄ < 1`).
//!
//! `T̄ = T1 + T2`; with time-varying delays the bounds `max T1 + max T2` are used.

/// Theorem 4.2's interval for λ.
#[derive(Debug, Clone, PartialEq)]
pub struct Theorem42Check {
    /// The human damping `k_d`, N·s/m.
    pub k_d: f64,
    /// Upper bound Λ.
    pub lambda_upper: f64,
    /// Lower bound `k_d / (2 k_r)`.
    pub lambda_lower: f64,
    /// `Λ > λ > k_d/(2 k_r)`.
    pub satisfied: bool,
}

/// (4.29).
#[derive(Debug, Clone, PartialEq)]
pub struct Inequality429Check {
    /// `4 (k_r/k_d)² + 4 (k_r/k_d) − 1`.
    pub lhs: f64,
    /// `T̄²`, s².
    pub rhs: f64,
    /// `lhs > rhs`.
    pub satisfied: bool,
}

/// Theorem 4.3's bound on `k_r`.
#[derive(Debug, Clone, PartialEq)]
pub struct Theorem43Check {
    /// `λ T̄` (must be < 1).
    pub lambda_t_bar: f64,
    /// `1 / (2 (1 − λ T̄))` (`+inf` when `λ T̄ ≥ 1`).
    pub k_r_lower: f64,
    /// `k_r > k_r_lower` and `λ T̄ < 1`.
    pub satisfied: bool,
}

/// All gain checks of a scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct GainReport {
    /// λ used.
    pub lambda: f64,
    /// `k_r` used.
    pub k_r: f64,
    /// `T̄ = max T1 + max T2`, seconds.
    pub t_bar_secs: f64,
    /// Theorem 4.2 (only when a human damping `k_d > 0` is given).
    pub theorem_4_2: Option<Theorem42Check>,
    /// (4.29) (only when `k_d > 0` is given).
    pub inequality_4_29: Option<Inequality429Check>,
    /// Theorem 4.3.
    pub theorem_4_3: Theorem43Check,
    /// Human-readable warnings for the conditions that apply to the scenario and fail.
    pub warnings: Vec<String>,
}

/// Λ of Theorem 4.2.
pub fn lambda_upper(k_d: f64, k_r: f64, t_bar: f64) -> f64 {
    let t2 = t_bar * t_bar;
    ((k_d * k_d + 16.0 * k_r * k_r * t2 + 16.0 * k_r * k_d * t2).sqrt() - k_d) / (4.0 * k_r * t2)
}

/// Computes the checks. `k_d`: the human damping when the operator is a damper (Theorem 4.2
/// applies); `hard_contact`: whether Theorem 4.3's setting applies (walls, non-passive human),
/// which decides whether its failure is a warning.
pub fn check_gains(
    lambda: f64,
    k_r: f64,
    k_d: Option<f64>,
    t_bar_secs: f64,
    hard_contact: bool,
) -> GainReport {
    let mut warnings = Vec::new();
    let (theorem_4_2, inequality_4_29) = match k_d {
        Some(kd) if kd > 0.0 => {
            let up = lambda_upper(kd, k_r, t_bar_secs);
            let lo = kd / (2.0 * k_r);
            let ok = up > lambda && lambda > lo;
            if !ok {
                warnings.push(format!(
                    "Theorem 4.2 not satisfied: need Λ = {up:.4} > λ = {lambda} > k_d/(2 k_r) = {lo:.4}"
                ));
            }
            let x = k_r / kd;
            let lhs = 4.0 * x * x + 4.0 * x - 1.0;
            let rhs = t_bar_secs * t_bar_secs;
            if lhs <= rhs {
                warnings.push(format!(
                    "(4.29) not satisfied: 4(k_r/k_d)² + 4(k_r/k_d) − 1 = {lhs:.4} ≤ T̄² = {rhs:.4}"
                ));
            }
            (
                Some(Theorem42Check {
                    k_d: kd,
                    lambda_upper: up,
                    lambda_lower: lo,
                    satisfied: ok,
                }),
                Some(Inequality429Check {
                    lhs,
                    rhs,
                    satisfied: lhs > rhs,
                }),
            )
        }
        _ => (None, None),
    };
    let lt = lambda * t_bar_secs;
    let k_r_lower = if lt < 1.0 {
        1.0 / (2.0 * (1.0 - lt))
    } else {
        f64::INFINITY
    };
    let ok43 = lt < 1.0 && k_r > k_r_lower;
    if hard_contact && !ok43 {
        warnings.push(format!(
            "Theorem 4.3 not satisfied: need k_r = {k_r} > 1/(2(1 − λT̄)) = {k_r_lower:.4} (λT̄ = {lt:.4})"
        ));
    }
    GainReport {
        lambda,
        k_r,
        t_bar_secs,
        theorem_4_2,
        inequality_4_29,
        theorem_4_3: Theorem43Check {
            lambda_t_bar: lt,
            k_r_lower,
            satisfied: ok43,
        },
        warnings,
    }
}
