"""Cancel and delete are separate (issue 13, item 8): ``POST .../cancel`` for queued or
running runs, ``DELETE`` for finished ones only; a cancelled run keeps its partial data."""

from __future__ import annotations

import time

import pytest
from fastapi.testclient import TestClient

from app.main import create_app

from .conftest import in_flight, make_settings, wait_status

LONG = in_flight(200.0)  # conftest: in flight for seconds, stable
LONG_SAMPLES = int(LONG["duration"] * LONG["output_rate"]) + 1  # the whole run's samples
SHORT = {"controller": "pd_gravity", "duration": 0.2, "output_rate": 100.0}


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    settings = make_settings(tmp_path_factory.mktemp("cancel"), run_timeout=600)
    with TestClient(create_app(settings)) as c:
        assert c.app.state.runs.wait_ready(120)
        yield c


def submit(client: TestClient, body: dict) -> str:
    r = client.post("/api/runs", json=body)
    assert r.status_code == 202, r.text
    return r.json()["id"]


def test_cancel_right_after_submit_ends_the_run_cancelled(client):
    run_id = submit(client, LONG)
    r = client.post(f"/api/runs/{run_id}/cancel")  # no wait at all
    assert r.status_code == 202, r.text
    view = wait_status(client, run_id, timeout=60)
    assert view["status"] == "cancelled", view
    # Cancelled before its end: fewer samples than 60 s x 200 Hz.
    assert view["n_samples"] < LONG_SAMPLES


def test_cancel_while_running_keeps_the_partial_data(client):
    run_id = submit(client, LONG)
    deadline = time.monotonic() + 60
    while client.get(f"/api/runs/{run_id}").json()["n_samples"] == 0:
        assert time.monotonic() < deadline, "the run never produced samples"
        time.sleep(0.05)
    assert client.post(f"/api/runs/{run_id}/cancel").status_code == 202
    view = wait_status(client, run_id, timeout=60)
    assert view["status"] == "cancelled"
    data = client.get(f"/api/runs/{run_id}/data").json()
    assert 0 < len(data["t"]) == view["n_samples"] < LONG_SAMPLES
    # The samples are the first ones at 200 Hz: t = k / 200.
    assert data["t"][:3] == pytest.approx([0.0, 0.005, 0.01])


def test_cancel_after_the_end_is_409_and_keeps_the_run(client):
    run_id = submit(client, SHORT)
    assert wait_status(client, run_id)["status"] == "completed"
    r = client.post(f"/api/runs/{run_id}/cancel")
    assert r.status_code == 409
    assert "finished" in r.json()["detail"]
    assert client.get(f"/api/runs/{run_id}").json()["status"] == "completed"
    assert len(client.get(f"/api/runs/{run_id}/data").json()["t"]) == 21


def test_delete_while_running_is_409_then_204_once_finished(client):
    run_id = submit(client, LONG)
    r = client.delete(f"/api/runs/{run_id}")
    assert r.status_code == 409, r.text
    assert "cancel" in r.json()["detail"]
    assert client.get(f"/api/runs/{run_id}").json()["status"] in ("queued", "running")
    assert client.post(f"/api/runs/{run_id}/cancel").status_code == 202
    wait_status(client, run_id, timeout=60)
    assert client.delete(f"/api/runs/{run_id}").status_code == 204
    assert client.get(f"/api/runs/{run_id}").status_code == 404
    assert client.delete(f"/api/runs/{run_id}").status_code == 404


def test_cancel_of_an_unknown_run_is_404(client):
    assert client.post("/api/runs/nosuchrun/cancel").status_code == 404


def test_no_worker_is_killed_after_its_run_ended(client):
    """A cancel that lands as the run ends must not make the service terminate the worker
    (the 10 s grace passes in this test: the pool keeps its processes)."""
    runs = client.app.state.runs
    pids = [w.process.pid for w in runs.pool._workers]
    run_id = submit(client, SHORT)
    wait_status(client, run_id, {"running", "completed"}, timeout=60)
    client.post(f"/api/runs/{run_id}/cancel")  # 202 or 409, depending on the race
    wait_status(client, run_id)
    time.sleep(11)  # past _CANCEL_GRACE
    assert [w.process.pid for w in runs.pool._workers] == pids
    assert runs.workers_status()["alive"] == len(pids)
