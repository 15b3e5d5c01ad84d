//! The pose task `(x, y, φ)` of a planar arm ([`PlanarPose`], issue 17 part 3) against truths
//! derived apart from it: `φ` is the sum of the joint angles and the position is the arm's own
//! (bit for bit); the second derivative of the pose along a smooth joint path, by differences,
//! is `J q̈ + J̇ q̇` (the `J̇` identity, the orientation row included: `φ̈ = Σ q̈`); and a 4-link
//! arm keeps a one-dimensional null space, `N = I − J⁺J` a rank-1 projector with `J N = 0`.
//! (The Jacobian, `J̇` and `∂J/∂q` against differences of the kinematics are checked with every
//! model in `identities.rs`.)

mod common;

use nalgebra::DMatrix;
use netrobots_dynamics::{PlanarPose, Robot, Workspace};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

fn rand_vec(n: usize, rng: &mut StdRng, scale: f64) -> Vec<f64> {
    (0..n).map(|_| rng.random_range(-scale..scale)).collect()
}

#[test]
fn the_orientation_is_the_sum_of_the_joint_angles_and_the_position_the_arms() {
    let mut rng = StdRng::seed_from_u64(31);
    for n in 1..=5 {
        let arm = common::random_planar(n, &mut rng);
        let pose = PlanarPose::new(arm.clone());
        assert_eq!(pose.task_dim(), 3);
        for _ in 0..20 {
            let q = rand_vec(n, &mut rng, 3.0);
            let (mut x, mut p) = (vec![0.0; 2], vec![0.0; 3]);
            arm.tip(&q, &mut x);
            pose.tip(&q, &mut p);
            assert_eq!(&p[..2], &x[..]);
            let phi: f64 = q.iter().sum();
            assert!((p[2] - phi).abs() <= 1e-15 * phi.abs().max(1.0));
            // the angle of link k's frame: the first k + 1 joints
            for link in 0..n {
                pose.point(&q, link, 0.3, &mut p);
                let want: f64 = q[..=link].iter().sum();
                assert!((p[2] - want).abs() <= 1e-15 * want.abs().max(1.0));
            }
            let (mut j2, mut j3) = (DMatrix::zeros(2, n), DMatrix::zeros(3, n));
            arm.jacobian(&q, j2.as_view_mut());
            pose.jacobian(&q, j3.as_view_mut());
            for c in 0..n {
                assert_eq!(
                    (j3[(0, c)], j3[(1, c)], j3[(2, c)]),
                    (j2[(0, c)], j2[(1, c)], 1.0)
                );
            }
        }
    }
}

#[test]
fn the_pose_accelerates_as_j_qdd_plus_jdot_qd() {
    // q(t) = q0 + v t + ½ a t² + w sin t: q̇(0) = v + w, q̈(0) = a. X(t) = h(q(t)) by a
    // five-point second difference at t = 0 (truncation O(h⁴), h = 1e-3).
    let mut rng = StdRng::seed_from_u64(32);
    for n in [2, 3, 4] {
        let pose = PlanarPose::new(common::random_planar(n, &mut rng));
        for _ in 0..10 {
            let (q0, v, a, w) = (
                rand_vec(n, &mut rng, 2.0),
                rand_vec(n, &mut rng, 1.5),
                rand_vec(n, &mut rng, 3.0),
                rand_vec(n, &mut rng, 0.5),
            );
            let x_at = |t: f64| {
                let q: Vec<f64> = (0..n)
                    .map(|i| q0[i] + v[i] * t + 0.5 * a[i] * t * t + w[i] * t.sin())
                    .collect();
                let mut x = vec![0.0; 3];
                pose.tip(&q, &mut x);
                x
            };
            let h = 1e-3;
            let (xm2, xm1, x0, xp1, xp2) =
                (x_at(-2.0 * h), x_at(-h), x_at(0.0), x_at(h), x_at(2.0 * h));
            let qd: Vec<f64> = (0..n).map(|i| v[i] + w[i]).collect();
            let (mut j, mut jd) = (DMatrix::zeros(3, n), DMatrix::zeros(3, n));
            pose.jacobian(&q0, j.as_view_mut());
            pose.jacobian_dot(&q0, &qd, jd.as_view_mut());
            for r in 0..3 {
                let fd = (-xm2[r] + 16.0 * xm1[r] - 30.0 * x0[r] + 16.0 * xp1[r] - xp2[r])
                    / (12.0 * h * h);
                let want: f64 = (0..n).map(|c| j[(r, c)] * a[c] + jd[(r, c)] * qd[c]).sum();
                assert!(
                    (fd - want).abs() < 1e-6 * want.abs().max(1.0),
                    "row {r}: {fd} vs {want}"
                );
                if r == 2 {
                    // φ̈ = Σ q̈: the orientation row's J̇ is zero
                    assert!((0..n).all(|c| jd[(2, c)] == 0.0));
                    assert!((fd - a.iter().sum::<f64>()).abs() < 1e-6);
                }
            }
        }
    }
}

#[test]
fn a_four_link_pose_leaves_a_one_dimensional_null_space() {
    let mut rng = StdRng::seed_from_u64(33);
    let pose = PlanarPose::new(common::random_planar(4, &mut rng));
    let mut ws = Workspace::new(&pose);
    for _ in 0..20 {
        let q = rand_vec(4, &mut rng, 3.0);
        let mut j = DMatrix::zeros(3, 4);
        pose.jacobian(&q, j.as_view_mut());
        if pose.manipulability(&q, &mut ws) < 1e-2 {
            continue;
        }
        let jp = j.transpose() * (&j * j.transpose()).try_inverse().unwrap();
        let nm = DMatrix::identity(4, 4) - &jp * &j;
        // a projector of rank 1: trace 1, N² = N, J N = 0
        assert!((nm.trace() - 1.0).abs() < 1e-12);
        assert!((&nm * &nm - &nm).amax() < 1e-12);
        assert!((&j * &nm).amax() < 1e-12);
        // its range: the joint motion that moves neither the tip nor its orientation, with
        // Σ q̇ = 0 (the orientation row)
        let col = nm.column(0).into_owned() + nm.column(1) + nm.column(2) + nm.column(3);
        assert!(col.sum().abs() < 1e-12);
    }
}
