"""Identification as a background job: ``POST /api/identification/jobs`` then polling.

The result is checked against the plant's true base parameters (computed here from the plant
the request describes, noise-free: to 1e-6 relative), the progress against its contract
(non-decreasing, in [0, 1], 1 when done, the stages in the pipeline's order); the queue
bound (429 with Retry-After), a failing job's error and the 422s before queueing on the
job table itself with a job that waits for an event.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from app.errors import FieldError, NotFoundError, QueueFullError
from app.jobs import JobTable
from ur5core import UR5Params
from ur5core.regressor import base_parameters

FAST = {"harmonics": 3, "period": 6.0, "n_samples": 30, "max_iterations": 4, "n_random": 2}
STAGES = ["queued", "starting", "design", "experiment", "identify", "done"]


def _poll(client, url: str, timeout: float = 300.0) -> list[dict]:
    seen, end = [], time.monotonic() + timeout
    while time.monotonic() < end:
        r = client.get(url)
        assert r.status_code == 200, r.text
        seen.append(r.json())
        if seen[-1]["status"] in ("done", "failed"):
            return seen
        time.sleep(0.05)
    raise AssertionError(f"job not finished after {timeout} s: {seen[-1]}")


def test_job_identifies_the_payload_plant_with_progress(client):
    body = {"plant": {"payload": {"mass": 2.0}}, "excitation": FAST, "measurement": None,
            "validate_on": "none"}  # fmt: skip
    r = client.post("/api/identification/jobs", json=body)
    assert r.status_code == 202, r.text
    job = r.json()
    assert job["status"] == "queued" and r.headers["location"] == job["urls"]["self"]
    seen = _poll(client, job["urls"]["self"])
    last = seen[-1]
    assert last["status"] == "done", last["error"]
    progress = [s["progress"] for s in seen]
    assert all(0.0 <= p <= 1.0 for p in progress) and progress == sorted(progress)
    assert last["progress"] == 1.0
    order = [STAGES.index(s["stage"]) for s in seen]
    assert order == sorted(order)
    true = base_parameters(UR5Params().with_payload(2.0, np.zeros(3))).values
    values = np.array([p["value"] for p in last["result"]["parameters"][:36]])
    np.testing.assert_allclose(values, true, rtol=1e-6, atol=1e-9)


def test_job_rejects_bad_fields_before_queueing_and_unknown_ids(client):
    r = client.post("/api/identification/jobs", json={"plant": {"armature": [0.1] * 6}})
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"] == ["body", "plant", "armature"]
    r = client.post("/api/identification/jobs", json={"excitation": {"harmonics": 0}})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"][-1] == "harmonics"
    assert client.get("/api/identification/jobs/nope").status_code == 404


def test_job_table_bounds_its_queue_and_reports_failures():
    table = JobTable(queue_size=1, workers=1)
    gate = threading.Event()
    try:
        running = table.submit("t", lambda report: gate.wait(30) and "first")
        queued = table.submit("t", lambda report: "second")
        with pytest.raises(QueueFullError) as full:
            table.submit("t", lambda report: "third")
        assert full.value.retry_after >= 1
        gate.set()

        def bad(report):
            report(0.5, "half")
            raise FieldError(["body", "x"], "no")

        def wait(jobs):
            for _ in range(600):
                views = [table.get(j["id"]) for j in jobs]
                if all(v["status"] in ("done", "failed") for v in views):
                    return views
                time.sleep(0.05)
            raise AssertionError(views)

        views = wait([running, queued])
        views += wait([table.submit("t", bad)])  # a place is free again
        assert [v["result"] for v in views[:2]] == ["first", "second"]
        assert views[2]["status"] == "failed" and views[2]["progress"] == 0.5
        assert views[2]["error"] == {"status": 422, "detail": [
            {"loc": ["body", "x"], "msg": "no", "type": "value_error"}]}  # fmt: skip
        with pytest.raises(NotFoundError):
            table.get("missing")
    finally:
        gate.set()
        table.shutdown()
