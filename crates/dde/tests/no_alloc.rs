//! Proves that a step allocates nothing: a counting global allocator wraps the system one, and
//! the count is taken on this thread only while `Integrator::step` runs.

use std::alloc::{GlobalAlloc, Layout as AllocLayout, System as SysAlloc};
use std::cell::Cell;

use netrobots_dde::links::{Jitter, LinkSpec, Loss, Order};
use netrobots_dde::test_problems::{
    DelayLine, HeldDelayLine, Manufactured, OscillatorChain, ScalarLag, SwitchOnLoop,
};
use netrobots_dde::{
    ChannelId, ChannelKind, Delay, Delayed, History, Integrator, Layout, Params, ReaderId,
    ReaderLink, StepOutcome, System, Tolerance,
};

/// `y' = cos t`, `z' = y` read through a lossy, jittery packet link.
struct Linked {
    r: ReaderId,
}

impl System for Linked {
    fn state_dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, t: f64, _x: &[f64], d: &Delayed<'_>, dxdt: &mut [f64]) {
        dxdt[0] = t.cos();
        dxdt[1] = d.read(self.r);
    }
}

fn linked() -> (Layout, Linked, ChannelId) {
    let mut layout = Layout::new();
    let ch = layout.add_state_channel("y", 0, 1, History::Zero).unwrap();
    let r = layout
        .add_reader(ch, Delay::sinusoid(0.2, 0.05, 2.0, 0.0).unwrap())
        .unwrap();
    let spec = LinkSpec {
        sample_period_secs: 0.02,
        loss: Loss::Bernoulli { p: 0.2 },
        jitter: Jitter::Uniform { max_secs: 0.03 },
        order: Some(Order::Arrival),
        ..LinkSpec::default()
    };
    let config = spec.validate("link", 0.01).unwrap().unwrap();
    let link = ReaderLink {
        config,
        seed: 3,
        path: "link".into(),
        zero_on_expiry: vec![true],
    };
    layout.set_reader_link(r, link).unwrap();
    (layout, Linked { r }, ch)
}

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

/// Runs to the end, counting allocations inside `step` only; returns (steps, allocations).
fn count_steps<S: System>(
    layout: Layout,
    sys: &mut S,
    x0: &[f64],
    t_end: f64,
    record_every: usize,
) -> (usize, usize) {
    let params = Params {
        dt_secs: 0.01,
        record_every,
        ..Params::default()
    };
    count_steps_with(layout, sys, x0, t_end, params)
}

fn count_steps_with<S: System>(
    layout: Layout,
    sys: &mut S,
    x0: &[f64],
    t_end: f64,
    params: Params,
) -> (usize, usize) {
    let mut integ = Integrator::new(layout, params).unwrap();
    integ.reset(sys, x0, t_end).unwrap();
    COUNT.with(|c| c.set(0));
    let mut steps = 0;
    loop {
        ON.with(|o| o.set(true));
        let out = integ.step(sys);
        ON.with(|o| o.set(false));
        steps += 1;
        if let StepOutcome::Done(_) = out.unwrap() {
            break;
        }
    }
    (steps, COUNT.with(Cell::get))
}

#[test]
fn steps_do_not_allocate() {
    // Sanity: the counter sees allocations.
    ON.with(|o| o.set(true));
    let v: Vec<u64> = Vec::with_capacity(10);
    ON.with(|o| o.set(false));
    drop(v);
    assert_eq!(COUNT.with(Cell::get), 1);

    let mut p = ScalarLag::new(0.3137, 5.0).unwrap();
    let r = count_steps(p.layout(), &mut p, &[1.0], 5.0, 1);
    assert_eq!(r.1, 0, "ScalarLag allocated in {} steps", r.0);

    let mut p = Manufactured::new().unwrap();
    let x0 = p.initial_state();
    let r = count_steps(p.layout(), &mut p, &x0, 5.0, 3);
    assert_eq!(r.1, 0, "Manufactured allocated");

    let mut p = SwitchOnLoop::new().unwrap();
    let x0 = p.initial_state();
    let r = count_steps(p.layout(), &mut p, &x0, 5.0, 1);
    assert_eq!(r.1, 0, "SwitchOnLoop allocated");

    let mut p = DelayLine::new(2.0, 0.5, 0.3137).unwrap();
    let r = count_steps(p.layout(), &mut p, &[0.0; 3], 5.0, 1);
    assert_eq!(r.1, 0, "DelayLine allocated");

    // Clock ticks off the grid, their arrivals through a time-varying delay.
    let mut p =
        HeldDelayLine::new(0.013, 2.3, Delay::sinusoid(0.2, 0.08, 3.0, 0.4).unwrap()).unwrap();
    let r = count_steps(p.layout(), &mut p, &[0.0], 5.0, 1);
    assert_eq!(r.1, 0, "HeldDelayLine allocated");
    // 500 grid steps, 385 ticks (every tenth on the grid), about as many arrivals.
    assert!(
        r.0 > 500 + 340 + 340,
        "ticks and arrivals landed: {} steps",
        r.0
    );

    let (layout, mut p, _) = linked();
    let _ = ChannelKind::State;
    let r = count_steps(layout, &mut p, &[0.0, 0.0], 5.0, 1);
    assert_eq!(r.1, 0, "a packet link allocated");

    for delay in [None, Some(0.5)] {
        let mut p = OscillatorChain::new(10, delay).unwrap();
        let x0 = p.initial_state();
        let r = count_steps(p.layout(), &mut p, &x0, 5.0, 7);
        assert_eq!(r.1, 0, "OscillatorChain {delay:?} allocated");
        assert!(r.0 >= 500);
    }
}

#[test]
fn error_controlled_steps_do_not_allocate() {
    let params = Params {
        dt_secs: 0.01,
        record_every: 10,
        tolerance: Some(Tolerance::new(1e-7, 1e-7)),
        ..Params::default()
    };
    let mut p = Manufactured::new().unwrap();
    let x0 = p.initial_state();
    let r = count_steps_with(p.layout(), &mut p, &x0, 5.0, params.clone());
    assert_eq!(r.1, 0, "Manufactured allocated");
    let mut p = SwitchOnLoop::new().unwrap();
    let x0 = p.initial_state();
    let r = count_steps_with(p.layout(), &mut p, &x0, 5.0, params.clone());
    assert_eq!(r.1, 0, "SwitchOnLoop allocated");
    let mut p =
        HeldDelayLine::new(0.013, 2.3, Delay::sinusoid(0.2, 0.08, 3.0, 0.4).unwrap()).unwrap();
    let r = count_steps_with(p.layout(), &mut p, &[0.0], 5.0, params.clone());
    assert_eq!(r.1, 0, "HeldDelayLine allocated");
    let (layout, mut p, _) = linked();
    let r = count_steps_with(layout, &mut p, &[0.0, 0.0], 5.0, params.clone());
    assert_eq!(r.1, 0, "a packet link allocated");
    let mut p = OscillatorChain::new(10, Some(0.5)).unwrap();
    let x0 = p.initial_state();
    let r = count_steps_with(p.layout(), &mut p, &x0, 5.0, params);
    assert_eq!(r.1, 0, "OscillatorChain allocated");
}
