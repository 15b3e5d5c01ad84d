//! The remote controller of Figs 5.3–5.6 run as a sampled-data controller
//! (`setpoint.controller.sample_period`, issue 16): evaluated at the ticks `t_k = k T_s` on
//! what it has received then, its output held until the next tick. The robot side (the local
//! scattering at the robot, `τ_s = √(2b) z1 + b q̇` (5.4)/(5.31), `v1 = z1 + √(2b) q̇`) stays
//! continuous: it is the robot's own analogue loop, not the controller's.
//!
//! # At a tick `t_k` (equation numbers as in `system.rs`)
//! The controller reads the channel's right limits at `t_k`:
//! - waves: `v2,k = d1 v1(t_k − T1(t_k))` ((5.5)/(5.25)/(5.29), `d1 = 1` but for (5.25)), and for
//!   position feedback `q(t_k − T1(t_k))`; direct: `u_c,k = q̇(t_k − T1(t_k))` (Fig 5.3);
//! - the reference `q_d(t_k)` and its own state `x_c(t_k)`.
//!
//! The built-in law is the continuous one evaluated there:
//! `p_k = K2 (x_c(t_k) − q_d(t_k))` (5.2) or `K2 (q(t_k − T1) − q_d(t_k))` (5.28),
//! `u_c,k = (√(2b) v2,k − p_k)/(K1 + b)` (5.11), `y_c,k = K1 u_c,k + p_k` (5.2)/(5.28),
//! `z2,k = (y_c,k − b u_c,k)/√(2b)` (5.4); direct: `y_c,k = K1 u_c,k + p_k` (5.2).
//!
//! An external law ([`netrobots_experiment::Law`], `kind = "python"`) returns `z2,k` (direct:
//! `y_c,k`) from `received = [v2,k]` (position feedback `[v2,k, q(t_k − T1)]`; direct
//! `[q̇(t_k − T1)]`). The controller's other signals follow from the scattering identities
//! (5.4), `v2 = (y_c + b u_c)/√(2b)`, `z2 = (y_c − b u_c)/√(2b)`: their difference gives
//! `u_c,k = (v2,k − z2,k)/√(2b)` and then `y_c,k = b u_c,k + √(2b) z2,k` (the sum,
//! `y_c = √(b/2)(v2 + z2)`, is the same number). For the built-in law these are identities
//! (tested).
//!
//! # Held until the next tick
//! The `down` channel carries the held `z2,k` (`y_c,k`), the `monitor` the held `u_c,k`,
//! `y_c,k`, `v2,k` (both channels are the clock's held channels). The controller's state
//! becomes a held rate, `ẋ_c = u_c,k` on `[t_k, t_{k+1})`, so RK4 integrates
//! `x_c(t_{k+1}) = x_c(t_k) + T_s u_c,k` (forward Euler, the usual discretisation of a digital
//! controller) exactly up to rounding; the law at `t_k` uses `x_c(t_k)`. A tick never changes
//! the state.
//!
//! # The storage audit
//! (5.8) is computed as for the continuous loop (`D_c = ∫ K1 |u_c|²` with the held `u_c`, the
//! channel energies from the waves as sent and delivered). Sampling breaks it: between ticks
//! the controller's port power `u_cᵀ y_c` is no longer `K1 |u_c|² + d/dt ½ K2 |x_c − q_d|²`
//! (the spring moves, its force is held), and its wave pair is no longer the pair of one
//! impedance-`b` port at every instant. The residual `energy_balance_residual` measures it
//! (`O(T_s)`; docs/chapter5.md). With an external law the terms that need the controller's
//! gains (the spring `½ K2 |· − q_d|²`, `D_c`, the storage and the balance) are NaN: the law's
//! gains are its own.

use std::ops::ControlFlow;

use netrobots_dde::{Delayed, ReaderId};
use netrobots_experiment::law::{Law, LawInfo, Sample};

use crate::scenario::{Architecture, Reference, SetpointScenario};
use crate::system::Line;

/// A controller written outside the engine, with what it is told at `reset`.
pub(crate) struct External {
    pub(crate) law: Box<dyn Law>,
    pub(crate) info: LawInfo,
}

impl std::fmt::Debug for External {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("External")
            .field("info", &self.info)
            .finish_non_exhaustive()
    }
}

/// The sampled controller: its parameters, what it holds and its buffers (allocated once).
#[derive(Debug)]
pub(crate) struct Sampler {
    n: usize,
    arch: Architecture,
    k1: Vec<f64>,
    /// `1/(K1 + b)`.
    inv_k1_b: Vec<f64>,
    k2: Vec<f64>,
    line: Line,
    /// `d1` for (5.25), 1 otherwise.
    s_up: f64,
    reference: Reference,
    r_up: ReaderId,
    /// `q_d(t_k)`.
    q_d: Vec<f64>,
    /// What the controller received at the tick, as the law sees it: `[v2]`, `[v2, q]` or `[q̇]`.
    received: Vec<f64>,
    /// The law's output (`z2` or `y_c`).
    out: Vec<f64>,
    /// Held: `u_c,k`, `y_c,k`, `z2,k`, `v2,k`.
    pub(crate) u_c: Vec<f64>,
    pub(crate) y_c: Vec<f64>,
    pub(crate) z2: Vec<f64>,
    pub(crate) v2: Vec<f64>,
    external: Option<External>,
    /// Why the law stopped the run (set before `Break`), or a `reset` error to report at the
    /// first tick.
    pub(crate) error: Option<String>,
}

impl Sampler {
    pub(crate) fn new(s: &SetpointScenario, r_up: ReaderId, external: Option<External>) -> Self {
        let n = s.robot.dof();
        let z = vec![0.0; n];
        let received = match s.architecture {
            Architecture::PositionFeedback => 2 * n,
            _ => n,
        };
        let mut sampler = Self {
            n,
            arch: s.architecture,
            k1: s.k1.clone(),
            inv_k1_b: s.k1.iter().map(|k| 1.0 / (k + s.b)).collect(),
            k2: s.k2.clone(),
            line: Line::new(s.b),
            s_up: if s.architecture == Architecture::RateScaled {
                s.d1
            } else {
                1.0
            },
            reference: s.q_d.clone(),
            r_up,
            q_d: z.clone(),
            received: vec![0.0; received],
            out: z.clone(),
            u_c: z.clone(),
            y_c: z.clone(),
            z2: z.clone(),
            v2: z,
            external,
            error: None,
        };
        if let Some(e) = &mut sampler.external {
            if let Err(err) = e.law.reset(&e.info) {
                sampler.error = Some(format!("controllers[0].reset raised: {err}"));
            }
        }
        sampler
    }

    /// Whether the controller is an external law.
    pub(crate) fn is_external(&self) -> bool {
        self.external.is_some()
    }

    /// The tick at `t`: samples, evaluates the law and sets what is held (module docs).
    /// `xc` is `x_c(t_k)`.
    pub(crate) fn tick(&mut self, t: f64, xc: &[f64], d: &Delayed<'_>) -> ControlFlow<()> {
        if self.error.is_some() {
            return ControlFlow::Break(()); // the law's reset failed
        }
        let n = self.n;
        d.read_into(self.r_up, &mut self.received); // [v1], [v1, q] or [q̇] at t_k − T1(t_k)
        for v in &mut self.received[..n] {
            *v *= self.s_up; // v2 = d1 v1(t − T1) (5.25); d1 = 1 otherwise
        }
        self.reference.eval(t, &mut self.q_d);
        let waves = self.arch.uses_waves();
        let line = self.line;
        match &mut self.external {
            None => {
                let pos = if self.arch == Architecture::PositionFeedback {
                    &self.received[n..]
                } else {
                    xc
                };
                for i in 0..n {
                    let p = self.k2[i] * (pos[i] - self.q_d[i]); // (5.2) / (5.28)
                    if waves {
                        let v2 = self.received[i];
                        let (u_c, y_c, z2) = line.controller(self.k1[i], self.inv_k1_b[i], v2, p);
                        (self.v2[i], self.u_c[i], self.y_c[i], self.z2[i]) = (v2, u_c, y_c, z2);
                    } else {
                        self.u_c[i] = self.received[i]; // u_c = q̇(t − T1), Fig 5.3
                        self.y_c[i] = self.k1[i] * self.u_c[i] + p; // (5.2)
                    }
                }
            }
            Some(e) => {
                let sample = Sample {
                    t_secs: t,
                    q: &[],
                    qd: &[],
                    received: &self.received,
                };
                if let Err(err) = e.law.sample(&sample, &mut self.out) {
                    self.error = Some(format!("controllers[0] raised at t = {} s: {err}", secs(t)));
                    return ControlFlow::Break(());
                }
                if let Some(i) = self.out.iter().position(|v| !v.is_finite()) {
                    self.error = Some(format!(
                        "controllers[0] returned {}[{i}] = {} at t = {} s",
                        e.info.output.0,
                        self.out[i],
                        secs(t)
                    ));
                    return ControlFlow::Break(());
                }
                for i in 0..n {
                    if waves {
                        let (v2, z2) = (self.received[i], self.out[i]);
                        let (u_c, y_c) = line.controller_of_z2(v2, z2); // (5.4)
                        (self.v2[i], self.z2[i], self.u_c[i], self.y_c[i]) = (v2, z2, u_c, y_c);
                    } else {
                        self.u_c[i] = self.received[i];
                        self.y_c[i] = self.out[i];
                    }
                }
            }
        }
        ControlFlow::Continue(())
    }
}

/// A tick's time for a message: the shortest decimal that reads back as `t`.
fn secs(t: f64) -> String {
    let s = format!("{t:.9}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

/// What an external law of this scenario is told: role `"controller"`, no local robot (`q`,
/// `qd` empty), `received` `[("v2", n)]` (position feedback `[("v2", n), ("q", n)]`, direct
/// `[("qdot", n)]`), output `("z2", n)` (direct `("y_c", n)`), and `extra`: the caller's
/// object (the document's `model`, `controller`, `scenario`, delays and reference) with the
/// scenario's `architecture`, `K1`, `K2` (n entries each), `b`, `B_n`, `d` (`[d1, d2]`),
/// `x_c0` and, for a set point, `q_d` added.
pub(crate) fn law_info(s: &SetpointScenario, extra: serde_json::Value) -> LawInfo {
    let n = s.robot.dof();
    let (output, received): (&'static str, Vec<(String, usize)>) = match s.architecture {
        Architecture::Direct => ("y_c", vec![("qdot".into(), n)]),
        Architecture::PositionFeedback => ("z2", vec![("v2".into(), n), ("q".into(), n)]),
        _ => ("z2", vec![("v2".into(), n)]),
    };
    let mut extra = match extra {
        serde_json::Value::Object(m) => m,
        _ => serde_json::Map::new(),
    };
    let mut put = |k: &str, v: serde_json::Value| {
        extra.insert(k.into(), v);
    };
    put("architecture", s.architecture.name().into());
    put("K1", s.k1.clone().into());
    put("K2", s.k2.clone().into());
    put("b", s.b.into());
    put("B_n", s.b_n.clone().into());
    put("d", vec![s.d1, s.d2].into());
    put("x_c0", s.x_c0.clone().into());
    if let Some(q_d) = s.q_d.constant() {
        put("q_d", q_d.to_vec().into());
    }
    LawInfo {
        role: "controller",
        index: 0,
        dof: n,
        dt_secs: s.dt_secs,
        sample_period_secs: s.sample_period_secs.unwrap_or(f64::NAN),
        output: (output, n),
        received,
        extra: serde_json::Value::Object(extra),
    }
}
