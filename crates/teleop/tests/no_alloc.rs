//! A step allocates nothing: a counting global allocator wraps the system one and counts on this
//! thread only while `TeleopSim::step` runs (adaptation, joint limits, singularity and collision
//! avoidance all on, a wall, time-varying delay).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use netrobots_dde::Delay;
use netrobots_teleop::*;

mod common;
use common::*;

struct Counting;

thread_local! {
    static ON: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

fn note() {
    if ON.try_with(Cell::get).unwrap_or(false) {
        let _ = COUNT.try_with(|c| c.set(c.get() + 1));
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc_zeroed(l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        note();
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Every feature on: adaptation, joint limits, singularity and collision avoidance, a wall, a
/// time-varying delay.
fn everything() -> TeleopScenario {
    // The protected points of ch4.teleop_obstacle, the wall of ch4.teleop_wall.
    let obstacle = preset("ch4.teleop_obstacle", Uncertainty::Known, 1.0);
    let SubTask::CollisionAvoidance { points, .. } = obstacle.slave.subtasks[0].task.clone() else {
        panic!("ch4.teleop_obstacle has its collision avoidance first")
    };
    let wall = preset("ch4.teleop_wall", Uncertainty::Known, 1.0).environment;
    let mut sc = preset("ch4.teleop_joint_limits", Uncertainty::Printed, 2.0);
    sc.slave.subtasks.push(WeightedSubTask {
        weight: 0.5,
        task: SubTask::SingularityAvoidance,
    });
    sc.slave
        .subtasks
        .push(WeightedSubTask::unit(SubTask::CollisionAvoidance {
            points,
            obstacles: vec![Obstacle {
                center_m: vec![1.55, 0.2],
                avoid_radius_m: 0.7,
                safe_radius_m: 0.35,
            }],
        }));
    assert!(matches!(&wall, Environment::Walls(w) if w.len() == 1));
    sc.environment = wall;
    sc.delay_master_to_slave = Delay::sinusoid(0.3, 0.05, 3.0, 0.0).unwrap();
    sc.record_every = 3;
    sc
}

/// Steps `sim` to its end counting allocations; returns (steps, allocations).
fn count(sim: &mut TeleopSim) -> (usize, usize) {
    COUNT.with(|c| c.set(0));
    let mut steps = 0;
    loop {
        ON.with(|c| c.set(true));
        let st = sim.step().unwrap();
        ON.with(|c| c.set(false));
        steps += 1;
        if st.is_some() {
            break;
        }
    }
    (steps, COUNT.with(Cell::get))
}

#[test]
fn steps_do_not_allocate() {
    let mut sim = TeleopSim::new(everything()).unwrap();
    let (steps, n) = count(&mut sim);
    let res = sim.run().unwrap();
    assert_eq!(res.status, Status::Finished);
    assert!(res.warnings.is_empty(), "{:?}", res.warnings);
    println!(
        "{steps} steps, {} samples, {n} allocations",
        res.t_secs.len()
    );
    assert!(steps >= 1000);
    assert_eq!(n, 0);
}

/// A joint-space PD towards `q0`, allocating nothing.
struct Pd {
    q0: Vec<f64>,
}

impl netrobots_experiment::Law for Pd {
    fn reset(
        &mut self,
        _: &netrobots_experiment::LawInfo,
    ) -> Result<(), netrobots_experiment::LawError> {
        Ok(())
    }
    fn sample(
        &mut self,
        s: &netrobots_experiment::Sample<'_>,
        out: &mut [f64],
    ) -> Result<(), netrobots_experiment::LawError> {
        for (i, o) in out.iter_mut().enumerate() {
            *o = 60.0 * (self.q0[i] - s.q[i]) - 8.0 * s.qd[i];
        }
        Ok(())
    }
}

#[test]
fn sampled_steps_do_not_allocate() {
    // The master's built-in law at 3 ms (every other tick off the 2 ms grid), the slave run by
    // a law at 2 ms.
    let sc = everything();
    let q0 = sc.slave.q0_rad.clone();
    let n = q0.len();
    let info = netrobots_experiment::LawInfo {
        role: "slave",
        index: 1,
        dof: n,
        dt_secs: sc.dt_secs,
        sample_period_secs: 2e-3,
        output: ("tau", n),
        received: vec![("X".into(), 2), ("Xdot".into(), 2)],
        extra: serde_json::Value::Null,
    };
    let controllers = [
        ArmController::Sampled { period_secs: 3e-3 },
        ArmController::Law {
            period_secs: 2e-3,
            law: Box::new(Pd { q0 }),
            info,
        },
    ];
    let (gains, reach) = (run::gain_report(&sc), run::reach_warnings(&sc));
    let history = netrobots_experiment::spec::HistorySpec::InitialState;
    let mut sim =
        TeleopSim::start_with_controllers(sc, history, gains, reach, controllers).unwrap();
    let (steps, allocations) = count(&mut sim);
    let res = sim.run().unwrap();
    assert!(
        !matches!(res.status, Status::Failed { .. }),
        "{:?}",
        res.status
    );
    println!("{steps} steps, {allocations} allocations");
    assert!(steps >= 1000 + 1000 / 3);
    assert_eq!(allocations, 0);
}

#[test]
fn steps_over_packet_links_do_not_allocate() {
    // Both channels over lossy, jittered links (reordering, expiries with hold = "zero").
    let mut doc = document("ch4.teleop_damping");
    let link = serde_json::json!({"sample_period": 4e-3, "loss": {"kind": "bernoulli", "p": 0.2},
                                  "jitter": {"kind": "uniform", "max": 0.01}, "hold": "zero"});
    doc["teleop"]["link_master_to_slave"] = link.clone();
    doc["teleop"]["link_slave_to_master"] = link;
    let linked = scenario_of(&doc);
    let mut sc = everything();
    sc.link_master_to_slave = linked.link_master_to_slave;
    sc.link_slave_to_master = linked.link_slave_to_master;
    let mut sim = TeleopSim::new(sc).unwrap();
    let (steps, n) = count(&mut sim);
    let res = sim.run().unwrap();
    assert_eq!(res.status, Status::Finished);
    let sent: u64 = res.links.iter().map(|(_, c)| c.sent).sum();
    let reordered: u64 = res.links.iter().map(|(_, c)| c.reordered).sum();
    println!("{steps} steps, {sent} packets sent, {reordered} reordered, {n} allocations");
    assert!(sent >= 900 && reordered > 0);
    assert_eq!(n, 0);
}
