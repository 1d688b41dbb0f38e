"""The search graph on the PE landscape (paper section 2.6; docs/landscape.md).

A vertex is a grid state (X, alpha, beta) with the two beams' engagement flags (and, for a
roll-mode search, a third flag "has rolled past the threshold"). Each vertex has up to six
directed edges, to (X +- dX, alpha, beta), (X, alpha +- dalpha, beta), (X, alpha, beta +- dbeta);
the flags of the head follow from the tail's flags and the head state
(``engaged' = cut or (engaged and in_reach)``, ``planner.geometry``). An edge costs the rise in
eq 6, max(0, E(head) - E(tail)) (zero for a fall: no energy recovered). The target is X = 0.1 m,
alpha = beta = 0 with any flags. Beyond the paper, a problem given the reference's ``pace`` also
charges the beams' damping while the body pushes them forward and the restarts a back-off needs
(:func:`build_problem`).

Node numbering: ``node = flags * n_cells + cell`` with ``cell = (ix * nA + ia) * nB + ib``.

The heuristic (admissible and consistent, so A* is exact). Any path's cost is at least the highest
energy it must climb to, minus where it starts. Relax the flags per grid cell to the lowest energy
any feasible engagement allows (a beam must be engaged where it cuts the body and cannot be where it
is out of reach), take the minimum over blocks of cells (``planner.heuristic.block_cells`` a
side), and compute on that coarse, undirected grid the minimax level B (the lowest "pass" any
path to the target must cross) through a minimum spanning tree (``planner.heuristic``). Then
h = max(0, B - E, E_target - E). Both terms are consistent, so is their max.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from planner.geometry import GeometryGrid
from planner.heuristic import (
    block_cells,
    block_min,
    coarse_index,
    feasible_engagements,
    relaxed_bounds,
    relaxed_energy,
    roll_entry_bounds,
)
from planner.landscape import N_FLAGS, Landscape, flag_index

TARGET_X = 0.1  # m, paper section 2.6
ROLL_MODE_THRESHOLD = math.radians(30.0)  # a path is roll mode if its peak |alpha| reaches this
ROLL_FLAG = 4  # third flag bit of a roll-mode search: the path has reached the roll threshold
Mode = Literal["pitch", "roll"]
_SLACK = 1e-12  # J, keeps h below the true cost despite rounding
# successors' six directions, +X, -X, +alpha, -alpha, +beta, -beta: grid axis, a step back in X
_DIRECTION_AXIS = np.array([0, 0, 1, 1, 2, 2])
_DIRECTION_BACKWARD = np.array([False, True, False, False, False, False])
_AXIS, _BACKWARD = _DIRECTION_AXIS.tolist(), _DIRECTION_BACKWARD.tolist()


@dataclass(frozen=True, eq=False)
class SearchProblem:
    """The directed graph of one landscape under an optional mode constraint.

    ``mode=None``: unconstrained. ``"pitch"``: states with |alpha| >= roll_threshold removed.
    ``"roll"``: a flag records whether |alpha| >= roll_threshold has been reached, and only target
    nodes carrying it count. Arrays: ``energy`` (n_flags * n_cells,) J per node; ``set_bits``,
    ``keep_bits`` (n_cells,) uint8 (head flags = set | (tail flags & keep)); ``allowed``
    (n_cells,) bool; ``bounds`` (n_flags, n_blocks) J the minimax level per flag set and coarse
    block (``planner.heuristic``), ``coarse`` (n_cells,) the block of each cell;
    ``neighbours`` (6, n_cells) int32 the head cell of each cell's edge in the six directions of
    :meth:`successors` (-1: off the grid or not allowed), ``heads_or_self`` the same with the
    cell itself for -1 (:meth:`expand`); ``steps`` (n_cells,) grid steps (L1)
    to the target state.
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
    neighbours: np.ndarray
    heads_or_self: np.ndarray
    steps: np.ndarray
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
        flags, cells = np.divmod(nodes, self.n_cells)
        return self._heuristic(nodes, flags, cells)

    def _heuristic(self, nodes: np.ndarray, flags: np.ndarray, cells: np.ndarray) -> np.ndarray:
        e = self.energy[nodes]
        b = self.bounds[flags, self.coarse[cells]]
        return np.maximum(np.maximum(b - e - _SLACK, self.target_energy - e - _SLACK), 0.0)

    def heuristic_levels(self) -> np.ndarray:
        """(n_flags * n_blocks,) J: max(B, E_target) per flag set and coarse block, so that
        h(node) = max(0, levels[flags * n_blocks + block] - E(node) - slack), which is
        :meth:`heuristic` exactly (subtracting E and the slack preserves the order, rounding
        included); one gather per node instead of two."""
        return np.maximum(self.bounds, self.target_energy).ravel()

    def target_steps(self, nodes: np.ndarray) -> np.ndarray:
        """(n,) grid steps (L1) from each node's state to the target state (a tie-breaker)."""
        return self.steps[nodes % self.n_cells]

    def unravel(self, nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """nodes (n,) -> grid indices (n, 3) and flags (n,)."""
        cells, flags = nodes % self.n_cells, nodes // self.n_cells
        return np.stack(np.unravel_index(cells, self.shape), axis=-1), flags

    def successors(self, nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """All out-edges of ``nodes`` (n,): (tail position in ``nodes``, head node, cost J), in
        the order +X, -X, +alpha, -alpha, +beta, -beta, and by tail position within each."""
        n = len(nodes)
        flags, cells = np.divmod(nodes, self.n_cells)
        head, cost = self.expand(nodes, flags, cells)
        edge = np.flatnonzero(self.neighbours[:, cells].ravel() >= 0)
        return edge % n, head.ravel()[edge], cost.ravel()[edge]

    def expand(
        self, nodes: np.ndarray, flags: np.ndarray, cells: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The six out-edges of each of ``nodes`` (n,) (with their ``flags`` and ``cells``), as
        (head node, cost J), both (6, n) in the directions of :meth:`successors`; a direction
        without an edge (off the grid or not allowed) is a loop back to the tail (costs are
        >= 0), so a search can relax it with the rest: it never improves the tail's cost."""
        head_cell = self.heads_or_self[:, cells].astype(np.intp)  # as indices are used
        tail_flags = flags.astype(np.uint8)
        head_flags = self.set_bits[head_cell] | (tail_flags & self.keep_bits[head_cell])
        head = head_flags.astype(np.int64) * self.n_cells + head_cell
        rise = np.maximum(self.energy[head] - self.energy[nodes], 0.0)
        if self.damping_weight is None:
            return head, rise
        assert self.theta is not None
        pushed = []
        for i in range(2):
            theta = self.theta[i]
            th_tail = np.where(tail_flags & (1 << i) != 0, theta[cells], 0.0)
            th_head = np.where(head_flags & (1 << i) != 0, theta[head_cell], 0.0)
            pushed.append(np.square(np.maximum(th_head - th_tail, 0.0)))
        damping = self.damping_weight[_DIRECTION_AXIS][:, None] * (pushed[0] + pushed[1])
        backoff = np.where(_DIRECTION_BACKWARD, self.backoff_cost, 0.0)[:, None]
        return head, rise + damping + backoff

    def expand_one(self, node: int) -> list[tuple[int, float]]:
        """:meth:`expand` of one node as Python numbers: its six (head node, cost J), the same
        values bit for bit (the same operations in the same order, on floats), at a fraction of
        the cost of numpy calls on arrays of one, for a search that steps node by node
        (``planner.astar``'s plateau dive)."""
        flags, cell = divmod(node, self.n_cells)
        n_cells, energy, heads = self.n_cells, self.energy, self.heads_or_self
        set_bits, keep_bits = self.set_bits, self.keep_bits
        e_tail = energy.item(node)
        damped = self.damping_weight is not None
        if damped:
            assert self.theta is not None and self.damping_weight is not None
            theta, weight = self.theta, self.damping_weight.tolist()
            th_tail = [theta.item(i, cell) if flags & (1 << i) else 0.0 for i in range(2)]
        out = []
        for direction in range(6):
            head_cell = heads.item(direction, cell)
            head_flags = set_bits.item(head_cell) | (flags & keep_bits.item(head_cell))
            head = head_flags * n_cells + head_cell
            rise = energy.item(head) - e_tail
            cost = rise if not rise <= 0.0 else 0.0  # as np.maximum(rise, 0.0): NaN stays NaN
            if damped:
                pushed = 0.0  # 0 + the first beam's term is that term, bit for bit
                for i in range(2):
                    th = theta.item(i, head_cell) if head_flags & (1 << i) else 0.0
                    step = th - th_tail[i]
                    if not step <= 0.0:  # as np.maximum(step, 0.0) ** 2: NaN stays NaN
                        pushed += step * step
                cost = cost + weight[_AXIS[direction]] * pushed
                cost = cost + (self.backoff_cost if _BACKWARD[direction] else 0.0)
            out.append((head, cost))
        return out

    def _pushed_sq(self, tails: np.ndarray, heads: np.ndarray) -> np.ndarray:
        """sum over beams of max(0, theta(head) - theta(tail))^2: how far the body pushes the
        beams forward on each edge (a beam that is not engaged stands upright, theta = 0)."""
        (tail_flags, tail_cells), (head_flags, head_cells) = (
            np.divmod(n, self.n_cells) for n in (tails, heads)
        )
        return self._pushed_sq_parts(tail_flags, tail_cells, head_flags, head_cells)

    def _pushed_sq_parts(
        self,
        tail_flags: np.ndarray,
        tail_cells: np.ndarray,
        head_flags: np.ndarray,
        head_cells: np.ndarray,
    ) -> np.ndarray:
        assert self.theta is not None
        out = np.zeros(len(tail_flags))
        for i in range(2):
            th_tail = np.where(tail_flags & (1 << i), self.theta[i, tail_cells], 0.0)
            th_head = np.where(head_flags & (1 << i), self.theta[i, head_cells], 0.0)
            out += np.square(np.maximum(th_head - th_tail, 0.0))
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


@dataclass(frozen=True, eq=False)
class SearchStructure:
    """What :func:`build_problem` needs that does not depend on the stiffness: the grid's
    states and flags, the target, the heuristic's feasibility masks and coarse blocks, the
    damping's beam angles and weights. Arrays as in :class:`SearchProblem`; ``feasible``
    (N_FLAGS, nX, nA, nB) bool (``planner.heuristic.feasible_engagements``), ``beyond``
    (nX, nA, nB) bool the states at or past the roll threshold."""

    geometry_grid: GeometryGrid
    mode: Mode | None
    roll_threshold: float
    shape: tuple[int, int, int]
    n_flags: int
    set_bits: np.ndarray
    keep_bits: np.ndarray
    allowed: np.ndarray
    beyond: np.ndarray
    feasible: np.ndarray
    target_cell: int
    target_flags: int
    block: int
    coarse: np.ndarray
    neighbours: np.ndarray
    heads_or_self: np.ndarray
    steps: np.ndarray
    theta: np.ndarray | None
    damping_weight: np.ndarray | None
    backoff_cost: float


@functools.lru_cache(maxsize=16)
def search_structure(
    geometry_grid: GeometryGrid,
    *,
    mode: Mode | None = None,
    roll_threshold: float = ROLL_MODE_THRESHOLD,
    target_x: float = TARGET_X,
    pace: tuple[float, float] | None = None,
    block: int | None = None,
) -> SearchStructure:
    """The k-independent part of :func:`build_problem` (its docstring has the model). Kept per
    grid (grids are compared by identity) and arguments, so planning for a new k only does
    what k changes: a force-feedback run, or a critical-stiffness search, plans many."""
    if mode not in (None, "pitch", "roll"):
        raise ValueError(f"mode must be None, 'pitch' or 'roll', got {mode!r}")
    if not 0 < roll_threshold <= math.pi / 2:
        raise ValueError(f"roll_threshold must be in (0, pi/2] rad, got {roll_threshold!r}")
    grid, geo = geometry_grid.grid, geometry_grid
    block = block_cells(grid) if block is None else int(block)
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
    target_flags = 0
    if mode == "roll":
        n_flags = 2 * N_FLAGS
        set_bits = cut_bits | (beyond.ravel().astype(np.uint8) * ROLL_FLAG)
        keep = keep_bits | ROLL_FLAG
        target_flags = ROLL_FLAG
    theta = damping_weight = None
    backoff_cost = 0.0
    if pace is not None:
        speed, turn_rate = (float(v) for v in pace)
        if not (math.isfinite(speed) and speed > 0 and math.isfinite(turn_rate) and turn_rate > 0):
            raise ValueError(f"pace must be (speed > 0, turn rate > 0), got {pace!r}")
        c = geometry_grid.geometry.beams.damping
        durations = np.array(
            [grid.x_step / speed, grid.alpha_step / turn_rate, grid.beta_step / turn_rate]
        )
        damping_weight = c / durations
        theta = geo.theta_push.reshape(2, n_cells)
        backoff_cost = geometry_grid.geometry.body.mass * speed**2
    neighbours = neighbour_table(allowed)
    return SearchStructure(
        geometry_grid=geometry_grid,
        mode=mode,
        roll_threshold=float(roll_threshold),
        shape=shape,
        n_flags=n_flags,
        set_bits=set_bits,
        keep_bits=keep,
        allowed=allowed,
        beyond=beyond,
        feasible=feasible_engagements(geometry_grid, allowed=allowed),
        target_cell=int(np.ravel_multi_index(target, shape)),
        target_flags=target_flags,
        block=block,
        coarse=coarse_index(shape, block),
        neighbours=neighbours,
        heads_or_self=np.where(neighbours >= 0, neighbours, np.arange(n_cells, dtype=np.int32)),
        steps=steps_to(target, shape),
        theta=theta,
        damping_weight=damping_weight,
        backoff_cost=backoff_cost,
    )


def neighbour_table(allowed: np.ndarray) -> np.ndarray:
    """(6, n_cells) int32: the cell one grid step away in each direction (+X, -X, +alpha, -alpha,
    +beta, -beta), -1 where that leaves the grid or the head state is not ``allowed``
    (nX, nA, nB) bool."""
    shape = allowed.shape
    cells = np.arange(allowed.size, dtype=np.int32).reshape(shape)
    table = np.full((6, *shape), -1, np.int32)
    for axis in range(3):
        lo_, hi_ = [slice(None)] * 3, [slice(None)] * 3
        lo_[axis], hi_[axis] = slice(None, -1), slice(1, None)
        lo, hi = tuple(lo_), tuple(hi_)
        table[2 * axis][lo] = np.where(allowed[hi], cells[hi], -1)  # one step up the axis
        table[2 * axis + 1][hi] = np.where(allowed[lo], cells[lo], -1)  # one step down
    return table.reshape(6, -1)


def steps_to(target: tuple[int, int, int], shape: tuple[int, int, int]) -> np.ndarray:
    """(n_cells,) int32 grid steps (L1) from each cell to the ``target`` grid index."""
    ix, ia, ib = np.meshgrid(*(np.arange(n) for n in shape), indexing="ij", sparse=True)
    tx, ta, tb = target
    return (np.abs(ix - tx) + np.abs(ia - ta) + np.abs(ib - tb)).ravel().astype(np.int32)


def build_problem(
    landscape: Landscape,
    *,
    mode: Mode | None = None,
    roll_threshold: float = ROLL_MODE_THRESHOLD,
    target_x: float = TARGET_X,
    pace: tuple[float, float] | None = None,
    block: int | None = None,
) -> SearchProblem:
    """The search graph and heuristic for ``landscape`` (module docstring); target (target_x, 0, 0).
    ``block``: the heuristic's cells per block side (default ``planner.heuristic.block_cells``
    of the grid), for comparing sizes.

    ``pace`` = (speed m/s, turn rate rad/s) of the reference that will track the path: each edge
    then also costs the beams' damping the body works against while it pushes them forward,
    c (Delta theta)^2 / Delta t per beam with Delta t the step's duration at that pace (the
    damper's power c omega^2 over the step), and each step back in X costs M v^2. That is the
    price of the two restarts (back, then forward again) a back-off needs, charged per grid step
    because the graph has no velocity in its state: a one-step back-off pays what it costs, a
    longer one far more, so back-offs are in effect ruled out. That is deliberate: on the
    quasi-static landscape a back-off is free, so A* may take long detours that tie with rolling
    in place but cost more once tracked. None: the paper's cost, the rise in E alone. The heuristic stays admissible (it bounds the rises; the rest
    only adds)."""
    st = search_structure(
        landscape.geometry_grid,
        mode=mode,
        roll_threshold=roll_threshold,
        target_x=target_x,
        pace=None if pace is None else (float(pace[0]), float(pace[1])),
        block=block,
    )
    n_cells = st.shape[0] * st.shape[1] * st.shape[2]
    energy = landscape.energy.reshape(N_FLAGS, n_cells)
    if mode == "roll":
        energy = np.concatenate([energy, energy])
    t0 = time.perf_counter()
    layer = relaxed_energy(landscape, allowed=st.allowed, feasible=st.feasible)
    values = block_min(layer, st.block)
    relaxed = relaxed_bounds(
        landscape,
        allowed=st.allowed,
        target_cell=st.target_cell,
        layer=layer,
        coarse=st.coarse,
        values=values,
        block=st.block,
    )
    bounds = np.repeat(relaxed[None], N_FLAGS, axis=0)
    if mode == "roll":
        entry = roll_entry_bounds(
            landscape,
            allowed=st.allowed,
            region=st.beyond,
            bounds=relaxed,
            layer=layer,
            values=values,
            coarse=st.coarse,
            block=st.block,
        )
        bounds = np.concatenate([np.repeat(np.maximum(relaxed, entry)[None], N_FLAGS, 0), bounds])
    heuristic_s = time.perf_counter() - t0
    return SearchProblem(
        landscape=landscape,
        mode=mode,
        roll_threshold=st.roll_threshold,
        shape=st.shape,
        n_flags=st.n_flags,
        energy=energy.ravel(),
        set_bits=st.set_bits,
        keep_bits=st.keep_bits,
        allowed=st.allowed.ravel(),
        target_cell=st.target_cell,
        target_flags=st.target_flags,
        target_energy=float(layer.ravel()[st.target_cell]),
        coarse=st.coarse,
        bounds=bounds,
        heuristic_s=heuristic_s,
        neighbours=st.neighbours,
        heads_or_self=st.heads_or_self,
        steps=st.steps,
        theta=st.theta,
        damping_weight=st.damping_weight,
        backoff_cost=st.backoff_cost,
    )


def build_mode_pair_problem(
    landscape: Landscape,
    *,
    roll_threshold: float = ROLL_MODE_THRESHOLD,
    target_x: float = TARGET_X,
    pace: tuple[float, float] | None = None,
) -> SearchProblem:
    """The pitch-mode and the roll-mode search as one graph, for
    :func:`planner.astar.search_split` with ``split_flag=ROLL_FLAG``.

    It is the roll-mode graph with every target node counted. Its layer without the roll flag is
    exactly the pitch-mode graph (the same states, |alpha| < threshold, the same edges and costs;
    reaching the threshold only ever leads into the flagged layer), so a target node without the
    flag ends the best pitch-mode path and one with it the best roll-mode path. The heuristic on
    the unflagged layer is the lesser of the two modes' bounds: admissible for either kind of
    target, and consistent (each bound is on the edges inside the layer, the roll-mode one on
    the edges into the flagged layer, whose bounds are the roll mode's). One search then settles
    what two would both have expanded only once."""
    kwargs: dict[str, Any] = {"roll_threshold": roll_threshold, "target_x": target_x, "pace": pace}
    roll = build_problem(landscape, mode="roll", **kwargs)
    pitch = build_problem(landscape, mode="pitch", **kwargs)
    bounds = roll.bounds.copy()
    np.minimum(bounds[:N_FLAGS], pitch.bounds, out=bounds[:N_FLAGS])
    return dataclasses.replace(
        roll, bounds=bounds, target_flags=0, heuristic_s=roll.heuristic_s + pitch.heuristic_s
    )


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
