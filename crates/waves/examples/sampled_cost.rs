//! The sampled remote controller (`sample_period_secs`) measured against the continuous one:
//! the wall time per integration step (`ch5.position_feedback`, 20 s, dt = 1 ms, best of 5), and
//! how sampling breaks the storage audit (5.8) of `ch5.scattering` (constant delays: an identity
//! of the continuous loop). Run with
//! `cargo run --release -p netrobots-waves --example sampled_cost`.

use std::time::Instant;

use netrobots_waves::SetpointScenario;

#[path = "../tests/common/mod.rs"]
mod common;
use common::preset;

/// Best-of-5 wall time per step, ns, and the step count.
fn per_step(s: &SetpointScenario) -> (f64, usize) {
    let mut best = f64::INFINITY;
    let mut steps = 0;
    for _ in 0..5 {
        let t0 = Instant::now();
        let r = s.run().expect("valid scenario");
        let dt = t0.elapsed().as_secs_f64();
        steps = r.steps;
        best = best.min(dt / r.steps as f64 * 1e9);
    }
    (best, steps)
}

/// `max_t |S − S(0) + D_c + D_n − W_e| / max(D_c + D_n)` and its largest signed value.
fn residual(s: &SetpointScenario) -> (f64, f64) {
    let r = s.run().expect("valid scenario");
    let st = &r.storage;
    let scale = (0..r.len())
        .map(|i| st.dissipated_control[i] + st.dissipated_natural[i])
        .fold(0.0, f64::max);
    let (mut abs, mut max) = (0.0f64, f64::NEG_INFINITY);
    for i in 0..r.len() {
        abs = abs.max(st.balance(i).abs());
        max = max.max(st.balance(i));
    }
    (abs / scale, max / scale)
}

fn main() {
    let cont = preset("ch5.position_feedback");
    let mut sampled = cont.clone();
    sampled.sample_period_secs = Some(1e-3);
    let (c, nc) = per_step(&cont);
    let (s, ns) = (per_step(&sampled).0, per_step(&sampled).1);
    println!(
        "ch5.position_feedback, 20 s, dt = 1 ms: continuous {c:.0} ns/step ({nc} steps), \
         sampled at 1 kHz {s:.0} ns/step ({ns} steps): ratio {:.3}",
        s / c
    );
    let mut off = sampled.clone();
    off.sample_period_secs = Some(1.3e-3);
    let (o, no) = per_step(&off);
    println!("  sampled at T_s = 1.3 ms (off the grid): {o:.0} ns/step ({no} steps)");

    let mut scat = preset("ch5.scattering");
    scat.t_final_secs = 20.0;
    let (r0, m0) = residual(&scat);
    println!("ch5.scattering 20 s: continuous residual {r0:.2e} (max signed {m0:.2e})");
    for ts in [1e-3, 2e-3, 4e-3, 8e-3, 16e-3] {
        let mut s = scat.clone();
        s.sample_period_secs = Some(ts);
        let (r, m) = residual(&s);
        println!(
            "  T_s = {:>4.0} ms: residual {r:.3e}, max signed {m:.3e}",
            ts * 1e3
        );
    }
    let mut pf = preset("ch5.position_feedback");
    pf.t_final_secs = 20.0;
    let (r0, m0) = residual(&pf);
    println!(
        "ch5.position_feedback 20 s (Theorem 5.3's storage, not a balance): continuous {r0:.3e} (max {m0:.3e})"
    );
    for ts in [1e-3, 4e-3, 16e-3] {
        let mut s = pf.clone();
        s.sample_period_secs = Some(ts);
        let (r, m) = residual(&s);
        println!(
            "  T_s = {:>4.0} ms: residual {r:.3e}, max signed {m:.3e}",
            ts * 1e3
        );
    }
}
