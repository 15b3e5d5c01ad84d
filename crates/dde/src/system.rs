//! The [`System`] trait a delay system implements, and the two views the integrator hands to
//! it: [`Delayed`] (read channels at `t - T(t)`) and [`Outputs`] (write channel values at `t`).
//!
//! Both views only index into buffers the integrator owns, so a callback never allocates.
//! Misuse inside a callback (an id from another layout, a slice of the wrong length, a read
//! outside the stored window) does not panic: it is remembered and the current step returns
//! the matching [`crate::DdeError`].

use std::cell::Cell;

use crate::channel::{ChannelId, ChannelSpec, ReaderId, ReaderSpec};
use crate::delay::DelayModel;
use crate::history::{HistoryStore, Loc, Side};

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

/// What a read needs of its reader, gathered at construction so a read chases no indices.
#[derive(Debug, Clone)]
pub(crate) struct ReaderState {
    /// Index of the channel read.
    pub(crate) channel: usize,
    /// Offset of the channel in the flat channel vector.
    pub(crate) offset: usize,
    /// Channel dimension.
    pub(crate) dim: usize,
    /// Offset of this reader's values in a [`Gather`].
    pub(crate) at: usize,
    /// The delay when it is constant (NaN otherwise: ask the model).
    pub(crate) constant_delay: f64,
    /// The history slot of its last lookup: where the next one starts.
    pub(crate) slot: Cell<usize>,
}

impl ReaderState {
    /// This reader's delay at `t` (`r` is its index in `specs`).
    #[inline(always)]
    fn delay(&self, t: f64, specs: &[ReaderSpec], r: usize) -> f64 {
        if self.constant_delay.is_nan() {
            specs[r].delay.delay_secs(t)
        } else {
            self.constant_delay
        }
    }

    /// Where this reader's delayed time `t - T(t)` falls (`r` is its index in `specs`).
    #[inline(always)]
    fn locate(
        &self,
        t: f64,
        side: Side,
        store: &HistoryStore,
        specs: &[ReaderSpec],
        r: usize,
    ) -> Loc {
        store.locate(t - self.delay(t, specs, r), side, &self.slot)
    }
}

/// Every reader's delayed value at one evaluation point, located and interpolated in one
/// pass: RK4 reads twice at `t + h/2` (stages 2 and 3) and twice at `t + h` (stage 4 and the
/// new node), so each of those points is gathered once, when the step starts, and its reads
/// are copies. Other points (the inner samples of a step, breaking points, `t = 0`) are
/// gathered on their first read, if any: the integrator marks that gather stale whenever the
/// time, the side or the stored history changes.
#[derive(Debug, Default)]
pub(crate) struct Gather {
    /// Whether `values` hold the current point's reads.
    pub(crate) ready: Cell<bool>,
    /// Whether some reader's delayed time fell outside the stored window (its values are NaN;
    /// reading it is a fault).
    any_out: Cell<bool>,
    /// Flat over readers: reader `r` at `state[r].at .. + dim`.
    values: Vec<Cell<f64>>,
}

impl Gather {
    /// Sizes the buffers for `readers` (allocates; called from construction only).
    pub(crate) fn new(state: &[ReaderState]) -> Self {
        let len = state.last().map_or(0, |st| st.at + st.dim);
        Self {
            ready: Cell::new(false),
            any_out: Cell::new(false),
            values: vec![Cell::new(0.0); len],
        }
    }

    /// Locates and interpolates every reader at time `t` (as `side` sees a node).
    #[inline(always)]
    pub(crate) fn fill(
        &self,
        t: f64,
        side: Side,
        store: &HistoryStore,
        specs: &[ReaderSpec],
        state: &[ReaderState],
    ) {
        let mut any_out = false;
        for (r, st) in state.iter().enumerate() {
            any_out |= self.fill_one(st, t, side, store, specs, r);
        }
        self.any_out.set(any_out);
        self.ready.set(true);
    }

    /// Writes reader `r`'s values at `t`; true when its delayed time is outside the window.
    #[inline(always)]
    fn fill_one(
        &self,
        st: &ReaderState,
        t: f64,
        side: Side,
        store: &HistoryStore,
        specs: &[ReaderSpec],
        r: usize,
    ) -> bool {
        let out = &self.values[st.at..st.at + st.dim];
        let s = t - st.delay(t, specs, r);
        if store.read_cached(s, side, &st.slot, st.offset, out) {
            return false;
        }
        Self::fill_located(out, st, store.locate_walk(s, side, &st.slot), store)
    }

    /// [`Gather::fill_one`] off the fast path: the history (a constant, or a function of the
    /// delayed time), a walk, or outside the window.
    #[inline(never)]
    fn fill_located(out: &[Cell<f64>], st: &ReaderState, loc: Loc, store: &HistoryStore) -> bool {
        match loc {
            Loc::History { s } => store.past_into(st.channel, st.offset, s, out),
            Loc::At { slot, theta, .. } => store.values_into(slot, st.offset, theta, out),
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

    /// The reader's delay `T(t)` at the evaluation time, seconds.
    pub fn delay_secs(&self, r: ReaderId) -> f64 {
        match self.readers.get(r.0) {
            Some(spec) => spec.delay.delay_secs(self.t),
            None => {
                self.note(Fault::UnknownReader { index: r.0 });
                f64::NAN
            }
        }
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
        if g.any_out.get() && self.out_of_range(r, st) {
            return None;
        }
        Some((st, &g.values[st.at..st.at + st.dim]))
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

    /// Gathers this point (one copy of the loop per side, so the side tests fold away).
    #[inline(never)]
    fn fill(&self) {
        let (g, t) = (self.gather, self.t);
        match self.side {
            Side::Left => g.fill(t, Side::Left, self.store, self.readers, self.state),
            Side::Right => g.fill(t, Side::Right, self.store, self.readers, self.state),
        }
    }

    /// Whether reader `r`'s delayed time fell outside the window (noted as a fault).
    #[cold]
    fn out_of_range(&self, r: ReaderId, st: &ReaderState) -> bool {
        let Loc::Out { from, to } = st.locate(self.t, self.side, self.store, self.readers, r.0)
        else {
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
            t: self.t - st.delay(self.t, self.readers, r.0),
            from,
            to,
        });
    }

    /// Writes the channel value `y(t - T(t))` seen by reader `r` into `out` (length = channel
    /// dimension). On misuse `out` is filled with NaN and the step reports an error.
    #[inline(always)]
    pub fn read_into(&self, r: ReaderId, out: &mut [f64]) {
        match self.gathered(r) {
            Some((_, v)) if out.len() == v.len() => {
                for (o, c) in out.iter_mut().zip(v) {
                    *o = c.get();
                }
            }
            Some((st, _)) => self.wrong_length(st.channel, out),
            None => out.fill(f64::NAN),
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
        // One lookup for this reader (the point's gather holds values, not rates).
        let Some(st) = self.reader(r) else {
            out.fill(f64::NAN);
            return;
        };
        let loc = st.locate(self.t, self.side, self.store, self.readers, r.0);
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
                    *o = self.store.rate(slot, st.offset + i, theta, h);
                }
            }
            Loc::Out { .. } => unreachable!("handled above"),
        }
    }
}

/// Write access to the channel values at the current evaluation time.
pub struct Outputs<'a> {
    pub(crate) values: &'a mut [f64],
    pub(crate) channels: &'a [ChannelSpec],
    pub(crate) fault: &'a Cell<Option<Fault>>,
    /// An inner sample of a step (θ = 1/3, 2/3) rather than a node.
    pub(crate) inner: bool,
}

impl Outputs<'_> {
    fn note(&self, f: Fault) {
        if self.fault.get().is_none() {
            self.fault.set(Some(f));
        }
    }

    /// Whether channel `c`'s value is used at this evaluation: always at a node (recording,
    /// divergence checks); at the inner samples of a step only when some reader reads the
    /// channel. A system may skip computing a channel that is not wanted (a storage function
    /// recorded for output only, say); its stale value is never read.
    #[inline]
    pub fn wants(&self, c: ChannelId) -> bool {
        !self.inner || self.channels.get(c.0).is_some_and(|ch| ch.read)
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
            dst.copy_from_slice(v);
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
