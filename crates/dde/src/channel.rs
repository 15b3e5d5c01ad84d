//! Channels (signals written at `t` and read at `t - T(t)`) and their readers, collected in a
//! [`Layout`].
//!
//! A *channel* is a vector signal with a name, a kind and a history before `t = 0`:
//! - [`ChannelKind::State`]: a function of time and the continuous state only (positions,
//!   velocities, `s_i = q̇_i + λ q_i`, end-effector positions). Integrating smooths its
//!   discontinuities: a jump in what the state reads becomes a kink in the state.
//! - [`ChannelKind::Algebraic`]: computed from the state *and* from other channels' delayed
//!   values (the wave variables of (5.4)/(5.5), (5.29)). Jumps pass through it unsmoothed, so a
//!   wave sent back and forth keeps its jump at every round trip.
//!
//! A *reader* is one consumer's view of one channel through its own delay model; a network
//! with an edge per neighbour pair gets one reader per edge and direction. The system reads
//! through [`crate::Delayed`] with the [`ReaderId`] returned by [`Layout::add_reader`].

use std::sync::Arc;

use netrobots_links::{Link, LinkConfig, LinkDelay};

use crate::delay::{Delay, DelayModel};
use crate::error::DdeError;

/// Handle of a channel in a [`Layout`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ChannelId(pub(crate) usize);

impl ChannelId {
    /// Position of the channel in the layout (0-based, in creation order).
    pub fn index(self) -> usize {
        self.0
    }
}

/// Handle of a reader (a channel seen through a delay) in a [`Layout`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ReaderId(pub(crate) usize);

impl ReaderId {
    /// Position of the reader in the layout (0-based, in creation order).
    pub fn index(self) -> usize {
        self.0
    }
}

/// Handle of a sampling clock in a [`Layout`] (see [`Layout::add_clock`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ClockId(pub(crate) usize);

impl ClockId {
    /// Position of the clock in the layout (0-based, in creation order).
    pub fn index(self) -> usize {
        self.0
    }
}

/// How a channel's value is produced (decides how its discontinuities propagate).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChannelKind {
    /// A function of `(t, x)` only.
    State,
    /// A function of `(t, x)` and of other channels' delayed values.
    Algebraic,
}

/// A channel's value for `t < 0`.
#[derive(Debug, Clone, PartialEq)]
pub enum History {
    /// Zero (the Chapter-5 convention: nothing has been sent before `t = 0`).
    Zero,
    /// A constant vector, one value per component.
    Constant(Vec<f64>),
    /// The channel's own value at `t = 0` (the system at rest in its initial state), held
    /// constant for `t < 0`.
    InitialState,
    /// The value `f(s)` at each `s < 0`, written by a function the system's builder supplies:
    /// typically the channel's output function evaluated on a constant past *state* with a
    /// time-dependent reference taken at negative times (what a DDE solver's constant initial
    /// function gives). It must equal the channel's value at `t = 0` (checked when a run
    /// starts, to `1e-9` relative); its derivative may jump there (a breaking point of order
    /// 1, as for [`History::InitialState`]). Evaluated only when a reader's delayed time is
    /// negative, so it costs nothing once `t` passes the largest delay; a delayed *rate*
    /// ([`crate::Delayed::read_rate_into`]) in this history is its central difference.
    Function(PastFn),
}

/// The function of a [`History::Function`]: `f(s, out)` writes the channel's value at time
/// `s < 0` (seconds) into `out` (the channel's dimension). It must not allocate (it runs
/// inside a step).
///
/// ```
/// use netrobots_dde::{History, PastFn};
/// // y(s) = (cos s, s) before t = 0
/// let past = PastFn::new(|s, out| { out[0] = s.cos(); out[1] = s; });
/// let mut v = [0.0; 2];
/// past.eval(-0.5, &mut v);
/// assert_eq!(v, [(-0.5f64).cos(), -0.5]);
/// let h = History::Function(past.clone());
/// assert_eq!(h, History::Function(past)); // equal: the same function
/// ```
#[derive(Clone)]
pub struct PastFn(Arc<PastFnDyn>);

/// The function object inside a [`PastFn`].
type PastFnDyn = dyn Fn(f64, &mut [f64]) + Send + Sync;

impl PastFn {
    /// Wraps `f(s, out)`.
    pub fn new(f: impl Fn(f64, &mut [f64]) + Send + Sync + 'static) -> Self {
        Self(Arc::new(f))
    }

    /// Writes the value at `s` into `out`.
    #[inline]
    pub fn eval(&self, s: f64, out: &mut [f64]) {
        (self.0)(s, out)
    }
}

impl std::fmt::Debug for PastFn {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("PastFn(..)")
    }
}

/// Two functions are equal when they are the same function (one `Arc`).
impl PartialEq for PastFn {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}

#[derive(Debug, Clone)]
pub(crate) struct ChannelSpec {
    pub(crate) name: String,
    pub(crate) dim: usize,
    pub(crate) kind: ChannelKind,
    pub(crate) history: History,
    /// Offset of the first component in the flat vector of all channel values.
    pub(crate) offset: usize,
    /// Whether any reader reads it (else only its values at the nodes matter: recording).
    pub(crate) read: bool,
    /// For a channel that is a slice of the state, the first state index: the integrator
    /// copies `x[start..start + dim]` itself and [`crate::System::outputs`] need not write it.
    pub(crate) state_slice: Option<usize>,
}

#[derive(Debug, Clone)]
pub(crate) struct ReaderSpec {
    pub(crate) channel: usize,
    pub(crate) delay: Delay,
    /// Algebraic channels the read value can reach without passing through the state
    /// (`None`: all of them).
    pub(crate) feeds: Option<Vec<usize>>,
    /// A packet link between the channel and this reader (see [`Layout::set_reader_link`]).
    pub(crate) link: Option<ReaderLink>,
    /// Located on its first read at a point, not with the point's other reads
    /// ([`Layout::set_reader_on_demand`]).
    pub(crate) on_demand: bool,
}

/// A packet link on one reader ([`Layout::set_reader_link`]): the checked `link` table, the
/// link's seed, its field path (naming errors) and which components read zero once a packet
/// has expired.
#[derive(Debug, Clone, PartialEq)]
pub struct ReaderLink {
    /// The checked link ([`netrobots_links::LinkSpec::validate`]).
    pub config: LinkConfig,
    /// Its generator's seed ([`LinkConfig::seed_for`] of the scenario seed and channel name).
    pub seed: u64,
    /// The link table's field path (`edges."1->2".link`), for errors.
    pub path: String,
    /// Per channel component: `true` where the receiver reads zero while the packet in use has
    /// expired (`hold = "zero"` after one sample period, `hold = "energy"` once its tank is
    /// empty): wave variables and torques; `false` where the packet's value is kept (a
    /// position carried in the same packet). The energy tank is filled and drained by the
    /// `true` components' power `½ Σ u_i²`.
    pub zero_on_expiry: Vec<bool>,
}

/// A clock of sample instants `t_k = offset + k period`, `k = 0, 1, …`, and the channels the
/// system holds constant between them.
#[derive(Debug, Clone)]
pub(crate) struct ClockSpec {
    pub(crate) period_secs: f64,
    pub(crate) offset_secs: f64,
    /// Algebraic channels held between the ticks (zero-order hold).
    pub(crate) holds: Vec<usize>,
}

/// The channels and readers of a delay system.
///
/// ```
/// use netrobots_dde::{ChannelKind, Delay, History, Layout};
/// let mut layout = Layout::new();
/// let pos = layout.add_channel("q1", 2, ChannelKind::State, History::InitialState).unwrap();
/// let r = layout.add_reader(pos, Delay::constant(0.3).unwrap()).unwrap();
/// assert_eq!(layout.channel_dim(pos), Some(2));
/// assert_eq!(layout.reader_channel(r), Some(pos));
/// assert!((layout.max_delay_secs() - 0.3).abs() < 1e-15);
/// ```
#[derive(Debug, Clone, Default)]
pub struct Layout {
    pub(crate) channels: Vec<ChannelSpec>,
    pub(crate) readers: Vec<ReaderSpec>,
    pub(crate) total_dim: usize,
    pub(crate) clocks: Vec<ClockSpec>,
    /// The channels' names, for the duplicate check (a network of N robots has ~2N channels).
    names: std::collections::HashSet<String>,
    /// The state entries [`crate::System::outputs`] reads at a step's inner samples
    /// ([`Layout::set_outputs_state`]; `None`: all of them).
    pub(crate) outputs_state: Option<std::ops::Range<usize>>,
}

impl Layout {
    /// An empty layout (a plain ODE when nothing is added).
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a channel of `dim` components.
    pub fn add_channel(
        &mut self,
        name: &str,
        dim: usize,
        kind: ChannelKind,
        history: History,
    ) -> Result<ChannelId, DdeError> {
        if dim == 0 {
            return Err(DdeError::EmptyChannel(name.to_owned()));
        }
        if self.names.contains(name) {
            return Err(DdeError::DuplicateChannel(name.to_owned()));
        }
        if let History::Constant(v) = &history {
            if v.len() != dim {
                return Err(DdeError::DimensionMismatch {
                    what: format!("constant history of channel '{name}'"),
                    expected: dim,
                    got: v.len(),
                });
            }
            if v.iter().any(|x| !x.is_finite()) {
                return Err(DdeError::InvalidParameter {
                    name: "History::Constant",
                    value: f64::NAN,
                    why: "history values must be finite",
                });
            }
        }
        let id = ChannelId(self.channels.len());
        self.names.insert(name.to_owned());
        self.channels.push(ChannelSpec {
            name: name.to_owned(),
            dim,
            kind,
            history,
            offset: self.total_dim,
            read: false,
            state_slice: None,
        });
        self.total_dim += dim;
        Ok(id)
    }

    /// Adds a channel that is the slice `x[start..start + dim]` of the state (a delayed state
    /// component, the common case). The integrator fills it from the state at every
    /// evaluation point, so [`crate::System::outputs`] need not write it; when every channel is
    /// such a slice, `outputs` is not called at all. Its kind is [`ChannelKind::State`]; the
    /// slice is checked against the state dimension when a run starts.
    ///
    /// ```
    /// use netrobots_dde::{History, Layout};
    /// let mut layout = Layout::new();
    /// let q = layout.add_state_channel("q", 2, 3, History::InitialState).unwrap();
    /// assert_eq!(layout.channel_dim(q), Some(3));
    /// assert_eq!(layout.channel_state_slice(q), Some(2..5));
    /// ```
    pub fn add_state_channel(
        &mut self,
        name: &str,
        start: usize,
        dim: usize,
        history: History,
    ) -> Result<ChannelId, DdeError> {
        let id = self.add_channel(name, dim, ChannelKind::State, history)?;
        self.channels[id.0].state_slice = Some(start);
        Ok(id)
    }

    /// The state range a channel added by [`Layout::add_state_channel`] copies.
    pub fn channel_state_slice(&self, c: ChannelId) -> Option<std::ops::Range<usize>> {
        let ch = self.channels.get(c.0)?;
        ch.state_slice.map(|s| s..s + ch.dim)
    }

    /// Declares that [`crate::System::outputs`] reads only the entries `range` of the state
    /// when it is asked for the read channels alone ([`crate::Outputs::wants`] false for the
    /// others): at a step's inner samples (its midpoint, or `θ = 1/3, 2/3`), whose state the
    /// integrator interpolates. It then
    /// interpolates only these entries (and the slices of the state channels); the other
    /// entries of the `x` given to `outputs` there are unspecified (NaN in debug builds). Every
    /// other call of `outputs` gets the whole state. Checked against the state dimension when
    /// a run starts; undeclared, the whole state is interpolated.
    ///
    /// ```
    /// use netrobots_dde::Layout;
    /// let mut layout = Layout::new();
    /// layout.set_outputs_state(0..6); // the outputs are functions of x[0..6] (and delayed reads)
    /// ```
    pub fn set_outputs_state(&mut self, range: std::ops::Range<usize>) {
        self.outputs_state = Some(range);
    }

    /// Adds a reader of `channel` through `delay`.
    pub fn add_reader(&mut self, channel: ChannelId, delay: Delay) -> Result<ReaderId, DdeError> {
        if channel.0 >= self.channels.len() {
            return Err(DdeError::UnknownId {
                what: "channel",
                index: channel.0,
            });
        }
        delay.validate()?;
        self.channels[channel.0].read = true;
        let id = ReaderId(self.readers.len());
        self.readers.push(ReaderSpec {
            channel: channel.0,
            delay,
            feeds: None,
            link: None,
            on_demand: false,
        });
        Ok(id)
    }

    /// Declares that `r` is read at few evaluation points (a recorded storage function's
    /// window, say): its delayed value is located and interpolated on its first read at a
    /// point instead of with the point's other reads, which every RK4 stage gathers. The values
    /// read are the same. A reader behind a packet link is gathered as before.
    pub fn set_reader_on_demand(&mut self, r: ReaderId) -> Result<(), DdeError> {
        let spec = self.readers.get_mut(r.0).ok_or(DdeError::UnknownId {
            what: "reader",
            index: r.0,
        })?;
        spec.on_demand = true;
        Ok(())
    }

    /// Puts a packet link between reader `r`'s channel and the reader (issue 19): the sender
    /// samples the channel at the link's `k T_s`, packets arrive through the reader's delay
    /// plus jitter unless lost (the `netrobots_links` crate docs), and the reader sees the
    /// value of the packet in use, latched when it is taken: the sender's channel at the
    /// packet's send time (right limit), zero in `zero_on_expiry` components once it has
    /// expired, and before the first packet the channel's history (as a continuous reader
    /// before its first arrival). The integrator lands a step on every arrival and expiry.
    /// [`crate::Delayed::delay_secs`] gives the age `t − s` of the packet in use.
    pub fn set_reader_link(&mut self, r: ReaderId, link: ReaderLink) -> Result<(), DdeError> {
        let spec = self.readers.get(r.0).ok_or(DdeError::UnknownId {
            what: "reader",
            index: r.0,
        })?;
        let dim = self.channels[spec.channel].dim;
        if link.zero_on_expiry.len() != dim {
            return Err(DdeError::DimensionMismatch {
                what: format!("zero_on_expiry of the link at {}", link.path),
                expected: dim,
                got: link.zero_on_expiry.len(),
            });
        }
        // Built once here for its checks (the delay's bounds, packets in flight).
        build_link(&link, &spec.delay)?;
        self.readers[r.0].link = Some(link);
        Ok(())
    }

    /// Declares which algebraic channels the value read by `r` enters directly (not through
    /// the state). Only the breaking-point schedule uses it: undeclared, a reader is assumed
    /// to feed every algebraic channel, which is safe but, with several time-varying delays
    /// around algebraic loops, makes the number of breaking points grow exponentially.
    /// Channels of kind [`ChannelKind::State`] in `algebraic` are ignored.
    pub fn set_reader_feeds(
        &mut self,
        r: ReaderId,
        algebraic: &[ChannelId],
    ) -> Result<(), DdeError> {
        if let Some(c) = algebraic.iter().find(|c| c.0 >= self.channels.len()) {
            return Err(DdeError::UnknownId {
                what: "channel",
                index: c.0,
            });
        }
        let spec = self.readers.get_mut(r.0).ok_or(DdeError::UnknownId {
            what: "reader",
            index: r.0,
        })?;
        spec.feeds = Some(algebraic.iter().map(|c| c.0).collect());
        Ok(())
    }

    /// Adds a clock ticking at `t_k = offset_secs + k period_secs` (`k = 0, 1, …`): the
    /// instants of a sampled-data controller. The integrator lands a step on every tick before
    /// the end of the run (between ticks the regular grid goes on), calls
    /// [`crate::System::sample`] there and evaluates the right limits, as at a breaking point:
    /// what the system holds from one tick to the next (a torque, a controller's rate) may jump
    /// there without costing RK4 its order.
    ///
    /// `holds` names the algebraic channels the system keeps constant between ticks (a
    /// controller's output sent on): each of their readers sees a jump when a tick arrives
    /// (`t − T(t) = t_k`), and the integrator lands a step there too. Later arrivals (the jump
    /// echoed through the receiver's own outputs) are not landed; a state channel cannot be
    /// held (integration makes it continuous), and a held channel's jumps at the ticks are not
    /// propagated by the breaking-point schedule.
    ///
    /// ```
    /// use netrobots_dde::{ChannelKind, History, Layout};
    /// let mut layout = Layout::new();
    /// let u = layout.add_channel("u", 1, ChannelKind::Algebraic, History::Zero).unwrap();
    /// let clock = layout.add_clock(1e-3, 0.0, &[u]).unwrap();
    /// assert_eq!(clock.index(), 0);
    /// assert!(layout.add_clock(0.0, 0.0, &[]).is_err());
    /// ```
    pub fn add_clock(
        &mut self,
        period_secs: f64,
        offset_secs: f64,
        holds: &[ChannelId],
    ) -> Result<ClockId, DdeError> {
        if !(period_secs.is_finite() && period_secs > 0.0) {
            return Err(DdeError::InvalidParameter {
                name: "clock period_secs",
                value: period_secs,
                why: "must be finite and > 0",
            });
        }
        if !(offset_secs.is_finite() && offset_secs >= 0.0) {
            return Err(DdeError::InvalidParameter {
                name: "clock offset_secs",
                value: offset_secs,
                why: "must be finite and >= 0",
            });
        }
        let mut held = Vec::with_capacity(holds.len());
        for c in holds {
            let spec = self.channels.get(c.0).ok_or(DdeError::UnknownId {
                what: "channel",
                index: c.0,
            })?;
            if spec.kind != ChannelKind::Algebraic {
                return Err(DdeError::HeldStateChannel(spec.name.clone()));
            }
            held.push(c.0);
        }
        self.clocks.push(ClockSpec {
            period_secs,
            offset_secs,
            holds: held,
        });
        Ok(ClockId(self.clocks.len() - 1))
    }

    /// Number of clocks.
    pub fn clock_count(&self) -> usize {
        self.clocks.len()
    }

    /// Number of channels.
    pub fn channel_count(&self) -> usize {
        self.channels.len()
    }

    /// Number of readers.
    pub fn reader_count(&self) -> usize {
        self.readers.len()
    }

    /// Sum of all channel dimensions (length of the flat channel-value vector).
    pub fn total_channel_dim(&self) -> usize {
        self.total_dim
    }

    /// Dimension of a channel.
    pub fn channel_dim(&self, c: ChannelId) -> Option<usize> {
        self.channels.get(c.0).map(|s| s.dim)
    }

    /// Offset of a channel's first component in the flat channel-value vector.
    pub fn channel_offset(&self, c: ChannelId) -> Option<usize> {
        self.channels.get(c.0).map(|s| s.offset)
    }

    /// Name of a channel.
    pub fn channel_name(&self, c: ChannelId) -> Option<&str> {
        self.channels.get(c.0).map(|s| s.name.as_str())
    }

    /// Looks a channel up by name.
    pub fn channel_by_name(&self, name: &str) -> Option<ChannelId> {
        self.channels
            .iter()
            .position(|c| c.name == name)
            .map(ChannelId)
    }

    /// The channel a reader reads.
    pub fn reader_channel(&self, r: ReaderId) -> Option<ChannelId> {
        self.readers.get(r.0).map(|s| ChannelId(s.channel))
    }

    /// The delay model of a reader.
    pub fn reader_delay(&self, r: ReaderId) -> Option<&Delay> {
        self.readers.get(r.0).map(|s| &s.delay)
    }

    /// Largest delay bound `T_M` over all readers (0 without readers), seconds.
    pub fn max_delay_secs(&self) -> f64 {
        self.readers
            .iter()
            .map(|r| r.delay.max_delay_secs())
            .fold(0.0, f64::max)
    }

    /// Smallest delay lower bound over all readers (`inf` without readers), seconds.
    pub fn min_delay_secs(&self) -> f64 {
        self.readers
            .iter()
            .map(|r| r.delay.min_delay_secs())
            .fold(f64::INFINITY, f64::min)
    }

    /// Checks every reader against the step: `T_min >= dt` and rate `< 1`.
    pub fn check_step(&self, dt_secs: f64) -> Result<(), DdeError> {
        for (i, r) in self.readers.iter().enumerate() {
            let channel = &self.channels[r.channel].name;
            // A read exactly one step back lands on a stored node, so `T_min = dt` is allowed
            // (up to round-off in the user's numbers).
            if r.delay.min_delay_secs() < dt_secs * (1.0 - 1e-12) {
                return Err(DdeError::DelayShorterThanStep {
                    reader: i,
                    channel: channel.clone(),
                    min_delay_secs: r.delay.min_delay_secs(),
                    dt_secs,
                });
            }
            if r.delay.max_rate() >= 1.0 {
                return Err(DdeError::DelayRateTooHigh {
                    reader: i,
                    channel: channel.clone(),
                    max_rate: r.delay.max_rate(),
                });
            }
        }
        Ok(())
    }
}

/// The integrator's delay as a link sees it.
#[derive(Debug)]
struct LinkDelayOf(Delay);

impl LinkDelay for LinkDelayOf {
    fn delay_secs(&self, t_secs: f64) -> f64 {
        self.0.delay_secs(t_secs)
    }
    fn min_delay_secs(&self) -> f64 {
        self.0.min_delay_secs()
    }
    fn max_delay_secs(&self) -> f64 {
        self.0.max_delay_secs()
    }
    fn max_rate(&self) -> f64 {
        self.0.max_rate()
    }
    fn arrival_secs(&self, d_secs: f64) -> f64 {
        self.0.arrival_secs(d_secs)
    }
}

/// A fresh link of `spec` over `delay` (a new run starts from its seed).
pub(crate) fn build_link(spec: &ReaderLink, delay: &Delay) -> Result<Link, DdeError> {
    let delay = std::sync::Arc::new(LinkDelayOf(delay.clone()));
    Link::new(&spec.path, &spec.config, delay, spec.seed).map_err(|e| DdeError::Link {
        path: e.path().to_owned(),
        value: e.value(),
        reason: e.reason().to_owned(),
    })
}
