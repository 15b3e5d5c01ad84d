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
        let first_moment = (0..n).map(|a| m[a] * com[a] + l[a] * beyond(a)).collect();
        Ok(Self {
            com,
            g,
            dir: [dx / norm, dy / norm],
            p,
            first_moment,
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

    #[inline]
    fn pij(&self, a: usize, b: usize) -> f64 {
        self.p[tri(self.dof(), a, b)]
    }

    /// Cosines and sines of the absolute angles φ_a.
    #[inline]
    fn trig<const N: usize>(&self, q: &[f64]) -> ([f64; N], [f64; N]) {
        let mut c = [0.0; N];
        let mut s = [0.0; N];
        let mut phi = 0.0;
        for a in 0..self.dof() {
            phi += q[a];
            (s[a], c[a]) = phi.sin_cos();
        }
        (c, s)
    }

    /// Gravity's generalized force on absolute angle a per unit first moment:
    /// `∂/∂φ_a (−|g| u·e(φ_a)) = |g| (u_x sin φ_a − u_y cos φ_a)`.
    #[inline]
    fn gravity_column(&self, c: f64, s: f64) -> f64 {
        self.g * (self.dir[0] * s - self.dir[1] * c)
    }

    fn check_point(&self, link: usize) {
        assert!(
            link < self.dof(),
            "link {link} out of range for a {}-link arm",
            self.dof()
        );
    }
}

/// Row-major upper-triangle index of (a, b), a ≤ b, in an n × n matrix.
#[inline]
fn tri(n: usize, a: usize, b: usize) -> usize {
    let (a, b) = if a <= b { (a, b) } else { (b, a) };
    a * n - a * (a + 1) / 2 + b
}

#[inline]
fn cumsum<const N: usize>(x: &[f64], n: usize) -> [f64; N] {
    let mut out = [0.0; N];
    let mut acc = 0.0;
    for i in 0..n {
        acc += x[i];
        out[i] = acc;
    }
    out
}

/// `out = Tᵀ A T` in place for T lower-triangular ones: `out_ij = Σ_{a≥i} Σ_{b≥j} A_ab`.
fn suffix_sum_both(out: &mut MatMut<'_>, n: usize) {
    for j in 0..n {
        for i in (0..n - 1).rev() {
            out[(i, j)] += out[(i + 1, j)];
        }
    }
    for i in 0..n {
        for j in (0..n - 1).rev() {
            out[(i, j)] += out[(i, j + 1)];
        }
    }
}

/// Calls a size-specialised kernel with the smallest stack-array size that holds `n` joints.
macro_rules! by_size {
    ($n:expr, $N:ident => $call:expr) => {{
        let n = $n;
        if n <= 4 {
            const $N: usize = 4;
            $call
        } else if n <= 16 {
            const $N: usize = 16;
            $call
        } else {
            const $N: usize = MAX_DOF;
            $call
        }
    }};
}

/// Size-specialised kernels: per-joint scratch lives in `[f64; N]` on the stack, with `N` the
/// smallest of 4, 16 or [`MAX_DOF`] that fits, so small arms do not pay for `MAX_DOF`.
impl PlanarArm {
    fn mass_matrix_n<const N: usize>(&self, q: &[f64], out: MatMut<'_>) {
        let (c, s) = self.trig::<N>(q);
        self.fill_mass(&c, &s, out);
    }

    /// `M = Tᵀ (P ∘ cos(φ_a − φ_b)) T` from the absolute angles' cosines and sines.
    fn fill_mass(&self, c: &[f64], s: &[f64], mut out: MatMut<'_>) {
        let n = self.dof();
        for a in 0..n {
            out[(a, a)] = self.pij(a, a);
            for b in a + 1..n {
                // cos(φ_a − φ_b)
                let v = self.pij(a, b) * (c[a] * c[b] + s[a] * s[b]);
                out[(a, b)] = v;
                out[(b, a)] = v;
            }
        }
        suffix_sum_both(&mut out, n);
    }

    /// Forward dynamics with one evaluation of the angles: `M` into the workspace, the bias
    /// `C q̇ + g = Tᵀ w` with `w_a = Σ_b P_ab sin(φ_a − φ_b) φ̇_b² + |g| G_a (u_x sin φ_a −
    /// u_y cos φ_a)` as a vector (no C matrix), then the Cholesky solve.
    fn forward_dynamics_n<const N: usize>(
        &self,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
        ws: &mut crate::Workspace,
        qdd: &mut [f64],
    ) {
        let n = self.dof();
        let (c, s) = self.trig::<N>(q);
        let phid = cumsum::<N>(qd, n);
        self.fill_mass(&c, &s, ws.m.as_view_mut());
        let mut acc = 0.0;
        for a in (0..n).rev() {
            let mut w = self.first_moment[a] * self.gravity_column(c[a], s[a]);
            for b in 0..n {
                if b != a {
                    let sab = s[a] * c[b] - c[a] * s[b];
                    w += self.pij(a, b) * sab * phid[b] * phid[b];
                }
            }
            acc += w;
            qdd[a] = tau[a] - acc;
        }
        if !crate::linalg::cholesky_solve_in_place(ws.m.as_mut_slice(), n, &mut qdd[..n]) {
            qdd[..n].fill(f64::NAN);
        }
    }

    fn coriolis_n<const N: usize>(&self, q: &[f64], qd: &[f64], mut out: MatMut<'_>) {
        let n = self.dof();
        let (c, s) = self.trig::<N>(q);
        let phid = cumsum::<N>(qd, n);
        for a in 0..n {
            out[(a, a)] = 0.0;
            for b in a + 1..n {
                // P_ab sin(φ_a − φ_b) φ̇_b and P_ba sin(φ_b − φ_a) φ̇_a
                let ps = self.pij(a, b) * (s[a] * c[b] - c[a] * s[b]);
                out[(a, b)] = ps * phid[b];
                out[(b, a)] = -ps * phid[a];
            }
        }
        suffix_sum_both(&mut out, n);
    }

    fn gravity_n<const N: usize>(&self, q: &[f64], out: &mut [f64]) {
        let n = self.dof();
        let (c, s) = self.trig::<N>(q);
        let mut acc = 0.0;
        for a in (0..n).rev() {
            acc += self.first_moment[a] * self.gravity_column(c[a], s[a]);
            out[a] = acc;
        }
    }

    fn potential_energy_n<const N: usize>(&self, q: &[f64]) -> f64 {
        let (c, s) = self.trig::<N>(q);
        -self.g
            * (0..self.dof())
                .map(|a| self.first_moment[a] * (self.dir[0] * c[a] + self.dir[1] * s[a]))
                .sum::<f64>()
    }

    fn kinetic_energy_n<const N: usize>(
        &self,
        q: &[f64],
        qd: &[f64],
        _ws: &mut crate::Workspace,
    ) -> f64 {
        let n = self.dof();
        let (c, s) = self.trig::<N>(q);
        let w = cumsum::<N>(qd, n);
        let mut e = 0.0;
        for a in 0..n {
            e += 0.5 * self.pij(a, a) * w[a] * w[a];
            for b in a + 1..n {
                e += self.pij(a, b) * (c[a] * c[b] + s[a] * s[b]) * w[a] * w[b];
            }
        }
        e
    }

    fn regressor_n<const N: usize>(
        &self,
        q: &[f64],
        qd: &[f64],
        v: &[f64],
        a: &[f64],
        mut out: MatMut<'_>,
    ) {
        let n = self.dof();
        let (c, s) = self.trig::<N>(q);
        let phid = cumsum::<N>(qd, n);
        let nu = cumsum::<N>(v, n);
        let alpha = cumsum::<N>(a, n);
        out.fill(0.0);
        // Y_iθ = Σ_{k≥i} ∂w_k/∂θ, w the generalized force on absolute angle k.
        for i in 0..n {
            // D_c: w_c gains D_c α_c, w_{c−1} loses D_c α_{c−1} (P_cc = D_c − D_{c+1}).
            for cc in i..n {
                out[(i, tri(n, cc, cc))] = if cc == i { alpha[i] } else { a[cc] };
            }
        }
        for ia in 0..n {
            for ib in ia + 1..n {
                let cab = c[ia] * c[ib] + s[ia] * s[ib]; // cos(φ_a − φ_b)
                let sab = s[ia] * c[ib] - c[ia] * s[ib]; // sin(φ_a − φ_b)
                let on_a = cab * alpha[ib] + sab * phid[ib] * nu[ib];
                let on_b = cab * alpha[ia] - sab * phid[ia] * nu[ia];
                let col = tri(n, ia, ib);
                for i in 0..=ib {
                    out[(i, col)] = if i <= ia { on_a + on_b } else { on_b };
                }
            }
        }
        let g0 = n * (n + 1) / 2;
        for ka in 0..n {
            let gc = self.gravity_column(c[ka], s[ka]);
            for i in 0..=ka {
                out[(i, g0 + ka)] = gc;
            }
        }
    }

    fn point_n<const N: usize>(&self, q: &[f64], link: usize, at_m: f64, out: &mut [f64]) {
        self.check_point(link);
        let (c, s) = self.trig::<N>(q);
        let (mut x, mut y) = (0.0, 0.0);
        for j in 0..=link {
            let r = if j < link {
                self.params.lengths_m[j]
            } else {
                at_m
            };
            x += r * c[j];
            y += r * s[j];
        }
        out[0] = x;
        out[1] = y;
    }

    fn point_jacobian_n<const N: usize>(
        &self,
        q: &[f64],
        link: usize,
        at_m: f64,
        mut out: MatMut<'_>,
    ) {
        self.check_point(link);
        let (c, s) = self.trig::<N>(q);
        out.fill(0.0);
        // Column i: Σ_{a=i..link} ρ_a e⊥(φ_a), e⊥ = (−sin, cos).
        let (mut x, mut y) = (0.0, 0.0);
        for i in (0..=link).rev() {
            let r = if i < link {
                self.params.lengths_m[i]
            } else {
                at_m
            };
            x -= r * s[i];
            y += r * c[i];
            out[(0, i)] = x;
            out[(1, i)] = y;
        }
    }

    fn point_jacobian_dot_n<const N: usize>(
        &self,
        q: &[f64],
        qd: &[f64],
        link: usize,
        at_m: f64,
        mut out: MatMut<'_>,
    ) {
        self.check_point(link);
        let (c, s) = self.trig::<N>(q);
        let phid = cumsum::<N>(qd, self.dof());
        out.fill(0.0);
        // d/dt e⊥(φ_a) = −e(φ_a) φ̇_a.
        let (mut x, mut y) = (0.0, 0.0);
        for i in (0..=link).rev() {
            let r = if i < link {
                self.params.lengths_m[i]
            } else {
                at_m
            };
            x -= r * c[i] * phid[i];
            y -= r * s[i] * phid[i];
            out[(0, i)] = x;
            out[(1, i)] = y;
        }
    }

    fn point_jacobian_partial_n<const N: usize>(
        &self,
        q: &[f64],
        link: usize,
        at_m: f64,
        joint: usize,
        mut out: MatMut<'_>,
    ) {
        self.check_point(link);
        let (c, s) = self.trig::<N>(q);
        out.fill(0.0);
        // ∂/∂q_j of column i: −Σ_{a=max(i,j)..link} ρ_a e(φ_a).
        let (mut x, mut y) = (0.0, 0.0);
        for a in (0..=link).rev() {
            let r = if a < link {
                self.params.lengths_m[a]
            } else {
                at_m
            };
            if a >= joint {
                x -= r * c[a];
                y -= r * s[a];
            }
            out[(0, a)] = x;
            out[(1, a)] = y;
        }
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
                    (a..n).map(|k| self.pij(k, k)).sum()
                } else {
                    self.pij(a, b)
                };
            }
        }
        theta[n * (n + 1) / 2..n * (n + 1) / 2 + n].copy_from_slice(&self.first_moment);
    }

    fn mass_matrix(&self, q: &[f64], out: MatMut<'_>) {
        by_size!(self.dof(), N => self.mass_matrix_n::<N>(q, out))
    }

    fn coriolis(&self, q: &[f64], qd: &[f64], out: MatMut<'_>) {
        by_size!(self.dof(), N => self.coriolis_n::<N>(q, qd, out))
    }

    fn gravity(&self, q: &[f64], out: &mut [f64]) {
        by_size!(self.dof(), N => self.gravity_n::<N>(q, out))
    }

    fn potential_energy(&self, q: &[f64]) -> f64 {
        by_size!(self.dof(), N => self.potential_energy_n::<N>(q))
    }

    fn kinetic_energy(&self, q: &[f64], qd: &[f64], _ws: &mut crate::Workspace) -> f64 {
        by_size!(self.dof(), N => self.kinetic_energy_n::<N>(q, qd, _ws))
    }

    fn forward_dynamics(
        &self,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
        ws: &mut crate::Workspace,
        qdd: &mut [f64],
    ) {
        by_size!(self.dof(), N => self.forward_dynamics_n::<N>(q, qd, tau, ws, qdd))
    }

    fn regressor(&self, q: &[f64], qd: &[f64], v: &[f64], a: &[f64], out: MatMut<'_>) {
        by_size!(self.dof(), N => self.regressor_n::<N>(q, qd, v, a, out))
    }

    fn point(&self, q: &[f64], link: usize, at_m: f64, out: &mut [f64]) {
        by_size!(self.dof(), N => self.point_n::<N>(q, link, at_m, out))
    }

    fn point_jacobian(&self, q: &[f64], link: usize, at_m: f64, out: MatMut<'_>) {
        by_size!(self.dof(), N => self.point_jacobian_n::<N>(q, link, at_m, out))
    }

    fn point_jacobian_dot(&self, q: &[f64], qd: &[f64], link: usize, at_m: f64, out: MatMut<'_>) {
        by_size!(self.dof(), N => self.point_jacobian_dot_n::<N>(q, qd, link, at_m, out))
    }

    fn point_jacobian_partial(
        &self,
        q: &[f64],
        link: usize,
        at_m: f64,
        joint: usize,
        out: MatMut<'_>,
    ) {
        by_size!(self.dof(), N => self.point_jacobian_partial_n::<N>(q, link, at_m, joint, out))
    }
}
