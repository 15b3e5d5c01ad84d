//! A step of the network allocates nothing (controllers, couplings, sub-tasks, human torque,
//! storage): a counting global allocator wraps the system one and counts, on this thread only,
//! while `Integrator::step` runs.

mod common;

use std::alloc::{GlobalAlloc, Layout as AllocLayout, System as SysAlloc};
use std::cell::Cell;

use netrobots_dde::{Integrator, Params, StepOutcome};
use netrobots_network::{Network, validate_value};
use serde_json::{Value, json};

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
    unsafe fn alloc(&self, l: AllocLayout) -> *mut u8 {
        note();
        unsafe { SysAlloc.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: AllocLayout) {
        unsafe { SysAlloc.dealloc(p, l) }
    }
    unsafe fn alloc_zeroed(&self, l: AllocLayout) -> *mut u8 {
        note();
        unsafe { SysAlloc.alloc_zeroed(l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: AllocLayout, n: usize) -> *mut u8 {
        note();
        unsafe { SysAlloc.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn count(v: &Value) -> (usize, usize) {
    let plan = validate_value(v).unwrap();
    let (mut net, layout) = Network::build(&plan).unwrap();
    let sc = plan.scenario();
    let params = Params {
        dt_secs: sc.dt,
        record_every: 3,
        ..Params::default()
    };
    let mut integ = Integrator::new(layout, params).unwrap();
    let x0 = net.initial_state().to_vec();
    integ.reset(&mut net, &x0, sc.t_final).unwrap();
    let mut steps = 0;
    loop {
        COUNT.with(|c| c.set(0));
        ON.with(|o| o.set(true));
        let out = integ.step(&mut net).unwrap();
        ON.with(|o| o.set(false));
        let n = COUNT.with(Cell::get);
        assert_eq!(n, 0, "step {steps} allocated {n} times");
        steps += 1;
        if let StepOutcome::Done(_) = out {
            return (steps, 0);
        }
    }
}

#[test]
fn joint_network_with_delays_and_human_input() {
    let mut v = common::joint_net(3, "2.20", true, 0.6, 1e-3);
    for (k, t) in [
        ("1->2", 0.05),
        ("2->1", 0.1),
        ("2->3", 0.07),
        ("3->2", 0.2),
        ("3->1", 0.03),
        ("1->3", 0.11),
    ] {
        v["edges"][k]["delay"] = json!({"kind": "constant", "value": t});
    }
    v["robots"][1]["human"] = json!({"times": [0.0, 0.2, 0.3], "values": [[0, 0], [1, 2], [0, 0]]});
    assert!(count(&v).0 > 500);
}

#[test]
fn task_network_with_subtasks_and_time_varying_delays() {
    let mut v = common::task_net("3.22", 10.0, 0.5, 1e-3);
    for k in ["1->2", "2->3", "3->4", "4->1"] {
        v["edges"][k]["delay"] =
            json!({"kind": "sinusoid", "mean": 0.1, "amplitude": 0.05, "omega": 0.5});
        v["edges"][k]["d"] = json!(0.5);
    }
    v["robots"][0]["controller"]["subtask"] =
        json!({"kind": "joint_target", "gain": 20.0, "joints": [0], "target": [1.0]});
    v["robots"][3]["controller"]["subtask"] = json!({"kind": "det_jjt"});
    v["robots"][0]["controller"]["adapt"] = json!(true);
    v["robots"][0]["controller"]["Gamma_inv"] = json!(0.05);
    assert!(count(&v).0 > 400);
    v["coupling"]["law"] = json!("3.15");
    v["robots"][3]["controller"]["subtask"] = json!({"kind": "manipulability", "gain": 2.0});
    assert!(count(&v).0 > 400);
}

#[test]
fn robots_with_their_own_reference() {
    // crates/network/src/leader.rs: agent 1 informed through a time-varying delay, agents 2 and
    // 3 following their neighbours' delayed positions.
    let mut v = common::joint_net(3, "2.36", true, 0.6, 1e-3);
    for (k, t) in [
        ("1->2", 0.05),
        ("2->1", 0.1),
        ("2->3", 0.07),
        ("3->2", 0.2),
        ("3->1", 0.03),
        ("1->3", 0.11),
    ] {
        v["edges"][k]["delay"] = json!({"kind": "constant", "value": t});
    }
    v["reference"] = json!({"informed": [1], "delay":
        {"kind": "sinusoid", "mean": 0.1, "amplitude": 0.05, "omega": 2.0}});
    assert!(count(&v).0 > 500);
}

#[test]
fn sampled_controllers_allocate_nothing_at_their_ticks() {
    let mut v = common::joint_net(3, "2.20", true, 0.6, 1e-3);
    for (k, t) in [("1->2", 0.05), ("2->3", 0.07), ("3->1", 0.03)] {
        v["edges"][k]["delay"] = json!({"kind": "constant", "value": t});
    }
    for i in 0..3 {
        v["robots"][i]["controller"]["sample_period"] = json!(if i == 2 { 2e-3 } else { 1.5e-3 });
    }
    assert!(count(&v).0 > 600);
    let mut v = common::task_net("3.22", 10.0, 0.5, 1e-3);
    for i in 0..4 {
        v["robots"][i]["controller"]["sample_period"] = json!(1.3e-3);
    }
    v["robots"][0]["controller"]["adapt"] = json!(true);
    v["robots"][0]["controller"]["Gamma_inv"] = json!(0.05);
    assert!(count(&v).0 > 400);
}
