"""The adaptive laws in the dashboard (real headless Chromium against a real ``ur5 serve``):
the catalog lists them with their typeset law, and an adaptive run gets a parameter-estimate
plot whose lines are the stored estimate's relative changes (from the run's own data)."""

from __future__ import annotations

import time

import httpx
import numpy as np
import pytest

from .conftest import screenshot

pytestmark = pytest.mark.e2e

RUN = {"controller": "adaptive_slotine_li", "duration": 2.0, "output_rate": 50.0,
       "model": {"scale": {"mass": 0.9, "inertia": 0.9}}}  # fmt: skip


def _finished(server, run_id: str) -> None:
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        status = httpx.get(f"{server.url}/api/runs/{run_id}", timeout=10).json()["status"]
        if status not in ("queued", "running"):
            assert status == "completed"
            return
        time.sleep(0.1)
    raise AssertionError("the adaptive run did not finish")


def test_adaptive_run_plots_its_parameter_estimate(live_server, page) -> None:
    r = httpx.post(f"{live_server.url}/api/runs", json=RUN, timeout=30)
    assert r.status_code == 202, r.text
    run_id = r.json()["id"]
    _finished(live_server, run_id)
    page.goto(f"{live_server.url}/#control")
    page.wait_for_selector("body[data-ready=true]", timeout=30_000)
    page.click('[data-controller="adaptive_slotine_li"]')
    assert "slotine" in page.locator("#ctrl-title").inner_text().lower()
    page.wait_for_selector("#ctrl-law[data-rendered=mathjax]")

    page.click("#tab-runs")
    page.locator(f'#runs-body tr[data-run="{run_id}"]').get_by_role("button", name="Open").click()
    page.wait_for_selector(f'#live-body[data-state="final"][data-run="{run_id}"]')
    page.click('#plot-tabs [data-plot="estimate"]')
    page.wait_for_selector('#live-plot[data-kind="estimate"]')
    lines = page.evaluate("document.querySelector('#live-plot').data.map(tr => tr.y)")
    theta = np.array(httpx.get(f"{live_server.url}/api/runs/{run_id}/data", timeout=30)
                     .json()["theta_hat"])  # fmt: skip
    assert len(lines) == theta.shape[1] == 36
    base = theta[0]
    scale = np.maximum(np.abs(base), 1e-3 * np.abs(base).max())
    want = (theta[-1] - base) / scale
    got = np.array([y[-1] for y in lines])
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)
    assert np.abs(want).max() > 1e-3  # the estimate moved: the plot is not flat
    screenshot(page, "dashboard-adaptive-estimate-wide")


def test_identification_tab_shows_estimates_against_the_true_parameters(live_server, page) -> None:
    """The Identification view sends the form's request and tabulates the answer: the
    'true' column is the payload plant's base parameters (computed here), the errors are
    within a few standard deviations."""
    from ur5core import UR5Params
    from ur5core.regressor import base_parameters

    posts: list = []
    page.on("request", lambda r: posts.append(r) if r.method == "POST" and
            r.url.endswith("/api/identification/jobs") else None)  # fmt: skip
    polls: list = []
    page.on("response", lambda r: polls.append(r.json()) if r.request.method == "GET" and
            "/api/identification/jobs/" in r.url else None)  # fmt: skip
    page.goto(f"{live_server.url}/#identification")
    page.wait_for_selector("body[data-ready=true]", timeout=30_000)
    assert page.locator("#view-identification").is_visible()
    page.fill("#idn-payload", "2")
    page.fill("#idn-iterations", "3")
    with page.expect_response(lambda r: r.url.endswith("/api/identification/jobs"),
                              timeout=120_000) as answer:  # fmt: skip
        page.click("#idn-form button[type=submit]")
    assert answer.value.status == 202
    # the job's progress is shown while it runs: a bar whose value the polls set
    page.wait_for_selector("#idn-progress", timeout=30_000)
    screenshot(page, "dashboard-identification-progress-wide")
    page.wait_for_selector('#idn-result[data-state="done"]', timeout=180_000)
    assert len(posts) == 1
    job = httpx.get(live_server.url + answer.value.json()["urls"]["self"], timeout=30).json()
    assert job["status"] == "done" and job["progress"] == 1.0
    progress = [p["progress"] for p in polls]
    assert progress == sorted(progress) and progress[-1] == 1.0
    api = job["result"]
    body = posts[0].post_data_json
    assert body["plant"] == {"payload": {"mass": 2}} and body["excitation"]["max_iterations"] == 3
    rows = page.locator("#idn-table tbody tr")
    assert rows.count() == 36 + 12
    true = base_parameters(UR5Params().with_payload(2.0)).values
    shown = [
        float(x) for x in page.locator("#idn-table tbody tr td:nth-child(5)").all_inner_texts()
    ]
    np.testing.assert_allclose(shown[:36], true, rtol=1e-3)  # printed with four digits
    z = [float(x) for x in page.locator("#idn-table tbody tr td:nth-child(6)").all_inner_texts()]
    assert np.mean(np.abs(z) <= 3.0) >= 0.9, z
    # the torque-prediction plot: measured and predicted torque of 6 joints, their RMS labels
    # are the API's validation RMS, and the plotted lines are the API's validation series
    page.wait_for_selector("#idn-torque-plot[data-rendered=true]")
    traces = page.evaluate(
        "document.querySelector('#idn-torque-plot').data.map(tr => [tr.name, tr.yaxis, tr.y])"
    )
    assert sorted({t[1] for t in traces}) == sorted(["y", *[f"y{j}" for j in range(2, 7)]])
    assert [t[0] for t in traces] == ["measured", "predicted"] * 6
    series = api["validation_series"]
    for j in range(6):
        np.testing.assert_allclose(traces[2 * j][2], np.array(series["measured"])[:, j])
        np.testing.assert_allclose(traces[2 * j + 1][2], np.array(series["predicted"])[:, j])
    labels = page.locator("#idn-rms li")
    assert labels.count() == 6
    rms = [float(x) for x in labels.evaluate_all("ls => ls.map(l => l.dataset.rms)")]
    np.testing.assert_allclose(rms, api["validation_rms"], rtol=1e-12)
    printed = [float(x.split(":")[1].split()[0]) for x in labels.all_inner_texts()]
    np.testing.assert_allclose(printed, api["validation_rms"], rtol=1e-3)  # four digits
    # an independent check of the RMS: recomputed from the plotted series (stride 1 here)
    assert series["stride"] == 1
    err = np.array(series["predicted"]) - np.array(series["measured"])
    np.testing.assert_allclose(np.sqrt(np.mean(err**2, axis=0)), rms, rtol=1e-9)
    titles = page.evaluate(
        "document.querySelector('#idn-torque-plot').layout.annotations.map(a => a.text)"
    )
    assert [t.split(":")[0] for t in titles] == [f"joint {j}" for j in range(1, 7)]
    screenshot(page, "dashboard-identification-wide")

    # "Use this model": the Control form's runs carry the identified links as their model
    page.click("#idn-use")
    assert page.locator("#view-control").is_visible()
    page.click('[data-controller="fbl_pd"]')
    note = page.locator("#model-source")
    assert note.is_visible() and note.get_attribute("data-model") == "identified"
    assert "2 kg payload" in note.inner_text()
    page.locator('[data-field="duration"] input').fill("0.5")
    with page.expect_request(lambda r: r.method == "POST" and r.url.endswith("/api/runs")) as rq:
        page.click("#launch")
    sent = rq.value.post_data_json
    assert sent["controller"] == "fbl_pd" and sent["model"]["links"] == api["model"]
    run_id = rq.value.response().json()["id"]
    _finished(live_server, run_id)
    stored = httpx.get(f"{live_server.url}/api/runs/{run_id}", timeout=10).json()["request"]
    assert stored["model"]["links"] == api["model"]
    screenshot(page, "dashboard-control-identified-model-wide")
    page.click("#model-clear")
    assert not note.is_visible() and note.get_attribute("data-model") == "nominal"


def test_a_negative_payload_is_the_servers_error_not_the_bare_arm(live_server, page) -> None:
    """A payload the server refuses is sent as typed and its 422 is shown, naming the field;
    the tab does not quietly identify the bare arm instead."""
    page.goto(f"{live_server.url}/#identification")
    page.wait_for_selector("body[data-ready=true]", timeout=30_000)
    page.fill("#idn-payload", "-1")
    with page.expect_response(lambda r: r.url.endswith("/api/identification/jobs"),
                              timeout=60_000) as answer:  # fmt: skip
        page.click("#idn-form button[type=submit]")
    assert answer.value.status == 422
    sent = answer.value.request.post_data_json
    assert sent["plant"] == {"payload": {"mass": -1}}
    failure = page.locator("#idn-result .callout.bad")
    failure.wait_for(timeout=30_000)
    assert "mass" in failure.inner_text()


def test_cancel_stops_the_identification_job_and_frees_the_form(live_server, page) -> None:
    """The progress bar's Cancel ends the running job (the server says ``cancelled``, the
    design not finished) and the form can be sent again; a cancel that fails to reach the
    server is said and can be retried."""
    page.goto(f"{live_server.url}/#identification")
    page.wait_for_selector("body[data-ready=true]", timeout=30_000)
    page.fill("#idn-iterations", "21")  # the longest design the form allows: tens of seconds
    with page.expect_response(lambda r: r.url.endswith("/api/identification/jobs"),
                              timeout=60_000) as answer:  # fmt: skip
        page.click("#idn-form button[type=submit]")
    url = live_server.url + answer.value.json()["urls"]["self"]
    page.wait_for_selector('#idn-progress[data-stage="design"]', timeout=60_000)
    assert page.locator("#idn-form button[type=submit]").is_disabled()
    screenshot(page, "dashboard-identification-running-wide")
    # A cancel that never reaches the server (the connection fails) says so and can be
    # tried again; the job goes on meanwhile.
    page.route("**/cancel", lambda route: route.abort("connectionfailed"))
    page.click("#idn-cancel")
    page.wait_for_function("document.querySelector('#idn-cancel-note').textContent !== ''")
    assert page.locator("#idn-cancel").is_enabled()
    assert httpx.get(url, timeout=10).json()["status"] == "running"
    page.unroute("**/cancel")
    with page.expect_response(lambda r: r.url.endswith("/cancel"), timeout=30_000) as cancel:
        page.click("#idn-cancel")
    assert cancel.value.status == 202
    page.wait_for_selector('#idn-result[data-state="cancelled"]', timeout=60_000)
    job = httpx.get(url, timeout=10).json()
    assert job["status"] == "cancelled" and job["progress"] < 0.8 and job["result"] is None
    assert "cancelled" in page.locator("#idn-result").inner_text()
    assert page.locator("#idn-form button[type=submit]").is_enabled()
    screenshot(page, "dashboard-identification-cancelled-wide")
