//! The compile-time-size planar API ([`PlanarPoint`] and the `PlanarArm::*_of` methods) for
//! arms of 1..4 links: the same numbers as the plain methods, bit for bit, and Property A.2,
//! `Y(q, q̇, v, a) Θ = M(q) a + C(q, q̇) v + g(q)`, on its own values; the structured products
//! `Y Θ`, `Yᵀ s` equal the dense ones.

mod common;

use nalgebra::DMatrix;
use netrobots_dynamics::planar::PlanarPoint;
use netrobots_dynamics::{Robot, Workspace};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

fn vec_of<const N: usize>(rng: &mut StdRng, scale: f64) -> [f64; N] {
    std::array::from_fn(|_| rng.random_range(-scale..scale))
}

fn check<const N: usize>(rng: &mut StdRng) {
    let arm = common::random_planar(N, rng);
    let p = arm.n_params();
    let mut theta = vec![0.0; p];
    arm.params(&mut theta);
    let mut ws = Workspace::new(&arm);
    for _ in 0..20 {
        let (q, qd) = (vec_of::<N>(rng, 3.0), vec_of::<N>(rng, 2.0));
        let (v, a, tau) = (
            vec_of::<N>(rng, 2.0),
            vec_of::<N>(rng, 2.0),
            vec_of::<N>(rng, 5.0),
        );
        let at: PlanarPoint<N> = arm.point_of(&q, &qd);

        let mut tip = [0.0; 2];
        arm.tip(&q, &mut tip);
        assert_eq!(arm.tip_of(&at), tip);
        let mut jac = DMatrix::zeros(2, N);
        arm.jacobian(&q, jac.as_view_mut());
        assert_eq!(arm.jacobian_of(&at).as_flattened(), jac.as_slice());
        arm.jacobian_dot(&q, &qd, jac.as_view_mut());
        assert_eq!(arm.jacobian_dot_of(&at).as_flattened(), jac.as_slice());

        let mut y = DMatrix::zeros(N, p);
        arm.regressor(&q, &qd, &v, &a, y.as_view_mut());
        let mut y_of = vec![0.0; N * p];
        arm.regressor_of(&at, &v, &a, &mut y_of);
        assert_eq!(y_of, y.as_slice());
        // Y Θ and Yᵀ s without forming Y: the dense products' values, bit for bit (Θ, s
        // random, so no exact zero hides a difference in the order of the sums).
        let (th, s) = (vec_of::<14>(rng, 4.0), vec_of::<N>(rng, 2.0));
        let mut ys = vec![0.0; p];
        let yt = arm.regressor_products_of(&at, &v, &a, &th[..p], &s, &mut ys);
        for i in 0..N {
            let mut dense = 0.0;
            for k in 0..p {
                dense += y_of[i + k * N] * th[k];
            }
            assert_eq!(yt[i].to_bits(), dense.to_bits(), "(Y Θ)_{i}");
        }
        for k in 0..p {
            let dense: f64 = (0..N).map(|i| y_of[i + k * N] * s[i]).sum();
            assert_eq!(ys[k], dense, "(Yᵀ s)_{k}");
        }

        let mut m = DMatrix::zeros(N, N);
        arm.mass_matrix(&q, m.as_view_mut());
        let m_of = arm.mass_matrix_of(&at);
        assert_eq!(m_of.as_flattened(), m.as_slice());

        let mut qdd = vec![0.0; N];
        arm.forward_dynamics(&q, &qd, &tau, &mut ws, &mut qdd);
        assert_eq!(
            arm.forward_dynamics_of(&at, &tau).as_slice(),
            qdd.as_slice()
        );

        // Property A.2 on the `_of` values: Y Θ = M a + C v + g.
        let (mut c, mut g) = (DMatrix::zeros(N, N), vec![0.0; N]);
        arm.coriolis(&q, &qd, c.as_view_mut());
        arm.gravity(&q, &mut g);
        for i in 0..N {
            let lhs: f64 = (0..p).map(|k| y_of[i + k * N] * theta[k]).sum();
            let rhs = (0..N)
                .map(|k| m_of[k][i] * a[k] + c[(i, k)] * v[k])
                .sum::<f64>()
                + g[i];
            assert!(
                (lhs - rhs).abs() <= 1e-11 * (1.0 + rhs.abs()),
                "{lhs} vs {rhs}"
            );
        }
    }
}

#[test]
fn sized_kernels_equal_the_plain_methods_and_satisfy_the_regressor_identity() {
    let mut rng = StdRng::seed_from_u64(15);
    check::<1>(&mut rng);
    check::<2>(&mut rng);
    check::<3>(&mut rng);
    check::<4>(&mut rng);
}

#[test]
#[should_panic(expected = "joint count")]
fn a_point_of_the_wrong_size_is_refused() {
    let mut rng = StdRng::seed_from_u64(1);
    let arm = common::random_planar(3, &mut rng);
    let _ = arm.point_of::<2>(&[0.0; 3], &[0.0; 3]);
}

/// Along a walk of points whose angles move by less than `trig::NEAR` most of the time and
/// sometimes beyond it (one joint, or all): the angles turned together give the values of the
/// angles turned one at a time, bit for bit, and both stay within a few ulps of the direct
/// evaluation (`point_of`).
fn near_together_walk<const N: usize>(rng: &mut StdRng) {
    let arm = common::random_planar(N, rng);
    let (mut one, mut together) = (
        [netrobots_dynamics::trig::NearAngle::new(); N],
        [netrobots_dynamics::trig::NearAngle::new(); N],
    );
    let mut q = vec_of::<N>(rng, 3.0);
    for k in 0..400 {
        let qd = vec_of::<N>(rng, 2.0);
        let far = match k % 50 {
            17 => Some(k % N),
            41 => None,
            _ => Some(N),
        };
        for (i, qi) in q.iter_mut().enumerate() {
            let big = far.is_none() || far == Some(i);
            *qi += rng.random_range(-1.0..1.0) * if big { 0.1 } else { 2e-3 };
        }
        let a = arm.point_near::<N>(&q, &qd, &mut one);
        let b = arm.point_near_together::<N>(&q, &qd, &mut together);
        let direct = arm.point_of::<N>(&q, &qd);
        let jac = |p: &PlanarPoint<N>| arm.jacobian_dot_of(p).as_flattened().to_vec();
        assert_eq!(jac(&a), jac(&b), "step {k}");
        assert_eq!(arm.tip_of(&a), arm.tip_of(&b), "step {k}");
        let scale: f64 = 1.0 + arm.physical().lengths_m.iter().sum::<f64>();
        for (x, y) in jac(&b).iter().zip(jac(&direct)) {
            assert!(
                (x - y).abs() <= 64.0 * f64::EPSILON * scale * scale,
                "step {k}"
            );
        }
    }
}

#[test]
fn angles_turned_together_equal_one_at_a_time() {
    let mut rng = StdRng::seed_from_u64(16);
    near_together_walk::<1>(&mut rng);
    near_together_walk::<2>(&mut rng);
    near_together_walk::<3>(&mut rng);
    near_together_walk::<4>(&mut rng);
}
