"""The viewer's landscape slice, isosurfaces, camera presets and run comparison, read from the
viewer page (viser's client-side scene tree and three.js objects; see browser_scene).

The screenshots of docs/viewer.md are taken here on every run (into the test output); with
``BEAMSENSE_REDRAW_DOCS=1`` (``make screenshots``) they are also copied to ``docs/viewer/*.png``,
so an ordinary run of the suite leaves the tree as it was.
"""

from __future__ import annotations

import bisect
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
    Node,
    camera_position,
    dismiss_notifications,
    number_input,
    pause,
    read_nodes,
    seek,
    wait_scene,
)
from playwright.sync_api import BrowserContext, Page, expect
from test_viewer import hold, scene_now, stored_result, submit, wait_body_at

from tests.live_service import REPO, LiveService, wait_for

pytestmark = pytest.mark.browser

DOCS = REPO / "docs" / "viewer"
SLICE_HALF_M = 0.13  # the slice map spans [-HALF, HALF] over [-90, 90] deg (slice_layer.HALF)
RUN_DONE_S = 120
Screenshot = Callable[..., Path]


@pytest.fixture(scope="module")
def runs(service: LiveService) -> dict[str, str]:
    """Two finished runs: force feedback rolling through stiff beams (its plan and estimate give
    the slice a path and the time slider its moments), and a push through soft ones."""
    ids = {
        "ff": submit(
            service,
            strategy="force_feedback",
            control={"tracker": "eq7"},
            beams={"k1": 0.2, "k2": 0.2},
        ),
        "push": submit(service, strategy="push", beams={"k1": 0.05, "k2": 0.05}, time_limit_s=8),
    }
    for run_id in ids.values():
        wait_for(
            lambda r=run_id: service.run_status(r)["status"] == "succeeded",
            RUN_DONE_S,
            what=f"run {run_id}",
        )
    return ids


def docs_shot(page: Page, screenshot: Screenshot, name: str) -> None:
    """A screenshot for docs/viewer.md, also kept with the test's output (viser's toasts, such
    as its software-rendering warning, hidden)."""
    dismiss_notifications(page)
    page.add_style_tag(content=".mantine-Notifications-root { display: none !important; }")
    time.sleep(1.0)  # a frame or two with the last pose and camera
    shot = screenshot(page, name)
    if os.environ.get("BEAMSENSE_REDRAW_DOCS") == "1":
        DOCS.mkdir(parents=True, exist_ok=True)
        shutil.copy(shot, DOCS / f"{name}.png")


def open_viewer(page: Page, service: LiveService, *run_ids: str) -> Page:
    """The viewer at ``/viewer?run=A[&run=B]`` (the API's redirect), its scene drawn."""
    page.goto(service.url + "/viewer?" + "&".join(f"run={r}" for r in run_ids))
    expect(page.locator("code", has_text=run_ids[0]).first).to_be_visible(timeout=30_000)
    wait_scene(page)
    return page


def nodes(page: Page, *names: str) -> dict[str, Node]:
    found = read_nodes(page, *names)
    for name, node in found.items():
        assert node is not None, f"{name} missing from the page's scene"
    return {n: v for n, v in found.items() if v is not None}


def seek_and_wait(page: Page, series: dict[str, list[Any]], t_s: float) -> None:
    """Seek (typing into the panel) and wait for the body there. Typed once more if the page
    has not moved the body after a while: a busy software-rendered page re-rendering the panel
    (a mesh or a texture just arrived) can drop the typed value."""
    for attempt in (1, 2):
        seek(page, t_s)
        try:
            wait_body_at(page, series, t_s)
            return
        except AssertionError:
            if attempt == 2:
                raise


def slice_title(page: Page) -> str:
    return nodes(page, "/slice/title")["/slice/title"].text or ""


def marker_uv(page: Page) -> tuple[float, float]:
    """The slice's state marker in the map's frame (m): roll along u, pitch along v."""
    position = nodes(page, "/slice/now")["/slice/now"].position
    assert position is not None
    return position[0], position[1]


def expected_uv(series: dict[str, list[Any]], t_s: float) -> tuple[float, float]:
    i = max(bisect.bisect_right(series["t_s"], t_s + 1e-9) - 1, 0)
    scale = SLICE_HALF_M / (math.pi / 2)
    return series["roll_rad"][i] * scale, series["pitch_rad"][i] * scale


def test_slice_follows_playback_and_its_slider_isosurfaces_and_camera_presets(
    page: Page, service: LiveService, runs: dict[str, str], screenshot: Screenshot
) -> None:
    result = stored_result(service, runs["ff"])
    series = result["series"]
    viewer = open_viewer(page, service, runs["ff"])
    wait_for(lambda: slice_title(viewer).startswith("E - E_start"), 60, what="the slice")
    scene = nodes(viewer, "/slice/heatmap", "/slice/colorbar", "/slice/basin_pitch")
    assert all(n.visible for n in scene.values())

    # Paused at control start (the body still level), the marker sits at the run's roll and
    # pitch then.
    hold(viewer)
    control_start = result["extras"]["control_start_s"]
    seek_and_wait(viewer, series, control_start)
    start_uv = expected_uv(series, control_start)
    wait_for(
        lambda: max(abs(a - b) for a, b in zip(marker_uv(viewer), start_uv, strict=True)) < 2e-3,
        30,
        what="the slice marker at the run's state",
    )
    title_before = slice_title(viewer)
    image_before = nodes(viewer, "/slice/heatmap")["/slice/heatmap"].image_hash

    # Playing on, the marker rolls with the body towards the roll basin (negative roll: left on
    # the map; the body turns in place first), and as X advances the slice follows it (another
    # X, another map).
    viewer.get_by_role("button", name="Play").click()
    wait_for(lambda: marker_uv(viewer)[0] < -0.03, 60, what="the marker to roll with the body")
    wait_for(
        lambda: (
            slice_title(viewer) != title_before
            and nodes(viewer, "/slice/heatmap")["/slice/heatmap"].image_hash != image_before
        ),
        60,
        what="the slice to follow the body's X",
    )

    # The X slider pins the slice: its title names the X, and each X draws another map.
    hashes = set()
    for x in (-0.1, 0.06):
        box = number_input(viewer, "Slice X (m)")
        box.fill(f"{x:.3f}")
        box.press("Enter")
        wait_for(
            lambda x=x: f"X = {x:+.3f} m (slider)" in slice_title(viewer),
            30,
            what=f"the slice at X = {x}",
        )
        hashes.add(nodes(viewer, "/slice/heatmap")["/slice/heatmap"].image_hash)
    assert len(hashes) == 2
    before = camera_position(viewer) or (0.0, 0.0, 0.0)
    viewer.get_by_role("button", name="Slice", exact=True).click()
    wait_for(
        lambda: math.dist(camera_position(viewer) or before, before) > 0.05,
        30,
        what="the slice camera",
    )
    docs_shot(viewer, screenshot, "slice")

    # The isosurfaces are drawn.
    surfaces = ("/landscape/iso0", "/landscape/iso1", "/landscape/iso2")
    assert all(n and n.visible for n in read_nodes(viewer, *surfaces).values())

    # Each preset moves the camera; "Follow" puts it at a fixed offset from the body (behind
    # and to the right, app.viewer.camera.FOLLOW_OFFSET).
    pause(viewer)
    seen = {}
    for preset in ("Side", "Top", "Overview", "Landscape"):
        before = camera_position(viewer)
        viewer.get_by_role("button", name=preset, exact=True).click()
        wait_for(
            lambda b=before: (
                (c := camera_position(viewer)) is not None and math.dist(c, b or (0, 0, 0)) > 0.05
            ),
            30,
            what=f"the {preset} camera",
        )
        seen[preset] = camera_position(viewer)
    assert seen["Top"] is not None and seen["Top"][2] > 0.6  # looking down from above
    assert seen["Side"] is not None and seen["Side"][2] < 0.2  # level with the body
    docs_shot(viewer, screenshot, "isosurfaces")
    viewer.get_by_role("button", name="Follow", exact=True).click()

    def following() -> bool:
        camera, body = camera_position(viewer), scene_now(viewer).body
        offset = [c - b for c, b in zip(camera or (0, 0, 0), body, strict=True)]
        return camera is not None and offset == pytest.approx((0.06, -0.42, 0.16), abs=2e-3)

    wait_for(following, 30, what="the camera to follow the body")


def test_two_runs_compared_from_the_page_follow_their_own_results(
    context: BrowserContext,
    page: Page,
    service: LiveService,
    runs: dict[str, str],
    screenshot: Screenshot,
) -> None:
    page.goto(service.url + "/")
    page.wait_for_selector("body[data-ready=true]")
    for run_id in (runs["ff"], runs["push"]):
        row = page.locator(f'#runs-table tr[data-run-id="{run_id}"]')
        expect(row).to_have_attribute("data-status", "succeeded", timeout=30_000)
        row.locator("input.compare-pick").check()
        expect(row.locator("a.export-csv")).to_have_attribute(
            "href", f"/api/runs/{run_id}/series.csv"
        )
    with context.expect_page() as new_tab:
        page.get_by_role("button", name="compare 2 runs in 3D").click()
    viewer = new_tab.value
    viewer.wait_for_load_state()
    assert re.search(rf"run={runs['ff']}&run={runs['push']}", viewer.url), viewer.url
    wait_scene(viewer)
    wait_for(
        lambda: (g := read_nodes(viewer, "/ghost1/body")["/ghost1/body"]) is not None and g.visible,
        30,
        what="the compared run's ghost",
    )
    # The summary is a table of both runs.
    for run_id in runs.values():
        expect(viewer.locator("th code", has_text=run_id).first).to_be_visible(timeout=30_000)

    ff = stored_result(service, runs["ff"])["series"]
    push = stored_result(service, runs["push"])["series"]
    hold(viewer)
    for t_s in (2.0, 5.0):
        seek_and_wait(viewer, ff, t_s)
        i = max(bisect.bisect_right(push["t_s"], t_s + 1e-9) - 1, 0)
        near = push["x_m"][max(i - 1, 0) : i + 2]
        wait_for(
            lambda near=near: any(
                abs((nodes(viewer, "/ghost1/body")["/ghost1/body"].position or (0.0,))[0] - x)
                < 1e-4
                for x in near
            ),
            30,
            what=f"the ghost at the push run's x at t = {t_s} s",
        )
    body = scene_now(viewer).body[0]
    ghost = nodes(viewer, "/ghost1/body")["/ghost1/body"].position
    assert ghost is not None and abs(body - ghost[0]) > 1e-3, "the two bodies stand together"
    docs_shot(viewer, screenshot, "compare")
