"""The 3D viewer, opened from the page's "3D view" link. Every assertion reads the scene from the
viewer page (three.js objects and viser's client-side scene tree; see browser_scene), never the
server's Python state."""

from __future__ import annotations

import bisect
import math
import re
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from browser_scene import (
    Scene,
    dismiss_notifications,
    number_input,
    pause,
    read_scene,
    seek,
    wait_scene,
)
from playwright.sync_api import BrowserContext, Page, expect

from tests.live_service import LiveService, wait_for

pytestmark = pytest.mark.browser

BODY_SEMI_AXES = (0.11, 0.08, 0.03)
BEAM_PLATE = (0.01, 0.04, 0.155)  # h (along X), w (along Y), L
RUN_DONE_S = 120
Series = dict[str, list[Any]]  # a result's time series by name
Screenshot = Callable[..., Path]


def submit(service: LiveService, **config: Any) -> str:
    with service.client() as api:
        reply = api.post("/api/runs", json=config)
    assert reply.status_code == 202, reply.text
    return reply.json()["id"]


def finished_run(service: LiveService, **config: Any) -> str:
    """Submit a run and wait until it has succeeded; returns its id."""
    run_id = submit(service, **config)
    wait_for(
        lambda: service.run_status(run_id)["status"] == "succeeded", RUN_DONE_S, what="the run"
    )
    return run_id


def open_3d_view(context: BrowserContext, page: Page, url: str, run_id: str) -> Page:
    """Click the run's "3D view" link on the page; returns the viewer tab."""
    page.goto(url + "/")
    row = page.locator(f'#runs-table tr[data-run-id="{run_id}"]')
    expect(row).to_be_visible()
    with context.expect_page() as new_tab:
        row.locator("a.view-link").click()
    viewer = new_tab.value
    viewer.wait_for_load_state()
    assert re.search(rf"[?&]run={run_id}\b", viewer.url), viewer.url
    # The tab opened that run (read from the page URL's query): its panel names it.
    expect(viewer.locator("code", has_text=run_id).first).to_be_visible(timeout=30_000)
    return viewer


def scene_now(viewer: Page, *, front: bool = False) -> Scene:
    """The scene as the page draws it now. With several tabs, ``front`` first shows this tab:
    a hidden tab gets no animation frames, so its three.js poses wait for its return."""
    if front:
        viewer.bring_to_front()
        time.sleep(0.5)
    scene = read_scene(viewer)
    assert scene is not None
    return scene


def settled_x(viewer: Page, timeout_s: float = 30, *, front: bool = False) -> float:
    """The body's x once the page has applied everything sent so far (two equal reads 1 s apart);
    a busy software-rendered page can apply a backlog of updates after a click."""
    last = [scene_now(viewer, front=front).body[0]]

    def steady() -> bool:
        time.sleep(1.0)
        x = scene_now(viewer, front=front).body[0]
        same = x == last[0]
        last[0] = x
        return same

    wait_for(steady, timeout_s, interval_s=0.0, what="the paused body to settle")
    return last[0]


def wait_body_at(viewer: Page, series: Series, t_s: float, *, front: bool = False) -> float:
    """Wait until the page draws the body where the run has it at ``t_s`` (the sample there, or
    a neighbour: the panel's time has 10 ms steps); returns the body's x. What the page drew
    before a seek reached it never passes for the seek's pose."""
    i = max(bisect.bisect_right(series["t_s"], t_s + 1e-9) - 1, 0)
    near = series["x_m"][max(i - 1, 0) : i + 2]
    seen: list[float] = []

    def there() -> bool:
        seen.append(scene_now(viewer, front=front).body[0])
        return any(abs(seen[-1] - x) < 1e-4 for x in near)

    wait_for(there, 30, what=f"the body at x = {series['x_m'][i]:.4f} m (t = {t_s} s)")
    return seen[-1]


def hold(viewer: Page) -> None:
    """Pause the tab and wait until its body stands still. Play and Pause are one button, and a
    busy page relabels it late: pressed just as playback ends on its own, "Pause" plays the run
    again from its start, and the body then stands still only at the end, paused all the same."""
    pause(viewer)
    settled_x(viewer, front=True)


def settled_scene(viewer: Page) -> Scene:
    settled_x(viewer)
    return scene_now(viewer)


def assert_true_geometry(scene: Scene) -> None:
    for name in ("/robot/body", "/robot/beam1", "/robot/beam2", "/robot/force1", "/robot/force2"):
        assert name in scene.names, f"{name} missing from the page's scene"
    assert scene.shell_extent is not None
    # The ellipsoid's extents in the body frame are its diameters (an icosphere's vertices lie
    # on the surface, so the mesh is a hair inside the ellipsoid).
    for got, semi in zip(scene.shell_extent, BODY_SEMI_AXES, strict=True):
        assert got == pytest.approx(2 * semi, rel=0.03)
    for plate in scene.plate_extents:
        assert plate is not None
        assert plate == pytest.approx(BEAM_PLATE, rel=1e-3)


def stored_result(service: LiveService, run_id: str) -> dict[str, Any]:
    """The run's result JSON, as the page's JSON link downloads it."""
    with service.client() as api:
        reply = api.get(f"/api/runs/{run_id}/result")
    reply.raise_for_status()
    return reply.json()


def contact_instant(result: dict[str, Any]) -> tuple[int, int]:
    """(sample index, beam) where a beam pushes hardest on the body."""
    best = (0.0, 0, 1)
    for beam in (1, 2):
        for i, f in enumerate(result["series"][f"contact{beam}_force_n"]):
            if f is not None and None not in f:
                best = max(best, (math.hypot(*f), i, beam))
    assert best[0] > 0, "the run never touched a beam"
    return best[1], best[2]


def test_3d_view_shows_body_beams_arrows_and_playback_moves_the_body(
    context: BrowserContext, page: Page, service: LiveService, screenshot: Screenshot
) -> None:
    run_id = finished_run(service, strategy="push", time_limit_s=12)
    # A newer run, so that showing ``run_id`` proves the tab read ?run= (and did not fall back
    # to the latest run).
    newer = submit(service, strategy="push_limited", time_limit_s=5)
    wait_for(lambda: service.run_status(newer)["status"] != "queued", RUN_DONE_S, what="newer")
    result = stored_result(service, run_id)
    viewer = open_3d_view(context, page, service.url, run_id)
    expect(viewer.locator("code", has_text=newer)).to_have_count(0)
    assert_true_geometry(wait_scene(viewer))

    # Playback starts on open: with no input, the body moves forward past a point 2 cm ahead of
    # both where the run starts and where its frame is created (x = 0), so only playback can
    # have put it there. Judged against the run, not against the page's first reading: a busy
    # machine can take longer than the whole playback to draw the tab's first frame, which then
    # already shows the run's end.
    ahead = max(result["series"]["x_m"][0], 0.0) + 0.02
    wait_for(lambda: scene_now(viewer).body[0] > ahead, 60, what="playback to move")
    pause(viewer)
    held = settled_x(viewer)
    time.sleep(1.5)
    assert scene_now(viewer).body[0] == held, "the body moved while paused"

    # Seek (typing into the panel) to the hardest push: the page shows the body where the
    # result has it, the beam tipped on its hinge and that beam's force arrow at the force scale
    # the panel shows.
    i, beam = contact_instant(result)
    series = result["series"]
    seek(viewer, series["t_s"][i])
    wait_body_at(viewer, series, series["t_s"][i])
    scene = settled_scene(viewer)
    assert scene.visible_arrows >= 1
    arrow = scene.arrows[beam - 1]
    assert arrow is not None and arrow["visible"]
    force = math.hypot(*series[f"contact{beam}_force_n"][i])
    scale_m_per_n = float(number_input(viewer, "Force scale (m/N)").input_value())
    assert arrow["length"] == pytest.approx(scale_m_per_n * force, rel=0.05)
    theta = series[f"theta{beam}_rad"][i]
    assert theta > math.radians(5)
    assert scene.beam_angles_rad[beam - 1] == pytest.approx(theta, abs=math.radians(1))
    dismiss_notifications(viewer)
    screenshot(viewer, "in-contact")

    # Play again: it moves on.
    viewer.get_by_role("button", name="Play").click()
    wait_for(
        lambda: scene_now(viewer).body[0] > scene.body[0] + 0.005, 60, what="playback to resume"
    )
    screenshot(viewer, "resumed")


def test_each_tab_has_its_own_playback(
    context: BrowserContext, page: Page, service: LiveService, screenshot: Screenshot
) -> None:
    run_id = finished_run(service, strategy="push", time_limit_s=12)
    series = stored_result(service, run_id)["series"]
    one = open_3d_view(context, page, service.url, run_id)
    wait_scene(one)
    two = context.new_page()
    two.goto(one.url)
    wait_scene(two)
    # Tab one: hold at 2 s.
    hold(one)
    seek(one, 2.0)
    held = wait_body_at(one, series, 2.0, front=True)
    # Tab two: from the start at a quarter speed, playing while tab one holds.
    two.bring_to_front()
    hold(two)
    two.get_by_role("button", name="0.25x").click()
    seek(two, 0.0)
    x2 = wait_body_at(two, series, 0.0, front=True)
    two.get_by_role("button", name="Play").click()
    wait_for(lambda: scene_now(two, front=True).body[0] > x2 + 0.01, 60, what="tab two to play")
    assert scene_now(one, front=True).body[0] == held, "tab one moved while paused"
    two.bring_to_front()
    dismiss_notifications(two)
    screenshot(two, "second-tab")


def test_realtime_run_is_seen_moving_before_it_finishes(
    context: BrowserContext, page: Page, service: LiveService, screenshot: Screenshot
) -> None:
    page.goto(service.url + "/")
    page.wait_for_selector("body[data-ready=true]")
    # force_feedback senses, estimates, plans and rolls through with the eq 7 tracker; turning
    # in place at 5 deg/s (not 30) keeps it live for longer than a busy machine may take to draw
    # a new tab.
    page.select_option("#f-strategy", "force_feedback")
    page.select_option("#f-control-tracker", "eq7")
    page.select_option("#f-pace", "realtime")
    page.fill("#f-control-turn_rate_deg_s", "5")
    page.click("#run-submit")
    expect(page.locator("#run-message")).to_have_class(re.compile(r"\bok\b"))
    run_id = page.locator("#run-message").get_attribute("data-run-id")
    assert run_id
    row = page.locator(f'#runs-table tr[data-run-id="{run_id}"]')
    expect(row).to_be_visible()
    with context.expect_page() as new_tab:
        row.locator("a.view-link").click()
    viewer = new_tab.value

    # Watched at once: the run is live for seconds only (toasts are closed for the screenshot).
    wait_scene(viewer)
    seen: list[float] = []

    def moved_while_running() -> bool:
        x = scene_now(viewer).body[0]
        # The page lists the run as running, and the API still has it running after the pose
        # was read: the pose was drawn while the run went on.
        running = row.get_attribute("data-status") == "running"
        if not running or service.run_status(run_id)["status"] != "running":
            seen.clear()
            return False
        seen.append(x)
        return max(seen) - min(seen) > 0.01

    wait_for(moved_while_running, 60, interval_s=0.3, what="live motion while running")
    dismiss_notifications(viewer)
    screenshot(viewer, "live")

    expect(row).to_have_attribute("data-status", "succeeded", timeout=RUN_DONE_S * 1000)
    # Once stored, the tab switches to the full result (the panel says so).
    expect(viewer.get_by_text("stored result")).to_be_visible(timeout=30_000)
    dismiss_notifications(viewer)
    screenshot(viewer, "stored")
