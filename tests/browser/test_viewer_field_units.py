"""The viewer's field pieces without a browser: a field's track, its rows read from the result,
the row at a position, the row's beams in the plots, the summary's row table, the robot layer's
beams and highlight on a real viser server, and the row-relative camera."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
import viser

from app.viewer.camera import CameraPose, field_pose, shifted
from app.viewer.field import config_rows, result_rows, row_entries, row_label, row_of, rows_of
from app.viewer.plots import plot_points, row_beams
from app.viewer.robot_scene import BEAM_COLORS, RobotScene, muted
from app.viewer.runs import RunHub
from app.viewer.session import field_moments, live_config
from app.viewer.summary import compare_markdown, result_markdown
from app.viewer.track import Track
from planner.params import BeamParams
from sim.config import RunConfig
from sim.field import field_rows, row_at
from sim.protocol import START_X
from sim.run import simulate

FIELD = {"count": 5, "seed": 1}
ALTERNATING = {"rows": [{"k1": 0.01, "k2": 0.01}, {"k1": 0.5, "k2": 0.5}]}


@pytest.fixture(scope="module")
def pushed() -> dict[str, Any]:
    """A push through a drawn field of five rows."""
    return simulate(RunConfig(strategy="push").replace(field=FIELD)).to_json()


@pytest.fixture(scope="module")
def sensed() -> dict[str, Any]:
    """Force feedback through a flimsy row, then a stiff one: each row estimated and planned."""
    return simulate(RunConfig(strategy="force_feedback").replace(field=ALTERNATING)).to_json()


@pytest.fixture(scope="module")
def scene() -> Iterator[viser.SceneApi]:
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield server.scene
    server.stop()


def test_a_field_track_holds_every_beam_and_its_contacts(pushed: dict[str, Any]) -> None:
    track = Track.from_series(pushed["series"])
    assert track.n_beams == 10
    series = pushed["series"]
    # The sample where beam 7 (row 4's left) pushes hardest on the body.
    forces = [np.linalg.norm(f) if f and None not in f else 0.0 for f in series["contact7_force_n"]]
    i = int(np.argmax(forces))
    assert forces[i] > 0
    sample = track.sample(i)
    assert sample is not None and len(sample.theta) == 10
    assert sample.theta[6] == pytest.approx(series["theta7_rad"][i])
    assert sample.contact_points.shape == (10, 3)
    assert sample.contact_points[6] == pytest.approx(series["contact7_point_m"][i])
    assert np.isnan(sample.contact_points[0]).all()  # row 1 is far behind by then


def test_live_frames_of_a_field_grow_a_track_of_all_its_beams() -> None:
    class NoStore:
        def list_runs(self, limit: int) -> list[dict[str, Any]]:
            return []

        def load_result(self, run_id: str) -> None:
            return None

    hub = RunHub(NoStore())
    frame = {"t_s": 0.0, "x_m": -0.13, **{f"theta{i}_rad": 0.01 * i for i in range(1, 7)}}
    hub.publish_frame("f", frame)
    track = hub.live("f")
    assert track is not None and track.n_beams == 6
    sample = track.sample(0)
    assert sample is not None and sample.theta[5] == pytest.approx(0.06)


def test_rows_are_read_from_the_result_where_the_sim_laid_them_out(
    pushed: dict[str, Any],
) -> None:
    rows = result_rows(pushed)
    config = RunConfig.from_dict(pushed["config"])
    laid_out = field_rows(config)
    assert len(rows) == len(laid_out) == 5
    for row, beams in zip(rows, laid_out, strict=True):
        assert row.beams() == beams
        assert row.stiffness() == (beams.k1, beams.k2, "true")
    # A live run's rows come from its config, before the run says anything about them.
    assert [r.hinge_x for r in config_rows(pushed["config"])] == [r.hinge_x for r in rows]


def test_one_row_reads_the_results_top_level_as_before() -> None:
    result = simulate(RunConfig(strategy="push", time_limit_s=2.0)).to_json()
    (row,) = result_rows(result)
    assert (row.hinge_x, row.k1, row.k2, row.estimate, row.plan) == (0.0, 0.2, 0.2, None, None)
    assert row.landscape_beams() is None  # the paper's grid
    planned = {
        "config": {"beams": {"k1": 0.2, "k2": 0.3, "gap": 0.12}},
        "estimate": {"k1": 0.21, "k2": 0.28},
        "plan": {"path": {"x_m": [-0.1, 0.0], "alpha_deg": [0.0, 90.0], "beta_deg": [0.0, 0.0]}},
        "mode": "roll",
    }
    (row,) = result_rows(planned)
    assert row.gap == 0.12 and row.mode == "roll"
    assert row.stiffness() == (0.21, 0.28, "estimated")
    assert row.plan is not None and row.plan[-1, 1] == pytest.approx(np.pi / 2)


def test_each_row_has_its_own_estimate_mode_and_plan_in_its_frame(
    sensed: dict[str, Any],
) -> None:
    rows = result_rows(sensed)
    assert [r.mode for r in rows] == [r["mode"] for r in sensed["rows"]]
    for row, data in zip(rows, sensed["rows"], strict=True):
        assert row.estimate == (data["estimate"]["k1"], data["estimate"]["k2"])
        assert row.stiffness()[2] == "estimated"
        assert row.plan is not None
        # The plan's X is the row's own (from its hinges), inside the planner's grid.
        assert row.plan[:, 0] == pytest.approx(data["plan"]["path"]["x_m"])
        assert row.plan[:, 0].min() >= -0.13 and row.plan[:, 0].max() <= 0.13
        label = row_label(row, len(rows))
        assert label.startswith(f"row {row.index + 1} of 2")
        assert f"estimate {row.estimate[0]:.3g}" in label and f"mode {row.mode}" in label
    md = result_markdown("f", sensed)
    assert "**Field:** 2 rows" in md
    for data in sensed["rows"]:
        assert f"| {data['mode']} | {data['energy_mj']:.4g} |" in md


@pytest.mark.parametrize("x", [-0.5, -0.13, 0.0, 0.3199, 0.32, 0.33, 1.0, 1.67, 1.8, 5.0])
def test_the_row_at_a_position_is_the_sims(x: float) -> None:
    config = RunConfig().replace(field=FIELD)
    hinges = [r.hinge_x for r in field_rows(config)]
    rows = config_rows({"field": FIELD})
    assert row_of(rows, x) == row_at(hinges, x)
    assert rows_of(rows, np.array([x]))[0] == row_at(hinges, x)


def test_row_entries_are_when_the_body_first_reaches_each_row(pushed: dict[str, Any]) -> None:
    rows = result_rows(pushed)
    t = np.asarray(pushed["series"]["t_s"])
    x = np.asarray(pushed["series"]["x_m"])
    entries = row_entries(rows, t, x)
    assert len(entries) == 4
    for row, t_entry in zip(rows[1:], entries, strict=True):
        i = int(np.searchsorted(t, t_entry))
        assert x[i] >= row.hinge_x + START_X > x[i - 1]
    moments = field_moments(pushed, rows, Track.from_series(pushed["series"]))
    assert [m.label for m in moments][-4:] == ["row 2", "row 3", "row 4", "row 5"]
    assert [m.t_s for m in moments if m.label.startswith("row")] == list(entries)


def test_plots_take_each_samples_beams_from_the_row_the_body_is_at(
    pushed: dict[str, Any],
) -> None:
    track = Track.from_series(pushed["series"])
    rows = result_rows(pushed)
    names = ("x_m",) + tuple(
        n for b in range(1, 11) for n in (f"theta{b}_rad", f"contact{b}_force_n")
    )
    cols = track.columns(names)
    beams = row_beams(track, rows, cols)
    at = rows_of(rows, cols["x_m"])
    for i in np.linspace(0, track.n - 1, 40).astype(int):
        r = int(at[i])
        assert beams["theta_left_rad"][i] == cols[f"theta{2 * r + 1}_rad"][i]
        assert beams["theta_right_rad"][i] == cols[f"theta{2 * r + 2}_rad"][i]
        np.testing.assert_array_equal(
            beams["contact_left_force_n"][i], cols[f"contact{2 * r + 1}_force_n"][i]
        )
    assert plot_points(1) == 200 and plot_points(5) > plot_points(2) > plot_points(1)


def test_robot_layer_lays_out_every_rows_beams_and_highlights_the_current_row(
    scene: viser.SceneApi, pushed: dict[str, Any]
) -> None:
    robot = RobotScene(scene, root="/fieldtest")
    rows = result_rows(pushed)
    robot.set_rows(rows)
    assert len(robot.beams) == len(robot.forces) == 10
    for r, row in enumerate(rows):
        beams = row.beams()
        for side in (1, 2):
            hinge = robot.beams[2 * r + side - 1]
            assert hinge.visible
            assert tuple(hinge.position) == pytest.approx((row.hinge_x, beams.centre_y(side), 0.0))
    # A shorter field hides the beams it does not use.
    robot.set_rows(rows[:2])
    assert [h.visible for h in robot.beams] == [True] * 4 + [False] * 6
    assert robot.current_row == 0


def test_the_current_rows_beams_keep_their_colours_and_carry_the_label(
    scene: viser.SceneApi, pushed: dict[str, Any]
) -> None:
    robot = RobotScene(scene)  # the tab's own robot (a ghost is not highlighted)
    rows = result_rows(pushed)
    robot.set_rows(rows)
    robot.set_current_row(2)
    colours = [tuple(p.color) for p in robot.plates]
    for i, colour in enumerate(colours):
        base = BEAM_COLORS[i % 2]
        assert colour == (base if i // 2 == 2 else muted(base))
    assert robot.row_label.visible
    assert tuple(robot.row_label.position)[:2] == pytest.approx((rows[2].hinge_x, 0.0))
    # The ground reaches past the last row.
    assert robot.ground is not None
    lo = robot.ground.position[0] - robot.ground.width / 2
    hi = robot.ground.position[0] + robot.ground.width / 2
    assert lo < rows[0].hinge_x - 0.13 and hi > rows[-1].hinge_x + 0.2
    # One row: no label, the paper's colours.
    robot.set_rows(result_rows({"config": {"beams": {"k1": 0.2, "k2": 0.2}}}))
    assert not robot.row_label.visible
    assert [tuple(p.color) for p in robot.plates[:2]] == list(BEAM_COLORS)


def test_camera_presets_shift_with_the_row_and_the_field_preset_spans_it() -> None:
    pose = CameraPose((0.1, -0.6, 0.3), (0.05, 0.1, 0.1))
    moved = shifted(pose, 0.9)
    assert moved.position == pytest.approx((1.0, -0.6, 0.3))
    assert moved.look_at == pytest.approx((0.95, 0.1, 0.1))
    short, long = field_pose(0.0, 0.45, landscape_y=0.45), field_pose(0.0, 1.8, landscape_y=0.45)
    assert 0.95 < long.look_at[0] < 1.8
    # A longer field is seen from further away, over the same middle.
    assert np.linalg.norm(np.subtract(long.position, long.look_at)) > np.linalg.norm(
        np.subtract(short.position, short.look_at)
    )


def test_a_rows_landscape_is_on_its_own_geometry() -> None:
    rows = config_rows({"field": {"rows": [{"k1": 0.1, "k2": 0.1, "offset_y": 0.02}]}})
    beams = rows[0].landscape_beams()
    assert isinstance(beams, BeamParams)
    assert (beams.hinge_x, beams.offset_y) == (0.0, 0.02)


def test_a_live_field_is_laid_out_from_its_listed_config() -> None:
    # What a live tab has: the service's listing row; its field where the source lists it.
    listed = {"id": "r", "k1": 0.2, "k2": 0.2, "field": FIELD}
    rows = result_rows({"config": live_config(listed)})
    assert [r.hinge_x for r in rows] == [
        r.hinge_x for r in field_rows(RunConfig().replace(field=FIELD))
    ]
    assert all(r.estimate is None and r.plan is None for r in rows)
    # Without it (or without a listing row at all): the paper's one row.
    (row,) = result_rows({"config": live_config({"id": "r", "k1": 0.05, "k2": None})})
    assert (row.hinge_x, row.k1, row.k2) == (0.0, 0.05, BeamParams().k2)


def test_comparing_a_field_with_one_row_names_each_runs_rows_and_modes(
    sensed: dict[str, Any],
) -> None:
    one = simulate(RunConfig(strategy="push", time_limit_s=2.0)).to_json()
    md = compare_markdown([("f", sensed), ("p", one)])
    modes = ", ".join(r["mode"] for r in sensed["rows"])
    assert f"| rows: modes | 2: {modes} | 1 |" in md
    assert "rows: modes" not in compare_markdown([("p", one), ("q", one)])
