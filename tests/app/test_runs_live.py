"""Runs against a real ``ur5 serve`` (uvicorn on a free loopback port): two concurrent SSE
clients, and a restart after SIGKILL that keeps finished runs and marks the killed one
``interrupted``."""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

import httpx
import numpy as np
import pytest

from tests.serving import serve

from .conftest import in_flight, read_sse, wait_status

ENV = {
    "UR5_SCENE_ENABLED": "false",
    "UR5_WORKERS": "1",
    "UR5_MAX_DURATION": "3600",
    "UR5_MAX_SAMPLES": "1000000",
}
LONG = in_flight(10.0)  # conftest: in flight for seconds, stable


def sse_events(url: str, headers: dict | None = None) -> list[dict]:
    """:func:`conftest.read_sse` of a live server's stream."""
    with httpx.Client(timeout=60) as client:
        return read_sse(client, url, headers)


def children(pid: int) -> set[int]:
    out = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.add(int(stat.parent.name))
    return out


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    srv = serve(tmp_path_factory.mktemp("live"), ENV)
    try:
        yield srv
    finally:
        srv.stop(signal.SIGINT)


def test_two_concurrent_sse_clients_see_the_same_stream_as_the_store(server) -> None:
    base = server.url
    # long enough (about a second of wall time) that both clients follow it live
    body = {"controller": "ilc_gravity", "duration": 150.0, "output_rate": 20.0}
    r = httpx.post(f"{base}/api/runs", json=body)
    assert r.status_code == 202
    run = r.json()
    results: dict[str, list] = {}

    def follow(name: str) -> None:
        results[name] = sse_events(base + run["urls"]["events"])

    threads = [threading.Thread(target=follow, args=(n,)) for n in ("a", "b")]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert results["a"] == results["b"]
    events = results["a"]
    assert events[-1]["event"] == "done" and events[-1]["data"]["status"] == "completed"
    assert [e["id"] for e in events] == list(range(1, len(events) + 1))
    samples = [e["data"] for e in events if e["event"] == "samples"]
    stored = httpx.get(base + run["urls"]["data"]).json()
    for name in ("t", "q", "tau", "p"):
        streamed = np.concatenate([np.array(s[name], dtype=float) for s in samples])
        np.testing.assert_array_equal(streamed, np.array(stored[name], dtype=float))
    assert len(stored["t"]) == 3001
    # the ILC convergence bound is reported with the run
    info = httpx.get(base + run["urls"]["self"]).json()["info"]
    assert "ilc_bound" in info


def test_restart_keeps_finished_runs_and_marks_the_killed_one_interrupted(
    tmp_path,
) -> None:
    first = serve(tmp_path, ENV)
    try:
        base = first.url
        done_id = httpx.post(
            f"{base}/api/runs", json={"controller": "pd_gravity", "duration": 1.0}
        ).json()["id"]
        wait_status(base, done_id, {"completed"})
        before = httpx.get(f"{base}/api/runs/{done_id}/data").json()
        long_id = httpx.post(f"{base}/api/runs", json=LONG).json()["id"]
        wait_status(base, long_id, {"running"})
        workers = children(first.process.pid)
        assert workers, "runs execute in child processes"
        first.process.send_signal(signal.SIGKILL)
        first.process.wait(timeout=10)
    finally:
        first.stop(signal.SIGINT)
    # the orphaned workers notice and exit instead of computing on
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(alive(p) for p in workers):
        time.sleep(0.1)
    assert not any(alive(p) for p in workers)

    second = serve(tmp_path, ENV)
    try:
        base = second.url
        done = httpx.get(f"{base}/api/runs/{done_id}").json()
        assert done["status"] == "completed" and done["metrics"]
        assert httpx.get(f"{base}/api/runs/{done_id}/data").json() == before
        killed = httpx.get(f"{base}/api/runs/{long_id}").json()
        assert killed["status"] == "interrupted"
        events = sse_events(f"{base}/api/runs/{long_id}/events")
        assert events[-1]["event"] == "error"
        assert events[-1]["data"]["status"] == "interrupted"
        items = httpx.get(f"{base}/api/runs").json()["items"]
        listed = {item["id"]: item["status"] for item in items}
        assert listed == {done_id: "completed", long_id: "interrupted"}
        # the restarted service runs new work
        new = httpx.post(f"{base}/api/runs", json={"controller": "pd", "duration": 0.5})
        new_id = new.json()["id"]
        wait_status(base, new_id, {"completed"})
    finally:
        second.stop(signal.SIGINT)
    assert os.path.exists(tmp_path / "runs.sqlite3")
