"""Identification as a background job: ``POST /api/identification/jobs`` then polling.

The result is checked against the plant's true base parameters (computed here from the plant
the request describes, noise-free: to 1e-6 relative), the progress against its contract
(non-decreasing, in [0, 1], 1 when done, the stages in the pipeline's order); the queue
bound (429 with Retry-After), a failing job's error and the 422s before queueing on the
job table itself with a job that waits for an event; cancel (a queued job never runs, a
running one stops within its design) and a synchronous request abandoned by its client.
"""

from __future__ import annotations

import json
import socket
import threading
import time

import httpx
import numpy as np
import pytest

from app.errors import FieldError, NotFoundError, QueueFullError
from app.jobs import FINISHED, JobTable
from tests.serving import serve
from ur5core import UR5Params
from ur5core.regressor import base_parameters

FAST = {"harmonics": 3, "period": 6.0, "n_samples": 30, "max_iterations": 4, "n_random": 2}
STAGES = ["queued", "starting", "design", "experiment", "identify", "done"]


def _until(client, url: str, pred, timeout: float = 60.0, seen: list | None = None):
    """The first answer of ``GET url`` that satisfies ``pred`` (every answer appended to
    ``seen``); ``client`` a TestClient or an httpx.Client."""
    end, view = time.monotonic() + timeout, None
    while time.monotonic() < end:
        r = client.get(url)
        assert r.status_code == 200, r.text
        view = r.json()
        if seen is not None:
            seen.append(view)
        if pred(view):
            return view
        time.sleep(0.05)
    raise AssertionError(f"not reached in {timeout} s: {view}")


def _poll(client, url: str, timeout: float = 300.0) -> list[dict]:
    """Every view of the job until it has finished (done, failed or cancelled)."""
    seen: list[dict] = []
    _until(client, url, lambda v: v["status"] in FINISHED, timeout, seen)
    return seen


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


#: The default design: tens of seconds of work, reported per iteration.
LONG = {"validate_on": "none"}


def test_cancel_stops_a_running_job_and_frees_the_worker(client):
    job = client.post("/api/identification/jobs", json=LONG).json()
    url = job["urls"]["self"]
    _until(client, url, lambda v: v["stage"] == "design" and v["progress"] > 0)
    queued = client.post("/api/identification/jobs", json=LONG).json()
    r = client.post(queued["urls"]["self"] + "/cancel")
    assert r.status_code == 202 and r.json()["status"] == "cancelled"  # never started
    r = client.post(url + "/cancel")
    assert r.status_code == 202 and r.json()["id"] == job["id"]
    view = _until(client, url, lambda v: v["status"] != "running", timeout=30)
    assert view["status"] == view["stage"] == "cancelled" and view["result"] is None
    assert view["progress"] < 0.8  # it stopped within the design
    r = client.post(url + "/cancel")
    assert r.status_code == 409 and "already finished (cancelled)" in r.text
    assert client.post("/api/identification/jobs/nope/cancel").status_code == 404
    listed = client.get("/api/identification/jobs").json()
    assert [v["id"] for v in listed[:2]] == [queued["id"], job["id"]]
    assert [v["status"] for v in listed[:2]] == ["cancelled", "cancelled"]
    assert all(v["result"] is None for v in listed)  # summaries: urls.self has the result
    # The one worker is free: a small job runs to its end.
    small = {"excitation": FAST, "measurement": None, "validate_on": "none"}
    done = client.post("/api/identification/jobs", json=small).json()
    assert _poll(client, done["urls"]["self"])[-1]["status"] == "done"


def test_an_abandoned_synchronous_request_cancels_its_job(tmp_path):
    """A real server: the client sends ``POST /api/identification`` on a socket and goes
    away while the design runs; the job (listed by ``GET /api/identification/jobs``) ends
    ``cancelled`` instead of holding the one worker for the rest of its design."""
    srv = serve(tmp_path, {"UR5_SCENE_ENABLED": "false"})
    try:
        body = json.dumps(LONG).encode()
        sock = socket.create_connection(("127.0.0.1", srv.port))
        sock.sendall(b"POST /api/identification HTTP/1.1\r\nHost: x\r\n"
                     b"Content-Type: application/json\r\n"
                     b"Content-Length: %d\r\n\r\n%s" % (len(body), body))  # fmt: skip
        with httpx.Client(base_url=srv.url, timeout=10) as c:
            jobs = _until(  # the job's design has started
                c,
                "/api/identification/jobs",
                lambda js: bool(js) and js[0]["stage"] == "design" and js[0]["progress"] > 0,
            )
            sock.close()
            view = _until(c, jobs[0]["urls"]["self"], lambda v: v["status"] != "running", 30)
            assert view["status"] == "cancelled" and view["progress"] < 0.8, view
    finally:
        srv.stop()
