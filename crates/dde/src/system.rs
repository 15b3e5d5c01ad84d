//! The [`System`] trait a delay system implements, and the two views the integrator hands to
//! it: [`Delayed`] (read channels at `t - T(t)`) and [`Outputs`] (write channel values at `t`).
//!
//! Both views only index into buffers the integrator owns, so a callback never allocates.
//! Misuse inside a callback (an id from another layout, a slice of the wrong length, a read
//! outside the stored window) does not panic: it is remembered and the current step returns
//! the matching [`crate::DdeError`].

use std::cell::Cell;

use std::ops::ControlFlow;

use crate::channel::{ChannelId, ChannelSpec, ClockId, ReaderId, ReaderSpec};
use crate::delay::{Delay, DelayModel, SineArgs};
use crate::history::{HistoryStore, Loc, Side};
use crate::integrator::copy_short;

/// A delay system: a continuous state `x` plus the channels of a [`crate::Layout`].
///
/// The integrator calls [`System::rhs`] at each RK4 stage and [`System::outputs`] at each node
/// and at two interior points of each step. Both receive the delayed channel values through
/// `delayed`. Implementations keep their own scratch space; `&mut self` allows it.
pub trait System {
    /// Length of the state vector `x`.
    fn state_dim(&self) -> usize;

    /// Writes `dx/dt = f(t, x, delayed channels)` into `dxdt` (same length as `x`).
    ///
    /// Called four times per step (RK4 stages 2–4 and the new node). For a small system whose
    /// right-hand side costs about as much as the step around it, `#[inline(always)]` on the
    /// implementation lets it be compiled into the step (the compiler does not inline it at
    /// four call sites by itself): on problem B (`examples/problem_b.rs`, four states) that
    /// was 11 % fewer instructions per step and about as much wall time.
    fn rhs(&mut self, t_secs: f64, x: &[f64], delayed: &Delayed<'_>, dxdt: &mut [f64]);

    /// Writes the value of **every** channel at time `t_secs` into `out`, except channels added
    /// by [`crate::Layout::add_state_channel`], which the integrator fills from the state (and
    /// when every channel is one of those, this is never called).
    ///
    /// State channels depend on `(t, x)`; algebraic channels may also read other channels
    /// through `delayed` (never their own current value: every loop needs a positive delay).
    /// The default writes nothing, for systems without channels.
    fn outputs(&mut self, t_secs: f64, x: &[f64], delayed: &Delayed<'_>, out: &mut Outputs<'_>) {
        let _ = (t_secs, x, delayed, out);
    }

    /// Whether the read channels' values (what [`System::outputs`] writes when
    /// [`Outputs::wants`] asks only for them, at an unrecorded point) are functions of
    /// `(t, x)` alone, never of `delayed` or of anything a clock's tick changes. Then a
    /// channel's left and right limits at a breaking point are equal, and at a packet link's
    /// arrival the integrator takes the node's channels from its right-limit evaluation
    /// instead of evaluating the outputs once more for the left limits. The default, `false`,
    /// is always correct.
    fn outputs_free_of_delays(&self) -> bool {
        false
    }

    /// Called when a step from `t_a_secs` of length `h_secs` starts, before any evaluation
    /// inside it: RK4's stages at `t_a + h/2` and `t_b`, then `t_b` again, and the channels'
    /// samples at `t_a + h/2` or at `t_a + θ h` for `θ = 1/3, 2/3` (each time computed as
    /// `t_a_secs + θ * h_secs`, so a system can recognise them bit for bit). A system whose inputs are
    /// functions of time may prepare them for those times here (sinusoids by angle addition
    /// from `t_a`, say). The default does nothing.
    fn begin_step(&mut self, t_a_secs: f64, h_secs: f64) {
        let _ = (t_a_secs, h_secs);
    }

    /// Called at each tick `t_k` of the layout's clock `clock` ([`crate::Layout::add_clock`]),
    /// on the state there and the delayed reads as right limits, before the right limits of
    /// the right-hand side and the outputs are evaluated: a sampled-data controller takes its
    /// samples and sets what it holds until the next tick (its torque, the rates of its own
    /// states, the values of the channels the clock holds) in its own fields, which
    /// [`System::rhs`] and [`System::outputs`] then read. A controller's discrete state is best
    /// kept in `x` with a held rate (`x_{k+1} = x_k + T_s r_k` is then what RK4 integrates,
    /// exactly up to rounding), so a tick never changes the state.
    ///
    /// Called exactly once per tick in time order (at `t = 0` after the histories are
    /// resolved, before the first outputs and right-hand side; ticks of several clocks at one
    /// instant in the order of their ids). `ControlFlow::Break(())` ends the run with
    /// [`crate::Status::Stopped`] at `t_secs` (the system keeps its own reason). The default
    /// does nothing.
    fn sample(
        &mut self,
        clock: ClockId,
        t_secs: f64,
        x: &[f64],
        delayed: &Delayed<'_>,
    ) -> ControlFlow<()> {
        let _ = (clock, t_secs, x, delayed);
        ControlFlow::Continue(())
    }

    /// [`System::rhs`] and [`System::outputs`] at one evaluation point (the same `t_secs`, `x`
    /// and delayed reads): what the integrator calls at each new node (left limits) and at each
    /// breaking point (right limits) when [`System::outputs`] is called at all. The default
    /// calls the two in turn; a system whose outputs and right-hand side share their work (both
    /// sides of a network computed from the same reads, say) overrides it to do that work once.
    fn rhs_and_outputs(
        &mut self,
        t_secs: f64,
        x: &[f64],
        delayed: &Delayed<'_>,
        dxdt: &mut [f64],
        out: &mut Outputs<'_>,
    ) {
        self.rhs(t_secs, x, delayed, dxdt);
        self.outputs(t_secs, x, delayed, out);
    }
}

/// A misuse recorded inside a callback, turned into a [`crate::DdeError`] after it returns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Fault {
    OutOfRange {
        channel: usize,
        t: f64,
        from: f64,
        to: f64,
    },
    UnknownReader {
        index: usize,
    },
    UnknownChannel {
        index: usize,
    },
    WrongLength {
        channel: usize,
    },
}

/// How a reader's delay is evaluated at a point, decided at construction.
#[derive(Debug, Clone, Copy)]
pub(crate) enum DelayTerm {
    /// `T(t) = T`, `Ṫ = 0`.
    Constant(f64),
    /// `T(t) = offset + amplitude sin(ω t + φ)`, `Ṫ = amplitude ω cos(ω t + φ)`, with the sine
    /// and cosine of argument `arg` of the layout's [`SineArgs`] (shared with every other
    /// reader whose delay has the same `ω, φ`).
    Sine {
        offset_secs: f64,
        amplitude_secs: f64,
        /// `amplitude ω`, s/s.
        amplitude_rate: f64,
        arg: usize,
    },
    /// Any other model: [`DelayModel::delay_secs`] at each point, [`Delay::rate`] on request.
    Model,
}

impl DelayTerm {
    /// The term of `delay`, registering a sinusoid's argument in `args`.
    pub(crate) fn of(delay: &Delay, args: &mut SineArgs) -> Self {
        match *delay {
            Delay::Constant { delay_secs } => Self::Constant(delay_secs),
            Delay::Sinusoid {
                offset_secs,
                amplitude_secs,
                omega_rad_per_s,
                phase_rad,
            } => Self::Sine {
                offset_secs,
                amplitude_secs,
                amplitude_rate: amplitude_secs * omega_rad_per_s,
                arg: args.index(omega_rad_per_s, phase_rad),
            },
            _ => Self::Model,
        }
    }
}

/// A reader's delayed time outside the stored window at a gathered point.
const OUT: u8 = 1;
/// A reader located on demand, not yet read at a gathered point.
const PENDING: u8 = 2;

/// What a read needs of its reader, gathered at construction so a read chases no indices.
#[derive(Debug, Clone)]
pub(crate) struct ReaderState {
    /// Index of the channel read.
    pub(crate) channel: usize,
    /// Offset of the channel in the flat channel vector.
    pub(crate) offset: usize,
    /// Offset of the channel among the stored (read) channels of the history.
    pub(crate) hist_offset: usize,
    /// Channel dimension.
    pub(crate) dim: usize,
    /// Offset of this reader's values in a [`Gather`].
    pub(crate) at: usize,
    /// How its delay is evaluated.
    pub(crate) delay: DelayTerm,
    /// Its packet link's index among the history's latches, if it has one.
    pub(crate) latch: Option<usize>,
    /// Located on its first read at a point ([`crate::Layout::set_reader_on_demand`]).
    pub(crate) on_demand: bool,
}

impl ReaderState {
    /// This reader's `(T(t), Ṫ(t))` at `t` from the point's sines (`r` is its index in
    /// `specs`); `Ṫ` is NaN for a [`DelayTerm::Model`] (computed on request).
    #[inline(always)]
    fn delay_and_rate(
        &self,
        t: f64,
        sines: &[Cell<(f64, f64)>],
        specs: &[ReaderSpec],
        r: usize,
    ) -> (f64, f64) {
        match self.delay {
            DelayTerm::Constant(d) => (d, 0.0),
            DelayTerm::Sine {
                offset_secs,
                amplitude_secs,
                amplitude_rate,
                arg,
            } => {
                let (s, c) = sines[arg].get();
                (offset_secs + amplitude_secs * s, amplitude_rate * c)
            }
            DelayTerm::Model => (specs[r].delay.delay_secs(t), f64::NAN),
        }
    }
}

/// Every reader's delayed value at one evaluation point, located and interpolated in one
/// pass: RK4 reads twice at `t + h/2` (stages 2 and 3) and twice at `t + h` (stage 4 and the
/// new node), so each of those points is gathered once, when the step starts, and its reads
/// are copies. Other points (the inner samples of a step, breaking points, `t = 0`) are
/// gathered on their first read, if any: the integrator marks that gather stale whenever the
/// time, the side or the stored history changes.
///
/// The sines of the sinusoidal delays at the point are either set by the integrator (by angle
/// addition inside a regular step, see [`SineArgs`]) or computed when the point is gathered.
/// Each gather keeps its own history slot per reader: its points move forward by about one
/// step per step, so the next lookup starts in the slot of the last one or the one after.
#[derive(Debug, Default)]
pub(crate) struct Gather {
    /// Whether `values` hold the current point's reads.
    pub(crate) ready: Cell<bool>,
    /// The identifier of the point gathered last ([`Delayed::point_id`]; 0 until asked for).
    id: Cell<u64>,
    /// Whether some reader is `OUT` or `PENDING` (see `special`).
    any_special: Cell<bool>,
    /// Per reader: `OUT` when its delayed time fell outside the stored window (its values are
    /// NaN; reading it is a fault), `PENDING` when it is located on demand and not yet read
    /// at this point, else 0 (or an `OUT` left from an earlier point: read only while
    /// `any_special`, and then located again).
    special: Vec<Cell<u8>>,
    /// Flat over readers: reader `r` at `state[r].at .. + dim`.
    values: Vec<Cell<f64>>,
    /// Per reader: `T(t)` and `Ṫ(t)` at this point (valid when `ready`; `Ṫ` NaN for a model).
    delays: Vec<Cell<(f64, f64)>>,
    /// `(sin, cos)` of each argument of [`SineArgs`] at this point.
    sines: Vec<Cell<(f64, f64)>>,
    /// Whether `sines` hold this point's values (else `fill` computes them).
    sines_ready: Cell<bool>,
    /// Per reader: the history slot of its last lookup through this gather.
    slots: Vec<Cell<usize>>,
}

impl Gather {
    /// Sizes the buffers for `readers` and `args` (allocates; called from construction only).
    pub(crate) fn new(state: &[ReaderState], args: &SineArgs) -> Self {
        let len = state.last().map_or(0, |st| st.at + st.dim);
        Self {
            ready: Cell::new(false),
            id: Cell::new(0),
            any_special: Cell::new(false),
            special: vec![Cell::new(0); state.len()],
            values: vec![Cell::new(0.0); len],
            delays: vec![Cell::new((0.0, 0.0)); state.len()],
            sines: vec![Cell::new((0.0, 0.0)); args.len()],
            sines_ready: Cell::new(false),
            slots: vec![Cell::new(0); state.len()],
        }
    }

    /// Marks the gather stale: the next read through it gathers the new point (and computes
    /// its sines unless [`Gather::set_sines`] follows).
    #[inline]
    pub(crate) fn stale(&self) {
        self.ready.set(false);
        self.sines_ready.set(false);
    }

    /// Restarts every reader's lookup at slot 0 (a new run).
    pub(crate) fn reset_slots(&self) {
        for s in &self.slots {
            s.set(0);
        }
    }

    /// The `(sin, cos)` of each argument at this point, to read or to write (then
    /// [`Gather::sines_set`]).
    #[inline]
    pub(crate) fn sines(&self) -> &[Cell<(f64, f64)>] {
        &self.sines
    }

    /// Marks the sines as this point's (written by the caller).
    #[inline]
    pub(crate) fn sines_set(&self) {
        self.sines_ready.set(true);
    }

    /// Locates and interpolates every reader at time `t` (as `side` sees a node), with the
    /// point's sines already in place.
    /// `AHEAD` for RK4's midpoint and end (see [`HistoryStore::cached_at`]).
    #[inline(always)]
    pub(crate) fn fill<const AHEAD: bool>(
        &self,
        t: f64,
        side: Side,
        store: &HistoryStore,
        specs: &[ReaderSpec],
        state: &[ReaderState],
    ) {
        let mut any_special = false;
        let linked = !store.latches.is_empty();
        let per_reader = state
            .iter()
            .zip(&self.delays)
            .zip(&self.slots)
            .zip(&self.special);
        for (r, (((st, delay), slot), special)) in per_reader.enumerate() {
            let (d, rate) = st.delay_and_rate(t, &self.sines, specs, r);
            delay.set((d, rate));
            // A link reader with a packet in use reads it (`Delayed::read_into`), not the
            // channel.
            if linked && st.latch.is_some_and(|k| store.latches[k].latched.get()) {
                continue;
            }
            // Only `OUT` and `PENDING` are written: a flag left from an earlier point is
            // settled by a read (`Delayed::settle` locates again), at no cost to the others.
            if st.on_demand {
                special.set(PENDING);
                any_special = true;
            } else if self.fill_one::<AHEAD>(st, t - d, side, store, slot) {
                special.set(OUT);
                any_special = true;
            }
        }
        if !store.latches.is_empty() {
            self.fill_links(t, store, state);
        }
        self.any_special.set(any_special);
        self.id.set(0); // given on request (`Delayed::point_id`)
        self.ready.set(true);
    }

    /// The readers behind packet links before their first packet: the channel's history (at
    /// `t − T(t)` while that is negative, else just before `t = 0`). With a packet in use a
    /// read goes to the latch itself ([`Delayed::read_into`]), which holds its value and
    /// send time.
    #[inline(never)]
    fn fill_links(&self, t: f64, store: &HistoryStore, state: &[ReaderState]) {
        for l in &store.latches {
            if l.latched.get() {
                continue;
            }
            let st = &state[l.reader];
            if t - self.delays[l.reader].get().0 >= 0.0 {
                let out = &self.values[st.at..st.at + st.dim];
                store.past_into(st.channel, st.offset, -0.0, out);
            }
        }
    }

    /// Writes a reader's values at its delayed time `s` (its lookup starting at `slot`); true
    /// when `s` is outside the window.
    #[inline(always)]
    fn fill_one<const AHEAD: bool>(
        &self,
        st: &ReaderState,
        s: f64,
        side: Side,
        store: &HistoryStore,
        slot: &Cell<usize>,
    ) -> bool {
        let out = &self.values[st.at..st.at + st.dim];
        if let Some((at, theta)) = store.cached_at::<AHEAD>(s, side, slot) {
            store.values_into(at, st.hist_offset, theta, out);
            return false;
        }
        Self::fill_located(out, st, store.locate_walk(s, side, slot), store)
    }

    /// [`Gather::fill_one`] off the fast path: the history (a constant, or a function of the
    /// delayed time), a walk, or outside the window.
    #[inline(never)]
    fn fill_located(out: &[Cell<f64>], st: &ReaderState, loc: Loc, store: &HistoryStore) -> bool {
        match loc {
            Loc::History { s } => store.past_into(st.channel, st.offset, s, out),
            Loc::At { slot, theta, .. } => store.values_into(slot, st.hist_offset, theta, out),
            Loc::Out { .. } => {
                for o in out {
                    o.set(f64::NAN);
                }
                return true;
            }
        }
        false
    }
}

/// Read access to delayed channel values at the current evaluation time.
pub struct Delayed<'a> {
    pub(crate) t: f64,
    pub(crate) side: Side,
    pub(crate) store: &'a HistoryStore,
    pub(crate) readers: &'a [ReaderSpec],
    pub(crate) state: &'a [ReaderState],
    pub(crate) args: &'a SineArgs,
    /// This point's gathered reads (filled on the first read when stale).
    pub(crate) gather: &'a Gather,
    pub(crate) fault: &'a Cell<Option<Fault>>,
}

impl Delayed<'_> {
    fn note(&self, f: Fault) {
        if self.fault.get().is_none() {
            self.fault.set(Some(f));
        }
    }

    /// The evaluation time `t`, seconds.
    pub fn time_secs(&self) -> f64 {
        self.t
    }

    /// An identifier of the reads at this point: views with the same identifier read the same
    /// values through every reader (the same time, side and stored history, and the same
    /// packets in use), so a system may keep what it computed from them. RK4's stages 2 and 3
    /// share one, and so do stage 4 and the new node. Identifiers are not reused, across runs
    /// and integrators either.
    #[inline(always)]
    pub fn point_id(&self) -> u64 {
        let g = self.gather;
        if !g.ready.get() {
            self.fill();
        }
        if g.id.get() == 0 {
            g.id.set(self.store.next_point());
        }
        g.id.get()
    }

    /// The reader's delay `T(t)` at the evaluation time, seconds.
    #[inline(always)]
    pub fn delay_secs(&self, r: ReaderId) -> f64 {
        self.delay_and_rate(r).map_or(f64::NAN, |(d, _)| d)
    }

    /// The rate `dT/dt` of the reader's delay at the evaluation time ([`Delay::rate`]: exact
    /// for constants, sinusoids and their sums).
    #[inline(always)]
    pub fn delay_rate(&self, r: ReaderId) -> f64 {
        match self.delay_and_rate(r) {
            Some((_, rate)) if !rate.is_nan() => rate,
            Some(_) => self.readers[r.0].delay.rate(self.t),
            None => f64::NAN,
        }
    }

    /// Reader `r`'s `(T, Ṫ)` at this point (`Ṫ` NaN for a general model), or `None` and a
    /// fault for an unknown reader.
    #[inline(always)]
    fn delay_and_rate(&self, r: ReaderId) -> Option<(f64, f64)> {
        let st = self.reader(r)?;
        if !self.gather.ready.get() {
            self.fill();
        }
        if let Some(k) = st.latch {
            return Some(self.link_delay(r, k));
        }
        Some(self.gather.delays[r.0].get())
    }

    /// Reader `r`'s record and its gathered values at this point, or `None` (and a fault) for
    /// an unknown reader or a delayed time outside the stored window.
    #[inline(always)]
    fn gathered(&self, r: ReaderId) -> Option<(&ReaderState, &[Cell<f64>])> {
        let st = self.reader(r)?;
        let g = self.gather;
        if !g.ready.get() {
            self.fill();
        }
        if let Some(k) = st.latch
            && let Some(v) = self.latched_values(k)
        {
            return Some((st, v));
        }
        if self.unreadable(r, st) {
            return None;
        }
        Some((st, &g.values[st.at..st.at + st.dim]))
    }

    /// Behind link `k`: the packet in use, as the integrator latched it at its last event
    /// (`None` before the first packet).
    #[inline(always)]
    fn latched_values(&self, k: usize) -> Option<&[Cell<f64>]> {
        let l = &self.store.latches[k];
        l.latched.get().then_some(&l.values[..])
    }

    /// Behind link `k`: the age of the packet in use as reader `r`'s delay (before the first
    /// packet, the channel's `T(t)`). Out of line: `delay_secs`/`delay_rate` stay small.
    #[inline(never)]
    fn link_delay(&self, r: ReaderId, k: usize) -> (f64, f64) {
        let l = &self.store.latches[k];
        if l.latched.get() {
            (self.t - l.send_secs.get(), f64::NAN)
        } else {
            self.gather.delays[r.0].get()
        }
    }

    /// Reader `r`'s record, or `None` and a fault for an id from another layout.
    #[inline(always)]
    fn reader(&self, r: ReaderId) -> Option<&ReaderState> {
        let st = self.state.get(r.0);
        if st.is_none() {
            self.note(Fault::UnknownReader { index: r.0 });
        }
        st
    }

    /// Gathers this point, computing its sines unless the integrator set them (one copy of
    /// the loop per side, so the side tests fold away).
    #[inline(never)]
    fn fill(&self) {
        let (g, t) = (self.gather, self.t);
        if !g.sines_ready.get() {
            self.args.eval(t, &g.sines);
            g.sines_set();
        }
        let (store, specs, state) = (self.store, self.readers, self.state);
        match self.side {
            Side::Left => g.fill::<false>(t, Side::Left, store, specs, state),
            Side::Right => g.fill::<false>(t, Side::Right, store, specs, state),
        }
    }

    /// Whether reader `r` has no values at this point (outside the window, a fault noted),
    /// after locating it if it is pending: one load for the point, one for the reader only
    /// when some reader at the point is `OUT` or `PENDING`.
    #[inline(always)]
    fn unreadable(&self, r: ReaderId, st: &ReaderState) -> bool {
        let g = self.gather;
        g.any_special.get() && g.special[r.0].get() != 0 && self.settle(r, st)
    }

    /// A reader that is `OUT` or `PENDING` at this point: a pending one is located and
    /// interpolated now; true (and a fault noted) when its delayed time is outside the window.
    #[inline(never)]
    fn settle(&self, r: ReaderId, st: &ReaderState) -> bool {
        let g = self.gather;
        if g.special[r.0].get() == PENDING {
            let (d, _) = g.delays[r.0].get();
            let (store, slot) = (self.store, &g.slots[r.0]);
            let out = g.fill_one::<false>(st, self.t - d, self.side, store, slot);
            g.special[r.0].set(if out { OUT } else { 0 });
        }
        if g.special[r.0].get() != OUT {
            return false;
        }
        let Loc::Out { from, to } = self.locate(r) else {
            g.special[r.0].set(0);
            return false;
        };
        self.note_out(r, st, from, to);
        true
    }

    /// Notes that reader `r`'s delayed time lies outside the stored window `[from, to]`.
    #[cold]
    fn note_out(&self, r: ReaderId, st: &ReaderState, from: f64, to: f64) {
        self.note(Fault::OutOfRange {
            channel: st.channel,
            t: self.t - self.gather.delays[r.0].get().0,
            from,
            to,
        });
    }

    /// Where reader `r`'s delayed time `t - T(t)` falls (the point is gathered).
    fn locate(&self, r: ReaderId) -> Loc {
        let (delay, _) = self.gather.delays[r.0].get();
        self.store
            .locate(self.t - delay, self.side, &self.gather.slots[r.0])
    }

    /// Writes the channel value `y(t - T(t))` seen by reader `r` into `out` (length = channel
    /// dimension). On misuse `out` is filled with NaN and the step reports an error.
    #[inline(always)]
    pub fn read_into(&self, r: ReaderId, out: &mut [f64]) {
        match self.gathered(r) {
            Some((_, v)) if out.len() == v.len() => copy_cells(out, v),
            Some((st, _)) => self.wrong_length(st.channel, out),
            None => out.fill(f64::NAN),
        }
    }

    /// [`Delayed::read_into`] and [`Delayed::delay_rate`] of one reader at once: writes
    /// `y(t - T(t))` into `out` and returns `dT/dt` (the reader checked once, not twice).
    #[inline(always)]
    pub fn read_into_with_rate(&self, r: ReaderId, out: &mut [f64]) -> f64 {
        let Some(st) = self.reader(r) else {
            out.fill(f64::NAN);
            return f64::NAN;
        };
        let g = self.gather;
        if !g.ready.get() {
            self.fill();
        }
        let (latched, rate) = match st.latch {
            Some(k) => (self.latched_values(k), self.link_delay(r, k).1),
            None => (None, g.delays[r.0].get().1),
        };
        let values = match latched {
            Some(v) => Some(v),
            None if self.unreadable(r, st) => None,
            None => Some(&g.values[st.at..st.at + st.dim]),
        };
        match values {
            Some(v) if out.len() == v.len() => copy_cells(out, v),
            Some(_) => self.wrong_length(st.channel, out),
            None => out.fill(f64::NAN),
        }
        if rate.is_nan() {
            self.readers[r.0].delay.rate(self.t)
        } else {
            rate
        }
    }

    #[cold]
    fn wrong_length(&self, channel: usize, out: &mut [f64]) {
        self.note(Fault::WrongLength { channel });
        out.fill(f64::NAN);
    }

    /// Component `i` of the delayed value seen by reader `r` (NaN and an error on misuse).
    #[inline]
    pub fn read_component(&self, r: ReaderId, i: usize) -> f64 {
        let Some((st, v)) = self.gathered(r) else {
            return f64::NAN;
        };
        match v.get(i) {
            Some(c) => c.get(),
            None => {
                self.note(Fault::WrongLength {
                    channel: st.channel,
                });
                f64::NAN
            }
        }
    }

    /// The first component of reader `r`'s delayed value (convenient for scalar channels).
    #[inline]
    pub fn read(&self, r: ReaderId) -> f64 {
        self.read_component(r, 0)
    }

    /// Writes `dy/ds` at `s = t - T(t)` (the channel's own time derivative at the delayed time,
    /// not including the factor `1 - dT/dt`) into `out`. Zero in a constant history; a
    /// central difference in a function history ([`crate::History::Function`]).
    pub fn read_rate_into(&self, r: ReaderId, out: &mut [f64]) {
        self.store.rates_read.set(true);
        // One lookup for this reader (the point's gather holds values, not rates).
        let Some(st) = self.reader(r) else {
            out.fill(f64::NAN);
            return;
        };
        if !self.gather.ready.get() {
            self.fill();
        }
        let loc = self.locate(r);
        if let Loc::Out { from, to } = loc {
            self.note_out(r, st, from, to);
            out.fill(f64::NAN);
            return;
        }
        if out.len() != st.dim {
            self.wrong_length(st.channel, out);
            return;
        }
        match loc {
            Loc::History { s } => self.store.past_rate(st.channel, s, out),
            Loc::At { slot, theta, h } => {
                for (i, o) in out.iter_mut().enumerate() {
                    *o = self.store.rate(slot, st.hist_offset + i, theta, h);
                }
            }
            Loc::Out { .. } => unreachable!("handled above"),
        }
    }
}

/// `out[i] = v[i].get()` (same lengths), unrolled for the short lengths channels have.
#[inline(always)]
fn copy_cells(out: &mut [f64], v: &[Cell<f64>]) {
    match (out, v) {
        ([o0, o1, o2], [v0, v1, v2]) => (*o0, *o1, *o2) = (v0.get(), v1.get(), v2.get()),
        ([o0, o1], [v0, v1]) => (*o0, *o1) = (v0.get(), v1.get()),
        (out, v) => {
            for (o, c) in out.iter_mut().zip(v) {
                *o = c.get();
            }
        }
    }
}

/// Write access to the channel values at the current evaluation time.
pub struct Outputs<'a> {
    pub(crate) values: &'a mut [f64],
    pub(crate) channels: &'a [ChannelSpec],
    pub(crate) fault: &'a Cell<Option<Fault>>,
    /// Whether every channel is wanted (a recorded node, `t = 0`), or only the read ones.
    pub(crate) all: bool,
}

impl Outputs<'_> {
    fn note(&self, f: Fault) {
        if self.fault.get().is_none() {
            self.fault.set(Some(f));
        }
    }

    /// Whether channel `c`'s value is used at this evaluation: every channel at a node that is
    /// recorded (and at `t = 0`); elsewhere (a step's inner samples, the nodes between
    /// recordings) only the channels some reader reads. A system may skip computing a channel
    /// that is not wanted (a storage function recorded for output only, say); its stale value
    /// is never read nor recorded.
    #[inline]
    pub fn wants(&self, c: ChannelId) -> bool {
        self.all || self.channels.get(c.0).is_some_and(|ch| ch.read)
    }

    /// The channel's slice of values, to fill in place (empty and an error for an unknown id).
    #[inline]
    pub fn channel_mut(&mut self, c: ChannelId) -> &mut [f64] {
        match self.channels.get(c.0) {
            Some(ch) => &mut self.values[ch.offset..ch.offset + ch.dim],
            None => {
                self.note(Fault::UnknownChannel { index: c.0 });
                &mut []
            }
        }
    }

    /// Copies `v` into channel `c` (length must equal the channel dimension).
    #[inline]
    pub fn set(&mut self, c: ChannelId, v: &[f64]) {
        let dst = self.channel_mut(c);
        if dst.len() == v.len() {
            copy_short(dst, v);
        } else if !dst.is_empty() {
            dst.fill(f64::NAN);
            self.note(Fault::WrongLength { channel: c.0 });
        }
    }

    /// Sets component 0 of channel `c` (for scalar channels).
    #[inline]
    pub fn set_scalar(&mut self, c: ChannelId, v: f64) {
        if let Some(d) = self.channel_mut(c).first_mut() {
            *d = v;
        }
    }
}
