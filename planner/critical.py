"""Critical stiffness k0: where the pitch and roll modes cost the same (paper section 2.5).

Two values, side by side:

- ``closed_form``: the paper's k0 = M g h_c (1 - d / (2 b)) / acos(H / L)^2, from
  :func:`planner.params.critical_stiffness_closed_form`, with H the height of the level body's
  bottom, H_o - c = 0.075 m, unless another ``height`` is given. It assumes the pitch barrier is
  both beams at acos(H / L) (body bottom at the beam tips) and the roll barrier the similar-triangle
  lift h_c (1 - d / (2 b)).
- ``numeric``: the stiffness k (k1 = k2 = k) at which, on the numeric landscape, the least planned
  cost of a pitch-mode path equals that of a roll-mode path, from the same start (default: level at
  X = -0.12 m, before contact) to the target. A path is roll mode when its peak |alpha| reaches
  ``roll_threshold`` (30 deg: the body clears the gap at about 33 deg, while a pitch-mode path may
  roll part-way to shrink what the beams press on). Pitch-mode cost: the least cost with the
  states |alpha| >= threshold removed. Roll-mode cost: with a flag that must be set by reaching
  |alpha| >= threshold before the target counts. Both come from one A* on the roll-mode graph,
  whose layer without the flag is the pitch-mode graph
  (:func:`planner.graph.build_mode_pair_problem`, :func:`planner.astar.search_split`).

How the crossing is found. For a fixed path the planned cost is a known function of k: eq 6 is
affine in k at each node, so each edge's rise is max(0, a + k b) and the damping and back-off
terms are constant (:class:`PathCost`). So the search plans both modes at a guess (the closed
form), solves exactly where those two fixed paths cost the same (the difference is linear
between the paths' breakpoints), plans again there, and repeats until the planned costs are
equal: then the paths found are optimal at that k and it is the crossing, exact rather than
within a tolerance in k, after a few pairs of A* searches instead of a root finder's many. Each
evaluation narrows a bracket (pitch cheaper below, roll cheaper above); a step the fixed paths
put outside it, or a search that runs long, falls back to the bracket's far end, then to
bisection.

Beyond the paper, with a ``pace`` the crossing is taken on the damping-aware cost the
force-feedback planner uses (:func:`planner.graph.build_problem`): pushing the beams over also
pays their damping and rolling through does not, so it comes lower. Force feedback classifies
against the crossing of the cost it plans on, so its label and its mode agree.

The paper prints k0 = 0.146 N m/rad; :data:`PAPER_PRINTED_K0` holds it for comparison only and
nothing here computes with it. The two barriers differ from the closed form's on the landscape:
the roll barrier is the full CoM lift to the clearing roll on the grid rather than the
similar-triangle lift, and the best pitch-mode path peaks at the target, where both beams are
still pressed under the body below acos(H / L). docs/landscape.md explains the comparison;
docs/results.md gives the values.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from planner.astar import search_split
from planner.geometry import GeometryGrid
from planner.graph import (
    ROLL_FLAG,
    ROLL_MODE_THRESHOLD,
    TARGET_X,
    SearchProblem,
    build_mode_pair_problem,
    start_node,
)
from planner.landscape import build_landscape
from planner.params import critical_stiffness_closed_form

PAPER_PRINTED_K0 = 0.146  # N m/rad, as printed in paper section 2.5; a comparison value only
_GAP_TOLERANCE = 1e-9  # J: |pitch - roll cost| below this is the crossing (A* is exact to 1e-10 J)
_BOUND_MARGIN = 1e-9  # J above a known path's cost, far above rounding, for A*'s upper bound
_ITERATION_LIMIT = 12  # stiffness evaluations before the path iteration gives way to bisection


@dataclass(frozen=True)
class ModeCosts:
    """Least planned cost (J) per mode at one stiffness, with the search's node expansions (one
    search for both modes, :func:`planner.graph.build_mode_pair_problem`)."""

    k: float
    pitch_cost: float
    roll_cost: float
    expanded: int


@dataclass(frozen=True)
class CriticalStiffness:
    """Closed-form and numeric k0 (module docstring), N m/rad; costs in J at the numeric k0."""

    closed_form: float
    closed_form_height: float  # H used in the closed form, m
    numeric: float
    pitch_cost: float
    roll_cost: float
    bracket: tuple[float, float]
    evaluations: int
    solve_s: float
    roll_threshold: float
    start: tuple[float, float, float]  # (X m, alpha rad, beta rad)
    paper_printed: float = PAPER_PRINTED_K0
    pace: tuple[float, float] | None = None  # the searches' pace (planner.graph.build_problem)

    def to_dict(self) -> dict[str, Any]:
        return {
            "closed_form_n_m_per_rad": self.closed_form,
            "closed_form_height_m": self.closed_form_height,
            "numeric_n_m_per_rad": self.numeric,
            "paper_printed_n_m_per_rad": self.paper_printed,
            "pitch_cost_mj": 1e3 * self.pitch_cost,
            "roll_cost_mj": 1e3 * self.roll_cost,
            "bracket_n_m_per_rad": list(self.bracket),
            "evaluations": self.evaluations,
            "solve_s": self.solve_s,
            "roll_threshold_deg": math.degrees(self.roll_threshold),
            "pace": None if self.pace is None else list(self.pace),
            "start": {
                "x_m": self.start[0],
                "alpha_deg": math.degrees(self.start[1]),
                "beta_deg": math.degrees(self.start[2]),
            },
        }


@dataclass(frozen=True, eq=False)
class PathCost:
    """One fixed path's planned cost as a function of k (k1 = k2 = k).

    For a fixed state and engagement eq 6 is affine in k, E = E_0 + k S with S the engaged beams'
    (1/2) theta_push^2, and the damping and back-off terms do not depend on k; so a fixed path
    costs sum over its edges of max(0, a_e + k b_e) plus a constant: continuous, convex and
    piecewise linear in k. ``offset`` a and ``slope`` b: (n_edges,) J and J/(N m/rad), the change
    of E_0 and of S along each edge; ``fixed``: J, the rest of the cost.
    """

    offset: np.ndarray
    slope: np.ndarray
    fixed: float

    def at(self, k: np.ndarray) -> np.ndarray:
        """The cost (J) at each stiffness of ``k`` (m,) N m/rad -> (m,)."""
        rise = self.offset[None, :] + np.asarray(k, float)[:, None] * self.slope[None, :]
        return np.maximum(rise, 0.0).sum(axis=1) + self.fixed

    def breakpoints(self) -> np.ndarray:
        """The k where an edge's rise changes from zero to positive (or back)."""
        moving = self.slope != 0
        return -self.offset[moving] / self.slope[moving]


def path_cost(problem: SearchProblem, path: np.ndarray) -> PathCost:
    """The :class:`PathCost` of ``path`` (n,) nodes of ``problem``, a landscape with k1 = k2."""
    landscape = problem.landscape
    if landscape.k1 != landscape.k2:
        raise ValueError(f"path_cost needs k1 = k2, got {landscape.k1!r} and {landscape.k2!r}")
    flags, cells = np.divmod(path, problem.n_cells)
    spring = landscape.geometry_grid.engagement_terms[1].reshape(2, problem.n_cells)
    s = np.zeros(len(path))
    for i in range(2):
        s += np.where(flags & (1 << i), spring[i, cells], 0.0)
    energy = problem.energy[path]
    cost, _ = problem.edge_cost(path[:-1], path[1:])
    fixed = float(np.sum(cost - np.maximum(np.diff(energy), 0.0)))
    return PathCost(offset=np.diff(energy - landscape.k1 * s), slope=np.diff(s), fixed=fixed)


def fixed_path_crossing(
    pitch: PathCost, roll: PathCost, *, lo: float, hi: float, upward_from: float
) -> float | None:
    """The k in [lo, hi] nearest ``upward_from`` (lo or hi) where pitch(k) - roll(k) turns from
    negative to >= 0, None if it does not. Exact: the difference is linear between the two
    paths' breakpoints, so it is evaluated there and solved on the piece that changes sign."""
    knots = np.concatenate([[lo, hi], pitch.breakpoints(), roll.breakpoints()])
    knots = np.unique(knots[(knots >= lo) & (knots <= hi)])
    d = pitch.at(knots) - roll.at(knots)
    ups = np.flatnonzero((d[:-1] < 0) & (d[1:] >= 0))
    if ups.size == 0:
        return None
    i = int(ups[0] if upward_from == lo else ups[-1])
    k0, k1, d0, d1 = knots[i], knots[i + 1], d[i], d[i + 1]
    return float(min(max(k0 - d0 * (k1 - k0) / (d1 - d0), k0), k1))


def mode_costs(
    geometry_grid: GeometryGrid,
    *,
    k: float,
    start: tuple[float, float, float] = (-0.12, 0.0, 0.0),
    roll_threshold: float = ROLL_MODE_THRESHOLD,
    target_x: float = TARGET_X,
    pace: tuple[float, float] | None = None,
) -> ModeCosts:
    """Least pitch-mode and roll-mode planned costs at k1 = k2 = k (module docstring); with a
    ``pace`` on the damping-aware cost of :func:`planner.graph.build_problem`."""
    costs, _, _ = mode_paths(
        geometry_grid, k=k, start=start, roll_threshold=roll_threshold, target_x=target_x, pace=pace
    )
    return costs


def mode_paths(
    geometry_grid: GeometryGrid,
    *,
    k: float,
    start: tuple[float, float, float] = (-0.12, 0.0, 0.0),
    roll_threshold: float = ROLL_MODE_THRESHOLD,
    target_x: float = TARGET_X,
    pace: tuple[float, float] | None = None,
    known: tuple[PathCost, PathCost] | None = None,
) -> tuple[ModeCosts, PathCost, PathCost]:
    """:func:`mode_costs` and the best pitch-mode and roll-mode paths' :class:`PathCost`.
    ``known``: a pitch-mode and a roll-mode path (found at another k): what they cost at ``k``
    bounds each search from above, so it queues less."""
    landscape = build_landscape(geometry_grid, k1=k, k2=k)
    problem = build_mode_pair_problem(
        landscape, roll_threshold=roll_threshold, target_x=target_x, pace=pace
    )
    x, alpha, beta = start
    bounds = (math.inf, math.inf)
    if known is not None:
        at = [float(p.at(np.array([k]))[0]) + _BOUND_MARGIN for p in known]
        bounds = (at[0], at[1])
    (pitch_cost, pitch_path), (roll_cost, roll_path), expanded = search_split(
        problem,
        start=start_node(problem, x=x, alpha=alpha, beta=beta),
        split_flag=ROLL_FLAG,
        upper_bounds=bounds,
    )
    costs = ModeCosts(
        k=float(k),
        pitch_cost=pitch_cost,
        roll_cost=roll_cost,
        expanded=expanded,
    )
    return costs, path_cost(problem, pitch_path), path_cost(problem, roll_path)


def critical_stiffness(
    geometry_grid: GeometryGrid,
    *,
    start: tuple[float, float, float] = (-0.12, 0.0, 0.0),
    bracket: tuple[float, float] = (0.002, 0.5),
    xtol: float = 1e-4,
    roll_threshold: float = ROLL_MODE_THRESHOLD,
    target_x: float = TARGET_X,
    height: float | None = None,
    pace: tuple[float, float] | None = None,
) -> CriticalStiffness:
    """Both k0 values (module docstring). ``bracket`` (N m/rad) must contain the crossing (pitch
    cheaper at its low end, roll cheaper at its high end): raises when an end the search reaches
    is on the wrong side. ``xtol`` (N m/rad) ends the search should the path iteration stall
    (the bracket then holds the crossing to within it). With a ``pace`` the crossing is on the
    damping-aware cost (the force-feedback planner's default), which pushing the beams over pays
    more of, so it comes lower."""
    lo, hi = bracket
    if not (0 < lo < hi and math.isfinite(hi)):
        raise ValueError(f"bracket must be 0 < lo < hi N m/rad, got {bracket!r}")
    if not xtol > 0:
        raise ValueError(f"xtol must be > 0 N m/rad, got {xtol!r}")
    geo = geometry_grid.geometry
    h = geo.body.centre_height - geo.body.c if height is None else height
    closed = critical_stiffness_closed_form(geo.body, geo.beams, height=h)

    t0 = time.perf_counter()
    ends = (float(lo), float(hi))
    seen: dict[float, ModeCosts] = {}
    g_at: dict[float, float] = {}
    k = min(max(closed, lo), hi)  # first guess
    known: tuple[PathCost, PathCost] | None = None
    while True:
        costs, pitch, roll = mode_paths(
            geometry_grid,
            k=k,
            start=start,
            roll_threshold=roll_threshold,
            target_x=target_x,
            pace=pace,
            known=known,
        )
        known = (pitch, roll)
        seen[k] = costs
        g = g_at[k] = costs.pitch_cost - costs.roll_cost
        if abs(g) <= _GAP_TOLERANCE:
            k0 = k
            break
        if (k == ends[0] and g > 0) or (k == ends[1] and g < 0):
            raise ValueError(
                f"bracket {bracket!r} does not straddle the crossing: pitch - roll cost is "
                f"{g!r} J at k={k!r}"
            )
        if g < 0:
            lo = k
        else:
            hi = k
        if hi - lo <= xtol:
            k0 = _interpolate(lo, hi, g_at)
            break
        step = fixed_path_crossing(pitch, roll, lo=lo, hi=hi, upward_from=k)
        if step is None or not lo < step < hi or len(seen) >= _ITERATION_LIMIT:
            far = hi if g < 0 else lo
            step = far if far in ends and far not in seen else 0.5 * (lo + hi)
        k = step
    at = seen.get(k0) or seen[min(seen, key=lambda q: abs(q - k0))]
    return CriticalStiffness(
        closed_form=closed,
        closed_form_height=h,
        numeric=k0,
        pitch_cost=at.pitch_cost,
        roll_cost=at.roll_cost,
        bracket=ends,
        evaluations=len(seen),
        solve_s=time.perf_counter() - t0,
        roll_threshold=float(roll_threshold),
        start=(float(start[0]), float(start[1]), float(start[2])),
        pace=None if pace is None else (float(pace[0]), float(pace[1])),
    )


def _interpolate(lo: float, hi: float, g_at: dict[float, float]) -> float:
    """The secant root between ``lo`` and ``hi`` where both gaps are known, else the midpoint."""
    if lo in g_at and hi in g_at and g_at[hi] != g_at[lo]:
        return lo - g_at[lo] * (hi - lo) / (g_at[hi] - g_at[lo])
    return 0.5 * (lo + hi)
