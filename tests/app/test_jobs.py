"""The job table (:mod:`app.jobs`) against its contract: a failed job carries the status and
body the same request would get from the app's handlers (checked against the literal bodies
the API answers), a 500 leaks only an error_id and is logged, shutdown stops a running job at
its next report, and Retry-After is the running job's expected remaining time."""

from __future__ import annotations

import logging
import threading
import time

from fastapi.testclient import TestClient

from app.errors import QueueFullError
from app.jobs import JobTable
from app.main import create_app
from ur5core.errors import InvalidParameterError

from .conftest import make_settings


def _finished(table: JobTable, job_id: str, timeout: float = 30.0) -> dict:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        view = table.get(job_id)
        if view["status"] in ("done", "failed"):
            return view
        time.sleep(0.02)
    raise AssertionError(view)


def _raise(exc: Exception):
    def fn(report):
        raise exc

    return fn


def test_a_library_error_fails_the_job_with_the_apis_422():
    table = JobTable(queue_size=2)
    try:
        view = _finished(table, table.submit("t", _raise(InvalidParameterError("bad q")))["id"])
    finally:
        table.shutdown()
    # What POST /api/identification answers a UR5Error with (app.errors): 422, loc body.
    assert view["error"] == {"status": 422, "detail": [
        {"loc": ["body"], "msg": "bad q", "type": "InvalidParameterError"}]}  # fmt: skip


def test_an_unexpected_error_is_logged_and_answers_only_an_error_id(caplog):
    table = JobTable(queue_size=2)
    try:
        with caplog.at_level(logging.ERROR, logger="ur5studio.api"):
            job = table.submit("t", _raise(RuntimeError("secret path /x/y")))
            view = _finished(table, job["id"])
    finally:
        table.shutdown()
    error = view["error"]
    assert set(error) == {"status", "detail", "error_id"}
    assert error["status"] == 500 and error["detail"] == "internal error"
    assert "secret" not in str(error)
    logged = [r for r in caplog.records if error["error_id"] in r.getMessage()]
    assert logged and logged[0].exc_info is not None  # the traceback is in the log


def test_shutdown_stops_a_running_job_at_its_next_report():
    table = JobTable(queue_size=2)
    started = threading.Event()

    def long_job(report):  # ~60 s of work reporting every 10 ms
        started.set()
        for k in range(6000):
            report(k / 6000, "design")
            time.sleep(0.01)
        return "finished"

    running = table.submit("t", long_job)
    queued = table.submit("t", long_job)
    assert started.wait(10)
    t0 = time.monotonic()
    table.shutdown()
    took = time.monotonic() - t0
    assert took < 3.0  # one report step (10 ms), not the job's 60 s
    for job in (running, queued):
        view = table.get(job["id"])
        assert view["status"] == "failed" and view["error"]["status"] == 503


def test_retry_after_is_the_running_jobs_remaining_time():
    table = JobTable(queue_size=1)
    gate = threading.Event()
    try:
        table._durations = [30.0]  # the last jobs took 30 s each
        table.submit("t", lambda report: gate.wait(30))
        table.submit("t", lambda report: None)  # the one queued place
        time.sleep(0.5)
        try:
            table.submit("t", lambda report: None)
        except QueueFullError as exc:
            retry = exc.retry_after
        else:
            raise AssertionError("the queue was not full")
        # The place frees when the running job ends: 30 s after it started, ~0.5 s ago.
        assert 29 <= retry <= 30
    finally:
        gate.set()
        table.shutdown()


def test_synchronous_identification_shares_the_queue_bound(tmp_path):
    app = create_app(make_settings(tmp_path, queue_size=0))
    gate = threading.Event()
    with TestClient(app) as c:
        try:
            app.state.identification_jobs.submit("t", lambda report: gate.wait(30))
            r = c.post("/api/identification", json={})
            assert r.status_code == 429 and int(r.headers["Retry-After"]) >= 1
        finally:
            gate.set()
