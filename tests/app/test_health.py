"""Smoke test of the service: the app starts, serves its health endpoint and its page."""

from __future__ import annotations

from fastapi.testclient import TestClient

import ur5core
from app.config import Settings
from app.main import create_app


def test_health_reports_ok_and_version(tmp_path) -> None:
    settings = Settings(scene_enabled=False, data_dir=tmp_path)
    with TestClient(create_app(settings)) as client:
        r = client.get("/api/health")
    assert r.status_code == 200
    body = r.json()
    assert body["status"] == "ok"
    assert body["version"] == ur5core.__version__


def test_dashboard_page_is_served(tmp_path) -> None:
    settings = Settings(scene_enabled=False, data_dir=tmp_path)
    with TestClient(create_app(settings)) as client:
        r = client.get("/")
    assert r.status_code == 200
    assert "UR5 Studio" in r.text
