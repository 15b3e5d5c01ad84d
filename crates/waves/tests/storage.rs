//! The storage functionals along the run: (5.6)/(5.7) of Theorem 5.1 decreases by exactly
//! `∫ K1 |u_c|² dt` (5.8), at fourth order in `dt` thanks to the breaking points on the wave
//! jumps; (5.26) of Theorem 5.2 never increases; with an external torque the supply
//! `∫ τ_eᵀ q̇` enters the balance.

use netrobots_waves::{ExternalTorque, SetpointResult, SetpointScenario, Status};

mod common;
use common::preset;

/// `|S(t) − S(0) + ∫K1|u_c|² + ∫B_n|q̇|² − ∫τ_eᵀq̇|` at the end, relative to `∫ K1 |u_c|²`.
fn relative_residual(r: &SetpointResult) -> f64 {
    let last = r.len() - 1;
    r.storage.balance(last).abs() / r.storage.dissipated_control[last]
}

/// Largest increase of the storage between consecutive recorded samples.
fn max_increase(r: &SetpointResult) -> f64 {
    (1..r.len())
        .map(|i| r.storage.total[i] - r.storage.total[i - 1])
        .fold(f64::NEG_INFINITY, f64::max)
}

fn thm_5_1(dt: f64) -> SetpointScenario {
    let mut s = preset("ch5.scattering");
    s.x_c0 = vec![0.1, -0.1, 0.2];
    s.t_final_secs = 6.0; // twelve round trips, every switch-on and early reflection
    s.dt_secs = dt;
    s.record_every = 1;
    s
}

#[test]
fn theorem_5_1_storage_decreases_by_the_dissipation_of_5_8() {
    let mut res = Vec::new();
    for dt in [1e-3, 5e-4] {
        let r = thm_5_1(dt).run().unwrap();
        assert_eq!(r.status, Status::Finished);
        let rel = relative_residual(&r);
        let inc = max_increase(&r);
        let last = r.len() - 1;
        eprintln!(
            "Thm 5.1, dt = {dt}: S(0) = {:.4}, S(T) = {:.4}, ∫K1|u_c|² = {:.4}, relative residual \
             {rel:.3e}, max step increase of S {inc:.3e}, {} breaking points",
            r.storage.total[0],
            r.storage.total[last],
            r.storage.dissipated_control[last],
            r.breaking_points
        );
        // The channels really hold energy while the waves are in flight.
        assert!(r.storage.channel.iter().cloned().fold(0.0, f64::max) > 1.0);
        assert!(rel < 1e-3);
        assert!(inc <= 1e-9 * r.storage.total[0], "S increased by {inc}");
        res.push(rel);
    }
    // Shrinks with dt (fourth order: a factor ≈ 16, unless already at round-off).
    assert!(res[1] < res[0] / 4.0 || res[1] < 1e-12, "{res:?}");
}

#[test]
fn without_breaking_points_the_switch_on_jump_costs_accuracy() {
    let s = thm_5_1(1e-3);
    let good = relative_residual(&s.run().unwrap());
    let plain = relative_residual(&s.run_with(None).unwrap());
    eprintln!("Thm 5.1 balance at dt = 1 ms: with breaking points {good:.3e}, without {plain:.3e}");
    assert!(plain > 10.0 * good);
}

#[test]
fn theorem_5_2_storage_never_increases() {
    // (5.40) with the printed d = 0.8, and (5.41) with gains inside (5.24):
    // max Ṫ1 = 0.524, max Ṫ2 = 0.9948, so d1 < 0.690 and d2 < 0.072. The delays are those of
    // ch5.scaled (5.40) and of ch5.position_feedback_fast (5.41).
    for (name, delays_of, d1, d2) in [
        ("(5.40)", "ch5.scaled", 0.8, 0.8),
        ("(5.41)", "ch5.position_feedback_fast", 0.6, 0.07),
    ] {
        let mut s = preset("ch5.scaled");
        let delays = preset(delays_of);
        (s.t1, s.t2) = (delays.t1, delays.t2);
        (s.d1, s.d2) = (d1, d2);
        s.t_final_secs = 10.0;
        s.record_every = 1;
        let r = s.run().unwrap();
        assert_eq!(r.bounds.d_satisfy_5_24, Some(true), "{name}");
        let inc = max_increase(&r);
        let last = r.len() - 1;
        let bal = r.storage.balance(last);
        eprintln!(
            "Thm 5.2 {name}, d = ({d1}, {d2}): S(0) = {:.4}, S(T) = {:.4e}, max step increase \
             {inc:.3e}, balance S(T) − S(0) + ∫K1|u_c|² = {bal:.4} (≤ 0: the scaling dissipates)",
            r.storage.total[0], r.storage.total[last]
        );
        assert_eq!(r.status, Status::Finished);
        assert!(
            inc <= 1e-9 * r.storage.total[0],
            "{name}: S increased by {inc}"
        );
        assert!(bal <= 1e-9 * r.storage.total[0]);
    }
}

#[test]
fn external_torque_supply_enters_the_balance() {
    let mut s = thm_5_1(1e-3);
    s.x_c0 = s.q0.clone();
    s.t_final_secs = 4.0;
    s.external_torque = Some(
        ExternalTorque::new(
            vec![1.0, 1.1, 2.0, 2.1],
            vec![
                vec![0.0, 0.0, 0.0],
                vec![20.0, -10.0, 5.0],
                vec![20.0, -10.0, 5.0],
                vec![0.0, 0.0, 0.0],
            ],
        )
        .unwrap(),
    );
    let r = s.run().unwrap();
    let last = r.len() - 1;
    let w = r.storage.external_work[last];
    let rel = relative_residual(&r);
    eprintln!("τ_e pulse: supply ∫τ_eᵀq̇ = {w:.4e}, relative residual {rel:.3e}");
    assert!(w.abs() > 1e-3);
    assert!(rel < 1e-3);
}
