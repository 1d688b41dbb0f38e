"""A* on the PE landscape graph against scipy's Dijkstra on the same graph, the heuristic against
true distances, modes, plans and the reference trajectory."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import dijkstra

import planner.astar
from planner.astar import DEFAULT_MIN_BATCH, astar, plan_path, search, search_split
from planner.cache import cached_geometry_grid
from planner.dijkstra import build_csgraph, dijkstra_cost
from planner.geometry import GridSpec, update_engagement
from planner.graph import (
    ROLL_FLAG,
    ROLL_MODE_THRESHOLD,
    build_mode_pair_problem,
    build_problem,
    neighbour_table,
    start_node,
    steps_to,
)
from planner.heuristic import (
    block_cells,
    block_min,
    coarse_index,
    coarse_shape,
    minimax_to_sinks,
)
from planner.landscape import build_landscape
from planner.params import FORWARD_SPEED
from planner.reference import plan_reference
from tests.planner.grids import COARSE, GEO

PACE = (0.05, math.radians(30.0))  # the force-feedback reference: v_X, turn rate


@pytest.fixture(scope="session")
def full(tmp_path_factory):
    # one cold build per session, shared by every module through the session's base temp dir
    return cached_geometry_grid(GEO, GridSpec(), cache_dir=tmp_path_factory.getbasetemp() / "geo")


def grid_states(grid: GridSpec, rng: np.random.Generator, n: int):
    for _ in range(n):
        yield (
            float(rng.choice(grid.x)),
            float(rng.choice(grid.alpha)),
            float(rng.choice(grid.beta)),
            (bool(rng.integers(2)), bool(rng.integers(2))),
        )


@settings(
    max_examples=10, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    k1=st.floats(0.005, 1.0),
    k2=st.floats(0.005, 1.0),
    mode=st.sampled_from([None, "pitch", "roll"]),
    seed=st.integers(0, 2**16),
    pace=st.sampled_from([None, PACE]),
)
def test_astar_cost_equals_dijkstra_coarse(coarse, k1, k2, mode, seed, pace):
    problem = build_problem(build_landscape(coarse, k1=k1, k2=k2), mode=mode, pace=pace)
    graph = build_csgraph(problem)
    rng = np.random.default_rng(seed)
    for x, alpha, beta, engaged in grid_states(COARSE, rng, 3):
        if mode == "pitch" and abs(alpha) >= ROLL_MODE_THRESHOLD - 1e-9:
            alpha = 0.0
        start = start_node(problem, x=x, alpha=alpha, beta=beta, engaged=engaged)
        expect, reached, _ = dijkstra_cost(problem, graph, start=start)
        if not math.isfinite(expect):
            with pytest.raises(ValueError, match="no path"):
                astar(problem, x=x, alpha=alpha, beta=beta, engaged=engaged)
            continue
        plan = astar(problem, x=x, alpha=alpha, beta=beta, engaged=engaged)
        assert plan.cost == pytest.approx(expect, abs=1e-9)
        assert plan.edge_costs.sum() == pytest.approx(plan.cost, abs=1e-12)
        assert plan.expanded <= problem.n_nodes


def test_astar_cost_equals_dijkstra_full_grid(full):
    problem = build_problem(build_landscape(full, k1=0.2, k2=0.2))
    graph = build_csgraph(problem)
    for x, engaged in ((-0.12, None), (-0.09, (True, True))):
        start = start_node(problem, x=x, alpha=0.0, beta=0.0, engaged=engaged)
        expect, reached, _ = dijkstra_cost(problem, graph, start=start)
        plan = astar(problem, x=x, alpha=0.0, beta=0.0, engaged=engaged)
        assert plan.cost == pytest.approx(expect, abs=1e-9)
        assert plan.expanded < reached  # A* expands fewer nodes than Dijkstra settles


def test_a_plateau_dive_crosses_the_free_descent_and_ends_the_search(full):
    # stiff beams from force feedback's control start: past the roll, every step down is free,
    # so f is flat to the target and the batches alone would cross it one grid step each
    problem = build_problem(build_landscape(full, k1=0.2, k2=0.2), pace=PACE)
    start = start_node(problem, x=-0.044, alpha=0.0, beta=0.0)
    cost, path, expanded = search(problem, start=start)
    expect, _, _ = dijkstra_cost(problem, build_csgraph(problem), start=start)
    assert cost == pytest.approx(expect, abs=1e-12)
    assert expanded < DEFAULT_MIN_BATCH  # far fewer than one batch per step of the path
    assert len(path) > 50 and path[0] == start and problem.is_target(path[-1:])[0]
    flags, cells = np.divmod(path[:-1], problem.n_cells)
    heads, costs = problem.expand(path[:-1], flags, cells)
    step = heads == path[1:]  # each node one edge on from the last
    assert step.any(axis=0).all()
    assert costs[step].sum() == pytest.approx(cost, abs=1e-15)


@pytest.mark.parametrize(
    ("k1", "k2", "mode", "pace"),
    [
        (0.01, 0.01, None, None),
        (0.3, 0.05, None, None),
        (0.2, 0.2, "roll", None),
        (0.02, 0.02, "pitch", None),
        (0.01, 0.01, None, PACE),
        (0.2, 0.2, "roll", PACE),
    ],
)
def test_heuristic_never_overestimates_and_is_consistent(coarse, k1, k2, mode, pace):
    problem = build_problem(build_landscape(coarse, k1=k1, k2=k2), mode=mode, pace=pace)
    graph = build_csgraph(problem)
    to_target = dijkstra(
        graph.T.tocsr(), directed=True, indices=problem.target_nodes(), min_only=True
    )
    nodes = np.arange(problem.n_nodes)
    h = problem.heuristic(nodes)
    # only flag combinations a path can arrive with (a start is normalised to one of them)
    cells, flags = nodes % problem.n_cells, nodes // problem.n_cells
    feasible = flags == (problem.set_bits[cells] | (flags & problem.keep_bits[cells]))
    feasible &= problem.allowed[cells]
    finite = np.isfinite(to_target) & feasible
    assert finite.sum() > 1000
    assert np.all(h[finite] <= to_target[finite] + 1e-12)
    climbing = finite & (to_target > 1e-6)
    if pace is None:  # with a pace, back-offs (M v^2 a step) dominate the costs h does not bound
        assert h[climbing].sum() > 0.02 * to_target[climbing].sum()  # not the trivial h = 0
    else:
        assert h[climbing].sum() > 0
    pos, heads, costs = problem.successors(nodes[feasible])
    hu, hv = h[feasible][pos], h[heads]
    ok = np.isfinite(hu)
    assert np.all(hu[ok] <= costs[ok] + hv[ok] + 1e-12)


def test_planner_picks_pitch_for_flimsy_and_roll_for_stiff(full):
    flimsy = plan_path(build_landscape(full, k1=0.01, k2=0.01), x=-0.12, alpha=0.0, beta=0.0)
    stiff = plan_path(build_landscape(full, k1=0.2, k2=0.2), x=-0.12, alpha=0.0, beta=0.0)
    assert flimsy.mode == "pitch" and flimsy.peak_roll < ROLL_MODE_THRESHOLD
    assert stiff.mode == "roll" and stiff.peak_roll >= ROLL_MODE_THRESHOLD
    assert flimsy.engaged.any() and not stiff.engaged.any()  # pushed over vs rolled through
    assert flimsy.cost < stiff.cost
    for plan in (flimsy, stiff):
        np.testing.assert_allclose(plan.states[-1], [0.1, 0.0, 0.0], atol=1e-12)
        np.testing.assert_allclose(plan.states[0], [-0.12, 0.0, 0.0], atol=1e-12)


def assert_consistent_path(plan, geometry_grid, start_engaged):
    grid = geometry_grid.grid
    steps = np.abs(np.diff(plan.states, axis=0)) / [grid.x_step, grid.alpha_step, grid.beta_step]
    np.testing.assert_allclose(
        np.sort(steps, axis=1), np.tile([0, 0, 1], (len(steps), 1)), atol=1e-9
    )
    # flags follow the engagement rule from state to state
    flags = np.array(start_engaged, bool)
    for i, s in enumerate(plan.states):
        ix, ia, ib = grid.index(x=s[0], alpha=s[1], beta=s[2])
        flags = update_engagement(
            flags,
            cut=geometry_grid.cut[:, ix, ia, ib],
            in_reach=geometry_grid.in_reach[:, ix, ia, ib],
        )
        np.testing.assert_array_equal(plan.engaged[i], flags)
    assert plan.cost == pytest.approx(np.maximum(np.diff(plan.energy), 0).sum(), abs=1e-12)


def test_unequal_beams_give_a_consistent_plan(full):
    land = build_landscape(full, k1=0.01, k2=0.2)
    plan = plan_path(land, x=-0.1, alpha=0.0, beta=0.0, engaged=(True, True))
    assert_consistent_path(plan, full, (True, True))
    # the energies along the path are the landscape's at those states and flags
    for s, e, fl in zip(plan.states, plan.energy, plan.engaged, strict=True):
        ix, ia, ib = full.grid.index(x=s[0], alpha=s[1], beta=s[2])
        assert land.energy[int(fl[0]) + 2 * int(fl[1]), ix, ia, ib] == e
    mirrored = plan_path(
        build_landscape(full, k1=0.2, k2=0.01), x=-0.1, alpha=0.0, beta=0.0, engaged=(True, True)
    )
    assert mirrored.cost == pytest.approx(plan.cost, rel=1e-6)  # mirror symmetry of the beams


def test_mode_constrained_searches(coarse):
    land = build_landscape(coarse, k1=0.05, k2=0.05)
    free = plan_path(land, x=-0.12, alpha=0.0, beta=0.0)
    pitch = plan_path(land, x=-0.12, alpha=0.0, beta=0.0, mode="pitch")
    roll = plan_path(land, x=-0.12, alpha=0.0, beta=0.0, mode="roll")
    assert pitch.mode == "pitch" and roll.mode == "roll"
    assert free.cost == pytest.approx(min(pitch.cost, roll.cost), abs=1e-12)
    assert_consistent_path(pitch, coarse, (False, False))
    assert_consistent_path(roll, coarse, (False, False))
    with pytest.raises(ValueError, match="outside the pitch"):
        plan_path(land, x=-0.12, alpha=math.radians(40), beta=0.0, mode="pitch")


def test_plan_to_dict_is_json(coarse):
    plan = plan_path(build_landscape(coarse, k1=0.2, k2=0.2), x=-0.12, alpha=0.0, beta=0.0)
    d = json.loads(json.dumps(plan.to_dict()))
    assert d["predicted_cost_mj"] == pytest.approx(plan.cost_mj)
    assert len(d["path"]["x_m"]) == len(plan.states) and d["mode"] == plan.mode


def test_reference_trajectory(coarse):
    plan = plan_path(build_landscape(coarse, k1=0.2, k2=0.2), x=-0.12, alpha=0.0, beta=0.0)
    ref = plan_reference(plan, t_start=1.5, x_start=-0.1234)
    assert ref.t[0] == 1.5 and np.all(np.diff(ref.t) > 0)
    np.testing.assert_allclose(ref(1.5), [-0.1234, 0.0, 0.0])
    # every grid state of the path is visited, in order
    for s in plan.states:
        hit = np.flatnonzero(
            np.all(np.isclose(np.stack([ref.x, ref.alpha, ref.beta], 1), s), axis=1)
        )
        assert hit.size > 0
    # on X-only segments the reference moves at the forward speed
    dx, dt = np.diff(ref.x), np.diff(ref.t)
    x_only = (np.diff(ref.alpha) == 0) & (np.diff(ref.beta) == 0) & (dx != 0)
    np.testing.assert_allclose(np.abs(dx[x_only]) / dt[x_only], FORWARD_SPEED)
    # after the target X keeps going and the orientation holds
    end = ref(ref.t[-1] + 2.0)
    assert end[0] == pytest.approx(ref.x[-1] + 2.0 * FORWARD_SPEED)
    np.testing.assert_allclose(end[1:], [0.0, 0.0], atol=1e-12)
    assert ref(np.array([1.0, 2.0])).shape == (2, 3)
    with pytest.raises(ValueError, match="speed"):
        plan_reference(plan, t_start=0.0, x_start=-0.12, speed=0.0)


def test_a_pace_adds_the_beams_damping_and_prices_backing_off(coarse):
    """With the reference's pace each edge also costs the damping of the beams it pushes forward,
    and each step back in X the body's two restarts, M v^2: the plan then costs at least the
    quasi-static one, and its cost splits into rises, damping and back-offs."""
    landscape = build_landscape(coarse, k1=0.01, k2=0.01)
    quasi = plan_path(landscape, x=-0.12, alpha=0.0, beta=0.0)
    paced = plan_path(landscape, x=-0.12, alpha=0.0, beta=0.0, pace=PACE)
    assert quasi.dissipation == 0.0 and paced.dissipation > 0.0
    assert paced.cost >= quasi.cost - 1e-12
    rises = np.maximum(np.diff(paced.energy), 0.0).sum()
    back = np.sum(np.diff(paced.states[:, 0]) < -1e-12) * 1.0 * PACE[0] ** 2
    assert paced.cost == pytest.approx(rises + paced.dissipation + back, abs=1e-12)
    assert paced.edge_costs.sum() == pytest.approx(paced.cost, abs=1e-12)
    assert paced.to_dict()["predicted_dissipation_mj"] == pytest.approx(1e3 * paced.dissipation)
    with pytest.raises(ValueError, match="pace"):
        plan_path(landscape, x=-0.12, alpha=0.0, beta=0.0, pace=(0.0, 1.0))


def test_neighbour_table_is_one_grid_step_into_an_allowed_state(coarse):
    problem = build_problem(build_landscape(coarse, k1=0.1, k2=0.1), mode="pitch")
    shape = problem.shape
    allowed = problem.allowed.reshape(shape)
    table = neighbour_table(allowed)
    assert table.shape == (6, problem.n_cells)
    idx = np.stack(np.unravel_index(np.arange(problem.n_cells), shape), axis=-1)
    for d in range(6):
        axis, step = d // 2, 1 if d % 2 == 0 else -1
        head = idx.copy()
        head[:, axis] += step
        on_grid = (head[:, axis] >= 0) & (head[:, axis] < shape[axis])
        expect = np.full(problem.n_cells, -1)
        flat = np.ravel_multi_index(head[on_grid].T, shape)
        expect[on_grid] = np.where(allowed.ravel()[flat], flat, -1)
        assert np.array_equal(table[d], expect)
    steps = steps_to(np.unravel_index(problem.target_cell, shape), shape)
    target = np.array(np.unravel_index(problem.target_cell, shape))
    assert np.array_equal(steps, np.abs(idx - target).sum(axis=1))


@pytest.mark.parametrize(
    ("k", "mode", "pace"),
    [
        ((0.03, 0.2), None, PACE),
        ((0.005, 0.005), None, None),
        ((1.0, 1.0), "pitch", PACE),
        ((0.03, 0.2), "roll", PACE),
    ],
)
def test_expand_one_is_expand_bit_for_bit(coarse, k, mode, pace):
    problem = build_problem(build_landscape(coarse, k1=k[0], k2=k[1]), mode=mode, pace=pace)
    energy = problem.energy.copy()  # and where energies are not finite, as numpy has them
    energy[np.random.default_rng(5).choice(energy.size, 40, replace=False)] = [np.inf, np.nan] * 20
    for p in (problem, dataclasses.replace(problem, energy=energy)):
        nodes = np.arange(p.n_nodes)  # every node, reachable or not
        with np.errstate(invalid="ignore"):  # inf - inf, on purpose
            head, cost = p.expand(nodes, *np.divmod(nodes, p.n_cells))
        one = [p.expand_one(int(n)) for n in nodes]
        assert np.array_equal(np.array([[h for h, _ in edges] for edges in one]), head.T)
        bits = np.array([[c for _, c in edges] for edges in one]).view(np.int64)
        assert np.array_equal(bits, cost.T.view(np.int64))  # -0.0 and NaN told apart too
    assert np.isnan(cost).any() and cost[np.isfinite(cost)].max() > 0


@pytest.mark.parametrize(("mode", "pace"), [(None, PACE), ("pitch", None), ("roll", PACE)])
def test_expand_is_the_successors_with_loops_where_an_edge_is_missing(coarse, mode, pace):
    """The search's (6, n) expansion: each present edge as :meth:`successors` (and
    :meth:`edge_cost`) has it, bit for bit; each missing one a loop back to the tail that costs
    >= 0; and the flat heuristic levels give :meth:`heuristic` exactly."""
    problem = build_problem(build_landscape(coarse, k1=0.03, k2=0.2), mode=mode, pace=pace)
    nodes = np.arange(problem.n_nodes)
    cells, flags = nodes % problem.n_cells, nodes // problem.n_cells
    nodes = nodes[flags == (problem.set_bits[cells] | (flags & problem.keep_bits[cells]))]
    nodes = nodes[problem.allowed[nodes % problem.n_cells]]
    flags, cells = np.divmod(nodes, problem.n_cells)
    head, cost = problem.expand(nodes, flags, cells)
    present = problem.neighbours[:, cells] >= 0
    pos, heads, costs = problem.successors(nodes)
    assert np.array_equal(head[present], heads) and np.array_equal(cost[present], costs)
    tails = np.broadcast_to(nodes, head.shape)
    assert np.array_equal(head[~present], tails[~present]) and np.all(cost[~present] >= 0)
    assert np.array_equal(problem.edge_cost(tails[present], heads)[0], costs)
    levels, n_blocks = problem.heuristic_levels(), problem.bounds.shape[1]
    flat = np.maximum(
        levels[flags * n_blocks + problem.coarse[cells]] - problem.energy[nodes] - 1e-12, 0.0
    )
    assert np.array_equal(flat, problem.heuristic(nodes))


def test_an_upper_bound_prunes_without_changing_the_plan(coarse):
    problem = build_problem(build_landscape(coarse, k1=0.05, k2=0.05), mode="roll", pace=PACE)
    start = start_node(problem, x=-0.12, alpha=0.0, beta=0.0)
    cost, path, expanded = search(problem, start=start)
    bounded = search(problem, start=start, upper_bound=cost + 1e-9)
    assert bounded[0] == cost and np.array_equal(bounded[1], path) and bounded[2] <= expanded
    with pytest.raises(ValueError, match="no path"):
        search(problem, start=start, upper_bound=0.5 * cost)


def test_block_min_is_the_minimum_over_each_block():
    rng = np.random.default_rng(3)
    for block, shape in (
        (2, (5, 4, 7)),
        (2, (2, 2, 2)),
        (4, (9, 4, 7)),
        (4, (4, 4, 4)),
        (1, (1, 3, 1)),
    ):
        values = rng.normal(size=shape)
        got = block_min(values, block).reshape(coarse_shape(shape, block))
        index = coarse_index(shape, block).reshape(shape)
        for i, j, k in np.ndindex(*got.shape):
            cells = tuple(slice(block * c, block * (c + 1)) for c in (i, j, k))
            assert got[i, j, k] == values[cells].min()
            assert (index[cells] == np.ravel_multi_index((i, j, k), got.shape)).all()
    with pytest.raises(ValueError, match="power of two"):
        block_min(values, 3)


def test_a_block_spans_at_most_its_extent_on_any_grid():
    assert block_cells(GridSpec()) == 4  # 2 mm and 2 deg a cell
    assert block_cells(COARSE) == 1  # 10 mm and 10 deg: a cell already spans more
    assert block_cells(GridSpec.from_degrees(x_step=0.004, angle_step_deg=1.0)) == 2


def test_any_block_size_gives_the_same_optimal_cost(coarse):
    landscape = build_landscape(coarse, k1=0.2, k2=0.2)
    costs = []
    for block in (1, 2, 4):
        problem = build_problem(landscape, mode="roll", pace=PACE, block=block)
        assert problem.bounds.shape[1] == math.prod(coarse_shape(COARSE.shape, block))
        costs.append(astar(problem, x=-0.12, alpha=0.0, beta=0.0).cost)
    assert costs == pytest.approx([costs[0]] * 3, abs=1e-10)


@pytest.mark.parametrize(
    ("k", "pace", "x"),
    [(0.01, None, -0.12), (0.03, None, -0.12), (0.02, PACE, -0.05), (0.3, PACE, -0.12)],
)
def test_one_split_search_gives_both_modes_costs(coarse, k, pace, x, monkeypatch):
    """The pitch and roll modes in one graph: the same costs as the two mode-constrained
    searches (and as Dijkstra), each path in its own mode, whether a plateau dive or the
    batches found it."""
    dives: list[int | None] = []
    dive_from = planner.astar._dive_from

    def spy(*args, **kwargs):
        found, expanded = dive_from(*args, **kwargs)
        dives.append(None if found is None else found[2])
        return found, expanded

    monkeypatch.setattr(planner.astar, "_dive_from", spy)
    land = build_landscape(coarse, k1=k, k2=k)
    pair = build_mode_pair_problem(land, pace=pace)
    start = start_node(pair, x=x, alpha=0.0, beta=0.0)
    (pitch_cost, pitch_path), (roll_cost, roll_path), expanded = search_split(
        pair, start=start, split_flag=ROLL_FLAG
    )
    if (k, pace) == (0.3, PACE):  # here a dive settles the roll mode
        assert 1 in dives
    for mode, cost, path in (("pitch", pitch_cost, pitch_path), ("roll", roll_cost, roll_path)):
        alone = build_problem(land, mode=mode, pace=pace)
        expect = plan_path(land, x=x, alpha=0.0, beta=0.0, mode=mode, pace=pace).cost
        assert cost == pytest.approx(expect, abs=1e-12)
        dist, _, _ = dijkstra_cost(
            alone, build_csgraph(alone), start=start_node(alone, x=x, alpha=0.0, beta=0.0)
        )
        assert cost == pytest.approx(dist, abs=1e-9)
        assert pair.edge_cost(path[:-1], path[1:])[0].sum() == pytest.approx(cost, abs=1e-12)
        rolled = np.any(path // pair.n_cells & ROLL_FLAG)
        assert rolled == (mode == "roll")
        assert pair.is_target(path[-1:])[0]
    with pytest.raises(ValueError, match="split_flag"):
        search_split(pair, start=start, split_flag=0)


@pytest.mark.parametrize("pace", [None, PACE])
def test_the_mode_pair_heuristic_is_admissible_and_consistent(coarse, pace):
    problem = build_mode_pair_problem(build_landscape(coarse, k1=0.02, k2=0.02), pace=pace)
    graph = build_csgraph(problem)
    nodes = np.arange(problem.n_nodes)
    h = problem.heuristic(nodes)
    cells, flags = nodes % problem.n_cells, nodes // problem.n_cells
    feasible = flags == (problem.set_bits[cells] | (flags & problem.keep_bits[cells]))
    for kind in (0, ROLL_FLAG):  # admissible for each kind of target on its own
        targets = problem.target_nodes()
        targets = targets[(targets // problem.n_cells & ROLL_FLAG) == kind]
        to_target = dijkstra(graph.T.tocsr(), directed=True, indices=targets, min_only=True)
        finite = np.isfinite(to_target) & feasible
        assert finite.sum() > 1000
        assert np.all(h[finite] <= to_target[finite] + 1e-12)
    pos, heads, costs = problem.successors(nodes[feasible])
    hu, hv = h[feasible][pos], h[heads]
    ok = np.isfinite(hu)
    assert np.all(hu[ok] <= costs[ok] + hv[ok] + 1e-12)


@pytest.mark.parametrize("tied", [False, True])
def test_minimax_to_sinks_is_the_least_highest_level_on_any_path(tied):
    """Against a brute-force fixed point: B(v) = max(value(v), min(terminal(v), min over
    neighbours B(u))), iterated from +inf; also with many equal block values (their order by
    rank is arbitrary)."""
    rng = np.random.default_rng(5)
    cs = (4, 3, 5)
    n = int(np.prod(cs))
    values = rng.uniform(0.1, 1.0, n)
    if tied:
        values = np.round(values, 1)
    values[rng.choice(n, 8, replace=False)] = np.inf  # removed blocks
    sinks = np.array([3, 17, 17])
    weights = np.array([0.5, 0.9, 0.2])
    got = minimax_to_sinks(values, cs, sinks=sinks, weights=weights)
    term = np.full(n, np.inf)
    np.minimum.at(term, sinks, weights)
    expect = np.maximum(values, term)
    for _ in range(n):
        grid = expect.reshape(cs)
        best = grid.copy()
        for axis in range(3):
            for shift in (1, -1):
                moved = np.roll(grid, shift, axis=axis)
                wrap = np.abs(
                    np.roll(np.indices(cs)[axis], shift, axis=axis) - np.indices(cs)[axis]
                )
                best = np.minimum(best, np.where(wrap == 1, moved, np.inf))
        expect = np.maximum(values, np.minimum(term, best.ravel()))
    assert np.array_equal(np.isfinite(got), np.isfinite(expect))
    assert np.allclose(got[np.isfinite(got)], expect[np.isfinite(expect)], rtol=0, atol=0)
