//! ψ_s of (4.38)–(4.43) against central finite differences of the objectives, the hand value of
//! (4.43), and finiteness at d = r.

use netrobots_teleop::*;

mod common;
use common::slave_arm;

fn fd_check(tasks: Vec<WeightedSubTask>, q: &[f64], base: &[f64], tol: f64) {
    let arm = slave_arm();
    let mut set = SubTaskSet::new(&*arm, base, tasks, "slave").unwrap();
    let n = arm.dof();
    let mut psi = vec![0.0; n];
    set.psi(&*arm, q, &mut psi);
    let h = 1e-6;
    for j in 0..n {
        let mut qp = q.to_vec();
        let mut qm = q.to_vec();
        qp[j] += h;
        qm[j] -= h;
        let fd = -(set.objective(&*arm, &qp) - set.objective(&*arm, &qm)) / (2.0 * h);
        println!("  ψ[{j}] = {:+.9e}, −∂f/∂q (FD) = {fd:+.9e}", psi[j]);
        assert!(
            (psi[j] - fd).abs() <= tol * (1.0 + fd.abs()),
            "joint {j}: {} vs {fd}",
            psi[j]
        );
    }
}

#[test]
fn avoidance_coefficient_matches_hand_value_of_4_43() {
    // R = 0.7, r = 0.35, d = 0.5: 4 (R² − r²)(d² − R²)/(d² − r²)³ = −170.21507565 (by hand).
    let c = avoidance_coefficient(0.25, 0.7, 0.35);
    assert!((c + 170.215_075_65).abs() < 1e-6, "{c}");
    // (4.41): ((d² − R²)/(d² − r²))² = 3.54325260 at d = 0.5.
    assert!((avoidance_value(0.25, 0.7, 0.35) - 3.543_252_595).abs() < 1e-8);
    // Outside R and inside r: zero (4.43, first and fourth cases).
    assert_eq!(avoidance_coefficient(0.7f64.powi(2) + 1e-9, 0.7, 0.35), 0.0);
    assert_eq!(avoidance_coefficient(0.1, 0.7, 0.35), 0.0);
}

#[test]
fn avoidance_at_d_equal_r_is_finite() {
    let r2 = 0.35f64 * 0.35;
    for d2 in [
        r2,
        r2 * (1.0 + 1e-15),
        r2 * (1.0 + 1e-9),
        r2 * (1.0 - 1e-15),
    ] {
        let (f, c) = (
            avoidance_value(d2, 0.7, 0.35),
            avoidance_coefficient(d2, 0.7, 0.35),
        );
        println!("d² − r² = {:.3e}: f = {f:.3e}, c = {c:.3e}", d2 - r2);
        assert!(f.is_finite() && c.is_finite());
    }
    // A protected point exactly on the safe circle: ψ finite.
    let arm = slave_arm();
    let q = [0.4, 0.3, -0.2];
    let mut p = [0.0; 2];
    arm.point(&q, 0, arm.link_length(0), &mut p);
    let obstacle = Obstacle {
        center_m: vec![p[0] + 0.35, p[1]],
        avoid_radius_m: 0.7,
        safe_radius_m: 0.35,
    };
    let mut set = SubTaskSet::new(
        &*arm,
        &[0.0, 0.0],
        vec![WeightedSubTask::unit(SubTask::CollisionAvoidance {
            points: vec![ProtectedPoint {
                link: 0,
                at_m: arm.link_length(0),
            }],
            obstacles: vec![obstacle],
        })],
        "slave",
    )
    .unwrap();
    let mut psi = [0.0; 3];
    set.psi(&*arm, &q, &mut psi);
    assert!(psi.iter().all(|x| x.is_finite()), "{psi:?}");
    assert!(set.objective(&*arm, &q).is_finite());
}

#[test]
fn collision_avoidance_gradient_is_exact() {
    // Joints and a mid-link point against two obstacles, all inside R, with a shifted base.
    let q = [0.5, -0.3, 0.4];
    let arm = slave_arm();
    let base = [0.2, -0.1];
    let pts = vec![
        ProtectedPoint {
            link: 0,
            at_m: 1.08,
        },
        ProtectedPoint {
            link: 1,
            at_m: 0.98,
        },
        ProtectedPoint {
            link: 2,
            at_m: 0.47,
        },
    ];
    let mut obstacles = Vec::new();
    for p in &pts {
        let mut x = [0.0; 2];
        arm.point(&q, p.link, p.at_m, &mut x);
        obstacles.push(Obstacle {
            center_m: vec![base[0] + x[0] + 0.3, base[1] + x[1] + 0.25],
            avoid_radius_m: 0.7,
            safe_radius_m: 0.35,
        });
    }
    fd_check(
        vec![WeightedSubTask::unit(SubTask::CollisionAvoidance {
            points: pts,
            obstacles,
        })],
        &q,
        &base,
        1e-6,
    );
}

#[test]
fn joint_limit_gradient_is_exact_for_odd_and_even_subsets() {
    let q = [0.2, -0.3, 0.6];
    let lims = vec![
        JointLimit {
            joint: 0,
            min_rad: -0.5,
            max_rad: 0.5,
        },
        JointLimit {
            joint: 1,
            min_rad: -1.0,
            max_rad: 0.5,
        },
        JointLimit {
            joint: 2,
            min_rad: -1.5,
            max_rad: 1.2,
        },
    ];
    fd_check(
        vec![WeightedSubTask::unit(SubTask::JointLimits(
            lims[..2].to_vec(),
        ))],
        &q,
        &[0.0, 0.0],
        1e-7,
    );
    fd_check(
        vec![WeightedSubTask::unit(SubTask::JointLimits(lims.clone()))],
        &q,
        &[0.0, 0.0],
        1e-7,
    );
    // The even case equals the printed (4.40): −Π (1 − q/q_max)(q/q_min − 1).
    let arm = slave_arm();
    let mut set = SubTaskSet::new(
        &*arm,
        &[0.0, 0.0],
        vec![WeightedSubTask::unit(SubTask::JointLimits(
            lims[..2].to_vec(),
        ))],
        "s",
    )
    .unwrap();
    let printed =
        -((1.0 - 0.2 / 0.5) * (0.2 / -0.5 - 1.0)) * ((1.0 + 0.3 / 0.5) * (-0.3 / -1.0 - 1.0));
    assert!((set.objective(&*arm, &q) - printed).abs() < 1e-14);
    // Odd case: the minimum is inside the box (f < 0 at the centre, 0 on the boundary).
    let mut set3 = SubTaskSet::new(
        &*arm,
        &[0.0, 0.0],
        vec![WeightedSubTask::unit(SubTask::JointLimits(lims))],
        "s",
    )
    .unwrap();
    assert!(set3.objective(&*arm, &[0.0, 0.0, 0.0]) < 0.0);
    assert!(set3.objective(&*arm, &[0.5, 0.0, 0.0]).abs() < 1e-15);
}

#[test]
fn singularity_targets_and_weighted_sum_gradients_are_exact() {
    let q = [0.5, -0.3, 0.4];
    fd_check(
        vec![WeightedSubTask::unit(SubTask::SingularityAvoidance)],
        &q,
        &[0.0, 0.0],
        1e-7,
    );
    let targets = SubTask::JointTargets(vec![
        JointTarget {
            joint: 0,
            target_rad: 1.0,
            coefficient: 1.0,
        },
        JointTarget {
            joint: 2,
            target_rad: 0.5,
            coefficient: 1.0,
        },
    ]);
    // The text's example after (4.40): ψ = [−2(q1 − 1), 0, −2(q3 − 0.5)].
    let arm = slave_arm();
    let mut set = SubTaskSet::new(
        &*arm,
        &[0.0, 0.0],
        vec![WeightedSubTask::unit(targets.clone())],
        "s",
    )
    .unwrap();
    let mut psi = [0.0; 3];
    set.psi(&*arm, &q, &mut psi);
    assert_eq!(psi, [-2.0 * (0.5 - 1.0), 0.0, -2.0 * (0.4 - 0.5)]);
    let sum = vec![
        WeightedSubTask {
            weight: 0.7,
            task: SubTask::SingularityAvoidance,
        },
        WeightedSubTask {
            weight: 2.5,
            task: targets,
        },
        WeightedSubTask {
            weight: 1.3,
            task: SubTask::JointLimits(vec![JointLimit {
                joint: 1,
                min_rad: -1.0,
                max_rad: 0.5,
            }]),
        },
    ];
    fd_check(sum, &q, &[0.0, 0.0], 1e-7);
}

/// `ψ̇ = (∂ψ/∂q) q̇` of `psi_and_rate` against a Richardson-extrapolated central difference of
/// ψ along q̇ (error O(h⁴)), and its ψ equal to `psi`'s bit for bit.
fn rate_check(tasks: Vec<WeightedSubTask>, q: &[f64], qd: &[f64], base: &[f64], tol: f64) {
    let arm = slave_arm();
    let mut set = SubTaskSet::new(&*arm, base, tasks, "slave").unwrap();
    let n = arm.dof();
    let (mut psi, mut psid, mut plain) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    set.psi_and_rate(&*arm, q, qd, &mut psi, &mut psid);
    set.psi(&*arm, q, &mut plain);
    assert_eq!(psi, plain);
    let mut along = |h: f64| {
        let (mut p, mut m) = (vec![0.0; n], vec![0.0; n]);
        let qp: Vec<f64> = (0..n).map(|i| q[i] + h * qd[i]).collect();
        let qm: Vec<f64> = (0..n).map(|i| q[i] - h * qd[i]).collect();
        set.psi(&*arm, &qp, &mut p);
        set.psi(&*arm, &qm, &mut m);
        (0..n)
            .map(|i| (p[i] - m[i]) / (2.0 * h))
            .collect::<Vec<f64>>()
    };
    let (d1, d2) = (along(1e-4), along(2e-4));
    for i in 0..n {
        let fd = (4.0 * d1[i] - d2[i]) / 3.0;
        println!(
            "  ψ̇[{i}] = {:+.12e}, central difference = {fd:+.12e}",
            psid[i]
        );
        assert!(
            (psid[i] - fd).abs() <= tol * (1.0 + fd.abs()),
            "joint {i}: {} vs {fd}",
            psid[i]
        );
    }
}

#[test]
fn subtask_rates_are_exact_derivatives_along_qd() {
    let q = [0.5, -0.3, 0.4];
    let qd = [0.7, -1.1, 0.45];
    let lims = vec![
        JointLimit {
            joint: 0,
            min_rad: -0.8,
            max_rad: 0.9,
        },
        JointLimit {
            joint: 1,
            min_rad: -1.0,
            max_rad: 0.5,
        },
        JointLimit {
            joint: 2,
            min_rad: -1.5,
            max_rad: 1.2,
        },
    ];
    rate_check(
        vec![WeightedSubTask::unit(SubTask::JointLimits(lims.clone()))],
        &q,
        &qd,
        &[0.0, 0.0],
        1e-8,
    );
    rate_check(
        vec![WeightedSubTask::unit(SubTask::JointLimits(
            lims[1..].to_vec(),
        ))],
        &q,
        &qd,
        &[0.0, 0.0],
        1e-8,
    );
    let targets = SubTask::JointTargets(vec![JointTarget {
        joint: 1,
        target_rad: 0.2,
        coefficient: 1.5,
    }]);
    rate_check(
        vec![WeightedSubTask {
            weight: 2.5,
            task: targets,
        }],
        &q,
        &qd,
        &[0.0, 0.0],
        1e-9,
    );
    // Two points against two obstacles inside their avoidance distance, one near its safe
    // circle (where c varies fastest), with a shifted base.
    let arm = slave_arm();
    let base = [0.2, -0.1];
    let pts = vec![
        ProtectedPoint {
            link: 0,
            at_m: 1.08,
        },
        ProtectedPoint { link: 1, at_m: 0.5 },
    ];
    let mut obstacles = Vec::new();
    for (p, off) in pts.iter().zip([[0.3, 0.25], [0.0, 0.37]]) {
        let mut x = [0.0; 2];
        arm.point(&q, p.link, p.at_m, &mut x);
        obstacles.push(Obstacle {
            center_m: vec![base[0] + x[0] + off[0], base[1] + x[1] + off[1]],
            avoid_radius_m: 0.7,
            safe_radius_m: 0.35,
        });
    }
    rate_check(
        vec![WeightedSubTask {
            weight: 0.8,
            task: SubTask::CollisionAvoidance {
                points: pts,
                obstacles,
            },
        }],
        &q,
        &qd,
        &base,
        1e-7,
    );
    // Singularity avoidance, weighted (exact for a planar arm).
    rate_check(
        vec![WeightedSubTask {
            weight: 0.6,
            task: SubTask::SingularityAvoidance,
        }],
        &q,
        &qd,
        &[0.0, 0.0],
        1e-8,
    );
}

#[test]
fn avoidance_slope_is_the_derivative_of_the_coefficient() {
    let (big_r, r) = (0.7, 0.35);
    for d in [0.36, 0.4, 0.5, 0.65, 0.699] {
        let d2: f64 = d * d;
        let h = 1e-6 * d2;
        let fd = (avoidance_coefficient(d2 + h, big_r, r)
            - avoidance_coefficient(d2 - h, big_r, r))
            / (2.0 * h);
        let exact = avoidance_coefficient_slope(d2, big_r, r);
        assert!(
            (exact - fd).abs() <= 1e-6 * fd.abs(),
            "d = {d}: {exact} vs {fd}"
        );
    }
    assert_eq!(avoidance_coefficient_slope(0.8 * 0.8, big_r, r), 0.0);
    assert_eq!(avoidance_coefficient_slope(0.3 * 0.3, big_r, r), 0.0);
}
