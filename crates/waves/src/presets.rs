//! The `ch5.*` scenarios of SCENARIOS.md (Section 5.5 of the dissertation) on the default
//! [`Omni`] (the counterweighted model whose gravity numbers are the 70 / 85 mN·m of (5.39)).
//!
//! Common data: `q(0) = 0`, `q_d = [0.4, 0.5, 0.3]` rad, `dt = 1 ms`, `t_final = 20 s`,
//! gains in mN·m·s/rad (`K1`, `b`, `B_n`) and mN·m/rad (`K2`).
//!
//! | preset | architecture | delays | gains |
//! |---|---|---|---|
//! | [`ch5_direct`] | Fig 5.3 | `T1 = 0.3`, `T2 = 0.2` | as `ch5_scattering` |
//! | [`ch5_scattering`] | Thm 5.1 | `T1 = 0.3`, `T2 = 0.2` | `K1 = b = 40`, `K2 = diag{400, 600, 600}` |
//! | [`ch5_scaled`] | Thm 5.2, `d1 = d2 = 0.8` | (5.40) | `K1 = b = 50`, `K2 = 450` |
//! | [`ch5_position_feedback`] | Thm 5.3 / Cor 5.1 | (5.40) | `K1 = b = 50`, `K2 = diag{250, 330, 370}` |
//! | [`ch5_position_feedback_fast`] | Thm 5.3 / Cor 5.1 | (5.41) | `K1 = b = 50`, `K2 = diag{200, 270, 310}` |
//!
//! The position-feedback presets take the natural damping `B_n` of (5.37) as an argument;
//! [`PRESET_B_N`] is the value chosen for the presets (see its docs).

use std::f64::consts::PI;
use std::sync::Arc;

use netrobots_dde::Delay;
use netrobots_dynamics::{Omni, OmniParams};

use crate::scenario::{Architecture, SetpointScenario};

/// The set point of Section 5.5, rad.
pub const Q_D: [f64; 3] = [0.4, 0.5, 0.3];

/// The natural damping `B_n` (mN·m·s/rad, every joint) of the position-feedback presets.
///
/// The printed gains break Corollary 5.1 unless `B_n ≥ K2 T_M − K1` (61 for (5.40), 95.7 for
/// (5.41), joint 3); with `B_n = 0` the simulated Omni diverges under both presets (at about
/// 8.6 s and 10.6 s). Bisection on the simulated default Omni (the `bn_scan` example: 40 s
/// runs at `dt = 2 ms`, "stable" meaning the error over the last 10 s is below half its
/// maximum over 10–20 s) puts the real boundary at `B_n ≈ 24.1` for (5.40) and `≈ 24.0` for
/// (5.41): a few tens, well below what the corollary asks. The presets take 40, about 1.7× the
/// boundary: at 30 the fast preset still rings (error 1.4·10⁻³ after 40 s), at 40 both settle
/// below 10⁻³ within 20 s (5.40) and 30 s (5.41) (measured numbers in `tests/ch5.rs`). It is a
/// modelling choice for the unmeasured device, not data.
pub const PRESET_B_N: f64 = 40.0;

/// The default Omni of the dynamics crate, shared.
pub fn omni() -> Arc<Omni> {
    Arc::new(Omni::new(OmniParams::default()).expect("the default Omni is valid"))
}

/// The constant delays of the first experiment, `T1 = 0.3 s`, `T2 = 0.2 s`.
pub fn delays_constant() -> (Delay, Delay) {
    (
        Delay::constant(0.3).expect("valid"),
        Delay::constant(0.2).expect("valid"),
    )
}

/// (5.40): `T1 = 0.15 + 0.10 sin(2πt/3)`, `T2 = 0.15 − 0.10 sin(2πt/3)` s.
pub fn delays_5_40() -> (Delay, Delay) {
    let w = 2.0 * PI / 3.0;
    (
        Delay::sinusoid(0.15, 0.10, w, 0.0).expect("valid"),
        Delay::sinusoid(0.15, -0.10, w, 0.0).expect("valid"),
    )
}

/// (5.41): `T1 = 0.15 + 0.10 sin(5πt/3)`, `T2 = 0.23 − 0.19 sin(5πt/3)` s (max Ṫ2 = 0.9948).
pub fn delays_5_41() -> (Delay, Delay) {
    let w = 5.0 * PI / 3.0;
    (
        Delay::sinusoid(0.15, 0.10, w, 0.0).expect("valid"),
        Delay::sinusoid(0.23, -0.19, w, 0.0).expect("valid"),
    )
}

fn base(arch: Architecture, k1: f64, k2: [f64; 3], b: f64, d: (Delay, Delay)) -> SetpointScenario {
    let mut s = SetpointScenario::new(
        omni(),
        arch,
        vec![k1; 3],
        k2.to_vec(),
        b,
        Q_D.to_vec(),
        d.0,
        d.1,
    );
    s.t_final_secs = 20.0;
    s
}

/// `ch5.direct`: (5.2) sent directly (Fig 5.3), the gains and delays of `ch5.scattering`.
pub fn ch5_direct() -> SetpointScenario {
    base(
        Architecture::Direct,
        40.0,
        [400.0, 600.0, 600.0],
        40.0,
        delays_constant(),
    )
}

/// `ch5.scattering`: Theorem 5.1 with `x_c(0) = q(0)` (Fig 5.7).
pub fn ch5_scattering() -> SetpointScenario {
    base(
        Architecture::Scattering,
        40.0,
        [400.0, 600.0, 600.0],
        40.0,
        delays_constant(),
    )
}

/// `ch5.scaled`: Theorem 5.2 with `d1 = d2 = 0.8` under (5.40) (Fig 5.8).
pub fn ch5_scaled() -> SetpointScenario {
    let mut s = base(
        Architecture::RateScaled,
        50.0,
        [450.0; 3],
        50.0,
        delays_5_40(),
    );
    s.d1 = 0.8;
    s.d2 = 0.8;
    s
}

/// `ch5.position_feedback`: (5.28)–(5.31) under (5.40) (Fig 5.9), natural damping `b_n`.
pub fn ch5_position_feedback(b_n: f64) -> SetpointScenario {
    let mut s = base(
        Architecture::PositionFeedback,
        50.0,
        [250.0, 330.0, 370.0],
        50.0,
        delays_5_40(),
    );
    s.b_n = vec![b_n; 3];
    s
}

/// `ch5.position_feedback_fast`: (5.28)–(5.31) under (5.41) (Fig 5.10), natural damping `b_n`.
pub fn ch5_position_feedback_fast(b_n: f64) -> SetpointScenario {
    let mut s = base(
        Architecture::PositionFeedback,
        50.0,
        [200.0, 270.0, 310.0],
        50.0,
        delays_5_41(),
    );
    s.b_n = vec![b_n; 3];
    s
}
