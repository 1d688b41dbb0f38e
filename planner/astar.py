"""A* on the search graph (paper section 2.6; docs/landscape.md), exact with the admissible
heuristic of ``planner.graph``.

The search (:func:`search`) is A* organised as a bucketed, vectorised label-correcting search: the
open set is kept in buckets of width ``delta`` in f = g + h, and the lowest buckets are expanded
together with numpy, a fixed-size batch at a time (:func:`_search`; a node improved again is
re-expanded, so order inside a bucket does not matter). It stops once the best target cost found
is <= the lowest f still open, which with an admissible h makes the result exactly optimal: A*'s
cost equals Dijkstra's on the same graph (``planner.dijkstra``), the test suite checks it.

Where f is flat, as over the final descent (no fall costs anything), the batches would cross it one
grid step each; a plateau dive (:func:`_dive`) follows it node by node instead, and a target it
reaches at the lowest open f settles that kind of target (and so ends a search for one kind).
"""

from __future__ import annotations

import heapq
import itertools
import math
import time

import numpy as np

from planner.graph import (
    _SLACK,
    ROLL_MODE_THRESHOLD,
    TARGET_X,
    Mode,
    SearchProblem,
    build_problem,
    start_node,
)
from planner.landscape import Landscape, flag_bits
from planner.plan import Plan, path_mode

DEFAULT_DELTA = 2e-5  # J, A* bucket width in f
DEFAULT_MIN_BATCH = 256  # nodes expanded together at least (when the open set has them)
DEFAULT_TOLERANCE = 1e-10  # J, A* stops when no open f is below best - tolerance
_G_LEVELS = 1 << 29  # g buckets in the tie-break (deeper first)
_STEP_SPAN = 1 << 10  # grid-step part of the tie-break
_SPAN = 32  # buckets per span of the open set's entries not yet in buckets


class _OpenSet:
    """A* open set: buckets of width ``delta`` in f (a heap of bucket numbers), and inside the
    lowest bucket the entries with the smallest tie-break key go first.

    The tie-break orders nodes of (almost) equal f: larger g first, then fewer grid steps to the
    target, so a plateau of equal f is crossed towards the target instead of being flooded.
    Each bucket holds its entries as parts, (4, m) float64 arrays of rows node, g, f, tie (node
    and tie are integers below 2^53, exact in float64: one array per part keeps the bookkeeping
    to one slice and one concatenation), in push order; each bucket keeps its least f.

    Most entries pushed lie far above the lowest f and many are never popped, so buckets are
    only made when needed: entries beyond the spans of ``span`` buckets reached so far wait in
    their span (a second heap), in push order, and a span is split into its buckets when the
    buckets below it are used up. A bucket's entries, and so what is popped, are the same as if
    every entry had gone to its bucket at once.
    """

    def __init__(self, delta: float, *, span: int = _SPAN) -> None:
        self.delta = delta
        self.span = span
        self.parts: dict[int, list[np.ndarray]] = {}
        self.min_f: dict[int, float] = {}
        self.heap: list[int] = []
        self.far: dict[int, list[np.ndarray]] = {}  # span -> its entries' parts, not yet split
        self.far_heap: list[int] = []
        self.reached = -(1 << 62)  # spans up to this one are split into buckets

    def __bool__(self) -> bool:
        return bool(self.heap or self.far_heap)

    def push(self, nodes: np.ndarray, g: np.ndarray, f: np.ndarray, tie: np.ndarray) -> None:
        b = np.floor(f / self.delta).astype(np.int64)
        order = np.argsort(b, kind="stable")
        b = b[order]
        entries = np.empty((4, len(b)))
        entries[0] = nodes[order]  # nodes and ties are exact in float64
        entries[1] = g[order]
        entries[2] = f[order]
        entries[3] = tie[order]
        near = int(np.searchsorted(b, (self.reached + 1) * self.span))  # b is sorted
        if near:
            self._bucket(entries[:, :near], b[:near])
        if near == len(b):
            return
        spans = b[near:] // self.span
        starts = [0, *(np.flatnonzero(np.diff(spans)) + 1).tolist(), len(spans)]
        for i, j in itertools.pairwise(starts):
            span, part = int(spans[i]), entries[:, near + i : near + j]
            held = self.far.get(span)
            if held is None:
                self.far[span] = [part]
                heapq.heappush(self.far_heap, span)
            else:
                held.append(part)

    def _bucket(self, entries: np.ndarray, b: np.ndarray) -> None:
        """Append ``entries`` (4, m), sorted by their buckets ``b`` (m,), to those buckets."""
        if b[0] == b[-1]:
            buckets, fmins, bounds = [int(b[0])], [float(entries[2].min())], [0, len(b)]
        else:
            starts = np.concatenate([[0], np.flatnonzero(np.diff(b)) + 1])
            fmins = np.minimum.reduceat(entries[2], starts).tolist()  # each bucket's least f
            bounds = [*starts.tolist(), len(b)]
            buckets = b[starts].tolist()
        parts, min_f = self.parts, self.min_f
        for k, (i, j) in enumerate(itertools.pairwise(bounds)):
            bucket, part = buckets[k], entries[:, i:j]
            held = parts.get(bucket)
            if held is None:
                parts[bucket] = [part]
                min_f[bucket] = fmins[k]
                heapq.heappush(self.heap, bucket)
            else:
                held.append(part)
                if fmins[k] < min_f[bucket]:
                    min_f[bucket] = fmins[k]

    def _ready(self) -> bool:
        """Whether a bucket is open, splitting the next span into its buckets if none is."""
        if not self.heap and self.far_heap:
            span = heapq.heappop(self.far_heap)
            held = self.far.pop(span)
            entries = held[0] if len(held) == 1 else np.concatenate(held, axis=1)
            b = np.floor(entries[2] / self.delta).astype(np.int64)
            order = np.argsort(b, kind="stable")
            self.reached = span
            self._bucket(entries[:, order], b[order])
        return bool(self.heap)

    def lowest_f(self) -> float:
        """A lower bound of every open f (exact up to stale entries, which only raise it)."""
        self._ready()
        return self.min_f[self.heap[0]]

    def pop(self, min_batch: int, g_now: np.ndarray) -> np.ndarray:
        """The nodes of up to ``min_batch`` live entries of the lowest bucket, smallest
        tie-break first (the whole bucket, and the next ones, while it holds fewer).

        The lowest buckets are taken from the heap together, as many as hold ``min_batch``
        entries, stale ones included, and their entries checked at once; those the batch does
        not need go back unchanged."""
        heap, parts, min_f = self.heap, self.parts, self.min_f
        out: list[np.ndarray] = []
        size = 0
        while size < min_batch and self._ready():
            buckets: list[int] = []
            held: list[np.ndarray] = []
            counts: list[int] = []
            n_held = 0
            while n_held < min_batch - size and self._ready():
                b = heapq.heappop(heap)
                buckets.append(b)
                held.extend(parts[b])
                counts.append(sum(p.shape[1] for p in parts[b]))
                n_held += counts[-1]
            cat = held[0] if len(held) == 1 else np.concatenate(held, axis=1)
            nodes = cat[0].astype(np.int64)
            live = g_now[nodes] == cat[1]  # drop entries superseded by a better g
            bounds = [0, *itertools.accumulate(counts)]
            n_live = np.add.reduceat(live, bounds[:-1], dtype=np.int64).tolist()
            whole = len(buckets)  # buckets taken whole, then at most one in part
            for k, b in enumerate(buckets):
                want = min_batch - size
                if n_live[k] > want:
                    i, j = bounds[k], bounds[k + 1]
                    mine = live[i:j]
                    bucket_nodes, bucket = nodes[i:j][mine], cat[:, i:j][:, mine]
                    sel = np.argpartition(bucket[3], want - 1)[:want]
                    rest = np.ones(len(bucket_nodes), bool)
                    rest[sel] = False
                    kept = bucket[:, rest]
                    parts[b] = [kept]
                    min_f[b] = float(kept[2].min())
                    out.append(bucket_nodes[sel])
                    size += want
                    whole = k
                    break
                del parts[b], min_f[b]
                size += n_live[k]
                if size >= min_batch:
                    whole = k + 1
                    break
            out.append(nodes[: bounds[whole]][live[: bounds[whole]]])
            for b in buckets[whole:]:  # the part-taken one and those not needed
                heapq.heappush(heap, b)
        return np.concatenate(out)


def _tie(problem: SearchProblem, nodes: np.ndarray, g: np.ndarray, delta: float) -> np.ndarray:
    """Tie-break key among equal f: larger g first, then fewer grid steps to the target."""
    return _tie_key(problem.target_steps(nodes), g, delta)


def _tie_key(steps: np.ndarray, g: np.ndarray, delta: float) -> np.ndarray:
    """:func:`_tie` from the nodes' grid steps to the target."""
    gb = np.clip(np.floor(g / delta), 0, _G_LEVELS - 1).astype(np.int64)
    return (_G_LEVELS - 1 - gb) * _STEP_SPAN + np.minimum(steps, _STEP_SPAN - 1)


def _dive(
    problem: SearchProblem,
    node: int,
    g_node: float,
    f_node: float,
    g: np.ndarray,
    *,
    levels: np.ndarray,
    tolerance: float,
    limit: int,
    behind: set[int],
    split_flag: int,
    best: list[float],
) -> tuple[tuple[float, list[int], int] | None, int]:
    """A plateau dive: from ``node`` (cost ``g_node``, f = ``f_node``, within ``tolerance`` of
    the lowest open f), step by step along an edge that keeps f within ``tolerance`` of
    ``f_node``, to the head with the larger g, then the fewer grid steps to the target, skipping
    heads already reached more cheaply (in ``g``), on the dive, or ``behind`` it (the path that
    led to ``node``: a free edge back must not make a loop). Returns ((cost J, the nodes after
    ``node``, the target's kind), nodes expanded) if within ``limit`` steps it reaches a target
    whose kind (its ``split_flag`` bit, 0 for one kind of target) it beats the ``best`` cost of;
    else (None, nodes expanded): where no edge keeps f, or at a target of a kind settled.

    A path found so costs f at its target (h is 0 there), at most the lowest open f plus twice
    ``tolerance``: within A*'s own tolerance of optimal for its kind, so the search stops once
    that cost is its best (the dearer kind's best, in a split search). This is how the final
    descent is crossed, where every step is free (eq 6 charges no fall) and f is flat: the
    batched search would advance one grid step per batch over it, at the cost of a whole batch
    each. Comparisons are written so that a NaN cost never passes."""
    n_cells, energy, coarse, steps = problem.n_cells, problem.energy, problem.coarse, problem.steps
    n_blocks, target_cell, target_flags = (
        problem.bounds.shape[1],
        problem.target_cell,
        problem.target_flags,
    )
    ceiling = f_node + tolerance
    chain: list[int] = []
    seen = behind | {node}
    cur, g_cur = node, g_node
    for _ in range(limit):
        flags, cell = divmod(cur, n_cells)
        if cell == target_cell and flags & target_flags == target_flags:
            kind = int(flags & split_flag != 0)
            return ((g_cur, chain, kind) if g_cur < best[kind] else None), len(chain)
        pick: tuple[float, int, int] | None = None  # (-g, steps, head) of the best head so far
        for hd, c in problem.expand_one(cur):
            ng = g_cur + c
            if hd in seen or not ng <= g.item(hd):
                continue
            head_flags, head_cell = divmod(hd, n_cells)
            block = head_flags * n_blocks + coarse.item(head_cell)
            h = levels.item(block) - energy.item(hd) - _SLACK
            if not ng + (h if h > 0.0 else 0.0) <= ceiling:
                continue
            key = (-ng, steps.item(head_cell), hd)
            if pick is None or key < pick:
                pick = key
        if pick is None:
            return None, len(chain) + 1
        g_cur, cur = -pick[0], pick[2]
        seen.add(cur)
        chain.append(cur)
    return None, len(chain)


def _chain(parent: np.ndarray, node: int) -> list[int]:
    """The nodes from the start to ``node`` along ``parent`` (the start's is -1)."""
    path = [node]
    while parent[path[-1]] >= 0:
        path.append(int(parent[path[-1]]))
    return path[::-1]


def _dive_from(
    problem: SearchProblem,
    nodes: np.ndarray,
    g: np.ndarray,
    parent: np.ndarray,
    lowest: float,
    levels: np.ndarray,
    tolerance: float,
    split_flag: int,
    best: list[float],
) -> tuple[tuple[float, np.ndarray, int] | None, int]:
    """:func:`_dive` from the batch's best node at the ``lowest`` open f (larger g, then fewer
    steps to the target), and if it reaches a target of a kind (``split_flag``'s, as in
    :func:`_search`) it beats the best of (``best``, per kind): its cost, the whole path (the
    node's parent chain, then the dive's steps) and the kind; and the nodes the dive expanded."""
    g_nodes = g[nodes]
    f = g_nodes + problem.heuristic(nodes)
    level = np.flatnonzero(f <= lowest + tolerance)
    if level.size == 0:
        return None, 0
    steps = problem.target_steps(nodes[level])
    i = int(level[np.lexsort((steps, -g_nodes[level]))[0]])
    root = int(nodes[i])
    path = _chain(parent, root)
    found, expanded = _dive(
        problem,
        root,
        float(g_nodes[i]),
        float(f[i]),
        g,
        levels=levels,
        tolerance=tolerance,
        limit=4 * int(steps.max()) + 16,
        behind=set(path),
        split_flag=split_flag,
        best=best,
    )
    if found is None:
        return None, expanded
    return (found[0], np.array(path + found[1], np.int64), found[2]), expanded


def search(
    problem: SearchProblem,
    *,
    start: int,
    delta: float = DEFAULT_DELTA,
    min_batch: int = DEFAULT_MIN_BATCH,
    tolerance: float = DEFAULT_TOLERANCE,
    upper_bound: float = math.inf,
) -> tuple[float, np.ndarray, int]:
    """A* from node ``start`` to the nearest target node (module docstring).

    Returns (cost J, path nodes (n,) from start to target, node expansions). The open set is kept
    in buckets of width ``delta`` J in f = g + h, ties broken towards the target; each step expands
    the lowest buckets together until they hold ``min_batch`` entries. The search stops when every
    open f is >= best - ``tolerance``, so the cost is optimal to within ``tolerance`` J (1e-10 J by
    default, far below float noise in the landscape). ``upper_bound`` J: a cost some path is
    known to stay below (a caller that has one, e.g. a known path's cost plus a margin), so
    nothing with f above it is ever queued; the result is the same. Raises if no target is
    reachable below it.
    """
    found, expanded = _search(
        problem,
        start=start,
        split_flag=0,
        delta=delta,
        min_batch=min_batch,
        tolerance=tolerance,
        upper_bounds=(upper_bound,),
    )
    return found[0][0], found[0][1], expanded


def search_split(
    problem: SearchProblem,
    *,
    start: int,
    split_flag: int,
    delta: float = DEFAULT_DELTA,
    min_batch: int = DEFAULT_MIN_BATCH,
    tolerance: float = DEFAULT_TOLERANCE,
    upper_bounds: tuple[float, float] = (math.inf, math.inf),
) -> tuple[tuple[float, np.ndarray], tuple[float, np.ndarray], int]:
    """One A* for the nearest target node of each of two kinds: without and with the flag bit
    ``split_flag`` (e.g. :func:`planner.graph.build_mode_pair_problem`'s pitch and roll modes).

    The same search as :func:`search` with the problem's heuristic, which must be admissible and
    consistent for both kinds; it runs until every open f is >= the dearer kind's best, so both
    costs are optimal (to ``tolerance``). Returns ((cost J, path) without the flag, (cost J,
    path) with it, node expansions); ``upper_bounds`` per kind as :func:`search`'s.
    """
    if split_flag <= 0:
        raise ValueError(f"split_flag must be a flag bit > 0, got {split_flag!r}")
    found, expanded = _search(
        problem,
        start=start,
        split_flag=split_flag,
        delta=delta,
        min_batch=min_batch,
        tolerance=tolerance,
        upper_bounds=upper_bounds,
    )
    return found[0], found[1], expanded


def _search(
    problem: SearchProblem,
    *,
    start: int,
    split_flag: int,
    delta: float,
    min_batch: int,
    tolerance: float,
    upper_bounds: tuple[float, ...],
) -> tuple[list[tuple[float, np.ndarray]], int]:
    """The A* loop of :func:`search` (``split_flag`` 0: one kind of target) and
    :func:`search_split` (two kinds, told apart by that flag bit)."""
    if not (math.isfinite(delta) and delta > 0):
        raise ValueError(f"delta must be a positive bucket width in J, got {delta!r}")
    if min_batch < 1:
        raise ValueError(f"min_batch must be >= 1, got {min_batch!r}")
    if not (math.isfinite(tolerance) and tolerance >= 0):
        raise ValueError(f"tolerance must be >= 0 J, got {tolerance!r}")
    n = problem.n_nodes
    g = np.full(n, np.inf)
    # parent is read only along parent chains, each of whose nodes but the start had its parent
    # written with its g: left unfilled, only the pages written are ever touched
    parent = np.empty(n, np.int32 if n < 2**31 else np.int64)
    parent[start] = -1
    g[start] = 0.0
    first = np.array([start])
    h0 = problem.heuristic(first)
    if not np.isfinite(h0[0]):
        raise ValueError(f"no path from node {start} to the target: it lies outside its component")
    best = [float(b) for b in upper_bounds]
    best_node = [-1] * len(best)
    if problem.is_target(first)[0]:
        kind = int(((start // problem.n_cells) & split_flag) != 0)
        best[kind], best_node[kind] = 0.0, start
    open_set = _OpenSet(delta)
    open_set.push(first, np.zeros(1), h0, _tie(problem, first, np.zeros(1), delta))
    n_cells, energy, coarse, steps = problem.n_cells, problem.energy, problem.coarse, problem.steps
    levels, n_blocks = problem.heuristic_levels(), problem.bounds.shape[1]
    is_target = np.zeros(n, bool)
    is_target[problem.target_nodes()] = True
    expanded = 0
    # Plateau dives, tried while the lowest open f stands still from one batch to the next.
    # After each failed dive the next waits 1, 2, 4, ... more such batches, and a rise of f sets
    # that doubling back to 1, so where f rises along every path (the beams' damping) or a
    # plateau leads nowhere, few dives fail.
    dived: list[np.ndarray | None] = [None] * len(best)  # per kind, the path a dive found
    dive_in, dive_wait = 0, 1  # batches until the next dive; the wait after the next failure
    last = float(h0[0])  # the lowest f of the last batch (the start's, before the first)
    while open_set:
        top = max(best)  # the dearest kind's best: every kind is settled below it
        lowest = open_set.lowest_f()
        if lowest >= top - tolerance:  # nothing open can beat ``best``
            break
        nodes = np.sort(open_set.pop(min_batch, g))
        if nodes.size == 0:
            continue
        nodes = nodes[np.concatenate(([True], nodes[1:] != nodes[:-1]))]  # as np.unique
        still, last = lowest <= last + tolerance, lowest
        if not still:
            dive_wait = 1
        else:
            dive_in -= 1
            if dive_in <= 0:
                found, dive_expanded = _dive_from(
                    problem, nodes, g, parent, lowest, levels, tolerance, split_flag, best
                )
                expanded += dive_expanded
                if found is None:
                    dive_in, dive_wait = dive_wait, 2 * dive_wait
                else:
                    dive_cost, dive_path, kind = found
                    best[kind], dived[kind], best_node[kind] = dive_cost, dive_path, -1
                    top = max(best)
                    if lowest >= top - tolerance:  # ``lowest`` bounds this batch too
                        break
        expanded += nodes.size
        flags, cells = np.divmod(nodes, n_cells)
        head, cost = problem.expand(nodes, flags, cells)  # (6, n), direction-major
        ng = g[nodes] + cost
        better = ng < g[head]  # never a missing edge's loop back to the tail
        heads, ng = head[better], ng[better]
        if heads.size == 0:
            continue
        tails = nodes[np.nonzero(better)[1]]
        np.minimum.at(g, heads, ng)
        win = ng == g[heads]
        heads, ng, tails = heads[win], ng[win], tails[win]
        order = np.argsort(heads, kind="stable")  # as np.unique, with each first occurrence
        heads = heads[order]
        lead = np.concatenate(([True], heads[1:] != heads[:-1]))
        heads, ng, tails = heads[lead], ng[order[lead]], tails[order[lead]]
        parent[heads] = tails
        is_t = is_target[heads]
        if is_t.any():
            if split_flag:
                flagged = ((heads // n_cells) & split_flag) != 0
                kinds = [is_t & ~flagged, is_t & flagged]
            else:
                kinds = [is_t]
            for kind, mask in enumerate(kinds):
                i = int(np.argmin(np.where(mask, ng, np.inf)))
                if mask[i] and ng[i] < best[kind]:
                    best[kind], best_node[kind] = float(ng[i]), int(heads[i])
            top = max(best)
        head_flags, head_cells = np.divmod(heads, n_cells)
        h = levels[head_flags * n_blocks + coarse[head_cells]] - energy[heads] - _SLACK
        f = ng + np.maximum(h, 0.0)
        keep = f < top - tolerance  # f bounds any path through the node from below
        if keep.any():
            heads, ng = heads[keep], ng[keep]
            tie = _tie_key(steps[head_cells[keep]], ng, delta)
            open_set.push(heads, ng, f[keep], tie)
    paths = []
    for node, path_dived in zip(best_node, dived, strict=True):
        if node < 0 and path_dived is not None:
            paths.append(path_dived)
            continue
        if node < 0:
            raise ValueError(f"no path from node {start} to the target")
        paths.append(np.array(_chain(parent, node), np.int64))
    return list(zip(best, paths, strict=True)), expanded


def _make_plan(
    problem: SearchProblem, *, cost: float, path: np.ndarray, expanded: int, solve_s: float
) -> Plan:
    grid = problem.landscape.grid
    idx, flags = problem.unravel(path)
    states = np.stack([grid.x[idx[:, 0]], grid.alpha[idx[:, 1]], grid.beta[idx[:, 2]]], axis=-1)
    engaged = flag_bits(flags)
    peak = float(np.max(np.abs(states[:, 1])))
    edge, damping = problem.edge_cost(path[:-1], path[1:])
    return Plan(
        states=states,
        engaged=engaged,
        energy=problem.energy[path],
        cost=cost,
        mode=path_mode(states[:, 1], roll_threshold=problem.roll_threshold),
        peak_roll=peak,
        roll_threshold=problem.roll_threshold,
        constraint=problem.mode,
        k1=problem.landscape.k1,
        k2=problem.landscape.k2,
        expanded=expanded,
        solve_s=solve_s,
        heuristic_s=problem.heuristic_s,
        edge_cost=edge,
        dissipation=float(damping.sum()),
    )


def astar(
    problem: SearchProblem,
    *,
    x: float,
    alpha: float,
    beta: float,
    engaged: tuple[bool, bool] | None = None,
    delta: float = DEFAULT_DELTA,
    min_batch: int = DEFAULT_MIN_BATCH,
    tolerance: float = DEFAULT_TOLERANCE,
) -> Plan:
    """The least-cost :class:`Plan` from the start state (see :func:`start_node`) to the target."""
    t0 = time.perf_counter()
    start = start_node(problem, x=x, alpha=alpha, beta=beta, engaged=engaged)
    cost, path, expanded = search(
        problem, start=start, delta=delta, min_batch=min_batch, tolerance=tolerance
    )
    return _make_plan(
        problem, cost=cost, path=path, expanded=expanded, solve_s=time.perf_counter() - t0
    )


def plan_path(
    landscape: Landscape,
    *,
    x: float,
    alpha: float,
    beta: float,
    engaged: tuple[bool, bool] | None = None,
    mode: Mode | None = None,
    roll_threshold: float = ROLL_MODE_THRESHOLD,
    target_x: float = TARGET_X,
    pace: tuple[float, float] | None = None,
) -> Plan:
    """:func:`build_problem` then :func:`astar`: plan on a landscape from one start state."""
    problem = build_problem(
        landscape, mode=mode, roll_threshold=roll_threshold, target_x=target_x, pace=pace
    )
    return astar(problem, x=x, alpha=alpha, beta=beta, engaged=engaged)
