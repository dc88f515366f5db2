"""What a user relies on without setting anything: the documented defaults of the service
as they act over HTTP, and a diverged run staying diverged, with its data, across a restart."""

from __future__ import annotations

import numpy as np
from fastapi.testclient import TestClient

from app.config import Settings
from app.main import create_app

from .conftest import wait_status

# docs/deployment.md (Settings) and DESIGN.md document these; a user relies on them.
DOCUMENTED_MAX_DURATION = 60.0  # [s]
DOCUMENTED_MAX_OUTPUT_RATE = 2000.0  # [Hz]


def _defaults(tmp_path) -> Settings:
    # Only what a test must change: its own store, no scene, one worker. No limit is set.
    return Settings(data_dir=tmp_path, scene_enabled=False, workers=1)


def test_default_limits_act_over_http(tmp_path) -> None:
    with TestClient(create_app(_defaults(tmp_path))) as client:
        over = client.post("/api/runs", json={"controller": "pd", "duration": 60.5})
        assert over.status_code == 422
        detail = str(over.json())
        assert "duration" in detail and f"{DOCUMENTED_MAX_DURATION:g}" in detail
        fast = client.post("/api/runs", json={"controller": "pd", "output_rate": 2500})
        assert fast.status_code == 422 and "output_rate" in str(fast.json())
        # The longest documented run is accepted (short output rate: the sample budget).
        ok = client.post(
            "/api/runs",
            json={"controller": "pd", "duration": DOCUMENTED_MAX_DURATION, "output_rate": 50},
        )
        assert ok.status_code == 202, ok.text
        body = wait_status(client, ok.json()["id"], timeout=120)
        assert body["status"] == "completed"
        assert body["config"]["duration"] == DOCUMENTED_MAX_DURATION


def test_a_diverged_run_stays_diverged_with_its_data_across_a_restart(tmp_path) -> None:
    # PID with Ki far above Kp Kd / M: the integral loop is unstable (see the library test).
    request = {"controller": "pid", "params": {"ki": 1e5}, "duration": 10.0}
    with TestClient(create_app(_defaults(tmp_path))) as client:
        created = client.post("/api/runs", json=request)
        assert created.status_code == 202, created.text
        run_id = created.json()["id"]
        body = wait_status(client, run_id, timeout=120)
        assert body["status"] == "diverged" and body["reason"]
        data = client.get(f"/api/runs/{run_id}/data").json()
    t = np.asarray(data["t"])
    assert 0 < t.size and t[-1] < request["duration"]
    assert np.all(np.isfinite(np.asarray(data["q"])))
    with TestClient(create_app(_defaults(tmp_path))) as client:
        again = client.get(f"/api/runs/{run_id}").json()
        assert again["status"] == "diverged" and again["reason"] == body["reason"]
        stored = client.get(f"/api/runs/{run_id}/data").json()
        assert stored["t"] == data["t"]
