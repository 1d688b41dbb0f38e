"""The web page at /: submit a run and see it complete, download its JSON, validation messages,
sweeps. Everything is observed in the page's DOM (or the downloaded file)."""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from pathlib import Path

import httpx
import pytest
from playwright.sync_api import Page, expect

from tests.live_service import LiveService

pytestmark = pytest.mark.browser

RUN_DONE_MS = 120_000


def open_page(page: Page, url: str) -> None:
    page.goto(url + "/")
    page.wait_for_selector("body[data-ready=true]")
    expect(page.locator("#f-beams-k1")).to_be_visible()


def submit_run(page: Page, **fields: str) -> str:
    """Fill the run form (``fields``: input id suffix -> value) and submit; returns the run id."""
    for name, value in fields.items():
        locator = page.locator(f"#f-{name}")
        if locator.evaluate("e => e.tagName") == "SELECT":
            locator.select_option(value)
        else:
            locator.fill(value)
    page.click("#run-submit")
    expect(page.locator("#run-message")).to_have_class(re.compile(r"\bok\b"))
    run_id = page.locator("#run-message").get_attribute("data-run-id")
    assert run_id
    return run_id


def test_submit_run_see_it_complete_and_download_json(
    page: Page, service: LiveService, screenshot: Callable[..., Path]
) -> None:
    open_page(page, service.url)
    run_id = submit_run(page, strategy="push", time_limit_s="12")
    row = page.locator(f'#runs-table tr[data-run-id="{run_id}"]')
    expect(row).to_be_visible()
    expect(row).to_have_attribute("data-status", "succeeded", timeout=RUN_DONE_MS)
    outcome = row.locator("td.outcome").inner_text().strip()
    energy_text = row.locator("td.energy").inner_text().strip()
    assert outcome in ("traversed", "stuck", "failed")

    with page.expect_download() as download_info:
        row.locator("a.json-link").click()
    download = download_info.value
    assert download.suggested_filename == f"beamsense-run-{run_id}.json"
    result = json.loads(Path(download.path()).read_text())
    assert result["config"]["strategy"] == "push"
    assert result["config"]["time_limit_s"] == 12
    assert result["outcome"] == outcome
    assert float(energy_text) == pytest.approx(result["energy"]["total_mj"], rel=1e-3)
    series = result["series"]
    n = len(series["t_s"])
    assert n > 100 and all(len(v) == n for v in series.values())
    screenshot(page, full_page=True)


def test_a_run_that_builds_the_planner_cache_says_so_in_its_row(
    page: Page, service: LiveService, screenshot: Callable[..., Path]
) -> None:
    """A force-feedback run between beams whose geometry grid the cache lacks (a gap of its
    own) builds it at its control start: meanwhile its row says so under the progress bar;
    then it completes and the note goes."""
    open_page(page, service.url)
    run_id = submit_run(
        page, strategy="force_feedback", **{"control-tracker": "eq7", "beams-gap": "0.142"}
    )
    row = page.locator(f'#runs-table tr[data-run-id="{run_id}"]')
    note = row.locator("td.progress .progress-note")
    expect(note).to_have_text("building the planner cache: geometry grid", timeout=RUN_DONE_MS)
    expect(row).to_have_attribute("data-phase", "building_cache")
    row.scroll_into_view_if_needed()
    screenshot(page)
    expect(row).to_have_attribute("data-status", "succeeded", timeout=RUN_DONE_MS)
    expect(note).to_be_hidden()


def test_bad_value_in_the_form_shows_the_apis_message(
    page: Page, service: LiveService, screenshot: Callable[..., Path]
) -> None:
    open_page(page, service.url)
    page.fill("#f-beams-k1", "7.5")
    page.fill("#f-sensing-rate_hz", "fast")
    page.click("#run-submit")
    # What the API itself says about the same body:
    reply = httpx.post(
        f"{service.url}/api/runs", json={"beams": {"k1": 7.5}, "sensing": {"rate_hz": "fast"}}
    )
    assert reply.status_code == 422
    expected = {d["field"]: d["message"] for d in reply.json()["detail"]}
    assert {"beams.k1", "sensing.rate_hz"} <= set(expected)

    box = page.locator("#run-message")
    expect(box).to_have_class(re.compile(r"\berror\b"))
    for field, message in expected.items():
        expect(box).to_contain_text(f"{field}: {message}")
        label = page.locator(f'label.field[data-path="{field}"]')
        expect(label).to_have_class(re.compile(r"\binvalid\b"))
        expect(label.locator(".field-error")).to_have_text(message)
    # The bounds are shown next to the field, as the API states them.
    expect(page.locator('label.field[data-path="beams.k1"] .bounds')).to_have_text(
        "[0.001, 5] N m/rad"
    )
    screenshot(page, full_page=True)

    # Fixing the values clears the marks and the run is accepted.
    page.fill("#f-beams-k1", "0.2")
    page.fill("#f-sensing-rate_hz", "40")
    page.select_option("#f-strategy", "push")
    page.click("#run-submit")
    expect(box).to_have_class(re.compile(r"\bok\b"))
    expect(page.locator("label.field.invalid")).to_have_count(0)


def test_sweep_table_and_plot(
    page: Page, service: LiveService, screenshot: Callable[..., Path]
) -> None:
    open_page(page, service.url)
    asked: list[str] = []  # the sweep's GETs: its page (with the table) or its progress alone
    page.on(
        "request",
        lambda r: asked.append(r.url) if "/api/sweeps/" in r.url and r.method == "GET" else None,
    )
    page.select_option("#f-strategy", "push")
    page.select_option("#f-pace", "realtime")  # a few seconds each: the page polls meanwhile
    page.fill("#f-time_limit_s", "10")
    page.fill("#sweep-grid", "beams.k1 = 0.05, 0.3, 0.1")  # the third waits for a worker
    page.click("#sweep-submit")
    expect(page.locator("#sweep-message")).to_contain_text("3 runs queued")
    # once a run has ended, the progress line says how long is left, then no more
    progress = page.locator("#sweep-progress")
    expect(progress).to_contain_text(
        re.compile(r"[12] / 3 done .*, about \d+ s left"), timeout=RUN_DONE_MS
    )
    expect(progress).to_contain_text("3 / 3 done", timeout=RUN_DONE_MS)
    expect(progress).not_to_contain_text("left")
    rows = page.locator("#sweep-table tbody tr")
    expect(rows).to_have_count(3)
    # The table shown at the end is the final one, though the page polled the progress alone.
    expect(rows.filter(has_text="succeeded")).to_have_count(3)
    assert any(u.endswith("/progress") for u in asked), asked
    assert not any(u.endswith("/progress") for u in asked[:1]), asked  # first the table
    expect(page.locator("#sweep-x")).to_have_value("beams.k1")
    expect(page.locator("#sweep-y")).to_have_value("energy_mj")
    expect(page.locator("#sweep-plot canvas")).to_have_count(1)
    header = page.locator("#sweep-table thead th").all_inner_texts()
    k1_col = header.index("beams.k1")
    k1s = sorted(float(r.locator("td").nth(k1_col).inner_text()) for r in rows.all())
    assert k1s == [0.05, 0.1, 0.3]
    # Each point on the plot links to its run in the viewer.
    run_col = header.index("run_id")
    run_ids = {r.locator("td").nth(run_col).inner_text().strip() for r in rows.all()}
    points = page.locator("#sweep-plot a.plot-point")
    expect(points).to_have_count(3)
    hrefs = {points.nth(i).get_attribute("href") for i in range(3)}
    assert hrefs == {f"/viewer?run={r}" for r in run_ids}
    csv = httpx.get(service.url + page.locator("#sweep-csv").get_attribute("href")).text
    assert csv.splitlines()[0].startswith("index,run_id,status")
    assert len(csv.strip().splitlines()) == 4
    screenshot(page, full_page=True)
