//! Generated networks: the `[network]` table of docs/scenario.md ("N robots on a directed
//! ring", "N robots on a random strongly connected graph of mean in-degree k, seed s") and the
//! fixed algorithms that expand it into robots and edges.
//!
//! Everything here is deterministic and machine-independent: the only randomness is
//! [`SplitMix64`] (integer arithmetic, specified below), so the same table gives the same
//! graph and the same initial conditions on every machine and every version that keeps these
//! algorithms. [`crate::validate()`] checks the table (each error naming `network.<field>`),
//! checks the template robot and edge once (at `network.robot`, `network.edge`) and builds
//! every generated robot and edge from them.

use serde::{Deserialize, Serialize};

use netrobots_experiment::SimError;

use crate::scenario::{DelaySpec, EdgeSpec, RobotSpec};

/// Most robots a generated network may have (the same cap as an explicit `robots` array,
/// [`crate::validate::MAX_ROBOTS`]).
pub use crate::validate::MAX_ROBOTS;

/// Most edges a generated network may have (`round(degree · n)`): 10⁶ delayed edges take
/// about 0.6 GB of integrator readers and plans (measured: 0.6 kB per edge at n = 10 000,
/// benches/scale.py).
pub const MAX_EDGES: usize = 1_000_000;

/// The `[network]` table: a generated graph of identical robots (a template) whose initial
/// joint angles may be spread deterministically.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetworkSpec {
    /// `"ring"`: edges `i → i+1 (mod n)`; `"random"`: a random strongly connected graph.
    pub topology: Topology,
    /// Number of robots, 2 ≤ n ≤ [`MAX_ROBOTS`].
    pub n: usize,
    /// Mean in-degree k (edges per robot), `"random"` only (required there): the graph has
    /// `round(k · n)` edges, 1 ≤ k ≤ n − 1, at most [`MAX_EDGES`] edges.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub degree: Option<f64>,
    /// Seed of the random graph and of the spread of initial conditions. Default 0.
    #[serde(default)]
    pub seed: u64,
    /// Half-width of the spread of initial joint angles, rad (≥ 0): robot i starts at
    /// `robot.q0 + q0_spread · u_i`, `u_i` uniform in `[−1, 1)` per joint, drawn from the seed.
    /// Default 0 (every robot at `robot.q0`).
    #[serde(default)]
    pub q0_spread: f64,
    /// The template robot: the fields of one `[[robots]]` entry.
    pub robot: RobotSpec,
    /// The template edge: the fields of one `edges` entry. Default: weight 1, d 1, no delay.
    #[serde(default = "default_edge")]
    pub edge: EdgeSpec,
}

fn default_edge() -> EdgeSpec {
    EdgeSpec {
        weight: 1.0,
        d: 1.0,
        delay: DelaySpec::default(),
        link: None,
    }
}

/// The shape of a generated graph.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Topology {
    /// The directed ring `0 → 1 → … → n−1 → 0` (agents `1->2`, …, `n->1`): balanced, in-degree 1.
    Ring,
    /// A directed ring through a seeded random permutation (strongly connected by
    /// construction) plus uniformly drawn extra edges up to the mean in-degree
    /// ([`random_strongly_connected`]).
    Random,
}

/// SplitMix64 (G. L. Steele, D. Lea, C. H. Flood, "Fast splittable pseudorandom number
/// generators", OOPSLA 2014): plain integer arithmetic, the same numbers on every machine; the
/// packet links' generator seeds from it too.
///
/// ```
/// use netrobots_network::generate::SplitMix64;
/// let mut g = SplitMix64::new(1234567);
/// // Vigna's splitmix64.c from x = 1234567:
/// assert_eq!(g.next_u64(), 6457827717110365317);
/// assert_eq!(g.next_u64(), 3203168211198807973);
/// ```
pub use netrobots_links::rng::SplitMix64;

/// The stream of the initial conditions, independent of the graph's: SplitMix64 seeded with
/// the first output of SplitMix64 at `seed XOR 0x7130_5f73_7072_6561` (so that a ring and a
/// random graph of one seed start alike, and changing the degree moves no robot).
pub fn initial_stream(seed: u64) -> SplitMix64 {
    SplitMix64::new(SplitMix64::new(seed ^ 0x7130_5f73_7072_6561).next_u64())
}

/// The directed ring `i → i+1 (mod n)` as `(from, to)` pairs, 0-based, in order of `from`.
pub fn ring(n: usize) -> Vec<(usize, usize)> {
    if n < 2 {
        return Vec::new();
    }
    (0..n).map(|i| (i, (i + 1) % n)).collect()
}

/// A random strongly connected directed graph on `0..n` with `edges` edges (n ≤ edges ≤
/// n (n − 1)), no self-loops, no duplicates, as `(from, to)` pairs, from the SplitMix64
/// stream of `seed`:
///
/// 1. a random permutation π of `0..n` (Fisher–Yates from the last place down, the place
///    swapped with `below(k + 1)`), and the ring `π_k → π_{k+1 mod n}`: every agent reaches
///    every other;
/// 2. `edges − n` further ordered pairs `(j, i)`, uniform among those not yet taken: when
///    they are at least a quarter of the pairs left, every free pair is listed (in order of
///    j, then i) and a partial Fisher–Yates takes the first `edges − n`; otherwise pairs are
///    drawn (`j = below(n)`, `i = below(n − 1)`, skipping j) and repeats rejected.
///
/// The pairs are returned in the order drawn (the ring first).
///
/// # Panics
/// When `edges` is outside `n ..= n (n − 1)` or n < 2 (the caller checks the document).
pub fn random_strongly_connected(n: usize, edges: usize, seed: u64) -> Vec<(usize, usize)> {
    assert!(
        n >= 2 && edges >= n && edges <= n * (n - 1),
        "checked by validation"
    );
    let mut rng = SplitMix64::new(seed);
    let mut perm: Vec<usize> = (0..n).collect();
    for k in (1..n).rev() {
        let j = rng.below(k + 1);
        perm.swap(k, j);
    }
    let mut out: Vec<(usize, usize)> = (0..n).map(|k| (perm[k], perm[(k + 1) % n])).collect();
    let extra = edges - n;
    let free = n * (n - 1) - n;
    let key = |j: usize, i: usize| j * n + i;
    let mut taken: std::collections::HashSet<usize> = out.iter().map(|&(j, i)| key(j, i)).collect();
    if extra == 0 {
        return out;
    }
    if free <= 4 * extra {
        let mut pool: Vec<(usize, usize)> = (0..n)
            .flat_map(|j| (0..n).map(move |i| (j, i)))
            .filter(|&(j, i)| j != i && !taken.contains(&key(j, i)))
            .collect();
        for k in 0..extra {
            let pick = k + rng.below(pool.len() - k);
            pool.swap(k, pick);
        }
        out.extend_from_slice(&pool[..extra]);
    } else {
        while out.len() < edges {
            let j = rng.below(n);
            let mut i = rng.below(n - 1);
            if i >= j {
                i += 1;
            }
            if taken.insert(key(j, i)) {
                out.push((j, i));
            }
        }
    }
    out
}

/// Every check of the table's own fields (not of the template robot or edge), each naming
/// `network.<field>`; returns the number of edges.
pub fn check(spec: &NetworkSpec) -> Result<usize, SimError> {
    let n = spec.n;
    if n < 2 {
        return Err(SimError::invalid(
            "network.n",
            n,
            "a generated network needs at least 2 robots",
        ));
    }
    if n > MAX_ROBOTS {
        return Err(SimError::invalid(
            "network.n",
            n,
            format!("at most {MAX_ROBOTS} robots"),
        ));
    }
    if !spec.q0_spread.is_finite() || spec.q0_spread < 0.0 {
        return Err(SimError::invalid(
            "network.q0_spread",
            spec.q0_spread,
            "must be finite and non-negative (rad)",
        ));
    }
    match (spec.topology, spec.degree) {
        (Topology::Ring, None) => Ok(n),
        (Topology::Ring, Some(k)) => Err(SimError::invalid(
            "network.degree",
            k,
            "a ring has in-degree 1: degree is for topology = \"random\"",
        )),
        (Topology::Random, None) => Err(SimError::invalid(
            "network.degree",
            "(missing)",
            "topology = \"random\" needs the mean in-degree, e.g. degree = 4",
        )),
        (Topology::Random, Some(k)) => {
            let most = (n - 1) as f64;
            if !k.is_finite() || k < 1.0 || k > most {
                return Err(SimError::invalid(
                    "network.degree",
                    k,
                    format!(
                        "the mean in-degree is between 1 (the ring that makes the graph strongly \
                         connected) and n − 1 = {most} (every other robot)"
                    ),
                ));
            }
            let edges = (k * n as f64).round() as usize;
            if edges > MAX_EDGES {
                return Err(SimError::invalid(
                    "network.degree",
                    k,
                    format!("round(degree · n) = {edges} edges: at most {MAX_EDGES}"),
                ));
            }
            Ok(edges)
        }
    }
}

/// The generated edges as `(from, to)` pairs, 0-based (checked by [`check`] first).
pub fn edges(spec: &NetworkSpec, count: usize) -> Vec<(usize, usize)> {
    match spec.topology {
        Topology::Ring => ring(spec.n),
        Topology::Random => random_strongly_connected(spec.n, count, spec.seed),
    }
}

/// The initial joint angles of every robot: `center + q0_spread · u`, `u` from
/// [`initial_stream`], robot after robot, joint after joint (row-major, `n · center.len()`).
/// Refuses a spread that overflows, naming `network.q0_spread`.
pub fn initial_angles(spec: &NetworkSpec, center: &[f64]) -> Result<Vec<Vec<f64>>, SimError> {
    let mut rng = initial_stream(spec.seed);
    let mut out = Vec::with_capacity(spec.n);
    for _ in 0..spec.n {
        let q0: Vec<f64> = center
            .iter()
            .map(|c| c + spec.q0_spread * rng.symmetric())
            .collect();
        if q0.iter().any(|x| !x.is_finite()) {
            return Err(SimError::invalid(
                "network.q0_spread",
                spec.q0_spread,
                "robot.q0 ± q0_spread overflows",
            ));
        }
        out.push(q0);
    }
    Ok(out)
}

/// The edge key of the format for a 0-based pair: `"j->i"` with agents numbered from 1.
pub fn edge_key(from: usize, to: usize) -> String {
    format!("{}->{}", from + 1, to + 1)
}
