"""The viewer's pure pieces (no browser): poses, arrows, tracks, the plot cursor, live frames."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.viewer import track as viewer_track
from app.viewer.kinematics import arrow_points, beam_wxyz, body_wxyz
from app.viewer.landscape_layer import ConfigFrame
from app.viewer.landscape_source import plan_path, run_stiffness
from app.viewer.plots import with_cursor
from app.viewer.runs import RunHub
from app.viewer.summary import result_markdown
from app.viewer.track import Track
from sim.config import BeamsConfig, RunConfig
from sim.result import SERIES_SCALARS, SERIES_VECTORS
from sim.run import simulate


def rotate(q: tuple[float, float, float, float], v: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    u = np.array([x, y, z])
    return v + 2 * np.cross(u, np.cross(u, v) + w * v)


def rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


@pytest.mark.parametrize("roll, pitch", [(0.3, 0.0), (0.0, 0.4), (-0.5, 0.7), (1.2, -0.9)])
def test_body_quaternion_is_rx_then_ry(roll: float, pitch: float) -> None:
    q = body_wxyz(roll, pitch)
    assert sum(c * c for c in q) == pytest.approx(1.0)
    matrix = rx(roll) @ ry(pitch)
    for v in np.eye(3):
        assert rotate(q, v) == pytest.approx(matrix @ v)


def test_positive_pitch_tips_the_nose_down_and_positive_theta_tips_a_beam_forward() -> None:
    nose = rotate(body_wxyz(0.0, 0.3), np.array([0.11, 0.0, 0.0]))
    assert nose[2] < 0
    top = rotate(beam_wxyz(0.3), np.array([0.0, 0.0, 0.155]))
    assert top[0] > 0 and top[2] < 0.155


def test_arrows_start_at_the_contact_point_and_scale_with_force() -> None:
    points = np.array([[0.01, 0.07, 0.1], [np.nan, np.nan, np.nan]])
    forces = np.array([[-0.5, -1.0, 0.2], [np.nan, np.nan, np.nan]])
    segments, kept = arrow_points(points, forces, 0.1)
    assert kept.tolist() == [0]
    assert segments.shape == (1, 2, 3)
    assert segments[0, 0] == pytest.approx(points[0])
    length = np.linalg.norm(segments[0, 1] - segments[0, 0])
    assert length == pytest.approx(0.1 * np.linalg.norm(forces[0]), rel=1e-6)


def test_track_from_series_with_nulls_and_time_lookup() -> None:
    series = {
        "t_s": [0.0, 0.01, 0.02],
        "x_m": [-0.13, -0.1295, -0.129],
        "contact1_point_m": [None, [0.0, 0.07, 0.1], [0.0, 0.07, 0.1]],
        "contact1_force_n": [[None, None, None], [-0.1, -0.2, 0.0], [-0.1, -0.2, 0.0]],
    }
    track = Track.from_series(series)
    assert track.n == 3 and track.duration_s == pytest.approx(0.02)
    assert track.index_at(-1.0) == 0
    assert track.index_at(0.015) == 1
    assert track.index_at(9.0) == 2
    first, second = track.sample(0), track.sample(1)
    assert first is not None and second is not None
    assert np.isnan(first.contact_points[0]).all()
    assert second.contact_forces[0] == pytest.approx([-0.1, -0.2, 0.0])
    assert np.isnan(second.roll)  # a series the result lacks reads as NaN


def test_track_keeps_a_subset_of_the_results_series_under_their_names() -> None:
    # The viewer stores only what it draws; a renamed result series would read as NaN silently.
    assert set(viewer_track.SCALARS) <= set(SERIES_SCALARS)
    assert set(viewer_track.VECTORS) <= set(SERIES_VECTORS)


def test_live_frames_grow_a_track_and_a_restart_replaces_it() -> None:
    class NoStore:
        def list_runs(self, limit: int) -> list[dict]:
            return []

        def load_result(self, run_id: str) -> None:
            return None

    hub = RunHub(NoStore())
    for i in range(2000):
        hub.publish_frame("r", {"t_s": i * 0.01, "x_m": -0.13 + i * 5e-4, "contact1_point_m": None})
    track = hub.live("r")
    assert track is not None and track.n == 2000
    assert track.sample(1999).position[0] == pytest.approx(-0.13 + 1999 * 5e-4)
    hub.publish_frame("r", {"t_s": 0.0, "x_m": -0.13})  # a re-run attempt starts again at t = 0
    restarted = hub.live("r")
    assert restarted is not track and restarted.n == 1


def test_plot_cursor_is_a_vertical_line_on_its_own_scale() -> None:
    t = np.linspace(0.0, 1.0, 11)
    y = t**2
    x, curve, cursor = with_cursor(t, (y,), 0.45)
    assert len(x) == len(curve) == len(cursor) == len(t) + 3
    assert np.all(np.diff(x) >= 0)  # uPlot needs ascending x
    at = np.flatnonzero(x == 0.45)
    assert len(at) == 3
    assert cursor[at].tolist() == [-1.0, 2.0, -1.0]  # below, above, below the [0, 1] scale
    assert np.all(cursor[np.setdiff1d(np.arange(len(x)), at)] == -1.0)
    assert curve[at] == pytest.approx(np.interp(0.45, t, y))
    assert np.isfinite(np.concatenate([x, curve, cursor])).all()  # NaN breaks uPlot's ranges


def test_config_frame_maps_the_landscape_box_to_a_cube() -> None:
    frame = ConfigFrame(half_size=0.1)
    corners = frame.to_scene(
        np.array([[-0.12, -math.pi / 2, -math.pi / 2], [0.12, math.pi / 2, 0]])
    )
    assert corners[0] == pytest.approx([-0.1, -0.1, -0.1])
    assert corners[1] == pytest.approx([0.1, 0.1, 0.0], abs=1e-7)


def test_stiffness_prefers_the_estimate_and_plan_paths_parse() -> None:
    result = {"config": {"beams": {"k1": 0.2, "k2": 0.3}}, "estimate": None}
    assert run_stiffness(result) == (0.2, 0.3, "true")
    result["estimate"] = {"k1": 0.21, "k2": 0.29}
    assert run_stiffness(result) == (0.21, 0.29, "estimated")
    planned = {"x_m": [-0.1, 0.0], "alpha_deg": [0.0, 90.0], "beta_deg": [-45.0, 0.0]}
    rows = plan_path({"plan": {"path": planned}})
    assert rows is not None
    expected = [[-0.1, 0.0, -math.pi / 4], [0.0, math.pi / 2, 0.0]]
    np.testing.assert_allclose(rows, expected, atol=1e-12)
    assert plan_path({"plan": None}) is None
    assert plan_path({}) is None


def test_summary_shows_the_energy_by_actuator_and_by_phase() -> None:
    result = simulate(
        RunConfig(strategy="push", beams=BeamsConfig(k1=0.01, k2=0.01), time_limit_s=2.0)
    ).to_json()
    md = result_markdown("r1", result)
    phases = result["energy"]["by_phase_mj"]
    assert f"approach {phases['approach']:.3g}" in md
    assert f"traversal {phases['traversal']:.3g}" in md
    assert "**Energy:**" in md and "**Outcome:** stuck" in md
