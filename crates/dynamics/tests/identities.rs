//! Identities every [`Robot`] must satisfy, checked for planar arms of 1..6 links, the Omni and
//! the pose `(x, y, φ)` of 3- and 4-link arms ([`PlanarPose`]):
//! Property A.2 (`Y Θ = M a + C v + g`), Property A.1 (`Ṁ − 2C` skew-symmetric, `Ṁ` by central
//! differences), `g = ∂P/∂q`, `J`, `J̇`, `∂J/∂q` against differences of the forward kinematics,
//! the manipulability gradient against differences of `det(J Jᵀ)`, and energy conservation of
//! the unforced arm under a fine fixed-step RK4.

use nalgebra::{DMatrix, DVector};
use netrobots_dynamics::{
    Omni, OmniParams, PlanarArm, PlanarArmParams, PlanarPose, Robot, Workspace,
};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

fn random_arm(n: usize, rng: &mut StdRng) -> PlanarArm {
    let mut u = |lo: f64, hi: f64| rng.random_range(lo..hi);
    let lengths: Vec<f64> = (0..n).map(|_| u(0.3, 1.5)).collect();
    let com = lengths.iter().map(|l| l * 0.3 + 0.4 * l * 0.5).collect();
    PlanarArm::new(PlanarArmParams {
        masses_kg: (0..n).map(|_| u(0.2, 3.0)).collect(),
        inertias_kgm2: (0..n).map(|_| u(0.005, 0.3)).collect(),
        com_m: Some(com),
        lengths_m: lengths,
        gravity_mps2: 9.8,
        gravity_direction: [0.3, -1.0],
    })
    .unwrap()
}

fn models() -> Vec<Box<dyn Robot>> {
    let mut rng = StdRng::seed_from_u64(7);
    let mut v: Vec<Box<dyn Robot>> = (1..=6)
        .map(|n| Box::new(random_arm(n, &mut rng)) as Box<dyn Robot>)
        .collect();
    v.push(Box::new(Omni::new(OmniParams::default()).unwrap()));
    v.push(Box::new(Omni::new(OmniParams::appendix_b()).unwrap()));
    // The pose (x, y, φ) of planar arms of 3 and 4 links (issue 17 part 3).
    for n in [3, 4] {
        v.push(Box::new(PlanarPose::new(random_arm(n, &mut rng))));
    }
    v
}

fn rand_vec(n: usize, rng: &mut StdRng, scale: f64) -> Vec<f64> {
    (0..n).map(|_| rng.random_range(-scale..scale)).collect()
}

fn mat(r: usize, c: usize) -> DMatrix<f64> {
    DMatrix::zeros(r, c)
}

fn rel_err(a: &[f64], b: &[f64]) -> f64 {
    let num: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt();
    let den: f64 = b.iter().map(|y| y * y).sum::<f64>().sqrt().max(1e-300);
    num / den
}

#[test]
fn regressor_times_theta_is_inverse_dynamics() {
    let mut rng = StdRng::seed_from_u64(1);
    for robot in models() {
        let (n, p) = (robot.dof(), robot.n_params());
        let mut ws = Workspace::new(robot.as_ref());
        let mut theta = vec![0.0; p];
        robot.params(&mut theta);
        assert_eq!(robot.param_names().len(), p);
        for _ in 0..50 {
            let q = rand_vec(n, &mut rng, 3.0);
            let qd = rand_vec(n, &mut rng, 2.0);
            let v = rand_vec(n, &mut rng, 2.0);
            let a = rand_vec(n, &mut rng, 5.0);
            let mut y = mat(n, p);
            robot.regressor(&q, &qd, &v, &a, y.as_view_mut());
            let yt = &y * DVector::from_column_slice(&theta);
            let mut tau = vec![0.0; n];
            robot.inverse_dynamics(&q, &qd, &v, &a, &mut ws, &mut tau);
            let e = rel_err(yt.as_slice(), &tau);
            assert!(
                e < 1e-12,
                "{} n={n}: Y Θ vs M a + C v + g, relative error {e:e}",
                robot.name()
            );
        }
    }
}

#[test]
fn mdot_minus_2c_is_skew_symmetric() {
    let mut rng = StdRng::seed_from_u64(2);
    for robot in models() {
        let n = robot.dof();
        for _ in 0..20 {
            let q = rand_vec(n, &mut rng, 3.0);
            let qd = rand_vec(n, &mut rng, 2.0);
            let h = 1e-5;
            let (mut mp, mut mm, mut c) = (mat(n, n), mat(n, n), mat(n, n));
            let qp: Vec<f64> = q.iter().zip(&qd).map(|(x, v)| x + h * v).collect();
            let qm: Vec<f64> = q.iter().zip(&qd).map(|(x, v)| x - h * v).collect();
            robot.mass_matrix(&qp, mp.as_view_mut());
            robot.mass_matrix(&qm, mm.as_view_mut());
            robot.coriolis(&q, &qd, c.as_view_mut());
            let mdot = (mp - mm) / (2.0 * h);
            let s = &mdot - 2.0 * &c;
            let scale = mdot.norm().max(c.norm()).max(1e-12);
            let asym = (&s + s.transpose()).norm() / scale;
            assert!(
                asym < 1e-8,
                "{} n={n}: |S + Sᵀ|/|Ṁ| = {asym:e}",
                robot.name()
            );
            // Christoffel form also gives Ṁ = C + Cᵀ.
            let sym = (&mdot - (&c + c.transpose())).norm() / scale;
            assert!(sym < 1e-8, "{} n={n}: Ṁ vs C + Cᵀ: {sym:e}", robot.name());
        }
    }
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    let mut rng = StdRng::seed_from_u64(3);
    for robot in models() {
        let n = robot.dof();
        for _ in 0..20 {
            let q = rand_vec(n, &mut rng, 3.0);
            let mut m = mat(n, n);
            robot.mass_matrix(&q, m.as_view_mut());
            assert!((&m - m.transpose()).norm() < 1e-14 * m.norm());
            assert!(
                m.clone().cholesky().is_some(),
                "{}: M not positive definite",
                robot.name()
            );
        }
    }
}

#[test]
fn gravity_is_gradient_of_potential() {
    let mut rng = StdRng::seed_from_u64(4);
    for robot in models() {
        let n = robot.dof();
        for _ in 0..20 {
            let q = rand_vec(n, &mut rng, 3.0);
            let mut g = vec![0.0; n];
            robot.gravity(&q, &mut g);
            let h = 1e-6;
            let fd: Vec<f64> = (0..n)
                .map(|i| {
                    let (mut qp, mut qm) = (q.clone(), q.clone());
                    qp[i] += h;
                    qm[i] -= h;
                    (robot.potential_energy(&qp) - robot.potential_energy(&qm)) / (2.0 * h)
                })
                .collect();
            let scale = g.iter().map(|x| x.abs()).fold(1e-3, f64::max);
            for i in 0..n {
                assert!(
                    (g[i] - fd[i]).abs() < 1e-7 * scale,
                    "{} g[{i}]",
                    robot.name()
                );
            }
        }
    }
}

/// Central difference of `f` along a direction, 4th order.
fn diff4(f: impl Fn(f64) -> Vec<f64>, h: f64) -> Vec<f64> {
    let (a, b, c, d) = (f(-2.0 * h), f(-h), f(h), f(2.0 * h));
    (0..a.len())
        .map(|i| (a[i] - 8.0 * b[i] + 8.0 * c[i] - d[i]) / (12.0 * h))
        .collect()
}

#[test]
fn jacobians_match_differences_of_kinematics() {
    let mut rng = StdRng::seed_from_u64(5);
    for robot in models() {
        let (n, m) = (robot.dof(), robot.task_dim());
        for _ in 0..10 {
            let q = rand_vec(n, &mut rng, 3.0);
            let qd = rand_vec(n, &mut rng, 2.0);
            for link in 0..robot.n_links() {
                let at = robot.link_length(link) * rng.random_range(0.0..1.0);
                let point = |q: &[f64]| {
                    let mut x = vec![0.0; m];
                    robot.point(q, link, at, &mut x);
                    x
                };
                let jac = |q: &[f64]| {
                    let mut j = mat(m, n);
                    robot.point_jacobian(q, link, at, j.as_view_mut());
                    j
                };
                let j = jac(&q);
                let h = 1e-4;
                for i in 0..n {
                    let col = diff4(
                        |s| {
                            let mut qs = q.clone();
                            qs[i] += s;
                            point(&qs)
                        },
                        h,
                    );
                    for r in 0..m {
                        assert!(
                            (j[(r, i)] - col[r]).abs() < 1e-9,
                            "{} J link {link}",
                            robot.name()
                        );
                    }
                    // ∂J/∂q_i against differences of J.
                    let mut dj = mat(m, n);
                    robot.point_jacobian_partial(&q, link, at, i, dj.as_view_mut());
                    let fd = diff4(
                        |s| {
                            let mut qs = q.clone();
                            qs[i] += s;
                            jac(&qs).as_slice().to_vec()
                        },
                        h,
                    );
                    assert!(
                        rel_err(dj.as_slice(), &fd) < 1e-8 || fd.iter().all(|x| x.abs() < 1e-9)
                    );
                }
                // J̇ = d/dt J(q + t q̇).
                let mut jd = mat(m, n);
                robot.point_jacobian_dot(&q, &qd, link, at, jd.as_view_mut());
                let fd = diff4(
                    |s| {
                        let qs: Vec<f64> = q.iter().zip(&qd).map(|(x, v)| x + s * v).collect();
                        jac(&qs).as_slice().to_vec()
                    },
                    h,
                );
                for (k, (x, y)) in jd.as_slice().iter().zip(&fd).enumerate() {
                    assert!(
                        (x - y).abs() < 1e-8,
                        "{} J̇ link {link} entry {k}",
                        robot.name()
                    );
                }
            }
            // The tip is the end of the last link.
            let mut tip = vec![0.0; m];
            let mut end = vec![0.0; m];
            robot.tip(&q, &mut tip);
            let last = robot.n_links() - 1;
            robot.point(&q, last, robot.link_length(last), &mut end);
            assert_eq!(tip, end);
        }
    }
}

#[test]
fn manipulability_gradient_matches_differences() {
    let mut rng = StdRng::seed_from_u64(6);
    for robot in models() {
        let n = robot.dof();
        let mut ws = Workspace::new(robot.as_ref());
        for _ in 0..20 {
            let q = rand_vec(n, &mut rng, 3.0);
            let mut g = vec![0.0; n];
            let mut gw = vec![0.0; n];
            robot.det_jjt_gradient(&q, &mut ws, &mut g);
            robot.manipulability_gradient(&q, &mut ws, &mut gw);
            let w = robot.manipulability(&q, &mut ws);
            for i in 0..n {
                let f = |s: f64, ws: &mut Workspace| {
                    let mut qs = q.clone();
                    qs[i] += s;
                    (robot.det_jjt(&qs, ws), robot.manipulability(&qs, ws))
                };
                let h = 1e-5;
                let (a, b, c, d) = (
                    f(-2.0 * h, &mut ws),
                    f(-h, &mut ws),
                    f(h, &mut ws),
                    f(2.0 * h, &mut ws),
                );
                let fd = (a.0 - 8.0 * b.0 + 8.0 * c.0 - d.0) / (12.0 * h);
                let fdw = (a.1 - 8.0 * b.1 + 8.0 * c.1 - d.1) / (12.0 * h);
                let scale = g.iter().map(|x| x.abs()).fold(1e-6, f64::max);
                // plus the difference's rounding, ≈ 1.5 ε |det| / h = 3e-11 |det| (it shows
                // where the exact gradient vanishes: the pose's det(JJᵀ) ignores q_0)
                let rounding = 1e-10 * robot.det_jjt(&q, &mut ws).abs();
                assert!(
                    (g[i] - fd).abs() < 1e-7 * scale + rounding,
                    "{} ∂det/∂q[{i}]",
                    robot.name()
                );
                if w > 1e-3 {
                    let sw = gw.iter().map(|x| x.abs()).fold(1e-6, f64::max);
                    assert!(
                        (gw[i] - fdw).abs() < 1e-6 * sw,
                        "{} ∂w/∂q[{i}]",
                        robot.name()
                    );
                }
            }
        }
    }
}

#[test]
fn planar_manipulability_of_two_links_is_l1_l2_sin_q2() {
    // Yoshikawa's closed form for a two-link arm: w = l1 l2 |sin q2|.
    let arm = PlanarArm::new(PlanarArmParams {
        lengths_m: vec![1.3, 0.7],
        masses_kg: vec![1.0, 1.0],
        inertias_kgm2: vec![0.1, 0.1],
        ..Default::default()
    })
    .unwrap();
    let mut ws = Workspace::new(&arm);
    for q2 in [-2.0, -0.3, 0.0, 0.4, 1.57, 3.0] {
        let w = arm.manipulability(&[0.7, q2], &mut ws);
        assert!((w - 1.3 * 0.7 * f64::sin(q2).abs()).abs() < 1e-12);
    }
    // At the singularity w behaves like |sin q2|: the gradient must stay finite, and the smooth
    // gradient of det(J Jᵀ) = (l1 l2 sin q2)² vanishes there.
    let mut g = [f64::NAN; 2];
    arm.manipulability_gradient(&[0.3, 0.0], &mut ws, &mut g);
    assert!(
        g.iter().all(|x| x.is_finite()),
        "gradient at the singularity: {g:?}"
    );
    arm.det_jjt_gradient(&[0.3, 0.0], &mut ws, &mut g);
    assert!(
        g.iter().all(|x| x.abs() < 1e-14),
        "∂det/∂q at the singularity: {g:?}"
    );
}

/// Classic RK4 on the unforced arm `q̈ = M⁻¹(−C q̇ − g)`.
fn energy_drift(robot: &dyn Robot, q0: &[f64], qd0: &[f64], t_end: f64, dt: f64) -> f64 {
    let n = robot.dof();
    let mut ws = Workspace::new(robot);
    let zero = vec![0.0; n];
    let mut x: Vec<f64> = q0.iter().chain(qd0).copied().collect();
    let energy = |x: &[f64], ws: &mut Workspace| {
        robot.kinetic_energy(&x[..n], &x[n..], ws) + robot.potential_energy(&x[..n])
    };
    let f = |x: &[f64], ws: &mut Workspace, out: &mut [f64]| {
        out[..n].copy_from_slice(&x[n..]);
        let (_, acc) = out.split_at_mut(n);
        robot.forward_dynamics(&x[..n], &x[n..], &zero, ws, acc);
    };
    let e0 = energy(&x, &mut ws);
    let steps = (t_end / dt).round() as usize;
    let (mut k1, mut k2, mut k3, mut k4, mut tmp) = (
        vec![0.0; 2 * n],
        vec![0.0; 2 * n],
        vec![0.0; 2 * n],
        vec![0.0; 2 * n],
        vec![0.0; 2 * n],
    );
    let mut worst: f64 = 0.0;
    for _ in 0..steps {
        f(&x, &mut ws, &mut k1);
        for i in 0..2 * n {
            tmp[i] = x[i] + 0.5 * dt * k1[i];
        }
        f(&tmp, &mut ws, &mut k2);
        for i in 0..2 * n {
            tmp[i] = x[i] + 0.5 * dt * k2[i];
        }
        f(&tmp, &mut ws, &mut k3);
        for i in 0..2 * n {
            tmp[i] = x[i] + dt * k3[i];
        }
        f(&tmp, &mut ws, &mut k4);
        for i in 0..2 * n {
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        worst = worst.max((energy(&x, &mut ws) - e0).abs());
    }
    // Relative to the energy scale of the motion (kinetic + potential swing).
    let scale = robot.kinetic_energy(q0, qd0, &mut ws).abs() + e0.abs();
    worst / scale
}

#[test]
fn unforced_motion_conserves_energy() {
    let mut rng = StdRng::seed_from_u64(8);
    for robot in models().into_iter().filter(|r| r.dof() <= 4) {
        let n = robot.dof();
        let q0 = rand_vec(n, &mut rng, 1.5);
        let qd0 = rand_vec(n, &mut rng, 1.0);
        let drift = energy_drift(robot.as_ref(), &q0, &qd0, 10.0, 1e-4);
        assert!(
            drift < 1e-8,
            "{} n={n}: relative energy drift {drift:e} over 10 s",
            robot.name()
        );
    }
}

#[test]
fn forward_dynamics_inverts_inverse_dynamics() {
    // Models may override forward_dynamics with a fused kernel; it must agree with the
    // matrices: q̈ = M⁻¹ (τ − C q̇ − g) for τ = M a + C q̇ + g.
    let mut rng = StdRng::seed_from_u64(9);
    for robot in models() {
        let n = robot.dof();
        let mut ws = Workspace::new(robot.as_ref());
        for _ in 0..20 {
            let q = rand_vec(n, &mut rng, 3.0);
            let qd = rand_vec(n, &mut rng, 2.0);
            let a = rand_vec(n, &mut rng, 5.0);
            let mut tau = vec![0.0; n];
            robot.inverse_dynamics(&q, &qd, &qd, &a, &mut ws, &mut tau);
            let mut qdd = vec![0.0; n];
            robot.forward_dynamics(&q, &qd, &tau, &mut ws, &mut qdd);
            let e = rel_err(&qdd, &a);
            assert!(
                e < 1e-10,
                "{} n={n}: forward ∘ inverse dynamics, relative error {e:e}",
                robot.name()
            );
        }
    }
}
