"""The README's screenshots: the dashboard after a run, and the 3D scene.

    .venv/bin/python -m tools.screenshots [--out docs/figures]

Starts a real ``ur5 serve`` on free loopback ports with a fresh store (``tests.serving``, as
the browser tests do), drives Debian's Chromium headless through Playwright (never
Playwright's own browser download) and writes ``dashboard.png`` and ``scene.png``. The
dashboard shot is the Control view after a PD + gravity run launched from its form (the
report's gains, 4 s, so the plots show the whole transient); the scene shot is the shared
scene at its home target with the other IK branches shown.
"""

from __future__ import annotations

import argparse
import signal
import tempfile
import time
from pathlib import Path

from playwright.sync_api import Page, sync_playwright

from tests.e2e.conftest import CHROMIUM, CHROMIUM_ARGS
from tests.serving import Served, serve

ROOT = Path(__file__).resolve().parents[1]
#: The dashboard at a laptop's width; the scene smaller (software WebGL draws every pixel).
VIEWPORTS = {"dashboard": {"width": 1400, "height": 900}, "scene": {"width": 1100, "height": 720}}
#: viser's toasts (e.g. "software WebGL") are not part of the scene.
HIDE_TOASTS = ".mantine-Notifications-root { display: none !important; }"
#: Software WebGL on a small machine: time for the meshes and the ghosts to draw [s].
SCENE_SETTLE = 15.0


def dashboard(page: Page, server: Served, out: Path) -> None:
    """The Control view once a PD + gravity run launched from the form has finished."""
    page.goto(f"{server.url}/#control")
    page.wait_for_selector("body[data-ready=true]", timeout=60_000)
    page.click('[data-controller="pd_gravity"]')
    page.wait_for_selector("#ctrl-law[data-rendered]", timeout=60_000)
    page.locator('[data-field="duration"] input').fill("4")
    page.locator('[data-field="kp"] input').press("Enter")  # Enter submits the form
    page.wait_for_selector('#live-body[data-state="final"]', timeout=120_000)
    page.locator(".metrics-table").wait_for(timeout=60_000)
    time.sleep(1.0)  # plotly's last relayout
    page.evaluate("window.scrollTo(0, 0)")
    page.screenshot(path=str(out / "dashboard.png"), timeout=180_000)


def scene(page: Page, server: Served, out: Path) -> None:
    """The scene at its home target, "Show other branches" ticked: the chosen branch solid,
    the seven others as ghosts (red where they collide)."""
    page.goto(server.scene_url)
    page.wait_for_selector("canvas", timeout=60_000)
    page.add_style_tag(content=HIDE_TOASTS)
    page.get_by_label("Show other branches").check(timeout=120_000)
    page.mouse.move(150, 650)  # away from the checkbox: no hint over the panel
    time.sleep(SCENE_SETTLE)
    page.screenshot(path=str(out / "scene.png"), timeout=180_000)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "figures")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as data:
        server = serve(Path(data))
        try:
            with sync_playwright() as p:
                browser = p.chromium.launch(
                    executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True
                )
                try:
                    for shot in (dashboard, scene):
                        context = browser.new_context(viewport=VIEWPORTS[shot.__name__])
                        shot(context.new_page(), server, args.out)
                        context.close()
                finally:
                    browser.close()
        finally:
            server.stop(signal.SIGINT)
    print(f"wrote {args.out / 'dashboard.png'} and {args.out / 'scene.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
