//! The evaluation-point API ([`Robot::prepare`] and the `*_at` methods) against the plain
//! methods, for planar arms of 1..7 links (the exact-size kernels and the capacity path) and the
//! Omni (the provided versions) and the pose of a 4-link arm ([`PlanarPose`]): the same numbers,
//! bit for bit. And the exact rate of the
//! sub-task gradients, `d/dt ∇det(JJᵀ) = H(q) q̇` and `d/dt ∇w`, against a Richardson-extrapolated
//! central difference of the exact gradients along `q̇` (truncation `O(ε⁴)`).

use nalgebra::DMatrix;
mod common;

use netrobots_dynamics::{Omni, OmniParams, PlanarPose, Robot, Workspace};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

fn models(rng: &mut StdRng) -> Vec<Box<dyn Robot>> {
    let mut v: Vec<Box<dyn Robot>> = (1..=7)
        .map(|n| Box::new(common::random_planar(n, rng)) as Box<dyn Robot>)
        .collect();
    v.push(Box::new(Omni::new(OmniParams::default()).unwrap()));
    v.push(Box::new(PlanarPose::new(common::random_planar(4, rng))));
    v
}

/// Along a path of points as a step's stages make them (angles moving by up to 1/128 rad
/// between points), the prepared quantities stay within a few ulp of the plain methods' (the
/// angle additions of `trig::NearAngle`, at most two roundings, through the kernels' sums).
#[test]
fn prepared_quantities_near_the_last_points_are_within_ulps_of_the_plain_methods() {
    let mut rng = StdRng::seed_from_u64(12);
    for n in 1..=7 {
        let robot = common::random_planar(n, &mut rng);
        let p = robot.n_params();
        let mut ws = Workspace::new(&robot);
        let mut q = rand_vec(n, &mut rng, 3.0);
        for k in 0..400 {
            // small moves (each first one after a base is turned: every angle moves by less
            // than 1/128), now and then a jump (a new base)
            let size = if k % 50 == 49 {
                0.5
            } else {
                1.0 / (128.0 * n as f64)
            };
            for qi in q.iter_mut() {
                *qi += rng.random_range(-size..size);
            }
            let qd = rand_vec(n, &mut rng, 2.0);
            let (v, a, tau) = (
                rand_vec(n, &mut rng, 1.0),
                rand_vec(n, &mut rng, 1.0),
                rand_vec(n, &mut rng, 5.0),
            );
            robot.prepare(&q, &qd, &mut ws);
            // 64 ulp of the largest entry; q̈ solves M q̈ = τ − C q̇ − g, whose conditioning
            // (up to ~1e4 for these random arms of 6–7 links) multiplies the angles' ulps.
            let close_to = |a: &[f64], b: &[f64], what: &str, ulps: f64| {
                let scale = a.iter().fold(1.0_f64, |m, x| m.max(x.abs()));
                for (x, y) in a.iter().zip(b) {
                    let ok = (x - y).abs() <= ulps * f64::EPSILON * scale;
                    assert!(ok, "{what}, n = {n}: {x} vs {y}");
                }
            };
            let close = |a: &[f64], b: &[f64], what: &str| close_to(a, b, what, 64.0);
            let mut y_plain = DMatrix::zeros(n, p);
            robot.regressor(&q, &qd, &v, &a, y_plain.as_view_mut());
            let mut y_at = vec![0.0; n * p];
            robot.regressor_at(&ws, &v, &a, &mut y_at);
            close(y_plain.as_slice(), &y_at, "regressor");
            let mut ws2 = Workspace::new(&robot);
            let (mut qdd_plain, mut qdd_at) = (vec![0.0; n], vec![0.0; n]);
            robot.forward_dynamics(&q, &qd, &tau, &mut ws2, &mut qdd_plain);
            robot.forward_dynamics_at(&mut ws, &tau, &mut qdd_at);
            close_to(&qdd_plain, &qdd_at, "forward dynamics", 1e6);
            let (mut tip, mut tip_at) = (vec![0.0; 2], vec![0.0; 2]);
            robot.tip(&q, &mut tip);
            let mut j_at = vec![0.0; 2 * n];
            robot.tip_kinematics_at(&ws, &mut tip_at, &mut j_at, None);
            close(&tip, &tip_at, "tip");
        }
    }
}

fn rand_vec(n: usize, rng: &mut StdRng, scale: f64) -> Vec<f64> {
    (0..n).map(|_| rng.random_range(-scale..scale)).collect()
}

#[test]
fn prepared_quantities_equal_the_plain_methods_bit_for_bit() {
    let mut rng = StdRng::seed_from_u64(11);
    for robot in models(&mut rng) {
        let (n, m, p) = (robot.dof(), robot.task_dim(), robot.n_params());
        for _ in 0..20 {
            // A fresh workspace: the angles evaluated directly (near a previous point a planar
            // arm turns them by angle addition, the next test).
            let mut ws = Workspace::new(robot.as_ref());
            let (q, qd) = (rand_vec(n, &mut rng, 3.0), rand_vec(n, &mut rng, 2.0));
            let (v, a, tau) = (
                rand_vec(n, &mut rng, 1.0),
                rand_vec(n, &mut rng, 1.0),
                rand_vec(n, &mut rng, 5.0),
            );
            robot.prepare(&q, &qd, &mut ws);
            let name = format!("{} with {n} joints", robot.name());

            let mut y_plain = DMatrix::zeros(n, p);
            robot.regressor(&q, &qd, &v, &a, y_plain.as_view_mut());
            let mut y_at = vec![0.0; n * p];
            robot.regressor_at(&ws, &v, &a, &mut y_at);
            assert_eq!(y_plain.as_slice(), &y_at[..], "regressor, {name}");

            let mut m_plain = DMatrix::zeros(n, n);
            robot.mass_matrix(&q, m_plain.as_view_mut());
            let mut m_at = vec![0.0; n * n];
            robot.mass_matrix_at(&ws, &mut m_at);
            assert_eq!(m_plain.as_slice(), &m_at[..], "mass matrix, {name}");

            let mut ws2 = Workspace::new(robot.as_ref());
            let (mut qdd_plain, mut qdd_at) = (vec![0.0; n], vec![0.0; n]);
            robot.forward_dynamics(&q, &qd, &tau, &mut ws2, &mut qdd_plain);
            robot.forward_dynamics_at(&mut ws, &tau, &mut qdd_at);
            assert_eq!(qdd_plain, qdd_at, "forward dynamics, {name}");

            let (mut tip, mut j, mut jd) =
                (vec![0.0; m], DMatrix::zeros(m, n), DMatrix::zeros(m, n));
            robot.tip(&q, &mut tip);
            robot.jacobian(&q, j.as_view_mut());
            robot.jacobian_dot(&q, &qd, jd.as_view_mut());
            let (mut tip_at, mut j_at, mut jd_at) =
                (vec![0.0; m], vec![0.0; m * n], vec![0.0; m * n]);
            robot.tip_kinematics_at(&ws, &mut tip_at, &mut j_at, Some(&mut jd_at));
            assert_eq!(tip, tip_at, "tip, {name}");
            assert_eq!(j.as_slice(), &j_at[..], "jacobian, {name}");
            assert_eq!(jd.as_slice(), &jd_at[..], "jacobian_dot, {name}");

            let (mut g_plain, mut g_at) = (vec![0.0; n], vec![0.0; n]);
            robot.det_jjt_gradient(&q, &mut ws2, &mut g_plain);
            let f = robot.det_jjt_gradient_at(&mut ws, &mut g_at, None);
            assert_eq!(g_plain, g_at, "det_jjt gradient, {name}");
            assert_eq!(f, robot.det_jjt(&q, &mut ws2), "det_jjt, {name}");
            robot.manipulability_gradient(&q, &mut ws2, &mut g_plain);
            robot.manipulability_gradient_at(&mut ws, &mut g_at, None);
            assert_eq!(g_plain, g_at, "manipulability gradient, {name}");
        }
    }
}

/// `d/dt g(q + t q̇)` at t = 0 by Richardson extrapolation of central differences: error
/// `O(ε⁴)` from truncation, `O(u/ε)` from rounding.
fn rate_richardson(
    q: &[f64],
    qd: &[f64],
    eps: f64,
    g: &mut dyn FnMut(&[f64]) -> Vec<f64>,
) -> Vec<f64> {
    let mut central = |e: f64| {
        let at = |s: f64| q.iter().zip(qd).map(|(a, b)| a + s * b).collect::<Vec<_>>();
        let (plus, minus) = (g(&at(e)), g(&at(-e)));
        plus.iter()
            .zip(&minus)
            .map(|(a, b)| (a - b) / (2.0 * e))
            .collect::<Vec<_>>()
    };
    let (d1, d2) = (central(eps), central(eps / 2.0));
    d1.iter()
        .zip(&d2)
        .map(|(a, b)| (4.0 * b - a) / 3.0)
        .collect()
}

/// Each entry of `rate` within `tol` of `want`, relative to the largest of `want` and the
/// gradient `grad` (at least 1e-3).
fn assert_rate(rate: &[f64], want: &[f64], grad: &[f64], tol: f64, what: &str) {
    let scale = want
        .iter()
        .chain(grad)
        .fold(1e-3_f64, |a, b| a.max(b.abs()));
    for (i, (r, w)) in rate.iter().zip(want).enumerate() {
        assert!((r - w).abs() <= tol * scale, "{what}_{i} = {r} against {w}");
    }
}

#[test]
fn subtask_gradient_rates_match_differences_of_the_gradients() {
    let mut rng = StdRng::seed_from_u64(5);
    for robot in models(&mut rng) {
        let n = robot.dof();
        let mut ws = Workspace::new(robot.as_ref());
        let mut ws2 = Workspace::new(robot.as_ref());
        for _ in 0..20 {
            let (q, qd) = (rand_vec(n, &mut rng, 3.0), rand_vec(n, &mut rng, 2.0));
            robot.prepare(&q, &qd, &mut ws);
            let (mut grad, mut rate) = (vec![0.0; n], vec![0.0; n]);
            robot.det_jjt_gradient_at(&mut ws, &mut grad, Some(&mut rate));
            let want = rate_richardson(&q, &qd, 1e-3, &mut |q| {
                let mut g = vec![0.0; n];
                robot.det_jjt_gradient(q, &mut ws2, &mut g);
                g
            });
            // The pose's rate is the provided central difference of the exact gradient (step
            // 1e-6 rad): its rounding, u |terms| / 1e-6 with the adjugate's terms cancelling
            // to a hundredth of their size, reaches 2e-8 of the gradient.
            let tol = if robot.name() == "PlanarPose" {
                1e-7
            } else {
                1e-8
            };
            assert_rate(
                &rate,
                &want,
                &grad,
                tol,
                &format!("{} n={n}: d/dt ∂det/∂q", robot.name()),
            );
            // The manipulability, away from singular configurations.
            if robot.manipulability(&q, &mut ws2) < 0.05 {
                continue;
            }
            robot.manipulability_gradient_at(&mut ws, &mut grad, Some(&mut rate));
            let want = rate_richardson(&q, &qd, 1e-4, &mut |q| {
                let mut g = vec![0.0; n];
                robot.manipulability_gradient(q, &mut ws2, &mut g);
                g
            });
            assert_rate(
                &rate,
                &want,
                &grad,
                1e-6,
                &format!("{} n={n}: d/dt ∂w/∂q", robot.name()),
            );
        }
    }
}
