"""Graph search on the PE landscape (paper section 2.6, DESIGN section 5).

The graph. A vertex is a grid state (X, alpha, beta) with the two beams' engagement flags (and, for
a roll-mode search, a third flag "has rolled past the threshold"). Each vertex has up to six
directed edges, to (X +- dX, alpha, beta), (X, alpha +- dalpha, beta), (X, alpha, beta +- dbeta);
the flags of the head follow from the tail's flags and the head state
(``engaged' = cut or (engaged and in_reach)``, ``planner.geometry``). An edge costs the rise in
eq 6, max(0, E(head) - E(tail)) (zero for a fall: no energy recovered). The target is X = 0.1 m,
alpha = beta = 0 with any flags. Beyond the paper, a search given the reference's ``pace`` also
charges the beams' damping while the body pushes them forward and the restarts a back-off needs
(:func:`build_problem`); the force-feedback strategy plans that way by default
(``control.plan_damping``).

Node numbering: ``node = flags * n_cells + cell`` with ``cell = (ix * nA + ia) * nB + ib``.

The heuristic (admissible and consistent, so A* is exact). Any path's cost is at least the highest
energy it must climb to, minus where it starts. Relax the flags per grid cell to the lowest energy
any feasible engagement allows (a beam must be engaged where it cuts the body and cannot be where it
is out of reach), take the block minimum over 2 x 2 x 2 cells, and compute on that coarse, undirected
grid the minimax level B (the lowest "pass" any path to the target must cross) through a minimum
spanning tree. Then h = max(0, B - E, E_target - E). Both terms are consistent, so is their max.

The search (:func:`astar`) is A* organised as a bucketed, vectorised label-correcting search: the
open set is kept in buckets of width ``delta`` in f = g + h, and the whole lowest bucket is
expanded at once with numpy (a node improved again is re-expanded, so order inside a bucket does not
matter). It stops once the best target cost found is <= the lowest f still open, which with an
admissible h makes the result exactly optimal: A*'s cost equals Dijkstra's on the same graph
(:func:`build_csgraph`), the test suite checks it.
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from planner.heuristic import coarse_index, relaxed_bounds, relaxed_energy, roll_entry_bounds
from planner.landscape import N_FLAGS, Landscape, flag_bits, flag_index

TARGET_X = 0.1  # m, paper section 2.6
ROLL_MODE_THRESHOLD = math.radians(30.0)  # a path is roll mode if its peak |alpha| reaches this
ROLL_FLAG = 4  # third flag bit of a roll-mode search: the path has reached the roll threshold
Mode = Literal["pitch", "roll"]
_SLACK = 1e-12  # J, keeps h below the true cost despite rounding
DEFAULT_DELTA = 2e-5  # J, A* bucket width in f
DEFAULT_MIN_BATCH = 256  # nodes expanded together at least (when the open set has them)
DEFAULT_TOLERANCE = 1e-10  # J, A* stops when no open f is below best - tolerance
_G_LEVELS = 1 << 29  # g buckets in the tie-break (deeper first)
_STEP_SPAN = 1 << 10  # grid-step part of the tie-break


@dataclass(frozen=True, eq=False)
class SearchProblem:
    """The directed graph of one landscape under an optional mode constraint.

    ``mode=None``: unconstrained. ``"pitch"``: states with |alpha| >= roll_threshold removed.
    ``"roll"``: a flag records whether |alpha| >= roll_threshold has been reached, and only target
    nodes carrying it count. Arrays: ``energy`` (n_flags * n_cells,) J per node; ``set_bits``,
    ``keep_bits`` (n_cells,) uint8 (head flags = set | (tail flags & keep)); ``allowed``
    (n_cells,) bool; ``bounds`` (n_flags, n_blocks) J the minimax level per flag set and coarse
    block (``planner.heuristic``), ``coarse`` (n_cells,) the block of each cell.
    """

    landscape: Landscape
    mode: Mode | None
    roll_threshold: float
    shape: tuple[int, int, int]
    n_flags: int
    energy: np.ndarray
    set_bits: np.ndarray
    keep_bits: np.ndarray
    allowed: np.ndarray
    target_cell: int
    target_flags: int  # bits a target node must carry
    target_energy: float  # lowest energy of any feasible target node, J
    coarse: np.ndarray
    bounds: np.ndarray
    heuristic_s: float
    # Beam damping at the reference's pace (None: the paper's cost, the rise in E alone):
    # theta (2, n_cells) rad of an engaged beam per cell; damping_weight (3,) J/rad^2 per grid
    # step along X, alpha, beta, c / (duration of one step).
    theta: np.ndarray | None = None
    damping_weight: np.ndarray | None = None
    backoff_cost: float = 0.0  # J per step back in X (with a pace: M v^2, two restarts)

    @property
    def n_cells(self) -> int:
        return self.shape[0] * self.shape[1] * self.shape[2]

    @property
    def n_nodes(self) -> int:
        return self.n_flags * self.n_cells

    def is_target(self, nodes: np.ndarray) -> np.ndarray:
        cells, flags = nodes % self.n_cells, nodes // self.n_cells
        return (cells == self.target_cell) & ((flags & self.target_flags) == self.target_flags)

    def target_nodes(self) -> np.ndarray:
        nodes = self.target_cell + self.n_cells * np.arange(self.n_flags)
        return nodes[self.is_target(nodes)]

    def heuristic(self, nodes: np.ndarray) -> np.ndarray:
        """h(node) <= cost-to-target, consistent (``planner.heuristic``). nodes: (n,) -> (n,) J."""
        e = self.energy[nodes]
        b = self.bounds[nodes // self.n_cells, self.coarse[nodes % self.n_cells]]
        return np.maximum(np.maximum(b - e - _SLACK, self.target_energy - e - _SLACK), 0.0)

    def target_steps(self, nodes: np.ndarray) -> np.ndarray:
        """(n,) grid steps (L1) from each node's state to the target state (a tie-breaker)."""
        _, na, nb = self.shape
        cells = nodes % self.n_cells
        ix, rem = np.divmod(cells, na * nb)
        ia, ib = np.divmod(rem, nb)
        tx, rem = divmod(self.target_cell, na * nb)
        ta, tb = divmod(rem, nb)
        return np.abs(ix - tx) + np.abs(ia - ta) + np.abs(ib - tb)

    def unravel(self, nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """nodes (n,) -> grid indices (n, 3) and flags (n,)."""
        cells, flags = nodes % self.n_cells, nodes // self.n_cells
        return np.stack(np.unravel_index(cells, self.shape), axis=-1), flags

    def successors(self, nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """All out-edges of ``nodes`` (n,): (tail position in ``nodes``, head node, cost J)."""
        nx, na, nb = self.shape
        cells, flags = nodes % self.n_cells, nodes // self.n_cells
        ix, rem = np.divmod(cells, na * nb)
        ia, ib = np.divmod(rem, nb)
        pos = np.arange(len(nodes))
        tails, heads, costs = [], [], []
        for axis, (stride, coord, size) in enumerate(
            ((na * nb, ix, nx), (nb, ia, na), (1, ib, nb))
        ):
            for step in (1, -1):
                ok = coord < size - 1 if step > 0 else coord > 0
                head_cell = cells[ok] + step * stride
                keep = self.allowed[head_cell]
                head_cell = head_cell[keep]
                src = pos[ok][keep]
                hf = self.set_bits[head_cell] | (flags[src] & self.keep_bits[head_cell])
                head = hf.astype(np.int64) * self.n_cells + head_cell
                tails.append(src)
                heads.append(head)
                costs.append(self._costs(nodes[src], head, axis, axis == 0 and step < 0)[0])
        return np.concatenate(tails), np.concatenate(heads), np.concatenate(costs)

    def _pushed_sq(self, tails: np.ndarray, heads: np.ndarray) -> np.ndarray:
        """sum over beams of max(0, theta(head) - theta(tail))^2: how far the body pushes the
        beams forward on each edge (a beam that is not engaged stands upright, theta = 0)."""
        assert self.theta is not None
        out = np.zeros(len(tails))
        for i in range(2):
            th = [
                np.where((n // self.n_cells) & (1 << i), self.theta[i, n % self.n_cells], 0.0)
                for n in (tails, heads)
            ]
            out += np.square(np.maximum(th[1] - th[0], 0.0))
        return out

    def edge_cost(self, tails: np.ndarray, heads: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(cost, damping part) J of the edges tails -> heads (neighbouring nodes)."""
        _, na, nb = self.shape
        step = heads % self.n_cells - tails % self.n_cells
        axis = np.where(np.abs(step) == na * nb, 0, np.where(np.abs(step) == nb, 1, 2))
        return self._costs(tails, heads, axis, step == -na * nb)

    def _costs(
        self, tails: np.ndarray, heads: np.ndarray, axis: Any, backward: Any
    ) -> tuple[np.ndarray, np.ndarray]:
        """(cost, damping part) J of edges along grid ``axis`` (0 X, 1 alpha, 2 beta; per edge
        or one for all), ``backward`` where the edge steps back in X."""
        rise = np.maximum(self.energy[heads] - self.energy[tails], 0.0)
        if self.damping_weight is None:
            return rise, np.zeros(len(tails))
        damping = self.damping_weight[axis] * self._pushed_sq(tails, heads)
        return rise + damping + np.where(backward, self.backoff_cost, 0.0), damping


def build_problem(
    landscape: Landscape,
    *,
    mode: Mode | None = None,
    roll_threshold: float = ROLL_MODE_THRESHOLD,
    target_x: float = TARGET_X,
    pace: tuple[float, float] | None = None,
) -> SearchProblem:
    """The search graph and heuristic for ``landscape`` (module docstring); target (target_x, 0, 0).

    ``pace`` = (speed m/s, turn rate rad/s) of the reference that will track the path: each edge
    then also costs the beams' damping the body works against while it pushes them forward,
    c (Delta theta)^2 / Delta t per beam with Delta t the step's duration at that pace (the
    damper's power c omega^2 over the step), and each step back in X costs M v^2. That is the
    price of the two restarts (back, then forward again) a back-off needs, charged per grid step
    because the graph has no velocity in its state: a one-step back-off pays what it costs, a
    longer one far more (75 mJ for 60 mm on the 2 mm grid), so back-offs are in effect ruled out.
    That is deliberate: on the quasi-static landscape a back-off is free, and A* took 60 mm
    detours that tied with rolling in place and cost ~10 mJ more when tracked. None: the paper's
    cost, the rise in E alone. The heuristic stays admissible (it bounds the rises; the rest
    only adds)."""
    if mode not in (None, "pitch", "roll"):
        raise ValueError(f"mode must be None, 'pitch' or 'roll', got {mode!r}")
    if not 0 < roll_threshold <= math.pi / 2:
        raise ValueError(f"roll_threshold must be in (0, pi/2] rad, got {roll_threshold!r}")
    grid, geo = landscape.grid, landscape.geometry_grid
    target = grid.index(x=target_x, alpha=0.0, beta=0.0)
    shape = grid.shape
    n_cells = shape[0] * shape[1] * shape[2]
    beyond = np.broadcast_to((np.abs(grid.alpha) >= roll_threshold - 1e-12)[None, :, None], shape)
    allowed = np.ones(shape, bool)
    if mode == "pitch":
        allowed = ~beyond
        if not allowed[target]:
            raise ValueError(
                f"the target is outside the pitch-mode states (|alpha| < {roll_threshold!r})"
            )
    cut_bits = (geo.cut[0].astype(np.uint8) | (geo.cut[1].astype(np.uint8) << 1)).ravel()
    keep_bits = (geo.in_reach[0].astype(np.uint8) | (geo.in_reach[1].astype(np.uint8) << 1)).ravel()
    n_flags, set_bits, keep = N_FLAGS, cut_bits, keep_bits
    energy = landscape.energy.reshape(N_FLAGS, n_cells)
    target_flags = 0
    if mode == "roll":
        n_flags = 2 * N_FLAGS
        set_bits = cut_bits | (beyond.ravel().astype(np.uint8) * ROLL_FLAG)
        keep = keep_bits | ROLL_FLAG
        energy = np.concatenate([energy, energy])
        target_flags = ROLL_FLAG

    t0 = time.perf_counter()
    target_cell = int(np.ravel_multi_index(target, shape))
    relaxed = relaxed_bounds(landscape, allowed=allowed, target_cell=target_cell)
    bounds = np.repeat(relaxed[None], N_FLAGS, axis=0)
    if mode == "roll":
        entry = roll_entry_bounds(landscape, allowed=allowed, region=beyond, bounds=relaxed)
        bounds = np.concatenate([np.repeat(np.maximum(relaxed, entry)[None], N_FLAGS, 0), bounds])
    heuristic_s = time.perf_counter() - t0
    theta = damping_weight = None
    if pace is not None:
        speed, turn_rate = (float(v) for v in pace)
        if not (math.isfinite(speed) and speed > 0 and math.isfinite(turn_rate) and turn_rate > 0):
            raise ValueError(f"pace must be (speed > 0, turn rate > 0), got {pace!r}")
        c = landscape.geometry.beams.damping
        durations = np.array(
            [grid.x_step / speed, grid.alpha_step / turn_rate, grid.beta_step / turn_rate]
        )
        damping_weight = c / durations
        theta = geo.theta_push.reshape(2, n_cells)
        backoff_cost = landscape.geometry.body.mass * speed**2
    else:
        backoff_cost = 0.0
    return SearchProblem(
        landscape=landscape,
        mode=mode,
        roll_threshold=float(roll_threshold),
        shape=shape,
        n_flags=n_flags,
        energy=energy.ravel(),
        set_bits=set_bits,
        keep_bits=keep,
        allowed=allowed.ravel(),
        target_cell=target_cell,
        target_flags=target_flags,
        target_energy=float(relaxed_energy(landscape, allowed=allowed).ravel()[target_cell]),
        coarse=coarse_index(shape),
        bounds=bounds,
        heuristic_s=heuristic_s,
        theta=theta,
        damping_weight=damping_weight,
        backoff_cost=backoff_cost,
    )


@dataclass(frozen=True, eq=False)
class Plan:
    """A planned path from a start state to the target (paper section 2.6).

    ``states`` (n, 3): X m, alpha rad, beta rad on the grid; ``engaged`` (n, 2) bool beam flags;
    ``energy`` (n,) J eq 6 along the path; ``cost`` J the summed rises (the predicted mechanical
    energy cost); ``mode`` ``"pitch"`` or ``"roll"`` by the path's peak |alpha| against
    ``roll_threshold``; ``constraint`` the mode the search was restricted to (None = free);
    ``expanded`` node expansions; ``solve_s`` wall time of the search, ``heuristic_s`` of its
    heuristic (not included in ``solve_s``).
    """

    states: np.ndarray
    engaged: np.ndarray
    energy: np.ndarray
    cost: float
    mode: Mode
    peak_roll: float
    roll_threshold: float
    constraint: Mode | None
    k1: float
    k2: float
    expanded: int
    solve_s: float
    heuristic_s: float
    edge_cost: np.ndarray | None = None  # (n - 1,) J; None: the rises of ``energy``
    dissipation: float = 0.0  # J of ``cost`` that is beam damping (a search with a pace)

    @property
    def cost_mj(self) -> float:
        return 1e3 * self.cost

    @property
    def edge_costs(self) -> np.ndarray:
        """(n - 1,) J along the path: max(0, E(next) - E(cur)), plus the beams' damping when
        the search had a pace; their sum is ``cost``."""
        if self.edge_cost is not None:
            return self.edge_cost
        return np.maximum(np.diff(self.energy), 0.0)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able: the result JSON's ``plan`` (DESIGN section 6), angles in degrees."""
        return {
            "predicted_cost_mj": self.cost_mj,
            "predicted_dissipation_mj": 1e3 * self.dissipation,
            "mode": self.mode,
            "constraint": self.constraint,
            "peak_roll_deg": math.degrees(self.peak_roll),
            "k1": self.k1,
            "k2": self.k2,
            "expanded": self.expanded,
            "solve_s": self.solve_s,
            "heuristic_s": self.heuristic_s,
            "path": {
                "x_m": self.states[:, 0].tolist(),
                "alpha_deg": np.degrees(self.states[:, 1]).tolist(),
                "beta_deg": np.degrees(self.states[:, 2]).tolist(),
                "engaged1": self.engaged[:, 0].tolist(),
                "engaged2": self.engaged[:, 1].tolist(),
                "energy_mj": (1e3 * self.energy).tolist(),
            },
        }


def path_mode(alpha: np.ndarray, *, roll_threshold: float = ROLL_MODE_THRESHOLD) -> Mode:
    """``"roll"`` if the peak |alpha| along the path reaches ``roll_threshold``, else ``"pitch"``."""
    peak = float(np.max(np.abs(alpha))) if len(alpha) else 0.0
    return "roll" if peak >= roll_threshold - 1e-12 else "pitch"


def start_node(
    problem: SearchProblem,
    *,
    x: float,
    alpha: float,
    beta: float,
    engaged: tuple[bool, bool] | None = None,
) -> int:
    """The node of a start state, snapped to the nearest grid state.

    ``engaged`` None means "engaged where the upright plate cuts the body". Whatever is passed,
    the flags are updated by the state itself as on arrival (a cutting beam is engaged, a beam out
    of reach is not), and a roll-mode search's roll flag is set if |alpha| already reaches it.
    """
    ix, ia, ib = problem.landscape.grid.index(x=x, alpha=alpha, beta=beta)
    cell = (ix * problem.shape[1] + ia) * problem.shape[2] + ib
    if not problem.allowed[cell]:
        raise ValueError(
            f"start (x={x!r}, alpha={alpha!r}, beta={beta!r}) is outside the {problem.mode} "
            f"states (|alpha| < {problem.roll_threshold!r})"
        )
    given = 0 if engaged is None else flag_index(engaged)
    flags = int(problem.set_bits[cell]) | (given & int(problem.keep_bits[cell]))
    return flags * problem.n_cells + cell


class _OpenSet:
    """A* open set: buckets of width ``delta`` in f (a heap of bucket numbers), and inside the
    lowest bucket the entries with the smallest tie-break key go first.

    The tie-break orders nodes of (almost) equal f: larger g first, then fewer grid steps to the
    target, so a plateau of equal f is crossed towards the target instead of being flooded.
    Entries are (node, g, f, tie) arrays; each bucket keeps its least f.
    """

    def __init__(self, delta: float) -> None:
        self.delta = delta
        self.parts: dict[int, list[tuple[np.ndarray, ...]]] = {}
        self.min_f: dict[int, float] = {}
        self.heap: list[int] = []

    def __bool__(self) -> bool:
        return bool(self.heap)

    def _add(self, b: int, part: tuple[np.ndarray, ...]) -> None:
        fmin = float(part[2].min())
        if b not in self.parts:
            self.parts[b] = []
            self.min_f[b] = fmin
            heapq.heappush(self.heap, b)
        else:
            self.min_f[b] = min(self.min_f[b], fmin)
        self.parts[b].append(part)

    def push(self, nodes: np.ndarray, g: np.ndarray, f: np.ndarray, tie: np.ndarray) -> None:
        b = np.floor(f / self.delta).astype(np.int64)
        lo, hi = int(b.min()), int(b.max())
        if lo == hi:
            self._add(lo, (nodes, g, f, tie))
            return
        order = np.argsort(b, kind="stable")
        b, nodes, g, f, tie = b[order], nodes[order], g[order], f[order], tie[order]
        cuts = np.flatnonzero(np.diff(b)) + 1
        for i, j in zip([0, *cuts.tolist()], [*cuts.tolist(), len(b)], strict=True):
            self._add(int(b[i]), (nodes[i:j], g[i:j], f[i:j], tie[i:j]))

    def lowest_f(self) -> float:
        """A lower bound of every open f (exact up to stale entries, which only raise it)."""
        return self.min_f[self.heap[0]]

    def pop(self, min_batch: int, g_now: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Up to ``min_batch`` live entries of the lowest bucket, smallest tie-break first (the
        whole bucket, and the next ones, while it holds fewer)."""
        out_n, out_g = [], []
        size = 0
        while self.heap and size < min_batch:
            b = self.heap[0]
            parts = self.parts[b]
            cat = [np.concatenate([p[i] for p in parts]) for i in range(4)]
            live = g_now[cat[0]] == cat[1]  # drop entries superseded by a better g
            nodes, g, f, tie = (a[live] for a in cat)
            want = min_batch - size
            if len(nodes) > want:
                sel = np.argpartition(tie, want - 1)[:want]
                rest = np.ones(len(nodes), bool)
                rest[sel] = False
                self.parts[b] = [(nodes[rest], g[rest], f[rest], tie[rest])]
                self.min_f[b] = float(f[rest].min())
                nodes, g = nodes[sel], g[sel]
            else:
                heapq.heappop(self.heap)
                del self.parts[b], self.min_f[b]
            out_n.append(nodes)
            out_g.append(g)
            size += len(nodes)
        return np.concatenate(out_n), np.concatenate(out_g)


def _tie(problem: SearchProblem, nodes: np.ndarray, g: np.ndarray, delta: float) -> np.ndarray:
    """Tie-break key among equal f: larger g first, then fewer grid steps to the target."""
    gb = np.clip(np.floor(g / delta), 0, _G_LEVELS - 1).astype(np.int64)
    steps = np.minimum(problem.target_steps(nodes), _STEP_SPAN - 1)
    return (_G_LEVELS - 1 - gb) * _STEP_SPAN + steps


def search(
    problem: SearchProblem,
    *,
    start: int,
    delta: float = DEFAULT_DELTA,
    min_batch: int = DEFAULT_MIN_BATCH,
    tolerance: float = DEFAULT_TOLERANCE,
) -> tuple[float, np.ndarray, int]:
    """A* from node ``start`` to the nearest target node (module docstring).

    Returns (cost J, path nodes (n,) from start to target, node expansions). The open set is kept
    in buckets of width ``delta`` J in f = g + h, ties broken towards the target; each step expands
    the lowest buckets together until they hold ``min_batch`` entries. The search stops when every
    open f is >= best - ``tolerance``, so the cost is optimal to within ``tolerance`` J (1e-10 J by
    default, far below float noise in the landscape). Raises if no target is reachable.
    """
    if not (math.isfinite(delta) and delta > 0):
        raise ValueError(f"delta must be a positive bucket width in J, got {delta!r}")
    if min_batch < 1:
        raise ValueError(f"min_batch must be >= 1, got {min_batch!r}")
    if not (math.isfinite(tolerance) and tolerance >= 0):
        raise ValueError(f"tolerance must be >= 0 J, got {tolerance!r}")
    n = problem.n_nodes
    g = np.full(n, np.inf)
    parent = np.empty(n, np.int64)
    g[start] = 0.0
    parent[start] = -1
    first = np.array([start])
    h0 = problem.heuristic(first)
    if not np.isfinite(h0[0]):
        raise ValueError(f"no path from node {start} to the target: it lies outside its component")
    best, best_node = (0.0, start) if problem.is_target(first)[0] else (np.inf, -1)
    open_set = _OpenSet(delta)
    open_set.push(first, np.zeros(1), h0, _tie(problem, first, np.zeros(1), delta))
    expanded = 0
    while open_set:
        if open_set.lowest_f() >= best - tolerance:  # nothing open can beat ``best``
            break
        nodes, _ = open_set.pop(min_batch, g)
        nodes = np.unique(nodes)
        if nodes.size == 0:
            continue
        expanded += nodes.size
        pos, heads, costs = problem.successors(nodes)
        ng = g[nodes][pos] + costs
        better = ng < g[heads]
        heads, ng, tails = heads[better], ng[better], nodes[pos[better]]
        if heads.size == 0:
            continue
        np.minimum.at(g, heads, ng)
        win = ng == g[heads]
        heads, ng, tails = heads[win], ng[win], tails[win]
        heads, first_idx = np.unique(heads, return_index=True)
        ng, tails = ng[first_idx], tails[first_idx]
        parent[heads] = tails
        is_t = problem.is_target(heads)
        if is_t.any():
            i = int(np.argmin(np.where(is_t, ng, np.inf)))
            if ng[i] < best:
                best, best_node = float(ng[i]), int(heads[i])
        f = ng + problem.heuristic(heads)
        keep = f < best - tolerance  # f bounds any path through the node from below
        if keep.any():
            heads = heads[keep]
            open_set.push(heads, ng[keep], f[keep], _tie(problem, heads, ng[keep], delta))
    if not math.isfinite(best):
        raise ValueError(f"no path from node {start} to the target")
    path = [best_node]
    while parent[path[-1]] >= 0:
        path.append(int(parent[path[-1]]))
    return best, np.array(path[::-1], np.int64), expanded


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
