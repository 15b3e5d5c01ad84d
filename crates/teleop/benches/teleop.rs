//! Criterion bench: nanoseconds per RK4 step of the Section 4.5 closed loop (master 2-link,
//! slave 3-link, delays 0.3/0.4 s), with and without adaptation and sub-tasks.

use criterion::{Criterion, criterion_group, criterion_main};
use netrobots_teleop::presets::{
    Uncertainty, ch4_teleop_joint_limits, ch4_teleop_obstacle, ch4_teleop_wall,
};
use netrobots_teleop::{TeleopScenario, TeleopSim};

fn bench_case(c: &mut Criterion, name: &str, make: fn() -> TeleopScenario) {
    c.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let mut sim = TeleopSim::new(make()).expect("valid preset");
            let start = std::time::Instant::now();
            for _ in 0..iters {
                if sim.step().expect("no setup error").is_some() {
                    sim = TeleopSim::new(make()).expect("valid preset");
                }
            }
            start.elapsed()
        })
    });
}

fn benches(c: &mut Criterion) {
    bench_case(c, "step/adaptive+joint_limits", || {
        ch4_teleop_joint_limits(Uncertainty::Printed, 100.0)
    });
    bench_case(c, "step/known+singularity_avoidance(wall)", || {
        ch4_teleop_wall(true, 100.0)
    });
    bench_case(c, "step/known+collision_avoidance", || {
        ch4_teleop_obstacle(true, Uncertainty::Known, 100.0)
    });
}

criterion_group!(teleop, benches);
criterion_main!(teleop);
