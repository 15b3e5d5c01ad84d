//! Time profiles evaluated inside the right-hand side without allocating: the shared desired
//! trajectory (a sum of sinusoids, docs/scenario.md) and piecewise-linear tables (the human
//! torque of (2.22), the shared `netrobots_dde::Table`).

/// `y(t) = offset + Σ_k a_k ∘ sin(ω_k t + φ_k)` with its first two derivatives.
#[derive(Debug, Clone, PartialEq)]
pub struct Sinusoids {
    /// Constant part.
    pub offset: Vec<f64>,
    /// `(amplitude, omega, phase)` per term, each of the trajectory's dimension.
    pub terms: Vec<(Vec<f64>, Vec<f64>, Vec<f64>)>,
}

impl Sinusoids {
    /// Dimension.
    pub fn dim(&self) -> usize {
        self.offset.len()
    }

    /// Writes `y(t)`, `ẏ(t)`, `ÿ(t)` (each of length [`Sinusoids::dim`]).
    pub fn eval(&self, t: f64, y: &mut [f64], yd: &mut [f64], ydd: &mut [f64]) {
        let n = self.dim();
        y[..n].copy_from_slice(&self.offset);
        yd[..n].fill(0.0);
        ydd[..n].fill(0.0);
        for (a, w, p) in &self.terms {
            for i in 0..n {
                if a[i] == 0.0 {
                    continue;
                }
                let (s, c) = netrobots_dynamics::trig::sin_cos(w[i] * t + p[i]);
                y[i] += a[i] * s;
                yd[i] += a[i] * w[i] * c;
                ydd[i] -= a[i] * w[i] * w[i] * s;
            }
        }
    }

    /// `y(t)` only.
    pub fn value(&self, t: f64, y: &mut [f64]) {
        let n = self.dim();
        y[..n].copy_from_slice(&self.offset);
        for (a, w, p) in &self.terms {
            for i in 0..n {
                y[i] += a[i] * (w[i] * t + p[i]).sin();
            }
        }
    }
}

/// The one piecewise-linear table of netrobots (its edge rule: `netrobots_dde::Table`).
pub use netrobots_dde::Table;
