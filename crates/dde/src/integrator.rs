//! The RK4 delay integrator: [`Params`], [`Integrator`], [`Status`], [`Recording`]; fixed step,
//! or steps chosen from a tolerance ([`Tolerance`]: an estimate at no extra evaluation, the
//! step rejected and tried again shorter, every landing kept).
//!
//! One step from node `t_a` to `t_b` (`h = t_b - t_a`, the fixed `dt` unless shortened to land
//! on a breaking point) is classic RK4 (Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.1),
//! with delayed channel values at the stage times read from the history
//! (Bellen & Zennaro, *Numerical Methods for DDEs*, §3.2: "standard approach", a continuous
//! ODE method plus interpolation of the past):
//!
//! ```text
//! k1 = f(t_a,       x_a)                 reads taken as right limits
//! k2 = f(t_a + h/2, x_a + h/2 k1)
//! k3 = f(t_a + h/2, x_a + h/2 k2)
//! k4 = f(t_b,       x_a + h k3)          reads taken as left limits
//! x_b = x_a + h/6 (k1 + 2 k2 + 2 k3 + k4)
//! f_b = f(t_b, x_b)                      left limit; also next step's k1 unless t_b is a break
//! ```
//!
//! `f_b` and the channels at `t_b` are one evaluation point ([`System::rhs_and_outputs`]).
//! Then the step's cubic is pushed to the history (see the `history` module): the cubic
//! through the channels at `θ = 0, 1/3, 2/3, 1`. In a fixed-step run whose previous step lies
//! in the same smooth segment, the channels are evaluated once inside the step, at the
//! midpoint on the state's quintic Hermite interpolant and through the stages' own reads
//! there, and the values at `θ = 1/3, 2/3` are those of the quartic through the previous
//! node, one inner sample of the previous step, and the step's start, midpoint and end
//! (`O(h⁵)` from the channel's own values, so the stored cubic keeps its `O(h⁴)`). Otherwise
//! (after `t = 0` and each breaking point, with error control, for channels that are the
//! state itself, [`Layout::add_state_channel`] covering it, whose samples cost no evaluation,
//! or when a system reads the history's rates, [`Delayed::read_rate_into`]: differentiated,
//! the quartic's stencil across two steps has a growing parasitic mode) the channels are
//! evaluated at `θ = 1/3, 2/3` themselves. At a breaking point
//! the right limits `f(t_b+, x_b)` and the outputs are evaluated again. The delays are
//! evaluated once per point (each sinusoid's argument once, and inside a step by angle
//! addition from `t_a`, see the `delay` module's `SineArgs`).
//!
//! Because every delay is at least one step, all reads of a step fall in already stored
//! intervals: the scheme is explicit and needs no iteration. A step allocates nothing: all
//! stage buffers, the history and the recording are sized in [`Integrator::reset`].

use std::cell::Cell;
use std::ops::ControlFlow;

use crate::breaks;
use crate::channel::build_link;
use crate::channel::{ClockId, History, Layout};
use crate::delay::{DelayModel, SineArgs};
use crate::error::{DdeError, Divergence};
use crate::history::{HistoryStore, Latch, Loc, Side};
use crate::system::{DelayTerm, Delayed, Fault, Gather, Outputs, ReaderState, System};
use netrobots_links::{EnergyHold, Hold, Link, Reading};

/// Builds the read view from disjoint fields, so the stage buffers can be borrowed mutably.
/// `$gather` holds the point's reads: the same gather serves only the same time, side and
/// stored history (mark it stale otherwise, see [`Integrator::stale`]).
macro_rules! delayed {
    ($s:ident, $t:expr, $side:expr, $gather:expr) => {
        Delayed {
            t: $t,
            side: $side,
            gather: $gather,
            store: &$s.store,
            readers: &$s.layout.readers,
            state: &$s.reader_state,
            args: &$s.sine_args,
            fault: &$s.fault,
        }
    };
}

/// The offsets of a step the sines of the delays are rotated by: `h/3, h/2, 2h/3, h` (the
/// inner samples, the midpoint, the end), in [`SineArgs::rotations`]' layout.
const ROTATIONS: usize = 4;

/// The sines at a node are computed directly at least every this many nodes (else rotated from
/// the previous node's, [`Integrator::step_sines`]): 32 rotations in a row move them by at most
/// about 64 ulps.
const SINES_DIRECT_EVERY: u32 = 32;

/// Integration parameters.
///
/// ```
/// use netrobots_dde::Params;
/// let p = Params { dt_secs: 0.01, record_every: 10, ..Params::default() };
/// assert_eq!(p.max_break_order, Some(3));
/// assert!(p.max_abs_state.is_infinite());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    /// Fixed step `dt`, seconds. Must be finite and > 0 and no longer than the shortest delay.
    /// Default `1e-3`.
    pub dt_secs: f64,
    /// Record the state (and channels) every `record_every` regular steps, and at the end.
    /// Must be >= 1. Default `1`.
    pub record_every: usize,
    /// The run stops as [`Status::Diverged`] when some `|x_i|` exceeds this (state units).
    /// Default `f64::INFINITY` (only non-finite values stop it).
    pub max_abs_state: f64,
    /// Highest derivative order of a channel discontinuity that is tracked and landed on (see
    /// the crate docs); `None` disables breaking points (plain fixed grid). Default `Some(3)`.
    pub max_break_order: Option<u32>,
    /// Limit on the number of breaking points before `t_end`; more is a setup error.
    /// Default `100_000`.
    pub max_breaking_points: usize,
    /// Whether the recording also keeps every channel's value. Default `true`.
    pub record_channels: bool,
    /// Error control: `None` (the default) integrates with the fixed step `dt_secs`; `Some`
    /// chooses each step from a local error estimate (see [`Tolerance`]). Then `dt_secs` no
    /// longer is the step: the recording grid is `record_every × dt_secs` (the same times as the
    /// fixed-step run records), a grid time inside a step is recorded from the step's Hermite
    /// interpolant (a step that would end on a breaking point, or pass two grid times, lands
    /// on the grid time instead), and the history is sized as for
    /// the fixed step `dt_secs` (`T_M / dt_secs` steps within the longest delay `T_M`, plus the
    /// landings; more ends the run with [`DdeError::HistoryFull`]).
    pub tolerance: Option<Tolerance>,
}

/// Error control of the step ([`Params::tolerance`]).
///
/// Each step's local error is estimated from the embedded third-order solution
/// `x̂_b = x_a + h/6 (k1 + 2 k2 + 2 k3 + f(t_b, x_b))` (the FSAL evaluation at the new node,
/// which the history needs anyway, in place of `k4`; weights `b̂ = (1/6, 1/3, 1/3, 0, 1/6)` on
/// the nodes `c = (0, 1/2, 1/2, 1, 1)`): `e_i = h/6 |k4_i − f_i(t_b, x_b)|`, measured in the max
/// norm of `e_i / (atol + rtol max(|x_a,i|, |x_b,i|))`. A step passes when that is ≤ 1; RK4's
/// fourth-order solution is kept (local extrapolation). The next step is
/// `h · (ρ/err)^0.075 (err_prev/err)^0.1` after an accepted step (PI control, `err_prev` the last
/// accepted step's error, `ρ = 0.9⁴`), `h · 0.9 err^(-1/4)` after a rejection (no growth then),
/// each within `[0.2 h, 5 h]`, capped at the
/// largest step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    /// Relative tolerance (dimensionless), finite and > 0.
    pub rtol: f64,
    /// Absolute tolerance (state units), finite and > 0.
    pub atol: f64,
    /// Largest step, seconds (`∞`: no limit of its own). The step is also capped at the shortest
    /// delay (so every delayed read falls in a stored interval). Default `∞`.
    pub max_step_secs: f64,
    /// Smallest step the error test may ask for, seconds: asking for less ends the run with
    /// [`DdeError::StepTooSmall`] (a singularity, or a stiffness the tolerance cannot be met
    /// through). `0` (the default): `1e-6 ×` the largest step.
    pub min_step_secs: f64,
}

impl Tolerance {
    /// `rtol`, `atol` with the default step limits.
    pub fn new(rtol: f64, atol: f64) -> Self {
        Self {
            rtol,
            atol,
            max_step_secs: f64::INFINITY,
            min_step_secs: 0.0,
        }
    }
}

impl Default for Params {
    fn default() -> Self {
        Self {
            dt_secs: 1e-3,
            record_every: 1,
            max_abs_state: f64::INFINITY,
            max_break_order: Some(3),
            max_breaking_points: 100_000,
            record_channels: true,
            tolerance: None,
        }
    }
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Status {
    /// Reached `t_end`.
    Finished,
    /// Stopped at `t_secs` (the node where the problem was seen).
    Diverged {
        /// Time of the node, seconds.
        t_secs: f64,
        /// What went wrong.
        reason: Divergence,
    },
    /// The system ended the run at a tick of one of its clocks ([`System::sample`] returned
    /// `Break`), at `t_secs`; what was recorded before is kept.
    Stopped {
        /// The tick's time, seconds.
        t_secs: f64,
    },
}

/// Result of one [`Integrator::step`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepOutcome {
    /// More steps to go.
    Continue,
    /// The run is over.
    Done(Status),
}

/// Recorded samples, preallocated at reset: times, states, (optionally) channel values, and
/// for every reader behind a packet link what it was sent, what it uses and that value's age.
///
/// Channel values at a breaking point are recorded as right limits.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    times_secs: Vec<f64>,
    states: Vec<f64>,
    channels: Vec<f64>,
    state_dim: usize,
    channel_dim: usize,
    /// Per sample, per link reader (in [`Recording::link_columns`] order): `sent` (dim),
    /// `received` (dim), `age` (1).
    links: Vec<f64>,
    link_dim: usize,
    link_columns: Vec<LinkColumns>,
}

/// Where one packet-link reader's samples sit in a [`Recording`]'s rows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LinkColumns {
    /// The reader behind the link.
    pub reader: crate::ReaderId,
    /// Its channel's dimension.
    pub dim: usize,
    /// Offset of its `2 dim + 1` values in a row.
    at: usize,
}

/// One recorded sample of a packet-link reader.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkSample<'a> {
    /// The sender's channel at the sample time (what a packet sent then would carry).
    pub sent: &'a [f64],
    /// The value the reader uses: the packet in use (zeroed where its hold has expired); NaN
    /// before the first packet, when the reader still sees the channel's history.
    pub received: &'a [f64],
    /// The age of the value in use, `t − send time`, s (NaN before the first packet).
    pub age_secs: f64,
}

impl Recording {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.times_secs.len()
    }
    /// Whether nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.times_secs.is_empty()
    }
    /// Sample times, seconds.
    pub fn times_secs(&self) -> &[f64] {
        &self.times_secs
    }
    /// All states, row-major (`len() x state_dim`).
    pub fn states(&self) -> &[f64] {
        &self.states
    }
    /// State of sample `i`.
    pub fn state(&self, i: usize) -> &[f64] {
        &self.states[i * self.state_dim..(i + 1) * self.state_dim]
    }
    /// All channel values, row-major (`len() x total_channel_dim`), empty when not recorded.
    pub fn channels(&self) -> &[f64] {
        &self.channels
    }
    /// The flat channel values of sample `i` (index with [`Layout::channel_offset`]).
    pub fn channel_values(&self, i: usize) -> &[f64] {
        &self.channels[i * self.channel_dim..(i + 1) * self.channel_dim]
    }
    /// The packet-link readers recorded, in layout order.
    pub fn link_columns(&self) -> &[LinkColumns] {
        &self.link_columns
    }
    /// Reader `r`'s link at sample `i` (`None`: it has no link).
    pub fn link_sample(&self, i: usize, r: crate::ReaderId) -> Option<LinkSample<'_>> {
        let c = self.link_columns.iter().find(|c| c.reader == r)?;
        let row = &self.links[i * self.link_dim + c.at..][..2 * c.dim + 1];
        Some(LinkSample {
            sent: &row[..c.dim],
            received: &row[c.dim..2 * c.dim],
            age_secs: row[2 * c.dim],
        })
    }
    /// Length of one state row.
    pub fn state_dim(&self) -> usize {
        self.state_dim
    }
}

/// A reader's packet link during a run.
#[derive(Debug)]
struct LinkRun {
    reader: usize,
    link: Link,
    /// `hold = "energy"`: the receiver's tank.
    tank: Option<EnergyHold>,
    /// The packet latched last.
    seq: Option<u64>,
    zero: Vec<bool>,
    /// History slot of the last latch's lookup.
    cache: Cell<usize>,
    /// Whether the zeroed components are zero now (an expiry or a dry tank since the last packet).
    zeroed: bool,
    /// The reading's first [`LINK_LOG_CHANGES`] changes: rows `[t, send time, values…]`.
    log: Vec<f64>,
}

/// How many changes of a link reader's value [`Integrator::link_log`] keeps (the first ones:
/// a few seconds of a 1 kHz link, enough to draw its steps).
pub const LINK_LOG_CHANGES: usize = 2048;

impl LinkRun {
    /// Logs the reading from `t` on (capacity reserved at reset: never reallocates).
    fn log_change(&mut self, t: f64, send: f64, values: &[Cell<f64>]) {
        let row = 2 + values.len();
        if self.log.len() + row <= self.log.capacity() {
            self.log.push(t);
            self.log.push(send);
            self.log.extend(values.iter().map(Cell::get));
        }
    }
}

/// The first changes of a link reader's value ([`Integrator::link_log`]): from `t_secs[k]` on
/// the reader uses `values(k)`, carried by the packet sent at `send_secs[k]`.
#[derive(Debug, Clone, Copy)]
pub struct LinkLog<'a> {
    rows: &'a [f64],
    dim: usize,
}

impl LinkLog<'_> {
    /// Number of changes logged (at most [`LINK_LOG_CHANGES`]).
    pub fn len(&self) -> usize {
        self.rows.len() / (self.dim + 2)
    }
    /// Whether nothing was logged.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }
    /// Change `k`: its time, the packet's send time (s) and the values used from then on.
    pub fn change(&self, k: usize) -> (f64, f64, &[f64]) {
        let row = &self.rows[k * (self.dim + 2)..(k + 1) * (self.dim + 2)];
        (row[0], row[1], &row[2..])
    }
}

/// A clock's next tick `t_k = offset + k period`.
#[derive(Debug, Clone, Copy)]
struct Tick {
    period: f64,
    offset: f64,
    k: u64,
    t_next: f64,
}

impl Tick {
    /// The time of tick `k` (a product, not a running sum: no drift).
    fn at(&self, k: u64) -> f64 {
        self.offset + k as f64 * self.period
    }
}

/// When tick `k` of `clock`, held on a channel, reaches `reader` (`t − T(t) = t_k`).
#[derive(Debug, Clone, Copy)]
struct Arrival {
    reader: usize,
    clock: usize,
    k: u64,
    t_next: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Idle,
    Running,
    Done(Status),
}

/// The fixed-step RK4 integrator for a [`System`] over a [`Layout`].
///
/// ```
/// use netrobots_dde::{ChannelKind, Delay, Delayed, History, Integrator, Layout, Outputs, Params, Status, System};
///
/// // x'(t) = -x(t - 1), x = 1 for t <= 0
/// struct Lag { ch: netrobots_dde::ChannelId, r: netrobots_dde::ReaderId }
/// impl System for Lag {
///     fn state_dim(&self) -> usize { 1 }
///     fn rhs(&mut self, _t: f64, _x: &[f64], d: &Delayed<'_>, dx: &mut [f64]) { dx[0] = -d.read(self.r); }
///     fn outputs(&mut self, _t: f64, x: &[f64], _d: &Delayed<'_>, out: &mut Outputs<'_>) { out.set(self.ch, x); }
/// }
/// let mut layout = Layout::new();
/// let ch = layout.add_channel("x", 1, ChannelKind::State, History::InitialState)?;
/// let r = layout.add_reader(ch, Delay::constant(1.0)?)?;
/// let mut sys = Lag { ch, r };
/// let mut integ = Integrator::new(layout, Params { dt_secs: 0.01, ..Params::default() })?;
/// assert_eq!(integ.run(&mut sys, &[1.0], 2.0)?, Status::Finished);
/// let x2 = integ.state()[0]; // exact: 1 - 2 + 1/2 = -0.5
/// assert!((x2 + 0.5).abs() < 1e-10);
/// # Ok::<(), netrobots_dde::DdeError>(())
/// ```
#[derive(Debug)]
pub struct Integrator {
    layout: Layout,
    params: Params,
    /// `max_abs_state²` for the divergence check (`None`: no bound).
    max_abs_sq: Option<f64>,
    n: usize,
    // node state
    t: f64,
    x: Vec<f64>,
    f_right: Vec<f64>,
    y_right: Vec<f64>,
    // stage buffers
    xs: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    x_new: Vec<f64>,
    f_new: Vec<f64>,
    /// Previous node (start of the previous step) and its right-limit derivative.
    x_prev: Vec<f64>,
    f_prev: Vec<f64>,
    h_prev: f64,
    prev_valid: bool,
    /// With error control: the previous step's midpoint stage `k3` (its quadrature check).
    k3_prev: Vec<f64>,
    y13: Vec<f64>,
    y23: Vec<f64>,
    y_left: Vec<f64>,
    /// A fixed-step step's channels at its midpoint (see [`Integrator::step`]), the previous
    /// node's (right limits) and one inner sample of the previous step, at `pi_at` of it.
    y_mid: Vec<f64>,
    y_p: Vec<f64>,
    y_pi: Vec<f64>,
    pi_at: f64,
    // history
    store: HistoryStore,
    /// Per reader: channel slice, stored offset, how its delay is evaluated.
    reader_state: Vec<ReaderState>,
    /// The distinct arguments of the sinusoidal delays.
    sine_args: SineArgs,
    /// Their `(sin, cos)` at the current node `t_a`.
    sines_a: Vec<Cell<(f64, f64)>>,
    /// How many rotations `sines_a` are away from a direct evaluation, and the same for the
    /// step's end `t_b` (see [`Integrator::step_sines`]).
    sines_age: u32,
    sines_end_age: u32,
    /// The step length the rotations are for, and `(sin ωδ, cos ωδ)` per argument for
    /// `δ = h/3, h/2, 2h/3, h` (see [`SineArgs`]).
    rot_h: f64,
    rotations: Vec<(f64, f64)>,
    /// The channels the history stores (those some reader reads), as runs of the flat vector.
    segments: Vec<(usize, usize)>,
    /// Reads at the step's midpoint `t_a + h/2` (stages 2, 3), at its end `t_b` (stage 4, the
    /// new node) and at any other point (inner samples, breaking points, reset).
    g_mid: Gather,
    g_end: Gather,
    g_aux: Gather,
    /// Channels that are state slices: `(state start, channel offset, dim)`.
    state_slices: Vec<(usize, usize, usize)>,
    /// The state entries the inner samples need, as sorted disjoint runs `(start, end)`: those
    /// the outputs read ([`Layout::set_outputs_state`]) and the state channels' slices (set at
    /// reset).
    sampled_state: Vec<(usize, usize)>,
    /// Whether `sampled_state` is the whole state.
    sample_all: bool,
    /// Whether some channel is not a state slice (then `System::outputs` is called).
    call_outputs: bool,
    /// `Some(start)` when the channels, in order, are exactly `x[start..start + total_dim]`:
    /// the step's interval is then stored straight from the state's Hermite data.
    whole_slice: Option<usize>,
    /// Quintic Hermite weights at θ = 1/3, 2/3 for the last step-length ratio `a`.
    quintic_cache: (f64, [[f64; 6]; 2]),
    /// The same at θ = 1/2, and the stored cubic's weights on the channels' five samples
    /// ([`quartic_push_weights`]), for the last `(a, pi_at)`.
    mid_cache: (f64, [f64; 6]),
    push_cache: ((f64, f64), [[f64; 5]; 3]),
    /// With error control: the history check's weights (before the factors `h`) for the last
    /// step-length ratio (see [`Integrator::dense_check_weights`]).
    dense_cache: (f64, [f64; 6]),
    fault: Cell<Option<Fault>>,
    // grid and schedule
    t_end: f64,
    last_node: usize,
    node: usize,
    /// Regular steps until the next recorded node.
    to_record: usize,
    breaks: Vec<f64>,
    next_break: usize,
    /// The clocks' next ticks and, per reader of a held channel, the next tick's arrival
    /// (see [`Layout::add_clock`]); `next_event` is the earliest of them (∞ without clocks).
    ticks: Vec<Tick>,
    arrivals: Vec<Arrival>,
    next_event: f64,
    /// The packet links of the readers that have one (built at each reset from their seeds).
    links: Vec<LinkRun>,
    snap: f64,
    steps: usize,
    recording: Recording,
    phase: Phase,
    /// Regular node `j` is at `(j · node_stride) · dt`: `node_stride` is 1 with the fixed step,
    /// `record_every` with error control (the regular nodes are then the recording grid).
    node_stride: usize,
    /// Regular nodes per recorded one (`record_every`, or 1 with error control).
    rec_every: usize,
    /// Error control's state (`None`: fixed step).
    adapt: Option<Adapt>,
    /// How far back a read may reach (the longest delay or link latency), seconds.
    reach: f64,
    /// The shortest delay of any reader or latency of any link (∞ without readers), seconds:
    /// every read at a node `t` is before `t` by at least this.
    shortest_delay: f64,
}

/// The step-size controller's state ([`Tolerance`]).
#[derive(Debug, Clone, Copy)]
struct Adapt {
    rtol: f64,
    atol: f64,
    /// Largest and smallest step, seconds.
    h_max: f64,
    h_min: f64,
    /// The next step the controller proposes (landings may shorten it).
    h: f64,
    rejected: usize,
    /// The scaled error of the last accepted step (≥ 1e-4), the PI controller's memory.
    err_prev: f64,
}

impl Integrator {
    /// Checks the parameters against the layout (step vs. shortest delay, delay rates) and
    /// creates an idle integrator.
    pub fn new(layout: Layout, params: Params) -> Result<Self, DdeError> {
        let dt = params.dt_secs;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(DdeError::InvalidParameter {
                name: "dt_secs",
                value: dt,
                why: "must be finite and > 0",
            });
        }
        if params.record_every == 0 {
            return Err(DdeError::InvalidParameter {
                name: "record_every",
                value: 0.0,
                why: "must be >= 1",
            });
        }
        if params.max_abs_state.is_nan() || params.max_abs_state <= 0.0 {
            return Err(DdeError::InvalidParameter {
                name: "max_abs_state",
                value: params.max_abs_state,
                why: "must be > 0 (use infinity for no bound)",
            });
        }
        let adapt = match params.tolerance {
            None => {
                layout.check_step(dt)?;
                None
            }
            Some(tol) => Some(Self::check_tolerance(&layout, &tol)?),
        };
        // The read channels, as merged runs, and each one's offset among them.
        let mut segments: Vec<(usize, usize)> = Vec::new();
        let mut hist_offset = vec![0; layout.channels.len()];
        let mut stored = 0;
        for (i, c) in layout.channels.iter().enumerate().filter(|(_, c)| c.read) {
            hist_offset[i] = stored;
            stored += c.dim;
            match segments.last_mut() {
                Some((o, len)) if *o + *len == c.offset => *len += c.dim,
                _ => segments.push((c.offset, c.dim)),
            }
        }
        let mut sine_args = SineArgs::default();
        let mut at = 0;
        let mut reader_state: Vec<ReaderState> = Vec::with_capacity(layout.readers.len());
        let mut latches = 0;
        for spec in &layout.readers {
            let ch = &layout.channels[spec.channel];
            let delay = DelayTerm::of(&spec.delay, &mut sine_args);
            at += ch.dim;
            // The latches are the linked readers' in layout order (`reset_links`).
            let latch = spec.link.is_some().then(|| {
                latches += 1;
                latches - 1
            });
            reader_state.push(ReaderState {
                channel: spec.channel,
                offset: ch.offset,
                hist_offset: hist_offset[spec.channel],
                dim: ch.dim,
                at: at - ch.dim,
                delay,
                on_demand: spec.on_demand && latch.is_none(),
                latch,
            });
        }
        // Adjacent slices that continue each other in both vectors are copied as one.
        let mut state_slices: Vec<(usize, usize, usize)> = Vec::new();
        for c in &layout.channels {
            let Some(start) = c.state_slice else { continue };
            match state_slices.last_mut() {
                Some((s, o, d)) if *s + *d == start && *o + *d == c.offset => *d += c.dim,
                _ => state_slices.push((start, c.offset, c.dim)),
            }
        }
        let call_outputs = layout.channels.iter().any(|c| c.state_slice.is_none());
        let whole_slice = match state_slices[..] {
            [(start, 0, dim)] if !call_outputs && dim == layout.total_dim => Some(start),
            _ => None,
        };
        Ok(Self {
            g_mid: Gather::new(&reader_state, &sine_args),
            g_end: Gather::new(&reader_state, &sine_args),
            g_aux: Gather::new(&reader_state, &sine_args),
            reader_state,
            sines_a: vec![Cell::new((0.0, 0.0)); sine_args.len()],
            sines_age: 0,
            sines_end_age: 0,
            rot_h: f64::NAN,
            rotations: vec![(0.0, 0.0); ROTATIONS * sine_args.len()],
            sine_args,
            segments,
            state_slices,
            sampled_state: Vec::new(),
            sample_all: true,
            call_outputs,
            whole_slice,
            layout,
            n: 0,
            t: 0.0,
            x: Vec::new(),
            f_right: Vec::new(),
            y_right: Vec::new(),
            xs: Vec::new(),
            k2: Vec::new(),
            k3: Vec::new(),
            k4: Vec::new(),
            x_new: Vec::new(),
            f_new: Vec::new(),
            x_prev: Vec::new(),
            f_prev: Vec::new(),
            h_prev: 0.0,
            prev_valid: false,
            k3_prev: Vec::new(),
            y13: Vec::new(),
            y23: Vec::new(),
            y_left: Vec::new(),
            y_mid: Vec::new(),
            y_p: Vec::new(),
            y_pi: Vec::new(),
            pi_at: 0.5,
            store: HistoryStore::new(),
            mid_cache: (-1.0, quintic_hermite_weights(-1.0, 0.5)),
            push_cache: ((-1.0, 0.5), quartic_push_weights(-1.0, 0.5)),
            dense_cache: (f64::NAN, [0.0; 6]),
            quintic_cache: (
                -1.0,
                [
                    quintic_hermite_weights(-1.0, 1.0 / 3.0),
                    quintic_hermite_weights(-1.0, 2.0 / 3.0),
                ],
            ),
            fault: Cell::new(None),
            t_end: 0.0,
            last_node: 0,
            node: 0,
            to_record: 1,
            breaks: Vec::new(),
            next_break: 0,
            ticks: Vec::new(),
            arrivals: Vec::new(),
            next_event: f64::INFINITY,
            links: Vec::new(),
            snap: 0.0,
            steps: 0,
            recording: Recording::default(),
            phase: Phase::Idle,
            node_stride: if adapt.is_some() {
                params.record_every
            } else {
                1
            },
            rec_every: if adapt.is_some() {
                1
            } else {
                params.record_every
            },
            adapt,
            reach: 0.0,
            shortest_delay: f64::INFINITY,
            max_abs_sq: (params.max_abs_state < f64::INFINITY)
                .then(|| params.max_abs_state.powi(2)),
            params,
        })
    }

    /// Checks a tolerance and derives the step limits: the largest step is
    /// `min(max_step_secs, shortest delay)`, the smallest `min_step_secs` or a hundredth of it.
    fn check_tolerance(layout: &Layout, tol: &Tolerance) -> Result<Adapt, DdeError> {
        let bad = |name, value, why| Err(DdeError::InvalidParameter { name, value, why });
        if !(tol.rtol.is_finite() && tol.rtol > 0.0) {
            return bad("tolerance.rtol", tol.rtol, "must be finite and > 0");
        }
        if !(tol.atol.is_finite() && tol.atol > 0.0) {
            return bad("tolerance.atol", tol.atol, "must be finite and > 0");
        }
        if tol.max_step_secs.is_nan() || tol.max_step_secs <= 0.0 {
            return bad("tolerance.max_step_secs", tol.max_step_secs, "must be > 0");
        }
        let shortest = layout
            .readers
            .iter()
            .map(|r| r.delay.min_delay_secs())
            .fold(f64::INFINITY, f64::min);
        let h_max = tol.max_step_secs.min(shortest);
        if !h_max.is_finite() {
            return bad(
                "tolerance.max_step_secs",
                tol.max_step_secs,
                "must be finite when no reader bounds the step by its delay",
            );
        }
        if h_max.is_nan() || h_max <= 0.0 {
            return bad(
                "tolerance.max_step_secs",
                h_max,
                "a reader's delay is not > 0",
            );
        }
        let h_min = if tol.min_step_secs == 0.0 {
            1e-6 * h_max
        } else {
            tol.min_step_secs
        };
        if !(h_min.is_finite() && h_min > 0.0 && h_min <= h_max) {
            return bad(
                "tolerance.min_step_secs",
                tol.min_step_secs,
                "must be finite, >= 0 and no longer than the largest step",
            );
        }
        layout.check_step(h_max)?;
        Ok(Adapt {
            rtol: tol.rtol,
            atol: tol.atol,
            h_max,
            h_min,
            h: h_max,
            rejected: 0,
            err_prev: 1.0,
        })
    }

    /// The layout.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }
    /// The parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }
    /// Current time, seconds.
    pub fn time_secs(&self) -> f64 {
        self.t
    }
    /// Current state.
    pub fn state(&self) -> &[f64] {
        &self.x
    }
    /// Current channel values (flat; right limits at a breaking point). Channels no reader
    /// reads are current at the recorded nodes only (see [`Outputs::wants`]).
    pub fn channel_values(&self) -> &[f64] {
        &self.y_right
    }
    /// The recording of the current (or last) run.
    pub fn recording(&self) -> &Recording {
        &self.recording
    }
    /// The breaking points of the current run, seconds (sorted, in `(0, t_end)`).
    pub fn breaking_points(&self) -> &[f64] {
        &self.breaks
    }
    /// Steps taken so far, including shortened ones.
    pub fn steps_taken(&self) -> usize {
        self.steps
    }
    /// Steps rejected by the error test so far (0 with the fixed step).
    pub fn steps_rejected(&self) -> usize {
        self.adapt.map_or(0, |a| a.rejected)
    }
    /// The largest and smallest step of error control, seconds (`None` with the fixed step).
    pub fn step_limits_secs(&self) -> Option<(f64, f64)> {
        self.adapt.map(|a| (a.h_max, a.h_min))
    }
    /// Number of step intervals currently held in the history.
    pub fn history_len(&self) -> usize {
        self.store.len()
    }
    /// Maximum number of step intervals the history can hold (fixed at reset).
    pub fn history_capacity(&self) -> usize {
        self.store.cap
    }
    /// Time span covered by the stored history, seconds (`None` before the first step).
    pub fn history_span_secs(&self) -> Option<(f64, f64)> {
        self.store.span()
    }

    fn fault_to_error(&self, f: Fault) -> DdeError {
        let name = |i: usize| {
            self.layout
                .channels
                .get(i)
                .map_or_else(|| format!("#{i}"), |c| c.name.clone())
        };
        match f {
            Fault::OutOfRange {
                channel,
                t,
                from,
                to,
            } => DdeError::HistoryOutOfRange {
                channel: name(channel),
                t_secs: t,
                from_secs: from,
                to_secs: to,
            },
            Fault::UnknownReader { index } => DdeError::UnknownId {
                what: "reader",
                index,
            },
            Fault::UnknownChannel { index } => DdeError::UnknownId {
                what: "channel",
                index,
            },
            Fault::WrongLength { channel } => DdeError::BadAccess {
                channel: name(channel),
                why: "slice length differs from the channel dimension",
            },
        }
    }

    /// The state entries the inner samples need (see `sampled_state`) for a state of `n`
    /// entries: with every channel a state slice, the channels' slice alone; else the outputs'
    /// entries and the state channels' slices, merged into sorted disjoint runs.
    fn sampled_runs(&self, n: usize) -> Vec<(usize, usize)> {
        let mut runs: Vec<(usize, usize)> = match (self.whole_slice, &self.layout.outputs_state) {
            (Some(s0), _) => vec![(s0, s0 + self.layout.total_dim)],
            (None, Some(r)) => std::iter::once((r.start, r.end.max(r.start)))
                .chain(self.state_slices.iter().map(|&(s, _, d)| (s, s + d)))
                .collect(),
            (None, None) => vec![(0, n)],
        };
        runs.sort_unstable();
        let mut merged: Vec<(usize, usize)> = Vec::with_capacity(runs.len());
        for (a, b) in runs.into_iter().filter(|&(a, b)| a < b) {
            match merged.last_mut() {
                Some((_, end)) if a <= *end => *end = (*end).max(b),
                _ => merged.push((a, b)),
            }
        }
        merged
    }

    /// Marks a gather stale: the next read through it gathers the new point.
    #[inline]
    fn stale(g: &Gather) {
        g.stale();
    }

    #[inline]
    fn take_fault(&mut self) -> Result<(), DdeError> {
        if self.fault.get().is_none() {
            return Ok(());
        }
        self.take_fault_slow()
    }

    #[cold]
    fn take_fault_slow(&mut self) -> Result<(), DdeError> {
        match self.fault.take() {
            Some(f) => {
                self.phase = Phase::Idle;
                Err(self.fault_to_error(f))
            }
            None => Ok(()),
        }
    }

    /// Time of regular node `j` (the last one is `t_end` itself).
    fn node_time(&self, j: usize) -> f64 {
        if j >= self.last_node {
            self.t_end
        } else {
            (j * self.node_stride) as f64 * self.params.dt_secs
        }
    }

    /// Starts a run at `t = 0` from `x0` up to `t_end_secs`: computes the breaking points, sizes
    /// the history and the recording (the only allocations of a run), evaluates the channels at
    /// `t = 0` (resolving initial-state histories) and records the first sample.
    pub fn reset<S: System + ?Sized>(
        &mut self,
        sys: &mut S,
        x0: &[f64],
        t_end_secs: f64,
    ) -> Result<(), DdeError> {
        let dt = self.params.dt_secs;
        if !(t_end_secs.is_finite() && t_end_secs > 0.0) {
            return Err(DdeError::InvalidParameter {
                name: "t_end_secs",
                value: t_end_secs,
                why: "must be finite and > 0",
            });
        }
        let n = sys.state_dim();
        if x0.len() != n {
            return Err(DdeError::DimensionMismatch {
                what: "initial state".into(),
                expected: n,
                got: x0.len(),
            });
        }
        for c in &self.layout.channels {
            if let Some(start) = c.state_slice
                && start + c.dim > n
            {
                return Err(DdeError::DimensionMismatch {
                    what: format!(
                        "state slice {start}..{} of channel '{}' (the state's dimension)",
                        start + c.dim,
                        c.name
                    ),
                    expected: n,
                    got: start + c.dim,
                });
            }
        }
        if let Some(r) = &self.layout.outputs_state
            && r.end > n
        {
            return Err(DdeError::DimensionMismatch {
                what: format!(
                    "state entries {}..{} read by the outputs (the state's dimension)",
                    r.start, r.end
                ),
                expected: n,
                got: r.end,
            });
        }
        self.sampled_state = self.sampled_runs(n);
        self.sample_all = self.sampled_state[..] == [(0, n)];
        self.n = n;
        self.t_end = t_end_secs;
        let grid = dt * self.node_stride as f64;
        self.last_node = ((t_end_secs / grid) - 1e-9).ceil().max(1.0) as usize;
        self.snap = 1e-9 * dt + 8.0 * f64::EPSILON * t_end_secs;
        self.breaks = match self.params.max_break_order {
            Some(k) => breaks::schedule(
                &self.layout,
                t_end_secs,
                k,
                self.params.max_breaking_points,
                self.snap,
            )?,
            None => Vec::new(),
        };
        // Breaks within `snap` of a regular node are landed at that node.
        self.next_break = 0;
        let mut t_m = self.layout.max_delay_secs();
        self.reset_links()?;
        self.shortest_delay = self.layout.min_delay_secs();
        for l in &self.links {
            // A packet is latched when it arrives: its send time is at most this far back.
            t_m = t_m.max(l.link.max_latency_secs());
            self.shortest_delay = self.shortest_delay.min(l.link.min_latency_secs());
        }
        // Steps in a window of the history: with the fixed step, t_m / dt regular ones plus one
        // per landing; with error control as many free steps, and each landing (a breaking
        // point, an event, a grid node) at most two (one halved step before it); more is
        // refused at the push (`HistoryFull`).
        self.reach = t_m;
        let step = self.adapt.map_or(dt, |a| a.h_max);
        let w = t_m + step;
        let extra = breaks::max_in_window(&self.breaks, w)
            + self.events_in_window(w)
            + self.link_events_in_window(w);
        let cap = if self.layout.reader_count() == 0 {
            1
        } else if self.adapt.is_some() {
            let grid_nodes = (w / grid).ceil() as usize + 1;
            (t_m / dt).ceil() as usize + 3 + 2 * (extra + grid_nodes)
        } else {
            (t_m / dt).ceil() as usize + 3 + extra
        };
        let m = self.layout.total_dim;
        self.store.reset(cap, m, &self.segments, self.snap);
        for g in [&self.g_mid, &self.g_end, &self.g_aux] {
            g.reset_slots();
        }
        self.sine_args.eval(0.0, &self.sines_a);
        self.sines_age = 0;
        self.fault.set(None);
        for v in [
            &mut self.x,
            &mut self.f_right,
            &mut self.xs,
            &mut self.k2,
            &mut self.k3,
            &mut self.k4,
            &mut self.x_new,
            &mut self.f_new,
            &mut self.x_prev,
            &mut self.f_prev,
        ] {
            v.clear();
            v.resize(n, 0.0);
        }
        self.k3_prev.clear();
        self.k3_prev
            .resize(if self.adapt.is_some() { n } else { 0 }, 0.0);
        for v in [
            &mut self.y_right,
            &mut self.y13,
            &mut self.y23,
            &mut self.y_left,
            &mut self.y_mid,
            &mut self.y_p,
            &mut self.y_pi,
        ] {
            v.clear();
            v.resize(m, 0.0);
        }
        self.x.copy_from_slice(x0);
        self.t = 0.0;
        self.node = 0;
        self.to_record = self.rec_every;
        self.steps = 0;
        self.prev_valid = false;
        self.h_prev = 0.0;

        let any_initial = self.set_histories();
        // Channel values at t = 0; an initial-state history is the t = 0 value, which may
        // itself depend (through algebraic channels) on other initial-state histories:
        // iterate to a fixed point.
        let max_pass = if any_initial { 64 } else { 1 };
        let mut converged = !any_initial;
        for _ in 0..max_pass {
            // Each pass sees different histories: a new evaluation point.
            Self::stale(&self.g_aux);
            self.outputs_at(sys, 0.0, StateSel::X, Dest::YRight, G::Aux);
            self.take_fault()?;
            if !any_initial {
                break;
            }
            let mut changed = None;
            for (i, c) in self.layout.channels.iter().enumerate() {
                if c.history == History::InitialState {
                    let (src, dst) = (
                        &self.y_right[c.offset..c.offset + c.dim],
                        &mut self.store.hist_values[c.offset..c.offset + c.dim],
                    );
                    if src
                        .iter()
                        .zip(dst.iter())
                        .any(|(a, b)| a.to_bits() != b.to_bits())
                    {
                        changed = Some(i);
                    }
                    dst.copy_from_slice(src);
                }
            }
            if changed.is_none() {
                converged = true;
                break;
            }
        }
        if !converged {
            let name = self
                .layout
                .channels
                .iter()
                .find(|c| c.history == History::InitialState)
                .map(|c| c.name.clone());
            return Err(DdeError::HistoryNotConsistent {
                channel: name.unwrap_or_default(),
            });
        }
        self.check_function_histories()?;
        self.reset_events();
        let mut stopped = false;
        if self.next_event <= self.snap {
            Self::stale(&self.g_aux);
            stopped = self.fire_events(sys, 0.0).is_break();
            self.take_fault()?;
            // The held values at t = 0 are the first tick's.
            Self::stale(&self.g_aux);
            self.outputs_at(sys, 0.0, StateSel::X, Dest::YRight, G::Aux);
            self.take_fault()?;
        }
        {
            Self::stale(&self.g_aux);
            let d = delayed!(self, 0.0, Side::Right, &self.g_aux);
            sys.rhs(0.0, &self.x, &d, &mut self.f_right);
        }
        self.take_fault()?;

        // Recording, preallocated.
        let n_rec = self.last_node / self.rec_every + 2;
        let rec = &mut self.recording;
        rec.state_dim = n;
        rec.channel_dim = if self.params.record_channels { m } else { 0 };
        rec.times_secs = Vec::with_capacity(n_rec);
        rec.states = Vec::with_capacity(n_rec * n);
        rec.channels = Vec::with_capacity(n_rec * rec.channel_dim);
        rec.link_columns.clear();
        rec.link_dim = 0;
        for l in &self.links {
            let dim = self.reader_state[l.reader].dim;
            rec.link_columns.push(LinkColumns {
                reader: crate::ReaderId(l.reader),
                dim,
                at: rec.link_dim,
            });
            rec.link_dim += 2 * dim + 1;
        }
        rec.links = Vec::with_capacity(n_rec * rec.link_dim);
        self.record();
        if let Some(a) = &mut self.adapt {
            a.rejected = 0;
            a.err_prev = 1.0;
            a.h = initial_step(a, &self.x, &self.f_right);
        }
        self.phase = Phase::Running;
        if stopped {
            self.phase = Phase::Done(Status::Stopped { t_secs: 0.0 });
        } else if let Some(reason) = self.check_divergence() {
            let st = Status::Diverged {
                t_secs: 0.0,
                reason,
            };
            self.phase = Phase::Done(st);
        }
        Ok(())
    }

    /// Writes the constant histories and hands the function histories to the store; true when
    /// some channel has an initial-state history (resolved from the values at `t = 0`).
    #[inline(never)]
    fn set_histories(&mut self) -> bool {
        let mut any_initial = false;
        let mut past = Vec::with_capacity(self.layout.channels.len());
        let mut max_dim = 0;
        for c in &self.layout.channels {
            let dst = &mut self.store.hist_values[c.offset..c.offset + c.dim];
            max_dim = max_dim.max(c.dim);
            past.push(match &c.history {
                History::Function(f) => Some(f.clone()),
                _ => None,
            });
            match &c.history {
                History::Zero => dst.fill(0.0),
                History::Constant(v) => dst.copy_from_slice(v),
                History::InitialState => {
                    dst.fill(0.0);
                    any_initial = true;
                }
                History::Function(_) => dst.fill(0.0),
            }
        }
        self.store.set_past(past, max_dim);
        any_initial
    }

    /// Checks that each function history meets its channel's value at `t = 0` (what its
    /// breaking-point order assumes), to `1e-9` relative.
    #[inline(never)]
    fn check_function_histories(&self) -> Result<(), DdeError> {
        let mut v = Vec::new();
        for c in &self.layout.channels {
            let History::Function(f) = &c.history else {
                continue;
            };
            v.clear();
            v.resize(c.dim, 0.0);
            f.eval(0.0, &mut v);
            let y0 = &self.y_right[c.offset..c.offset + c.dim];
            let worst = v
                .iter()
                .zip(y0)
                .map(|(a, b)| (a - b).abs() / b.abs().max(1.0))
                .fold(0.0, f64::max);
            if worst.is_nan() || worst > 1e-9 {
                return Err(DdeError::InvalidParameter {
                    name: "History::Function",
                    value: worst,
                    why: "a function history must equal its channel's value at t = 0 \
                          (largest relative difference given)",
                });
            }
        }
        Ok(())
    }

    /// The channels at time `t` on the state `sel` (right limits) into `dest`, reading through
    /// the auxiliary gather: `t = 0` and the inner samples of a step.
    fn outputs_at<S: System + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        sel: StateSel,
        dest: Dest,
        gather: G,
    ) {
        let x: &[f64] = match sel {
            StateSel::X => &self.x,
            StateSel::K2 => &self.k2,
            StateSel::K3 => &self.k3,
        };
        let values: &mut [f64] = match dest {
            Dest::YRight => &mut self.y_right,
            Dest::Y13 => &mut self.y13,
            Dest::Y23 => &mut self.y23,
            Dest::YMid => &mut self.y_mid,
        };
        let gather = match gather {
            G::Mid => &self.g_mid,
            G::End => &self.g_end,
            G::Aux => &self.g_aux,
        };
        if self.call_outputs {
            let d = delayed!(self, t, Side::Right, gather);
            let mut out = Outputs {
                values: &mut *values,
                channels: &self.layout.channels,
                fault: &self.fault,
                all: matches!(dest, Dest::YRight),
            };
            sys.outputs(t, x, &d, &mut out);
        }
        for &(start, offset, dim) in &self.state_slices {
            copy_short(&mut values[offset..offset + dim], &x[start..start + dim]);
        }
    }

    /// The channels at the new node `(t_b, x_b)`, left limits (read ones only) into `y_left`,
    /// without `f` (see `dense_rk4` in [`Integrator::step`]).
    fn outputs_new_left<S: System + ?Sized>(&mut self, sys: &mut S, t: f64) {
        if self.call_outputs {
            let d = delayed!(self, t, Side::Left, &self.g_end);
            let mut out = Outputs {
                values: &mut self.y_left,
                channels: &self.layout.channels,
                fault: &self.fault,
                all: false,
            };
            sys.outputs(t, &self.x_new, &d, &mut out);
        }
        for &(start, offset, dim) in &self.state_slices {
            copy_short(
                &mut self.y_left[offset..offset + dim],
                &self.x_new[start..start + dim],
            );
        }
    }

    /// [`combine6`] into `k2` on the runs of `sampled_state` (all of the state when
    /// `sample_all`).
    #[inline(never)]
    fn combine_sampled_one(&mut self, w: &[f64; 6], h: f64) {
        if self.sample_all {
            let (a, b, c) = (&self.x_prev, &self.f_prev, &self.x);
            let (d, e, f) = (&self.f_right, &self.x_new, &self.f_new);
            combine6(&mut self.k2, w, h, a, b, c, d, e, f);
            return;
        }
        for &(i, j) in &self.sampled_state {
            let (a, b, c) = (&self.x_prev[i..j], &self.f_prev[i..j], &self.x[i..j]);
            let (d, e, f) = (&self.f_right[i..j], &self.x_new[i..j], &self.f_new[i..j]);
            combine6(&mut self.k2[i..j], w, h, a, b, c, d, e, f);
        }
    }

    /// [`combine6_pair`] on the runs of `sampled_state` alone (out of line: in the step, the
    /// slicing made a problem-B step, whose runs are the whole state, 1 % longer).
    #[inline(never)]
    fn combine_sampled(&mut self, w13: &[f64; 6], w23: &[f64; 6], h: f64) {
        for &(i, j) in &self.sampled_state {
            let (k2, k3) = (&mut self.k2[i..j], &mut self.k3[i..j]);
            let (a, b, c) = (&self.x_prev[i..j], &self.f_prev[i..j], &self.x[i..j]);
            let (d, e, f) = (&self.f_right[i..j], &self.x_new[i..j], &self.f_new[i..j]);
            combine6_pair(k2, k3, w13, w23, h, a, b, c, d, e, f);
        }
    }

    /// A fixed step's channels sampled once, at its midpoint `t_m` on the quintic Hermite
    /// interpolant of the state (through the stages' reads at `t_m`, still in `g_mid`), and
    /// the step's cubic stored from the quartic through `y_p`, `y_pi`, `y_a`, `y_m`, `y_b`
    /// ([`quartic_push_weights`]). The previous step lies in the same smooth segment, no
    /// shorter than half this one and no longer than twice; the channels are not the whole
    /// state, and no reader reads the history's rates (the module docs). Out of line: inlined,
    /// the step no longer inlines into `run` for a problem that never takes this path
    /// (problem B, +1.5 %).
    #[inline(never)]
    fn sample_midpoint<S: System + ?Sized>(
        &mut self,
        sys: &mut S,
        ta: f64,
        tb: f64,
        h: f64,
    ) -> Result<(), DdeError> {
        let a = -self.h_prev / h;
        if ratio_changed(a, self.mid_cache.0) {
            self.mid_cache = (a, quintic_hermite_weights(a, 0.5));
        }
        let (a_w, c_w) = self.push_cache.0;
        if ratio_changed(a, a_w) || self.pi_at != c_w {
            self.push_cache = ((a, self.pi_at), quartic_push_weights(a, self.pi_at));
        }
        let w = self.mid_cache.1;
        self.combine_sampled_one(&w, h);
        #[cfg(debug_assertions)]
        self.poison_unsampled();
        self.outputs_at(sys, ta + 0.5 * h, StateSel::K2, Dest::YMid, G::Mid);
        self.take_fault()?;
        let y: [&[f64]; 5] = [
            &self.y_p,
            &self.y_pi,
            &self.y_right,
            &self.y_mid,
            &self.y_left,
        ];
        self.store.push_weighted(ta, tb, y, &self.push_cache.1);
        std::mem::swap(&mut self.y_pi, &mut self.y_mid);
        self.pi_at = 0.5;
        Ok(())
    }

    /// Debug builds: NaN in the inner samples' state entries that are not interpolated, so a
    /// system whose outputs read one (against [`Layout::set_outputs_state`]) shows NaN.
    #[cfg(debug_assertions)]
    fn poison_unsampled(&mut self) {
        let mut from = 0;
        for &(i, j) in self.sampled_state.iter().chain([&(self.n, self.n)]) {
            self.k2[from..i].fill(f64::NAN);
            self.k3[from..i].fill(f64::NAN);
            from = j;
        }
    }

    /// `f(t, x)` and the channels at a node, one evaluation point: the new node `(t_b, x_b)`
    /// into `f_new`, `y_left`, the current one into `f_right`, `y_right`, or a passed
    /// recording time's `xs` into `k2`, `y13`; every channel
    /// when the values are recorded (`recorded`), else the read ones (see [`Outputs::wants`]).
    fn node_eval<S: System + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        side: Side,
        node: Node,
        gather: G,
        recorded: bool,
    ) {
        let (x, dxdt, values) = match node {
            Node::New => (&self.x_new, &mut self.f_new, &mut self.y_left),
            Node::Current => (&self.x, &mut self.f_right, &mut self.y_right),
            Node::Passed => (&self.xs, &mut self.k2, &mut self.y13),
        };
        let gather = match gather {
            G::Mid => &self.g_mid,
            G::End => &self.g_end,
            G::Aux => &self.g_aux,
        };
        let d = delayed!(self, t, side, gather);
        if self.call_outputs {
            let mut out = Outputs {
                values: &mut *values,
                channels: &self.layout.channels,
                fault: &self.fault,
                all: recorded,
            };
            sys.rhs_and_outputs(t, x, &d, dxdt, &mut out);
        } else {
            sys.rhs(t, x, &d, dxdt);
        }
        for &(start, offset, dim) in &self.state_slices {
            copy_short(&mut values[offset..offset + dim], &x[start..start + dim]);
        }
    }

    /// The sines at the step's end `t_b` and midpoint `t_m` into their gathers, by angle
    /// addition from `t_a` when the rotations hold (returned), else directly. The end's sines
    /// become the next node's, so rotations follow each other from node to node: after
    /// [`SINES_DIRECT_EVERY`]` − 1` of them in a row the end's sines are computed directly
    /// again, which bounds what the rotations' rounding (an ulp or two each) can accumulate.
    #[inline(never)]
    fn step_sines(&mut self, h: f64, tm: f64, tb: f64) -> bool {
        let rotate = self.rotations_for(h, tb);
        if rotate && self.sines_age + 1 < SINES_DIRECT_EVERY {
            let (at, rot) = (&self.sines_a, &self.rotations);
            SineArgs::rotate(at, rot, ROTATIONS, 3, self.g_end.sines());
            self.sines_end_age = self.sines_age + 1;
        } else {
            self.sine_args.eval(tb, self.g_end.sines());
            self.sines_end_age = 0;
        }
        if rotate {
            let (at, rot) = (&self.sines_a, &self.rotations);
            SineArgs::rotate(at, rot, ROTATIONS, 1, self.g_mid.sines());
        } else {
            self.sine_args.eval(tm, self.g_mid.sines());
        }
        rotate
    }

    /// Whether the rotations hold for a step of length `h` ending at `t_b`: they are reused
    /// while `h` is theirs up to the rounding of the node times (4 ulps of `t_b`) and
    /// recomputed for a new regular step length; false for a shortened step (a breaking
    /// point, the last step), whose inner sines are computed directly.
    fn rotations_for(&mut self, h: f64, tb: f64) -> bool {
        if (h - self.rot_h).abs() <= 4.0 * f64::EPSILON * tb.max(1.0) {
            return true;
        }
        // The regular step: dt, or with error control the controller's proposal (a landing
        // step is not).
        let regular = self.adapt.map_or(self.params.dt_secs, |a| a.h);
        if (h - regular).abs() > 1e-9 * regular {
            return false;
        }
        self.rot_h = h;
        self.sine_args
            .rotations(&[h / 3.0, 0.5 * h, 2.0 * h / 3.0, h], &mut self.rotations);
        true
    }

    /// Builds every reader's link afresh from its seed and clears the latched values.
    fn reset_links(&mut self) -> Result<(), DdeError> {
        self.links.clear();
        self.store.latches.clear();
        for (r, spec) in self.layout.readers.iter().enumerate() {
            let Some(ls) = &spec.link else { continue };
            let link = build_link(ls, &spec.delay)?;
            let tank = (link.hold() == Hold::EnergyBounded)
                .then(|| EnergyHold::new(ls.config.sample_period_secs()));
            let dim = self.reader_state[r].dim;
            self.links.push(LinkRun {
                reader: r,
                link,
                tank,
                seq: None,
                zero: ls.zero_on_expiry.clone(),
                cache: Cell::new(0),
                zeroed: false,
                log: Vec::with_capacity(LINK_LOG_CHANGES * (2 + dim)),
            });
            self.store.latches.push(Latch {
                reader: r,
                latched: Cell::new(false),
                send_secs: Cell::new(f64::NAN),
                values: vec![Cell::new(0.0); dim],
            });
        }
        Ok(())
    }

    /// An upper bound on the link events (arrivals, and with `hold = "zero"`/`"energy"` as many
    /// expiries) in any window of length `w`: a trace's densest window of arrivals, or for the
    /// models the packets sent in `w` widened by the spread of their latencies.
    fn link_events_in_window(&self, w: f64) -> usize {
        let mut n = 0usize;
        for (l, spec) in self
            .links
            .iter()
            .zip(self.layout.readers.iter().filter_map(|r| r.link.as_ref()))
        {
            let arrivals = match spec.config.trace() {
                Some(trace) => {
                    let mut a: Vec<f64> =
                        trace.rows.iter().filter_map(|r| r.arrival_secs).collect();
                    a.sort_by(f64::total_cmp);
                    let (mut lo, mut best) = (0, 0);
                    for hi in 0..a.len() {
                        while a[hi] - a[lo] > w {
                            lo += 1;
                        }
                        best = best.max(hi - lo + 1);
                    }
                    best
                }
                None => {
                    let spread = l.link.max_latency_secs() - l.link.min_latency_secs();
                    let per = ((w + spread) / spec.config.sample_period_secs()).ceil();
                    per.min(1e7) as usize + 2
                }
            };
            let expiries = if l.link.hold() == Hold::Last {
                0
            } else {
                arrivals
            };
            n += arrivals + expiries;
        }
        n
    }

    /// The first instant in `(t, until]` at which some link's reading may change (an arrival,
    /// an expiry, an energy tank running dry), or ∞. Events within `snap` of `t` were taken
    /// at `t` (see [`Integrator::update_links`]).
    fn next_link_event(&mut self, t: f64, until: f64) -> f64 {
        let (t, until) = (t + self.snap, until + self.snap);
        let mut next = f64::INFINITY;
        for l in &mut self.links {
            if let Some(e) = l.link.next_event_after(t, until) {
                next = next.min(e);
            }
            if let Some(e) = l.tank.as_ref().and_then(EnergyHold::exhaustion_secs)
                && e > t
                && e <= until
            {
                next = next.min(e);
            }
        }
        next
    }

    /// At an event `t`: each link's reading from `t` on (right limit); a packet not seen before
    /// is latched from the sender's history at its send time. Events within `snap` after `t`
    /// (an arrival one rounding away from the node it was landed on) count as at `t`.
    #[inline(never)]
    fn update_links(&mut self, t: f64) {
        let t = t + self.snap;
        for (l, latch) in self.links.iter_mut().zip(&self.store.latches) {
            let (p, expired) = match l.link.read(t, netrobots_links::Side::Right) {
                Reading::NothingYet => {
                    latch.latched.set(false);
                    continue;
                }
                Reading::Packet(p) => (p, false),
                Reading::Expired(p) => (p, true),
            };
            let mut fresh = false;
            if l.seq != Some(p.seq) {
                let st = &self.reader_state[l.reader];
                match self.store.locate(p.send_secs, Side::Right, &l.cache) {
                    Loc::At { slot, theta, .. } => {
                        self.store
                            .values_into(slot, st.hist_offset, theta, &latch.values)
                    }
                    Loc::History { s } => {
                        self.store
                            .past_into(st.channel, st.offset, s, &latch.values)
                    }
                    Loc::Out { from, to } => {
                        if self.fault.get().is_none() {
                            self.fault.set(Some(Fault::OutOfRange {
                                channel: st.channel,
                                t: p.send_secs,
                                from,
                                to,
                            }));
                        }
                    }
                }
                latch.send_secs.set(p.send_secs);
                latch.latched.set(true);
                l.seq = Some(p.seq);
                l.zeroed = false;
                fresh = true;
                if let Some(tank) = &mut l.tank {
                    let power: f64 = latch
                        .values
                        .iter()
                        .zip(&l.zero)
                        .filter(|(_, z)| **z)
                        .map(|(v, _)| 0.5 * v.get() * v.get())
                        .sum();
                    tank.take(t, p.seq, power);
                }
            }
            let dry = l
                .tank
                .as_ref()
                .is_some_and(|k| k.exhausted(t, netrobots_links::Side::Right));
            let zero_now = (expired || dry) && !l.zeroed;
            if zero_now {
                for (v, _) in latch.values.iter().zip(&l.zero).filter(|(_, z)| **z) {
                    v.set(0.0);
                }
                l.zeroed = l.zero.iter().any(|z| *z);
            }
            if fresh || (zero_now && l.zeroed) {
                l.log_change(t - self.snap, latch.send_secs.get(), &latch.values);
            }
        }
    }

    /// The first changes of reader `r`'s value in use (`None`: it has no link).
    pub fn link_log(&self, r: crate::ReaderId) -> Option<LinkLog<'_>> {
        let l = self.links.iter().find(|l| l.reader == r.index())?;
        Some(LinkLog {
            rows: &l.log,
            dim: self.reader_state[l.reader].dim,
        })
    }

    /// The packet counts of reader `r`'s link so far (`None`: it has no link).
    pub fn link_counters(&self, r: crate::ReaderId) -> Option<netrobots_links::Counters> {
        self.links
            .iter()
            .find(|l| l.reader == r.index())
            .map(|l| l.link.counters())
    }

    /// The clocks' first ticks and their first arrivals, at the start of a run.
    fn reset_events(&mut self) {
        self.ticks.clear();
        self.arrivals.clear();
        for (c, spec) in self.layout.clocks.iter().enumerate() {
            self.ticks.push(Tick {
                period: spec.period_secs,
                offset: spec.offset_secs,
                k: 0,
                t_next: spec.offset_secs,
            });
            for (r, reader) in self.layout.readers.iter().enumerate() {
                if spec.holds.contains(&reader.channel) {
                    self.arrivals.push(Arrival {
                        reader: r,
                        clock: c,
                        k: 0,
                        t_next: reader.delay.arrival_secs(spec.offset_secs),
                    });
                }
            }
        }
        self.update_next_event();
    }

    fn update_next_event(&mut self) {
        let ticks = self.ticks.iter().map(|k| k.t_next);
        let arrivals = self.arrivals.iter().map(|a| a.t_next);
        self.next_event = ticks.chain(arrivals).fold(f64::INFINITY, f64::min);
    }

    /// At an event time `t` (a landed step's end, or `t = 0`): calls [`System::sample`] for
    /// every clock ticking at `t` (in id order, reads as right limits through the auxiliary
    /// gather, which the caller marked stale) and moves every tick and arrival at `t` to the
    /// next one. `Break` when the system stopped the run.
    #[inline(never)]
    fn fire_events<S: System + ?Sized>(&mut self, sys: &mut S, t: f64) -> ControlFlow<()> {
        let due = t + self.snap;
        for c in 0..self.ticks.len() {
            if self.ticks[c].t_next <= due {
                let d = delayed!(self, t, Side::Right, &self.g_aux);
                sys.sample(ClockId(c), t, &self.x, &d)?;
                let tick = &mut self.ticks[c];
                tick.k += 1;
                tick.t_next = tick.at(tick.k);
            }
        }
        for a in &mut self.arrivals {
            if a.t_next <= due {
                a.k += 1;
                let sent = self.ticks[a.clock].at(a.k);
                a.t_next = self.layout.readers[a.reader].delay.arrival_secs(sent);
            }
        }
        self.update_next_event();
        ControlFlow::Continue(())
    }

    /// An upper bound on the clock events in any window of length `w`: its ticks, and the
    /// arrivals of each held channel's ticks at each of its readers (spaced
    /// at least `period / (1 + max rate) ≥ period / 2` apart, since `|dT/dt| < 1`).
    fn events_in_window(&self, w: f64) -> usize {
        let mut n = 0.0;
        for spec in &self.layout.clocks {
            let per = (w / spec.period_secs).ceil() + 1.0;
            let readers = self
                .layout
                .readers
                .iter()
                .filter(|r| spec.holds.contains(&r.channel))
                .count() as f64;
            n += per + readers * (2.0 * per + 1.0);
        }
        n.min(1e7) as usize
    }

    fn record(&mut self) {
        self.record_row(self.t, false);
    }

    /// Records the node `(t, x, y_right)`, or with `passed` the interpolated point
    /// `(t, xs, y13)` of [`Integrator::record_passed`].
    fn record_row(&mut self, t: f64, passed: bool) {
        let (x, y) = if passed {
            (&self.xs, &self.y13)
        } else {
            (&self.x, &self.y_right)
        };
        let rec = &mut self.recording;
        if rec.times_secs.len() == rec.times_secs.capacity() {
            return; // cannot happen: sized in reset; never reallocate inside a step
        }
        rec.times_secs.push(t);
        rec.states.extend_from_slice(x);
        if self.params.record_channels {
            rec.channels.extend_from_slice(y);
        }
        for k in 0..self.store.latches.len() {
            rec.links.extend(Self::link_row(
                &self.store.latches[k],
                &self.reader_state,
                y,
                t,
            ));
        }
    }

    /// With error control, the grid time `t_g` a step `[t_a, t_a + h]` passed (see
    /// [`Integrator::adaptive_end`]), called after the step: the state there from the Hermite
    /// interpolant of the step (`quintic`: the quintic through the previous node, with
    /// `a = −h_prev/h`, as the step's channel samples; else the cubic on the step), then the
    /// right-hand side and every channel at `(t_g, x(t_g))`, one evaluation point as a
    /// recorded node's, and the row recorded. Within the step nothing is landed, so the
    /// interpolant is smooth there; its error (`O(h⁶)` for the quintic) is far below the
    /// step's.
    fn record_passed<S: System + ?Sized>(
        &mut self,
        sys: &mut S,
        ta: f64,
        h: f64,
        t_g: f64,
        quintic: Option<f64>,
    ) -> Result<(), DdeError> {
        let th = (t_g - ta) / h;
        // After the step: [x_p, f_p] in x_new, f_new; [x_a, f(t_a+)] in x_prev, f_prev;
        // [x_b, f(t_b)] in x, f_right.
        let n = self.x.len();
        let (xa, fa, xb, fb) = (
            &self.x_prev[..n],
            &self.f_prev[..n],
            &self.x[..n],
            &self.f_right[..n],
        );
        let xs = &mut self.xs[..n];
        match quintic {
            Some(a) => {
                let w = quintic_hermite_weights(a, th);
                let (xp, fp) = (&self.x_new[..n], &self.f_new[..n]);
                let (w1, w3, w5) = (w[1] * h, w[3] * h, w[5] * h);
                for i in 0..n {
                    xs[i] = w[0] * xp[i]
                        + w1 * fp[i]
                        + w[2] * xa[i]
                        + w3 * fa[i]
                        + w[4] * xb[i]
                        + w5 * fb[i];
                }
            }
            None => {
                let w = cubic_hermite_weights(th);
                let (w1, w3) = (w[1] * h, w[3] * h);
                for i in 0..n {
                    xs[i] = w[0] * xa[i] + w1 * fa[i] + w[2] * xb[i] + w3 * fb[i];
                }
            }
        }
        match self.whole_slice {
            Some(s0) => {
                let m = self.y13.len();
                copy_short(&mut self.y13, &self.xs[s0..s0 + m]);
            }
            None => {
                Self::stale(&self.g_aux);
                self.node_eval(sys, t_g, Side::Right, Node::Passed, G::Aux, true);
                Self::stale(&self.g_aux);
                self.take_fault()?;
            }
        }
        self.node += 1;
        self.record_row(t_g, true);
        Ok(())
    }

    /// A link reader's `[sent (dim), received (dim), age]` now (see [`LinkSample`]).
    fn link_row<'a>(
        latch: &'a Latch,
        state: &'a [ReaderState],
        y: &'a [f64],
        t: f64,
    ) -> impl Iterator<Item = f64> + 'a {
        let st = &state[latch.reader];
        let on = latch.latched.get();
        let nan = move |v: f64| if on { v } else { f64::NAN };
        y[st.offset..st.offset + st.dim]
            .iter()
            .copied()
            .chain(latch.values.iter().map(move |v| nan(v.get())))
            .chain(std::iter::once(nan(t - latch.send_secs.get())))
    }

    /// Reader `r`'s link at the current time into `out` (`2 dim + 1` values: sent, received,
    /// age, as a [`Recording`] row of [`LinkSample`]); false when it has no link. For a
    /// system that records its own samples between steps.
    pub fn link_now(&self, r: crate::ReaderId, out: &mut [f64]) -> bool {
        let Some(k) = self.reader_state.get(r.index()).and_then(|st| st.latch) else {
            return false;
        };
        let row = Self::link_row(
            &self.store.latches[k],
            &self.reader_state,
            &self.y_right,
            self.t,
        );
        for (o, v) in out.iter_mut().zip(row) {
            *o = v;
        }
        true
    }

    #[inline]
    fn check_divergence(&self) -> Option<Divergence> {
        // Fast path: a finite sum means every term is finite (an overflowing sum of finite
        // values falls through to the search, which then finds nothing). Under a bound `B`,
        // `Σ x² ≤ B²` (finite) means every `|x_i| ≤ B` (a larger sum falls through likewise).
        let channels = self.y_right.iter().sum::<f64>();
        let state = match self.max_abs_sq {
            None => self.x.iter().sum::<f64>(),
            Some(b2) => {
                let sq = self.x.iter().map(|v| v * v).sum::<f64>();
                if sq <= b2 { sq } else { f64::NAN }
            }
        };
        if (state + channels).is_finite() {
            return None;
        }
        self.find_divergence()
    }

    #[cold]
    fn find_divergence(&self) -> Option<Divergence> {
        for (index, &v) in self.x.iter().enumerate() {
            if !v.is_finite() {
                return Some(Divergence::NonFiniteState { index });
            }
            if v.abs() > self.params.max_abs_state {
                return Some(Divergence::BoundExceeded { index, value: v });
            }
        }
        for (i, c) in self.layout.channels.iter().enumerate() {
            if self.y_right[c.offset..c.offset + c.dim]
                .iter()
                .any(|v| !v.is_finite())
            {
                return Some(Divergence::NonFiniteChannel { channel: i });
            }
        }
        None
    }

    /// Where a fixed step from the current node ends: the next regular node `t_reg`, or the
    /// breaking point or event `b` before it (`(t_b, regular, is_break)`; a break within `snap`
    /// of the node is landed at the node).
    #[inline]
    fn landing(&self, t_reg: f64, b: f64) -> (f64, bool, bool) {
        if b < t_reg - self.snap {
            (b, false, true)
        } else if (b - t_reg).abs() <= self.snap {
            (t_reg, true, true)
        } else {
            (t_reg, true, false)
        }
    }

    /// Where an error-controlled step of proposed length `h` from `t_a` ends, and whether it
    /// passes the grid time `t_reg` (recorded by interpolation, [`Integrator::record_passed`]):
    /// - toward the next landing (breaking point, event, `t_end`): on it when it is within
    ///   reach, half-way to it when it is less than two steps away (no sliver of a step
    ///   before it), else `t_a + h`;
    /// - such a step that does not end on a landing passes one grid time strictly inside it;
    /// - otherwise (the step would end on a landing or pass two grid times) it ends on the
    ///   grid time as on a landing.
    #[inline]
    fn adaptive_end(&self, ta: f64, t_reg: f64, b: f64, h: f64) -> (f64, bool, bool, bool) {
        let hard = b.min(self.t_end);
        let room = hard - ta;
        if room > h + self.snap {
            let tb = if room < 2.0 * h {
                ta + 0.5 * room
            } else {
                ta + h
            };
            if t_reg < tb - self.snap && self.node_time(self.node + 2) > tb + self.snap {
                return (tb, false, false, true);
            }
        }
        let room = b.min(t_reg) - ta;
        let (tb, regular, is_break) = if room <= h + self.snap {
            self.landing(t_reg, b)
        } else if room < 2.0 * h {
            (ta + 0.5 * room, false, false)
        } else {
            (ta + h, false, false)
        };
        (tb, regular, is_break, false)
    }

    /// With error control: refuses to overwrite a stored interval a later read may still need
    /// (its end within the reach of `t_b`).
    fn check_room(&mut self, tb: f64) -> Result<(), DdeError> {
        match self.store.overwritten_end() {
            Some(b) if b > tb - self.reach - self.snap && self.layout.reader_count() > 0 => {
                self.phase = Phase::Idle;
                Err(DdeError::HistoryFull {
                    t_secs: tb,
                    intervals: self.store.cap,
                })
            }
            _ => Ok(()),
        }
    }

    /// The scaled local error of the step just computed (max norm, see [`Tolerance`]):
    /// `max_i e_i / (atol + rtol max(|x_a,i|, |x_b,i|))`, `e_i` the largest of the embedded
    /// estimate `(h/6) |k4_i − f_new_i|` and, when the previous step lies in the same smooth
    /// segment, the quadrature check `(h/120) |D_i|` (see [`quadrature_check_weights`]) and
    /// the history check (see [`Integrator::dense_check_weights`]).
    #[inline]
    fn error_norm(&mut self, h: f64) -> f64 {
        let checks = if self.prev_valid {
            Some((
                quadrature_check_weights(self.h_prev / h),
                self.dense_check_weights(h),
            ))
        } else {
            None
        };
        let Some(a) = &self.adapt else { return 0.0 };
        let n = self.x.len();
        let (xa, xn, k4, fb) = (
            &self.x[..n],
            &self.x_new[..n],
            &self.k4[..n],
            &self.f_new[..n],
        );
        let (fa, k3) = (&self.f_right[..n], &self.k3[..n]);
        let (xp, fp, k3p) = (&self.x_prev[..n], &self.f_prev[..n], &self.k3_prev[..n]);
        let (h6, h120) = (h / 6.0, h / 120.0);
        // `larger` drops a NaN (as `f64::max`, in one instruction); the sum of the estimates
        // keeps it, so a non-finite step is seen.
        let larger = |a: f64, b: f64| if a > b { a } else { b };
        let (mut worst, mut sum) = (0.0f64, 0.0f64);
        match &checks {
            None => {
                for i in 0..n {
                    let scale = a.atol + a.rtol * larger(xa[i].abs(), xn[i].abs());
                    let e = h6 * (k4[i] - fb[i]).abs() / scale;
                    worst = larger(e, worst);
                    sum += e;
                }
            }
            Some((q, w)) => {
                for i in 0..n {
                    let scale = a.atol + a.rtol * larger(xa[i].abs(), xn[i].abs());
                    let e = h6 * (k4[i] - fb[i]).abs();
                    let d =
                        q[0] * fa[i] + q[1] * k3[i] + q[2] * fb[i] + q[3] * fp[i] + q[4] * k3p[i];
                    let c = w[0] * xp[i]
                        + w[1] * fp[i]
                        + w[2] * xa[i]
                        + w[3] * fa[i]
                        + w[4] * xn[i]
                        + w[5] * fb[i];
                    let e = larger(larger(e, h120 * d.abs()), c.abs()) / scale;
                    worst = larger(e, worst);
                    sum += e;
                }
            }
        }
        if sum.is_nan() { f64::NAN } else { worst }
    }

    /// The history check's weights on `[x_p, f_p, x_a, f_a, x_b, f_b]`: the quintic Hermite
    /// interpolant at `θ = 1/2` minus the cubic the history will store for the step (through
    /// the state's samples at `θ = 0, 1/3, 2/3, 1`, which are the quintic's or, when the
    /// previous step is much shorter, the cubic Hermite's; the cubic through four equispaced
    /// values is `(−y_0 + 9 y_1 + 9 y_2 − y_3)/16` at `θ = 1/2`). The stored cubic's error
    /// (`O(h⁴)`, against RK4's `O(h⁵)` per step) is what delayed reads see: on a delay
    /// equation with long steps it dominates, and no estimate of the step alone sees it.
    fn dense_check_weights(&mut self, h: f64) -> [f64; 6] {
        let a = -self.h_prev / h;
        if a != self.dense_cache.0 {
            if ratio_changed(a, self.quintic_cache.0) {
                self.quintic_cache = (
                    a,
                    [
                        quintic_hermite_weights(a, 1.0 / 3.0),
                        quintic_hermite_weights(a, 2.0 / 3.0),
                    ],
                );
            }
            let [s13, s23] = if self.h_prev >= 0.5 * h {
                self.quintic_cache.1
            } else {
                CUBIC_SAMPLE_WEIGHTS
            };
            let mut w = quintic_hermite_weights(a, 0.5);
            for k in 0..6 {
                let ends = if k == 2 || k == 4 { -1.0 } else { 0.0 };
                w[k] -= (ends + 9.0 * (s13[k] + s23[k])) / 16.0;
            }
            self.dense_cache = (a, w);
        }
        let mut w = self.dense_cache.1;
        for k in [1, 3, 5] {
            w[k] *= h;
        }
        w
    }
    /// The step controller: true when the step `[t_a, t_b]` (length `h`, scaled error `err`)
    /// is accepted, with the next proposal set; false when it is rejected, with a shorter
    /// proposal. A non-finite error (a non-finite state) is accepted: the divergence check
    /// ends the run as with the fixed step.
    fn control(
        &mut self,
        ta: f64,
        tb: f64,
        h: f64,
        err: f64,
        retried: bool,
    ) -> Result<bool, DdeError> {
        let Some(a) = &mut self.adapt else {
            return Ok(true);
        };
        let fac = if err == 0.0 {
            MAX_GROWTH
        } else if err <= 1.0 && !retried {
            // PI control (HNW II, §IV.2; Gustafsson 1991): the last accepted step's error damps
            // the growth that, near RK4's stability limit, is rejected at the next step.
            let pi = (PI_TARGET / err).powf(PI_I) * (a.err_prev / err).powf(PI_P);
            pi.clamp(MAX_SHRINK, MAX_GROWTH)
        } else {
            // After a rejection, or to reject: the error's own exponent (no memory).
            (SAFETY / err.sqrt().sqrt()).clamp(MAX_SHRINK, MAX_GROWTH)
        };
        if err <= 1.0 || !err.is_finite() {
            a.err_prev = err.max(1e-4);
            let mut next = h * if retried { fac.min(1.0) } else { fac };
            // A step shortened to land that passed with room to spare says nothing against
            // the proposal it was shortened from.
            if fac >= 1.0 && tb < ta + a.h {
                next = next.max(a.h);
            }
            // Without the quadrature check (the first step after t = 0 or a breaking point) a
            // pure quadrature is not seen: such a step does not raise the proposal.
            if !self.prev_valid {
                next = next.min(a.h);
            }
            // A small rise keeps the proposal as it is: a step length that stays the same
            // keeps the angle-addition rotations and the Hermite weights of the last steps.
            if HOLD > 1.0 && next >= a.h && next < HOLD * a.h {
                next = a.h;
            }
            a.h = next.clamp(a.h_min, a.h_max);
            return Ok(true);
        }
        a.rejected += 1;
        let next = h * fac;
        if next < a.h_min {
            let min_step_secs = a.h_min;
            self.phase = Phase::Idle;
            return Err(DdeError::StepTooSmall {
                t_secs: ta,
                h_secs: next,
                min_step_secs,
            });
        }
        a.h = next;
        Ok(false)
    }

    /// Takes one step (a regular `dt` step, or a shortened one ending on a breaking point).
    ///
    /// Allocates nothing. Errors are for misuse (not running, a callback fault); divergence is
    /// a [`Status`].
    pub fn step<S: System + ?Sized>(&mut self, sys: &mut S) -> Result<StepOutcome, DdeError> {
        self.step_body(sys)
    }

    /// [`Integrator::step`]'s body, inlined into [`Integrator::run`]'s loop (problem B: the
    /// call and the divergence check's outlining cost 1.5 % of its step) but not into the
    /// chapters' drivers, which call `step` (forced there, ch3's step took 4 % more).
    #[inline(always)]
    fn step_body<S: System + ?Sized>(&mut self, sys: &mut S) -> Result<StepOutcome, DdeError> {
        match self.phase {
            Phase::Running => {}
            Phase::Done(st) => return Ok(StepOutcome::Done(st)),
            Phase::Idle => return Err(DdeError::NotRunning),
        }
        let ta = self.t;
        let t_reg = self.node_time(self.node + 1);
        // The next breaking point or clock event, whichever comes first.
        let mut b = match self.breaks.get(self.next_break) {
            Some(&b) => b.min(self.next_event),
            None => self.next_event,
        };
        if !self.links.is_empty() {
            b = b.min(self.next_link_event(ta, t_reg));
        }
        // With error control a rejected step is tried again, shorter, from the same node:
        // nothing of the node (state, history, events) changes before a step is accepted.
        let mut retried = false;
        let (tb, h, regular, is_break, finished, recorded, rotate, dense_rk4, late_push, passed) = loop {
            let (tb, regular, is_break, passed) = match &self.adapt {
                None => {
                    let (tb, regular, is_break) = self.landing(t_reg, b);
                    (tb, regular, is_break, false)
                }
                Some(a) => self.adaptive_end(ta, t_reg, b, a.h),
            };
            let h = tb - ta;
            let tm = ta + 0.5 * h;
            sys.begin_step(ta, h);
            let finished = regular && self.node + 1 >= self.last_node;
            // Whether t_b's channel values are recorded (a regular node on the recording grid,
            // or the last one).
            let recorded = regular && (self.to_record == 1 || finished);
            // The sines of the sinusoidal delays: at t_b directly, inside the step by angle
            // addition from t_a.
            let rotate = self.sine_args.len() > 0 && self.step_sines(h, tm, tb);
            // Every read of the step's stages falls in stored intervals (each delay is at least
            // one step): gather both points now.
            let (store, specs, state) = (&self.store, &self.layout.readers, &self.reader_state[..]);
            self.g_mid
                .fill::<true>(tm, Side::Right, store, specs, state);
            self.g_end.fill::<true>(tb, Side::Left, store, specs, state);

            // RK4 stages (k1 = f_right); one read view per evaluation point.
            {
                let d = delayed!(self, tm, Side::Right, &self.g_mid);
                axpy_into(&mut self.xs, &self.x, 0.5 * h, &self.f_right);
                sys.rhs(tm, &self.xs, &d, &mut self.k2);
                axpy_into(&mut self.xs, &self.x, 0.5 * h, &self.k2);
                sys.rhs(tm, &self.xs, &d, &mut self.k3);
            }
            {
                let d = delayed!(self, tb, Side::Left, &self.g_end);
                axpy_into(&mut self.xs, &self.x, h, &self.k3);
                sys.rhs(tb, &self.xs, &d, &mut self.k4);
                rk4_combine(
                    &mut self.x_new,
                    &self.x,
                    h / 6.0,
                    [&self.f_right, &self.k2, &self.k3, &self.k4],
                );
                if self.whole_slice.is_some() {
                    sys.rhs(tb, &self.x_new, &d, &mut self.f_new);
                }
            }
            // In a fixed-step run with packet links, a step ending on a breaking point (an
            // arrival, mostly: with `sample_period = dt` every step) needs no f(t_b−): the next
            // step starts from f(t_b+), and the channel samples inside use RK4's own dense
            // output (third order, as the cubic Hermite's that f(t_b−) would serve). Only the
            // channels' left limits are evaluated. (Error control needs f(t_b−) for its
            // estimate.)
            let dense_rk4 = is_break
                && !self.links.is_empty()
                && self.whole_slice.is_none()
                && self.adapt.is_none();
            // When the channels do not read delayed values, their left limits at t_b are
            // their right limits: they come from the right-limit evaluation below, and the
            // step's interval is stored after it (`late_push`). Every read until then is
            // strictly before t_a (the step is shorter than the shortest delay), and no clock
            // ticks at t_b (a tick may stop the run on the left limits).
            let late_push = dense_rk4
                && sys.outputs_free_of_delays()
                && h < self.shortest_delay - 2.0 * self.snap
                && self.next_event > tb + self.snap;
            if dense_rk4 {
                if !late_push {
                    self.outputs_new_left(sys, tb);
                }
            } else if self.whole_slice.is_none() {
                // f(t_b) and the channels at t_b (left limits): the same point as stage 4.
                // At a breaking point the recorded values are the right limits, evaluated below.
                self.node_eval(
                    sys,
                    tb,
                    Side::Left,
                    Node::New,
                    G::End,
                    recorded && !is_break,
                );
            }
            if self.adapt.is_some() && self.fault.get().is_none() {
                let err = self.error_norm(h);
                if !self.control(ta, tb, h, err, retried)? {
                    retried = true;
                    continue;
                }
            }
            break (
                tb, h, regular, is_break, finished, recorded, rotate, dense_rk4, late_push, passed,
            );
        };
        if self.adapt.is_some() {
            // Kept before the inner samples take the stage buffers.
            self.k3_prev.copy_from_slice(&self.k3);
        }
        if is_break {
            while self
                .breaks
                .get(self.next_break)
                .is_some_and(|&b| b <= tb + self.snap)
            {
                self.next_break += 1;
            }
        }
        // Channel samples at θ = 1/3, 2/3 on a Hermite interpolant of the state (HNW I, §II.6):
        // quintic through (x, f) at the previous, current and new node when the previous step
        // lies in the same smooth segment (no breaking point at t_a) and is not much shorter;
        // the cubic on [t_a, t_b] otherwise (after t = 0 and after each breaking point).
        if self.layout.total_dim > 0 {
            if self.adapt.is_some() {
                self.check_room(tb)?;
            }
            let quintic = self.prev_valid && self.h_prev >= 0.5 * h;
            // A fixed step whose previous step lies in the same smooth segment samples its
            // channels once, at the midpoint, through the stages' own reads there; the
            // stored cubic comes from the quartic through that sample, the step's ends and
            // two samples of the previous step (`quartic_push_weights`).
            let midpoint = quintic
                && self.h_prev <= 2.0 * h
                && self.adapt.is_none()
                && !dense_rk4
                && self.whole_slice.is_none()
                && !self.store.rates_read.get();
            if midpoint {
                self.sample_midpoint(sys, ta, tb, h)?;
            } else {
                if quintic {
                    let a = -self.h_prev / h;
                    if ratio_changed(a, self.quintic_cache.0) {
                        self.quintic_cache = (
                            a,
                            [
                                quintic_hermite_weights(a, 1.0 / 3.0),
                                quintic_hermite_weights(a, 2.0 / 3.0),
                            ],
                        );
                    }
                }
                // Weights of [x_p, h f_p, x_a, h f_a, x_b, h f_b] (the cubic's with zeros for the
                // previous node). Both samples in one pass, into the stage buffers k2, k3 (free
                // once x_b is known).
                let [w13, w23] = if quintic {
                    &self.quintic_cache.1
                } else {
                    &CUBIC_SAMPLE_WEIGHTS
                };
                if dense_rk4 {
                    rk4_dense_pair(
                        &mut self.k2,
                        &mut self.k3,
                        h,
                        &self.x,
                        &self.f_right,
                        &self.k4,
                    );
                } else {
                    if self.sample_all {
                        let (k2, k3) = (&mut self.k2, &mut self.k3);
                        let (a, b, c) = (&self.x_prev, &self.f_prev, &self.x);
                        let (d, e, f) = (&self.f_right, &self.x_new, &self.f_new);
                        combine6_pair(k2, k3, w13, w23, h, a, b, c, d, e, f);
                    } else {
                        let (w13, w23) = (*w13, *w23);
                        self.combine_sampled(&w13, &w23, h);
                    }
                    #[cfg(debug_assertions)]
                    self.poison_unsampled();
                }
                if let Some(s0) = self.whole_slice {
                    // The channels are x[s0..]: their samples are the state's.
                    let r = s0..s0 + self.layout.total_dim;
                    let (y0, y1) = (&self.x[r.clone()], &self.k2[r.clone()]);
                    let (y2, y3) = (&self.k3[r.clone()], &self.x_new[r]);
                    self.store.push(ta, tb, y0, y1, y2, y3);
                } else {
                    for (j, th, sel, dest) in [
                        (0, 1.0 / 3.0, StateSel::K2, Dest::Y13),
                        (2, 2.0 / 3.0, StateSel::K3, Dest::Y23),
                    ] {
                        Self::stale(&self.g_aux);
                        if rotate {
                            let (rot, out) = (&self.rotations, self.g_aux.sines());
                            SineArgs::rotate(&self.sines_a, rot, ROTATIONS, j, out);
                            self.g_aux.sines_set();
                        }
                        self.outputs_at(sys, ta + th * h, sel, dest, G::Aux);
                    }
                    self.take_fault()?;
                    if !late_push {
                        self.store
                            .push(ta, tb, &self.y_right, &self.y13, &self.y23, &self.y_left);
                    }
                    if !is_break {
                        // The next step's quartic may use this one's sample at θ = 2/3.
                        self.y_pi.copy_from_slice(&self.y23);
                        self.pi_at = 2.0 / 3.0;
                    }
                }
            }
        }
        self.take_fault()?;

        // The interpolant a passed grid time is read from: the quintic through the previous
        // node when the samples used it, else the cubic on the step.
        let passed_quintic = if passed && self.prev_valid && self.h_prev >= 0.5 * h {
            Some(-self.h_prev / h)
        } else {
            None
        };
        // x_prev <- x_a, x <- x_b; f_prev <- f(t_a+), f_right <- f(t_b) (next k1).
        std::mem::swap(&mut self.x_prev, &mut self.x);
        std::mem::swap(&mut self.x, &mut self.x_new);
        std::mem::swap(&mut self.f_prev, &mut self.f_right);
        self.h_prev = h;
        self.prev_valid = !is_break;
        self.t = tb;
        if self.sine_args.len() > 0 {
            for (a, b) in self.sines_a.iter().zip(self.g_end.sines()) {
                a.set(b.get());
            }
            self.sines_age = self.sines_end_age;
        }
        if is_break {
            Self::stale(&self.g_aux);
            // Arrivals first, then the clocks' samples (which read them).
            if !self.links.is_empty() {
                self.update_links(tb);
                self.take_fault()?;
            }
            if self.next_event <= tb + self.snap && self.fire_events(sys, tb).is_break() {
                self.take_fault()?;
                // The run ends at t_b: its node is recorded with the left limits.
                match self.whole_slice {
                    Some(s0) => {
                        let m = self.y_right.len();
                        copy_short(&mut self.y_right, &self.x[s0..s0 + m]);
                    }
                    None => std::mem::swap(&mut self.y_right, &mut self.y_left),
                }
                self.steps += 1;
                self.record();
                let st = Status::Stopped { t_secs: tb };
                self.phase = Phase::Done(st);
                return Ok(StepOutcome::Done(st));
            }
            if late_push {
                // y_left keeps t_a's channels for the push (its left limits were not taken).
                std::mem::swap(&mut self.y_right, &mut self.y_left);
            }
            self.node_eval(sys, tb, Side::Right, Node::Current, G::Aux, recorded);
            self.take_fault()?;
            if late_push {
                self.store
                    .push(ta, tb, &self.y_left, &self.y13, &self.y23, &self.y_right);
            }
            if let Some(a) = &mut self.adapt {
                // The first step after a breaking point has no history or quadrature check (no
                // smooth previous step): it starts afresh, as at t = 0.
                a.h = a.h.min(initial_step(a, &self.x, &self.f_right));
            }
        } else {
            std::mem::swap(&mut self.f_right, &mut self.f_new);
            match self.whole_slice {
                // y_left was not evaluated: the channels are the new state's slice.
                Some(s0) => {
                    let m = self.y_right.len();
                    copy_short(&mut self.y_right, &self.x[s0..s0 + m]);
                }
                None => {
                    // y_p <- the channels at t_a, y_right <- those at t_b.
                    std::mem::swap(&mut self.y_p, &mut self.y_right);
                    std::mem::swap(&mut self.y_right, &mut self.y_left);
                }
            }
        }
        self.steps += 1;
        if passed {
            self.record_passed(sys, ta, h, t_reg, passed_quintic)?;
        }
        if regular {
            self.node += 1;
            // A countdown instead of `node % record_every` (an integer division per step).
            self.to_record -= 1;
            if self.to_record == 0 || finished {
                self.to_record = self.rec_every;
                self.record();
            }
        }
        if let Some(reason) = self.check_divergence() {
            let st = Status::Diverged { t_secs: tb, reason };
            self.phase = Phase::Done(st);
            return Ok(StepOutcome::Done(st));
        }
        if finished {
            self.phase = Phase::Done(Status::Finished);
            return Ok(StepOutcome::Done(Status::Finished));
        }
        Ok(StepOutcome::Continue)
    }

    /// Steps until `t >= t_secs` (landing exactly on a node at or after it) or the run ends.
    /// Returns `None` while the run goes on, for chunked driving (progress, interrupts).
    pub fn advance_to<S: System + ?Sized>(
        &mut self,
        sys: &mut S,
        t_secs: f64,
    ) -> Result<Option<Status>, DdeError> {
        while self.t < t_secs - self.snap {
            if let StepOutcome::Done(st) = self.step(sys)? {
                return Ok(Some(st));
            }
        }
        Ok(match self.phase {
            Phase::Done(st) => Some(st),
            _ => None,
        })
    }

    /// [`Integrator::reset`] then steps to `t_end_secs`.
    pub fn run<S: System + ?Sized>(
        &mut self,
        sys: &mut S,
        x0: &[f64],
        t_end_secs: f64,
    ) -> Result<Status, DdeError> {
        self.reset(sys, x0, t_end_secs)?;
        loop {
            if let StepOutcome::Done(st) = self.step_body(sys)? {
                return Ok(st);
            }
        }
    }
}

/// The step controller's safety factor and its limits on one step's change (HNW I, §II.4).
const SAFETY: f64 = 0.9;
const MAX_GROWTH: f64 = 5.0;
const MAX_SHRINK: f64 = 0.2;
/// Proposals less than this factor above the current one are not taken (hysteresis).
const HOLD: f64 = 1.0;
/// The PI controller after an accepted step (Gustafsson, *ACM TOMS* 17, 1991; HNW II, §IV.2):
/// `h_new = h (ρ/err)^(k_I) (err_prev/err)^(k_P)` with `k_I = 0.3/k`, `k_P = 0.4/k` for an
/// estimate of order `k − 1 = 3`, and the steady error `ρ = SAFETY⁴`, the one the plain
/// controller `h · SAFETY · err^(−1/k)` settles to.
const PI_I: f64 = 0.3 / 4.0;
const PI_P: f64 = 0.4 / 4.0;
const PI_TARGET: f64 = SAFETY * SAFETY * SAFETY * SAFETY;

/// Weights of the fourth divided difference of the derivative samples at
/// `τ = 0, 1/2, 1, −r, −r/2` (in units of the step, from `t_a`; `r = h_prev / h`): `k1`, `k3`,
/// `f(t_b, x_b)`, the previous step's `f(t_p)` and `k3`.
///
/// Why: on a component whose right-hand side does not depend on the current state (a pure
/// quadrature `x' = g(t)`, a pure delay `x' = −x(t − τ)`) the stages at `t_b` coincide and the
/// embedded estimate is zero, although RK4 is Simpson's rule there, with error
/// `−g⁗ h⁵ / 2880`. The rule exact for quartics on these five nodes minus Simpson's is
/// `h g[τ_0..τ_4] ∫_0^1 τ(τ − ½)(τ − 1)(τ + r) dτ = −h g[τ_0..τ_4] / 120` (the Newton term of
/// the quartic; Simpson integrates the cubic part exactly and the term vanishes at its nodes),
/// and `g[τ_0..τ_4] → h⁴ g⁗ / 24`: Simpson's error itself, for every `r`. On other components
/// it is of the embedded estimate's order (`k3` is third-order accurate at the midpoint).
fn quadrature_check_weights(r: f64) -> [f64; 5] {
    let tau = [0.0, 0.5, 1.0, -r, -0.5 * r];
    let mut w = [0.0; 5];
    for (j, wj) in w.iter_mut().enumerate() {
        let mut p = 1.0;
        for (k, tk) in tau.iter().enumerate() {
            if k != j {
                p *= tau[j] - tk;
            }
        }
        *wj = 1.0 / p;
    }
    w
}

/// The first step of error control: `0.01 ‖x_0‖ / ‖f_0‖` in the tolerance's scaled max norm
/// (HNW I, §II.4, without its extra evaluation), `1e-6 s` when either is tiny, within the
/// step limits (the controller corrects it from the first step on).
fn initial_step(a: &Adapt, x: &[f64], f: &[f64]) -> f64 {
    let (mut d0, mut d1) = (0.0f64, 0.0f64);
    for (&xi, &fi) in x.iter().zip(f) {
        let scale = a.atol + a.rtol * xi.abs();
        d0 = d0.max(xi.abs() / scale);
        d1 = d1.max(fi.abs() / scale);
    }
    let h = if d0 < 1e-5 || d1 < 1e-5 || !(d0 / d1).is_finite() {
        1e-6
    } else {
        0.01 * d0 / d1
    };
    h.clamp(a.h_min, a.h_max)
}

/// `dst.copy_from_slice(src)` without a `memcpy` call for the short slices channels are
/// (a call per channel and evaluation point costs more than the copy: always inlined).
#[inline(always)]
pub(crate) fn copy_short(dst: &mut [f64], src: &[f64]) {
    #[inline(always)]
    fn fixed<const N: usize>(dst: &mut [f64], src: &[f64]) {
        let s: &[f64; N] = src.try_into().expect("same length");
        let d: &mut [f64; N] = dst.try_into().expect("same length");
        *d = *s;
    }
    match dst.len() {
        1 => fixed::<1>(dst, src),
        2 => fixed::<2>(dst, src),
        3 => fixed::<3>(dst, src),
        4 => fixed::<4>(dst, src),
        6 => fixed::<6>(dst, src),
        _ => dst.copy_from_slice(src),
    }
}

/// `out = x + a f` (slices of one length: separate borrows let the loop keep its pointers).
#[inline]
fn axpy_into(out: &mut [f64], x: &[f64], a: f64, f: &[f64]) {
    for ((o, &xi), &fi) in out.iter_mut().zip(x).zip(f) {
        *o = xi + a * fi;
    }
}

/// The RK4 update `out = x + h6 (k1 + 2 (k2 + k3) + k4)`.
#[inline]
fn rk4_combine(out: &mut [f64], x: &[f64], h6: f64, k: [&[f64]; 4]) {
    let n = out.len();
    let (x, [k1, k2, k3, k4]) = (&x[..n], k.map(|s| &s[..n]));
    for i in 0..n {
        out[i] = x[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    }
}

/// RK4's continuous extension (HNW I, §II.6, order 3) at θ = 1/3 and 2/3, written over the
/// stages: `k2 ← x + h Σ b_i(1/3) k_i`, `k3 ← x + h Σ b_i(2/3) k_i` with `b_1(θ) = θ − 3θ²/2 +
/// 2θ³/3`, `b_2 = b_3 = θ² − 2θ³/3`, `b_4 = −θ²/2 + 2θ³/3`: (31, 14, 14, −5)/162 and
/// (32, 40, 40, −4)/162.
fn rk4_dense_pair(k2: &mut [f64], k3: &mut [f64], h: f64, x: &[f64], k1: &[f64], k4: &[f64]) {
    let n = k2.len();
    let (k3, x, k1, k4) = (&mut k3[..n], &x[..n], &k1[..n], &k4[..n]);
    let c = h / 162.0;
    for i in 0..n {
        let (a, b) = (k2[i], k3[i]);
        k2[i] = x[i] + c * (31.0 * k1[i] + 14.0 * (a + b) - 5.0 * k4[i]);
        k3[i] = x[i] + c * (32.0 * k1[i] + 40.0 * (a + b) - 4.0 * k4[i]);
    }
}

/// `o1 = Σ_j p_j v_j`, `o2 = Σ_j q_j v_j` over the six vectors `[x_p, f_p, x_a, f_a, x_b, f_b]`
/// (`a` to `f`) with the derivatives' weights times `h` (the Hermite interpolant at two points). Not
/// inlined: as a function of separate slice arguments the compiler knows they do not overlap
/// (inlined, the vector loop checks every pair of them at run time).
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn combine6_pair(
    o1: &mut [f64],
    o2: &mut [f64],
    p: &[f64; 6],
    q: &[f64; 6],
    h: f64,
    a: &[f64],
    b: &[f64],
    c: &[f64],
    d: &[f64],
    e: &[f64],
    f: &[f64],
) {
    let n = o1.len();
    let (o2, a, b, c, d, e, f) = (
        &mut o2[..n],
        &a[..n],
        &b[..n],
        &c[..n],
        &d[..n],
        &e[..n],
        &f[..n],
    );
    let scale = |w: &[f64; 6]| [w[0], w[1] * h, w[2], w[3] * h, w[4], w[5] * h];
    let (p, q) = (scale(p), scale(q));
    for i in 0..n {
        o1[i] = p[0] * a[i] + p[1] * b[i] + p[2] * c[i] + p[3] * d[i] + p[4] * e[i] + p[5] * f[i];
        o2[i] = q[0] * a[i] + q[1] * b[i] + q[2] * c[i] + q[3] * d[i] + q[4] * e[i] + q[5] * f[i];
    }
}

/// Whether weights cached for the step-length ratio `cached` are stale for the ratio `a`.
/// Regular steps give the same ratio up to round-off in the node times: the weights are reused
/// then. Node times t_j = j dt carry ulp(t) errors, so h does to ~1e-11 relative at t ~ 1e3 s;
/// moving a node by δ changes the interpolants only in their remainders, times δ/h, far below
/// the method's own error.
#[inline(always)]
fn ratio_changed(a: f64, cached: f64) -> bool {
    (a - cached).abs() > 1e-8 * a.abs()
}

/// `o = Σ_j w_j v_j` over `[x_p, f_p, x_a, f_a, x_b, f_b]` (`a` to `f`), the derivatives'
/// weights times `h`: the Hermite interpolant at one point ([`combine6_pair`]'s twin).
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn combine6(
    o: &mut [f64],
    w: &[f64; 6],
    h: f64,
    a: &[f64],
    b: &[f64],
    c: &[f64],
    d: &[f64],
    e: &[f64],
    f: &[f64],
) {
    let n = o.len();
    let (a, b, c, d, e, f) = (&a[..n], &b[..n], &c[..n], &d[..n], &e[..n], &f[..n]);
    let p = [w[0], w[1] * h, w[2], w[3] * h, w[4], w[5] * h];
    for i in 0..n {
        o[i] = p[0] * a[i] + p[1] * b[i] + p[2] * c[i] + p[3] * d[i] + p[4] * e[i] + p[5] * f[i];
    }
}

/// The stored cubic of a fixed-step step from five channel samples: the weights of
/// `[y_p, y_i, y_a, y_m, y_b]` (the previous node, one inner sample of the previous step at
/// the fraction `c` of it, the step's start, midpoint and end, at `θ = a, a(1 − c), 0, 1/2, 1`
/// with `a = −h_prev/h`) in the cubic's coefficients of `θ, θ², θ³` (that of `θ⁰` is `y_a`).
///
/// The quartic `Q` through the five samples (Lagrange) is sampled at `θ = 1/3, 2/3`, and the
/// cubic through `Q(0), Q(1/3), Q(2/3), Q(1)` is stored, as [`HistoryStore::push`] stores
/// the cubic through four samples of the step: `c₁ = −11/2 v₀ + 9 v₁ − 9/2 v₂ + v₃`,
/// `c₂ = 9 v₀ − 45/2 v₁ + 18 v₂ − 9/2 v₃`, `c₃ = −9/2 v₀ + 27/2 v₁ − 27/2 v₂ + 9/2 v₃`.
/// `Q` is within `O(h⁵)` of the channel, so the stored cubic is within `O(h⁵)` of the one
/// through the channel's own samples at `θ = 1/3, 2/3`, whose `O(h⁴)` error it shares.
fn quartic_push_weights(a: f64, c: f64) -> [[f64; 5]; 3] {
    let z = [a, a * (1.0 - c), 0.0, 0.5, 1.0];
    let lagrange = |th: f64| {
        let mut w = [1.0; 5];
        for (j, wj) in w.iter_mut().enumerate() {
            for (k, &zk) in z.iter().enumerate() {
                if k != j {
                    *wj *= (th - zk) / (z[j] - zk);
                }
            }
        }
        w
    };
    let (l1, l2) = (lagrange(1.0 / 3.0), lagrange(2.0 / 3.0));
    let rows = [
        [-5.5, 9.0, -4.5, 1.0],
        [9.0, -22.5, 18.0, -4.5],
        [-4.5, 13.5, -13.5, 4.5],
    ];
    rows.map(|r| {
        let mut w = [0.0; 5];
        for j in 0..5 {
            w[j] = r[1] * l1[j] + r[2] * l2[j];
        }
        w[2] += r[0];
        w[4] += r[3];
        w
    })
}

/// The cubic Hermite weights at θ = 1/3, 2/3 as weights of `[x_p, h f_p, x_a, h f_a, x_b,
/// h f_b]` (zero for the previous node), used after a breaking point.
const CUBIC_SAMPLE_WEIGHTS: [[f64; 6]; 2] = {
    let [a0, a1, a2, a3] = cubic_hermite_weights(1.0 / 3.0);
    let [b0, b1, b2, b3] = cubic_hermite_weights(2.0 / 3.0);
    [[0.0, 0.0, a0, a1, a2, a3], [0.0, 0.0, b0, b1, b2, b3]]
};

/// Weights of `[x_a, h f_a, x_b, h f_b]` in the cubic Hermite interpolant at `θ`.
const fn cubic_hermite_weights(th: f64) -> [f64; 4] {
    let (t2, t3) = (th * th, th * th * th);
    [
        2.0 * t3 - 3.0 * t2 + 1.0,
        t3 - 2.0 * t2 + th,
        -2.0 * t3 + 3.0 * t2,
        t3 - t2,
    ]
}

/// Weights of `[x_p, h f_p, x_a, h f_a, x_b, h f_b]` in the quintic Hermite interpolant through
/// the nodes `θ = a (< 0), 0, 1` with values and scaled derivatives, evaluated at `θ`, in the
/// Lagrange form of Hermite interpolation (Stoer & Bulirsch, *Introduction to Numerical
/// Analysis*, §2.1.5): with `ℓ_j` the quadratic Lagrange basis on the three nodes `z_j`, the
/// value weight of node `j` is `(1 − 2 ℓ_j'(z_j)(θ − z_j)) ℓ_j(θ)²` and its derivative weight
/// `(θ − z_j) ℓ_j(θ)²`. A few dozen operations: error control calls it at every new step ratio.
fn quintic_hermite_weights(a: f64, th: f64) -> [f64; 6] {
    let (tm, ta) = (th - 1.0, th - a);
    // ℓ_p = θ(θ − 1)/(a(a − 1)), ℓ_a = (θ − a)(θ − 1)/a, ℓ_b = θ(θ − a)/(1 − a).
    let lp = th * tm / (a * (a - 1.0));
    let la = ta * tm / a;
    let lb = th * ta / (1.0 - a);
    // ℓ_j'(z_j): (2a − 1)/(a(a − 1)), −(a + 1)/a, (2 − a)/(1 − a).
    let dp = (2.0 * a - 1.0) / (a * (a - 1.0));
    let da = -(a + 1.0) / a;
    let db = (2.0 - a) / (1.0 - a);
    let (lp2, la2, lb2) = (lp * lp, la * la, lb * lb);
    [
        (1.0 - 2.0 * dp * ta) * lp2,
        ta * lp2,
        (1.0 - 2.0 * da * th) * la2,
        th * la2,
        (1.0 - 2.0 * db * tm) * lb2,
        tm * lb2,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quartic_push_weights_store_the_cubic_through_the_quartics_samples() {
        // The stored cubic's coefficients of θ, θ², θ³ (with y_a for θ⁰) from samples of `f`
        // at θ = a, a(1 − c), 0, 1/2, 1.
        let stored = |a: f64, c: f64, f: &dyn Fn(f64) -> f64| {
            let m = quartic_push_weights(a, c);
            let y = [f(a), f(a * (1.0 - c)), f(0.0), f(0.5), f(1.0)];
            let row = |w: &[f64; 5]| w.iter().zip(y).map(|(w, y)| w * y).sum::<f64>();
            [y[2], row(&m[0]), row(&m[1]), row(&m[2])]
        };
        let eval = |c: [f64; 4], th: f64| c[0] + th * (c[1] + th * (c[2] + th * c[3]));
        for (a, c) in [
            (-1.0, 0.5),
            (-1.0, 2.0 / 3.0),
            (-0.6, 0.5),
            (-1.9, 2.0 / 3.0),
        ] {
            // A cubic is stored as itself.
            let cubic = |t: f64| 0.3 - 1.1 * t + 2.5 * t * t - 0.7 * t * t * t;
            let got = stored(a, c, &cubic);
            for (g, w) in got.iter().zip([0.3, -1.1, 2.5, -0.7]) {
                assert!((g - w).abs() < 1e-12, "a {a} c {c}: {got:?}");
            }
            // A quartic: the cubic through its values at θ = 0, 1/3, 2/3, 1 (the quartic minus
            // its leading term's θ(θ − 1/3)(θ − 2/3)(θ − 1)).
            let quartic = |t: f64| cubic(t) + 1.7 * t.powi(4);
            let got = stored(a, c, &quartic);
            for th in [0.0, 0.1, 0.25, 0.5, 0.8, 1.0] {
                let node = th * (th - 1.0 / 3.0) * (th - 2.0 / 3.0) * (th - 1.0);
                let want = quartic(th) - 1.7 * node;
                assert!((eval(got, th) - want).abs() < 1e-12, "a {a} c {c} θ {th}");
            }
        }
    }

    #[test]
    fn quintic_weights_reproduce_quintics() {
        // p(θ) = θ^5 - 2θ^3 + θ on nodes -0.8, 0, 1
        let p = |t: f64| t.powi(5) - 2.0 * t.powi(3) + t;
        let dp = |t: f64| 5.0 * t.powi(4) - 6.0 * t * t + 1.0;
        for a in [-0.5, -0.8, -1.0, -1.7, -3.0] {
            for th in [1.0 / 3.0, 2.0 / 3.0, 0.1, 0.5, 0.97] {
                let w = quintic_hermite_weights(a, th);
                let v = w[0] * p(a)
                    + w[1] * dp(a)
                    + w[2] * p(0.0)
                    + w[3] * dp(0.0)
                    + w[4] * p(1.0)
                    + w[5] * dp(1.0);
                assert!((v - p(th)).abs() < 1e-12, "a {a} θ {th}: {v} vs {}", p(th));
            }
        }
        // Every monomial up to θ⁵ (values and derivatives at the nodes as data), so no
        // quintic escapes: the weights are the interpolant's.
        for k in 0..6 {
            let m = |t: f64| t.powi(k);
            let dm = |t: f64| {
                if k == 0 {
                    0.0
                } else {
                    k as f64 * t.powi(k - 1)
                }
            };
            let (a, th) = (-1.3, 0.41);
            let w = quintic_hermite_weights(a, th);
            let data = [m(a), dm(a), m(0.0), dm(0.0), m(1.0), dm(1.0)];
            let v: f64 = w.iter().zip(data).map(|(w, d)| w * d).sum();
            assert!((v - m(th)).abs() < 1e-13, "θ^{k}: {v} vs {}", m(th));
        }
        let w = cubic_hermite_weights(1.0 / 3.0);
        let want = [20.0 / 27.0, 4.0 / 27.0, 7.0 / 27.0, -2.0 / 27.0];
        assert!(w.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-15));
    }
}

#[derive(Clone, Copy)]
enum StateSel {
    X,
    /// The Hermite samples at θ = 1/3, 2/3 (kept in the stage buffers k2, k3).
    K2,
    K3,
}

#[derive(Clone, Copy)]
enum Dest {
    YRight,
    Y13,
    Y23,
    YMid,
}

/// Which node a node evaluation is at: the step's new node, the current one, or a recording
/// time a step passed (its interpolated state in `xs`, see [`Integrator::record_passed`]).
#[derive(Clone, Copy)]
enum Node {
    New,
    Current,
    Passed,
}

/// Which gather an evaluation reads through: the step's midpoint (same point as stages 2
/// and 3), its end (same point as stage 4) or the auxiliary one (a breaking point's right
/// limits, the inner samples at θ = 1/3, 2/3).
#[derive(Clone, Copy)]
enum G {
    Mid,
    End,
    Aux,
}
