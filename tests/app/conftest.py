"""Fixtures of the API tests: one app (TestClient) per module, with warm workers."""

from __future__ import annotations

import time
from collections.abc import Iterator

import httpx
import pytest
from fastapi.testclient import TestClient

from app.config import Settings
from app.main import create_app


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
