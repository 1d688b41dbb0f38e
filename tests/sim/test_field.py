"""Beam fields (sim.field): the config, the world, the loop row by row, and every strategy on a
field, against real MuJoCo."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from sim.config import ConfigError, RowConfig, RunConfig
from sim.export import trajectory
from sim.field import drawn_rows, field_rows, row_at
from sim.protocol import MAX_ROWS, START_X, TRAVERSED_X
from sim.result import SCHEMA_VERSION, RunResult, n_beams_of
from sim.run import simulate
from sim.sensing import Observation
from sim.strategies.base import PUSH, Command, Strategy
from sim.world import build_world

FLIMSY, STIFF = 0.01, 0.5
ALTERNATING = [
    {"k1": FLIMSY, "k2": FLIMSY},
    {"k1": STIFF, "k2": STIFF},
    {"k1": FLIMSY, "k2": FLIMSY},
]


def field(rows: list[dict], **changes) -> RunConfig:
    return RunConfig().replace(field={"rows": rows}, **changes)


# -- config -----------------------------------------------------------------------------------


def test_no_field_is_the_beams_section_as_one_row() -> None:
    config = RunConfig().replace(beams={"k1": 0.3, "k2": 0.4, "gap": 0.12, "offset_y": 0.01})
    (row,) = field_rows(config)
    assert (row.k1, row.k2, row.gap, row.offset_y, row.hinge_x) == (0.3, 0.4, 0.12, 0.01, 0.0)


def test_explicit_rows_are_hinged_at_the_running_sum_of_spacings() -> None:
    rows = field_rows(field([{"spacing": 0.5}, {"spacing": 0.8, "k1": 0.3}, {"offset_y": -0.02}]))
    assert [r.hinge_x for r in rows] == pytest.approx([0.0, 0.5, 1.3])
    assert rows[1].k1 == 0.3 and rows[2].offset_y == -0.02


def test_drawn_rows_are_log_uniform_within_bounds_and_seeded() -> None:
    config = RunConfig().replace(field={"count": MAX_ROWS, "k_min": 0.005, "k_max": 1.0, "seed": 7})
    rows = field_rows(config)
    assert len(rows) == MAX_ROWS and rows == field_rows(config)
    k = np.array([(r.k1, r.k2) for r in rows])
    assert np.all((k >= 0.005) & (k <= 1.0))
    assert rows != field_rows(config.replace(**{"field.seed": 8}))
    # log-uniform: the logs of many draws are uniform on [log k_min, log k_max]
    many = RunConfig().replace(field={"count": MAX_ROWS}).field
    draws = [drawn_rows(dataclasses.replace(many, seed=s), 0.138) for s in range(200)]
    logs = np.log([[r.k1, r.k2] for rows_ in draws for r in rows_]).ravel()
    u = (logs - math.log(0.005)) / (math.log(1.0) - math.log(0.005))
    assert abs(np.mean(u) - 0.5) < 0.02 and abs(np.var(u) - 1 / 12) < 0.01


@pytest.mark.parametrize(
    ("data", "field_path", "words"),
    [
        ({"field": {"rows": [{"spacing": 0.3}]}}, "field.rows[0].spacing", "[0.4, 2.0] m"),
        ({"field": {"rows": [{}, {"k1": 9.0}]}}, "field.rows[1].k1", "[0.001, 5.0] N m/rad"),
        ({"field": {"rows": [{"offset_y": 0.05}]}}, "field.rows[0].offset_y", "[-0.03, 0.03] m"),
        ({"field": {"rows": [{}], "count": 3}}, "field.count", "must be 0"),
        ({"field": {"count": 13}}, "field.count", "[0, 12] rows"),
        ({"field": {"count": 2, "k_min": 0.5, "k_max": 0.1}}, "field.k_min", "field.k_max"),
        ({"field": {"rows": [{}] * 13}}, "field.rows", "at most 12"),
        ({"field": {"rows": {"k1": 0.1}}}, "field.rows", "expected a list"),
        ({"field": {"rows": [{"k3": 0.1}]}}, "field.rows[0].k3", "unknown field"),
        (
            {"field": {"count": 6}, "time_limit_s": 60.0, "record_hz": 100.0},
            "time_limit_s",
            "30000",
        ),
    ],
)
def test_bad_fields_name_the_field_and_the_bound(data, field_path, words) -> None:
    with pytest.raises(ConfigError) as err:
        RunConfig.from_dict(data)
    assert err.value.field == field_path and words in err.value.message


def test_a_field_config_round_trips_through_its_json_shape() -> None:
    config = field(ALTERNATING)
    back = RunConfig.from_dict(config.to_dict())
    assert back == config and back.field.rows[1] == RowConfig(k1=STIFF, k2=STIFF)


def test_row_at_switches_at_the_next_rows_start_and_never_back() -> None:
    hinges = [0.0, 0.45, 0.9]
    assert row_at(hinges, 0.45 + START_X - 1e-6) == 0
    assert row_at(hinges, 0.45 + START_X) == 1
    assert row_at(hinges, 5.0) == 2
    assert row_at(hinges, 0.0, current=1) == 1


# -- world ------------------------------------------------------------------------------------


def test_a_field_world_has_every_rows_beams_where_the_rows_are() -> None:
    config = field([{"k1": 0.1, "k2": 0.3}, {"offset_y": 0.02, "gap": 0.2, "k1": 0.7}])
    world = build_world(config)
    assert world.n_beams == 4 and world.model.nq == 9 and world.n_rows == 2
    data = world.new_data()
    pos = [data.xpos[b] for b in world.beam_bodies]
    half = 0.138 / 2 + 0.04 / 2
    assert np.allclose(pos[0], (0, half, 0)) and np.allclose(pos[1], (0, -half, 0))
    half2 = 0.2 / 2 + 0.04 / 2
    assert np.allclose(pos[2], (0.45, 0.02 + half2, 0)) and np.allclose(
        pos[3], (0.45, 0.02 - half2, 0)
    )
    stiffness = world.model.jnt_stiffness[5:]
    assert stiffness.tolist() == pytest.approx([0.1, 0.3, 0.7, 0.2])
    mujoco.mj_step(world.model, data)  # it steps


# -- the loop and every strategy ----------------------------------------------------------------


@pytest.mark.parametrize("strategy", ["push", "avoid", "force_feedback"])
def test_a_one_row_field_is_the_two_beam_run(strategy: str) -> None:
    base = RunConfig(strategy=strategy).replace(beams={"k1": 0.05, "k2": 0.3})
    two_beam = simulate(base)
    one_row = simulate(
        base.replace(beams={"k1": 0.2, "k2": 0.2}, field={"rows": [{"k1": 0.05, "k2": 0.3}]})
    )
    assert two_beam.outcome == one_row.outcome == "traversed"
    assert one_row.energy.total_mj == pytest.approx(two_beam.energy.total_mj, rel=0, abs=1e-9)
    for name in ("x_m", "roll_rad", "pitch_rad", "theta1_rad", "theta2_rad", "energy_mj"):
        assert np.allclose(one_row.series[name], two_beam.series[name], rtol=0, atol=1e-9), name
    assert one_row.mode == two_beam.mode
    if strategy == "force_feedback":
        assert (one_row.estimate["k1"], one_row.estimate["k2"]) == (
            two_beam.estimate["k1"],
            two_beam.estimate["k2"],
        )


class RowProbe(Strategy):
    """Pushes, recording what the loop shows it: row, X (row frame), first contact, log size."""

    name = "probe"

    def __init__(self) -> None:
        self.seen: list[tuple[int, float, float | None, int, float]] = []

    def control(self, obs: Observation) -> Command:
        self.seen.append((obs.row, obs.x, obs.first_contact_t, len(obs.sensor.t), obs.t))
        return PUSH


def test_the_loop_shows_each_row_in_its_own_frame_with_its_own_contact_and_force_log() -> None:
    config = field(
        [{"k1": FLIMSY, "k2": FLIMSY}, {"k1": FLIMSY, "k2": FLIMSY, "spacing": 0.6}, {}],
        strategy="push",
    )
    probe = RowProbe()
    result = simulate(config, strategy=probe)
    assert result.outcome == "traversed"
    seen = probe.seen
    rows = [s[0] for s in seen]
    assert rows == sorted(rows) and set(rows) == {0, 1, 2}
    touch_x = []
    for r in (0, 1, 2):
        first = next(s for s in seen if s[0] == r)
        assert START_X <= first[1] < START_X + 0.001  # the row's frame, from its start
        assert first[2] is None and first[3] == 0  # a fresh first contact and force log
        touched = next(s for s in seen if s[0] == r and s[2] is not None)
        assert touched[2] == pytest.approx(result.rows[r]["first_contact_s"])
        touch_x.append(touched[1])
    # every row is first touched where the first is, in its own frame (the same geometry)
    assert touch_x[1] == pytest.approx(touch_x[0], abs=1e-3)
    assert touch_x[2] == pytest.approx(touch_x[0], abs=1e-3)
    assert result.reason.startswith("passed the beams")
    assert result.series["x_m"][-1] >= 0.45 + 0.6 + TRAVERSED_X


def test_alternating_rows_are_crossed_each_in_its_mode_and_the_energy_adds_up() -> None:
    result = simulate(field(ALTERNATING, strategy="force_feedback"))
    e = result.energy
    assert len(e.by_row_mj) == 3 and all(v > 0 for v in e.by_row_mj)
    assert sum(e.by_row_mj) == pytest.approx(e.total_mj, abs=1e-9)
    assert sum(e.by_phase_mj.values()) == pytest.approx(e.total_mj, abs=1e-9)
    for row in result.rows:
        assert sum(row["by_phase_mj"].values()) == pytest.approx(row["energy_mj"], abs=1e-9)
        assert row["reached"] and row["first_contact_s"] is not None
        # the row's strategy times from the row's start: control starts Delta_t after contact
        started = row["start_s"] + row["extras"]["control_start_s"]
        assert started == pytest.approx(row["first_contact_s"] + 0.32, abs=0.0025)
        # each row's internal model predicts from the row's state with the row's own time
        refinement = row["extras"]["refinement"]
        assert refinement["eq7_outcome"] == "traversed", (row["index"], refinement)
        assert refinement["k_model"] == pytest.approx(
            [row["estimate"]["k1"], row["estimate"]["k2"]]
        )
    # the mode is chosen per row: push the flimsy rows over, roll through the stiff one
    assert [row["mode"] for row in result.rows] == ["pitch", "roll", "pitch"]
    assert result.mode == "mixed" and result.summary()["row_modes"] == ["pitch", "roll", "pitch"]
    assert [row["start_s"] for row in result.rows] == sorted(row["start_s"] for row in result.rows)
    assert result.outcome == "traversed"
    assert n_beams_of(result.series) == 6 and trajectory(result)[1].shape[1] == 11


def test_force_feedback_estimates_every_rows_stiffness_within_ten_percent() -> None:
    rows = [
        {"k1": 0.01, "k2": 0.02},
        {"k1": 0.3, "k2": 0.3},
        {"k1": 0.05, "k2": 0.1},
        {"k1": 1.0, "k2": 0.6},
    ]
    # the paper's eq 7 tracker: sensing comes before control, and it is the cheaper to run
    result = simulate(field(rows, strategy="force_feedback", control={"tracker": "eq7"}))
    assert result.outcome == "traversed", result.reason
    for row, given in zip(result.rows, rows, strict=True):
        est = row["estimate"]
        for beam in ("k1", "k2"):
            assert est[beam] == pytest.approx(given[beam], rel=0.10), (row["index"], beam)
        assert row["classification"]["critical_stiffness"] > 0


def test_push_and_avoid_cross_a_field() -> None:
    for strategy, mode in (("push", None), ("avoid", "avoid")):
        result = simulate(field(ALTERNATING, strategy=strategy))
        assert result.outcome == "traversed", (strategy, result.reason)
        assert [row["mode"] for row in result.rows] == [mode] * 3
    limited = simulate(field(ALTERNATING, strategy="push_limited"))
    assert limited.outcome == "stuck" and not limited.rows[2]["reached"]


def test_a_stuck_field_run_names_where_and_counts_the_limit_per_row() -> None:
    result = simulate(
        field([{"k1": 5.0, "k2": 5.0}, {}], strategy="push_limited", time_limit_s=3.0)
    )
    assert result.outcome == "stuck" and result.sim_time_s <= 6.0 + 1e-9
    assert not result.rows[1]["reached"] and result.energy.by_row_mj[1] == 0.0


def test_results_of_schema_1_still_read() -> None:
    result = simulate(RunConfig(strategy="push", time_limit_s=1.0))
    data = result.to_json()
    assert data["schema_version"] == SCHEMA_VERSION == 2
    old = {k: v for k, v in data.items() if k != "rows"}
    old["schema_version"] = 1
    old["energy"] = {k: v for k, v in data["energy"].items() if k != "by_row_mj"}
    back = RunResult.from_json(old)
    assert back.rows is None and back.energy.by_row_mj is None
    assert back.energy.total_mj == result.energy.total_mj
    assert back.summary()["rows"] == 1


def test_the_optimiser_plays_each_rows_optimum_on_the_rows_clock() -> None:
    rows = [{"k1": STIFF, "k2": STIFF}] * 2  # one optimum, computed once, played twice
    config = field(rows, strategy="optimal", optimal={"budget": 16})
    result = simulate(config)
    assert result.outcome == "traversed", result.reason
    first, second = result.rows
    assert first["extras"]["optimal"] == second["extras"]["optimal"]
    # the second row starts moving rather than at rest: a little cheaper, never far off
    assert 0.5 * first["energy_mj"] < second["energy_mj"] < 1.1 * first["energy_mj"]
