"""Smoke test of the service: the app starts, serves its health endpoint and its page."""

from __future__ import annotations

import tomllib
from pathlib import Path

from fastapi.testclient import TestClient

import ur5core
from app.config import Settings
from app.main import create_app

PYPROJECT = Path(__file__).resolve().parents[2] / "pyproject.toml"


def test_health_reports_ok_and_version(tmp_path) -> None:
    settings = Settings(scene_enabled=False, data_dir=tmp_path)
    with TestClient(create_app(settings)) as client:
        r = client.get("/api/health")
        api_version = client.get("/openapi.json").json()["info"]["version"]
    assert r.status_code == 200
    body = r.json()
    assert body["status"] == "ok"
    assert body["version"] == ur5core.__version__
    # the package's version as released (pyproject.toml), in health and in the API document
    project = tomllib.loads(PYPROJECT.read_text(encoding="utf-8"))["project"]
    assert body["version"] == api_version == project["version"]


def test_dashboard_page_is_served(tmp_path) -> None:
    settings = Settings(scene_enabled=False, data_dir=tmp_path)
    with TestClient(create_app(settings)) as client:
        r = client.get("/")
    assert r.status_code == 200
    assert "UR5 Studio" in r.text
