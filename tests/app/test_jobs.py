"""The job table (:mod:`app.jobs`) against its contract: a failed job carries the status and
body the same request would get from the app's handlers (checked against the literal bodies
the API answers), a 500 leaks only an error_id and is logged, shutdown and cancel stop a
running job at its next report (cancel a queued one before it runs), and Retry-After is the
running job's expected remaining time."""

from __future__ import annotations

import logging
import threading
import time

import pytest
from fastapi.testclient import TestClient

from app.errors import ConflictError, NotFoundError, QueueFullError
from app.jobs import FINISHED, JobTable
from app.main import create_app
from ur5core.errors import InvalidParameterError

from .conftest import make_settings


def _finished(table: JobTable, job_id: str, timeout: float = 30.0) -> dict:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        view = table.get(job_id)
        if view["status"] in FINISHED:
            return view
        time.sleep(0.01)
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


def test_cancel_ends_a_queued_job_at_once_and_a_running_one_at_its_next_report():
    table = JobTable(queue_size=2)
    started, ran_second = threading.Event(), threading.Event()
    reports = []

    def long_job(report):  # ~60 s of work reporting every 10 ms
        started.set()
        for k in range(6000):
            report(k / 6000, "design")
            reports.append(k)
            time.sleep(0.01)
        return "finished"

    def second(report):
        ran_second.set()
        return "second"

    try:
        running = table.submit("t", long_job)
        queued = table.submit("t", second)
        assert started.wait(10)
        view = table.cancel(queued["id"])  # queued: ends now, never runs
        assert view["status"] == "cancelled" and view["finished"] is not None
        table.cancel(running["id"])
        view = _finished(table, running["id"])
        assert view["status"] == "cancelled" and view["result"] is None
        assert view["error"] is None and len(reports) < 6000  # stopped at a report
        time.sleep(0.2)
        assert not ran_second.is_set()
        # The worker is free again: the next job runs.
        assert _finished(table, table.submit("t", lambda report: "next")["id"])["result"] == "next"
        with pytest.raises(ConflictError, match="already finished"):
            table.cancel(running["id"])
        with pytest.raises(NotFoundError):
            table.cancel("missing")
        assert [v["id"] for v in table.views()][1:] == [queued["id"], running["id"]]
    finally:
        table.shutdown()


def test_a_cancel_after_the_last_report_still_cancels_and_drops_the_result():
    """A job past its last progress report cannot stop early, but must not end ``done``
    after its cancel was accepted (202 ``running``)."""
    table = JobTable(queue_size=2)
    reported, finish = threading.Event(), threading.Event()

    def tail_job(report):
        report(0.92, "validate")  # its last report, then work without one
        reported.set()
        finish.wait(30)
        return "result"

    try:
        job = table.submit("t", tail_job)
        assert reported.wait(10)
        assert table.cancel(job["id"])["status"] == "running"
        finish.set()
        view = _finished(table, job["id"])
        assert view["status"] == view["stage"] == "cancelled" and view["result"] is None
        assert table._durations == []  # a cancelled job's time does not feed Retry-After
    finally:
        finish.set()
        table.shutdown()


def test_cancel_and_shutdown_end_a_queued_job_once():
    table = JobTable(queue_size=2)
    gate = threading.Event()
    try:
        table.submit("t", lambda report: gate.wait(30))
        queued = table.submit("t", lambda report: "never")
        view = table.cancel(queued["id"])
        assert view["status"] == "cancelled" and view["finished"] is not None
    finally:
        gate.set()
        table.shutdown()
    assert table.get(queued["id"])["status"] == "cancelled"  # not overwritten by shutdown
