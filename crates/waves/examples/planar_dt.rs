//! Balance residual of (5.8) against the step for a planar arm (a convergence check).
use netrobots_dde::Delay;
use netrobots_dynamics::{PlanarArm, PlanarArmParams};
use netrobots_waves::{Architecture, SetpointScenario};
use std::sync::Arc;
fn main() {
    let arm = Arc::new(
        PlanarArm::new(PlanarArmParams {
            lengths_m: vec![1.0, 0.8],
            masses_kg: vec![1.0, 0.7],
            inertias_kgm2: vec![0.08, 0.04],
            ..Default::default()
        })
        .unwrap(),
    );
    for dt in [4e-3, 2e-3, 1e-3, 5e-4] {
        let mut s = SetpointScenario::new(
            arm.clone(),
            Architecture::Scattering,
            vec![10.0; 2],
            vec![40.0; 2],
            10.0,
            vec![0.6, -0.4],
            Delay::constant(0.12).unwrap(),
            Delay::constant(0.1).unwrap(),
        );
        s.q0 = vec![0.1, 0.2];
        s.x_c0 = s.q0.clone();
        s.t_final_secs = 20.0;
        s.dt_secs = dt;
        let r = s.run().unwrap();
        let last = r.len() - 1;
        let mut worst = 0.0f64;
        let mut at = 0.0;
        for i in 0..r.len() {
            let b = r.storage.balance(i).abs();
            if b > worst {
                worst = b;
                at = r.t_secs[i];
            }
        }
        println!(
            "dt {dt}: bp {} rel {:.3e} worst abs {:.3e} at {at} Dc {:.3}",
            r.breaking_points,
            r.storage.balance(last).abs() / r.storage.dissipated_control[last],
            worst,
            r.storage.dissipated_control[last]
        );
    }
}
