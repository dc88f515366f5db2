"""The dashboard's environment editor, in headless Chromium: a box added in the IK form
flags the branches it meets, the floor toggles, and a run launched next carries the same
environment (checked over the API).

Which branches the box meets is computed here from UR's collision meshes placed by the
URDF's kinematics (``collision_reference``): a mesh vertex inside the box is a contact.
"""

from __future__ import annotations

import httpx
import numpy as np
import pytest

from tests.ur5core.collision_reference import (
    lowest_moving_vertex,
    mesh_vertices,
    transform,
    urdf_mesh_poses,
)

from .conftest import screenshot, solve_ik

pytestmark = pytest.mark.e2e

# Flange pointing down, 10 cm above the floor (as in test_dashboard_collision).
POSITION, QUATERNION = (0.45, 0.1, 0.1), (0.0, 1.0, 0.0, 0.0)
# A 12 cm cube around the flange target: every branch puts its flange there.
CENTER, SIZE = (0.45, 0.1, 0.12), (0.12, 0.12, 0.12)


def in_the_box(q) -> bool:
    """Some collision-mesh vertex of the arm lies inside the box at ``q``."""
    poses, meshes = urdf_mesh_poses(q), mesh_vertices()
    lo, hi = np.subtract(CENTER, np.divide(SIZE, 2)), np.add(CENTER, np.divide(SIZE, 2))
    for link, T in poses.items():
        V = transform(T, meshes[link])
        if np.all((V > lo) & (V < hi), axis=1).any():
            return True
    return False


def table(page) -> tuple[list[list[float]], list[str], list[str]]:
    """Per branch: q [rad], the collision state, the collision cell's text."""
    rows = page.locator(".ik-table tbody tr")
    q = [[float(x) for x in rows.nth(k).locator("td.num").all_inner_texts()] for k in range(8)]
    cells = page.locator(".ik-table tbody tr td[data-collision]")
    states = cells.evaluate_all("tds => tds.map(td => td.dataset.collision)")
    return q, states, cells.all_inner_texts()


def wait_for_table(page, predicate: str) -> None:
    """Wait until the IK table's collision cells satisfy ``predicate`` (JS, over texts)."""
    page.wait_for_function(
        "() => { const t = [...document.querySelectorAll('.ik-table td[data-collision]')]"
        f".map(td => td.innerText); return t.length === 8 && ({predicate}); }}"
    )


def fill_vector(page, box: str, field: str, values) -> None:
    inputs = page.locator(f'#ik-env [data-box="{box}"] [data-field$="-{field}"] input')
    for i, v in enumerate(values):
        inputs.nth(i).fill(str(v))


def test_a_box_flags_the_branches_it_meets_and_goes_with_the_run(live_server, page) -> None:
    page.set_default_timeout(60_000)  # a shared machine
    page.goto(f"{live_server.url}/#kinematics", timeout=90_000)
    page.wait_for_selector("body[data-ready=true]", timeout=60_000)
    solve_ik(page, POSITION, QUATERNION)
    q, states, _ = table(page)
    floor = [lowest_moving_vertex(x) < 0 for x in q]
    assert states == ["colliding" if f else "free" for f in floor] and 0 < sum(floor) < 8

    # No floor: nothing is in the floor any more, and the page says what it checked.
    page.click("#ik-env-details > summary")
    page.uncheck('#ik-env [data-env="floor"]')
    wait_for_table(page, "t.every(x => !x.includes('floor'))")
    assert "no floor" in page.locator("#ik-env-details .env-summary").inner_text()
    page.check('#ik-env [data-env="floor"]')
    wait_for_table(page, "t.some(x => x.includes('floor'))")

    # A box around the flange target: every branch meets it.
    page.click('#ik-env [data-env="add"]')
    page.wait_for_selector('#ik-env [data-box="box1"]')
    fill_vector(page, "box1", "center", CENTER)
    fill_vector(page, "box1", "size", SIZE)
    assert all(in_the_box(x) for x in q), "the reference: each branch has a vertex in the box"
    wait_for_table(page, "t.every(x => x.includes('collides'))")
    _, states, texts = table(page)
    assert states == ["colliding"] * 8
    for f, text in zip(floor, texts, strict=True):
        if not f:  # free before the box: the box is the contact now
            assert "box1" in text, text
    reach = page.locator('[data-ik="reachable"]').inner_text()
    assert "0 of them free of collision" in reach and "1 box (box1)" in reach
    screenshot(page, "environment-ik-box")

    # The run form shows the same environment, and the run is checked against it.
    page.click("#tab-control")
    page.click('.catalog-item[data-controller="pd_gravity"]')
    page.locator('[data-field="duration"] input').fill("1")
    page.click("#run-env-details > summary")
    assert "1 box (box1)" in page.locator("#run-env-details .env-summary").inner_text()
    center = page.locator('#run-env [data-box="box1"] [data-field$="-center"] input')
    assert [float(v) for v in center.evaluate_all("xs => xs.map(x => x.value)")] == list(CENTER)
    page.click("#launch")
    page.wait_for_selector('#live-body[data-state="final"]', timeout=90_000)
    run_id = page.locator("#live-body").get_attribute("data-run")
    info = httpx.get(f"{live_server.url}/api/runs/{run_id}", timeout=10).json()
    env = info["config"]["environment"]
    assert env["floor_z"] == 0.0
    ((box),) = env["boxes"]
    assert box["name"] == "box1" and box["center"] == list(CENTER) and box["size"] == list(SIZE)
    shown = page.locator("[data-run-environment]").inner_text()
    assert "floor at z = 0 m" in shown
    assert "box1: 0.12 × 0.12 × 0.12 m at (0.45, 0.1, 0.12)" in shown
    screenshot(page, "environment-run-box")


def test_a_stored_runs_environment_comes_back_whole_when_launched_again(live_server, page) -> None:
    """A run made over the API with a lowered floor and a turned box 6 m out (beyond what
    the editor once allowed), opened from the history and launched again: the new run is
    checked against the same environment (Environment.to_dict of both compared)."""
    crate = {
        "name": "crate",
        "size": [0.3, 0.2, 0.4],
        "center": [6.0, -0.4, 0.25],
        "quaternion_wxyz": [0.9, 0.3, -0.2, 0.1],  # not normalised: the API normalises it
    }
    body = {"controller": "pd_gravity", "duration": 1.0, "output_rate": 50.0}
    body["environment"] = {"floor_z": -0.1, "boxes": [crate, {**crate, "name": "flat"}]}
    body["environment"]["boxes"][1].pop("quaternion_wxyz")
    r = httpx.post(f"{live_server.url}/api/runs", json=body, timeout=30)
    assert r.status_code == 202, r.text
    first = r.json()["id"]
    original = httpx.get(f"{live_server.url}/api/runs/{first}", timeout=10).json()
    stored = original["config"]["environment"]
    assert stored["floor_z"] == -0.1 and stored["boxes"][0]["quaternion_wxyz"][0] != 1.0

    page.set_default_timeout(60_000)  # a shared machine
    page.goto(f"{live_server.url}/#runs", timeout=90_000)
    page.wait_for_selector("body[data-ready=true]", timeout=60_000)
    page.get_by_role("button", name=f"Open run {first}").click()
    page.click("#tab-control")
    page.click("#run-env-details > summary")
    summary = page.locator("#run-env-details .env-summary").inner_text()
    assert "floor at z = -0.1 m" in summary and "2 boxes (crate, flat)" in summary
    floor = page.locator('#run-env [data-field="env-floor-z"] input')
    assert float(floor.input_value()) == -0.1
    rotation = page.locator('#run-env [data-box="crate"] [data-env="rotation"]').inner_text()
    assert "read-only" in rotation and "0.923381" in rotation
    assert page.locator('#run-env [data-box="flat"] [data-env="rotation"]').count() == 0
    # An edit reads every field of the editor: 6 m is within the API's bounds, so valid.
    floor.fill("-0.1")
    page.locator('#run-env [data-box="crate"] [data-field$="-center"] input').first.fill("6")
    assert page.locator('#run-env [aria-invalid="true"]').count() == 0
    assert "invalid" not in page.locator("#run-env-details .env-summary").inner_text()
    screenshot(page, "environment-stored-run")
    page.click("#launch")
    page.wait_for_function(
        f"() => {{ const b = document.querySelector('#live-body');"
        f" return b && b.dataset.run && b.dataset.run !== '{first}'; }}"
    )
    again = page.locator("#live-body").get_attribute("data-run")
    page.wait_for_selector(f'#live-body[data-state="final"][data-run="{again}"]', timeout=90_000)
    info = httpx.get(f"{live_server.url}/api/runs/{again}", timeout=10).json()
    assert info["config"]["environment"] == stored
