"""A field of beams, end to end: submitted from the page's run form, listed with its rows, opened
in 3D. Every assertion on the viewer reads the scene from the viewer page (three.js objects and
viser's client-side scene tree; see browser_scene): all ten beams where the run laid them out,
the force arrows of the beams in contact, and the row being crossed (its beams, its label, its
landscape) following playback.

With ``BEAMSENSE_REDRAW_DOCS=1`` (``make screenshots``) the field's screenshot is also copied to
``docs/viewer/field.png``.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from browser_scene import (
    camera_position,
    dismiss_notifications,
    number_input,
    read_arrows,
    read_nodes,
    wait_scene,
)
from playwright.sync_api import BrowserContext, Page, expect
from test_viewer import hold, open_3d_view, scene_now, stored_result
from test_viewer_landscape import seek_and_wait

from app.viewer.landscape_layer import ConfigFrame
from app.viewer.robot_scene import BEAM_COLORS, muted
from planner.params import BeamParams
from tests.live_service import REPO, LiveService, wait_for

pytestmark = pytest.mark.browser

DOCS = REPO / "docs" / "viewer"
BEAM_PLATE = (0.01, 0.04, 0.155)  # h (along X), w (along Y), L
RUN_DONE_MS = 120_000
Screenshot = Callable[..., Path]


def hardest_push(series: dict[str, list[Any]], beams: tuple[int, ...]) -> tuple[int, int]:
    """(sample index, beam) where one of ``beams`` pushes hardest on the body."""
    best = (0.0, 0, beams[0])
    for beam in beams:
        for i, f in enumerate(series[f"contact{beam}_force_n"]):
            if f is not None and None not in f:
                best = max(best, (math.hypot(*f), i, beam))
    assert best[0] > 0, f"the run never touched beams {beams}"
    return best[1], best[2]


def in_contact(series: dict[str, list[Any]], i: int, n_beams: int) -> set[int]:
    """The beams touching the body at sample ``i``."""
    return {
        b
        for b in range(1, n_beams + 1)
        if (f := series[f"contact{b}_force_n"][i]) is not None
        and None not in f
        and math.hypot(*f) > 0
    }


def check_row_shown(viewer: Page, rows: list[dict[str, Any]], r: int) -> None:
    """The page shows row ``r`` as the one being crossed: its label, its beams in their
    colours and the others muted, the landscape box and slice beside its hinges and titled
    with it."""
    row = rows[r]
    names = ("/robot/row_label", "/landscape", "/slice/title", "/landscape/title")
    plates = tuple(f"/robot/beam{b}/plate" for b in range(1, 2 * len(rows) + 1))

    def shown() -> bool:
        found = read_nodes(viewer, *names, *plates)
        label, box = found["/robot/row_label"], found["/landscape"]
        if label is None or box is None or box.position is None:
            return False
        return (label.text or "").startswith(f"row {r + 1} of {len(rows)}") and abs(
            box.position[0] - (ConfigFrame().origin[0] + row["hinge_x_m"])
        ) < 1e-6

    wait_for(shown, 30, what=f"row {r + 1} shown as the one being crossed")
    found = read_nodes(viewer, *names, *plates)
    label = found["/robot/row_label"]
    assert label is not None and label.visible  # (a label is HTML: no pose in the page's tree)
    assert f"k = {row['k1']:.3g}, {row['k2']:.3g}" in (label.text or "")
    for i, name in enumerate(plates):
        node = found[name]
        assert node is not None and node.color is not None
        base = BEAM_COLORS[i % 2]
        assert node.color == (base if i // 2 == r else muted(base)), name
    # The landscape is the row's (built for its k, titled with it), once it has been computed.
    wait_for(
        lambda: (
            f"row {r + 1} true" in (read_nodes(viewer, "/slice/title")["/slice/title"].text or "")
        ),
        60,
        what=f"the slice of row {r + 1}'s landscape",
    )
    title = read_nodes(viewer, "/landscape/title")["/landscape/title"]
    assert title is not None and f"row {r + 1} true k = {row['k1']:.3g}" in (title.text or "")
    slice_root = read_nodes(viewer, "/slice")["/slice"]
    assert slice_root is not None and slice_root.position is not None
    assert slice_root.position[0] == pytest.approx(-0.34 + row["hinge_x_m"])


def check_arrows_at(viewer: Page, series: dict[str, list[Any]], i: int, n_beams: int) -> None:
    """At sample ``i``, exactly the beams in contact have their arrow drawn, from the contact
    point, as long as the force at the panel's force scale."""
    touching = in_contact(series, i, n_beams)
    assert touching
    names = tuple(f"/robot/force{b}" for b in range(1, n_beams + 1))
    scale = float(number_input(viewer, "Force scale (m/N)").input_value())
    arrows = read_arrows(viewer, *names)
    for b, name in enumerate(names, start=1):
        arrow = arrows[name]
        assert arrow is not None, f"{name} missing from the page's scene"
        drawn = arrow.visible and arrow.length > 1e-4
        assert drawn == (b in touching), f"{name}: drawn {drawn}, in contact {b in touching}"
        if drawn:
            force = math.hypot(*series[f"contact{b}_force_n"][i])
            assert arrow.length == pytest.approx(scale * force, rel=0.05)
            assert arrow.start == pytest.approx(series[f"contact{b}_point_m"][i], abs=1e-5)


def test_a_field_from_the_form_is_listed_with_its_rows_and_drawn_row_by_row(
    context: BrowserContext, page: Page, service: LiveService, screenshot: Screenshot
) -> None:
    # The page's form: five drawn rows, pushed through.
    page.goto(service.url + "/")
    page.wait_for_selector("body[data-ready=true]")
    page.select_option("#f-strategy", "push")
    page.fill("#f-field-count", "5")
    page.fill("#f-field-seed", "1")
    page.click("#run-submit")
    expect(page.locator("#run-message")).to_have_class(re.compile(r"\bok\b"))
    run_id = page.locator("#run-message").get_attribute("data-run-id")
    assert run_id
    row = page.locator(f'#runs-table tr[data-run-id="{run_id}"]')
    expect(row).to_have_attribute("data-status", "succeeded", timeout=RUN_DONE_MS)
    result = stored_result(service, run_id)
    rows, series = result["rows"], result["series"]
    assert result["config"]["field"]["count"] == 5 and len(rows) == 5
    modes = ", ".join(m or "–" for m in result["summary"]["row_modes"])
    expect(row.locator("td.rows")).to_have_text(f"5 rows: {modes}")
    screenshot(page, "runs", full_page=True)

    viewer = open_3d_view(context, page, service.url, run_id)
    scene = wait_scene(viewer)
    # Every row's beams, at its hinges and lateral offset, with the true plate size.
    hinges = read_nodes(viewer, *(f"/robot/beam{b}" for b in range(1, 11)))
    for r, data in enumerate(rows):
        beams = BeamParams(gap=data["gap_m"], offset_y=data["offset_y_m"])
        for side in (1, 2):
            node = hinges[f"/robot/beam{2 * r + side}"]
            assert node is not None and node.visible and node.position is not None
            expected = (data["hinge_x_m"], beams.centre_y(side), 0.0)
            assert node.position == pytest.approx(expected, abs=1e-6)
    assert "/robot/beam11" not in scene.names
    plates = read_nodes(viewer, *(f"/robot/beam{b}/plate" for b in range(1, 11)))
    assert all(p is not None and p.visible for p in plates.values())
    # The time slider and plots mark when the body reaches each row; the summary lists the rows.
    moments = viewer.get_by_text(re.compile(r"row 5 \d+\.\d\d s"))
    expect(moments.first).to_be_visible(timeout=30_000)
    expect(viewer.get_by_text("Field: 5 rows").first).to_be_attached()

    # Paused at row 3's hardest push: its beams drawn as the ones being crossed, its
    # landscape beside it, and the arrows exactly of the beams in contact.
    hold(viewer)
    i, beam = hardest_push(series, (5, 6))
    seek_and_wait(viewer, series, series["t_s"][i])
    check_row_shown(viewer, rows, 2)
    check_arrows_at(viewer, series, i, 10)
    assert scene_now(viewer).body[0] == pytest.approx(series["x_m"][i], abs=1e-4)
    dismiss_notifications(viewer)
    screenshot(viewer, "row3")

    # Back to the first row, and on to the last: the highlight and the landscape follow.
    i, _ = hardest_push(series, (1, 2))
    seek_and_wait(viewer, series, series["t_s"][i])
    check_row_shown(viewer, rows, 0)
    check_arrows_at(viewer, series, i, 10)
    i, _ = hardest_push(series, (9, 10))
    seek_and_wait(viewer, series, series["t_s"][i])
    check_row_shown(viewer, rows, 4)
    check_arrows_at(viewer, series, i, 10)
    screenshot(viewer, "row5")

    # The Field preset frames every row: the camera stands back, just past the field's middle.
    viewer.get_by_role("button", name="Field").click()
    first, last = rows[0]["hinge_x_m"], rows[-1]["hinge_x_m"]

    def framed() -> bool:
        camera = camera_position(viewer)
        middle = (first + last) / 2 + 0.05
        return camera is not None and middle < camera[0] < last

    wait_for(framed, 30, what="the camera over the field")
    camera = camera_position(viewer)
    assert camera is not None and camera[1] < -(last - first) / 2  # far back enough to see it all
    dismiss_notifications(viewer)
    viewer.add_style_tag(content=".mantine-Notifications-root { display: none !important; }")
    time.sleep(1.0)  # a frame or two with the new camera
    shot = screenshot(viewer, "field")
    if os.environ.get("BEAMSENSE_REDRAW_DOCS") == "1":
        DOCS.mkdir(parents=True, exist_ok=True)
        shutil.copy(shot, DOCS / "field.png")
