"""Fixtures of the API tests: one app (TestClient) per module, with warm workers."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator

import httpx
import pytest
from fastapi.testclient import TestClient

from app.config import Settings
from app.main import create_app

# In flight for seconds at any machine speed, stable to its end and streamed as it goes: the
# largest sampled run the default limits allow (60 s at 2 kHz, 120,000 control samples with the
# solver restarted at each; about 4.5 s of work on a fast 2-core machine). Continuous and ILC
# runs are not: on that machine a 3600 s ILC run took 0.7 s and a 20 s pd_gravity run 36 ms,
# and a short-period ILC or a sampled pd_gravity diverges within moments.
IN_FLIGHT = {"controller": "fbl_pid", "duration": 60.0, "control_rate": 2000.0}


def in_flight(output_rate: float, **overrides) -> dict:
    """:data:`IN_FLIGHT` at ``output_rate`` [Hz], with other fields overridden."""
    return {**IN_FLIGHT, "output_rate": output_rate, **overrides}


def make_settings(tmp_path, **overrides) -> Settings:
    values = {"scene_enabled": False, "data_dir": tmp_path, "workers": 1, "queue_size": 4}
    values.update(overrides)
    return Settings(**values)


@pytest.fixture(scope="module")
def client(tmp_path_factory) -> Iterator[TestClient]:
    settings = make_settings(tmp_path_factory.mktemp("api"))
    with TestClient(create_app(settings)) as c:
        yield c


def wait_status(
    client: TestClient | str,
    run_id: str,
    statuses: set[str] | None = None,
    timeout: float = 60.0,
) -> dict:
    """Poll ``GET /api/runs/{run_id}`` until its status is one of ``statuses`` (by default:
    any but queued and running); ``client`` is a TestClient or a live server's base URL."""
    path = f"/api/runs/{run_id}"

    def get(path: str) -> httpx.Response:
        return httpx.get(client + path) if isinstance(client, str) else client.get(path)

    deadline = time.monotonic() + timeout
    body: dict = {}
    while time.monotonic() < deadline:
        body = get(path).json()
        done = body["status"] not in ("queued", "running")
        if body["status"] in statuses if statuses is not None else done:
            return body
        time.sleep(0.05)
    raise AssertionError(f"run {run_id} never reached {statuses or 'an end'}: {body}")


def read_sse(client, url: str, headers: dict | None = None) -> list[dict]:
    """Every event of an SSE stream, until the server ends it."""
    events, current = [], {}
    with client.stream("GET", url, headers=headers or {}) as r:
        assert r.status_code == 200
        assert r.headers["content-type"].startswith("text/event-stream")
        for line in r.iter_lines():
            if not line:
                if current:
                    events.append(current)
                current = {}
                continue
            if line.startswith(":"):
                continue
            key, _, value = line.partition(": ")
            current[key] = value
    if current:
        events.append(current)
    # A big samples event comes in pieces with the id on the last one only: id None before.
    return [
        {
            "id": int(e["id"]) if "id" in e else None,
            "event": e["event"],
            "data": json.loads(e["data"]),
        }
        for e in events
    ]
