//! `netrobots.Graph`: the communication graphs of `netrobots_network::graph` (Appendix A) — built
//! from edges, an adjacency matrix or a Laplacian, with the checks the theorems need.

use nalgebra::DMatrix;
use netrobots_network::{Graph as CoreGraph, GraphError, graph::Edge};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{matrix_out, vector_out};
use crate::errors::invalid_input;

fn graph_error(py: Python<'_>, e: GraphError) -> PyErr {
    invalid_input(py, e.to_string())
}

fn square(py: Python<'_>, rows: Vec<Vec<f64>>, name: &str) -> PyResult<DMatrix<f64>> {
    let n = rows.len();
    if n == 0 || rows.iter().any(|r| r.len() != n) {
        return Err(invalid_input(
            py,
            format!("{name}: must be a non-empty square matrix"),
        ));
    }
    Ok(DMatrix::from_fn(n, n, |i, j| rows[i][j]))
}

/// A directed weighted communication graph on agents 1..n (Appendix A).
///
/// An edge `j -> i` with weight `w_ji` means agent i receives agent j's output. Row i of the
/// Laplacian lists the weights agent i gives its in-neighbours, as SCENARIOS.md prints L_w.
#[pyclass(frozen, module = "netrobots._native")]
pub struct Graph {
    inner: CoreGraph,
}

#[pymethods]
impl Graph {
    /// From `n` agents and edges `(from, to, weight)`, agents numbered from 1.
    #[new]
    fn new(py: Python<'_>, n: usize, edges: Vec<(usize, usize, f64)>) -> PyResult<Self> {
        let mut es = Vec::with_capacity(edges.len());
        for (k, &(from, to, weight)) in edges.iter().enumerate() {
            if from == 0 || to == 0 {
                return Err(invalid_input(
                    py,
                    format!("edges[{k}] = ({from}, {to}, {weight}): agents are numbered from 1"),
                ));
            }
            es.push(Edge {
                from: from - 1,
                to: to - 1,
                weight,
            });
        }
        CoreGraph::from_edges(n, es)
            .map(|inner| Self { inner })
            .map_err(|e| graph_error(py, e))
    }

    /// From a weighted Laplacian L_w (list of rows or a 2-D array).
    #[staticmethod]
    fn from_laplacian(py: Python<'_>, laplacian: Vec<Vec<f64>>) -> PyResult<Self> {
        let l = square(py, laplacian, "laplacian")?;
        CoreGraph::from_laplacian(&l)
            .map(|inner| Self { inner })
            .map_err(|e| graph_error(py, e))
    }

    /// From a weighted adjacency matrix, `a[i][j] = w_ji` (agent i's weight for in-neighbour j).
    #[staticmethod]
    fn from_adjacency(py: Python<'_>, adjacency: Vec<Vec<f64>>) -> PyResult<Self> {
        let a = square(py, adjacency, "adjacency")?;
        CoreGraph::from_adjacency(&a)
            .map(|inner| Self { inner })
            .map_err(|e| graph_error(py, e))
    }

    /// Number of agents.
    #[getter]
    fn n(&self) -> usize {
        self.inner.n()
    }

    /// The edges `(from, to, weight)`, agents numbered from 1.
    fn edges(&self) -> Vec<(usize, usize, f64)> {
        self.inner
            .edges()
            .iter()
            .map(|e| (e.from + 1, e.to + 1, e.weight))
            .collect()
    }

    /// The weighted Laplacian L_w, shape (n, n).
    fn laplacian<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix_out(py, &self.inner.laplacian())
    }

    /// Every agent's in-weight equals its out-weight.
    fn is_balanced(&self) -> bool {
        self.inner.is_balanced()
    }

    /// Every agent reaches every other.
    fn is_strongly_connected(&self) -> bool {
        self.inner.is_strongly_connected()
    }

    /// The positive γ with γᵀ L_w = 0 and γ_1 = 1 (Lemma A.1); InvalidInput when the graph is
    /// not strongly connected.
    fn left_null_vector<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let g = self
            .inner
            .left_null_vector()
            .map_err(|e| graph_error(py, e))?;
        Ok(vector_out(py, g.as_slice().to_vec()))
    }

    /// The scenario's `edges` table: `{"j->i": {"weight": w_ji}}`, ready for `Scenario.set("edges", …)`.
    fn edges_table<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let table = PyDict::new(py);
        for e in self.inner.edges() {
            let entry = PyDict::new(py);
            entry.set_item("weight", e.weight)?;
            table.set_item(format!("{}->{}", e.from + 1, e.to + 1), entry)?;
        }
        Ok(table)
    }

    fn __repr__(&self) -> String {
        format!(
            "<netrobots.Graph n={} edges={}>",
            self.inner.n(),
            self.inner.edges().len()
        )
    }
}
