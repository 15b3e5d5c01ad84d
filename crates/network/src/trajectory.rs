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

    /// Number of components with a non-zero amplitude: the sinusoids [`Sinusoids::eval`]
    /// evaluates (term by term, then dimension by dimension).
    pub fn active_len(&self) -> usize {
        self.terms
            .iter()
            .map(|(a, _, _)| a.iter().filter(|&&a| a != 0.0).count())
            .sum()
    }

    /// `(sin, cos)` of each active component's argument `ω t + φ` at `t`, in the order of
    /// [`Sinusoids::active_len`].
    pub fn sin_cos_at(&self, t: f64, out: &mut [(f64, f64)]) {
        let mut k = 0;
        for (a, w, p) in &self.terms {
            for i in 0..self.dim() {
                if a[i] != 0.0 {
                    out[k] = netrobots_dynamics::trig::sin_cos(w[i] * t + p[i]);
                    k += 1;
                }
            }
        }
    }

    /// `(sin ωδ, cos ωδ)` of each active component for each offset of `deltas`
    /// (`out[k * deltas.len() + j]`): the rotations that carry [`Sinusoids::sin_cos_at`] from
    /// `t` to `t + δ_j` by `sin(α + ωδ) = sin α cos ωδ + cos α sin ωδ`,
    /// `cos(α + ωδ) = cos α cos ωδ − sin α sin ωδ`.
    pub fn rotations(&self, deltas: &[f64], out: &mut [(f64, f64)]) {
        let mut k = 0;
        for (a, w, _) in &self.terms {
            for i in 0..self.dim() {
                if a[i] != 0.0 {
                    for (j, &d) in deltas.iter().enumerate() {
                        out[k * deltas.len() + j] = netrobots_dynamics::trig::sin_cos(w[i] * d);
                    }
                    k += 1;
                }
            }
        }
    }

    /// The active components as `(dimension, a, a ω, a ω², ω)` in the order of
    /// [`Sinusoids::active_len`] (the products as [`Sinusoids::eval`] rounds them).
    pub fn active(&self) -> Vec<(usize, f64, f64, f64, f64)> {
        let mut out = Vec::with_capacity(self.active_len());
        for (a, w, _) in &self.terms {
            for i in 0..self.dim() {
                if a[i] != 0.0 {
                    out.push((i, a[i], a[i] * w[i], a[i] * w[i] * w[i], w[i]));
                }
            }
        }
        out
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
