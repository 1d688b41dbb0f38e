"""Planner speed figures, side by side with their goals, in one run.

Prints, each beside its goal: the cold geometry build of the full grid, its cached load, eq 6
for a new (k1, k2); planning for a new k as force feedback does it (the search problem for the
sensed k, then A*, from a typical control-start state at its pace); A* against scipy's
Dijkstra on the same graph; the critical-stiffness searches on both costs, with both k0 values
beside the paper's printed 0.146; and a cold ``python -m sim.warmup`` in a child process. Uses
fresh temporary cache directories, so the cold figures are really cold.

CPU seconds are given beside wall seconds: on a shared machine CPU time is the figure to
compare. Only APIs older than this script's figures are called (``plan_path``,
``build_problem``, ``astar``, ``critical_stiffness``), so the same script measures an older
tree too: ``PYTHONPATH=<that tree> python bench/planner_speed.py``.
"""

from __future__ import annotations

import math
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import planner
from planner.astar import astar
from planner.cache import CACHE_ENV, cached_geometry_grid
from planner.critical import PAPER_PRINTED_K0, critical_stiffness
from planner.dijkstra import build_csgraph, dijkstra_cost
from planner.geometry import GridSpec
from planner.graph import build_problem, start_node
from planner.landscape import build_landscape
from planner.params import Geometry

PACE = (0.05, math.radians(30.0))  # force feedback's reference: v_X, turn rate
TREE = Path(planner.__file__).resolve().parents[1]  # the source tree these imports came from
# sensed (k1, k2) and control-start X for the planning-for-a-new-k figure
SENSED = [
    (0.01, 0.01, -0.044),
    (0.02, 0.02, -0.044),
    (0.05, 0.05, -0.044),
    (0.2, 0.2, -0.044),
    (0.01, 0.2, -0.044),
    (0.03, 0.08, -0.05),
    (0.5, 0.5, -0.04),
]


def timed(fn, *args, **kwargs):
    """(result, wall s, CPU s) of one call."""
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - w0, time.process_time() - c0


def verdict(value: float, goal: float) -> str:
    return "met" if value < goal else "NOT met"


def geometry_figures(geometry: Geometry, grid: GridSpec):
    with tempfile.TemporaryDirectory() as cache:
        geo, cold, cold_cpu = timed(cached_geometry_grid, geometry, grid, cache_dir=cache)
        loads = [timed(cached_geometry_grid, geometry, grid, cache_dir=cache)[1] for _ in range(3)]
    print(
        f"geometry cold build      {cold:8.3f} s wall {cold_cpu:7.3f} s CPU  (goal < 10 s: "
        f"{verdict(cold, 10.0)})"
    )
    print(f"geometry cached load     {min(loads):8.3f} s   (goal < 0.5 s, best of 3)")
    build_landscape(geo, k1=0.1, k2=0.1)  # first call computes the k-independent terms
    e_times = [timed(build_landscape, geo, k1=0.01 * i, k2=0.2 - 0.01 * i)[2] for i in range(1, 8)]
    e_ms = 1e3 * statistics.median(e_times)
    print(f"E for a new (k1, k2)     {e_ms:8.1f} ms CPU (goal < 50 ms, median of 7)")
    return geo


def planning_figures(geo) -> None:
    """Force feedback's phase 4 for a sensed k: build_problem (heuristic) then A*, CPU s."""
    print()
    print("Planning for a new k (force feedback: landscape, search problem, A*; paced)")
    build_problem(build_landscape(geo, k1=0.1, k2=0.1), pace=PACE)  # k-independent part, once
    print(
        f"{'k1':>6} {'k2':>6} {'start X':>8} {'mode':>5} {'cost mJ':>9} {'problem s':>9}"
        f" {'A* s':>7} {'total s':>8} {'nodes':>8}"
    )
    totals = []
    for k1, k2, x0 in SENSED:
        best = None
        for _ in range(3):  # best of 3 CPU: the machine may be shared
            landscape, _, e_cpu = timed(build_landscape, geo, k1=k1, k2=k2)
            problem, _, p_cpu = timed(build_problem, landscape, pace=PACE)
            plan, _, a_cpu = timed(astar, problem, x=x0, alpha=0.0, beta=0.0)
            row = (e_cpu + p_cpu + a_cpu, p_cpu, a_cpu, plan)
            best = row if best is None or row[0] < best[0] else best
        assert best is not None
        total, p_cpu, a_cpu, plan = best
        totals.append(total)
        print(
            f"{k1:6.3f} {k2:6.3f} {x0:8.3f} {plan.mode:>5} {plan.cost_mj:9.4f} {p_cpu:9.3f}"
            f" {a_cpu:7.3f} {total:8.3f} {plan.expanded:8d}"
        )
    med, worst = statistics.median(totals), max(totals)
    print(
        f"planning for a new k     median {med:.3f} s, worst {worst:.3f} s CPU"
        f"  (goal: well under 0.1 s: {verdict(worst, 0.1)})"
    )


def block_figures(geo) -> None:
    """The heuristic's block size against A*: per sensed stiffness of :func:`planning_figures`,
    the search problem's CPU s (the heuristic is most of it) and A*'s CPU s and nodes, for
    blocks of 2, 4 and 8 cells a side (``build_problem``'s ``block``). Skipped on a tree
    without that argument."""
    import inspect

    from planner.heuristic import block_cells

    if "block" not in inspect.signature(build_problem).parameters:
        print("\n(heuristic block sizes: this tree's build_problem takes no block)")
        return
    print()
    print(f"Heuristic block size (cells a side; this tree's: {block_cells(geo.grid)})")
    print(
        f"{'k1':>6} {'k2':>6} "
        + " ".join(f"{f'block {b}: problem A* nodes':>28}" for b in (2, 4, 8))
    )
    rows: dict[int, list[float]] = {b: [] for b in (2, 4, 8)}
    for k1, k2, x0 in SENSED:
        cells = []
        for b in (2, 4, 8):
            landscape = build_landscape(geo, k1=k1, k2=k2)
            build_problem(landscape, pace=PACE, block=b)  # its k-independent part, once
            problem, _, p_cpu = timed(build_problem, landscape, pace=PACE, block=b)
            plan, _, a_cpu = timed(astar, problem, x=x0, alpha=0.0, beta=0.0)
            rows[b].append(p_cpu + a_cpu)
            cells.append(f"{p_cpu:7.3f} {a_cpu:7.3f} {plan.expanded:9d}")
        print(f"{k1:6.3f} {k2:6.3f} " + " ".join(f"{c:>28}" for c in cells))
    print(
        "problem + A*, median CPU s: "
        + ", ".join(f"block {b} {statistics.median(t):.3f}" for b, t in rows.items())
    )


def dijkstra_figures(geo) -> None:
    print()
    print(
        "A* vs scipy Dijkstra on the same graph (start level at the given X, flags from the state)"
    )
    print(
        f"{'k1':>6} {'k2':>6} {'start X':>8} {'mode':>5} {'cost mJ':>9} {'A* s':>7} {'h s':>6}"
        f" {'A* nodes':>9} {'Dijk s':>7} {'Dijk nodes':>10} {'time x':>7} {'nodes x':>8} {'equal':>5}"
    )
    for k1, k2, x0, paced in (
        (0.01, 0.01, -0.12, False),
        (0.2, 0.2, -0.12, False),
        (0.01, 0.2, -0.1, False),
        (0.5, 0.5, -0.09, False),
        (0.01, 0.01, -0.12, True),
        (0.02, 0.02, -0.044, True),
        (0.2, 0.2, -0.044, True),
    ):
        problem = build_problem(build_landscape(geo, k1=k1, k2=k2), pace=PACE if paced else None)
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


def critical_figures(geo) -> None:
    print()
    results = []
    for name, pace in (("quasi-static", None), ("damping-aware", PACE)):
        result, wall, cpu = timed(critical_stiffness, geo, pace=pace)
        results.append(result)
        print(
            f"critical stiffness, {name:13s} {cpu:6.2f} s CPU {wall:6.2f} s wall"
            f" ({result.evaluations} stiffness evaluations)"
            f"  k0 = {result.numeric:.12f} N m/rad"
            f"  (pitch - roll {1e3 * (result.pitch_cost - result.roll_cost):+.2e} mJ)"
        )
    quasi = results[0]
    print(
        f"  closed form (H = {quasi.closed_form_height:.3f} m)  k0 = {quasi.closed_form:.4f} N m/rad"
    )
    print(f"  paper, as printed             k0 = {PAPER_PRINTED_K0:.4f} N m/rad")


def warmup_figures() -> None:
    """A cold ``python -m sim.warmup`` (empty cache directory) in a child process: wall, and
    the CPU of it and its children (its two critical-stiffness workers)."""
    print()
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, CACHE_ENV: cache}
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        w0 = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "sim.warmup"],
            env=env,
            cwd=TREE,  # ``-m`` puts the working directory first on the path: the tree measured
            check=True,
            capture_output=True,
        )
        wall = time.perf_counter() - w0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    load = os.getloadavg()[0]
    print(
        f"cold warm-up (python -m sim.warmup) {wall:6.2f} s wall {cpu:6.2f} s CPU"
        f" (load {load:.1f} on {os.cpu_count()} cores; goal < 10 s wall: {verdict(wall, 10.0)})"
    )


def main() -> None:
    geometry, grid = Geometry(), GridSpec()
    print(f"grid {grid.shape} = {math.prod(grid.shape)} states x 4 engagement flags")
    geo = geometry_figures(geometry, grid)
    planning_figures(geo)
    block_figures(geo)
    dijkstra_figures(geo)
    critical_figures(geo)
    warmup_figures()


if __name__ == "__main__":
    main()
