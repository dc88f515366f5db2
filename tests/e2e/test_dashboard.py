"""The dashboard in a real headless Chromium against a real ``ur5 serve``.

Each test clicks and types as a user does and checks what the page shows against something
it does not compute itself: the request the browser sent, the run's stored data (row counts),
the configuration the IK solutions must reproduce, the theory (q5 = 0 is a wrist
singularity, a pose 2 m away is out of reach, PID removes the gravity offset).
"""

from __future__ import annotations

import csv
import io
import json
import math
import signal
import time

import httpx
import pytest

from tests.serving import serve

from .conftest import SCREENSHOT_DIR
from .conftest import screenshot as save_screenshot

pytestmark = pytest.mark.e2e

# A run that takes a few seconds of wall time, so that it can be watched while it computes:
# ILC learning every 50 ms (a restart of the stiff integrator at each of its 1,200 updates),
# 400 streamed chunks of 0.15 s, about 2.5 - 3 s on the development machine. The defaults
# finish 10 s of simulated time in about 0.02 s.
LIVE_RUN = {"controller": "ilc_gravity", "duration": 60.0, "output_rate": 20.0}
LIVE_PARAMS = {"kp": "400", "gamma": "0.01", "period": "0.05"}
SHORT = {"duration": 2.0, "output_rate": 50.0}


@pytest.fixture(autouse=True)
def no_script_errors(request):
    """Every test fails on an uncaught exception in the page's scripts."""
    if "page" not in request.fixturenames:
        yield
        return
    page = request.getfixturevalue("page")
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    yield
    assert errors == [], errors


def screenshot(page, name: str, full_page: bool = True) -> None:
    """A screenshot from the top (focus may have scrolled the page).

    The 3D scene is drawn by software WebGL here: a full-page capture of it takes ~20 s,
    so views that embed it are captured at the viewport's size, and given time: once the
    scene has drawn, a busy machine takes longer than 30 s for one frame of it.
    """
    page.evaluate("window.scrollTo(0, 0)")
    if full_page:
        save_screenshot(page, name)
    else:
        SCREENSHOT_DIR.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(SCREENSHOT_DIR / f"{name}.png"), timeout=120_000)


def open_dashboard(page, server, view: str = "control") -> None:
    page.goto(f"{server.url}/#{view}")
    page.wait_for_selector("body[data-ready=true]", timeout=30_000)


def post_run(server, body: dict) -> str:
    r = httpx.post(f"{server.url}/api/runs", json=body, timeout=30)
    assert r.status_code == 202, r.text
    return str(r.json()["id"])


def wait_finished(server, run_id: str, timeout: float = 90.0) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        info = httpx.get(f"{server.url}/api/runs/{run_id}", timeout=10).json()
        if info["status"] not in ("queued", "running"):
            return info
        time.sleep(0.2)
    raise AssertionError(f"run {run_id} did not finish within {timeout} s")


def run_data(server, run_id: str) -> dict:
    r = httpx.get(f"{server.url}/api/runs/{run_id}/data", timeout=30)
    assert r.status_code == 200, r.text
    return r.json()


def scene_clients(server) -> int:
    """How many browsers the 3D scene has connected (it counts them in its state)."""
    return httpx.get(f"{server.url}/api/scene", timeout=10).json()["state"]["clients"]


def wait_until(predicate, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, f"{predicate.__doc__ or predicate} within {timeout} s"
        time.sleep(0.1)


def scene_drawn(page, server) -> None:
    """Until the embedded scene's script has made its canvas and connected to the scene."""
    canvas = page.frame_locator("#scene-frame-wrap iframe").locator("canvas").first
    canvas.wait_for(state="attached", timeout=60_000)
    wait_until(lambda: scene_clients(server) >= 1)


def count_submits(page) -> None:
    """Count the run form's submit events in ``window.submits``. Registered after the
    dashboard's own handler, it counts a submit once that handler has run."""
    page.evaluate(
        "() => { window.submits = 0; document.querySelector('#run-form')"
        ".addEventListener('submit', () => { window.submits += 1; }); }"
    )


def requests_reported(page) -> None:
    """Until Playwright has reported every request the page sent so far: it reports them in
    the order they were sent, so a request sent now is reported after all of them."""
    with page.expect_request(lambda r: r.url.endswith("/api/health?barrier")):
        page.evaluate("() => { fetch('/api/health?barrier'); }")


def watch_posts(page, path: str) -> list:
    seen: list = []
    page.on(
        "request",
        lambda req: seen.append(req) if req.method == "POST" and req.url.endswith(path) else None,
    )
    return seen


LIVE_STATE = """() => ({
    status: document.querySelector('#live-status').textContent,
    progress: Number(document.querySelector('#progress').getAttribute('aria-valuenow')),
    points: Number(document.querySelector('#live-plot').dataset.points || 0),
    drawn: (document.querySelector('#live-plot').data || [{x: []}])[0].x.length,
})"""
# Resolves when the run view shows something else than `prev` (a LIVE_STATE).
LIVE_CHANGED = f"""prev => {{
    const s = ({LIVE_STATE})();
    return s.status !== prev.status || s.progress !== prev.progress || s.drawn !== prev.drawn;
}}"""


def test_launch_watch_live_then_metrics(live_server, page) -> None:
    posts = watch_posts(page, "/api/runs")
    open_dashboard(page, live_server)
    page.click(f'[data-controller="{LIVE_RUN["controller"]}"]')
    assert "learning" in page.locator("#ctrl-title").inner_text().lower()
    page.wait_for_selector("#ctrl-law[data-rendered]")
    assert page.locator("#ctrl-law").get_attribute("data-rendered") == "mathjax"
    assert page.locator("#ctrl-law svg").count() >= 1  # typeset, not raw LaTeX
    kp = page.locator('[data-field="kp"] input')
    assert kp.input_value() == "300"  # the report's default, from the schema
    for name, value in LIVE_PARAMS.items():
        page.locator(f'[data-field="{name}"] input').fill(value)
    page.locator('[data-field="duration"] input').fill(str(LIVE_RUN["duration"]))
    page.locator('[data-field="output_rate"] input').fill(str(LIVE_RUN["output_rate"]))
    kp.press("Enter")  # Enter submits the form

    # While it runs: the bar moves and the plot gains points (observed from outside the page).
    seen = []
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        s = page.evaluate(LIVE_STATE)
        if s["status"] == "running" and 0 < s["progress"] < 100 and s["drawn"] > 0:
            if not seen:
                screenshot(page, "dashboard-live-running-wide")
            seen.append(s)
        if s["status"] not in ("", "queued", "running"):
            break
        page.wait_for_function(LIVE_CHANGED, arg=s, timeout=60_000)
    assert len(seen) >= 2, f"the run was seen running with data only {len(seen)} times"
    assert seen[-1]["progress"] > seen[0]["progress"]
    assert seen[-1]["drawn"] > seen[0]["drawn"]
    page.wait_for_selector('#live-body[data-state="final"]', timeout=60_000)
    final = page.evaluate(LIVE_STATE)
    assert final["status"] == "completed"
    assert final["progress"] == 100

    # Exactly one run was requested, with the changed gains.
    assert len(posts) == 1
    body = json.loads(posts[0].post_data)
    assert body["controller"] == LIVE_RUN["controller"]
    assert body["params"]["kp"] == 400
    assert body["params"]["gamma"] == 0.01
    run_id = page.locator("#live-body").get_attribute("data-run")
    info = httpx.get(f"{live_server.url}/api/runs/{run_id}", timeout=10).json()
    assert info["status"] == "completed"
    assert info["config"]["params"]["kp"] == 400
    # The plot holds every stored sample (streamed, then completed from /data).
    assert final["drawn"] == len(run_data(live_server, run_id)["t"])

    # The metrics table shows the stored metrics, joint by joint.
    page.locator(".metrics-table").wait_for()
    for name in ("final_error", "settling_time", "overshoot", "rms_error", "peak_torque"):
        tds = page.locator(f'.metrics-table tr[data-metric="{name}"] td')
        cells = tds.all_inner_texts()
        titles = tds.evaluate_all("tds => tds.map(td => td.title)")
        assert len(cells) == 6, name
        for shown, title, stored in zip(cells, titles, info["metrics"][name], strict=True):
            if stored is None:
                assert shown in ("—", "not settled"), name
            else:  # four significant digits shown (six columns fit), all of them on hover
                assert math.isclose(float(shown), stored, rel_tol=6e-4, abs_tol=1e-12), name
                assert math.isclose(float(title), stored, rel_tol=1e-12, abs_tol=1e-15), name
    # ILC: the theoretical Kp bound and the iterations.
    bound = info["info"]["ilc_bound"]
    alpha = page.locator('[data-ilc-bound] [data-info="alpha"]').inner_text()
    assert math.isclose(float(alpha.split()[0]), bound["alpha"], rel_tol=1e-4)
    updates = [e for e in info["events"] if e["kind"] == "ilc_update"]
    assert len(updates) >= LIVE_RUN["duration"] / 0.05 - 1  # one every 50 ms
    assert f"ILC iterations ({len(updates)})" in page.locator("#metrics").text_content()
    last_row = page.locator(".ilc-table tbody tr").last.locator("td").all_inner_texts()
    assert int(last_row[0]) == updates[-1]["data"]["iteration"]
    for kind in ("errors", "torques", "joints"):
        page.click(f'[data-plot="{kind}"]')
        assert page.locator("#live-plot").evaluate("d => d.data.length") >= 6
    screenshot(page, "dashboard-control-wide")


def test_invalid_gain_shows_error_and_sends_nothing(live_server, page) -> None:
    posts = watch_posts(page, "/api/runs")
    open_dashboard(page, live_server)
    count_submits(page)
    page.click('[data-controller="pd"]')
    kp = page.locator('[data-field="kp"] input')
    err = page.locator('[data-field="kp"] .err')

    kp.fill("-5")
    assert "at least 0" in err.inner_text()
    assert kp.get_attribute("aria-invalid") == "true"
    page.click("#launch")
    kp.fill("abc")
    assert "number" in err.inner_text().lower()
    kp.press("Enter")
    qd1 = page.locator('[data-field="qd"] input').first
    qd1.fill("7")  # beyond the 2 pi joint range
    assert "J1" in page.locator('[data-field="qd"] .err').inner_text()
    page.click("#launch")
    summary = page.locator("#form-summary")
    assert summary.is_visible()
    assert "Not launched" in summary.inner_text()
    screenshot(page, "dashboard-invalid-gain-wide")
    # The three submits were handled, and any request they sent would have been seen.
    page.wait_for_function("() => window.submits === 3")
    requests_reported(page)
    assert posts == []

    # Fixed values clear the messages; the server's own refusal shows next to its field.
    kp.fill("300")
    qd1.fill("0.5")
    assert err.inner_text() == ""
    page.locator('[data-field="duration"] input').fill("100000")
    page.click("#launch")
    dur_err = page.locator('[data-field="duration"] .err')
    dur_err.wait_for(state="visible")
    assert "60" in dur_err.inner_text()  # the server's limit, in its words
    assert page.locator(".notice").first.is_visible()
    assert len(posts) == 1


def test_history_overlay_open_download_delete(live_server, page, tmp_path) -> None:
    a = post_run(live_server, {"controller": "pd", **SHORT})
    b = post_run(live_server, {"controller": "pd_gravity", **SHORT})
    c = post_run(live_server, {"controller": "task_pd", **SHORT})  # Cartesian: no joint q_d
    for run_id in (a, b, c):
        assert wait_finished(live_server, run_id)["status"] == "completed"
    open_dashboard(page, live_server, "runs")
    rows = {rid: page.locator(f'#runs-body tr[data-run="{rid}"]') for rid in (a, b, c)}
    for row in rows.values():
        row.wait_for()
        assert "completed" in row.locator(".chip").text_content()
    # The final error has its unit on each row: joint space [rad], or task space [m] for a
    # Cartesian run (whose stored metrics have no joint-space final error at all).
    cart = httpx.get(f"{live_server.url}/api/runs/{c}", timeout=10).json()["metrics"]
    assert cart.get("final_error") is None and cart["task_final_error"] is not None
    assert rows[a].locator("[data-final-error]").inner_text().endswith(" rad")
    assert rows[c].locator("[data-final-error]").inner_text().endswith(" m")

    # Overlay the two runs on the same axes.
    for rid in (a, b):
        rows[rid].locator('input[type="checkbox"]').check()
    page.click("#overlay-btn")
    page.wait_for_selector('#overlay-plot[data-traces="2"]')
    traces = page.locator("#overlay-plot").evaluate(
        "d => d.data.map(t => ({name: t.name, n: t.x.length}))"
    )
    for rid, trace in zip((a, b), traces, strict=True):
        assert rid[:8] in trace["name"]
        assert trace["n"] == len(run_data(live_server, rid)["t"])
    # PD without gravity compensation keeps an offset that PD + g(q) does not.
    page.select_option("#overlay-signal", "enorm")
    last = page.locator("#overlay-plot").evaluate("d => d.data.map(t => t.y[t.y.length - 1])")
    assert last[0] > 10 * last[1]
    # Units keep their case in the headers ([M] would be mega): metres and radians.
    head = page.locator("#overlay-metrics thead").inner_text()
    assert "Final error [rad]" in head and "Final task-space error [m]" in head
    screenshot(page, "dashboard-runs-wide")

    # Download the CSV: its header and row count match the stored run.
    with page.expect_download() as dl:
        rows[a].get_by_role("link", name=f"Download run {a} as CSV").click()
    path = tmp_path / "run.csv"
    dl.value.save_as(path)
    table = list(csv.reader(io.StringIO(path.read_text())))
    header, body = table[0], table[1:]
    data = run_data(live_server, a)
    assert header[0] == "t"
    assert {"q1", "q6", "tau1", "tau6"} <= set(header)
    assert len(body) == len(data["t"])
    assert math.isclose(float(body[-1][0]), data["t"][-1], rel_tol=1e-9, abs_tol=1e-12)
    with page.expect_download() as dl:
        rows[a].get_by_role("link", name=f"Download run {a} as JSON").click()
    dl.value.save_as(tmp_path / "run.json")
    assert len(json.loads((tmp_path / "run.json").read_text())["t"]) == len(data["t"])

    # Open the old run: the run view shows it with its metrics.
    rows[b].get_by_role("button", name=f"Open run {b}").click()
    page.wait_for_selector('#live-body[data-state="final"]')
    assert b[:8] in page.locator("#live-id").inner_text()
    page.locator(".metrics-table").wait_for()

    # The Cartesian run: no empty joint-error panel, its error is under "Task space"; in an
    # overlay of joint-error norms its legend entry says it has none (not a line at zero).
    page.click("#tab-runs")
    rows[c].get_by_role("button", name=f"Open run {c}").click()
    page.wait_for_selector(f'#live-body[data-state="final"][data-run="{c}"]')
    kinds = page.locator("#plot-tabs [data-plot]").evaluate_all("bs => bs.map(b => b.dataset.plot)")
    assert kinds == ["joints", "torques", "task"]
    page.click("#tab-runs")
    rows[c].locator('input[type="checkbox"]').check()
    page.click("#overlay-btn")
    page.wait_for_selector('#overlay-plot[data-traces="3"]')
    names = page.locator("#overlay-plot").evaluate("d => d.data.map(t => t.name)")
    assert [("no data" in n) for n in names] == [False, False, True]

    # Delete: two clicks (confirm), then it is gone from the page and the API.
    page.click("#tab-runs")
    delete = rows[a].get_by_role("button", name=f"Delete run {a}")
    delete.click()
    assert "Confirm" in delete.inner_text()
    delete.click()
    rows[a].wait_for(state="detached")
    assert httpx.get(f"{live_server.url}/api/runs/{a}", timeout=10).status_code == 404


def test_kinematics_pose_ik_and_singularity(live_server, page) -> None:
    open_dashboard(page, live_server, "kinematics")
    page.check("#unit-rad", force=True)
    q = [0.4, -1.1, 1.3, -0.7, 1.2, 0.3]
    for j, v in enumerate(q):
        page.locator(f'[data-field="q{j + 1}"] input').fill(str(v))
    page.locator('[data-field="q6"] input').press("Enter")
    page.wait_for_selector('[data-fk="position"]')
    page.wait_for_selector('[data-sing="regular"]')

    # Pose -> the eight solutions; one of them is the configuration we started from.
    page.click("#fk-to-ik")
    page.click("#ik-form button[type=submit]")
    page.wait_for_selector('[data-ik="reachable"]')
    rows = page.locator(".ik-table tbody tr")
    assert rows.count() == 8
    assert page.locator(".ik-table td.valid-yes").count() == 8
    labels = {tuple(rows.nth(k).locator("td.lbl").all_inner_texts()) for k in range(8)}
    assert len(labels) == 8  # eight distinct branches
    solutions = [
        [float(x) for x in rows.nth(k).locator("td.num").all_inner_texts()] for k in range(8)
    ]
    assert min(max(abs(a - b) for a, b in zip(s, q, strict=True)) for s in solutions) < 2e-3
    screenshot(page, "dashboard-kinematics-wide")

    # A pose 2 m away is out of reach of a 0.9 m arm.
    pos = page.locator("#ik-pos input")
    pos.nth(0).fill("2.0")
    pos.nth(1).fill("0.0")
    pos.nth(2).fill("0.5")
    pos.nth(2).press("Enter")
    page.wait_for_selector('[data-ik="unreachable"]')
    assert "Unreachable" in page.locator('[data-ik="unreachable"]').inner_text()
    assert page.locator(".ik-table td.valid-no").count() == 8
    screenshot(page, "dashboard-kinematics-unreachable-wide")

    # q5 = 0 aligns the joint-4 and joint-6 axes: a wrist singularity, exactly (the angle
    # between the axes is 0, so det J = 0): "singular", not merely near.
    page.locator('[data-field="q5"] input').fill("0")
    page.locator('[data-field="q5"] input').press("Enter")
    page.wait_for_selector('[data-sing="singular"]')
    assert "singular" in page.locator('[data-factor="wrist"] .chip').text_content()
    assert "Singular (wrist)" in page.locator('[data-sing="singular"]').inner_text()
    # q3 = 0 stretches the arm: the elbow singularity joins it.
    page.locator('[data-field="q3"] input').fill("0")
    page.locator('[data-field="q3"] input').press("Enter")
    page.wait_for_function(
        "() => /elbow and wrist/.test(document.querySelector('[data-sing=singular]').textContent)"
    )


@pytest.fixture
def own_server(tmp_path):
    """A server of this test's own: playing a run changes the scene every client shares."""
    server = serve(tmp_path / "data")
    try:
        yield server
    finally:
        server.stop(signal.SIGINT)


def test_scene_embedded_and_plays_a_run(own_server, page) -> None:
    live_server = own_server
    run_id = post_run(live_server, {"controller": "pd_gravity", **SHORT})
    wait_finished(live_server, run_id)
    open_dashboard(page, live_server, "scene")
    frame = page.locator("#scene-frame-wrap iframe")
    frame.wait_for()
    src = frame.get_attribute("src").rstrip("/")
    assert src == live_server.scene_url.rstrip("/")
    assert page.locator("#scene-open").get_attribute("href").rstrip("/") == src
    scene_drawn(page, live_server)
    screenshot(page, "dashboard-scene-wide", full_page=False)

    page.click("#tab-runs")
    page.locator(f'#runs-body tr[data-run="{run_id}"]').get_by_role("button", name="Open").click()
    page.wait_for_selector('#live-body[data-state="final"]')
    with page.expect_response(lambda r: r.url.endswith("/api/scene/playback")) as resp:
        page.click("#live-play")
    assert resp.value.status == 200
    assert page.locator("#view-scene").is_visible()
    scene = httpx.get(f"{live_server.url}/api/scene", timeout=10).json()["state"]
    assert scene["mode"] == "playback"
    assert run_id in json.dumps(scene["playback"])


def test_every_view_fits_a_narrow_screen(live_server, browser) -> None:
    run_id = post_run(live_server, {"controller": "task_pd", **SHORT})
    wait_finished(live_server, run_id)
    context = browser.new_context(viewport={"width": 400, "height": 860})
    page = context.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    try:
        open_dashboard(page, live_server, "runs")
        page.locator(f'#runs-body tr[data-run="{run_id}"]').get_by_role(
            "button", name="Open"
        ).click()
        page.wait_for_selector("#live-status.completed")
        # One column: the run panel, far below the catalog and the form, is brought into view.
        top = page.locator("#live-title").evaluate("e => e.getBoundingClientRect().top")
        assert 0 <= top < 860, f"the opened run is off screen (at {top} px)"
        page.click('[data-plot="task"]')
        page.wait_for_selector('#live-plot[data-kind="task"]')
        # What each view shows once its content is in: its width is measured then.
        shown = {
            "control": '#live-plot[data-kind="task"]',
            "runs": f'#runs-body tr[data-run="{run_id}"]',
            "kinematics": "[data-ik] + .table-wrap",
            "scene": "#scene-frame-wrap iframe",
        }
        for view in ("control", "runs", "kinematics", "scene"):
            page.click(f"#tab-{view}")
            if view == "kinematics":
                page.click("#fk-form button[type=submit]")
                page.wait_for_selector("[data-sing]")
                page.click("#fk-to-ik")
                page.click("#ik-form button[type=submit]")
                page.wait_for_selector("[data-ik]")
            page.locator(f"#view-{view}").wait_for(state="visible")
            page.locator(f"#view-{view} {shown[view]}").first.wait_for(state="visible")
            width = page.evaluate("document.documentElement.scrollWidth")
            assert width <= 400, f"{view} is {width} px wide at a 400 px screen"
            screenshot(page, f"dashboard-{view}-narrow", full_page=view != "scene")
        assert errors == [], errors
    finally:
        context.close()


def test_page_loads_nothing_from_elsewhere(live_server, page) -> None:
    urls: list[str] = []
    page.on("request", lambda req: urls.append(req.url))
    open_dashboard(page, live_server)
    page.wait_for_selector("#ctrl-law[data-rendered=mathjax]")
    for view in ("runs", "kinematics", "scene"):
        page.click(f"#tab-{view}")
    page.locator("#scene-frame-wrap iframe").wait_for()
    scene_drawn(page, live_server)  # by then the scene's page has asked for all it needs
    local = (live_server.url, live_server.scene_url, "data:", "blob:")
    assert urls
    assert [u for u in urls if not u.startswith(local)] == []
    # The vendored libraries come from installed wheels, and nothing else is served there.
    assert any(u.endswith("/vendor/plotly.min.js") for u in urls)
    assert any("/vendor/mathjax/" in u for u in urls)
    r = httpx.get(f"{live_server.url}/vendor/mathjax/..%2F..%2F..%2Fpyproject.toml", timeout=10)
    assert r.status_code == 404


def test_report_experiment_in_one_click(live_server, page) -> None:
    posts = watch_posts(page, "/api/runs")
    scenarios = httpx.get(f"{live_server.url}/api/scenarios", timeout=10).json()
    scenario = next(s for s in scenarios if s["section"] == "4.1.2")
    open_dashboard(page, live_server)
    page.click(f'[data-scenario="{scenario["id"]}"]')
    page.wait_for_selector('#live-body[data-state="final"]', timeout=60_000)
    assert len(posts) == 1
    assert json.loads(posts[0].post_data)["scenario"] == scenario["id"]
    run_id = page.locator("#live-body").get_attribute("data-run")
    info = httpx.get(f"{live_server.url}/api/runs/{run_id}", timeout=10).json()
    assert info["status"] == "completed"
    assert info["config"]["controller"] == scenario["controller"]
    assert "4.1.2" in page.locator("#live-name").inner_text()
    # The report's claim for 4.1.2: with exact gravity compensation the error vanishes.
    final = page.locator('.metrics-table tr[data-metric="final_error"] td').all_inner_texts()
    assert max(abs(float(x)) for x in final) < 1e-3
