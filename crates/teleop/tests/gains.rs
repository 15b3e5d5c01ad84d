//! Gain checks of Theorems 4.2, 4.3 and (4.29) against hand-computed values.

use netrobots_teleop::check_gains;

#[test]
fn section_4_5_gains_satisfy_all_conditions() {
    // k_d = 12, k_r = 8, T̄ = 0.3 + 0.4: Λ = (sqrt(144 + 16·64·0.49 + 16·96·0.49) − 12)/(4·8·0.49)
    // = 1.6195910; (4.29): 4(2/3)² + 4(2/3) − 1 = 3.4444 > 0.49; Thm 4.3: 1/(2(1 − 0.56)) = 1.13636.
    let g = check_gains(0.8, 8.0, Some(12.0), 0.7, true);
    let t42 = g.theorem_4_2.unwrap();
    assert!((t42.lambda_upper - 1.619_591_0).abs() < 1e-6 && t42.satisfied);
    let i = g.inequality_4_29.unwrap();
    assert!((i.lhs - 3.444_444_444).abs() < 1e-8 && (i.rhs - 0.49).abs() < 1e-12 && i.satisfied);
    assert!((g.theorem_4_3.k_r_lower - 1.136_363_636).abs() < 1e-8 && g.theorem_4_3.satisfied);
    assert!(g.warnings.is_empty());
}

#[test]
fn broken_conditions_are_warned() {
    // λ = 0.7 < k_d/(2k_r) = 0.75.
    let g = check_gains(0.7, 8.0, Some(12.0), 0.7, false);
    assert!(!g.theorem_4_2.as_ref().unwrap().satisfied);
    assert!(g.warnings.iter().any(|w| w.contains("Theorem 4.2")));
    // λ T̄ = 1.05 ≥ 1: no k_r satisfies Theorem 4.3.
    let g = check_gains(1.5, 8.0, None, 0.7, true);
    assert!(g.theorem_4_3.k_r_lower.is_infinite() && !g.theorem_4_3.satisfied);
    assert!(g.warnings.iter().any(|w| w.contains("Theorem 4.3")));
    // (4.29) fails for k_r/k_d small and a long round trip: k_r = 1, k_d = 10, T̄ = 2.
    let g = check_gains(0.06, 1.0, Some(10.0), 2.0, false);
    assert!(!g.inequality_4_29.as_ref().unwrap().satisfied);
    assert!(g.warnings.iter().any(|w| w.contains("(4.29)")));
}
