"""Browser tests: real Chromium (Debian's /usr/bin/chromium, driven by Playwright) against a real
service (uvicorn + worker processes + the viser viewer) on 127.0.0.1.

Screenshots go to ``test-output/browser/<test>.png`` (git-ignored) and to the test's tmp_path.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from playwright.sync_api import BrowserContext, Page, Playwright, sync_playwright

from tests.live_service import REPO, LiveService, free_port

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
OUTPUT = REPO / "test-output" / "browser"


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    if CHROMIUM.exists():
        return
    skip = pytest.mark.skip(reason=f"{CHROMIUM} is absent (apt-get install -y chromium)")
    for item in items:
        if "browser" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(scope="session")
def service(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveService]:
    """The service with two workers and its viewer, on free ports over a temp SQLite."""
    folder = tmp_path_factory.mktemp("service")
    svc = LiveService(
        database_url=f"sqlite:///{folder / 'beamsense.db'}",
        port=free_port(),
        viewer_port=free_port(),
        log_path=folder / "service.log",
        workers=2,
    )
    svc.start()
    yield svc
    svc.stop()


@pytest.fixture(scope="session")
def playwright_instance() -> Iterator[Playwright]:
    with sync_playwright() as p:
        yield p


@pytest.fixture
def context(playwright_instance: Playwright, tmp_path: Path) -> Iterator[BrowserContext]:
    """A fresh Chromium profile per test (its own user-data dir)."""
    ctx = playwright_instance.chromium.launch_persistent_context(
        str(tmp_path / "profile"),
        executable_path=str(CHROMIUM),
        headless=True,
        args=CHROMIUM_ARGS,
        viewport={"width": 1400, "height": 900},
        accept_downloads=True,
    )
    ctx.set_default_timeout(30_000)
    yield ctx
    ctx.close()


@pytest.fixture
def page(context: BrowserContext) -> Page:
    return context.pages[0] if context.pages else context.new_page()


@pytest.fixture
def screenshot(request: pytest.FixtureRequest, tmp_path: Path) -> Callable[..., Path]:
    """``screenshot(page, suffix="")`` saves a PNG named after the test; returns its path."""
    OUTPUT.mkdir(parents=True, exist_ok=True)

    def take(page: Page, suffix: str = "", full_page: bool = False) -> Path:
        name = request.node.name + (f"-{suffix}" if suffix else "") + ".png"
        path = tmp_path / name
        page.screenshot(path=str(path), full_page=full_page)
        shutil.copy(path, OUTPUT / name)
        return OUTPUT / name

    return take
