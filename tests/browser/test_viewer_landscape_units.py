"""The viewer's landscape slice, isosurfaces, moments, comparison table and camera presets as
pure functions (no browser), against answers known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.viewer.camera import FOLLOW_OFFSET, follow_pose, presets
from app.viewer.isosurface import iso_levels, isosurfaces
from app.viewer.landscape_slice import (
    RAMP,
    basins,
    heat_image,
    relative_volume,
    slice_images,
)
from app.viewer.moments import run_moments
from app.viewer.plots import common_time, with_verticals
from app.viewer.slice_layer import HALF, slice_point
from app.viewer.summary import compare_markdown, export_links

X = np.linspace(-0.12, 0.12, 25)
A = np.radians(np.arange(-90, 91, 6.0))
B = np.radians(np.arange(-90, 91, 6.0))


def bowl(centre: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """E = |q - centre|^2 on the (X, alpha, beta) grid, X scaled to the angles' range, J."""
    x, a, b = np.meshgrid(X / 0.12 * (math.pi / 2), A, B, indexing="ij")
    cx = centre[0] / 0.12 * (math.pi / 2)
    return (x - cx) ** 2 + (a - centre[1]) ** 2 + (b - centre[2]) ** 2


def volume_of(energy: np.ndarray, start: tuple[float, float, float] = (-0.12, 0.0, 0.0)):
    return relative_volume(
        x=X, alpha=A, beta=B, energy_j=energy, start=start, k1=0.2, k2=0.2, label="true"
    )


def test_relative_volume_is_zero_at_the_start_and_in_millijoules() -> None:
    energy = bowl()
    volume = volume_of(energy, start=(-0.13, 0.01, 0.0))  # clamped onto the grid's first X
    assert volume.reference == pytest.approx((-0.12, 0.0, 0.0))
    assert volume.energy_mj[0, len(A) // 2, len(B) // 2] == 0.0
    np.testing.assert_allclose(volume.energy_mj, (energy - energy[0, 15, 15]) * 1e3)
    lo, hi = volume.colour_range_mj
    assert lo == pytest.approx(volume.energy_mj.min()) and lo < 0  # the bowl's bottom is lower
    assert hi == pytest.approx(np.quantile(volume.energy_mj, 0.9))
    with pytest.raises(ValueError, match="shape"):
        relative_volume(
            x=X, alpha=A, beta=B, energy_j=energy[1:], start=(0, 0, 0), k1=0, k2=0, label=""
        )


def test_heat_image_puts_roll_left_to_right_and_pitch_bottom_to_top() -> None:
    a, b = np.meshgrid(A, B, indexing="ij")
    by_roll = heat_image(a, (A[0], A[-1]))
    by_pitch = heat_image(b, (B[0], B[-1]))
    assert by_roll.shape == (len(B), len(A), 3) and by_roll.dtype == np.uint8
    assert (by_roll[:, 0] == RAMP[0]).all() and (by_roll[:, -1] == RAMP[-1]).all()
    assert (by_pitch[-1] == RAMP[0]).all() and (by_pitch[0] == RAMP[-1]).all()
    images = slice_images(volume_of(bowl()))
    assert images.shape == (len(X), len(B), len(A), 3)


def test_basins_find_the_lowest_pitch_and_roll_states() -> None:
    a, b = np.meshgrid(A, B, indexing="ij")
    # A pitch well at (0, 12 deg) and a deeper roll well at (-36 deg, 0), as the landscape has
    # them past the beams.
    well = lambda a0, b0, depth: -depth * np.exp(-((a - a0) ** 2 + (b - b0) ** 2) / 0.02)  # noqa: E731
    energy = 50 + well(0.0, math.radians(12), 30) + well(math.radians(-36), 0.0, 40)
    found = {basin.name: basin for basin in basins(A, B, energy)}
    assert math.degrees(found["pitch"].alpha) == pytest.approx(0.0)
    assert math.degrees(found["pitch"].beta) == pytest.approx(12.0)
    assert math.degrees(found["roll"].alpha) == pytest.approx(-36.0)
    assert found["roll"].energy_mj == pytest.approx(10.0, abs=0.5)
    nothing_rolled = basins(A[np.abs(A) < 0.5], B, energy[np.abs(A) < 0.5])
    assert [basin.name for basin in nothing_rolled] == ["pitch"]


def test_isosurfaces_of_a_bowl_are_spheres_closed_at_the_box() -> None:
    volume = volume_of(bowl(), start=(0.0, 0.0, 0.0))  # relative to the bowl's bottom
    levels = iso_levels(volume.energy_mj, (0.05, 0.6))
    assert levels[0] < levels[1]
    assert np.mean(volume.energy_mj < levels[0]) == pytest.approx(0.05, abs=0.01)
    surfaces = isosurfaces(volume, fractions=(0.05, 0.6), stride=1)
    assert len(surfaces) == 2
    small = surfaces[0]
    q = small.vertices / np.array([0.12 / (math.pi / 2), 1.0, 1.0])  # back to the bowl's units
    radius = np.linalg.norm(q, axis=1)
    assert radius == pytest.approx(math.sqrt(small.level_mj / 1e3), rel=0.05)
    assert small.faces.max() < len(small.vertices)
    # The larger one (a sphere wider than the box) closes on the box's faces, inside the grid.
    big = surfaces[1].vertices
    lo, hi = np.array([X[0], A[0], B[0]]), np.array([X[-1], A[-1], B[-1]])
    assert (big >= lo - 1e-9).all() and (big <= hi + 1e-9).all()
    assert np.isclose(big[:, 1], A[-1]).any() and np.isclose(big[:, 1], A[0]).any()
    with pytest.raises(ValueError, match="stride"):
        isosurfaces(volume, stride=0)


def test_slice_points_span_the_map() -> None:
    corners = slice_point(np.array([-math.pi / 2, math.pi / 2]), np.array([0.0, math.pi / 2]))
    assert corners[:, :2] == pytest.approx(np.array([[-HALF, 0.0], [HALF, HALF]]))
    assert (corners[:, 2] > 0).all()  # in front of the map


def test_moments_in_time_order_and_missing_ones_left_out() -> None:
    result = {
        "summary": {"first_contact_s": 1.4},
        "estimate": {"estimated_at_s": 1.5},
        "extras": {"control_start_s": 1.7},
    }
    assert [(m.label, m.t_s) for m in run_moments(result)] == [
        ("first contact", 1.4),
        ("estimate", 1.5),
        ("control start", 1.7),
    ]
    assert [m.label for m in run_moments({"summary": {"first_contact_s": None}})] == []
    assert run_moments(None) == ()


def test_vertical_lines_for_each_moment_and_the_cursor() -> None:
    t = np.linspace(0.0, 1.0, 11)
    x, curve, first, cursor = with_verticals(t, (t * 2,), (0.25, 0.75))
    assert len(x) == len(t) + 6 and np.all(np.diff(x) >= 0)
    for line, at in ((first, 0.25), (cursor, 0.75)):
        spike = np.flatnonzero(line == 2.0)
        assert len(spike) == 1 and x[spike[0]] == at
        assert np.count_nonzero(line != -1.0) == 1
    assert curve == pytest.approx(2 * x)  # the inserted samples lie on the curve


def test_compared_runs_share_one_time_grid_to_the_longest_end() -> None:
    one = np.linspace(0.0, 3.0, 1000)
    assert len(common_time([one], 200)) <= 200
    both = common_time([one, np.linspace(0.0, 5.0, 10)], 50)
    assert both[0] == 0.0 and both[-1] == 5.0 and len(both) == 50


def test_comparison_table_and_export_links() -> None:
    a = {"config": {"strategy": "push", "beams": {"k1": 0.2}}, "energy": {"total_mj": 12.5}}
    b = {"config": {"strategy": "avoid"}, "estimate": {"k1": 0.19}, "outcome": "traversed"}
    md = compare_markdown([("r1", a), ("r2", b)])
    lines = md.splitlines()
    assert lines[0] == "| | A `r1` | B `r2` |"
    assert "| strategy | push | avoid |" in lines
    assert "| energy (mJ) | 12.5 | - |" in lines
    assert "| k1 true / est. | 0.2 / - | - / 0.19 |" in lines
    links = export_links("r1", "http://127.0.0.1:8000/")
    assert "[CSV](http://127.0.0.1:8000/api/runs/r1/series.csv)" in links
    assert "[NPZ](http://127.0.0.1:8000/api/runs/r1/series.npz)" in links
    assert "[MJCF](http://127.0.0.1:8000/api/runs/r1/mjcf.zip)" in links
    assert export_links("r1", None) == ""


def test_camera_presets_look_at_what_they_name() -> None:
    landscape, slice_centre = (0.02, 0.45, 0.36), (-0.34, 0.45, 0.36)
    poses = presets(landscape_centre=landscape, slice_centre=slice_centre)
    assert set(poses) == {"overview", "side", "top", "landscape", "slice"}
    top = poses["top"]
    assert top.position[2] - top.look_at[2] > 0.5  # from above, looking down
    view = np.subtract(poses["landscape"].look_at, poses["landscape"].position)
    view /= np.linalg.norm(view)
    assert np.abs(view).max() < 0.9  # no axis of the 3D box seen end-on
    follow = follow_pose((0.1, 0.0, 0.1))
    assert np.subtract(follow.position, follow.look_at) == pytest.approx(FOLLOW_OFFSET)
