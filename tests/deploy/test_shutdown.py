"""SIGTERM with runs in flight: they are stored ``interrupted``, both ports are freed, the
process exits within seconds; and the logs have one line per request and per run step."""

from __future__ import annotations

import json
import signal
import socket
import sqlite3
import subprocess
import sys
import threading
import time

import httpx
import pytest

from tests.serving import serve

from .test_dockerfile import args_of

pytestmark = pytest.mark.slow

# Sampled control: ~1e6 control steps, about 26 s of work on a fast 2-core machine, and
# stable to its end. pd_gravity sampled at 1 kHz diverges at once (Kd T exceeds twice the
# wrist's inertia): it ended within 1.3 s, which a fast machine could reach before the test
# stopped the service.
LONG_RUN = {
    "controller": "fbl_pid",
    "duration": 990.0,
    "output_rate": 10.0,
    "control_rate": 1000.0,
}
# The settings that admit LONG_RUN (its ~1e6 control steps exceed the default cost bound).
LONG_RUN_ENV = {"UR5_MAX_DURATION": "3600", "UR5_MAX_CONTROL_SAMPLES": "1000000"}


def nobody_listens(port: int) -> bool:
    """No listening socket on ``port`` (a connection from a cut stream may be in TIME_WAIT,
    which a plain bind would count; SO_REUSEADDR sees only listeners)."""
    with socket.socket() as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("0.0.0.0", port))
        except OSError:
            return False
        return True


def _json_lines(text: str) -> list[dict]:
    return [json.loads(line) for line in text.splitlines() if line.startswith("{")]


def test_sigterm_interrupts_runs_frees_ports_and_logs_one_line_per_step(tmp_path) -> None:
    served = serve(
        tmp_path / "data",
        {"UR5_LOG_FORMAT": "json", **LONG_RUN_ENV, "UR5_WORKERS": "2"},
        log_path=tmp_path / "serve.log",
    )
    try:
        # The image's HEALTHCHECK command passes against the live server.
        (hc,) = args_of("HEALTHCHECK")
        code = json.loads(hc[hc.index("CMD") + 3 :].strip())[2]
        check = subprocess.run(
            [sys.executable, "-c", code],
            env={"UR5_PORT": str(served.port)},
            timeout=10,
            check=False,
        )
        assert check.returncode == 0

        ids = []
        for _ in range(3):  # two workers busy, one run waiting in the queue
            r = httpx.post(served.url + "/api/runs", json=LONG_RUN, timeout=10)
            assert r.status_code == 202, r.text
            ids.append(r.json()["id"])
        deadline = time.monotonic() + 20
        statuses: list[str] = []
        polls = 0
        while time.monotonic() < deadline:
            polls += 1
            statuses = [
                httpx.get(f"{served.url}/api/runs/{i}", timeout=5).json()["status"] for i in ids
            ]
            if statuses.count("running") == 2:
                break
            time.sleep(0.2)
        assert sorted(statuses) == ["queued", "running", "running"], statuses
        health = httpx.get(served.url + "/api/health", timeout=5).json()
        assert health["store"]["reachable"] and health["store"]["runs"] == 3
        assert health["workers"]["busy"] == 2 and health["workers"]["queue_length"] == 1

        # A dashboard following a run keeps an event stream open through the shutdown.
        stream_open = threading.Event()
        received: list[str] = []

        def follow() -> None:
            try:
                with httpx.stream("GET", f"{served.url}/api/runs/{ids[0]}/events", timeout=30) as s:
                    for line in s.iter_lines():
                        received.append(line)
                        stream_open.set()
            except httpx.HTTPError as exc:
                received.append(f"broken: {exc!r}")

        follower = threading.Thread(target=follow, daemon=True)
        follower.start()
        assert stream_open.wait(10)

        t0 = time.monotonic()
        served.process.send_signal(signal.SIGTERM)
        served.process.wait(timeout=30)
        elapsed = time.monotonic() - t0
        print(f"SIGTERM to exit: {elapsed:.2f} s")
        follower.join(5)
    finally:
        served.stop()
    out = served.output()
    assert served.process.returncode in (0, -signal.SIGTERM), out
    assert elapsed < 10, f"shutdown took {elapsed:.1f} s"
    assert nobody_listens(served.port) and nobody_listens(served.scene_port), out

    # The follower's stream ended by itself, on the run's last event: interrupted.
    assert "event: error" in received, received[-5:]
    last_data = [x for x in received if x.startswith("data:")][-1]
    assert json.loads(last_data[5:])["status"] == "interrupted"
    assert not [x for x in received if x.startswith("broken")], received[-3:]

    # The store, read with plain sqlite3: nothing left queued or running.
    with sqlite3.connect(served.data_dir / "runs.sqlite3") as db:
        rows = dict(db.execute("SELECT id, status FROM runs").fetchall())
    assert rows == {i: "interrupted" for i in ids}

    lines = _json_lines(out)
    assert not [x for x in lines if x["logger"] == "uvicorn.access"]
    requests = [x for x in lines if x["logger"] == "ur5studio.http"]
    assert all({"method", "path", "status", "duration_ms", "client"} <= set(x) for x in requests)
    posts = [x for x in requests if x["method"] == "POST" and x["path"] == "/api/runs"]
    assert [x["status"] for x in posts] == [202, 202, 202]
    streams = [x for x in requests if x["path"] == f"/api/runs/{ids[0]}/events"]
    assert [x["status"] for x in streams] == [200]
    for i in ids:  # exactly one line per request
        lines_of_i = [x for x in requests if x["path"] == f"/api/runs/{i}"]
        assert len(lines_of_i) == polls and {x["status"] for x in lines_of_i} == {200}
    runs = [x for x in lines if x.get("run_id") in ids]
    for i in ids:
        steps = [x["msg"] for x in runs if x["run_id"] == i]
        assert steps[0] == "run queued" and steps[-1] == "run finished", steps
        assert steps.count("run finished") == 1
    started = {x["run_id"] for x in runs if x["msg"] == "run started"}
    assert len(started) == 2
    finished = [x for x in runs if x["msg"] == "run finished"]
    assert {x["status"] for x in finished} == {"interrupted"}
    assert all(isinstance(x["duration_s"], float) for x in finished)
