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

/// What a read needs of its reader, gathered at construction so a read chases no indices, and
/// the reader's two caches (one bounds check and one cache line per read).
#[derive(Debug, Clone)]
pub(crate) struct ReaderState {
    /// Index of the channel read.
    pub(crate) channel: usize,
    /// Offset of the channel in the flat channel vector.
    pub(crate) offset: usize,
    /// Channel dimension.
    pub(crate) dim: usize,
    /// The delay when it is constant (NaN otherwise: ask the model).
    pub(crate) constant_delay: f64,
    /// Where this reader found its value at the last evaluation point.
    pub(crate) memo: Cell<Memo>,
    /// The interval of its last lookup, `(absolute number, slot)`: where the next walk starts.
    pub(crate) interval: Cell<(usize, usize)>,
}

/// The last location found for a reader, valid for one evaluation point: RK4 reads twice at
/// `t + h/2` (stages 2 and 3) and twice at `t + h` (stage 4 and the new node), so half the
/// lookups are repeats. The integrator numbers its evaluation points (a new number whenever
/// the time, the side or the stored history changes): a memo holds for the number it was
/// made at.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Memo {
    pub(crate) point: u64,
    pub(crate) loc: Loc,
}

impl Memo {
    pub(crate) const EMPTY: Self = Self {
        point: 0,
        loc: Loc::History,
    };
}

/// Read access to delayed channel values at the current evaluation time.
pub struct Delayed<'a> {
    pub(crate) t: f64,
    pub(crate) side: Side,
    /// Number of this evaluation point (never 0, which marks an empty memo).
    pub(crate) point: u64,
    pub(crate) store: &'a HistoryStore,
    pub(crate) readers: &'a [ReaderSpec],
    pub(crate) state: &'a [ReaderState],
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

    /// Where reader `r`'s delayed time falls (memoized per evaluation point).
    #[inline(always)]
    fn locate(&self, r: ReaderId) -> Option<(&ReaderState, Loc)> {
        let Some(st) = self.state.get(r.0) else {
            self.note(Fault::UnknownReader { index: r.0 });
            return None;
        };
        let m = st.memo.get();
        if m.point == self.point {
            return Some((st, m.loc));
        }
        self.locate_new(r, st).map(|loc| (st, loc))
    }

    /// The first lookup of reader `r` at this evaluation point.
    #[inline(always)]
    fn locate_new(&self, r: ReaderId, st: &ReaderState) -> Option<Loc> {
        let delay = if st.constant_delay.is_nan() {
            self.readers[r.0].delay.delay_secs(self.t)
        } else {
            st.constant_delay
        };
        let s = self.t - delay;
        let loc = self.store.locate(s, self.side, &st.interval);
        if let Loc::Out { from, to } = loc {
            self.note(Fault::OutOfRange {
                channel: st.channel,
                t: s,
                from,
                to,
            });
            return None;
        }
        st.memo.set(Memo {
            point: self.point,
            loc,
        });
        Some(loc)
    }

    /// Writes the channel value `y(t - T(t))` seen by reader `r` into `out` (length = channel
    /// dimension). On misuse `out` is filled with NaN and the step reports an error.
    #[inline(always)]
    pub fn read_into(&self, r: ReaderId, out: &mut [f64]) {
        match self.locate(r) {
            Some((st, loc)) if out.len() == st.dim => match loc {
                Loc::History => {
                    let hist = &self.store.hist_values[st.offset..st.offset + st.dim];
                    for (o, &v) in out.iter_mut().zip(hist) {
                        *o = v;
                    }
                }
                Loc::At { slot, theta, .. } => self.store.values_into(slot, st.offset, theta, out),
                Loc::Out { .. } => unreachable!("filtered in locate"),
            },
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
        let Some((st, loc)) = self.locate(r) else {
            return f64::NAN;
        };
        if i >= st.dim {
            self.note(Fault::WrongLength {
                channel: st.channel,
            });
            return f64::NAN;
        }
        match loc {
            Loc::History => self.store.hist_values[st.offset + i],
            Loc::At { slot, theta, .. } => self.store.value(slot, st.offset + i, theta),
            Loc::Out { .. } => unreachable!("filtered in locate"),
        }
    }

    /// The first component of reader `r`'s delayed value (convenient for scalar channels).
    #[inline]
    pub fn read(&self, r: ReaderId) -> f64 {
        self.read_component(r, 0)
    }

    /// Writes `dy/ds` at `s = t - T(t)` (the channel's own time derivative at the delayed time,
    /// not including the factor `1 - dT/dt`) into `out`. Zero in the history.
    pub fn read_rate_into(&self, r: ReaderId, out: &mut [f64]) {
        let Some((st, loc)) = self.locate(r) else {
            out.fill(f64::NAN);
            return;
        };
        if out.len() != st.dim {
            self.note(Fault::WrongLength {
                channel: st.channel,
            });
            out.fill(f64::NAN);
            return;
        }
        match loc {
            Loc::History => out.fill(0.0),
            Loc::At { slot, theta, h } => {
                for (i, o) in out.iter_mut().enumerate() {
                    *o = self.store.rate(slot, st.offset + i, theta, h);
                }
            }
            Loc::Out { .. } => unreachable!("filtered in locate"),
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
