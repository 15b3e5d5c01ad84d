//! The breaking-point schedule: the times where some channel or the state has a
//! discontinuity in a low derivative, on which the integrator lands a (shortened) step.
//!
//! Method (Bellen & Zennaro, *Numerical Methods for DDEs*, §3.1 "the discontinuity
//! propagation" and §4.1; Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.17): start from
//! `t = 0`, where a zero or constant history makes every channel jump (order 0) and an
//! initial-state history makes its derivative jump (order 1). A channel with a discontinuity
//! of order `k` at `xi`, read through delay `T`, is discontinuous at the root `t` of
//! `t - T(t) = xi` ([`crate::DelayModel::arrival_secs`]); there the reader's value has order
//! `k`, so the state (and every state channel) gets order `k + 1`, while an algebraic channel
//! that the read feeds keeps order `k`. Which algebraic channels a reader feeds can be declared
//! with [`Layout::set_reader_feeds`]; undeclared, it is assumed to feed all of them.
//!
//! A break is propagated while the read channel's order is `<= max_order`. The default
//! `max_order = 3` lands every jump in `x, x', ..., x''''`: the first three would cut RK4 to
//! orders 1–3, the fourth only adds an `O(h^4)` term. For state channels with constant delays
//! this is all sums of up to 4 delays (3 for an initial-state history); through algebraic
//! channels jumps never smooth, so all sums of delays up to `t_end` are kept, limited by
//! `max_breaking_points`.

use std::cmp::{Ordering, Reverse};
use std::collections::BinaryHeap;

use crate::channel::{ChannelKind, History, Layout};
use crate::delay::DelayModel;
use crate::error::DdeError;

const NONE: u32 = u32::MAX;

/// A discontinuity of order `k` in group `g` at time `t`. Group 0 is the state together with
/// every state channel; group `1 + i` is the `i`-th algebraic channel.
#[derive(Debug, Clone, Copy)]
struct Event {
    t: f64,
    g: usize,
    k: u32,
}

impl PartialEq for Event {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o) == Ordering::Equal
    }
}
impl Eq for Event {}
impl PartialOrd for Event {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Event {
    fn cmp(&self, o: &Self) -> Ordering {
        self.t
            .total_cmp(&o.t)
            .then(self.g.cmp(&o.g))
            .then(self.k.cmp(&o.k))
    }
}

/// Sorted breaking points in `(0, t_end)`, merged within `tol`.
///
/// Events are processed in time order; all events within `tol` of each other form one
/// breaking point, with the lowest order per group. A group's discontinuity of order
/// `k <= max_order` is carried by every reader of that group to the reader's arrival time,
/// where it gives the state order `k + 1` and the algebraic channels the reader feeds
/// ([`Layout::set_reader_feeds`]; all of them unless declared) order `k`.
pub(crate) fn schedule(
    layout: &Layout,
    t_end: f64,
    max_order: u32,
    limit: usize,
    tol: f64,
) -> Result<Vec<f64>, DdeError> {
    let mut group_of = Vec::with_capacity(layout.channels.len());
    let mut n_alg = 0;
    for c in &layout.channels {
        if c.kind == ChannelKind::Algebraic {
            n_alg += 1;
            group_of.push(n_alg);
        } else {
            group_of.push(0);
        }
    }
    let all_alg: Vec<usize> = (1..=n_alg).collect();
    let feeds: Vec<Vec<usize>> = layout
        .readers
        .iter()
        .map(|r| match &r.feeds {
            Some(list) => list
                .iter()
                .map(|&c| group_of[c])
                .filter(|&g| g > 0)
                .collect(),
            None => all_alg.clone(),
        })
        .collect();
    let mut heap = BinaryHeap::new();
    for (c, spec) in layout.channels.iter().enumerate() {
        // A history that meets the channel's value at t = 0 (held, or a function checked to
        // match) makes only its derivative jump.
        let k = if matches!(spec.history, History::InitialState | History::Function(_)) {
            1
        } else {
            0
        };
        heap.push(Reverse(Event {
            t: 0.0,
            g: group_of[c],
            k,
        }));
    }
    let mut order = vec![NONE; n_alg + 1];
    let mut touched: Vec<usize> = Vec::new();
    let mut times: Vec<f64> = Vec::new();
    while let Some(Reverse(first)) = heap.pop() {
        let t0 = first.t;
        touched.clear();
        let note = |e: Event, order: &mut Vec<u32>, touched: &mut Vec<usize>| {
            if order[e.g] == NONE {
                touched.push(e.g);
            }
            order[e.g] = order[e.g].min(e.k);
        };
        note(first, &mut order, &mut touched);
        while let Some(Reverse(e)) = heap.peek().copied() {
            if e.t > t0 + tol {
                break;
            }
            heap.pop();
            note(e, &mut order, &mut touched);
        }
        if t0 > tol {
            times.push(t0);
            if times.len() > limit {
                return Err(DdeError::TooManyBreakingPoints { limit });
            }
        }
        for &g in &touched {
            let k = order[g];
            order[g] = NONE;
            if k > max_order {
                continue;
            }
            for (ri, r) in layout.readers.iter().enumerate() {
                if group_of[r.channel] != g {
                    continue;
                }
                let t = r.delay.arrival_secs(t0);
                if t.is_nan() || t >= t_end - tol {
                    continue;
                }
                heap.push(Reverse(Event { t, g: 0, k: k + 1 }));
                for &a in &feeds[ri] {
                    heap.push(Reverse(Event { t, g: a, k }));
                }
            }
        }
        if heap.len() > 16 * limit.max(1024) {
            return Err(DdeError::TooManyBreakingPoints { limit });
        }
    }
    Ok(times)
}

/// Largest number of breaking points inside any window of length `w`.
pub(crate) fn max_in_window(breaks: &[f64], w: f64) -> usize {
    let mut best = 0;
    let mut lo = 0;
    for hi in 0..breaks.len() {
        while breaks[hi] - breaks[lo] > w {
            lo += 1;
        }
        best = best.max(hi - lo + 1);
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Delay;

    #[test]
    fn constant_delays_give_sums_up_to_the_depth() {
        let mut l = Layout::new();
        let c = l
            .add_channel("x", 1, ChannelKind::State, History::Zero)
            .unwrap();
        l.add_reader(c, Delay::constant(1.0).unwrap()).unwrap();
        l.add_reader(c, Delay::constant(0.3).unwrap()).unwrap();
        let b = schedule(&l, 100.0, 3, 1000, 1e-12).unwrap();
        // orders 0..=3 propagate: sums of 1..=4 delays, i*1.0 + j*0.3 with 1 <= i + j <= 4
        let mut want: Vec<f64> = Vec::new();
        for i in 0..=4 {
            for j in 0..=4 - i {
                if i + j >= 1 {
                    want.push(i as f64 + 0.3 * j as f64);
                }
            }
        }
        want.sort_by(f64::total_cmp);
        want.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        assert_eq!(b.len(), want.len(), "{b:?}");
        for (x, y) in b.iter().zip(&want) {
            assert!((x - y).abs() < 1e-12);
        }
        assert_eq!(max_in_window(&[0.1, 0.2, 1.0, 1.05, 1.1], 0.11), 3);
    }

    #[test]
    fn declared_feeds_prune_the_schedule() {
        // A wave loop a -> b -> a with time-varying delays: undeclared, every reader is
        // assumed to feed every algebraic channel and the compositions multiply.
        let build = |declare: bool| {
            let mut l = Layout::new();
            let a = l
                .add_channel("a", 1, ChannelKind::Algebraic, History::Zero)
                .unwrap();
            let b = l
                .add_channel("b", 1, ChannelKind::Algebraic, History::Zero)
                .unwrap();
            let ra = l
                .add_reader(a, Delay::sinusoid(0.5, 0.1, 1.0, 0.0).unwrap())
                .unwrap();
            let rb = l
                .add_reader(b, Delay::sinusoid(0.6, 0.1, 2.0, 0.0).unwrap())
                .unwrap();
            if declare {
                l.set_reader_feeds(ra, &[b]).unwrap();
                l.set_reader_feeds(rb, &[a]).unwrap();
            }
            l
        };
        let pruned = schedule(&build(true), 20.0, 3, 10_000, 1e-12).unwrap();
        // Two chains (from a's and b's switch-on), one break per hop of >= 0.4 s.
        assert!(pruned.len() <= 2 * 50, "{}", pruned.len());
        assert!(matches!(
            schedule(&build(false), 20.0, 3, 10_000, 1e-12),
            Err(DdeError::TooManyBreakingPoints { .. })
        ));
    }

    #[test]
    fn algebraic_jumps_do_not_smooth() {
        let mut l = Layout::new();
        let a = l
            .add_channel("a", 1, ChannelKind::Algebraic, History::Zero)
            .unwrap();
        l.add_reader(a, Delay::constant(0.7).unwrap()).unwrap();
        let b = schedule(&l, 10.0, 3, 1000, 1e-12).unwrap();
        assert_eq!(b.len(), 14);
        assert!(matches!(
            schedule(&l, 10.0, 3, 5, 1e-12),
            Err(DdeError::TooManyBreakingPoints { limit: 5 })
        ));
    }
}
