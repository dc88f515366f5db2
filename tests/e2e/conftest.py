"""Fixtures for browser tests: a real ``ur5 serve`` on free loopback ports, and Chromium.

The browser is Debian's chromium (``UR5_CHROMIUM``, default /usr/bin/chromium) driven by
Playwright for Python; Playwright's own browser download is never used.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.serving import Served, serve

CHROMIUM = os.environ.get("UR5_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-quic",
    "--no-first-run",
    # WebGL without a GPU: SwiftShader (software) for the viser canvas.
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
]
SCREENSHOT_DIR = Path(__file__).resolve().parents[2] / "test-output" / "screenshots"


@pytest.fixture(scope="module")
def live_server(tmp_path_factory) -> Iterator[Served]:
    # One server per test module: the 3D scene is shared by every client on purpose, so a
    # module that leaves it in playback must not change what the next module sees.
    server = serve(tmp_path_factory.mktemp("ur5data"))
    try:
        yield server
    finally:
        server.stop(signal.SIGINT)  # as Ctrl-C on ``make run``


@pytest.fixture
def page(browser):
    """A dashboard-sized page whose uncaught exceptions and console errors fail the test.
    Chromium's "Failed to load resource" lines are left out: they are the 4xx answers a test
    provokes on purpose (an invalid request is a 422 the page shows), not the page's errors."""
    context = browser.new_context(viewport={"width": 1400, "height": 900}, accept_downloads=True)
    # Playwright's 30 s per action, doubled: the 3D scene renders WebGL in software, and a
    # screenshot of it took over 30 s on the 2-core machine at load 8 (waits, not assertions)
    context.set_default_timeout(60_000)
    pg = context.new_page()
    errors = console_errors(pg)
    try:
        yield pg
    finally:
        context.close()
    page_errors = [e for e in errors if "Failed to load resource" not in e]
    assert page_errors == [], page_errors


def console_errors(page) -> list[str]:
    """The page's uncaught exceptions and console errors, collected from now on."""
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(f"pageerror: {exc}"))
    page.on(
        "console",
        lambda msg: errors.append(f"console: {msg.text}") if msg.type == "error" else None,
    )
    return errors


def screenshot(page, name: str) -> Path:
    """Save a screenshot under test-output/screenshots/ (for a person to look at)."""
    SCREENSHOT_DIR.mkdir(parents=True, exist_ok=True)
    path = SCREENSHOT_DIR / f"{name}.png"
    page.screenshot(path=str(path), full_page=True)
    return path


def solve_ik(page, position, quaternion) -> None:
    """On the Kinematics view: angles in rad, the pose typed in, IK solved and shown."""
    page.check("#unit-rad", force=True)
    for i, v in enumerate(position):
        page.locator("#ik-pos input").nth(i).fill(str(v))
    for i, v in enumerate(quaternion):
        page.locator("#ik-quat input").nth(i).fill(str(v))
    page.click("#ik-form button[type=submit]")
    page.wait_for_selector('[data-ik="reachable"]')
