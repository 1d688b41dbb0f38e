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
  roll part-way to shrink what the beams press on). Pitch-mode cost: A* with the states
  |alpha| >= threshold removed. Roll-mode cost: A* with a flag that must be set by reaching
  |alpha| >= threshold before the target counts. Both are continuous and non-decreasing in k and
  the pitch cost grows faster, so the crossing is a bracketed root, found with Brent's method
  (bisection safeguarded by secant steps).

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

from scipy.optimize import brentq

from planner.astar import astar
from planner.geometry import GeometryGrid
from planner.graph import ROLL_MODE_THRESHOLD, TARGET_X, build_problem
from planner.landscape import build_landscape
from planner.params import critical_stiffness_closed_form

PAPER_PRINTED_K0 = 0.146  # N m/rad, as printed in paper section 2.5; a comparison value only


@dataclass(frozen=True)
class ModeCosts:
    """Least planned cost (J) per mode at one stiffness, with the searches' node expansions."""

    k: float
    pitch_cost: float
    roll_cost: float
    pitch_expanded: int
    roll_expanded: int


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
    landscape = build_landscape(geometry_grid, k1=k, k2=k)
    x, alpha, beta = start
    plans = {}
    for mode in ("pitch", "roll"):
        problem = build_problem(
            landscape, mode=mode, roll_threshold=roll_threshold, target_x=target_x, pace=pace
        )
        plans[mode] = astar(problem, x=x, alpha=alpha, beta=beta)
    return ModeCosts(
        k=float(k),
        pitch_cost=plans["pitch"].cost,
        roll_cost=plans["roll"].cost,
        pitch_expanded=plans["pitch"].expanded,
        roll_expanded=plans["roll"].expanded,
    )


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
    """Both k0 values (module docstring). ``bracket`` (N m/rad) must straddle the crossing:
    pitch cheaper at its low end, roll cheaper at its high end; raises otherwise. With a
    ``pace`` the crossing is on the damping-aware cost (the force-feedback planner's default),
    which pushing the beams over pays more of, so it comes lower."""
    lo, hi = bracket
    if not (0 < lo < hi and math.isfinite(hi)):
        raise ValueError(f"bracket must be 0 < lo < hi N m/rad, got {bracket!r}")
    if not xtol > 0:
        raise ValueError(f"xtol must be > 0 N m/rad, got {xtol!r}")
    geo = geometry_grid.geometry
    h = geo.body.centre_height - geo.body.c if height is None else height
    closed = critical_stiffness_closed_form(geo.body, geo.beams, height=h)

    t0 = time.perf_counter()
    seen: dict[float, ModeCosts] = {}

    def gap(k: float) -> float:
        if k not in seen:
            seen[k] = mode_costs(
                geometry_grid,
                k=k,
                start=start,
                roll_threshold=roll_threshold,
                target_x=target_x,
                pace=pace,
            )
        return seen[k].pitch_cost - seen[k].roll_cost

    g_lo, g_hi = gap(lo), gap(hi)
    if not (g_lo < 0 < g_hi):
        raise ValueError(
            f"bracket {bracket!r} does not straddle the crossing: pitch - roll cost is "
            f"{g_lo!r} J at k={lo!r} and {g_hi!r} J at k={hi!r}"
        )
    k0 = float(brentq(gap, lo, hi, xtol=xtol))
    at = seen.get(k0) or seen[min(seen, key=lambda k: abs(k - k0))]
    return CriticalStiffness(
        closed_form=closed,
        closed_form_height=h,
        numeric=k0,
        pitch_cost=at.pitch_cost,
        roll_cost=at.roll_cost,
        bracket=(float(lo), float(hi)),
        evaluations=len(seen),
        solve_s=time.perf_counter() - t0,
        roll_threshold=float(roll_threshold),
        start=(float(start[0]), float(start[1]), float(start[2])),
        pace=None if pace is None else (float(pace[0]), float(pace[1])),
    )
