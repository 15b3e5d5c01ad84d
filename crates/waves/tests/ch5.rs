//! The `ch5.*` presets of SCENARIOS.md on the default Omni, read from their TOML files, each
//! checked against what Chapter 5 says it must show (truth from the theorems and (5.22), not
//! from this code): direct transmission diverges while scattering with the same gains
//! converges; the offset of (5.22); rate scaling stays bounded but does not regulate; position
//! feedback regulates with the chosen natural damping and diverges without it; the bounds and
//! round trips.

#![allow(clippy::needless_range_loop)]

use netrobots_waves::{Architecture, Bounds, SetpointResult, SetpointScenario, Status};

mod common;
use common::preset;

fn final_error(r: &SetpointResult, q_d: &[f64]) -> f64 {
    r.final_q()
        .iter()
        .zip(q_d)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

#[test]
fn direct_diverges_while_scattering_with_the_same_gains_converges() {
    let direct = preset("ch5.direct");
    let mut scat = preset("ch5.scattering");
    assert_eq!(direct.k1, scat.k1);
    assert_eq!(direct.k2, scat.k2);
    let rd = direct.run().unwrap();
    eprintln!("ch5.direct: {:?}", rd.status);
    let Status::Diverged { t_secs, .. } = rd.status else {
        panic!("direct transmission must diverge, got {:?}", rd.status)
    };
    assert!(t_secs < 5.0);
    // Theorem 5.1 converges, but slowly: the loop's lowest mode (period ≈ 2(2M/b + 2b/K2 + T))
    // decays with a time constant of several seconds, so the run is 50 s long.
    scat.t_final_secs = 50.0;
    scat.record_every = 100;
    let rs = scat.run().unwrap();
    let err = final_error(&rs, &scat.q_d.at(0.0));
    eprintln!(
        "ch5.scattering: {:?}, final |q - q_d| = {err:.3e}, after 20 s max error {:.3e}",
        rs.status,
        rs.max_error_after(&scat.q_d.at(0.0), 20.0)
    );
    assert_eq!(rs.status, Status::Finished);
    assert!(err < 1e-3, "{err}");
}

#[test]
fn initial_controller_offset_gives_the_final_q_of_5_22() {
    let mut s = preset("ch5.scattering");
    s.x_c0 = vec![0.1, -0.1, 0.2];
    s.t_final_secs = 80.0;
    s.record_every = 100;
    let r = s.run().unwrap();
    let want = r.bounds.predicted_final_q.clone().expect("constant delays");
    let off = r
        .bounds
        .predicted_final_offset
        .clone()
        .expect("constant delays");
    assert!((0..3).all(|i| (want[i] - s.q_d.at(0.0)[i] - off[i]).abs() < 1e-15));
    // (5.22): lim q = q(0) + q_d − x_c(0)
    for i in 0..3 {
        assert!((want[i] - (s.q0[i] + s.q_d.at(0.0)[i] - s.x_c0[i])).abs() < 1e-15);
    }
    let dev = r
        .final_q()
        .iter()
        .zip(&want)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    eprintln!(
        "(5.22): final q {:?}, predicted {want:?}, max deviation {dev:.3e}; x_c final {:?}",
        r.final_q(),
        r.row(&r.x_c, r.len() - 1)
    );
    assert_eq!(r.status, Status::Finished);
    assert!(dev < 1e-4, "{dev}");
    // and x_c -> q_d (Theorem 5.1, claim 2)
    let xc = r.row(&r.x_c, r.len() - 1);
    assert!(
        xc.iter()
            .zip(&s.q_d.at(0.0))
            .all(|(a, b)| (a - b).abs() < 1e-4)
    );
}

#[test]
fn rate_scaled_stays_bounded_but_misses_the_set_point_position_feedback_regulates() {
    let scaled = preset("ch5.scaled");
    let r = scaled.run().unwrap();
    assert_eq!(r.status, Status::Finished);
    let b = &r.bounds;
    // (5.24) for (5.40): max Ṫ = 0.1 · 2π/3, d_max = sqrt(1 − 0.2094) = 0.889 > 0.8.
    assert!((b.max_rate[0] - 0.2 * std::f64::consts::PI / 3.0).abs() < 1e-12);
    assert!((b.d_max_5_24[0] - 0.889).abs() < 1e-3 && b.d_satisfy_5_24 == Some(true));
    let max_dev = r.max_error_after(&scaled.q_d.at(0.0), 0.0);
    let err_scaled = final_error(&r, &scaled.q_d.at(0.0));

    let pf = preset("ch5.position_feedback");
    let rp = pf.run().unwrap();
    let err_pf = final_error(&rp, &pf.q_d.at(0.0));
    eprintln!(
        "ch5.scaled: final error {err_scaled:.3e} (max deviation {max_dev:.3}); \
         ch5.position_feedback (B_n = {:?}): final error {err_pf:.3e}",
        pf.b_n
    );
    assert!(max_dev < 1.0, "bounded");
    assert!(err_scaled > 1e-2 && err_scaled > 100.0 * err_pf);
    assert_eq!(rp.status, Status::Finished);
    assert!(err_pf < 1e-3);
}

#[test]
fn position_feedback_fast_regulates_with_the_chosen_natural_damping() {
    let mut s = preset("ch5.position_feedback_fast");
    s.t_final_secs = 30.0;
    let r = s.run().unwrap();
    let err = final_error(&r, &s.q_d.at(0.0));
    eprintln!(
        "ch5.position_feedback_fast (B_n = {:?}): {:?}, final error {err:.3e}, {} breaking points",
        s.b_n, r.status, r.breaking_points
    );
    assert_eq!(r.status, Status::Finished);
    assert!(err < 1e-3);
    // The chosen B_n is below what Corollary 5.1 asks: the bound is reported as violated.
    assert!(!r.bounds.violations.is_empty());
    assert!(r.bounds.b_n_min_cor_5_1[2] > s.b_n[2]);
}

#[test]
fn position_feedback_without_natural_damping_diverges() {
    for (name, preset_name) in [
        ("(5.40)", "ch5.position_feedback"),
        ("(5.41)", "ch5.position_feedback_fast"),
    ] {
        let mut s = preset(preset_name);
        s.b_n = vec![0.0; 3];
        s.t_final_secs = 20.0;
        let r = s.run().unwrap();
        eprintln!("position feedback, B_n = 0, {name}: {:?}", r.status);
        assert!(r.status.is_diverged(), "{name}: {:?}", r.status);
    }
}

#[test]
fn position_feedback_boundary_lies_between_20_and_30() {
    // The bisection of the `bn_scan` example puts it at ≈ 24 mN·m·s/rad for both delay sets.
    for (bn, stable) in [(20.0, false), (30.0, true)] {
        let mut s = preset("ch5.position_feedback_fast");
        s.b_n = vec![bn; 3];
        s.dt_secs = 2e-3;
        s.t_final_secs = 30.0;
        s.record_every = 5;
        let r = s.run().unwrap();
        let early = (0..r.len())
            .filter(|&i| r.t_secs[i] >= 5.0 && r.t_secs[i] < 15.0)
            .map(|i| (r.row(&r.q, i)[1] - s.q_d.at(0.0)[1]).abs())
            .fold(0.0, f64::max);
        let late = r.max_error_after(&s.q_d.at(0.0), 20.0);
        eprintln!(
            "(5.41), B_n = {bn}: {:?}, max error 5–15 s {early:.3e}, after 20 s {late:.3e}",
            r.status
        );
        assert_eq!(
            !r.status.is_diverged() && late < 0.5 * early,
            stable,
            "B_n = {bn}"
        );
    }
}

#[test]
fn theorem_5_3_within_its_bound_needs_no_natural_damping() {
    // K2 = 100 < K1 / T_M = 50 / 0.3 (and < 50 / 0.340, the round trip): B_n = 0 regulates.
    let mut s = preset("ch5.position_feedback");
    s.b_n = vec![0.0; 3];
    s.k2 = vec![100.0; 3];
    s.t_final_secs = 20.0;
    let r = s.run().unwrap();
    let err = final_error(&r, &s.q_d.at(0.0));
    eprintln!(
        "Theorem 5.3 with K2 = 100 < K1/T_M, B_n = 0: {:?}, final error {err:.3e}",
        r.status
    );
    assert!(r.bounds.violations.is_empty(), "{:?}", r.bounds.violations);
    assert_eq!(r.status, Status::Finished);
    assert!(err < 1e-3);
}

#[test]
fn bounds_and_round_trips() {
    let b = Bounds::of(&preset("ch5.position_feedback"));
    eprintln!("(5.40): {b:?}");
    assert!((b.t_m_secs - 0.3).abs() < 1e-9);
    assert!(
        (b.round_trip_secs - 0.340).abs() < 5e-4,
        "{}",
        b.round_trip_secs
    );
    // K2 < K1/T_M = 166.7 (Thm 5.3); (K1 + B_n)/T_M = 300 (Cor 5.1): joint 3's 370 breaks it.
    assert!((b.k2_max_thm_5_3[0] - 50.0 / 0.3).abs() < 1e-9);
    assert!((b.k2_max_cor_5_1[0] - 90.0 / 0.3).abs() < 1e-9);
    assert!((b.b_n_min_cor_5_1[2] - (370.0 * 0.3 - 50.0)).abs() < 1e-9);
    let f = Bounds::of(&preset("ch5.position_feedback_fast"));
    eprintln!(
        "(5.41): T_M {}, round trip {}",
        f.t_m_secs, f.round_trip_secs
    );
    assert!((f.t_m_secs - 0.47).abs() < 1e-6);
    assert!(
        (f.round_trip_secs - 0.639).abs() < 5e-4,
        "{}",
        f.round_trip_secs
    );
    assert!((f.max_rate[1] - 0.19 * 5.0 * std::f64::consts::PI / 3.0).abs() < 1e-12);
    assert!(f.max_rate[1] > 0.994 && f.max_rate[1] < 0.995);
    let scattering = preset("ch5.scattering");
    let c = Bounds::of(&scattering);
    assert!((c.round_trip_secs - 0.5).abs() < 1e-12 && c.k1_equals_b);
    // x_c(0) = q(0): (5.22) predicts q → q_d.
    assert_eq!(scattering.x_c0, scattering.q0);
    assert_eq!(c.predicted_final_q, Some(scattering.q_d.at(0.0)));
    assert!(c.violations.is_empty());
}

#[test]
fn architectures_are_named() {
    assert_eq!(Architecture::PositionFeedback.name(), "position_feedback");
    assert!(!Architecture::Direct.uses_waves());
    let s: SetpointScenario = preset("ch5.direct");
    assert_eq!(s.architecture, Architecture::Direct);
}

/// The continuous position-feedback loop to a set point runs as its own compiled system
/// (`WaveSystem<_, PLAIN>`, no option tested per evaluation); a zero external torque sends the
/// same scenario through the general one (`τ_e = 0` adds zeros). Both give the same numbers.
#[test]
fn the_plain_position_feedback_loop_equals_the_general_one() {
    let mut plain = preset("ch5.position_feedback");
    plain.t_final_secs = 3.0;
    plain.record_every = 1;
    let mut general = plain.clone();
    let zero = netrobots_waves::ExternalTorque::new(vec![0.0], vec![vec![0.0; 3]]).unwrap();
    general.external_torque = Some(zero);
    let (a, b) = (plain.run().unwrap(), general.run().unwrap());
    assert_eq!(a.status, Status::Finished);
    assert_eq!((a.status.clone(), a.steps), (b.status.clone(), b.steps));
    assert!(a.t_secs.len() > 2000);
    for (name, x, y) in [
        ("q", &a.q, &b.q),
        ("qdot", &a.qdot, &b.qdot),
        ("tau_s", &a.tau_s, &b.tau_s),
        ("u_c", &a.u_c, &b.u_c),
        ("y_c", &a.y_c, &b.y_c),
        ("v1", &a.v1, &b.v1),
        ("z2", &a.z2, &b.z2),
        ("storage", &a.storage.total, &b.storage.total),
        ("channel", &a.storage.channel, &b.storage.channel),
        (
            "dissipated",
            &a.storage.dissipated_control,
            &b.storage.dissipated_control,
        ),
    ] {
        assert!(x == y, "{name} differs");
    }
}
