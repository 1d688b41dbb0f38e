"""The A* heuristic: minimax ("pass height") lower bounds on a coarse grid.

Any path's cost (summed rises of eq 6) is at least the highest energy it climbs to minus its start
energy. So h(node) = max(0, B(node) - E(node)), with B a lower bound of the highest energy on every
path from the node to the target, is admissible; it is also consistent whenever
B(u) <= max(E(u), B(v)) along each edge u -> v (then h(u) <= max(0, B(v) - E(u)) <= c(u, v) + h(v)).

B here is a minimax level over blocks of grid cells (:func:`block_cells` a side; block value =
the lowest energy of its cells, so the coarse level never exceeds the fine one), computed exactly
with a minimum spanning tree and a pointer-doubling sweep to a super node that stands for
"done".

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
import math

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order, minimum_spanning_tree

from planner.geometry import GeometryGrid, GridSpec
from planner.landscape import N_FLAGS, Landscape

# The extent a block should span at most: along X (m), and in alpha and beta (rad). Coarser
# blocks make the bound cheaper to compute and looser, so A* expands more; see
# docs/landscape.md#the-heuristic for how this was chosen.
BLOCK_SPAN_X = 0.008
BLOCK_SPAN_ANGLE = math.radians(8.0)


def block_cells(grid: GridSpec) -> int:
    """Cells per block side: the largest power of two whose block spans at most BLOCK_SPAN_X
    along X and BLOCK_SPAN_ANGLE in alpha and beta (1 on a grid already that coarse)."""
    fits = min(
        BLOCK_SPAN_X / grid.x_step,
        BLOCK_SPAN_ANGLE / grid.alpha_step,
        BLOCK_SPAN_ANGLE / grid.beta_step,
    )
    block = 1
    while 2 * block <= fits + 1e-9:
        block *= 2
    return block


def coarse_shape(shape: tuple[int, int, int], block: int) -> tuple[int, int, int]:
    """The shape of the grid of blocks of ``block`` cells a side over a grid of ``shape``."""
    return (-(-shape[0] // block), -(-shape[1] // block), -(-shape[2] // block))


def coarse_index(shape: tuple[int, int, int], block: int) -> np.ndarray:
    """(n_cells,) the block (``block`` cells a side) of each grid cell, C order."""
    cs = coarse_shape(shape, block)
    cx, ca, cb = np.meshgrid(*(np.arange(s) // block for s in shape), indexing="ij")
    return ((cx * cs[1] + ca) * cs[2] + cb).ravel()


def block_min(values: np.ndarray, block: int) -> np.ndarray:
    """(nX, nA, nB) -> (n_blocks,) minimum over each block of ``block`` cells a side (a power of
    two; blocks at the far edges hold what cells are left).

    Pairwise minima along one axis at a time, halving each axis until the blocks are reached:
    the same values as one reduction over the blocks, without a padded copy and a strided
    reduce."""
    if block < 1 or block & (block - 1):
        raise ValueError(f"block must be a power of two, got {block!r}")
    out = values
    for _ in range(block.bit_length() - 1):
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
def _block_neighbours(cs: tuple[int, int, int]) -> np.ndarray:
    """(n_blocks + 1, 6) int32: each block's neighbours on the coarse grid of shape ``cs`` (one
    step along each axis, either way), n_blocks where there is none; the last row, all
    n_blocks, stands for that missing neighbour. k-independent."""
    n = cs[0] * cs[1] * cs[2]
    idx = np.arange(n, dtype=np.int32).reshape(cs)
    out = np.full((6, *cs), n, np.int32)
    for axis in range(3):
        lo, hi = [slice(None)] * 3, [slice(None)] * 3
        lo[axis], hi[axis] = slice(None, -1), slice(1, None)
        out[2 * axis][tuple(lo)] = idx[tuple(hi)]
        out[2 * axis + 1][tuple(hi)] = idx[tuple(lo)]
    table = np.concatenate([out.reshape(6, n).T, np.full((1, 6), n, np.int32)])
    table.flags.writeable = False  # shared between calls
    return table


def minimax_to_sinks(
    values: np.ndarray, cs: tuple[int, int, int], *, sinks: np.ndarray, weights: np.ndarray
) -> np.ndarray:
    """Minimax level from every block to "done" (n_blocks,), +inf where unreachable.

    values: (n_blocks,) block energies (+inf = removed). A path ends through a sink block s with
    terminal level weights[s] (several entries per block allowed: the lowest counts). The level of
    a path is the max of its block values and its terminal weight.

    An edge between neighbouring blocks weighs the higher of their values, so with the blocks
    numbered by rank of value each edge weighs its higher-ranked end's value: stored in that
    end's row, the matrix's weights come out in increasing order (but for the terminal edges,
    in the last row) and the spanning tree's sort of them is cheap.
    """
    n = values.size
    term = np.full(n, np.inf)
    np.minimum.at(term, sinks, weights)
    term = np.maximum(term, values)
    bound = np.full(n, np.inf)
    sink = np.isfinite(term)
    if not sink.any():
        return bound
    order = np.argsort(values)  # removed blocks (+inf) last
    m = int(np.count_nonzero(np.isfinite(values)))  # ranks of the remaining blocks: 0 .. m-1
    rank = np.empty(n + 1, np.int32)
    rank[order] = np.arange(n, dtype=np.int32)
    rank[n] = n  # a missing neighbour ranks above every row
    kept = order[:m]
    sorted_values = values[kept]
    # row j < m (the block ranked j): its edges to lower-ranked neighbours, weighing its value;
    # row m ("done"): an edge to each sink, weighing its terminal weight
    cols = np.empty((m, 6), np.int32)
    np.take(rank, np.take(_block_neighbours(cs), kept, axis=0), out=cols)
    lower = cols < np.arange(m, dtype=np.int32)[:, None]
    edge = np.flatnonzero(lower)
    sinks_kept = np.flatnonzero(sink[kept])
    indptr = np.empty(m + 2, np.int64)
    indptr[0] = 0
    np.cumsum(lower.view(np.uint8) @ np.ones(6, np.uint8), dtype=np.int64, out=indptr[1 : m + 1])
    indptr[m + 1] = indptr[m] + sinks_kept.size
    # all weights are energies > 0 J, so none is dropped as an explicit zero by the MST; the
    # minimax levels do not depend on which spanning tree it picks among equal weights
    graph = sp.csr_matrix(
        (
            np.concatenate([sorted_values[edge // 6], term[kept[sinks_kept]]]),
            np.concatenate([cols.ravel()[edge], sinks_kept.astype(np.int32)]),
            indptr,
        ),
        shape=(m + 1, m + 1),
    )
    tree = minimum_spanning_tree(graph, overwrite=True).tocsr()
    reached, pred = breadth_first_order(tree, m, directed=False, return_predecessors=True)
    # a block's level is its value, a sink's joined to "done" its terminal weight; the path's
    # level is the max of the levels along the tree path to "done"
    level = np.full(m + 1, np.inf)
    level[reached] = np.append(sorted_values, -np.inf)[reached]
    to_done = pred[:m] == m
    level[:m][to_done] = term[kept][to_done]
    anc = np.where(pred >= 0, pred, m).astype(np.int32)
    anc[m] = m
    while True:  # max along the tree path to "done", by pointer doubling
        np.maximum(level, level[anc], out=level)
        nxt = anc[anc]
        if np.array_equal(nxt, anc):
            break
        anc = nxt
    bound[kept] = level[:m]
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
        np.minimum(best, landscape.energy[f], out=best, where=feasible[f])
    return best


def relaxed_bounds(
    landscape: Landscape,
    *,
    allowed: np.ndarray,
    target_cell: int,
    layer: np.ndarray | None = None,
    coarse: np.ndarray | None = None,
    values: np.ndarray | None = None,
    block: int | None = None,
) -> np.ndarray:
    """(n_blocks,) J: the minimax level to the target over the relaxed block energies.

    allowed: (nX, nA, nB) bool states the search may visit; target_cell: flat index. ``layer``
    (:func:`relaxed_energy`), ``coarse`` (:func:`coarse_index`) and ``values`` (the layer's
    :func:`block_min`), if already computed, all with blocks of ``block`` cells a side (default
    :func:`block_cells` of the grid).
    """
    shape = landscape.grid.shape
    block = block_cells(landscape.grid) if block is None else block
    if layer is None:
        layer = relaxed_energy(landscape, allowed=allowed)
    if coarse is None:
        coarse = coarse_index(shape, block)
    t_e = layer.ravel()[target_cell]
    if not np.isfinite(t_e):
        raise ValueError(f"the target cell {target_cell} is not an allowed state")
    return minimax_to_sinks(
        block_min(layer, block) if values is None else values,
        coarse_shape(shape, block),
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
    block: int | None = None,
) -> np.ndarray:
    """(n_blocks,) J: for nodes that have yet to reach the roll region, the max of the minimax
    level to the region (layer-0 energies) and the lowest layer-0 bound inside it.

    region: (nX, nA, nB) bool, the states with |alpha| >= threshold; bounds: relaxed_bounds();
    ``layer``: :func:`relaxed_energy`, ``values``: its :func:`block_min` and ``coarse``:
    :func:`coarse_index`, if already computed, with blocks of ``block`` cells a side (default
    :func:`block_cells` of the grid).
    """
    shape = landscape.grid.shape
    block = block_cells(landscape.grid) if block is None else block
    cs = coarse_shape(shape, block)
    if coarse is None:
        coarse = coarse_index(shape, block)
    if layer is None:
        layer = relaxed_energy(landscape, allowed=allowed)
    if values is None:
        values = block_min(layer, block)
    cells = np.flatnonzero(region.ravel() & np.isfinite(layer.ravel()))
    if cells.size == 0:
        return np.full(values.size, np.inf)
    to_region = minimax_to_sinks(values, cs, sinks=coarse[cells], weights=layer.ravel()[cells])
    from_region = float(np.min(bounds[coarse[cells]]))
    return np.maximum(to_region, from_region)
