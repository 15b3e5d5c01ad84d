//! Criterion bench: nanoseconds per RK4 step of the Section 4.5 closed loop (master 2-link,
//! slave 3-link, delays 0.3/0.4 s), with and without adaptation and sub-tasks; the `ch4.*`
//! presets read from their TOML files.

use criterion::{Criterion, criterion_group, criterion_main};
use netrobots_teleop::{TeleopScenario, TeleopSim};

#[path = "../tests/common/mod.rs"]
mod common;
use common::{Uncertainty, preset};

fn bench_case(c: &mut Criterion, name: &str, scenario: TeleopScenario) {
    c.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let mut sim = TeleopSim::new(scenario.clone()).expect("valid preset");
            let start = std::time::Instant::now();
            for _ in 0..iters {
                if sim.step().expect("no setup error").is_some() {
                    sim = TeleopSim::new(scenario.clone()).expect("valid preset");
                }
            }
            start.elapsed()
        })
    });
}

fn benches(c: &mut Criterion) {
    bench_case(
        c,
        "step/adaptive+joint_limits",
        preset("ch4.teleop_joint_limits", Uncertainty::Printed, 100.0),
    );
    bench_case(
        c,
        "step/known+singularity_avoidance(wall)",
        preset("ch4.teleop_wall", Uncertainty::Known, 100.0),
    );
    bench_case(
        c,
        "step/known+collision_avoidance",
        preset("ch4.teleop_obstacle", Uncertainty::Known, 100.0),
    );
}

criterion_group!(teleop, benches);
criterion_main!(teleop);
