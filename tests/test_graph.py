"""netrobots.Graph: the graphs of Appendix A from edges, adjacency or a Laplacian, and the checks
the theorems need, against hand-derived truth (Lemma A.1's γ for Section 2.5's L_w is exact)."""

from __future__ import annotations

import numpy as np
import pytest

import netrobots
from netrobots import Graph, InvalidInput

# Section 2.5 (SCENARIOS.md): row i lists the weights agent i gives its in-neighbours.
LW = np.array(
    [
        [60, 0, -25, -20, -15],
        [-45, 45, 0, 0, 0],
        [0, -55, 55, 0, 0],
        [0, 0, -50, 50, 0],
        [0, 0, 0, -40, 40],
    ],
    dtype=float,
)


def test_gamma_of_section_2_5() -> None:
    g = Graph.from_laplacian(LW)
    assert g.is_strongly_connected() and not g.is_balanced()
    gamma = g.left_null_vector()
    # ERRATA 5: the exact vector (the print rounds 12/11 to 1.090).
    np.testing.assert_allclose(gamma, [1, 4 / 3, 12 / 11, 0.7, 0.375], rtol=1e-13)
    np.testing.assert_allclose(gamma @ LW, 0, atol=1e-11)


def test_three_constructors_agree() -> None:
    adjacency = np.where(np.eye(5) > 0, 0.0, -LW)
    edges = [(j + 1, i + 1, adjacency[i, j]) for i in range(5) for j in range(5) if adjacency[i, j]]
    for g in (Graph.from_laplacian(LW), Graph.from_adjacency(adjacency), Graph(5, edges)):
        np.testing.assert_array_equal(g.laplacian(), LW)
    table = Graph(5, edges).edges_table()
    assert table["3->1"] == {"weight": 25.0} and len(table) == 7


def test_ring_is_balanced_chain_is_not_connected() -> None:
    ring = Graph(3, [(1, 2, 1.0), (2, 3, 1.0), (3, 1, 1.0)])
    assert ring.is_balanced() and ring.is_strongly_connected()
    np.testing.assert_allclose(ring.left_null_vector(), [1, 1, 1])
    chain = Graph(3, [(1, 2, 1.0), (2, 3, 1.0)])
    assert not chain.is_strongly_connected()
    with pytest.raises(InvalidInput, match="not strongly connected"):
        chain.left_null_vector()


@pytest.mark.parametrize(
    ("build", "match"),
    [
        (lambda: Graph(3, [(0, 1, 1.0)]), "numbered from 1"),
        (lambda: Graph(2, [(1, 3, 1.0)]), "edges.1->3"),
        (lambda: Graph(2, [(1, 2, -1.0)]), "edges.1->2"),
        (lambda: Graph.from_laplacian([[1.0, -1.0], [0.0, 1.0]]), r"laplacian\[1\]\[1\]"),
        (lambda: Graph.from_adjacency([[1.0, 0.0], [0.0, 0.0]]), r"adjacency\[0\]\[0\]"),
        (lambda: Graph.from_adjacency([[0.0, 1.0]]), "square"),
    ],
)
def test_bad_graphs_name_the_field(build, match: str) -> None:
    with pytest.raises(InvalidInput, match=match):
        build()


def test_preset_graph_is_the_printed_laplacian() -> None:
    sc = netrobots.preset("ch2.planar5_sync")
    edges = [(int(k.split("->")[0]), int(k.split("->")[1]), v.get("weight", 1.0)) for k, v in sc.get("edges").items()]
    np.testing.assert_array_equal(Graph(5, edges).laplacian(), LW)
