"""The check on A*: the same graph as a scipy sparse matrix and scipy's Dijkstra on it."""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from planner.graph import SearchProblem


def build_csgraph(problem: SearchProblem, *, chunk: int = 1 << 20) -> sp.csr_matrix:
    """The same directed graph as a scipy sparse matrix (n_nodes, n_nodes) of edge costs.

    Zero-cost edges are stored explicitly (scipy.sparse.csgraph treats stored zeros as edges).
    """
    n = problem.n_nodes
    counts = np.zeros(n, np.int64)
    heads_all, costs_all = [], []
    for lo in range(0, n, chunk):
        nodes = np.arange(lo, min(lo + chunk, n), dtype=np.int64)
        pos, heads, costs = problem.successors(nodes)
        order = np.argsort(pos, kind="stable")
        counts[lo : lo + len(nodes)] = np.bincount(pos, minlength=len(nodes))
        heads_all.append(heads[order].astype(np.int32))
        costs_all.append(costs[order])
    indptr = np.concatenate([[0], np.cumsum(counts)])
    return sp.csr_matrix(
        (np.concatenate(costs_all), np.concatenate(heads_all), indptr), shape=(n, n)
    )


def dijkstra_cost(
    problem: SearchProblem, graph: sp.csr_matrix, *, start: int
) -> tuple[float, int, float]:
    """scipy's Dijkstra on :func:`build_csgraph`'s graph: (cost J to the nearest target node,
    nodes settled (every node it reached), seconds)."""
    t0 = time.perf_counter()
    dist = dijkstra(graph, directed=True, indices=start)
    seconds = time.perf_counter() - t0
    return float(dist[problem.target_nodes()].min()), int(np.isfinite(dist).sum()), seconds
