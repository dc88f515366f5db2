"""The 3D scene in headless Chromium: a colliding IK ghost is drawn tinted, and the
"Collision-free only" toggle hides it (pixels of the WebGL canvas, not the DOM)."""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

from tests.ur5core.collision_reference import lowest_moving_vertex

from .conftest import screenshot
from .test_scene_e2e import (
    VIEWPORT_RIGHT,
    WINDOW,
    close_notices,
    joint_input,
    scene_state,
    wait_for,
)

pytestmark = pytest.mark.e2e

# Flange pointing down 10 cm above the floor, on a branch free of collision; four of the
# other seven branches put the upper arm through the floor.
Q_FREE = [0.458, -1.855, -2.218, -0.639, 1.571, -1.113]


def red_pixels(png: bytes) -> int:
    """Pixels of the 3D viewport tinted like a colliding ghost (red over the light floor)."""
    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    view = img[40:, :VIEWPORT_RIGHT]
    r, g, b = view[..., 0], view[..., 1], view[..., 2]
    return int(((r > g + 45) & (r > b + 45) & (g < 200)).sum())


def checkbox(page, label: str):
    return page.locator(
        f"xpath=//label[normalize-space()='{label}']/ancestor::div[.//input[@type='checkbox']][1]"
        "//input[@type='checkbox']"
    ).first


def test_a_colliding_ghost_is_tinted_and_the_toggle_hides_it(live_server, page) -> None:
    page.set_viewport_size(WINDOW)
    page.goto(live_server.scene_url)
    page.wait_for_selector("canvas", timeout=30_000)
    assert wait_for(lambda: scene_state(live_server)["clients"] >= 1)
    close_notices(page)
    # As a user does: type a joint, see it applied (the scene's state and its box), then the
    # next. Typed all at once, the six did not all reach the scene within 30 s once, on a
    # clean clone under load (cause not found: viser sends no update for a box whose value
    # is unchanged); a joint that does not apply now fails here, named with what it shows.
    for j, v in enumerate(Q_FREE):
        box = joint_input(page, f"q{j + 1}")
        box.fill(f"{np.degrees(v):.1f}")
        box.press("Enter")
        assert wait_for(
            lambda j=j, v=v, box=box: (
                abs(scene_state(live_server)["view"]["q"][j] - v) < 2e-3
                and abs(float(box.input_value()) - np.degrees(v)) < 0.06
            ),
            timeout=30,
        ), (j, scene_state(live_server)["view"]["q"], box.input_value())
    view = scene_state(live_server)["view"]
    assert np.allclose(view["q"], Q_FREE, atol=2e-3), view["q"]
    colliding = np.array(view["colliding"])
    ghosts = view["ghosts"]
    # independently: which of the shown ghosts go through the floor
    assert [bool(colliding[k]) for k in ghosts] == [
        lowest_moving_vertex(q) < 0 for q in _branches(view)
    ]
    assert any(colliding[k] for k in ghosts) and not colliding[view["branch"]]
    before = red_pixels(page.screenshot())

    checkbox(page, "Show other branches").check(force=True)
    tinted = wait_for(lambda: red_pixels(page.screenshot()) > before + 300, timeout=90, period=2)
    screenshot(page, "scene_colliding_ghosts")
    assert tinted, "no red ghost appeared"

    checkbox(page, "Collision-free only").check(force=True)
    hidden = wait_for(lambda: red_pixels(page.screenshot()) < before + 100, timeout=90, period=2)
    screenshot(page, "scene_collision_free_only")
    assert hidden, "the colliding ghosts are still drawn"


def _branches(view: dict) -> list[list[float]]:
    """The ghosts' configurations, from the library (the view holds their indices)."""
    import ur5core

    sol = ur5core.UR5().ik(np.array(view["target"]), q6_ref=view["q"][5])
    return [sol.q[k] for k in view["ghosts"]]
