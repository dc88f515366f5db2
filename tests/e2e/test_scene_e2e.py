"""The 3D scene in a real headless Chromium: the robot is drawn, and the joint sliders move it."""

from __future__ import annotations

import io
import time

import httpx
import numpy as np
import pytest
from PIL import Image
from playwright.sync_api import TimeoutError as PlaywrightTimeoutError

import ur5core

from .conftest import screenshot

pytestmark = pytest.mark.e2e

# A smaller window than the fixture's: software WebGL cost grows with the pixel count.
WINDOW = {"width": 1100, "height": 720}
VIEWPORT_RIGHT = 720  # the GUI panel floats to the right of this x [px]


def scene_state(live_server) -> dict:
    info = httpx.get(live_server.url + "/api/scene", timeout=10).json()
    assert info["enabled"] is True
    return info["state"]


def robot_blue_pixels(png: bytes) -> np.ndarray:
    """Mask of the UR5's blue joint caps in the 3D viewport (not the GUI, not the notices)."""
    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    view = img[40:, :VIEWPORT_RIGHT]
    r, g, b = view[..., 0], view[..., 1], view[..., 2]
    return (b > r + 50) & (b > g + 15) & (b > 120)


def wait_for(predicate, timeout: float = 30.0, period: float = 0.5):
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value or time.monotonic() > deadline:
            return value
        time.sleep(period)


def joint_input(page, label: str):
    """The number box next to the slider labelled ``label`` in viser's GUI."""
    return page.locator(
        f"xpath=//label[normalize-space()='{label}']"
        "/ancestor::div[.//input[@type='text']][1]//input[@type='text']"
    ).first


def close_notices(page) -> None:
    """Dismiss viser's toasts (e.g. "software WebGL") so they do not cover the view."""
    close = page.locator(".mantine-Notification-closeButton")
    for _ in range(3):
        if close.count() == 0:
            return
        try:
            close.first.click(timeout=2000, force=True)
        except PlaywrightTimeoutError:  # it left on its own meanwhile: cosmetic only
            pass
        wait_for(lambda: close.count() == 0, timeout=3, period=0.3)


def test_scene_draws_the_robot_and_sliders_drive_it(live_server, page, browser) -> None:
    robot = ur5core.UR5()
    state = scene_state(live_server)
    assert state["mode"] == "interactive" and state["view"]["reachable"] is True
    q0 = np.array(state["view"]["q"])
    # Server side: the target shown is the FK of the shown configuration.
    np.testing.assert_allclose(np.array(state["view"]["target"]), robot.fk(q0), atol=1e-9)

    page.set_viewport_size(WINDOW)
    page.goto(live_server.scene_url)
    page.wait_for_selector("canvas", timeout=30_000)
    assert wait_for(lambda: scene_state(live_server)["clients"] >= 1)

    def drawn() -> bytes | None:
        png = page.screenshot()
        return png if robot_blue_pixels(png).sum() > 400 else None

    png0 = wait_for(drawn, timeout=40)
    close_notices(page)
    png0 = drawn() or png0
    screenshot(page, "scene_home")
    assert png0, "the robot's meshes did not appear in the WebGL canvas"
    mask0 = robot_blue_pixels(png0)
    # The robot is framed by the initial camera: its blue caps sit in the viewport's middle.
    ys, xs = np.nonzero(mask0)
    h, w = mask0.shape
    assert 0.2 * w < xs.mean() < 0.8 * w and 0.1 * h < ys.mean() < 0.8 * h

    # A user types 90 degrees into q1's box: the shared scene's robot turns a quarter.
    box = joint_input(page, "q1")
    box.fill("90")
    box.press("Enter")
    moved = wait_for(
        lambda: abs(scene_state(live_server)["view"]["q"][0] - np.pi / 2) < 1e-3, timeout=15
    )
    assert moved, "typing into the q1 slider did not reach the scene's state"
    view = scene_state(live_server)["view"]
    q1 = np.array(view["q"])
    np.testing.assert_allclose(q1[1:], q0[1:], atol=2e-3)  # sliders are 0.1 degree steps
    np.testing.assert_allclose(np.array(view["target"]), robot.fk(q1), atol=1e-9)

    def redrawn() -> bytes | None:
        png = page.screenshot()
        mask = robot_blue_pixels(png)
        changed = (mask ^ mask0).sum() > 0.3 * mask0.sum()
        return png if changed and mask.sum() > 400 else None

    png1 = wait_for(redrawn, timeout=20)
    screenshot(page, "scene_q1_90")
    assert png1, "the robot did not move on screen after q1 changed"

    # The scene is shared on purpose: a new tab opens on the robot the first one moved, and
    # drives the same robot. (The first tab is closed first: two software-WebGL tabs on a
    # small machine are slow; the DOM is checked instead of pixels for the same reason.)
    page.close()
    other = browser.new_context(viewport=WINDOW).new_page()
    try:
        other.goto(live_server.scene_url)
        other.wait_for_selector("canvas", timeout=30_000)
        assert wait_for(lambda: joint_input(other, "q1").input_value() == "90", timeout=30)
        box2 = joint_input(other, "q2")
        box2.fill("-60")
        box2.press("Enter")
        assert wait_for(
            lambda: abs(scene_state(live_server)["view"]["q"][1] + np.pi / 3) < 1e-3, timeout=30
        )
        assert scene_state(live_server)["view"]["q"][0] == pytest.approx(np.pi / 2, abs=1e-3)
    finally:
        other.context.close()
