//! The printed two-link parameter vectors of (2.37) come out of the physical-to-Θ map for round
//! link data (centres of mass at mid-link), with ERRATA item 2 (Θ1's 4th entry 1.980, not 7.980).
//! The physical data are not in the dissertation: robots 1 and 4 are ERRATA item 1's; 2, 3 and 5
//! were solved by hand from the printed vectors (l1 = Θ2/Θ5, then round masses).

use netrobots_dynamics::{PlanarArm, PlanarArmParams, Robot, ThetaConvention};

fn theta(l: [f64; 2], m: [f64; 2], i: [f64; 2]) -> Vec<f64> {
    let arm = PlanarArm::new(PlanarArmParams {
        lengths_m: l.to_vec(),
        masses_kg: m.to_vec(),
        inertias_kgm2: i.to_vec(),
        ..Default::default()
    })
    .unwrap();
    let mut t = vec![0.0; arm.n_params()];
    arm.params(&mut t);
    t
}

#[test]
fn printed_vectors_of_2_37() {
    let cases = [
        // (lengths, masses, inertias, printed Θ with ERRATA 2 applied)
        (
            [1.2, 1.2],
            [1.1, 1.1],
            [0.01, 0.02],
            [2.406, 0.792, 0.416, 1.980, 0.660],
        ),
        (
            [0.6, 0.4],
            [1.2, 0.8],
            [0.12, 0.14],
            [0.688, 0.096, 0.172, 0.840, 0.160],
        ),
        (
            [1.0, 0.8],
            [1.2, 1.3],
            [0.10, 0.20],
            [2.108, 0.520, 0.408, 1.900, 0.520],
        ),
        (
            [1.0, 1.0],
            [1.0, 1.0],
            [0.01, 0.01],
            [1.520, 0.500, 0.260, 1.500, 0.500],
        ),
        (
            [1.3, 1.1],
            [0.9, 1.1],
            [0.02, 0.02],
            [2.612, 0.786, 0.353, 2.015, 0.605],
        ),
    ];
    for (k, (l, m, i, printed)) in cases.into_iter().enumerate() {
        let t = theta(l, m, i);
        for (j, (got, want)) in t.iter().zip(printed).enumerate() {
            // Printed to three decimals.
            assert!(
                (got - want).abs() <= 5.1e-4,
                "Θ{} entry {}: {got} vs printed {want}",
                k + 1,
                j + 1
            );
        }
    }
}

#[test]
fn printed_7_980_is_not_reachable_with_positive_inertias() {
    // ERRATA 2: with robot 1's other entries, G1 = m1 lc1 + m2 l1 = 7.98 would need m1 ≈ 11.1 kg,
    // and then D1 = m1 lc1² + m2 (l1² + lc2²) + I1 + I2 exceeds the printed 2.406.
    let (l1, lc1, lc2, m2) = (1.2_f64, 0.6, 0.6, 1.1);
    let m1 = (7.98 - m2 * l1) / lc1;
    let inertia_sum = 2.406 - m1 * lc1 * lc1 - m2 * (l1 * l1 + lc2 * lc2);
    assert!(inertia_sum < 0.0, "I1 + I2 would be {inertia_sum}");
}

#[test]
fn chapter_4_gravity_convention_round_trips() {
    let arm = PlanarArm::new(PlanarArmParams {
        lengths_m: vec![1.08, 0.98, 0.94],
        masses_kg: vec![3.12, 1.85, 1.02],
        inertias_kgm2: vec![0.12, 0.07, 0.04],
        ..Default::default()
    })
    .unwrap();
    let mut t = vec![0.0; arm.n_params()];
    arm.params(&mut t);
    assert_eq!(
        t.len(),
        9,
        "n + n(n−1)/2 + n = 9 for three links (Section 4.5)"
    );
    let ch4 = arm.theta_to_convention(&t, ThetaConvention::GravityTimesG);
    // ERRATA 7: g × first moments of the Section 4.5 slave are about 46.9, 18.7, 4.7 N·m.
    for (got, want) in ch4[6..].iter().zip([46.9, 18.7, 4.7]) {
        assert!((got - want).abs() < 0.05, "{got} vs {want}");
    }
    let back = arm.theta_from_convention(&ch4, ThetaConvention::GravityTimesG);
    for (a, b) in back.iter().zip(&t) {
        assert!((a - b).abs() < 1e-12);
    }
}
