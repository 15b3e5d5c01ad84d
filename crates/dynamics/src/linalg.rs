//! Small dense linear algebra that runs without the heap: `J Jᵀ` for task dimensions up to 3,
//! its determinant and adjugate, and an in-place Cholesky solve for the forward dynamics.

use nalgebra::DMatrix;

/// Largest number of joints a model may have; models keep per-joint scratch on the stack.
pub const MAX_DOF: usize = 64;

/// Largest task-space dimension (planar arms: 2, the Omni: 3).
pub const MAX_TASK: usize = 3;

/// `Σ_{k<n} f(k)`, summed in order from −0 as `Iterator::sum` does (the same bits), in a loop
/// the compiler unrolls where `n` is a constant (an iterator's `sum` it may leave as a call).
#[inline(always)]
pub fn sum(n: usize, f: impl Fn(usize) -> f64) -> f64 {
    let mut acc = -0.0;
    for k in 0..n {
        acc += f(k);
    }
    acc
}

/// `A = J Jᵀ` for an `m × n` Jacobian with `m ≤ 3`, as a 3 × 3 array (unused entries zero).
pub fn jjt(j: &DMatrix<f64>) -> [[f64; MAX_TASK]; MAX_TASK] {
    jjt_of(j.as_slice(), j.nrows())
}

/// [`jjt`] of an `m × n` Jacobian stored column-major in `j`.
#[inline(always)]
pub fn jjt_of(j: &[f64], m: usize) -> [[f64; MAX_TASK]; MAX_TASK] {
    debug_assert!(m <= MAX_TASK);
    let n = j.len() / m;
    let mut a = [[0.0; MAX_TASK]; MAX_TASK];
    for r in 0..m {
        for s in r..m {
            let v = sum(n, |k| j[r + k * m] * j[s + k * m]);
            a[r][s] = v;
            a[s][r] = v;
        }
    }
    a
}

/// Determinant of the leading `m × m` block (`m ≤ 3`).
#[inline]
pub fn det_small(a: &[[f64; MAX_TASK]; MAX_TASK], m: usize) -> f64 {
    match m {
        1 => a[0][0],
        2 => a[0][0] * a[1][1] - a[0][1] * a[1][0],
        3 => {
            a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
                - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
                + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])
        }
        _ => unreachable!("task dimension {m} is not supported"),
    }
}

/// Adjugate of the leading `m × m` block (`m ≤ 3`): `adj(A) A = det(A) I`.
#[inline]
pub fn adjugate_small(a: &[[f64; MAX_TASK]; MAX_TASK], m: usize) -> [[f64; MAX_TASK]; MAX_TASK] {
    let mut adj = [[0.0; MAX_TASK]; MAX_TASK];
    match m {
        1 => adj[0][0] = 1.0,
        2 => {
            adj[0][0] = a[1][1];
            adj[0][1] = -a[0][1];
            adj[1][0] = -a[1][0];
            adj[1][1] = a[0][0];
        }
        3 => {
            for (r, row) in adj.iter_mut().enumerate() {
                for (c, out) in row.iter_mut().enumerate() {
                    // adj[r][c] = (−1)^{r+c} · minor of a with row c and column r removed.
                    let (r0, r1) = others(c);
                    let (c0, c1) = others(r);
                    let minor = a[r0][c0] * a[r1][c1] - a[r0][c1] * a[r1][c0];
                    *out = if (r + c) % 2 == 0 { minor } else { -minor };
                }
            }
        }
        _ => unreachable!("task dimension {m} is not supported"),
    }
    adj
}

fn others(i: usize) -> (usize, usize) {
    match i {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    }
}

/// Solves `A x = b` in place for a symmetric positive definite `n × n` matrix stored column-major
/// in `a` (overwritten by its Cholesky factor). Returns `false`, leaving `b` partly solved, when `A`
/// is not positive definite. Golub & Van Loan, *Matrix Computations*, Alg. 4.2.1.
#[inline(always)]
pub fn cholesky_solve_in_place(a: &mut [f64], n: usize, b: &mut [f64]) -> bool {
    for j in 0..n {
        let mut d = a[j + j * n];
        for k in 0..j {
            d -= a[j + k * n] * a[j + k * n];
        }
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        let d = d.sqrt();
        a[j + j * n] = d;
        for i in j + 1..n {
            let mut s = a[i + j * n];
            for k in 0..j {
                s -= a[i + k * n] * a[j + k * n];
            }
            a[i + j * n] = s / d;
        }
    }
    // L y = b, then Lᵀ x = y.
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i + k * n] * b[k];
        }
        b[i] = s / a[i + i * n];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[k + i * n] * b[k];
        }
        b[i] = s / a[i + i * n];
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adjugate_times_matrix_is_det_identity() {
        let a = [[4.0, 1.0, 0.5], [1.0, 3.0, -0.2], [0.5, -0.2, 2.0]];
        let adj = adjugate_small(&a, 3);
        let det = det_small(&a, 3);
        for r in 0..3 {
            for c in 0..3 {
                let v: f64 = (0..3).map(|k| adj[r][k] * a[k][c]).sum();
                let want = if r == c { det } else { 0.0 };
                assert!((v - want).abs() < 1e-12, "({r},{c}): {v} vs {want}");
            }
        }
    }

    #[test]
    fn cholesky_solves_spd_system() {
        let a0 = [4.0, 1.0, 0.5, 1.0, 3.0, -0.2, 0.5, -0.2, 2.0];
        let x = [0.3, -1.2, 2.5];
        let mut b = [0.0; 3];
        for i in 0..3 {
            b[i] = (0..3).map(|j| a0[i + 3 * j] * x[j]).sum();
        }
        let mut a = a0;
        assert!(cholesky_solve_in_place(&mut a, 3, &mut b));
        for i in 0..3 {
            assert!((b[i] - x[i]).abs() < 1e-13);
        }
        let mut not_pd = [1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky_solve_in_place(&mut not_pd, 2, &mut [1.0, 1.0]));
    }
}
