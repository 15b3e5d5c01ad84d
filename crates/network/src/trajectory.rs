//! Time profiles evaluated inside the right-hand side without allocating: the shared desired
//! trajectory (a sum of sinusoids, docs/scenario.md) and piecewise-linear tables (the human
//! torque of (2.22)).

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
                let (s, c) = (w[i] * t + p[i]).sin_cos();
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

/// A vector-valued piecewise-linear table, held constant outside `[times[0], times[last]]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Strictly increasing times, s.
    pub times: Vec<f64>,
    /// Row-major values, `times.len() × dim`.
    pub values: Vec<f64>,
    /// Row length.
    pub dim: usize,
}

impl Table {
    /// Writes the interpolated row at `t` into `out` (length `dim`).
    pub fn eval(&self, t: f64, out: &mut [f64]) {
        let ts = &self.times;
        let d = self.dim;
        let k = ts.partition_point(|&x| x <= t);
        if k == 0 {
            out[..d].copy_from_slice(&self.values[..d]);
        } else if k == ts.len() {
            out[..d].copy_from_slice(&self.values[(k - 1) * d..k * d]);
        } else {
            let w = (t - ts[k - 1]) / (ts[k] - ts[k - 1]);
            for i in 0..d {
                let (a, b) = (self.values[(k - 1) * d + i], self.values[k * d + i]);
                out[i] = a + w * (b - a);
            }
        }
    }

    /// Largest Euclidean norm of a row (the bound of a piecewise-linear profile).
    pub fn max_norm(&self) -> f64 {
        self.values
            .chunks(self.dim.max(1))
            .map(|r| r.iter().map(|x| x * x).sum::<f64>().sqrt())
            .fold(0.0, f64::max)
    }
}
