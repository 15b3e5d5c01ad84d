//! The closed loop of Figs 5.3–5.6 as one [`netrobots_dde::System`]: robot (5.1)/(5.37),
//! controller (5.2)/(5.28), scattering (5.4), transmission (5.5)/(5.25)/(5.29), and the
//! running integrals that make up the storage functionals.
//!
//! # State (length `3n + 6`)
//! `[q, q̇, x_c, E1, E2, D_c, D_n, W_e, W_r]` with
//! - `E1 = ½ ∫_{t−T1(t)}^t |v1|²`, `E2 = ½ ∫_{t−T2(t)}^t |z2|²`: the energy held by the two
//!   channels (the integrals of (5.6)/(5.7) and (5.26)), integrated exactly as
//!   `Ė1 = ½|v1(t)|² − ½|v1(t − T1)|² (1 − Ṫ1(t))` (Leibniz rule, as in the proof of
//!   Theorem 5.2); `E1(0) = E2(0) = 0` because nothing was sent before `t = 0`. Over a packet
//!   link (issue 19) the receiver's output is the packet in use `u_r`, whose power `½|u_r|²`
//!   is what the channel delivers, so `Ė1 = ½|v1(t)|² − ½|u_r(t)|²` (no `1 − Ṫ`: that factor
//!   maps the continuous line's window onto the sender's clock, and a packet channel has no
//!   such window): `E` is the energy sent minus the energy delivered, negative exactly when
//!   the channel has given out more than it took in (for constant delays the two definitions
//!   agree: `Ṫ = 0`);
//! - `D_c = ∫ Σ K1_i u_ci²` (the dissipation of (5.8)), `D_n = ∫ Σ B_n,i q̇_i²` ((5.37)),
//!   `W_e = ∫ τ_eᵀ q̇` (the supply of (5.8));
//! - `W_r = −∫ Σ K2_i (s_i − q_d,i(t)) q̇_d,i(t)`, with `s = x_c` (`q` for position feedback)
//!   the position in the storage's spring: the work a moving reference `q_d(t)` does on the
//!   storage (zero for a set point). The spring `½ Σ K2_i (s_i − q_d,i)²` changes by
//!   `K2 (s − q_d)ᵀ ṡ − K2 (s − q_d)ᵀ q̇_d`; the second term is not in (5.8), which assumes
//!   `q̇_d = 0`: with it the balance reads `S(t) − S(0) + D_c + D_n = W_e + W_r`.
//!
//! # Channels (all with zero history: the Chapter 5 convention, `history = "zero"`)
//! - `up`, robot → controller, read through `T1`: `q̇` ([`ChannelKind::State`]) for
//!   [`Architecture::Direct`], the wave `v1` ([`ChannelKind::Algebraic`]) otherwise, and for
//!   [`Architecture::PositionFeedback`] `[v1, q]` (both sent through `T1`: one channel, one
//!   read; `q` algebraic to keep the breaking-point schedule linear in time, see
//!   [`WaveSystem::new`]);
//! - `down`, controller → robot, read through `T2`: `y_c` (direct) or the wave `z2`, algebraic;
//! - `monitor` (algebraic, read by nobody): `[τ_s, u_c, y_c, z1, v2, K, P, E1 + E2, S]`, so the
//!   recording holds every local signal and the storage at the recorded nodes.
//!
//! Each side computes only from what it has received (Figs 5.3–5.6):
//! - robot: `z1 = z2(t − T2)` (`d2 z2(t − T2)` for (5.25)), `τ_s = √(2b) z1 + b q̇` (from (5.4);
//!   this is (5.31) for Fig 5.6), `v1 = z1 + √(2b) q̇`; direct: `τ_s = y_c(t − T2)`;
//! - controller: `v2 = v1(t − T1)` (`d1 v1(t − T1)`), and `(K1 + b) u_c + p = √(2b) v2` with
//!   `p = K2 (x_c − q_d(t))` ((5.2), (5.11)) or `p = K2 (q(t − T1) − q_d(t))` ((5.28)), the
//!   reference taken at the controller's clock (constant for Chapter 5), then
//!   `y_c = K1 u_c + p`, `z2 = (y_c − b u_c)/√(2b)`; direct: `u_c = q̇(t − T1)`.
//!
//! # Sampled controller (`SetpointScenario::sample_period_secs`)
//! With a sample period the controller side is evaluated only at the ticks `t_k = k T_s` of
//! one clock, `add_clock(T_s, 0, &[down, monitor])` (module `sampled`): at a tick the
//! controller's equations above run on `v2 = d1 v1(t_k − T1)`, `q(t_k − T1)`, `x_c(t_k)` and
//! `q_d(t_k)` (or an external law gives `z2`), and `z2` (`y_c`), `u_c`, `y_c`, `v2` are held
//! until the next tick; `ẋ_c = u_c,k` is a held rate (forward Euler). The robot side is
//! unchanged. Without a sample period nothing of this runs (the same arithmetic, bit for bit).
//!
//! The plant is `M q̈ + C q̇ + g(q) = g(q) − τ_s + τ_e − B_n q̇`: the compensation cancels the
//! model's own gravity exactly (ERRATA 17), leaving (5.37) (or (5.1) with `B_n = 0`). For the
//! Omni that cancellation is done in closed form ([`OmniDynamics`]: `g` is never evaluated);
//! any other model adds `g(q)` and its forward dynamics subtracts it again.
//!
//! # Evaluation points
//! Both sides are computed once per evaluation point from the reads there: the integrator
//! asks for the right-hand side and the outputs of a node together
//! ([`System::rhs_and_outputs`]), which also share the Omni's trigonometry with the recorded
//! kinetic energy. The delay rates `Ṫ1`, `Ṫ2` of the channel energies come with the reads
//! ([`Delayed::read_into_with_rate`]). RK4 evaluates the right-hand side twice at each of
//! its points (stages 2 and 3, stage 4 and the new node): the reads, and for position feedback
//! the controller's side, which depends on them alone, are kept from the first
//! ([`Delayed::point_id`]), the same numbers, and so are the channel energies' terms that
//! depend on them alone (the received powers; for position feedback also the sent `|z2|²` and
//! the dissipation `Σ K1 u_c²`). The outputs alone (a step's inner channel samples) compute
//! only what the read channels carry: no torque, no delay rates.

use std::ops::ControlFlow;
use std::sync::Arc;

use netrobots_dde::{
    ChannelId, ChannelKind, ClockId, DdeError, Delayed, History, Integrator, Layout, Outputs,
    ReaderId, StepOutcome, System,
};
use netrobots_dynamics::omni::{OmniDynamics, OmniPose};
use netrobots_dynamics::{Robot, Workspace};

use crate::error::WavesError;
use crate::sampled::{External, Sampler};
use crate::scenario::{Architecture, ExternalTorque, Reference, SetpointScenario};

/// Offsets of the scalar entries of the state after `[q, q̇, x_c]` (times `3n`).
pub(crate) const ST_E1: usize = 0;
pub(crate) const ST_E2: usize = 1;
pub(crate) const ST_DC: usize = 2;
pub(crate) const ST_DN: usize = 3;
pub(crate) const ST_WE: usize = 4;
pub(crate) const ST_WR: usize = 5;
/// Number of scalar state entries after `[q, q̇, x_c]`.
pub(crate) const ST_SCALARS: usize = 6;

/// The Omni's pose at a node is computed directly at least every this many nodes (in between
/// by angle addition from the previous node's: an ulp or two each, so at most about 64 ulps of
/// the joint sines and cosines).
const POSE_DIRECT_EVERY: u32 = 32;

/// Monitor layout: five `n`-blocks then four scalars.
pub(crate) const MON_BLOCKS: usize = 5;
pub(crate) const MON_SCALARS: usize = 4;

/// Channel and reader handles.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Ids {
    /// `q̇`, `v1` or `[v1, q]` (module docs); its first `n` entries are the wave or velocity.
    pub(crate) up: ChannelId,
    pub(crate) down: ChannelId,
    pub(crate) monitor: ChannelId,
    pub(crate) r_up: ReaderId,
    pub(crate) r_down: ReaderId,
}

/// The robot's dynamics with its own gravity compensated.
#[derive(Debug)]
enum Plant {
    /// The Omni in fixed sizes, the compensation in closed form; `node` is the pose of the
    /// last node (of `q0` before the first), from which a stage's pose is taken by angle
    /// addition ([`OmniDynamics::pose_near`]), and so is the next node's, except every
    /// [`POSE_DIRECT_EVERY`]-th node, computed directly (`age`: the nodes since the last).
    Omni {
        dynamics: OmniDynamics,
        node: OmniPose,
        age: u32,
    },
    /// Any other model through [`Robot`]: `g(q)` added to the torque, removed by its forward
    /// dynamics.
    Model {
        robot: Arc<dyn Robot>,
        ws: Workspace,
    },
}

/// The transmission line's impedance `b` of (5.4) with `√(2b)` and `1/√(2b)`: the two ends'
/// scattering equations, the divisions of (5.11) and (5.4) as products with reciprocals stored
/// once.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Line {
    b: f64,
    sqrt2b: f64,
    inv_sqrt2b: f64,
}

impl Line {
    pub(crate) fn new(b: f64) -> Self {
        let sqrt2b = (2.0 * b).sqrt();
        Self {
            b,
            sqrt2b,
            inv_sqrt2b: 1.0 / sqrt2b,
        }
    }

    /// The robot's end at one joint: (5.4) solved for the torque and the sent wave from the
    /// received `z1` and `q̇`, `(τ_s, v1) = (√(2b) z1 + b q̇, z1 + √(2b) q̇)` ((5.31) for
    /// Fig 5.6).
    #[inline(always)]
    pub(crate) fn robot(&self, z1: f64, qd: f64) -> (f64, f64) {
        (self.sqrt2b * z1 + self.b * qd, z1 + self.sqrt2b * qd)
    }

    /// The controller's end at one joint from the received `v2` and the spring's force `p`
    /// ((5.2), or (5.28) for position feedback): (5.4) with `y_c = K1 u_c + p` gives
    /// `(K1 + b) u_c + p = √(2b) v2` ((5.11)), and `z2 = (y_c − b u_c)/√(2b)`; `inv_k1_b` is
    /// `1/(K1 + b)`. Returns `(u_c, y_c, z2)`.
    #[inline(always)]
    pub(crate) fn controller(&self, k1: f64, inv_k1_b: f64, v2: f64, p: f64) -> (f64, f64, f64) {
        let u_c = (self.sqrt2b * v2 - p) * inv_k1_b; // (5.11)
        let y_c = k1 * u_c + p;
        (u_c, y_c, (y_c - self.b * u_c) * self.inv_sqrt2b) // (5.4)
    }

    /// The controller's end when a law gives `z2` from `v2`: (5.4) solved for
    /// `u_c = (v2 − z2)/√(2b)` and `y_c = b u_c + √(2b) z2`. Returns `(u_c, y_c)`.
    #[inline(always)]
    pub(crate) fn controller_of_z2(&self, v2: f64, z2: f64) -> (f64, f64) {
        let u_c = (v2 - z2) * self.inv_sqrt2b;
        (u_c, self.b * u_c + self.sqrt2b * z2)
    }
}

/// Per-joint storage: a fixed array for three-joint robots (the Omni), so that the per-joint
/// loops have a constant length and unroll; a vector of `n` for any other robot.
pub(crate) trait Joints: std::fmt::Debug + AsRef<[f64]> + AsMut<[f64]> {
    /// The length when it is fixed.
    const FIXED: Option<usize>;
    /// Storage for two per-joint values (`2n`): the received `[v1, q]`.
    type Pair: std::fmt::Debug + AsRef<[f64]> + AsMut<[f64]>;
    /// `n` zeros.
    fn zeros(n: usize) -> Self;
    /// `2n` zeros.
    fn pair_zeros(n: usize) -> Self::Pair;
    /// A copy of `v` (length `n`).
    fn of(v: &[f64]) -> Self;
}

impl Joints for [f64; 3] {
    const FIXED: Option<usize> = Some(3);
    type Pair = [f64; 6];
    fn zeros(_: usize) -> Self {
        [0.0; 3]
    }
    fn pair_zeros(_: usize) -> [f64; 6] {
        [0.0; 6]
    }
    fn of(v: &[f64]) -> Self {
        *joints(v)
    }
}

impl Joints for Vec<f64> {
    const FIXED: Option<usize> = None;
    type Pair = Vec<f64>;
    fn zeros(n: usize) -> Self {
        vec![0.0; n]
    }
    fn pair_zeros(n: usize) -> Vec<f64> {
        vec![0.0; 2 * n]
    }
    fn of(v: &[f64]) -> Self {
        v.to_vec()
    }
}

/// Per-joint signals at one evaluation point (scratch).
#[derive(Debug)]
struct Signals<J: Joints> {
    /// Received: `v1(t − T1)` (`q̇(t − T1)` for direct) in the first `n` entries, then
    /// `q(t − T1)` for position feedback; `z2(t − T2)` (`y_c(t − T2)`).
    r_up: J::Pair,
    r_down: J,
    tau_s: J,
    u_c: J,
    y_c: J,
    v1: J,
    z1: J,
    v2: J,
    z2: J,
    /// The torque besides the compensation, `−τ_s + τ_e − B_n q̇` of (5.37).
    tau: J,
    /// `τ_e(t)` (zero, never written, without an external torque).
    tau_ext: J,
    /// `q̇_d(t)` (zero, never written, for a set point).
    qd_rate: J,
    /// The received powers of the channel energies at the point (functions of the reads alone,
    /// kept with them): `|v1(t − T1)|² (1 − Ṫ1)`, `|z2(t − T2)|² (1 − Ṫ2)` (module docs; over a
    /// packet link without the `1 − Ṫ`), from the delay rates read with the values.
    received: [f64; 2],
    /// Position feedback's continuous controller side, a function of the reads alone: the sent
    /// power `|z2|²` and the dissipation `Σ K1_i u_ci²`, kept with them.
    controller_powers: [f64; 2],
}

/// The delay system of one scenario, its per-joint values in `J`. With `PLAIN` it is the
/// continuous position-feedback loop to a set point ([`Architecture::PositionFeedback`] without
/// a sampled controller, a moving reference, an external torque or packet links: Chapter 5's
/// experiments), known when compiled, so that its evaluations test none of those options.
#[derive(Debug)]
pub(crate) struct WaveSystem<J: Joints, const PLAIN: bool> {
    plant: Plant,
    pub(crate) n: usize,
    /// Wave transmission: every architecture but [`Architecture::Direct`].
    waves: bool,
    /// [`Architecture::PositionFeedback`]: the controller's spring acts on `q(t − T1)` (5.28).
    pf: bool,
    k1: J,
    /// `1/(K1 + b)`, per joint (`K1 + b` is the coefficient of `u_c` in (5.11)).
    inv_k1_b: J,
    k2: J,
    line: Line,
    /// Scaling of the received waves: `d1`, `d2` for (5.25), 1 otherwise.
    s_up: f64,
    s_down: f64,
    b_n: J,
    /// `q_d` at the evaluation point (the set point, never rewritten, when `moving` is `None`).
    q_d: J,
    /// A moving reference (`None` for a set point).
    moving: Option<Reference>,
    tau_e: Option<ExternalTorque>,
    pub(crate) ids: Ids,
    /// Whether the up / down reader carries a packet link (its channel energy is then sent
    /// minus delivered, module docs).
    linked: [bool; 2],
    w: Signals<J>,
    /// The point whose reads `w` holds ([`Delayed::point_id`]; 0 for none: before the first,
    /// and after outputs computed afresh).
    point: u64,
    /// The sampled controller (`None`: the continuous one).
    pub(crate) sampled: Option<Box<Sampler>>,
}

impl<J: Joints, const PLAIN: bool> WaveSystem<J, PLAIN> {
    /// Builds the system and its layout from a validated scenario (`external`: the law of a
    /// sampled controller run outside the engine).
    pub(crate) fn new(
        s: &SetpointScenario,
        external: Option<External>,
    ) -> Result<(Self, Layout), WavesError> {
        let n = s.robot.dof();
        let waves = s.architecture.uses_waves();
        let mut layout = Layout::new();
        let up = if s.architecture == Architecture::PositionFeedback {
            // q rides with v1 (the same delay T1: one channel, one read). The channel is
            // algebraic although q is a function of the state: the schedule then gives q the
            // breaks of v1 (its switch-on at t = 0, the arrivals of the z2 read that feeds v1),
            // all landed on anyway, and not the order-2 kinks q inherits from every wave
            // arrival. As a state channel each of those kinks would start a new chain of z2/v1
            // breaks around the wave loop (more than 10⁶ breaking points in 20 s under (5.41)).
            // Those kinks reach the controller through the same delay T1 as the v1 jump that
            // caused them, at a time already landed on.
            layout.add_channel("v1_q", 2 * n, ChannelKind::Algebraic, History::Zero)?
        } else if waves {
            layout.add_channel("v1", n, ChannelKind::Algebraic, History::Zero)?
        } else {
            layout.add_channel("qdot", n, ChannelKind::State, History::Zero)?
        };
        let down = layout.add_channel(
            if waves { "z2" } else { "y_c" },
            n,
            ChannelKind::Algebraic,
            History::Zero,
        )?;
        let monitor = layout.add_channel(
            "monitor",
            MON_BLOCKS * n + MON_SCALARS,
            ChannelKind::Algebraic,
            History::Zero,
        )?;
        // The channels are functions of q̇ and x_c (q for position feedback) besides the reads;
        // the monitor's storage reads the rest only where it is recorded (never at the inner
        // samples).
        let pf = s.architecture == Architecture::PositionFeedback;
        layout.set_outputs_state(0..if pf { 2 * n } else { 3 * n });
        let r_up = layout.add_reader(up, s.t1.clone())?;
        let r_down = layout.add_reader(down, s.t2.clone())?;
        // What each read enters directly (the breaking-point schedule follows these).
        layout.set_reader_feeds(r_up, &[down, monitor])?;
        layout.set_reader_feeds(r_down, &[up, monitor])?;
        // Packet links (issue 19): after an expiry the waves (and the direct loop's velocity
        // and torque) read zero, position feedback's q keeps the packet's value.
        let up_zero: Vec<bool> = (0..layout.channel_dim(up).unwrap_or(n))
            .map(|k| k < n)
            .collect();
        for (r, link, zero) in [
            (r_up, &s.link_forward, up_zero),
            (r_down, &s.link_backward, vec![true; n]),
        ] {
            if let Some(l) = link {
                layout.set_reader_link(
                    r,
                    netrobots_dde::ReaderLink {
                        zero_on_expiry: zero,
                        ..l.clone()
                    },
                )?;
            }
        }
        let sampled = match s.sample_period_secs {
            Some(ts) => {
                // The controller's output and its recorded signals are held (module `sampled`).
                layout.add_clock(ts, 0.0, &[down, monitor])?;
                Some(Box::new(Sampler::new(s, r_up, external)))
            }
            None => None,
        };
        let (s_up, s_down) = if s.architecture == Architecture::RateScaled {
            (s.d1, s.d2)
        } else {
            (1.0, 1.0)
        };
        let plant = match OmniDynamics::of(s.robot.as_ref()) {
            Some(dynamics) => Plant::Omni {
                node: dynamics.pose(joints(&s.q0)),
                age: 0,
                dynamics,
            },
            None => Plant::Model {
                robot: s.robot.clone(),
                ws: Workspace::new(s.robot.as_ref()),
            },
        };
        let z = || J::zeros(n);
        let sys = Self {
            plant,
            n,
            waves,
            pf,
            k1: J::of(&s.k1),
            inv_k1_b: J::of(&s.k1.iter().map(|k| 1.0 / (k + s.b)).collect::<Vec<_>>()),
            k2: J::of(&s.k2),
            line: Line::new(s.b),
            s_up,
            s_down,
            b_n: J::of(&s.b_n),
            q_d: J::of(&s.q_d.at(0.0)),
            moving: s.q_d.is_moving().then(|| s.q_d.clone()),
            tau_e: s.external_torque.clone(),
            ids: Ids {
                up,
                down,
                monitor,
                r_up,
                r_down,
            },
            linked: [s.link_forward.is_some(), s.link_backward.is_some()],
            w: Signals {
                r_up: J::pair_zeros(n),
                r_down: z(),
                tau_s: z(),
                u_c: z(),
                y_c: z(),
                v1: z(),
                z1: z(),
                v2: z(),
                z2: z(),
                tau: z(),
                tau_ext: z(),
                qd_rate: z(),
                received: [0.0; 2],
                controller_powers: [0.0; 2],
            },
            point: 0,
            sampled,
        };
        assert!(
            !PLAIN
                || (sys.pf
                    && sys.sampled.is_none()
                    && sys.moving.is_none()
                    && sys.tau_e.is_none()
                    && sys.linked == [false; 2]),
            "PLAIN: the continuous loop to a set point only"
        );
        Ok((sys, layout))
    }

    /// Both sides of the network at the evaluation point from the state and the received
    /// signals, into `self.w`. With `RHS` (a right-hand side) what the derivative and the read
    /// channels need, and what comes from the reads alone is kept for the point's other
    /// right-hand side (RK4's stages come in pairs); without it (the outputs alone, at the
    /// inner samples, which are single points) only what the channels need, afresh. With
    /// `MONITOR` also the signals only the monitor records (`τ_s` there, `z1`, `v2`, `y_c` of
    /// the waves).
    #[inline(always)]
    fn sides<const MONITOR: bool, const RHS: bool>(&mut self, t: f64, x: &[f64], d: &Delayed<'_>) {
        let n = J::FIXED.unwrap_or(self.n);
        // The architecture (fixed with `PLAIN`).
        let (pf, waves) = (PLAIN || self.pf, PLAIN || self.waves);
        let sampled = if PLAIN { None } else { self.sampled.as_deref() };
        let moving = if PLAIN { None } else { self.moving.as_ref() };
        let linked = if PLAIN { [false; 2] } else { self.linked };
        // The waves' scaling: 1 but for (5.25).
        let (s_up, s_down) = if PLAIN {
            (1.0, 1.0)
        } else {
            (self.s_up, self.s_down)
        };
        if let Some(r) = moving {
            r.eval(t, self.q_d.as_mut()); // q_d(t) at the controller's clock
        }
        let x = &x[..3 * n + ST_SCALARS]; // one length check for the fixed sizes
        let (qd, xc) = (&x[n..2 * n], &x[2 * n..3 * n]);
        let (k1, k2, q_d) = (self.k1.as_ref(), self.k2.as_ref(), self.q_d.as_ref());
        let inv_k1_b = self.inv_k1_b.as_ref();
        // The reads, the received powers and for position feedback the controller's side (a
        // function of the reads alone) are kept for the point's other evaluation (RK4's stages
        // 2 and 3, stage 4 and the new node: `Delayed::point_id`).
        let point = if RHS { d.point_id() } else { 0 };
        let fresh = !RHS || point != self.point;
        self.point = point;
        // The plant's torque: for the derivative and the monitor.
        let torque = RHS || MONITOR;
        let w = self.w.slices();
        let up = if pf { 2 * n } else { n }; // [v1, q](t − T1) or v1 (q̇)(t − T1)
        if fresh && RHS {
            let rate_down = d.read_into_with_rate(self.ids.r_down, w.r_down);
            let rate_up = d.read_into_with_rate(self.ids.r_up, &mut w.r_up[..up]);
            if waves {
                // Over a packet link the delivered power is the packet's, unweighted (module
                // docs).
                let r1 = if linked[0] { 1.0 } else { 1.0 - rate_up };
                let r2 = if linked[1] { 1.0 } else { 1.0 - rate_down };
                *w.received = [sq(&w.r_up[..n]) * r1, sq(w.r_down) * r2];
            }
        } else if fresh {
            d.read_into(self.ids.r_down, w.r_down);
            d.read_into(self.ids.r_up, &mut w.r_up[..up]);
        }
        let (r_up, r_q) = w.r_up.split_at(n);
        let line = self.line;
        if let Some(h) = sampled {
            // The controller's side is what it holds since its last tick (module `sampled`).
            for i in 0..n {
                if waves {
                    // Robot side as below: (5.5)/(5.25)/(5.29), (5.4)/(5.31).
                    let z1 = s_down * w.r_down[i];
                    (w.tau_s[i], w.v1[i]) = line.robot(z1, qd[i]);
                    w.z2[i] = h.z2[i];
                    if MONITOR {
                        (w.z1[i], w.v2[i]) = (z1, h.v2[i]);
                    }
                } else {
                    w.tau_s[i] = w.r_down[i]; // τ_s(t) = y_c(t − T2), Fig 5.3
                }
                w.u_c[i] = h.u_c[i];
                w.y_c[i] = h.y_c[i];
            }
            return;
        }
        if !waves {
            for i in 0..n {
                // Fig 5.3: τ_s(t) = y_c(t − T2), u_c(t) = q̇(t − T1), (5.2).
                w.tau_s[i] = w.r_down[i];
                w.u_c[i] = r_up[i];
                w.y_c[i] = k1[i] * w.u_c[i] + k2[i] * (xc[i] - q_d[i]);
            }
            return;
        }
        if pf {
            if fresh {
                for i in 0..n {
                    // Controller side: v2 from (5.29); (5.4) with (5.28), the spring on the
                    // received q(t − T1(t)), gives (K1 + b) u_c + p = √(2b) v2 ((5.11)).
                    let z1 = s_down * w.r_down[i]; // (5.29)
                    let v2 = s_up * r_up[i];
                    let p = k2[i] * (r_q[i] - q_d[i]); // (5.28)
                    let (u_c, y_c, z2) = line.controller(k1[i], inv_k1_b[i], v2, p);
                    (w.z1[i], w.v2[i], w.y_c[i], w.u_c[i], w.z2[i]) = (z1, v2, y_c, u_c, z2);
                }
                if RHS {
                    *w.controller_powers = [sq(w.z2), dissipation(k1, w.u_c)];
                }
            }
            for i in 0..n {
                // Robot side: (5.4) solved for τ_s ((5.31)) and v1.
                let (tau_s, v1) = line.robot(w.z1[i], qd[i]);
                if torque {
                    w.tau_s[i] = tau_s;
                }
                w.v1[i] = v1;
            }
            return;
        }
        for i in 0..n {
            // Robot side: (5.5)/(5.25) then (5.4) solved for τ_s and v1.
            let z1 = s_down * w.r_down[i];
            let (tau_s, v1) = line.robot(z1, qd[i]);
            if torque {
                w.tau_s[i] = tau_s;
            }
            w.v1[i] = v1;
            // Controller side: v2 from (5.5)/(5.25); (5.4) with (5.2) gives
            // (K1 + b) u_c + p = √(2b) v2 ((5.11)).
            let v2 = s_up * r_up[i];
            let p = k2[i] * (xc[i] - q_d[i]); // (5.2)
            let (u_c, y_c, z2) = line.controller(k1[i], inv_k1_b[i], v2, p);
            (w.u_c[i], w.z2[i]) = (u_c, z2);
            if MONITOR {
                (w.z1[i], w.v2[i], w.y_c[i]) = (z1, v2, y_c);
            }
        }
    }

    /// `dx/dt` from the sides in `self.w`; at a node (`at_node`) the Omni's pose is kept (see
    /// [`Plant::Omni`]), and with `energy` `½ q̇ᵀ M q̇` is returned too (from the same
    /// trigonometry for the Omni).
    #[inline(always)]
    fn derivative(
        &mut self,
        t: f64,
        x: &[f64],
        dx: &mut [f64],
        at_node: bool,
        energy: bool,
    ) -> Option<f64> {
        let n = J::FIXED.unwrap_or(self.n);
        // The architecture (fixed with `PLAIN`).
        let (pf, waves) = (PLAIN || self.pf, PLAIN || self.waves);
        let sampled = if PLAIN { None } else { self.sampled.as_deref() };
        let (tau_e, moving) = if PLAIN {
            (None, None)
        } else {
            (self.tau_e.as_ref(), self.moving.as_ref())
        };
        let (x, dx) = (&x[..3 * n + ST_SCALARS], &mut dx[..3 * n + ST_SCALARS]);
        let (q, qd) = (&x[..n], &x[n..2 * n]);
        let (k1, b_n) = (self.k1.as_ref(), self.b_n.as_ref());
        let w = self.w.slices();
        if let Some(te) = tau_e {
            te.eval(t, w.tau_ext);
            for i in 0..n {
                w.tau[i] = -w.tau_s[i] + w.tau_ext[i] - b_n[i] * qd[i]; // (5.37)
            }
        } else {
            for i in 0..n {
                w.tau[i] = -w.tau_s[i] - b_n[i] * qd[i]; // (5.37), τ_e = 0
            }
        }
        let qdd = &mut dx[n..2 * n];
        let energy = match &mut self.plant {
            Plant::Omni {
                dynamics,
                node,
                age,
            } => {
                let (q, qd) = (joints(q), joints(qd));
                let near;
                let pose = if at_node {
                    // Angle addition chains from node to node; the direct pose every
                    // POSE_DIRECT_EVERY nodes bounds the rounding it accumulates.
                    *age += 1;
                    *node = if *age < POSE_DIRECT_EVERY {
                        dynamics.pose_near(q, node)
                    } else {
                        *age = 0;
                        dynamics.pose(q)
                    };
                    &*node
                } else {
                    near = dynamics.pose_near(q, node);
                    &near
                };
                qdd.copy_from_slice(&dynamics.compensated_forward_dynamics(
                    pose,
                    qd,
                    joints(w.tau),
                ));
                energy.then(|| pose.kinetic_energy(qd))
            }
            Plant::Model { robot, ws } => {
                // Gravity compensation of the plant's own g(q), removed again by the dynamics.
                robot.gravity(q, qdd);
                for i in 0..n {
                    w.tau[i] += qdd[i];
                }
                robot.forward_dynamics(q, qd, w.tau, ws, qdd);
                energy.then(|| robot.kinetic_energy(q, qd, ws))
            }
        };
        dx[..n].copy_from_slice(qd);
        dx[2 * n..3 * n].copy_from_slice(w.u_c); // ẋ_c = u_c (5.2); sampled: u_c,k held
        let s = &mut dx[3 * n..];
        // Position feedback's continuous controller side came with the reads (see `sides`).
        let [z2_power, dc] = if pf && sampled.is_none() {
            *w.controller_powers
        } else {
            [sq(w.z2), dissipation(k1, w.u_c)]
        };
        if waves {
            // d/dt ½∫_{t−T(t)}^t |w|² = ½|w(t)|² − ½|w(t − T)|² (1 − Ṫ) (proof of Thm 5.2).
            let [up, down] = *w.received;
            s[ST_E1] = 0.5 * (sq(w.v1) - up);
            s[ST_E2] = 0.5 * (z2_power - down);
        } else {
            s[ST_E1] = 0.0;
            s[ST_E2] = 0.0;
        }
        s[ST_DC] = dc;
        s[ST_DN] = dissipation(b_n, qd);
        s[ST_WE] = match tau_e {
            Some(_) => (0..n).map(|i| w.tau_ext[i] * qd[i]).sum(),
            None => 0.0, // τ_e = 0
        };
        s[ST_WR] = match moving {
            Some(r) => {
                // −K2 (s − q_d)ᵀ q̇_d, s the storage spring's position (module docs).
                r.rate(t, w.qd_rate);
                let (k2, q_d) = (self.k2.as_ref(), self.q_d.as_ref());
                let pos = if pf { q } else { &x[2 * n..3 * n] };
                -(0..n)
                    .map(|i| k2[i] * (pos[i] - q_d[i]) * w.qd_rate[i])
                    .sum::<f64>()
            }
            None => 0.0, // a set point does no work
        };
        energy
    }

    /// The channels from the sides in `self.w`, with the monitor when it is wanted
    /// (`monitor`: [`Outputs::wants`], asked once by the caller); `kinetic` is `½ q̇ᵀ M q̇`
    /// when the caller has it (else computed here for the monitor).
    #[inline(always)]
    fn write_outputs(
        &mut self,
        x: &[f64],
        out: &mut Outputs<'_>,
        monitor: bool,
        kinetic: Option<f64>,
    ) {
        let n = J::FIXED.unwrap_or(self.n);
        // The architecture (fixed with `PLAIN`).
        let (pf, waves) = (PLAIN || self.pf, PLAIN || self.waves);
        let x = &x[..3 * n + ST_SCALARS];
        let (q, qd, xc) = (&x[..n], &x[n..2 * n], &x[2 * n..3 * n]);
        let w = &self.w;
        if pf {
            let up = out.channel_mut(self.ids.up);
            if up.len() == 2 * n {
                up[..n].copy_from_slice(w.v1.as_ref());
                up[n..].copy_from_slice(q);
            }
            out.set(self.ids.down, w.z2.as_ref());
        } else if waves {
            out.set(self.ids.up, w.v1.as_ref());
            out.set(self.ids.down, w.z2.as_ref());
        } else {
            out.set(self.ids.up, qd);
            out.set(self.ids.down, w.y_c.as_ref());
        }
        if !monitor {
            return; // the monitor (torques, energies) is recorded, never read
        }
        let kinetic = kinetic.unwrap_or_else(|| self.plant.kinetic_energy(q, qd));
        let w = &self.w;
        let (k2, q_d) = (self.k2.as_ref(), self.q_d.as_ref());
        let pos = if pf { q } else { xc };
        let mut potential = 0.0;
        for i in 0..n {
            // ½ K2 |x_c − q_d|² of (5.6), or ½ K2 |q − q_d|² of Theorem 5.3.
            let e = pos[i] - q_d[i];
            potential += 0.5 * k2[i] * e * e;
        }
        let s = &x[3 * n..];
        let channel = s[ST_E1] + s[ST_E2];
        let storage = kinetic + potential + if pf { 0.0 } else { channel };
        let m = out.channel_mut(self.ids.monitor);
        if m.len() != MON_BLOCKS * n + MON_SCALARS {
            return; // unknown id: the integrator reports the misuse
        }
        for (k, v) in [&w.tau_s, &w.u_c, &w.y_c, &w.z1, &w.v2]
            .into_iter()
            .enumerate()
        {
            m[k * n..(k + 1) * n].copy_from_slice(v.as_ref());
        }
        let o = MON_BLOCKS * n;
        m[o] = kinetic;
        m[o + 1] = potential;
        m[o + 2] = channel;
        m[o + 3] = storage;
    }
}

/// [`Signals`] as slices, borrowed at once.
struct SignalSlices<'a> {
    r_up: &'a mut [f64],
    r_down: &'a mut [f64],
    tau_s: &'a mut [f64],
    u_c: &'a mut [f64],
    y_c: &'a mut [f64],
    v1: &'a mut [f64],
    z1: &'a mut [f64],
    v2: &'a mut [f64],
    z2: &'a mut [f64],
    tau: &'a mut [f64],
    tau_ext: &'a mut [f64],
    qd_rate: &'a mut [f64],
    received: &'a mut [f64; 2],
    controller_powers: &'a mut [f64; 2],
}

impl<J: Joints> Signals<J> {
    #[inline(always)]
    fn slices(&mut self) -> SignalSlices<'_> {
        SignalSlices {
            r_up: self.r_up.as_mut(),
            r_down: self.r_down.as_mut(),
            tau_s: self.tau_s.as_mut(),
            u_c: self.u_c.as_mut(),
            y_c: self.y_c.as_mut(),
            v1: self.v1.as_mut(),
            z1: self.z1.as_mut(),
            v2: self.v2.as_mut(),
            z2: self.z2.as_mut(),
            tau: self.tau.as_mut(),
            tau_ext: self.tau_ext.as_mut(),
            qd_rate: self.qd_rate.as_mut(),
            received: &mut self.received,
            controller_powers: &mut self.controller_powers,
        }
    }
}

/// `|v|²`.
#[inline(always)]
fn sq(v: &[f64]) -> f64 {
    v.iter().map(|a| a * a).sum::<f64>()
}

/// `Σ k_i v_i²` (the integrands of `D_c` and `D_n`).
#[inline(always)]
fn dissipation(k: &[f64], v: &[f64]) -> f64 {
    let mut sum = 0.0;
    for (k, v) in k.iter().zip(v) {
        sum += k * v * v;
    }
    sum
}

/// The Omni's three joints of a per-joint slice (the plant has exactly three).
#[inline(always)]
fn joints(v: &[f64]) -> &[f64; 3] {
    v.try_into().expect("the Omni has three joints")
}

impl Plant {
    /// `½ q̇ᵀ M(q) q̇`.
    fn kinetic_energy(&mut self, q: &[f64], qd: &[f64]) -> f64 {
        match self {
            Self::Omni { dynamics, .. } => dynamics.pose(joints(q)).kinetic_energy(joints(qd)),
            Self::Model { robot, ws } => robot.kinetic_energy(q, qd, ws),
        }
    }
}

impl<J: Joints, const PLAIN: bool> System for WaveSystem<J, PLAIN> {
    fn state_dim(&self) -> usize {
        3 * self.n + ST_SCALARS
    }

    fn sample(&mut self, _clock: ClockId, t: f64, x: &[f64], d: &Delayed<'_>) -> ControlFlow<()> {
        let n = self.n;
        match self.sampled.as_deref_mut() {
            Some(h) => h.tick(t, &x[2 * n..3 * n], d), // x_c(t_k)
            None => ControlFlow::Continue(()),
        }
    }

    #[inline(always)]
    fn rhs(&mut self, t: f64, x: &[f64], d: &Delayed<'_>, dx: &mut [f64]) {
        self.sides::<false, true>(t, x, d);
        self.derivative(t, x, dx, false, false);
    }

    #[inline(always)]
    fn outputs(&mut self, t: f64, x: &[f64], d: &Delayed<'_>, out: &mut Outputs<'_>) {
        let monitor = out.wants(self.ids.monitor);
        if monitor {
            self.sides::<true, false>(t, x, d);
        } else {
            self.sides::<false, false>(t, x, d);
        }
        self.write_outputs(x, out, monitor, None);
    }

    #[inline(always)]
    fn rhs_and_outputs(
        &mut self,
        t: f64,
        x: &[f64],
        d: &Delayed<'_>,
        dx: &mut [f64],
        out: &mut Outputs<'_>,
    ) {
        let recorded = out.wants(self.ids.monitor);
        if recorded {
            self.sides::<true, true>(t, x, d);
        } else {
            self.sides::<false, true>(t, x, d);
        }
        let kinetic = self.derivative(t, x, dx, true, recorded);
        self.write_outputs(x, out, recorded, kinetic);
    }
}

/// The system with the per-joint storage its robot's size calls for (see [`Joints`]).
#[derive(Debug)]
pub(crate) enum AnyWaveSystem {
    /// The continuous position-feedback loop of a three-joint robot (the Omni) to a set
    /// point, without external torque or packet links (see [`WaveSystem`]).
    ThreePlain(WaveSystem<[f64; 3], true>),
    Three(WaveSystem<[f64; 3], false>),
    Any(WaveSystem<Vec<f64>, false>),
}

impl AnyWaveSystem {
    /// Builds the system and its layout from a validated scenario.
    pub(crate) fn new(
        s: &SetpointScenario,
        external: Option<External>,
    ) -> Result<(Self, Layout), WavesError> {
        let plain = s.architecture == Architecture::PositionFeedback
            && s.sample_period_secs.is_none()
            && !s.q_d.is_moving()
            && s.external_torque.is_none()
            && s.link_forward.is_none()
            && s.link_backward.is_none();
        Ok(if s.robot.dof() == 3 && plain {
            let (sys, layout) = WaveSystem::new(s, external)?;
            (Self::ThreePlain(sys), layout)
        } else if s.robot.dof() == 3 {
            let (sys, layout) = WaveSystem::new(s, external)?;
            (Self::Three(sys), layout)
        } else {
            let (sys, layout) = WaveSystem::new(s, external)?;
            (Self::Any(sys), layout)
        })
    }

    /// The sampled controller, if any.
    pub(crate) fn sampler(&self) -> Option<&Sampler> {
        match self {
            Self::ThreePlain(s) => s.sampled.as_deref(),
            Self::Three(s) => s.sampled.as_deref(),
            Self::Any(s) => s.sampled.as_deref(),
        }
    }

    /// Number of joints.
    pub(crate) fn n(&self) -> usize {
        match self {
            Self::ThreePlain(s) => s.n,
            Self::Three(s) => s.n,
            Self::Any(s) => s.n,
        }
    }

    /// Channel and reader handles.
    pub(crate) fn ids(&self) -> Ids {
        match self {
            Self::ThreePlain(s) => s.ids,
            Self::Three(s) => s.ids,
            Self::Any(s) => s.ids,
        }
    }

    /// [`Integrator::reset`] on the system.
    pub(crate) fn reset(
        &mut self,
        integ: &mut Integrator,
        x0: &[f64],
        t_end_secs: f64,
    ) -> Result<(), DdeError> {
        match self {
            Self::ThreePlain(s) => integ.reset(s, x0, t_end_secs),
            Self::Three(s) => integ.reset(s, x0, t_end_secs),
            Self::Any(s) => integ.reset(s, x0, t_end_secs),
        }
    }

    /// [`Integrator::step`] on the system.
    #[inline]
    pub(crate) fn step(&mut self, integ: &mut Integrator) -> Result<StepOutcome, DdeError> {
        match self {
            Self::ThreePlain(s) => integ.step(s),
            Self::Three(s) => integ.step(s),
            Self::Any(s) => integ.step(s),
        }
    }
}
