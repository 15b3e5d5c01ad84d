//! Ring buffers holding the recent past of every channel, one cubic per step interval.
//!
//! Each stored interval `[t_a, t_b]` (one RK4 step, possibly shortened to land on a breaking
//! point) keeps, for every component of a channel some reader reads, the cubic through the channel's values at
//! `θ = 0, 1/3, 2/3, 1` (`t = t_a + θ (t_b - t_a)`). The end values come from the step's nodes
//! (right limit at `t_a`, left limit at `t_b`), the inner two from the system's outputs
//! evaluated on a Hermite interpolant of the state (Hairer, Nørsett & Wanner, *Solving ODEs I*,
//! §II.6; Bellen & Zennaro, *Numerical Methods for DDEs*, §3.2, continuous extensions):
//! the quintic through `(x, f)` at the previous, current and new node when no breaking point
//! lies at `t_a`, else the cubic through `x_a, f_a, x_b, f_b`. A fixed step after a smooth one
//! evaluates the outputs once, at `θ = 1/2` on the quintic, and takes the inner two from the
//! quartic through that value, the step's ends, the previous node and one inner sample of the
//! previous step ([`HistoryStore::push_weighted`]; the integrator's module docs say when).
//!
//! Order: a continuous extension of uniform order `q` (local error `O(h^{q+1})`) under a
//! `p`-th order method gives global order `min(p, q + 1)` (Bellen & Zennaro, ch. 4); the
//! stored cubic has `q = 3`, so RK4 keeps order 4. Why the quintic for the inner samples: with
//! the cubic Hermite alone the interpolation error (`h^4 x''''/384` at mid-interval) dominates
//! RK4's own and depends on where `t - T` falls inside an interval, i.e. on `T mod dt`, so the
//! observed order for a delay like 0.3137 s wanders between 3.5 and 4.3 as `dt` halves; with
//! quintic-accurate samples the stored cubic's error is about nine times smaller and the
//! observed order is 4.0 ± 0.05. After a breaking point the cubic is used, so no interpolant
//! straddles a discontinuity.
//!
//! Because an interval never straddles a breaking point, a jump of an algebraic channel sits
//! on an interval boundary and each side is interpolated from its own data.
//!
//! Capacity is fixed at reset from the largest delay `T_M`: `ceil(T_M / dt)` intervals plus
//! the breaking points that can fall inside one window, plus three. Memory does not grow with
//! simulated time.

use std::cell::{Cell, RefCell};
use std::ops::Range;

use crate::channel::PastFn;

/// Which one-sided limit a read at a node should return.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Side {
    /// `lim s↑t`: used at the end of a step (RK4 stage 4, the new node's derivative/outputs).
    Left,
    /// `lim s↓t`: used at the start of a step and in its interior.
    Right,
}

/// Where a delayed time falls.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Loc {
    /// Before `t = 0`: use the channel's history (at the delayed time `s`).
    History { s: f64 },
    /// Inside the stored interval starting at coefficient offset `base` (per slot).
    At { slot: usize, theta: f64, h: f64 },
    /// Outside the stored window (older than kept, or in the future).
    Out { from: f64, to: f64 },
}

/// The time span of one stored interval.
#[derive(Debug, Default, Clone, Copy)]
struct Span {
    a: f64,
    b: f64,
    /// `1 / (b - a)` (a read multiplies instead of dividing).
    inv_h: f64,
}

#[derive(Debug, Default)]
pub(crate) struct HistoryStore {
    /// Maximum number of intervals kept.
    pub(crate) cap: usize,
    /// Intervals ever pushed since reset.
    pub(crate) count: usize,
    /// The slot the next push writes (`count % cap`, kept without a division).
    head: usize,
    /// Per slot; a slot not yet written is the empty span `[0, 0]`, which holds no time.
    spans: Vec<Span>,
    /// `cap * stride` cubic coefficients; `stride = 4 ×` the stored dimension.
    coef: Vec<f64>,
    stride: usize,
    /// The stored channels as runs `(offset in the flat channel vector, length)`, in order:
    /// only channels some reader reads are kept (the others matter at the nodes only).
    segments: Vec<(usize, usize)>,
    /// Values used for `t < 0`, flat over all channels.
    pub(crate) hist_values: Vec<f64>,
    /// Per channel, the function of a [`crate::History::Function`] (empty when no channel
    /// has one): read only when a delayed time falls before `t = 0`.
    pub(crate) past: Vec<Option<PastFn>>,
    /// Scratch for a function history's value (sized at reset to the largest channel).
    past_buf: RefCell<Vec<f64>>,
    /// Times closer than this are the same node.
    pub(crate) snap: f64,
    /// The values in use of the readers behind packet links (written by the integrator at
    /// events, copied by every gather).
    pub(crate) latches: Vec<Latch>,
    /// The last identifier given to a gathered point ([`crate::Delayed::point_id`]): counted
    /// from a block of its own for each integrator, never reset.
    pub(crate) points: Cell<u64>,
    /// Whether some reader has read a rate of the stored history
    /// ([`crate::Delayed::read_rate_into`]): then every step stores the cubic through its own
    /// samples at `θ = 1/3, 2/3` (see the integrator's `sample_midpoint`).
    pub(crate) rates_read: Cell<bool>,
}

/// The start of the next integrator's block of point identifiers (`2⁴⁰` points each).
static POINT_BLOCKS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);

impl HistoryStore {
    /// A store whose point identifiers no other store gives.
    pub(crate) fn new() -> Self {
        let block = POINT_BLOCKS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        Self {
            points: Cell::new(block << 40),
            ..Self::default()
        }
    }

    /// A new point identifier.
    #[inline(always)]
    pub(crate) fn next_point(&self) -> u64 {
        let id = self.points.get() + 1;
        self.points.set(id);
        id
    }
}

/// A link reader's value in use.
#[derive(Debug, Default)]
pub(crate) struct Latch {
    pub(crate) reader: usize,
    /// `false` before the first packet (the reader sees the channel's history).
    pub(crate) latched: Cell<bool>,
    /// The send time of the packet in use, s.
    pub(crate) send_secs: Cell<f64>,
    pub(crate) values: Vec<Cell<f64>>,
}

impl HistoryStore {
    /// Clears and sizes the buffers for `segments` of the `total_dim` channel components
    /// (allocates; called from reset only).
    pub(crate) fn reset(
        &mut self,
        cap: usize,
        total_dim: usize,
        segments: &[(usize, usize)],
        snap: f64,
    ) {
        self.cap = cap.max(1);
        self.count = 0;
        self.head = 0;
        self.segments.clear();
        self.segments.extend_from_slice(segments);
        self.stride = 4 * segments.iter().map(|&(_, len)| len).sum::<usize>();
        self.spans.clear();
        self.spans.resize(self.cap, Span::default());
        self.coef.clear();
        self.coef.resize(self.cap * self.stride, 0.0);
        self.hist_values.clear();
        self.hist_values.resize(total_dim, 0.0);
        self.past.clear();
        self.snap = snap;
        self.rates_read.set(false);
    }

    /// Sets the function histories, `past[c]` for channel `c` (allocates; from reset only).
    pub(crate) fn set_past(&mut self, past: Vec<Option<PastFn>>, max_dim: usize) {
        self.past = if past.iter().any(Option::is_some) {
            past
        } else {
            Vec::new()
        };
        let buf = self.past_buf.get_mut();
        buf.clear();
        buf.resize(2 * max_dim, 0.0);
    }

    /// Values of a channel (offset `offset`, `out.len()` components) at `s < 0`: its function
    /// history at `s` or its stored constant.
    #[inline(always)]
    pub(crate) fn past_into(&self, channel: usize, offset: usize, s: f64, out: &[Cell<f64>]) {
        match self.past.get(channel) {
            Some(Some(f)) => {
                let mut buf = self.past_buf.borrow_mut();
                let v = &mut buf[..out.len()];
                f.eval(s, v);
                for (o, &x) in out.iter().zip(v.iter()) {
                    o.set(x);
                }
            }
            _ => {
                for (o, &v) in out
                    .iter()
                    .zip(&self.hist_values[offset..offset + out.len()])
                {
                    o.set(v);
                }
            }
        }
    }

    /// Time derivative of a channel's history at `s < 0`: zero for a constant, the central
    /// difference `(f(s + δ) − f(s − δ)) / 2δ`, `δ = 1e-5 max(1, |s|)` (error ~1e-10 of the
    /// function's scale), for a function history.
    pub(crate) fn past_rate(&self, channel: usize, s: f64, out: &mut [f64]) {
        let Some(Some(f)) = self.past.get(channel) else {
            out.fill(0.0);
            return;
        };
        let mut buf = self.past_buf.borrow_mut();
        let (hi, lo) = buf.split_at_mut(out.len());
        let d = 1e-5 * s.abs().max(1.0);
        f.eval(s + d, hi);
        f.eval(s - d, &mut lo[..out.len()]);
        for ((o, a), b) in out.iter_mut().zip(hi.iter()).zip(lo.iter()) {
            *o = (a - b) / (2.0 * d);
        }
    }

    /// Number of intervals currently stored.
    pub(crate) fn len(&self) -> usize {
        self.count.min(self.cap)
    }

    /// Time span `[oldest start, newest end]` of the stored intervals.
    pub(crate) fn span(&self) -> Option<(f64, f64)> {
        if self.count == 0 {
            return None;
        }
        let oldest = self.count - self.len();
        Some((
            self.spans[oldest % self.cap].a,
            self.spans[(self.count - 1) % self.cap].b,
        ))
    }

    /// The end of the interval the next push overwrites (`None` while the ring has room).
    pub(crate) fn overwritten_end(&self) -> Option<f64> {
        (self.count >= self.cap).then(|| self.spans[self.head].b)
    }

    /// Stores the interval `[ta, tb]` from the channel samples at θ = 0, 1/3, 2/3, 1 (flat
    /// over all channels; the stored segments are taken).
    pub(crate) fn push(
        &mut self,
        ta: f64,
        tb: f64,
        y0: &[f64],
        y1: &[f64],
        y2: &[f64],
        y3: &[f64],
    ) {
        self.push_segments(ta, tb, |c, r| {
            let samples = y0[r.clone()].iter().zip(&y1[r.clone()]).zip(&y2[r.clone()]);
            for ((out, ((&p0, &v1), &v2)), &v3) in c.chunks_exact_mut(4).zip(samples).zip(&y3[r]) {
                // Newton forward differences on the nodes s = 3θ = 0, 1, 2, 3, expanded in θ.
                let d1 = v1 - p0;
                let d2 = v2 - 2.0 * v1 + p0;
                let d3 = v3 - 3.0 * v2 + 3.0 * v1 - p0;
                out.copy_from_slice(&[p0, 3.0 * d1 - 1.5 * d2 + d3, 4.5 * (d2 - d3), 4.5 * d3]);
            }
        });
    }

    /// Stores the interval `[ta, tb]` as the cubic `y_a + Σ_k θᵏ Σ_j m[k−1][j] y[j]` from five
    /// samples `y = [y_p, y_i, y_a, y_m, y_b]` (flat over all channels; the stored segments
    /// are taken; the weights are the integrator's `quartic_push_weights`).
    pub(crate) fn push_weighted(&mut self, ta: f64, tb: f64, y: [&[f64]; 5], m: &[[f64; 5]; 3]) {
        let row = |w: &[f64; 5], v: [f64; 5]| {
            w[0] * v[0] + w[1] * v[1] + w[2] * v[2] + w[3] * v[3] + w[4] * v[4]
        };
        self.push_segments(ta, tb, |c, r| {
            let len = r.len();
            let [p, i, a, s, b] = y.map(|v| &v[r.clone()]);
            for (k, out) in c.chunks_exact_mut(4).enumerate().take(len) {
                let v = [p[k], i[k], a[k], s[k], b[k]];
                out.copy_from_slice(&[v[2], row(&m[0], v), row(&m[1], v), row(&m[2], v)]);
            }
        });
    }

    /// The next slot for `[ta, tb]`: `fill(coefficients, channel range)` per stored segment
    /// (four coefficients per component), then the slot counts as stored.
    #[inline(always)]
    fn push_segments(&mut self, ta: f64, tb: f64, mut fill: impl FnMut(&mut [f64], Range<usize>)) {
        let slot = self.head;
        self.spans[slot] = Span {
            a: ta,
            b: tb,
            inv_h: 1.0 / (tb - ta),
        };
        let coef = &mut self.coef[slot * self.stride..(slot + 1) * self.stride];
        let mut at = 0;
        for &(o, len) in &self.segments {
            fill(&mut coef[4 * at..4 * (at + len)], o..o + len);
            at += len;
        }
        self.count += 1;
        self.head = if slot + 1 == self.cap { 0 } else { slot + 1 };
    }

    /// Finds the interval holding time `s`: the reader's cached slot or the next one when `s`
    /// is inside it or on the node the side asks for (what regular steps with a constant or
    /// slowly varying delay meet), else [`HistoryStore::locate_walk`].
    #[inline(always)]
    pub(crate) fn locate(&self, s: f64, side: Side, cache: &Cell<usize>) -> Loc {
        match self.cached_span(s, side, cache) {
            Some((slot, span)) => Self::at(slot, span, s),
            None => self.locate_walk(s, side, cache),
        }
    }

    /// The fast path of a read: when `s` lies in the cached slot or the next one, that slot
    /// and `s`'s position θ in it; else `None` and nothing changes (the caller then walks,
    /// [`HistoryStore::locate_walk`]). With `AHEAD` the next slot is tried first: a point that
    /// moves on by one step per step (RK4's midpoint and end, whose delayed times move on by
    /// about one interval) is found there by one test instead of two.
    #[inline(always)]
    pub(crate) fn cached_at<const AHEAD: bool>(
        &self,
        s: f64,
        side: Side,
        cache: &Cell<usize>,
    ) -> Option<(usize, f64)> {
        let (slot, span) = if AHEAD {
            self.next_span(s, side, cache)?
        } else {
            self.cached_span(s, side, cache)?
        };
        Some((slot, ((s - span.a) * span.inv_h).clamp(0.0, 1.0)))
    }

    /// [`HistoryStore::cached_span`] trying the slot after the cached one first.
    #[inline(always)]
    fn next_span(&self, s: f64, side: Side, cache: &Cell<usize>) -> Option<(usize, &Span)> {
        let slot = cache.get();
        let next = if slot + 1 >= self.cap { 0 } else { slot + 1 };
        match self.spans.get(next) {
            Some(sp) if Self::inside(sp, s, side, self.snap) => {
                cache.set(next);
                Some((next, sp))
            }
            _ => self
                .spans
                .get(slot)
                .filter(|sp| Self::inside(sp, s, side, self.snap))
                .map(|sp| (slot, sp)),
        }
    }

    /// The reader's cached slot or the next one, whichever holds `s` (the cache follows);
    /// any slot holding `s` is the right one (stored intervals never overlap), so the cache is
    /// only a slot.
    #[inline(always)]
    fn cached_span(&self, s: f64, side: Side, cache: &Cell<usize>) -> Option<(usize, &Span)> {
        let holds = |slot: usize| {
            self.spans
                .get(slot)
                .filter(|sp| Self::inside(sp, s, side, self.snap))
                .map(|sp| (slot, sp))
        };
        let slot = cache.get();
        holds(slot).or_else(|| {
            let next = if slot + 1 >= self.cap { 0 } else { slot + 1 };
            let hit = holds(next);
            if hit.is_some() {
                cache.set(next);
            }
            hit
        })
    }

    /// Whether `s` lies in `span` as `side` sees its ends (a right limit belongs to the
    /// interval starting at a node, a left limit to the one ending there).
    #[inline(always)]
    fn inside(span: &Span, s: f64, side: Side, snap: f64) -> bool {
        match side {
            Side::Right => s >= span.a - snap && s < span.b - snap,
            Side::Left => s > span.a + snap && s <= span.b + snap,
        }
    }

    /// `s` as a fraction of interval `slot` (clamped: `s` may miss the ends by round-off).
    #[inline(always)]
    fn at(slot: usize, span: &Span, s: f64) -> Loc {
        Loc::At {
            slot,
            theta: ((s - span.a) * span.inv_h).clamp(0.0, 1.0),
            h: span.b - span.a,
        }
    }

    /// Finds the interval holding time `s`, walking from the reader's cached slot.
    #[inline(never)]
    pub(crate) fn locate_walk(&self, s: f64, side: Side, cache: &Cell<usize>) -> Loc {
        let snap = self.snap;
        let in_history = match side {
            Side::Right => s < -snap,
            Side::Left => s <= snap,
        };
        if in_history {
            return Loc::History { s };
        }
        if self.count == 0 {
            return if s <= snap {
                Loc::History { s }
            } else {
                Loc::Out { from: 0.0, to: 0.0 }
            };
        }
        let cap = self.cap;
        let oldest = self.count - self.len();
        let newest = self.count - 1;
        // Absolute interval number of the cached slot (the oldest if the slot is unwritten);
        // walking keeps number and slot in step.
        let mut slot = cache.get().min(cap - 1);
        let back = (newest % cap + cap - slot) % cap;
        let mut j = match newest.checked_sub(back) {
            Some(j) if j >= oldest => j,
            _ => {
                slot = oldest % cap;
                oldest
            }
        };
        // A reader read again after many steps (on demand, say) starts far from `s`: jump by
        // the cached interval's length (regular steps land on or next to `s`'s interval),
        // then walk. The interval found does not depend on where the walk starts.
        let cached = self.spans[slot];
        let ahead = ((s - cached.a) / (cached.b - cached.a)).floor();
        if ahead.abs() >= 2.0 && ahead.is_finite() {
            let target = (j as f64 + ahead).clamp(oldest as f64, newest as f64) as usize;
            (j, slot) = (target, target % cap);
        }
        let mut span;
        loop {
            span = self.spans[slot];
            let below = match side {
                Side::Right => s < span.a,
                Side::Left => s <= span.a,
            };
            let above = match side {
                Side::Right => s >= span.b,
                Side::Left => s > span.b,
            };
            if below && j > oldest {
                j -= 1;
                slot = if slot == 0 { cap - 1 } else { slot - 1 };
            } else if above && j < newest {
                j += 1;
                slot = if slot + 1 == cap { 0 } else { slot + 1 };
            } else {
                break;
            }
        }
        if s < span.a - snap || s > span.b + snap {
            // Before the first interval ever stored: s is in [-snap, 0), read at θ = 0.
            if j == 0 && s < span.a && s >= -snap {
                cache.set(slot);
                return Self::at(slot, &span, s);
            }
            let from = self.spans[oldest % cap].a;
            let to = self.spans[newest % cap].b;
            return Loc::Out { from, to };
        }
        // A delayed time that should sit exactly on a node may miss it by round-off; take the
        // requested side's interval then.
        match side {
            Side::Right if span.b - s <= snap && j < newest => {
                slot = if slot + 1 == cap { 0 } else { slot + 1 };
            }
            Side::Left if s - span.a <= snap && j > oldest => {
                slot = if slot == 0 { cap - 1 } else { slot - 1 };
            }
            _ => {}
        }
        cache.set(slot);
        Self::at(slot, &self.spans[slot], s)
    }

    /// Values of stored components `offset..offset + out.len()` in a located interval.
    #[inline(always)]
    pub(crate) fn values_into(&self, slot: usize, offset: usize, theta: f64, out: &[Cell<f64>]) {
        let at = slot * self.stride + 4 * offset;
        let coef = &self.coef[at..at + 4 * out.len()];
        let eval = |c: &[f64]| c[0] + theta * (c[1] + theta * (c[2] + theta * c[3]));
        // Channels of one to three components (most of them) without the general loop's setup.
        match out {
            [o] => o.set(eval(coef)),
            [o0, o1] => {
                o0.set(eval(&coef[..4]));
                o1.set(eval(&coef[4..]));
            }
            [o0, o1, o2] => {
                o0.set(eval(&coef[..4]));
                o1.set(eval(&coef[4..8]));
                o2.set(eval(&coef[8..]));
            }
            _ => {
                for (o, c) in out.iter().zip(coef.chunks_exact(4)) {
                    o.set(eval(c));
                }
            }
        }
    }

    /// Time derivative of stored component `k` in a located interval of length `h`.
    #[inline]
    pub(crate) fn rate(&self, slot: usize, k: usize, theta: f64, h: f64) -> f64 {
        let c = &self.coef[slot * self.stride + 4 * k..slot * self.stride + 4 * k + 4];
        (c[1] + theta * (2.0 * c[2] + theta * 3.0 * c[3])) / h
    }
}
