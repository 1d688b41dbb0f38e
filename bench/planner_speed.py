"""Planner speed figures, side by side with their goals, in one run.

Prints: cold geometry build of the full grid (goal < 10 s), cached load (< 0.5 s), eq 6 for a new
(k1, k2) (< 50 ms), A* time and expansions against scipy's Dijkstra on the same graph (goal: A*
< 1 s, faster, fewer nodes), and the critical-stiffness search with both k0 values beside the
paper's printed 0.146. Uses a fresh temporary cache directory, so the cold build is really cold.
"""

from __future__ import annotations

import math
import statistics
import tempfile
import time

from planner.astar import astar
from planner.cache import cached_geometry_grid
from planner.critical import PAPER_PRINTED_K0, critical_stiffness
from planner.dijkstra import build_csgraph, dijkstra_cost
from planner.geometry import GridSpec
from planner.graph import build_problem, start_node
from planner.landscape import build_landscape
from planner.params import Geometry


def timed(fn, *args, **kwargs):
    t0 = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - t0


def main() -> None:
    geometry, grid = Geometry(), GridSpec()
    print(f"grid {grid.shape} = {math.prod(grid.shape)} states x 4 engagement flags")
    with tempfile.TemporaryDirectory() as cache:
        geo, cold = timed(cached_geometry_grid, geometry, grid, cache_dir=cache)
        loads = [timed(cached_geometry_grid, geometry, grid, cache_dir=cache)[1] for _ in range(3)]
    print(f"geometry cold build      {cold:8.3f} s   (goal < 10 s)")
    print(f"geometry cached load     {min(loads):8.3f} s   (goal < 0.5 s, best of 3)")
    build_landscape(geo, k1=0.1, k2=0.1)  # first call computes the k-independent terms
    e_times = [timed(build_landscape, geo, k1=0.01 * i, k2=0.2 - 0.01 * i)[1] for i in range(1, 8)]
    print(
        f"E for a new (k1, k2)     {1e3 * statistics.median(e_times):8.1f} ms  (goal < 50 ms, median of 7)"
    )

    print()
    print(
        "A* vs scipy Dijkstra on the same graph (start level at the given X, flags from the state)"
    )
    print(
        f"{'k1':>6} {'k2':>6} {'start X':>8} {'mode':>5} {'cost mJ':>9} {'A* s':>7} {'h s':>6}"
        f" {'A* nodes':>9} {'Dijk s':>7} {'Dijk nodes':>10} {'time x':>7} {'nodes x':>8} {'equal':>5}"
    )
    pace = (0.05, math.radians(30.0))  # force feedback's reference: v_X, turn rate
    for k1, k2, x0, paced in (
        (0.01, 0.01, -0.12, False),
        (0.2, 0.2, -0.12, False),
        (0.01, 0.2, -0.1, False),
        (0.5, 0.5, -0.09, False),
        (0.01, 0.01, -0.12, True),
        (0.02, 0.02, -0.044, True),
        (0.2, 0.2, -0.044, True),
    ):
        problem = build_problem(build_landscape(geo, k1=k1, k2=k2), pace=pace if paced else None)
        plan = astar(problem, x=x0, alpha=0.0, beta=0.0)
        graph = build_csgraph(problem)
        start = start_node(problem, x=x0, alpha=0.0, beta=0.0)
        cost, settled, dijk_s = dijkstra_cost(problem, graph, start=start)
        a_s = plan.solve_s + problem.heuristic_s
        print(
            f"{k1:6.3f} {k2:6.3f} {x0:8.3f} {plan.mode:>5} {plan.cost_mj:9.4f} {plan.solve_s:7.3f}"
            f" {problem.heuristic_s:6.3f} {plan.expanded:9d} {dijk_s:7.3f} {settled:10d}"
            f" {dijk_s / a_s:7.1f} {settled / plan.expanded:8.1f}"
            f" {'yes' if abs(plan.cost - cost) <= 1e-9 else 'NO':>5}"
        )
    print(
        "(A* s: search; h s: its heuristic, per landscape; time x = Dijkstra / (A* + h);"
        " the last three rows plan with the beams' damping and back-off price at force"
        " feedback's pace, from rest at X = -0.12 or from a typical control-start X = -0.044)"
    )

    print()
    result, crit_s = timed(critical_stiffness, geo)
    print(
        f"critical stiffness search {crit_s:7.2f} s ({result.evaluations} stiffness evaluations, 2 A* each)"
    )
    print(
        f"  closed form (H = {result.closed_form_height:.3f} m)  k0 = {result.closed_form:.4f} N m/rad"
    )
    print(
        f"  landscape crossing            k0 = {result.numeric:.4f} N m/rad"
        f"  (pitch {1e3 * result.pitch_cost:.2f} mJ, roll {1e3 * result.roll_cost:.2f} mJ)"
    )
    print(f"  paper, as printed             k0 = {PAPER_PRINTED_K0:.4f} N m/rad")


if __name__ == "__main__":
    main()
