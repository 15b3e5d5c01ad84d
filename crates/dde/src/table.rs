//! The one piecewise-linear table of netrobots: a vector-valued profile in time given at knots
//! — a delay table, Chapter 2's human torque (2.22), Chapter 4's recorded operator force,
//! Chapter 5's external torque τ_e of (5.1).
//!
//! Edge rule, the same for every table: linear between consecutive knots, `v_k + w (v_{k+1} −
//! v_k)` with `w = (t − t_k)/(t_{k+1} − t_k)`; held at the first row before the first time and
//! at the last row after the last time. (A force or torque that should stop ends with a zero
//! row.) A knot's own time gives its row exactly. Evaluation never allocates.
//!
//! ```
//! use netrobots_dde::Table;
//! let tau = Table::new(vec![1.0, 2.0], vec![vec![0.0, 4.0], vec![10.0, 0.0]]).unwrap();
//! let mut out = [0.0; 2];
//! tau.eval(1.25, &mut out);
//! assert_eq!(out, [2.5, 3.0]);
//! tau.eval(0.0, &mut out);   // before the first time: the first row
//! assert_eq!(out, [0.0, 4.0]);
//! tau.eval(9.0, &mut out);   // after the last time: the last row
//! assert_eq!(out, [10.0, 0.0]);
//! ```

use crate::error::DdeError;

/// A piecewise-linear table (see the module docs for its edge rule).
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    times: Vec<f64>,
    /// Row-major, `times.len() × dim`.
    values: Vec<f64>,
    dim: usize,
}

impl Table {
    /// One row per time: at least one time, times finite and strictly increasing, rows of one
    /// length ≥ 1, values finite.
    pub fn new(times: Vec<f64>, rows: Vec<Vec<f64>>) -> Result<Self, DdeError> {
        let dim = rows.first().map_or(0, Vec::len);
        if rows.iter().any(|r| r.len() != dim) {
            return Err(invalid("every row of a table must have the same length"));
        }
        Self::from_flat(times, rows.concat(), dim)
    }

    /// As [`Table::new`] from row-major values (`times.len() × dim`).
    pub fn from_flat(times: Vec<f64>, values: Vec<f64>, dim: usize) -> Result<Self, DdeError> {
        if times.is_empty() || dim == 0 || values.len() != times.len() * dim {
            return Err(invalid(format!(
                "a table needs at least one time and one row of at least one value per time \
                 (got {} times, {} values, rows of {dim})",
                times.len(),
                values.len()
            )));
        }
        if times.iter().any(|t| !t.is_finite()) || times.windows(2).any(|w| w[1] <= w[0]) {
            return Err(invalid(
                "table times must be finite and strictly increasing",
            ));
        }
        if values.iter().any(|v| !v.is_finite()) {
            return Err(invalid("table values must be finite"));
        }
        Ok(Self { times, values, dim })
    }

    /// Values per row.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The knots' times.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// Row `k` (the values at knot `k`).
    pub fn row(&self, k: usize) -> &[f64] {
        &self.values[k * self.dim..(k + 1) * self.dim]
    }

    /// Writes the table's value at `t` into `out[..dim]`.
    pub fn eval(&self, t: f64, out: &mut [f64]) {
        let (ts, d) = (&self.times, self.dim);
        let k = ts.partition_point(|&x| x <= t);
        if k == 0 {
            out[..d].copy_from_slice(self.row(0));
        } else if k == ts.len() {
            out[..d].copy_from_slice(self.row(k - 1));
        } else {
            let w = (t - ts[k - 1]) / (ts[k] - ts[k - 1]);
            let (a, b) = (self.row(k - 1), self.row(k));
            for i in 0..d {
                out[i] = a[i] + w * (b[i] - a[i]);
            }
        }
    }

    /// The value at `t` of a table of one value per row.
    pub fn value(&self, t: f64) -> f64 {
        let mut out = [0.0];
        self.eval(t, &mut out);
        out[0]
    }

    /// Largest Euclidean norm of a row (the bound of the profile).
    pub fn max_norm(&self) -> f64 {
        self.values
            .chunks(self.dim)
            .map(|r| r.iter().map(|x| x * x).sum::<f64>().sqrt())
            .fold(0.0, f64::max)
    }
}

fn invalid(why: impl Into<String>) -> DdeError {
    DdeError::InvalidTable { why: why.into() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn knots_are_exact_and_the_edges_held() {
        let tab = Table::new(vec![0.0, 1.0, 3.0], vec![vec![1.0], vec![3.0], vec![-1.0]]).unwrap();
        for (t, want) in [
            (-5.0, 1.0),
            (0.0, 1.0),
            (0.5, 2.0),
            (1.0, 3.0),
            (2.0, 1.0),
            (3.0, -1.0),
            (7.0, -1.0),
        ] {
            assert_eq!(tab.value(t), want, "t = {t}");
        }
        assert_eq!(tab.max_norm(), 3.0);
    }

    #[test]
    fn bad_tables_are_refused() {
        assert!(Table::new(vec![], vec![]).is_err());
        assert!(Table::new(vec![1.0, 1.0], vec![vec![0.0], vec![0.0]]).is_err());
        assert!(Table::new(vec![0.0, 1.0], vec![vec![0.0], vec![0.0, 1.0]]).is_err());
        assert!(Table::new(vec![0.0], vec![vec![f64::NAN]]).is_err());
    }
}
