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

#[test]
fn steps_do_not_allocate() {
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
    let mut sim = TeleopSim::new(sc).unwrap();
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
    let n = COUNT.with(Cell::get);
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
