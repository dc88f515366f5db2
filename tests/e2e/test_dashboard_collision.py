"""Collision on the dashboard, in headless Chromium: the IK table's collision column and its
"collision-free only" toggle, and a run's contact flag.

Which branches go through the floor is computed here from UR's collision meshes placed by
the URDF's kinematics (``collision_reference``), not by the page or ur5core.
"""

from __future__ import annotations

import httpx
import pytest

from tests.ur5core.collision_reference import lowest_moving_vertex

from .conftest import SCREENSHOT_DIR, solve_ik

pytestmark = pytest.mark.e2e

# Flange pointing down (a half turn about x: wxyz = 0, 1, 0, 0), 10 cm above the floor.
POSITION, QUATERNION = (0.45, 0.1, 0.1), (0.0, 1.0, 0.0, 0.0)


def through_the_floor(q) -> bool:
    return lowest_moving_vertex(q) < 0


@pytest.fixture
def opened(page, live_server):
    """opened(view) -> the dashboard at ``view``; uncaught script errors fail the test."""
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))

    def _open(view: str):
        page.goto(f"{live_server.url}/#{view}")
        page.wait_for_selector("body[data-ready=true]", timeout=60_000)
        return page

    yield _open
    assert errors == [], errors


def shot(page, name: str) -> None:
    SCREENSHOT_DIR.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(SCREENSHOT_DIR / f"collision-{name}.png"))


def solutions(page) -> list[list[float]]:
    rows = page.locator(".ik-table tbody tr")
    return [[float(x) for x in rows.nth(k).locator("td.num").all_inner_texts()] for k in range(8)]


def test_ik_table_shows_collisions_and_hides_them_on_request(opened) -> None:
    page = opened("kinematics")
    solve_ik(page, POSITION, QUATERNION)
    floor = [through_the_floor(q) for q in solutions(page)]
    assert sum(floor) == 4  # the upper arm goes through the floor on four branches
    cells = page.locator(".ik-table tbody tr td[data-collision]")
    states = cells.evaluate_all("tds => tds.map(td => td.dataset.collision)")
    assert states == ["colliding" if f else "free" for f in floor]
    for k, f in enumerate(floor):
        text = cells.nth(k).inner_text()
        assert ("upper arm / floor" in text and "collides" in text) if f else "free" in text
    assert "4 of them free of collision" in page.locator('[data-ik="reachable"]').inner_text()
    shot(page, "ik-collision")

    page.check("#ik-free-only")
    page.wait_for_function(
        "() => document.querySelector('#ik-free-only')?.checked"
        " && document.querySelectorAll('.ik-table tbody tr[hidden]').length === 4"
    )
    visible = page.locator(".ik-table tbody tr:not([hidden])")
    assert visible.count() == 4
    shown = visible.evaluate_all("rs => rs.map(r => Number(r.dataset.branch))")
    assert shown == [k for k, f in enumerate(floor) if not f]
    assert (
        page.locator(".ik-table tbody tr:not([hidden]) td[data-collision=colliding]").count() == 0
    )
    shot(page, "ik-collision-free-only")
    page.uncheck("#ik-free-only")
    page.wait_for_function("() => !document.querySelectorAll('.ik-table tbody tr[hidden]').length")


def test_a_run_through_the_floor_is_flagged_amber(live_server, opened) -> None:
    page = opened("control")
    page.click('.catalog-item[data-controller="pd_gravity"]')  # the report's qd, from q0 = 0
    page.locator('[data-field="duration"] input').fill("2")
    page.click("#launch")
    page.wait_for_selector('#live-body[data-state="final"]', timeout=90_000)
    run_id = page.locator("#live-body").get_attribute("data-run")
    info = httpx.get(f"{live_server.url}/api/runs/{run_id}", timeout=10).json()
    assert info["status"] == "completed" and info["metrics"]["max_final_error"] < 1e-3
    (hit,) = [e for e in info["events"] if e["kind"] == "contact"]
    assert page.locator("#live-flag").is_visible()
    text = page.locator("#run-outcome").inner_text()
    assert f"Contact at t = {hit['t']:g} s" in text
    assert "passed through" in text and "set-point qd itself collides" in text
    shot(page, "run-contact")
