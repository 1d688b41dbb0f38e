"""The A* heuristic: minimax ("pass height") lower bounds on a coarse grid.

Any path's cost (summed rises of eq 6) is at least the highest energy it climbs to minus its start
energy. So h(node) = max(0, B(node) - E(node)), with B a lower bound of the highest energy on every
path from the node to the target, is admissible; it is also consistent whenever
B(u) <= max(E(u), B(v)) along each edge u -> v (then h(u) <= max(0, B(v) - E(u)) <= c(u, v) + h(v)).

B here is a minimax level over blocks of 2 x 2 x 2 grid cells (block value = the lowest energy of
its cells, so the coarse level never exceeds the fine one), computed exactly with a minimum
spanning tree and a pointer-doubling sweep to a super node that stands for "done".

The block energies relax the engagement flags: each cell takes the cheapest engagement feasible
there (a beam must be engaged where it would cut the body, may be either where merely in reach,
is upright out of reach). (A bound layered by engagement, keeping an engaged beam pressed until it
leaves reach, was tried: computed from below it settles on a cycle between layers and gains
nothing, and an exact directed minimax costs more than the search it would save.)

Roll-mode searches also need the path to reach |alpha| >= threshold first: for nodes without that
flag, B additionally includes the minimax level to the roll region and the lowest bound from it.
Each ingredient satisfies B(u) <= max(E(u), B(v)), hence so does their maximum.
"""

from __future__ import annotations

import functools

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order, minimum_spanning_tree

from planner.geometry import GeometryGrid
from planner.landscape import N_FLAGS, Landscape


def coarse_shape(shape: tuple[int, int, int]) -> tuple[int, int, int]:
    return (-(-shape[0] // 2), -(-shape[1] // 2), -(-shape[2] // 2))


def coarse_index(shape: tuple[int, int, int]) -> np.ndarray:
    """(n_cells,) the 2 x 2 x 2 block of each grid cell, C order."""
    cs = coarse_shape(shape)
    cx, ca, cb = np.meshgrid(*(np.arange(s) // 2 for s in shape), indexing="ij")
    return ((cx * cs[1] + ca) * cs[2] + cb).ravel()


def block_min(values: np.ndarray) -> np.ndarray:
    """(nX, nA, nB) -> (n_blocks,) minimum over each 2 x 2 x 2 block (a last, odd cell alone).

    Pairwise minima along one axis at a time: the same values as one reduction over the blocks,
    without a padded copy and a strided reduce."""
    out = values
    for axis in range(3):
        n = out.shape[axis]
        even = np.take(out, np.arange(0, n, 2), axis=axis)
        odd = np.take(out, np.arange(1, n, 2), axis=axis)
        pairs = [slice(None)] * 3
        pairs[axis] = slice(0, n // 2)
        np.minimum(even[tuple(pairs)], odd, out=even[tuple(pairs)])
        out = even
    return out.ravel()


@functools.lru_cache(maxsize=8)
def _block_edges(cs: tuple[int, int, int]) -> tuple[np.ndarray, np.ndarray]:
    """The coarse grid's undirected edges (rows, cols), one per neighbouring pair; k-independent."""
    idx = np.arange(cs[0] * cs[1] * cs[2]).reshape(cs)
    rows, cols = [], []
    for axis in range(3):
        rows.append(np.take(idx, np.arange(cs[axis] - 1), axis=axis).ravel())
        cols.append(np.take(idx, np.arange(1, cs[axis]), axis=axis).ravel())
    out = np.concatenate(rows), np.concatenate(cols)
    for a in out:
        a.flags.writeable = False  # shared between calls
    return out


@functools.lru_cache(maxsize=8)
def _sink_graph(cs: tuple[int, int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every edge :func:`minimax_to_sinks` may use on a coarse grid of shape ``cs``, as (rows,
    cols, CSR order): the grid's edges, then one from each block to the "done" node n; the
    order sorts them by row, then column, so a call picks its edges and has a CSR matrix
    without sorting. k-independent."""
    r, c = _block_edges(cs)
    n = cs[0] * cs[1] * cs[2]
    rows = np.concatenate([r, np.arange(n)])
    cols = np.concatenate([c, np.full(n, n)])
    out = rows, cols, np.lexsort((cols, rows))
    for a in out:
        a.flags.writeable = False  # shared between calls
    return out


def minimax_to_sinks(
    values: np.ndarray, cs: tuple[int, int, int], *, sinks: np.ndarray, weights: np.ndarray
) -> np.ndarray:
    """Minimax level from every block to "done" (n_blocks,), +inf where unreachable.

    values: (n_blocks,) block energies (+inf = removed). A path ends through a sink block s with
    terminal level weights[s] (several entries per block allowed: the lowest counts). The level of
    a path is the max of its block values and its terminal weight.
    """
    n = values.size
    term = np.full(n, np.inf)
    np.minimum.at(term, sinks, weights)
    term = np.maximum(term, values)
    r, c = _block_edges(cs)
    bound = np.full(n, np.inf)
    sink = np.isfinite(term)
    if not sink.any():
        return bound
    # the edges between remaining blocks and from each sink block to "done", in CSR order
    rows, cols, order = _sink_graph(cs)
    used = np.concatenate([np.isfinite(values[r]) & np.isfinite(values[c]), sink])
    pick = order[used[order]]
    w = np.concatenate([np.maximum(values[r], values[c]), term])[pick]
    indptr = np.zeros(n + 2, np.int64)
    np.cumsum(np.bincount(rows[pick], minlength=n + 1), out=indptr[1:])
    # all weights are energies > 0 J, so none is dropped as an explicit zero by the MST; the
    # minimax levels do not depend on which spanning tree it picks among equal weights
    graph = sp.csr_matrix((w, cols[pick], indptr), shape=(n + 1, n + 1))
    tree = minimum_spanning_tree(graph).tocsr()
    order, pred = breadth_first_order(tree, n, directed=False, return_predecessors=True)
    # level of the edge to the parent: vertex values, and the terminal weight on edges to "done"
    level = np.full(n + 1, np.inf)
    level[order] = np.append(values, -np.inf)[order]
    to_done = pred[:n] == n
    level[:n][to_done] = term[to_done]
    anc = np.where(pred >= 0, pred, n)
    anc[n] = n
    level[n] = -np.inf
    while True:  # max along the tree path to "done", by pointer doubling
        np.maximum(level, level[anc], out=level)
        nxt = anc[anc]
        if np.array_equal(nxt, anc):
            break
        anc = nxt
    bound[:] = level[:n]
    return bound


def feasible_engagements(geometry_grid: GeometryGrid, *, allowed: np.ndarray) -> np.ndarray:
    """(N_FLAGS, nX, nA, nB) bool: where each engagement is feasible and the state allowed (a
    beam engaged only in reach, never disengaged where it cuts the body). k-independent."""
    geo = geometry_grid
    out = np.empty((N_FLAGS, *geo.grid.shape), bool)
    for f in range(N_FLAGS):
        ok = allowed.copy()
        for i in range(2):
            ok &= geo.in_reach[i] if (f >> i) & 1 else ~geo.cut[i]
        out[f] = ok
    return out


def relaxed_energy(
    landscape: Landscape, *, allowed: np.ndarray, feasible: np.ndarray | None = None
) -> np.ndarray:
    """(nX, nA, nB) J: the lowest E over the engagements feasible in each cell, +inf where not
    allowed. ``feasible``: :func:`feasible_engagements` of the same ``allowed``, if at hand."""
    if feasible is None:
        feasible = feasible_engagements(landscape.geometry_grid, allowed=allowed)
    best = np.full(landscape.grid.shape, np.inf)
    for f in range(N_FLAGS):
        np.minimum(best, np.where(feasible[f], landscape.energy[f], np.inf), out=best)
    return best


def relaxed_bounds(
    landscape: Landscape,
    *,
    allowed: np.ndarray,
    target_cell: int,
    layer: np.ndarray | None = None,
    coarse: np.ndarray | None = None,
    values: np.ndarray | None = None,
) -> np.ndarray:
    """(n_blocks,) J: the minimax level to the target over the relaxed block energies.

    allowed: (nX, nA, nB) bool states the search may visit; target_cell: flat index. ``layer``
    (:func:`relaxed_energy`), ``coarse`` (:func:`coarse_index`) and ``values`` (the layer's
    :func:`block_min`), if already computed.
    """
    shape = landscape.grid.shape
    if layer is None:
        layer = relaxed_energy(landscape, allowed=allowed)
    if coarse is None:
        coarse = coarse_index(shape)
    t_e = layer.ravel()[target_cell]
    if not np.isfinite(t_e):
        raise ValueError(f"the target cell {target_cell} is not an allowed state")
    return minimax_to_sinks(
        block_min(layer) if values is None else values,
        coarse_shape(shape),
        sinks=np.array([coarse[target_cell]]),
        weights=np.array([t_e]),
    )


def roll_entry_bounds(
    landscape: Landscape,
    *,
    allowed: np.ndarray,
    region: np.ndarray,
    bounds: np.ndarray,
    layer: np.ndarray | None = None,
    values: np.ndarray | None = None,
    coarse: np.ndarray | None = None,
) -> np.ndarray:
    """(n_blocks,) J: for nodes that have yet to reach the roll region, the max of the minimax
    level to the region (layer-0 energies) and the lowest layer-0 bound inside it.

    region: (nX, nA, nB) bool, the states with |alpha| >= threshold; bounds: relaxed_bounds();
    ``layer``: :func:`relaxed_energy`, ``values``: its :func:`block_min` and ``coarse``:
    :func:`coarse_index`, if already computed.
    """
    shape = landscape.grid.shape
    cs = coarse_shape(shape)
    if coarse is None:
        coarse = coarse_index(shape)
    if layer is None:
        layer = relaxed_energy(landscape, allowed=allowed)
    if values is None:
        values = block_min(layer)
    cells = np.flatnonzero(region.ravel() & np.isfinite(layer.ravel()))
    if cells.size == 0:
        return np.full(values.size, np.inf)
    to_region = minimax_to_sinks(values, cs, sinks=coarse[cells], weights=layer.ravel()[cells])
    from_region = float(np.min(bounds[coarse[cells]]))
    return np.maximum(to_region, from_region)
