"""Every run's cost is bounded before it starts, and in wall-clock time while it runs
(issue 13, item 2)."""

from __future__ import annotations

import time

import pytest
from fastapi.testclient import TestClient

from app.errors import FieldError
from app.main import create_app
from app.runs.spec import normalize
from app.schemas import RunRequest

from .conftest import in_flight, make_settings, wait_status


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    # A run_timeout of 1 s: the timeout test's run needs far longer than that.
    settings = make_settings(tmp_path_factory.mktemp("limits"), run_timeout=1.0)
    with TestClient(create_app(settings)) as c:
        assert c.app.state.runs.wait_ready(120)
        yield c


def _refused(client: TestClient, body: dict) -> dict:
    t0 = time.monotonic()
    r = client.post("/api/runs", json=body)
    elapsed = time.monotonic() - t0
    assert r.status_code == 422, r.text
    assert elapsed < 10, "refusing must not run the simulation"
    return r.json()["detail"][0]


def test_the_issues_heavy_request_is_refused_with_the_limit_and_how_to_change_it(client):
    body = {
        "controller": "fbl_pid",
        "duration": 60,
        "control_rate": 16666,
        "plant": {"armature": 0.5},
        "output_rate": 200,
    }
    detail = _refused(client, body)
    assert detail["loc"] == ["body", "control_rate"]
    # 60 s x 16666 Hz = 999960 control steps, against the default budget of 120000.
    assert "999960" in detail["msg"] and "120000" in detail["msg"]
    assert "UR5_MAX_CONTROL_SAMPLES" in detail["msg"]
    assert client.get("/api/health").json()["workers"]["busy"] == 0


def test_a_tiny_duration_is_refused(client):
    detail = _refused(client, {"controller": "pd", "duration": 1e-300})
    assert detail["loc"] == ["body", "duration"]


@pytest.mark.parametrize("name", ["mass", "com", "inertia"])
def test_a_tiny_scale_factor_is_refused(client, name):
    detail = _refused(client, {"controller": "pd", "plant": {"scale": {name: 1e-300}}})
    assert detail["loc"][:4] == ["body", "plant", "scale", name]


def test_the_output_budget_names_its_setting(client, tmp_path):
    detail = _refused(client, {"controller": "pd", "duration": 60, "output_rate": 2000.0 + 1})
    assert detail["loc"] == ["body", "output_rate"]
    # With the defaults 60 s x 2000 Hz is exactly the budget: a smaller one shows the message.
    settings = make_settings(tmp_path, max_samples=1000)
    body = RunRequest(controller="pd", duration=10.0, output_rate=100.0)
    with pytest.raises(FieldError) as caught:
        normalize(body, settings)
    assert caught.value.loc == ["body", "output_rate"]
    assert "1000 (UR5_MAX_SAMPLES)" in str(caught.value.to_detail())


def test_a_run_longer_than_run_timeout_ends_timed_out_with_its_partial_data(client):
    # conftest's IN_FLIGHT: several times the 1 s limit (a continuous 60 s pd_gravity run can
    # finish within it), and stable to its end
    body = in_flight(100.0)
    t0 = time.monotonic()
    run_id = client.post("/api/runs", json=body).json()["id"]
    view = wait_status(client, run_id, timeout=60)
    assert view["status"] == "timed_out", view
    assert "UR5_RUN_TIMEOUT" in view["reason"]
    assert time.monotonic() - t0 < 30
    data = client.get(f"/api/runs/{run_id}/data").json()
    assert 0 < len(data["t"]) == view["n_samples"] < 6001
    assert data["t"][1] == pytest.approx(0.01)
    # The worker is free again: a short run completes.
    short = client.post("/api/runs", json={"controller": "pd", "duration": 0.1}).json()["id"]
    assert wait_status(client, short)["status"] == "completed"


def test_retry_after_is_estimated_from_the_running_runs_progress(tmp_path):
    """With the only worker busy and no queue, Retry-After is when the run is expected to
    end; compared with when it really ends. The run is conftest's IN_FLIGHT (120,000 control
    samples of equal cost, seconds of work at any machine speed; 10,000 took 0.3 s on a fast
    machine, and the estimate rounded to 1 s), still running when the second request
    arrives. The estimate is linear in the progress."""
    settings = make_settings(tmp_path, queue_size=0, run_timeout=600)
    body = in_flight(100.0)
    with TestClient(create_app(settings)) as client:
        assert client.app.state.runs.wait_ready(120)
        run_id = client.post("/api/runs", json=body).json()["id"]
        deadline = time.monotonic() + 120
        while client.get(f"/api/runs/{run_id}").json()["progress"] < 0.3:
            assert time.monotonic() < deadline
            time.sleep(0.05)
        r = client.post("/api/runs", json=body)
        assert r.status_code == 429, r.text
        retry_after = int(r.headers["Retry-After"])
        t0 = time.monotonic()
        wait_status(client, run_id, timeout=300)
        actual = time.monotonic() - t0
        # Within a factor of 2 below (the machine may slow down after the estimate: it is
        # shared) and 5 above; never the constant 1 s it used to be.
        assert retry_after >= 2 and actual / 2 - 0.5 <= retry_after <= 5 * actual + 2, (
            retry_after,
            actual,
        )
