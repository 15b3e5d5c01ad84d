//! `PlanarArm`: an n-link revolute arm moving in a vertical (or horizontal) plane.
//!
//! # Model
//! Joint angles `q` are relative (`q_1` from the base x-axis, `q_k` from link k−1); the absolute
//! angle of link a is `φ_a = q_1 + … + q_a`, so `φ = T q` with T lower-triangular ones. Link a has
//! length `l_a`, mass `m_a`, centre of mass at distance `lc_a` from its proximal joint along the
//! link, and inertia `I_a` about its centre of mass. With `e(φ) = (cos φ, sin φ)`,
//!
//! ```text
//! p_ca = Σ_{j<a} l_j e(φ_j) + lc_a e(φ_a)
//! K    = ½ Σ_{a,b} P_ab cos(φ_a − φ_b) φ̇_a φ̇_b
//! P    = −Σ_a m_a g·p_ca = −|g| Σ_a G_a (u · e(φ_a))       (u: unit direction of gravity)
//! ```
//!
//! where, for `a < b`,
//!
//! ```text
//! P_aa = m_a lc_a² + I_a + l_a² Σ_{k>a} m_k
//! P_ab = l_a (m_b lc_b + l_b Σ_{k>b} m_k)
//! G_a  = m_a lc_a + l_a Σ_{k>a} m_k                          (first moment about joint a)
//! ```
//!
//! In absolute angles the Christoffel form is `C^φ_ab = P_ab sin(φ_a − φ_b) φ̇_b` (zero on the
//! diagonal), and the relative-angle model is `M = Tᵀ M^φ T`, `C = Tᵀ C^φ T`, `g = Tᵀ g^φ` (a
//! constant linear change of coordinates keeps the Christoffel form, hence Property A.1).
//!
//! # The parameter vector Θ (canonical ordering for any n)
//! `n(n+1)/2` inertia entries, the upper triangle of P read row by row, then `n` first moments:
//!
//! ```text
//! Θ = [D_1, P_12, …, P_1n, D_2, P_23, …, D_n, G_1, …, G_n],   D_a = Σ_{k≥a} P_kk
//! ```
//!
//! `D_a` is the constant part of `M_aa`. For two links this is exactly the ordering of (2.37)
//! (Spong–Hutchinson–Vidyasagar; ERRATA items 1, 2, 7):
//! `[m1 lc1² + m2(l1² + lc2²) + I1 + I2, m2 l1 lc2, m2 lc2² + I2, m1 lc1 + m2 l1, m2 lc2]`,
//! with the gravity entries *not* multiplied by g (the regressor's gravity columns carry
//! `g cos φ_a`). Chapter 4 prints its gravity guesses multiplied by g: see
//! [`PlanarArm::theta_to_convention`].

use crate::error::ModelError;
use crate::linalg::MAX_DOF;
use crate::robot::{MatMut, Robot};

/// Physical data of one planar arm. Every field is in SI units.
///
/// ```
/// use netrobots_dynamics::{PlanarArm, PlanarArmParams, Robot};
/// let arm = PlanarArm::new(PlanarArmParams {
///     lengths_m: vec![1.0, 1.0],
///     masses_kg: vec![1.0, 1.0],
///     inertias_kgm2: vec![0.01, 0.01],
///     ..Default::default()
/// }).unwrap();
/// let mut theta = vec![0.0; arm.n_params()];
/// arm.params(&mut theta);
/// // Robot 4 of (2.37): Θ4 = [1.520, 0.500, 0.260, 1.500, 0.500].
/// assert!((theta[0] - 1.52).abs() < 1e-12 && (theta[3] - 1.5).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct PlanarArmParams {
    /// Link lengths, metres (> 0). Their number is the number of joints.
    pub lengths_m: Vec<f64>,
    /// Link masses, kg (> 0).
    pub masses_kg: Vec<f64>,
    /// Inertia of each link about its centre of mass, normal to the plane, kg·m² (≥ 0).
    pub inertias_kgm2: Vec<f64>,
    /// Distance of each centre of mass from the link's proximal joint along the link, metres.
    /// `None`: mid-link (`l/2`).
    pub com_m: Option<Vec<f64>>,
    /// Magnitude of gravity, m/s² (≥ 0; 0 for a horizontal arm). Default 9.8 (the dissertation's).
    pub gravity_mps2: f64,
    /// Direction of gravity in the plane (normalised here; must be non-zero). Default `[0, −1]`.
    pub gravity_direction: [f64; 2],
}

impl Default for PlanarArmParams {
    fn default() -> Self {
        Self {
            lengths_m: Vec::new(),
            masses_kg: Vec::new(),
            inertias_kgm2: Vec::new(),
            com_m: None,
            gravity_mps2: 9.8,
            gravity_direction: [0.0, -1.0],
        }
    }
}

/// How a chapter of the dissertation writes a planar arm's parameter vector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ThetaConvention {
    /// The canonical ordering (module docs); gravity entries are first moments (kg·m).
    Canonical,
    /// Chapter 4 (Section 4.5): the same ordering, gravity entries multiplied by `g` (N·m),
    /// ERRATA item 7.
    GravityTimesG,
}

/// An n-link planar revolute arm. See the module docs for the model and Θ.
#[derive(Debug, Clone)]
pub struct PlanarArm {
    params: PlanarArmParams,
    com: Vec<f64>,
    g: f64,
    dir: [f64; 2],
    /// P_ab, row-major upper triangle including the diagonal.
    p: Vec<f64>,
    /// First moments G_a.
    first_moment: Vec<f64>,
    /// `p` and `first_moment` again in fixed arrays when n ≤ 4 (zeros otherwise): the kernels
    /// compiled for those joint counts index them with constants, without bounds checks.
    p_small: [f64; 10],
    first_moment_small: [f64; 4],
}

fn check_finite_vec(field: &str, v: &[f64], n: usize) -> Result<(), ModelError> {
    if v.len() != n {
        return Err(ModelError::invalid(
            field,
            format!("{} entries", v.len()),
            format!("must have one entry per link ({n})"),
        ));
    }
    if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(ModelError::at(field, i, x, "must be finite"));
    }
    Ok(())
}

impl PlanarArm {
    /// Builds the arm, checking every field.
    pub fn new(params: PlanarArmParams) -> Result<Self, ModelError> {
        let n = params.lengths_m.len();
        if n == 0 || n > MAX_DOF {
            return Err(ModelError::invalid(
                "lengths",
                format!("{n} links"),
                format!("an arm needs 1 to {MAX_DOF} links"),
            ));
        }
        check_finite_vec("lengths", &params.lengths_m, n)?;
        check_finite_vec("masses", &params.masses_kg, n)?;
        check_finite_vec("inertias", &params.inertias_kgm2, n)?;
        for (field, v) in [
            ("lengths", &params.lengths_m),
            ("masses", &params.masses_kg),
        ] {
            if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| **x <= 0.0) {
                return Err(ModelError::at(field, i, x, "must be positive"));
            }
        }
        if let Some((i, x)) = params
            .inertias_kgm2
            .iter()
            .enumerate()
            .find(|(_, x)| **x < 0.0)
        {
            return Err(ModelError::at("inertias", i, x, "must be non-negative"));
        }
        let com = match &params.com_m {
            Some(c) => {
                check_finite_vec("com", c, n)?;
                c.clone()
            }
            None => params.lengths_m.iter().map(|l| 0.5 * l).collect(),
        };
        for a in 0..n {
            if params.masses_kg[a] * com[a] * com[a] + params.inertias_kgm2[a] <= 0.0 {
                return Err(ModelError::at(
                    "inertias",
                    a,
                    params.inertias_kgm2[a],
                    "a link whose centre of mass is on its joint needs a positive inertia",
                ));
            }
        }
        let g = params.gravity_mps2;
        if !g.is_finite() || g < 0.0 {
            return Err(ModelError::invalid(
                "gravity",
                g,
                "must be finite and non-negative",
            ));
        }
        let [dx, dy] = params.gravity_direction;
        let norm = dx.hypot(dy);
        if !norm.is_finite() || norm == 0.0 {
            return Err(ModelError::invalid(
                "gravity_direction",
                format!("[{dx}, {dy}]"),
                "must be a finite non-zero vector",
            ));
        }
        let (l, m, inertia) = (&params.lengths_m, &params.masses_kg, &params.inertias_kgm2);
        // Mass carried beyond link a: Σ_{k>a} m_k.
        let beyond = |a: usize| m[a + 1..].iter().sum::<f64>();
        let mut p = Vec::with_capacity(n * (n + 1) / 2);
        for a in 0..n {
            p.push(m[a] * com[a] * com[a] + inertia[a] + l[a] * l[a] * beyond(a));
            for b in a + 1..n {
                p.push(l[a] * (m[b] * com[b] + l[b] * beyond(b)));
            }
        }
        let first_moment: Vec<f64> = (0..n).map(|a| m[a] * com[a] + l[a] * beyond(a)).collect();
        let (mut p_small, mut first_moment_small) = ([0.0; 10], [0.0; 4]);
        if n <= 4 {
            p_small[..p.len()].copy_from_slice(&p);
            first_moment_small[..n].copy_from_slice(&first_moment);
        }
        Ok(Self {
            com,
            g,
            dir: [dx / norm, dy / norm],
            p,
            first_moment,
            p_small,
            first_moment_small,
            params,
        })
    }

    /// The physical data the arm was built from.
    pub fn physical(&self) -> &PlanarArmParams {
        &self.params
    }

    /// Centre-of-mass distances actually used (mid-link where none were given), metres.
    pub fn com_m(&self) -> &[f64] {
        &self.com
    }

    /// Index in Θ of the inertia entry (a, b), `a ≤ b`, 0-based (`D_a` when `a == b`).
    pub fn inertia_index(n: usize, a: usize, b: usize) -> usize {
        tri(n, a, b)
    }

    /// Index in Θ of the first moment `G_a`, 0-based.
    pub fn first_moment_index(n: usize, a: usize) -> usize {
        n * (n + 1) / 2 + a
    }

    /// Number of parameters for an `n`-link arm: `n + n(n−1)/2 + n`.
    pub fn param_count(n: usize) -> usize {
        n * (n + 1) / 2 + n
    }

    /// Converts a canonical Θ into a chapter's printed convention.
    pub fn theta_to_convention(&self, theta: &[f64], conv: ThetaConvention) -> Vec<f64> {
        let n = self.dof();
        let mut out = theta.to_vec();
        if conv == ThetaConvention::GravityTimesG {
            out[n * (n + 1) / 2..].iter_mut().for_each(|x| *x *= self.g);
        }
        out
    }

    /// Converts a Θ printed in a chapter's convention into the canonical one.
    pub fn theta_from_convention(&self, theta: &[f64], conv: ThetaConvention) -> Vec<f64> {
        let n = self.dof();
        let mut out = theta.to_vec();
        if conv == ThetaConvention::GravityTimesG {
            let g = if self.g > 0.0 { self.g } else { 1.0 };
            out[n * (n + 1) / 2..].iter_mut().for_each(|x| *x /= g);
        }
        out
    }

    /// Gravity's generalized force on absolute angle a per unit first moment:
    /// `∂/∂φ_a (−|g| u·e(φ_a)) = |g| (u_x sin φ_a − u_y cos φ_a)`.
    #[inline(always)]
    fn gravity_column(&self, c: f64, s: f64) -> f64 {
        self.g * (self.dir[0] * s - self.dir[1] * c)
    }

    /// Distance along link `j` of the chain to the point `at_m` on link `link`.
    #[inline(always)]
    fn reach(&self, j: usize, link: usize, at_m: f64) -> f64 {
        if j < link {
            self.params.lengths_m[j]
        } else {
            at_m
        }
    }

    fn check_point(&self, link: usize) {
        assert!(
            link < self.dof(),
            "link {link} out of range for a {}-link arm",
            self.dof()
        );
    }
}

/// The absolute angles of a configuration: `c_a = cos φ_a`, `s_a = sin φ_a` and the rates
/// `φ̇_a`, in stack arrays of capacity `N` (the first `n` entries used).
#[derive(Debug, Clone, Copy)]
struct Angles<const N: usize> {
    c: [f64; N],
    s: [f64; N],
    phid: [f64; N],
}

impl<const N: usize> Angles<N> {
    /// From `q` (and `q̇`, when given): `φ_a = q_1 + … + q_a`.
    #[inline(always)]
    fn of(n: usize, q: &[f64], qd: Option<&[f64]>) -> Self {
        let mut out = Self {
            c: [0.0; N],
            s: [0.0; N],
            phid: [0.0; N],
        };
        let mut phi = 0.0;
        for a in 0..n {
            phi += q[a];
            (out.s[a], out.c[a]) = crate::trig::sin_cos(phi);
        }
        if let Some(qd) = qd {
            out.phid = cumsum::<N>(qd, n);
        }
        out
    }

    /// [`Angles::of`] with each absolute angle's sine and cosine from `near` (its previous
    /// evaluation's base, [`crate::trig::NearAngle`]), one angle after the other.
    #[inline(always)]
    fn near(n: usize, q: &[f64], qd: &[f64], near: &mut [crate::trig::NearAngle]) -> Self {
        let mut out = Self {
            c: [0.0; N],
            s: [0.0; N],
            phid: cumsum::<N>(qd, n),
        };
        let mut phi = 0.0;
        for (a, base) in near[..n].iter_mut().enumerate() {
            phi += q[a];
            (out.s[a], out.c[a]) = base.sin_cos(phi);
        }
        out
    }

    /// [`Angles::near`] with the angles tested first: when every one is near its base, all of
    /// them turned in one branch-free pass (the same values).
    #[inline(always)]
    fn near_together(n: usize, q: &[f64], qd: &[f64], near: &mut [crate::trig::NearAngle]) -> Self {
        let (near, phi) = (&mut near[..n], cumsum::<N>(q, n));
        let mut d = [0.0; N];
        let mut all_near = true;
        for a in 0..n {
            d[a] = near[a].step(phi[a]);
            all_near &= d[a].abs() <= crate::trig::NEAR;
        }
        if !all_near {
            return Self::near(n, q, qd, near);
        }
        let mut out = Self {
            c: [0.0; N],
            s: [0.0; N],
            phid: cumsum::<N>(qd, n),
        };
        for (a, base) in near.iter().enumerate() {
            (out.s[a], out.c[a]) = base.turned(d[a]);
        }
        out
    }

    /// What [`PlanarArm`]'s `prepare` kept in the workspace.
    #[inline(always)]
    fn prepared(n: usize, ws: &crate::Workspace) -> Self {
        let p = &ws.point;
        let mut out = Self {
            c: [0.0; N],
            s: [0.0; N],
            phid: [0.0; N],
        };
        out.c[..n].copy_from_slice(&p[2 * n..3 * n]);
        out.s[..n].copy_from_slice(&p[3 * n..4 * n]);
        out.phid[..n].copy_from_slice(&p[4 * n..5 * n]);
        out
    }
}

/// Row-major upper-triangle index of (a, b), a ≤ b, in an n × n matrix.
#[inline(always)]
fn tri(n: usize, a: usize, b: usize) -> usize {
    let (a, b) = if a <= b { (a, b) } else { (b, a) };
    a * n - a * (a + 1) / 2 + b
}

#[inline(always)]
fn cumsum<const N: usize>(x: &[f64], n: usize) -> [f64; N] {
    let mut out = [0.0; N];
    let mut acc = 0.0;
    for i in 0..n {
        acc += x[i];
        out[i] = acc;
    }
    out
}

/// The two parts of the regressor's column `P_ab` (a < b) for `ν = T v`, `α = T a`: `on_a`
/// (the generalized force on absolute angle a per unit `P_ab`, entering the rows ≤ a) and
/// `on_b` (on angle b, entering the rows ≤ b): `cos(φ_a − φ_b) α_b + sin(φ_a − φ_b) φ̇_b ν_b` and
/// `cos(φ_a − φ_b) α_a − sin(φ_a − φ_b) φ̇_a ν_a`.
#[inline(always)]
fn pair_terms<const N: usize>(
    k: &Angles<N>,
    nu: &[f64; N],
    alpha: &[f64; N],
    ia: usize,
    ib: usize,
) -> (f64, f64) {
    let (c, s, phid) = (&k.c, &k.s, &k.phid);
    let cab = c[ia] * c[ib] + s[ia] * s[ib]; // cos(φ_a − φ_b)
    let sab = s[ia] * c[ib] - c[ia] * s[ib]; // sin(φ_a − φ_b)
    let on_a = cab * alpha[ib] + sab * phid[ib] * nu[ib];
    let on_b = cab * alpha[ia] - sab * phid[ia] * nu[ia];
    (on_a, on_b)
}

/// Where a kernel writes a matrix: a caller's view, or a column-major slice (the `*_at`
/// methods), without nalgebra's general-stride indexing in the hot loop.
trait Sink {
    fn get(&self, i: usize, j: usize) -> f64;
    fn set(&mut self, i: usize, j: usize, v: f64);
}

impl Sink for MatMut<'_> {
    #[inline(always)]
    fn get(&self, i: usize, j: usize) -> f64 {
        self[(i, j)]
    }
    #[inline(always)]
    fn set(&mut self, i: usize, j: usize, v: f64) {
        self[(i, j)] = v;
    }
}

/// A column-major matrix with `rows` rows in a slice.
struct ColMajor<'a> {
    data: &'a mut [f64],
    rows: usize,
}

impl<'a> ColMajor<'a> {
    /// The `rows × cols` matrix at the start of `data`: the slice is cut to its size once, so
    /// indexing with constant sizes needs no checks.
    #[inline(always)]
    fn new(data: &'a mut [f64], rows: usize, cols: usize) -> Self {
        Self {
            data: &mut data[..rows * cols],
            rows,
        }
    }
}

impl Sink for ColMajor<'_> {
    #[inline(always)]
    fn get(&self, i: usize, j: usize) -> f64 {
        self.data[i + j * self.rows]
    }
    #[inline(always)]
    fn set(&mut self, i: usize, j: usize, v: f64) {
        self.data[i + j * self.rows] = v;
    }
}

/// `out = Tᵀ A T` in place for T lower-triangular ones: `out_ij = Σ_{a≥i} Σ_{b≥j} A_ab`.
#[inline(always)]
fn suffix_sum_both(out: &mut impl Sink, n: usize) {
    for j in 0..n {
        for i in (0..n - 1).rev() {
            out.set(i, j, out.get(i, j) + out.get(i + 1, j));
        }
    }
    for i in 0..n {
        for j in (0..n - 1).rev() {
            out.set(i, j, out.get(i, j) + out.get(i, j + 1));
        }
    }
}

/// Calls a kernel with the arm's joint count `$k` and a stack-array capacity `$N`: for one to
/// four joints both are the same constant, so the kernel (inlined) is compiled for that exact
/// size, loops unrolled; larger arms use the capacity 16 or [`MAX_DOF`] with `$k` at run time.
macro_rules! by_size {
    ($n:expr, $N:ident, $k:ident => $call:expr) => {{
        match $n {
            1 => {
                const $N: usize = 1;
                let $k = 1;
                $call
            }
            2 => {
                const $N: usize = 2;
                let $k = 2;
                $call
            }
            3 => {
                const $N: usize = 3;
                let $k = 3;
                $call
            }
            4 => {
                const $N: usize = 4;
                let $k = 4;
                $call
            }
            n if n <= 16 => {
                const $N: usize = 16;
                let $k = n;
                $call
            }
            n => {
                const $N: usize = MAX_DOF;
                let $k = n;
                $call
            }
        }
    }};
}

/// The kernels, each written once for `n` joints (`n` a constant where [`by_size`] makes it
/// one) from the absolute angles.
impl PlanarArm {
    #[inline(always)]
    fn pij(&self, n: usize, a: usize, b: usize) -> f64 {
        if n <= 4 {
            self.p_small[tri(n, a, b)]
        } else {
            self.p[tri(n, a, b)]
        }
    }

    /// `G_a` (see `pij`).
    #[inline(always)]
    fn first_moment_of(&self, n: usize, a: usize) -> f64 {
        if n <= 4 {
            self.first_moment_small[a]
        } else {
            self.first_moment[a]
        }
    }

    /// `M = Tᵀ P̃ T` ([`PlanarArm::fill_p_cos`], then the suffix sums of `Tᵀ · T`).
    #[inline(always)]
    fn fill_mass<const N: usize>(&self, n: usize, k: &Angles<N>, out: &mut impl Sink) {
        self.fill_p_cos(n, k, out);
        suffix_sum_both(out, n);
    }

    /// `P̃ = P ∘ cos(φ_a − φ_b)`, the inertia in the absolute angles: `M = Tᵀ P̃ T` for `φ = T q`
    /// (T lower-triangular ones).
    #[inline(always)]
    fn fill_p_cos<const N: usize>(&self, n: usize, k: &Angles<N>, out: &mut impl Sink) {
        let (c, s) = (&k.c, &k.s);
        for a in 0..n {
            out.set(a, a, self.pij(n, a, a));
            for b in a + 1..n {
                // cos(φ_a − φ_b)
                let v = self.pij(n, a, b) * (c[a] * c[b] + s[a] * s[b]);
                out.set(a, b, v);
                out.set(b, a, v);
            }
        }
    }

    /// Forward dynamics in the absolute angles `φ = T q`: with `M = Tᵀ P̃ T` and the bias
    /// `C q̇ + g = Tᵀ w`, `w_a = Σ_b P_ab sin(φ_a − φ_b) φ̇_b² + |g| G_a (u_x sin φ_a − u_y cos φ_a)`
    /// (a vector, no C matrix), (A.1) is `P̃ φ̈ = T⁻ᵀ τ − w` with `(T⁻ᵀ τ)_a = τ_a − τ_{a+1}`:
    /// `P̃` into `m` (n × n scratch, then its Cholesky factor), the Cholesky solve for `φ̈`, then
    /// `q̈_a = φ̈_a − φ̈_{a−1}`. (The suffix sums that form `M` and `Tᵀ w` are not needed.)
    #[inline(always)]
    fn forward_dynamics_k<const N: usize>(
        &self,
        n: usize,
        k: &Angles<N>,
        tau: &[f64],
        m: &mut [f64],
        qdd: &mut [f64],
    ) {
        let (c, s, phid) = (&k.c, &k.s, &k.phid);
        self.fill_p_cos(n, k, &mut ColMajor::new(m, n, n));
        for a in 0..n {
            let mut w = self.first_moment_of(n, a) * self.gravity_column(c[a], s[a]);
            for b in 0..n {
                if b != a {
                    let sab = s[a] * c[b] - c[a] * s[b];
                    w += self.pij(n, a, b) * sab * phid[b] * phid[b];
                }
            }
            let next = if a + 1 < n { tau[a + 1] } else { 0.0 };
            qdd[a] = (tau[a] - next) - w;
        }
        if !crate::linalg::cholesky_solve_in_place(m, n, &mut qdd[..n]) {
            qdd[..n].fill(f64::NAN);
            return;
        }
        for a in (1..n).rev() {
            qdd[a] -= qdd[a - 1];
        }
    }

    #[inline(always)]
    fn coriolis_k<const N: usize>(&self, n: usize, k: &Angles<N>, out: &mut impl Sink) {
        let (c, s, phid) = (&k.c, &k.s, &k.phid);
        for a in 0..n {
            out.set(a, a, 0.0);
            for b in a + 1..n {
                // P_ab sin(φ_a − φ_b) φ̇_b and P_ba sin(φ_b − φ_a) φ̇_a
                let ps = self.pij(n, a, b) * (s[a] * c[b] - c[a] * s[b]);
                out.set(a, b, ps * phid[b]);
                out.set(b, a, -ps * phid[a]);
            }
        }
        suffix_sum_both(out, n);
    }

    #[inline(always)]
    fn gravity_k<const N: usize>(&self, n: usize, k: &Angles<N>, out: &mut [f64]) {
        let mut acc = 0.0;
        for a in (0..n).rev() {
            acc += self.first_moment_of(n, a) * self.gravity_column(k.c[a], k.s[a]);
            out[a] = acc;
        }
    }

    #[inline(always)]
    fn potential_energy_k<const N: usize>(&self, n: usize, k: &Angles<N>) -> f64 {
        -self.g
            * (0..n)
                .map(|a| self.first_moment_of(n, a) * (self.dir[0] * k.c[a] + self.dir[1] * k.s[a]))
                .sum::<f64>()
    }

    #[inline(always)]
    fn kinetic_energy_k<const N: usize>(&self, n: usize, k: &Angles<N>) -> f64 {
        let (c, s, w) = (&k.c, &k.s, &k.phid);
        let mut e = 0.0;
        for a in 0..n {
            e += 0.5 * self.pij(n, a, a) * w[a] * w[a];
            for b in a + 1..n {
                e += self.pij(n, a, b) * (c[a] * c[b] + s[a] * s[b]) * w[a] * w[b];
            }
        }
        e
    }

    /// `Y(q, q̇, v, a)` (n × p).
    #[inline(always)]
    fn regressor_k<const N: usize>(
        &self,
        n: usize,
        k: &Angles<N>,
        v: &[f64],
        a: &[f64],
        out: &mut impl Sink,
    ) {
        let (c, s) = (&k.c, &k.s);
        let nu = cumsum::<N>(v, n);
        let alpha = cumsum::<N>(a, n);
        let g0 = n * (n + 1) / 2;
        for col in 0..g0 + n {
            for i in 0..n {
                out.set(i, col, 0.0);
            }
        }
        // Y_iθ = Σ_{k≥i} ∂w_k/∂θ, w the generalized force on absolute angle k.
        for i in 0..n {
            // D_c: w_c gains D_c α_c, w_{c−1} loses D_c α_{c−1} (P_cc = D_c − D_{c+1}).
            for cc in i..n {
                out.set(i, tri(n, cc, cc), if cc == i { alpha[i] } else { a[cc] });
            }
        }
        for ia in 0..n {
            for ib in ia + 1..n {
                let (on_a, on_b) = pair_terms(k, &nu, &alpha, ia, ib);
                let col = tri(n, ia, ib);
                for i in 0..ib + 1 {
                    out.set(i, col, if i <= ia { on_a + on_b } else { on_b });
                }
            }
        }
        for ka in 0..n {
            let gc = self.gravity_column(c[ka], s[ka]);
            for i in 0..ka + 1 {
                out.set(i, g0 + ka, gc);
            }
        }
    }

    /// `det(J Jᵀ)` of the tip, its gradient (the arithmetic of
    /// [`Robot::det_jjt_gradient`], on the same Jacobians) and, when `rate` is given, the exact
    /// `d/dt ∇f`. With `A = J Jᵀ` and `J_i = ∂J/∂q_i`, `∂f/∂q_i = 2 Σ_rs adj(A)_rs (J_i Jᵀ)_sr`;
    /// for a 2 × 2 `A` the adjugate is linear, so `d/dt ∂f/∂q_i = 2 Σ_rs [adj(Ȧ)_rs (J_i Jᵀ)_sr +
    /// adj(A)_rs (J̇_i Jᵀ + J_i J̇ᵀ)_sr]` with `Ȧ = J̇ Jᵀ + J J̇ᵀ`, and column c of `J̇_i` is
    /// `d/dt (−Σ_{a≥max(c,i)} ρ_a e(φ_a)) = −Σ_{a≥max(c,i)} ρ_a φ̇_a e⊥(φ_a)`.
    #[inline(always)]
    fn det_jjt_terms_k<const N: usize>(
        &self,
        n: usize,
        k: &Angles<N>,
        grad: &mut [f64],
        rate: Option<&mut [f64]>,
    ) -> f64 {
        use crate::linalg::{adjugate_small, det_small, jjt_of};
        let (last, l) = (n - 1, self.params.lengths_m[n - 1]);
        let mut jac = [[0.0; 2]; N];
        let mut jac_dot = [[0.0; 2]; N];
        let mut part = [[0.0; 2]; N];
        let jj = &mut jac.as_flattened_mut()[..2 * n];
        self.point_jacobian_k(n, k, last, l, &mut ColMajor::new(jj, 2, n));
        let a = jjt_of(jj, 2);
        let f = det_small(&a, 2);
        let adj = adjugate_small(&a, 2);
        let jdf = &mut jac_dot.as_flattened_mut()[..2 * n];
        if rate.is_some() {
            self.point_jacobian_dot_k(n, k, last, l, &mut ColMajor::new(jdf, 2, n));
        }
        let (j, jd) = (&jac[..n], &jac_dot[..n]);
        for i in 0..n {
            let pf = &mut part.as_flattened_mut()[..2 * n];
            self.point_jacobian_partial_k(n, k, last, l, i, &mut ColMajor::new(pf, 2, n));
            let dj = &part[..n];
            // tr(adj Ji Jᵀ) = Σ_rs adj_rs Σ_k (Ji)_sk J_rk, as `det_jjt_gradient` sums it.
            let mut tr = 0.0;
            for r in 0..2 {
                for s in 0..2 {
                    let b = crate::linalg::sum(n, |c| dj[c][s] * j[c][r]);
                    tr += adj[r][s] * b;
                }
            }
            grad[i] = 2.0 * tr;
        }
        if let Some(rate) = rate {
            // Ȧ = J̇ Jᵀ + J J̇ᵀ and its adjugate (2 × 2: linear in Ȧ).
            let mut ad = [[0.0; 2]; 2];
            for r in 0..2 {
                for s in 0..2 {
                    ad[r][s] = crate::linalg::sum(n, |c| jd[c][r] * j[c][s] + j[c][r] * jd[c][s]);
                }
            }
            let adj_dot = [[ad[1][1], -ad[0][1]], [-ad[1][0], ad[0][0]]];
            for i in 0..n {
                // J_i and J̇_i column by column: suffix sums over a ≥ max(c, i).
                let (mut ji, mut jdi) = ([[0.0; 2]; N], [[0.0; 2]; N]);
                let (mut x, mut y, mut xd, mut yd) = (0.0, 0.0, 0.0, 0.0);
                for a in (0..n).rev() {
                    if a >= i {
                        let r = self.reach(a, last, l);
                        x -= r * k.c[a];
                        y -= r * k.s[a];
                        xd += r * k.phid[a] * k.s[a];
                        yd -= r * k.phid[a] * k.c[a];
                    }
                    ji[a] = [x, y];
                    jdi[a] = [xd, yd];
                }
                let mut total = 0.0;
                for r in 0..2 {
                    for s in 0..2 {
                        let (mut b, mut bd) = (0.0, 0.0);
                        for c in 0..n {
                            b += ji[c][s] * j[c][r];
                            bd += jdi[c][s] * j[c][r] + ji[c][s] * jd[c][r];
                        }
                        total += adj_dot[r][s] * b + adj[r][s] * bd;
                    }
                }
                rate[i] = 2.0 * total;
            }
        }
        f
    }

    /// Position of the point `at_m` along link `link`.
    #[inline(always)]
    fn point_k<const N: usize>(&self, k: &Angles<N>, link: usize, at_m: f64, out: &mut [f64]) {
        let (mut x, mut y) = (0.0, 0.0);
        for j in 0..link + 1 {
            let r = self.reach(j, link, at_m);
            x += r * k.c[j];
            y += r * k.s[j];
        }
        out[0] = x;
        out[1] = y;
    }

    /// The point's Jacobian (2 × n).
    #[inline(always)]
    fn point_jacobian_k<const N: usize>(
        &self,
        n: usize,
        k: &Angles<N>,
        link: usize,
        at_m: f64,
        out: &mut impl Sink,
    ) {
        for i in link + 1..n {
            out.set(0, i, 0.0);
            out.set(1, i, 0.0);
        }
        // Column i: Σ_{a=i..link} ρ_a e⊥(φ_a), e⊥ = (−sin, cos).
        let (mut x, mut y) = (0.0, 0.0);
        for i in (0..link + 1).rev() {
            let r = self.reach(i, link, at_m);
            x -= r * k.s[i];
            y += r * k.c[i];
            out.set(0, i, x);
            out.set(1, i, y);
        }
    }

    /// `J̇` of the point (2 × n): `d/dt e⊥(φ_a) = −e(φ_a) φ̇_a`.
    #[inline(always)]
    fn point_jacobian_dot_k<const N: usize>(
        &self,
        n: usize,
        k: &Angles<N>,
        link: usize,
        at_m: f64,
        out: &mut impl Sink,
    ) {
        for i in link + 1..n {
            out.set(0, i, 0.0);
            out.set(1, i, 0.0);
        }
        let (mut x, mut y) = (0.0, 0.0);
        for i in (0..link + 1).rev() {
            let r = self.reach(i, link, at_m);
            x -= r * k.c[i] * k.phid[i];
            y -= r * k.s[i] * k.phid[i];
            out.set(0, i, x);
            out.set(1, i, y);
        }
    }

    /// `∂J/∂q_joint` of the point (2 × n): column i is `−Σ_{a=max(i,joint)..link} ρ_a e(φ_a)`.
    #[inline(always)]
    fn point_jacobian_partial_k<const N: usize>(
        &self,
        n: usize,
        k: &Angles<N>,
        link: usize,
        at_m: f64,
        joint: usize,
        out: &mut impl Sink,
    ) {
        for i in link + 1..n {
            out.set(0, i, 0.0);
            out.set(1, i, 0.0);
        }
        let (mut x, mut y) = (0.0, 0.0);
        for a in (0..link + 1).rev() {
            let r = self.reach(a, link, at_m);
            if a >= joint {
                x -= r * k.c[a];
                y -= r * k.s[a];
            }
            out.set(0, a, x);
            out.set(1, a, y);
        }
    }
}

/// One configuration of a planar arm of exactly `N` joints, evaluated once: the cosines, sines
/// and rates of its absolute angles (what [`Robot::prepare`] keeps), in stack arrays. The
/// `*_of` methods of [`PlanarArm`] read it: the same kernels as the plain and the `*_at`
/// methods (so the same numbers, bit for bit), compiled for `N` joints, with no workspace, no
/// dispatch and their results returned in arrays. A controller that knows its arm's joint count
/// at compile time (one to four joints: `crates/teleop`) evaluates everything from one point.
///
/// ```
/// use netrobots_dynamics::{PlanarArm, PlanarArmParams, Robot};
/// let arm = PlanarArm::new(PlanarArmParams {
///     lengths_m: vec![1.0, 0.8],
///     masses_kg: vec![1.0, 0.5],
///     inertias_kgm2: vec![0.1, 0.05],
///     ..Default::default()
/// }).unwrap();
/// let (q, qd) = ([0.3, -0.4], [0.2, 0.1]);
/// let at = arm.point_of::<2>(&q, &qd);
/// let mut tip = [0.0; 2];
/// arm.tip(&q, &mut tip);
/// assert_eq!(arm.tip_of(&at), tip);
/// ```
#[derive(Debug, Clone, Copy)]
pub struct PlanarPoint<const N: usize>(Angles<N>);

impl PlanarArm {
    /// Panics unless the arm has `N` joints (a [`PlanarPoint`]'s size).
    #[inline(always)]
    fn check_size<const N: usize>(&self) {
        assert_eq!(
            self.dof(),
            N,
            "a PlanarPoint's size is the arm's joint count"
        );
    }

    /// The point `(q, q̇)` of an arm of `N` joints (panics unless `N == self.dof()`).
    #[inline(always)]
    pub fn point_of<const N: usize>(&self, q: &[f64], qd: &[f64]) -> PlanarPoint<N> {
        self.check_size::<N>();
        PlanarPoint(Angles::of(N, q, Some(qd)))
    }

    /// [`PlanarArm::point_of`] for a point near the last ones: the angles' sines and cosines
    /// by angle addition from `near`'s bases ([`crate::trig::NearAngle`], within ≈ 2 ulp of
    /// the direct values), one entry per joint (the first `N` of `near` are used) kept by the
    /// caller between evaluations.
    #[inline(always)]
    pub fn point_near<const N: usize>(
        &self,
        q: &[f64],
        qd: &[f64],
        near: &mut [crate::trig::NearAngle],
    ) -> PlanarPoint<N> {
        self.check_size::<N>();
        PlanarPoint(Angles::near(N, q, qd, near))
    }

    /// [`PlanarArm::point_near`] with every angle tested against its base first and, when all
    /// are near, turned in one pass without a branch between them: the same values (fewer
    /// instructions where the point's consumers are inlined with it, as in a network's fused
    /// right-hand side; more in Chapter 4's arm evaluation, which keeps `point_near`).
    #[inline(always)]
    pub fn point_near_together<const N: usize>(
        &self,
        q: &[f64],
        qd: &[f64],
        near: &mut [crate::trig::NearAngle],
    ) -> PlanarPoint<N> {
        self.check_size::<N>();
        PlanarPoint(Angles::near_together(N, q, qd, near))
    }

    /// The tip `X = h(q)` at `at` ([`Robot::tip`]).
    #[inline(always)]
    pub fn tip_of<const N: usize>(&self, at: &PlanarPoint<N>) -> [f64; 2] {
        let mut tip = [0.0; 2];
        self.point_k(&at.0, N - 1, self.params.lengths_m[N - 1], &mut tip);
        tip
    }

    /// The tip's Jacobian at `at`, column `i` in entry `i` ([`Robot::jacobian`]).
    #[inline(always)]
    pub fn jacobian_of<const N: usize>(&self, at: &PlanarPoint<N>) -> [[f64; 2]; N] {
        let mut jac = [[0.0; 2]; N];
        let out = &mut ColMajor::new(jac.as_flattened_mut(), 2, N);
        self.point_jacobian_k(N, &at.0, N - 1, self.params.lengths_m[N - 1], out);
        jac
    }

    /// `J̇` of the tip at `at`, column `i` in entry `i` ([`Robot::jacobian_dot`]).
    #[inline(always)]
    pub fn jacobian_dot_of<const N: usize>(&self, at: &PlanarPoint<N>) -> [[f64; 2]; N] {
        let mut jd = [[0.0; 2]; N];
        let out = &mut ColMajor::new(jd.as_flattened_mut(), 2, N);
        self.point_jacobian_dot_k(N, &at.0, N - 1, self.params.lengths_m[N - 1], out);
        jd
    }

    /// The regressor `Y(q, q̇, v, a)` at `at` into `out` (N × p, column-major;
    /// [`Robot::regressor`]).
    #[inline(always)]
    pub fn regressor_of<const N: usize>(
        &self,
        at: &PlanarPoint<N>,
        v: &[f64; N],
        a: &[f64; N],
        out: &mut [f64],
    ) {
        let out = &mut ColMajor::new(out, N, Self::param_count(N));
        self.regressor_k(N, &at.0, v, a, out)
    }

    /// `Y Θ` (returned) and `Yᵀ s` (into `ys`, p entries) for `Y = Y(q, q̇, v, a)` at `at`
    /// ([`PlanarArm::regressor_of`]) without forming `Y`: the products over its structurally
    /// non-zero entries alone (row i of `Y` is zero in the columns `D_c`, `G_c` with c < i and
    /// `P_ab` with b < i), each sum in the dense products' order (`(YΘ)_i` over Θ's columns from
    /// +0, `(Yᵀs)_c` over the rows from −0). The dropped terms are exact zeros, so for finite Θ
    /// and `s` the values are the dense products' (a zero's sign aside).
    #[inline(always)]
    pub fn regressor_products_of<const N: usize>(
        &self,
        at: &PlanarPoint<N>,
        v: &[f64; N],
        a: &[f64; N],
        theta: &[f64],
        s: &[f64; N],
        ys: &mut [f64],
    ) -> [f64; N] {
        let k = &at.0;
        let (c, sn) = (&k.c, &k.s);
        let (nu, alpha) = (cumsum::<N>(v, N), cumsum::<N>(a, N));
        let g0 = N * (N + 1) / 2;
        let (theta, ys) = (&theta[..g0 + N], &mut ys[..g0 + N]);
        // The entries of `regressor_k`: column P_ab is `on_a + on_b` in rows ≤ a, `on_b` in
        // rows a < i ≤ b; D_c is α_c in row c and a_c above it; G_c is g's column in rows ≤ c.
        let (mut both, mut on_b) = ([[0.0; N]; N], [[0.0; N]; N]);
        for ia in 0..N {
            for ib in ia + 1..N {
                let (oa, ob) = pair_terms(k, &nu, &alpha, ia, ib);
                both[ia][ib] = oa + ob;
                on_b[ia][ib] = ob;
            }
        }
        let gc: [f64; N] = std::array::from_fn(|ka| self.gravity_column(c[ka], sn[ka]));
        let entry = |i: usize, ia: usize, ib: usize| {
            if ia == ib {
                if ia == i { alpha[i] } else { a[ia] }
            } else if i <= ia {
                both[ia][ib]
            } else {
                on_b[ia][ib]
            }
        };
        let mut yt = [0.0; N];
        for (i, yt) in yt.iter_mut().enumerate() {
            let mut acc = 0.0;
            for ia in 0..N {
                for ib in ia.max(i)..N {
                    acc += entry(i, ia, ib) * theta[tri(N, ia, ib)];
                }
            }
            for ka in i..N {
                acc += gc[ka] * theta[g0 + ka];
            }
            *yt = acc;
        }
        for ia in 0..N {
            for ib in ia..N {
                ys[tri(N, ia, ib)] = crate::linalg::sum(ib + 1, |i| entry(i, ia, ib) * s[i]);
            }
        }
        for ka in 0..N {
            ys[g0 + ka] = crate::linalg::sum(ka + 1, |i| gc[ka] * s[i]);
        }
        yt
    }

    /// `q̈` of (A.1) under `tau` at `at` ([`Robot::forward_dynamics`]; NaN where `M` is not
    /// positive definite).
    #[inline(always)]
    pub fn forward_dynamics_of<const N: usize>(
        &self,
        at: &PlanarPoint<N>,
        tau: &[f64; N],
    ) -> [f64; N] {
        let mut m = [[0.0; N]; N];
        let mut qdd = [0.0; N];
        self.forward_dynamics_k(N, &at.0, tau, m.as_flattened_mut(), &mut qdd);
        qdd
    }

    /// The inertia matrix `M(q)` at `at` ([`Robot::mass_matrix`]; symmetric, entry `[c][r]` is
    /// row r, column c).
    #[inline(always)]
    pub fn mass_matrix_of<const N: usize>(&self, at: &PlanarPoint<N>) -> [[f64; N]; N] {
        let mut m = [[0.0; N]; N];
        self.fill_mass(N, &at.0, &mut ColMajor::new(m.as_flattened_mut(), N, N));
        m
    }

    /// `∇ det(J Jᵀ)` of the tip at `at` into `grad` (N entries) and, when `rate` is given, its
    /// exact time derivative into it; returns `det(J Jᵀ)` ([`Robot::det_jjt_gradient_at`]).
    #[inline(always)]
    pub fn det_jjt_gradient_of<const N: usize>(
        &self,
        at: &PlanarPoint<N>,
        grad: &mut [f64],
        rate: Option<&mut [f64]>,
    ) -> f64 {
        self.det_jjt_terms_k(N, &at.0, grad, rate)
    }
}

impl Robot for PlanarArm {
    fn name(&self) -> &'static str {
        "PlanarArm"
    }

    fn dof(&self) -> usize {
        self.params.lengths_m.len()
    }

    fn task_dim(&self) -> usize {
        2
    }

    fn link_length(&self, link: usize) -> f64 {
        self.params.lengths_m[link]
    }

    fn n_params(&self) -> usize {
        Self::param_count(self.dof())
    }

    fn param_names(&self) -> Vec<String> {
        let n = self.dof();
        let mut names = Vec::with_capacity(self.n_params());
        for a in 0..n {
            names.push(format!("D{}", a + 1));
            for b in a + 1..n {
                names.push(format!("P{}{}", a + 1, b + 1));
            }
        }
        names.extend((0..n).map(|a| format!("G{}", a + 1)));
        names
    }

    fn params(&self, theta: &mut [f64]) {
        let n = self.dof();
        for a in 0..n {
            for b in a..n {
                theta[tri(n, a, b)] = if a == b {
                    (a..n).map(|k| self.pij(n, k, k)).sum()
                } else {
                    self.pij(n, a, b)
                };
            }
        }
        theta[n * (n + 1) / 2..n * (n + 1) / 2 + n].copy_from_slice(&self.first_moment);
    }

    fn mass_matrix(&self, q: &[f64], mut out: MatMut<'_>) {
        by_size!(self.dof(), N, n => self.fill_mass(n, &Angles::<N>::of(n, q, None), &mut out))
    }

    fn coriolis(&self, q: &[f64], qd: &[f64], mut out: MatMut<'_>) {
        by_size!(self.dof(), N, n => self.coriolis_k(n, &Angles::<N>::of(n, q, Some(qd)), &mut out))
    }

    fn gravity(&self, q: &[f64], out: &mut [f64]) {
        by_size!(self.dof(), N, n => self.gravity_k(n, &Angles::<N>::of(n, q, None), out))
    }

    fn potential_energy(&self, q: &[f64]) -> f64 {
        by_size!(self.dof(), N, n => self.potential_energy_k(n, &Angles::<N>::of(n, q, None)))
    }

    fn kinetic_energy(&self, q: &[f64], qd: &[f64], _ws: &mut crate::Workspace) -> f64 {
        by_size!(self.dof(), N, n => self.kinetic_energy_k(n, &Angles::<N>::of(n, q, Some(qd))))
    }

    fn forward_dynamics(
        &self,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
        ws: &mut crate::Workspace,
        qdd: &mut [f64],
    ) {
        by_size!(self.dof(), N, n => {
            let k = Angles::<N>::of(n, q, Some(qd));
            self.forward_dynamics_k(n, &k, tau, ws.m.as_mut_slice(), qdd)
        })
    }

    fn regressor(&self, q: &[f64], qd: &[f64], v: &[f64], a: &[f64], mut out: MatMut<'_>) {
        by_size!(self.dof(), N, n => {
            self.regressor_k(n, &Angles::<N>::of(n, q, Some(qd)), v, a, &mut out)
        })
    }

    fn point(&self, q: &[f64], link: usize, at_m: f64, out: &mut [f64]) {
        self.check_point(link);
        by_size!(self.dof(), N, n => self.point_k(&Angles::<N>::of(n, q, None), link, at_m, out))
    }

    fn point_jacobian(&self, q: &[f64], link: usize, at_m: f64, mut out: MatMut<'_>) {
        self.check_point(link);
        by_size!(self.dof(), N, n => {
            self.point_jacobian_k(n, &Angles::<N>::of(n, q, None), link, at_m, &mut out)
        })
    }

    fn point_jacobian_dot(
        &self,
        q: &[f64],
        qd: &[f64],
        link: usize,
        at_m: f64,
        mut out: MatMut<'_>,
    ) {
        self.check_point(link);
        by_size!(self.dof(), N, n => {
            let k = Angles::<N>::of(n, q, Some(qd));
            self.point_jacobian_dot_k(n, &k, link, at_m, &mut out)
        })
    }

    fn point_jacobian_partial(
        &self,
        q: &[f64],
        link: usize,
        at_m: f64,
        joint: usize,
        mut out: MatMut<'_>,
    ) {
        self.check_point(link);
        by_size!(self.dof(), N, n => {
            let k = Angles::<N>::of(n, q, None);
            self.point_jacobian_partial_k(n, &k, link, at_m, joint, &mut out)
        })
    }

    /// Keeps `q`, `q̇` and the absolute angles' cosines, sines and rates (the values the plain
    /// methods compute on every call, computed the same way).
    fn prepare(&self, q: &[f64], qd: &[f64], ws: &mut crate::Workspace) {
        by_size!(self.dof(), N, n => {
            let k = Angles::<N>::near(n, q, qd, &mut ws.near);
            let p = &mut ws.point;
            p[..n].copy_from_slice(&q[..n]);
            p[n..2 * n].copy_from_slice(&qd[..n]);
            p[2 * n..3 * n].copy_from_slice(&k.c[..n]);
            p[3 * n..4 * n].copy_from_slice(&k.s[..n]);
            p[4 * n..5 * n].copy_from_slice(&k.phid[..n]);
        })
    }

    fn regressor_at(&self, ws: &crate::Workspace, v: &[f64], a: &[f64], out: &mut [f64]) {
        by_size!(self.dof(), N, n => {
            let k = Angles::<N>::prepared(n, ws);
            self.regressor_k(n, &k, v, a, &mut ColMajor::new(out, n, n * (n + 1) / 2 + n))
        })
    }

    fn forward_dynamics_at(&self, ws: &mut crate::Workspace, tau: &[f64], qdd: &mut [f64]) {
        by_size!(self.dof(), N, n => {
            let k = Angles::<N>::prepared(n, ws);
            self.forward_dynamics_k(n, &k, tau, ws.m.as_mut_slice(), qdd)
        })
    }

    fn mass_matrix_at(&self, ws: &crate::Workspace, out: &mut [f64]) {
        by_size!(self.dof(), N, n => {
            let k = Angles::<N>::prepared(n, ws);
            self.fill_mass(n, &k, &mut ColMajor::new(out, n, n))
        })
    }

    fn det_jjt_gradient_at(
        &self,
        ws: &mut crate::Workspace,
        grad: &mut [f64],
        rate: Option<&mut [f64]>,
    ) -> f64 {
        by_size!(self.dof(), N, n => {
            let k = Angles::<N>::prepared(n, ws);
            self.det_jjt_terms_k(n, &k, grad, rate)
        })
    }

    fn tip_kinematics_at(
        &self,
        ws: &crate::Workspace,
        tip: &mut [f64],
        jac: &mut [f64],
        jac_dot: Option<&mut [f64]>,
    ) {
        by_size!(self.dof(), N, n => {
            let k = Angles::<N>::prepared(n, ws);
            let (last, l) = (n - 1, self.params.lengths_m[n - 1]);
            self.point_k(&k, last, l, tip);
            self.point_jacobian_k(n, &k, last, l, &mut ColMajor::new(jac, 2, n));
            if let Some(jd) = jac_dot {
                self.point_jacobian_dot_k(n, &k, last, l, &mut ColMajor::new(jd, 2, n));
            }
        })
    }
}
