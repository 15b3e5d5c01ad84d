//! The `ch4.*` presets of SCENARIOS.md (Section 4.5 data), read from their TOML files, each
//! claim shown quantitatively.
//! Truths come from the text (theorems, (4.36)) and hand-computed numbers, not from the code.
//! Horizons: damping 40 s, free motion 15 s, joint limits 20 s, obstacle 50 s, wall 45 s.

use nalgebra::{DMatrix, DVector};
use netrobots_teleop::*;

mod common;
use common::*;

fn all_finite(r: &TeleopResult) -> bool {
    [
        &r.q1, &r.q2, &r.qd1, &r.qd2, &r.x1, &r.x2, &r.tau1, &r.tau2, &r.f1, &r.f2, &r.e1, &r.e2,
    ]
    .iter()
    .all(|s| s.data.iter().all(|x| x.is_finite()))
        && r.storage
            .thm_4_1
            .iter()
            .chain(&r.storage.thm_4_2)
            .chain(&r.storage.thm_4_3)
            .all(|x| x.is_finite())
}

fn last(r: &TeleopResult) -> usize {
    r.t_secs.len() - 1
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The terms every storage derivative of Section 4.3 shares, at sample `i`, with their
/// absolute sum: `−Σ (k_r |r_i|² + s_iᵀ K_i s_i + ½ ė_iᵀ K_J ė_i)` (λ = 0.8, k_r = 8, K_i = 2 I,
/// K_J = 5 I), plus `r1ᵀF1 − r2ᵀF2 + 2 λ k_r (X1 − X2)ᵀ(Ẋ1 − Ẋ2)` when `with_forces`.
fn rate_4_15(r: &TeleopResult, i: usize, with_forces: bool) -> (f64, f64) {
    let (lam, kr, kj, k) = (0.8, 8.0, 5.0, 2.0);
    let mut sum = 0.0;
    let mut scale = 0.0;
    let r1: Vec<f64> = (0..2)
        .map(|c| -lam * r.e1.row(i)[c] + r.xd1.row(i)[c])
        .collect();
    let r2: Vec<f64> = (0..2)
        .map(|c| -lam * r.e2.row(i)[c] + r.xd2.row(i)[c])
        .collect();
    for (rr, s, ed) in [(&r1, &r.s1, &r.ed1), (&r2, &r.s2, &r.ed2)] {
        let d =
            kr * dot(rr, rr) + k * dot(s.row(i), s.row(i)) + 0.5 * kj * dot(ed.row(i), ed.row(i));
        sum -= d;
        scale += d;
    }
    if with_forces {
        let dx: Vec<f64> = (0..2).map(|c| r.x1.row(i)[c] - r.x2.row(i)[c]).collect();
        let dxd: Vec<f64> = (0..2).map(|c| r.xd1.row(i)[c] - r.xd2.row(i)[c]).collect();
        let terms = [
            dot(&r1, r.f1.row(i)),
            -dot(&r2, r.f2.row(i)),
            2.0 * lam * kr * dot(&dx, &dxd),
        ];
        for t in terms {
            sum += t;
            scale += t.abs();
        }
    }
    (sum, scale)
}

fn central_rate(v: &[f64], t: &[f64], i: usize) -> f64 {
    (v[i + 1] - v[i - 1]) / (t[i + 1] - t[i - 1])
}

/// ch4.teleop_damping with the printed adaptive data: e_i, ė_i → 0 and V(t) ≤ V(0) (Thm 4.2).
#[test]
fn damping_adaptive_tracks_and_storage_stays_below_initial() {
    let res = run(preset("ch4.teleop_damping", Uncertainty::Printed, 40.0)).unwrap();
    assert_eq!(res.status, Status::Finished);
    assert!(all_finite(&res));
    let n = last(&res);
    for (name, s) in [
        ("e1", &res.e1),
        ("e2", &res.e2),
        ("ed1", &res.ed1),
        ("ed2", &res.ed2),
    ] {
        let v = s.norm(n);
        println!("{name}(40) = {v:.3e}");
        assert!(v < 1e-3, "{name} = {v}");
    }
    assert!(res.e1.norm(0) > 2.0, "the arms start apart");
    let v = &res.storage.thm_4_2;
    let vmax = v.iter().cloned().fold(f64::MIN, f64::max);
    println!("V(0) = {:.6}, max V = {vmax:.6}, V(40) = {:.6}", v[0], v[n]);
    assert!(v.iter().all(|&x| x <= v[0] * (1.0 + 1e-9)));
    // dV/dt against (4.23) (F1 = −k_d Ẋ1 enters as r1ᵀF1), t in [1, 39] s.
    let mut worst: f64 = 0.0;
    for i in 1..n {
        if (1.0..=39.0).contains(&res.t_secs[i]) {
            let (pred, scale) = rate_4_15(&res, i, true);
            worst = worst.max((central_rate(v, &res.t_secs, i) - pred).abs() / scale.max(1e-6));
        }
    }
    println!("max relative mismatch of dV/dt and (4.23) on [1, 39] s: {worst:.3e}");
    assert!(worst < 1e-2);
    // Theorem 4.2's interval: Λ = 1.6196 (hand-computed) > 0.8 > k_d/(2 k_r) = 0.75.
    let g = res.gains.theorem_4_2.as_ref().unwrap();
    assert!(
        (g.lambda_upper - 1.619_591).abs() < 1e-5
            && (g.lambda_lower - 0.75).abs() < 1e-12
            && g.satisfied
    );
    assert!(res.warnings.is_empty(), "{:?}", res.warnings);
}

/// F1 = F2 = 0 (Theorem 4.1): V never increases, and its rate is the dissipation of (4.15),
/// `−Σ (k_r |r_i|² + s_iᵀ K_i s_i + ½ ė_iᵀ K_J ė_i)`.
#[test]
fn free_motion_storage_never_increases_and_dissipates_as_4_15() {
    let mut sc = preset("ch4.teleop_damping", Uncertainty::Printed, 15.0);
    sc.human = HumanModel::None;
    let res = run(sc).unwrap();
    assert_eq!(res.status, Status::Finished);
    let v = &res.storage.thm_4_1;
    let v0 = v[0];
    let worst_rise = v.windows(2).map(|w| w[1] - w[0]).fold(f64::MIN, f64::max);
    println!(
        "V(0) = {v0:.6}, V(15) = {:.6e}, largest step increase = {worst_rise:.3e}",
        v[last(&res)]
    );
    assert!(worst_rise <= 1e-9 * v0, "V rose by {worst_rise}");
    // dV/dt against (4.15) by central differences of the recorded V (Δ = 0.02 s), t in [1, 14].
    let mut worst: f64 = 0.0;
    for i in 1..last(&res) {
        if (1.0..=14.0).contains(&res.t_secs[i]) {
            let (pred, scale) = rate_4_15(&res, i, false);
            worst = worst.max((central_rate(v, &res.t_secs, i) - pred).abs() / scale.max(1e-3));
        }
    }
    println!("max relative mismatch of dV/dt and -(4.15) on [1, 14] s: {worst:.3e}");
    assert!(worst < 1e-2);
}

fn joint_range_after(res: &TeleopResult, j: usize, t0: f64) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for k in 0..res.t_secs.len() {
        if res.t_secs[k] >= t0 {
            lo = lo.min(res.q2.row(k)[j]);
            hi = hi.max(res.q2.row(k)[j]);
        }
    }
    (lo, hi)
}

/// ch4.teleop_joint_limits: q_21 ∈ [−0.5, 0.5], q_22 ∈ [−1, 0.5] after the transient (5 s),
/// tracking converges; and with a limit that the free run breaks (q_22 ≤ 0.2, one joint only)
/// the sub-task moves the joint inside while the run without it ends outside.
#[test]
fn joint_limits_hold_after_transient_and_tracking_converges() {
    let res = run(preset("ch4.teleop_joint_limits", Uncertainty::Known, 20.0)).unwrap();
    assert_eq!(res.status, Status::Finished);
    let n = last(&res);
    let (a0, b0) = joint_range_after(&res, 0, 5.0);
    let (a1, b1) = joint_range_after(&res, 1, 5.0);
    println!(
        "q21 in [{a0:.4}, {b0:.4}], q22 in [{a1:.4}, {b1:.4}] for t >= 5; |e1|,|e2|(20) = {:.2e}, {:.2e}",
        res.e1.norm(n),
        res.e2.norm(n)
    );
    assert!(a0 > -0.5 && b0 < 0.5 && a1 > -1.0 && b1 < 0.5);
    assert!(
        res.e1.norm(n) < 1e-3
            && res.e2.norm(n) < 1e-3
            && res.ed1.norm(n) < 1e-3
            && res.ed2.norm(n) < 1e-3
    );

    let tight = || {
        WeightedSubTask::unit(SubTask::JointLimits(vec![JointLimit {
            joint: 1,
            min_rad: -1.0,
            max_rad: 0.2,
        }]))
    };
    let mut sc = preset("ch4.teleop_damping", Uncertainty::Known, 20.0);
    sc.slave.subtasks = vec![tight()];
    let with = run(sc).unwrap();
    let without = run(preset("ch4.teleop_damping", Uncertainty::Known, 20.0)).unwrap();
    let (lo, hi) = joint_range_after(&with, 1, 5.0);
    let free_end = without.q2.row(last(&without))[1];
    println!(
        "q22 <= 0.2: with sub-task q22 in [{lo:.4}, {hi:.4}] (t >= 5), without it ends at {free_end:.4}"
    );
    assert!(lo > -1.0 && hi < 0.2);
    assert!(free_end > 0.2);
    assert!(with.e2.norm(last(&with)) < 1e-3);
}

/// The smallest clearance `d − r` of the protected points of `ch4.teleop_obstacle` from its
/// obstacle along a run, and when.
fn min_clearance(res: &TeleopResult) -> (f64, f64) {
    let sc = preset("ch4.teleop_obstacle", Uncertainty::Known, 1.0);
    let SubTask::CollisionAvoidance { points, obstacles } = &sc.slave.subtasks[0].task else {
        panic!("ch4.teleop_obstacle has its collision avoidance first")
    };
    let mut best = (f64::INFINITY, 0.0);
    for k in 0..res.t_secs.len() {
        let c = clearance(
            &*sc.slave.robot,
            &sc.slave.base_m,
            res.q2.row(k),
            points,
            obstacles,
        );
        if c < best.0 {
            best = (c, res.t_secs[k]);
        }
    }
    best
}

/// ch4.teleop_obstacle / _off: with (4.41)–(4.43) at the first two moving joints every protected
/// point stays farther than r; without, one enters; tracking kept in both.
#[test]
fn obstacle_avoidance_keeps_points_outside_r_and_without_one_enters() {
    // With the printed adaptive data too (tracking then sags once the human lets go at 45 s).
    {
        let unc = Uncertainty::Printed;
        let on = run(preset("ch4.teleop_obstacle", unc, 50.0)).unwrap();
        let off = run(preset("ch4.teleop_obstacle_off", unc, 50.0)).unwrap();
        let (c_on, c_off) = (min_clearance(&on).0, min_clearance(&off).0);
        println!("adaptive: min d - r on {c_on:.4} m, off {c_off:.4} m");
        assert!(c_on > 0.0 && c_off < 0.0);
        assert!(on.e1.norm(last(&on)) < 0.1 && on.e2.norm(last(&on)) < 0.1);
    }
    let on = run(preset("ch4.teleop_obstacle", Uncertainty::Known, 50.0)).unwrap();
    let off = run(preset("ch4.teleop_obstacle_off", Uncertainty::Known, 50.0)).unwrap();
    assert_eq!(on.status, Status::Finished);
    assert_eq!(off.status, Status::Finished);
    let (c_on, t_on) = min_clearance(&on);
    let (c_off, t_off) = min_clearance(&off);
    println!(
        "min d - r: avoidance on {c_on:.4} m (t = {t_on:.2}), off {c_off:.4} m (t = {t_off:.2})"
    );
    assert!(c_on > 0.0);
    assert!(on.min_clearance_m.iter().all(|&c| c > 0.0));
    assert!(c_off < 0.0);
    for res in [&on, &off] {
        let n = last(res);
        assert!(res.e1.norm(n) < 1e-3 && res.e2.norm(n) < 1e-3);
        let x1 = res.x1.row(n);
        assert!(
            (x1[0] + 0.6).abs() < 1e-2 && (x1[1] - 1.5).abs() < 1e-2,
            "master at {x1:?}"
        );
    }
}

/// ch4.teleop_wall: contact near t = 19 s, the master held back with the environment force
/// reflected as (4.36), bounded errors, and higher slave manipulability with (4.39).
#[test]
fn wall_contact_reflects_force_and_singularity_avoidance_raises_manipulability() {
    // ch4.teleop_wall has the singularity avoidance (4.39); the same run without it.
    let on = run(preset("ch4.teleop_wall", Uncertainty::Known, 45.0)).unwrap();
    let mut sc = preset("ch4.teleop_wall", Uncertainty::Known, 45.0);
    assert!(matches!(
        sc.slave.subtasks[..],
        [WeightedSubTask {
            task: SubTask::SingularityAvoidance,
            ..
        }]
    ));
    sc.slave.subtasks.clear();
    let off = run(sc).unwrap();
    assert_eq!(on.status, Status::Finished);
    assert_eq!(off.status, Status::Finished);
    assert!(all_finite(&on) && all_finite(&off));
    let contact = on
        .t_secs
        .iter()
        .zip(0..)
        .find(|(_, k)| on.x2.row(*k)[0] < 0.0)
        .map(|(t, _)| *t)
        .unwrap();
    println!("first contact at t = {contact:.2} s");
    assert!((18.0..=20.5).contains(&contact));
    // Held back: while the human pulls towards x = -0.5 (t in [22, 30)) the master stays short.
    let master = master_arm();
    let slave = slave_arm();
    let (lam, kr) = (0.8, 8.0);
    let k = on.t_secs.iter().position(|&t| t >= 29.0).unwrap();
    for i in 0..on.t_secs.len() {
        if (22.0..30.0).contains(&on.t_secs[i]) {
            assert!(on.x1.row(i)[0] > -0.42, "master at {:?}", on.x1.row(i));
            assert!(on.f1.row(i)[0] < -3.0 && on.f2.row(i)[0] < -2.0);
        }
    }
    // (4.36) at t = 29: F1 = −k_r λ (X2 − X1) + J1⁻ᵀ K1 s1, F2 = k_r λ (X1 − X2) − (J2ᵀ)⁺ K2 s2.
    let (x1, x2) = (
        DVector::from_row_slice(on.x1.row(k)),
        DVector::from_row_slice(on.x2.row(k)),
    );
    let mut j1 = DMatrix::zeros(2, 2);
    master.jacobian(on.q1.row(k), j1.as_view_mut());
    let mut j2 = DMatrix::zeros(2, 3);
    slave.jacobian(on.q2.row(k), j2.as_view_mut());
    let s1 = DVector::from_row_slice(on.s1.row(k));
    let s2 = DVector::from_row_slice(on.s2.row(k));
    let f1_pred = -(&x2 - &x1) * (kr * lam) + j1.transpose().try_inverse().unwrap() * (s1 * 2.0);
    let j2t_pinv = (&j2 * j2.transpose()).try_inverse().unwrap() * &j2;
    let f2_pred = (&x1 - &x2) * (kr * lam) - j2t_pinv * (s2 * 2.0);
    let (f1, f2) = (
        DVector::from_row_slice(on.f1.row(k)),
        DVector::from_row_slice(on.f2.row(k)),
    );
    println!(
        "t = 29: F1 = {:?} vs (4.36) {:?}; F2 = {:?} vs (4.36) {:?}; X1 = {:?}",
        f1.as_slice(),
        f1_pred.as_slice(),
        f2.as_slice(),
        f2_pred.as_slice(),
        x1.as_slice()
    );
    assert!((&f1 - &f1_pred).norm() < 0.02 * f1.norm());
    assert!((&f2 - &f2_pred).norm() < 0.02 * f2.norm());
    // Bounded errors, converging after the wall is left.
    let n = last(&on);
    let emax = (0..=n)
        .map(|i| on.e1.norm(i).max(on.e2.norm(i)))
        .fold(0.0, f64::max);
    println!(
        "max |e_i| = {emax:.3} (|e(0)| = {:.3}), |e1|(45) = {:.2e}",
        on.e1.norm(0),
        on.e1.norm(n)
    );
    assert!(emax <= on.e1.norm(0) * (1.0 + 1e-9));
    assert!(on.e1.norm(n) < 5e-3 && on.e2.norm(n) < 5e-3);
    // Manipulability: higher with (4.39), on average after t = 15 and at the end.
    let mean = |r: &TeleopResult| {
        let v: Vec<f64> = (0..r.t_secs.len())
            .filter(|&i| r.t_secs[i] >= 15.0)
            .map(|i| r.manipulability_slave[i])
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let (m_on, m_off) = (mean(&on), mean(&off));
    println!(
        "mean slave manipulability t >= 15: with (4.39) {m_on:.4}, without {m_off:.4}; at 45 s {:.4} vs {:.4}",
        on.manipulability_slave[n],
        off.manipulability_slave[last(&off)]
    );
    assert!(m_on > m_off + 0.05);
    assert!(on.manipulability_slave[n] > off.manipulability_slave[last(&off)] + 0.1);
    // Theorem 4.3's storage: its rate is (4.33), with the window integrals ∫_{t−T_i}^t |Ẋ_i|²
    // taken by the trapezoid rule on the recorded Ẋ_i (Δ = 0.02 s); away from the schedule's
    // force jumps at 15 s and 30 s. And it stays bounded.
    let v3 = &on.storage.thm_4_3;
    let ts = &on.t_secs;
    let window = |xd: &Series, i: usize, tau: f64| {
        let mut acc = 0.0;
        let mut k = i;
        while k > 0 && ts[k - 1] >= ts[i] - tau - 1e-9 {
            let (a, b) = (dot(xd.row(k), xd.row(k)), dot(xd.row(k - 1), xd.row(k - 1)));
            acc += 0.5 * (a + b) * (ts[k] - ts[k - 1]);
            k -= 1;
        }
        acc
    };
    let mut worst: f64 = 0.0;
    for i in 1..n {
        let t = ts[i];
        if t < 1.0 || (t - 15.0).abs() < 0.5 || (t - 30.0).abs() < 0.5 || t > 44.0 {
            continue;
        }
        let (mut pred, mut scale) = rate_4_15(&on, i, true);
        for (xd, tau) in [(&on.xd1, 0.3), (&on.xd2, 0.4)] {
            let a = lam * kr * tau * dot(xd.row(i), xd.row(i));
            let b = lam * kr * window(xd, i, tau);
            pred += a - b;
            scale += a + b;
        }
        worst = worst.max((central_rate(v3, ts, i) - pred).abs() / scale.max(1e-6));
    }
    let v3max = v3.iter().cloned().fold(f64::MIN, f64::max);
    println!(
        "Theorem 4.3 storage: V(0) = {:.4}, max {v3max:.4}, V(45) = {:.4e}; max relative mismatch with (4.33): {worst:.3e}",
        v3[0], v3[n]
    );
    assert!(worst < 2e-2);
    assert!(v3max <= v3[0] * (1.0 + 1e-9));
    // Theorem 4.3: k_r = 8 > 1/(2(1 − 0.8·0.7)) = 1.13636.
    let g = &on.gains.theorem_4_3;
    assert!(g.satisfied && (g.k_r_lower - 1.136_363_636).abs() < 1e-8);
}

/// Preset `name` read literally: the text gives no bases, so the master's is left out of the
/// document and stands at the origin with the slave's.
fn literal(name: &str, u: Uncertainty, t_final_secs: f64) -> TeleopScenario {
    let mut doc = document(name);
    set_uncertainty(&mut doc, u);
    doc["t_final"] = t_final_secs.into();
    doc["robots"][0]
        .as_object_mut()
        .expect("the master's table")
        .remove("base");
    let sc = scenario_of(&doc);
    assert_eq!(
        (&sc.master.base_m[..], &sc.slave.base_m[..]),
        (&[0.0, 0.0][..], &[0.0, 0.0][..])
    );
    sc
}

/// The literal data (both bases at the origin): detected and reported, never NaN.
#[test]
fn literal_bases_are_reported_as_driving_the_master_to_its_singularity() {
    // The obstacle preset: set-point [-0.3, 2] is 2.02 m away, the slave tip 2.90 m.
    let sc = literal("ch4.teleop_obstacle_off", Uncertainty::Printed, 30.0);
    let res = run(sc).unwrap();
    println!(
        "literal obstacle run: status {:?}, warnings {:#?}",
        res.status, res.warnings
    );
    assert!(all_finite(&res));
    assert!(
        res.warnings
            .iter()
            .any(|w| w.contains("set-point 0") && w.contains("singularity"))
    );
    assert!(
        res.warnings
            .iter()
            .any(|w| w.contains("slave's initial tip") && w.contains("beyond the master's reach"))
    );
    assert!(
        res.warnings
            .iter()
            .any(|w| w.starts_with("master near its kinematic singularity"))
    );
    let wmin = res
        .manipulability_master
        .iter()
        .cloned()
        .fold(f64::INFINITY, f64::min);
    println!("min master manipulability {wmin:.4}");
    assert!(wmin < 0.2);

    // A human who keeps pulling the master out of its reach: the run stops as Singular.
    let mut sc = literal("ch4.teleop_damping", Uncertainty::Known, 10.0);
    sc.human = HumanModel::NonPassive {
        k_f_n: vec![0.0, 300.0],
        k_h: 1.0,
    };
    sc.min_manipulability = 0.05;
    let res = run(sc).unwrap();
    println!("pulled out of reach: {:?}", res.status);
    match &res.status {
        Status::Diverged { t_secs, reason } => {
            assert!(
                reason.starts_with("master reached its kinematic singularity"),
                "{reason}"
            );
            // the manipulability at the stop is below the 0.05 threshold
            let w: f64 = reason
                .split("manipulability ")
                .nth(1)
                .and_then(|s| s.split(' ').next())
                .and_then(|s| s.parse().ok())
                .expect("the reason gives the manipulability");
            assert!(w < 0.05 && *t_secs > 0.0 && *t_secs < 10.0);
        }
        other => panic!("expected a master singularity, got {other:?}"),
    }
    assert!(all_finite(&res));
}

/// The base placement the `ch4.*` presets write (SCENARIOS.md, "Not given"; docs/scenario.md),
/// checked against its derivation. The text gives no bases. With both at the origin, the
/// slave's initial tip (2.96 m away) and the set-point [−0.3, 2] (2.02 m) lie outside the
/// master's reach L_11 + L_12 = 2.0 m, so the master is driven into its stretched-out
/// singularity within seconds (tested above). Resolution: one world frame, the slave's, with
/// the slave base at the origin (so the wall x = 0 and the obstacle X_o = [0.1, 0.9] are where
/// the text puts them relative to the slave) and the master base at [0.9, 0.6] m, every master
/// set-point of Section 4.5 taken in that frame. From there the master reaches every set-point
/// ([−0.3, 2] at 1.84 m, [−0.6, 1.5] at 1.75 m, [−0.5, 1.5] at 1.66 m, [0.5, 1] at 0.57 m) and
/// the slave's initial tips ([2.73, 1.16] at 1.92 m, [2.68, 1.24] at 1.90 m), all away from
/// the aligned (2.0 m) and folded (|L_11 − L_12| = 0.08 m) singular distances. Teleoperated
/// arms stand at different sites, so a base offset is only the map between the two workspaces.
#[test]
fn the_presets_master_base_reaches_every_set_point_and_the_slaves_initial_tip() {
    let (aligned, folded) = (1.04 + 0.96, 1.04 - 0.96);
    let dist = |a: &[f64], b: &[f64]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
    // (what, the point, its distance from the master base, from the origin)
    let mut checked = Vec::new();
    for (name, _) in PRESETS {
        let sc = preset(name, Uncertainty::Known, 1.0);
        assert_eq!(sc.master.base_m, [0.9, 0.6], "{name}");
        assert_eq!(sc.slave.base_m, [0.0, 0.0], "{name}");
        let (m, s) = (&sc.master, &sc.slave);
        assert!((m.robot.link_length(0) + m.robot.link_length(1) - aligned).abs() < 1e-12);
        let mut tip = vec![0.0; 2];
        s.robot.tip(&s.q0_rad, &mut tip);
        let mut points = vec![(format!("{name}: slave tip"), tip)];
        if let HumanModel::SpringDamper { schedule, .. } = &sc.human {
            for (k, sp) in schedule.iter().enumerate() {
                points.push((format!("{name}: set-point {k}"), sp.target_m.clone()));
            }
        }
        for (what, x) in points {
            let (d, d_literal) = (dist(&x, &m.base_m), dist(&x, &[0.0, 0.0]));
            println!(
                "{what} {x:.3?}: {d:.3} m from the master base, {d_literal:.3} m from the origin"
            );
            assert!(d > folded + 0.05 && d < aligned - 0.05, "{what}: {d}");
            checked.push((what, x, d, d_literal));
        }
    }
    // By hand: the tips of q_2(0) = [0.5, −0.3, 0.3] and [0.5, −0.3, 0.4] by the forward
    // kinematics of the 3-link slave, the distances from [0.9, 0.6].
    let by_hand: [([f64; 2], f64); 6] = [
        ([-0.3, 2.0], 1.844),
        ([-0.6, 1.5], 1.749),
        ([-0.5, 1.5], 1.664),
        ([0.5, 1.0], 0.566),
        ([2.733, 1.163], 1.918),
        ([2.684, 1.243], 1.896),
    ];
    for (x, d) in by_hand {
        assert!(
            checked
                .iter()
                .any(|(_, y, e, _)| dist(y, &x) < 1e-3 && (e - d).abs() < 1e-3),
            "{x:?} at {d} m"
        );
    }
    // The literal reading: every slave tip and the set-point [−0.3, 2] are out of reach.
    for (what, x, _, d_literal) in &checked {
        let out = what.ends_with("slave tip") || dist(x, &[-0.3, 2.0]) < 1e-12;
        assert_eq!(*d_literal > aligned, out, "{what}");
    }
}
