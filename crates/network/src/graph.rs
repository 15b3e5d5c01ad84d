//! Directed weighted communication graphs (Appendix A of the dissertation).
//!
//! An edge `j → i` with weight `w_ji > 0` means agent i receives agent j's signal (j is an
//! in-neighbour of i, `j ∈ N_i`). The weighted Laplacian (Appendix A) is
//!
//! ```text
//! L_ii = Σ_{j ∈ N_i} w_ji,   L_ij = −w_ji for j ∈ N_i,   0 otherwise,
//! ```
//!
//! so row i lists the weights agent i gives its in-neighbours, as SCENARIOS.md prints L_w.
//! A graph is *balanced* when every node's in-weight equals its out-weight, and *strongly
//! connected* when every node reaches every other along the edges. For a strongly connected
//! graph Lemma A.1 gives a left null vector `γ > 0` with `γᵀ L_w = 0`; [`Graph::left_null_vector`]
//! computes it.
//!
//! Cost: building a graph, [`Graph::is_balanced`] and the connectivity check are O(n + edges)
//! (networks of 10⁵ agents are checked in milliseconds); [`Graph::laplacian`] and
//! [`Graph::left_null_vector`] are dense (O(n²) memory, O(n³) time), for the small graphs of
//! the weighted laws.

use nalgebra::{DMatrix, DVector};

/// A graph could not be built or lacks a property a theorem needs.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GraphError {
    /// A field has an impossible value.
    #[error("{field} = {value}: {reason}")]
    Invalid {
        field: String,
        value: String,
        reason: String,
    },
    /// The graph is not strongly connected (Lemma A.1 and every synchronization theorem need it).
    #[error("the graph is not strongly connected: agent {from} cannot reach agent {to}")]
    NotStronglyConnected { from: usize, to: usize },
}

/// One directed edge `from → to`: agent `to` receives agent `from`'s signal, weighted `weight`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Edge {
    pub from: usize,
    pub to: usize,
    pub weight: f64,
}

/// A directed weighted graph on agents `0..n`.
#[derive(Debug, Clone, PartialEq)]
pub struct Graph {
    n: usize,
    edges: Vec<Edge>,
}

impl Graph {
    /// Builds a graph from its edges, refusing out-of-range agents, self-loops, duplicate edges
    /// and weights that are not finite and positive.
    pub fn from_edges(n: usize, edges: impl IntoIterator<Item = Edge>) -> Result<Self, GraphError> {
        if n == 0 {
            return Err(GraphError::Invalid {
                field: "n".into(),
                value: "0".into(),
                reason: "a network needs at least one agent".into(),
            });
        }
        let edges: Vec<Edge> = edges.into_iter().collect();
        let mut seen = std::collections::HashSet::with_capacity(edges.len());
        for (k, e) in edges.iter().enumerate() {
            let field = format!("edges.{}->{}", e.from + 1, e.to + 1);
            let bad = |value: String, reason: &str| GraphError::Invalid {
                field: field.clone(),
                value,
                reason: reason.into(),
            };
            if e.from >= n || e.to >= n {
                return Err(bad(
                    format!("edge {k}"),
                    "names an agent that does not exist",
                ));
            }
            if e.from == e.to {
                return Err(bad(
                    format!("edge {k}"),
                    "a self-loop carries no information",
                ));
            }
            if !e.weight.is_finite() || e.weight <= 0.0 {
                return Err(bad(
                    e.weight.to_string(),
                    "a weight must be finite and positive",
                ));
            }
            if !seen.insert((e.from, e.to)) {
                return Err(bad(format!("edge {k}"), "the edge is given twice"));
            }
        }
        Ok(Self { n, edges })
    }

    /// Builds a graph from a weighted adjacency matrix: `a[i][j] = w_ji`, the weight agent i gives
    /// its in-neighbour j (zero: no edge), i.e. the negated off-diagonal of `L_w`. The diagonal
    /// must be zero.
    pub fn from_adjacency(a: &DMatrix<f64>) -> Result<Self, GraphError> {
        let n = a.nrows();
        if a.ncols() != n {
            return Err(GraphError::Invalid {
                field: "adjacency".into(),
                value: format!("{}x{}", a.nrows(), a.ncols()),
                reason: "must be square".into(),
            });
        }
        let mut edges = Vec::new();
        for i in 0..n {
            for j in 0..n {
                let w = a[(i, j)];
                if i == j {
                    if w != 0.0 {
                        return Err(GraphError::Invalid {
                            field: format!("adjacency[{i}][{i}]"),
                            value: w.to_string(),
                            reason: "the diagonal must be zero (no self-loops)".into(),
                        });
                    }
                } else if w != 0.0 {
                    if !w.is_finite() || w < 0.0 {
                        return Err(GraphError::Invalid {
                            field: format!("adjacency[{i}][{j}]"),
                            value: w.to_string(),
                            reason: "weights must be finite and non-negative".into(),
                        });
                    }
                    edges.push(Edge {
                        from: j,
                        to: i,
                        weight: w,
                    });
                }
            }
        }
        Self::from_edges(n, edges)
    }

    /// Builds a graph from a weighted Laplacian (row i: the weights agent i gives its
    /// in-neighbours, negated off the diagonal). The diagonal must equal the row's weight sum.
    pub fn from_laplacian(l: &DMatrix<f64>) -> Result<Self, GraphError> {
        let n = l.nrows();
        if l.ncols() != n {
            return Err(GraphError::Invalid {
                field: "laplacian".into(),
                value: format!("{}x{}", l.nrows(), l.ncols()),
                reason: "must be square".into(),
            });
        }
        let mut edges = Vec::new();
        for i in 0..n {
            let mut sum = 0.0;
            for j in 0..n {
                if i != j && l[(i, j)] != 0.0 {
                    let w = -l[(i, j)];
                    if !w.is_finite() || w <= 0.0 {
                        return Err(GraphError::Invalid {
                            field: format!("laplacian[{i}][{j}]"),
                            value: l[(i, j)].to_string(),
                            reason: "off-diagonal entries must be finite and non-positive".into(),
                        });
                    }
                    sum += w;
                    edges.push(Edge {
                        from: j,
                        to: i,
                        weight: w,
                    });
                }
            }
            if (l[(i, i)] - sum).abs() > 1e-12 * sum.max(1.0) {
                return Err(GraphError::Invalid {
                    field: format!("laplacian[{i}][{i}]"),
                    value: l[(i, i)].to_string(),
                    reason: format!("the diagonal must equal the row's weight sum {sum}"),
                });
            }
        }
        Self::from_edges(n, edges)
    }

    /// Number of agents.
    pub fn n(&self) -> usize {
        self.n
    }

    /// The edges, in the order given.
    pub fn edges(&self) -> &[Edge] {
        &self.edges
    }

    /// In-neighbours of agent `i` with their weights (a scan of every edge: O(edges)).
    pub fn in_edges(&self, i: usize) -> impl Iterator<Item = &Edge> {
        self.edges.iter().filter(move |e| e.to == i)
    }

    /// The weighted Laplacian `L_w`.
    pub fn laplacian(&self) -> DMatrix<f64> {
        let mut l = DMatrix::zeros(self.n, self.n);
        for e in &self.edges {
            l[(e.to, e.to)] += e.weight;
            l[(e.to, e.from)] -= e.weight;
        }
        l
    }

    /// Every node's in-weight equals its out-weight (relative tolerance 1e-12).
    pub fn is_balanced(&self) -> bool {
        let mut net = vec![0.0; self.n];
        let mut scale = vec![0.0_f64; self.n];
        for e in &self.edges {
            net[e.to] += e.weight;
            net[e.from] -= e.weight;
            scale[e.to] += e.weight;
            scale[e.from] += e.weight;
        }
        net.iter()
            .zip(&scale)
            .all(|(d, s)| d.abs() <= 1e-12 * s.max(1.0))
    }

    /// `Ok` when every agent reaches every other; otherwise the first unreachable pair: agent 0
    /// reaches every agent along the edges and every agent reaches agent 0 (a depth-first
    /// search each way over adjacency lists, O(n + edges)); the pair names the lowest agent
    /// missed, from 0 forward, then to 0 backward.
    pub fn check_strongly_connected(&self) -> Result<(), GraphError> {
        for forward in [true, false] {
            let ends = |e: &Edge| {
                if forward {
                    (e.from, e.to)
                } else {
                    (e.to, e.from)
                }
            };
            // Adjacency lists in compressed rows: `next[start[a]..start[a + 1]]` follow a.
            let mut start = vec![0usize; self.n + 1];
            for e in &self.edges {
                start[ends(e).0 + 1] += 1;
            }
            for a in 0..self.n {
                start[a + 1] += start[a];
            }
            let mut fill = start.clone();
            let mut next = vec![0usize; self.edges.len()];
            for e in &self.edges {
                let (a, b) = ends(e);
                next[fill[a]] = b;
                fill[a] += 1;
            }
            let mut seen = vec![false; self.n];
            let mut stack = vec![0];
            seen[0] = true;
            while let Some(k) = stack.pop() {
                for &b in &next[start[k]..start[k + 1]] {
                    if !seen[b] {
                        seen[b] = true;
                        stack.push(b);
                    }
                }
            }
            if let Some(missing) = seen.iter().position(|s| !s) {
                let (from, to) = if forward { (0, missing) } else { (missing, 0) };
                return Err(GraphError::NotStronglyConnected { from, to });
            }
        }
        Ok(())
    }

    /// Whether the graph is strongly connected.
    pub fn is_strongly_connected(&self) -> bool {
        self.check_strongly_connected().is_ok()
    }

    /// The positive left null vector γ of `L_w` (Lemma A.1), scaled so that `γ_1 = 1`.
    ///
    /// The equations `(Lᵀ γ)_j = 0` sum to zero identically (rows of L sum to zero), so the last
    /// is replaced by `γ_1 = 1` and the system solved by LU.
    pub fn left_null_vector(&self) -> Result<DVector<f64>, GraphError> {
        self.check_strongly_connected()?;
        let n = self.n;
        let mut a = self.laplacian().transpose();
        let mut b = DVector::zeros(n);
        a.row_mut(n - 1).fill(0.0);
        a[(n - 1, 0)] = 1.0;
        b[n - 1] = 1.0;
        // A strongly connected Laplacian has rank n − 1; only non-finite weights can break it.
        let gamma = a
            .lu()
            .solve(&b)
            .filter(|g| g.iter().all(|x| x.is_finite() && *x > 0.0))
            .ok_or_else(|| GraphError::Invalid {
                field: "edges".into(),
                value: "weights".into(),
                reason:
                    "the weighted Laplacian has no positive left null vector (weights too large?)"
                        .into(),
            })?;
        Ok(gamma)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// L_w of Section 2.5 (SCENARIOS.md).
    fn lw() -> DMatrix<f64> {
        DMatrix::from_row_slice(
            5,
            5,
            &[
                60., 0., -25., -20., -15., //
                -45., 45., 0., 0., 0., //
                0., -55., 55., 0., 0., //
                0., 0., -50., 50., 0., //
                0., 0., 0., -40., 40.,
            ],
        )
    }

    #[test]
    fn gamma_of_section_2_5_is_exact() {
        let g = Graph::from_laplacian(&lw()).unwrap();
        assert!(g.is_strongly_connected());
        assert!(!g.is_balanced());
        let gamma = g.left_null_vector().unwrap();
        // ERRATA 5: the exact vector; the print's 1.090 is 12/11 rounded.
        let exact = [1.0, 4.0 / 3.0, 12.0 / 11.0, 0.7, 0.375];
        for (a, b) in gamma.iter().zip(exact) {
            assert!((a - b).abs() < 1e-13, "{a} vs {b}");
        }
        let residual = gamma.transpose() * lw();
        assert!(residual.norm() < 1e-12);
        assert_eq!(g.laplacian(), lw());
    }

    #[test]
    fn adjacency_is_the_negated_off_diagonal_of_the_laplacian() {
        let l = lw();
        let a = DMatrix::from_fn(5, 5, |i, j| if i == j { 0.0 } else { -l[(i, j)] });
        let g = Graph::from_adjacency(&a).unwrap();
        assert_eq!(g.laplacian(), l);
        assert!(
            Graph::from_adjacency(&DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 0.0])).is_err()
        );
        assert!(
            Graph::from_adjacency(&DMatrix::from_row_slice(2, 2, &[0.0, -1.0, 1.0, 0.0])).is_err()
        );
    }

    #[test]
    fn ring_is_balanced_and_gamma_is_ones() {
        let g = Graph::from_edges(
            3,
            (0..3).map(|i| Edge {
                from: i,
                to: (i + 1) % 3,
                weight: 2.0,
            }),
        )
        .unwrap();
        assert!(g.is_balanced() && g.is_strongly_connected());
        let gamma = g.left_null_vector().unwrap();
        assert!(gamma.iter().all(|x| (x - 1.0).abs() < 1e-14));
    }

    #[test]
    fn chain_is_not_strongly_connected() {
        let g = Graph::from_edges(
            3,
            [
                Edge {
                    from: 0,
                    to: 1,
                    weight: 1.0,
                },
                Edge {
                    from: 1,
                    to: 2,
                    weight: 1.0,
                },
            ],
        )
        .unwrap();
        assert_eq!(
            g.check_strongly_connected(),
            Err(GraphError::NotStronglyConnected { from: 1, to: 0 })
        );
        assert!(g.left_null_vector().is_err());
    }

    #[test]
    fn bad_edges_are_refused_with_their_field() {
        let e = |from, to, weight| Edge { from, to, weight };
        for (edges, field) in [
            (vec![e(0, 5, 1.0)], "edges.1->6"),
            (vec![e(1, 1, 1.0)], "edges.2->2"),
            (vec![e(0, 1, -1.0)], "edges.1->2"),
            (vec![e(0, 1, f64::NAN)], "edges.1->2"),
            (vec![e(0, 1, 1.0), e(0, 1, 2.0)], "edges.1->2"),
        ] {
            match Graph::from_edges(3, edges) {
                Err(GraphError::Invalid { field: f, .. }) => assert_eq!(f, field),
                other => panic!("{other:?}"),
            }
        }
    }
}
