"""Scene playback changes what every tab sees: with a token set it is guarded like run
creation; its body rejects unknown fields."""

from __future__ import annotations

from fastapi.testclient import TestClient

from app.main import create_app

from .conftest import make_settings


def test_playback_needs_the_token_when_one_is_set(tmp_path) -> None:
    app = create_app(make_settings(tmp_path, api_token="s3cret-token", workers=1))
    with TestClient(app, raise_server_exceptions=False) as c:
        body = {"run_id": "no-such-run"}
        assert c.post("/api/scene/playback", json=body).status_code == 401
        wrong = {"Authorization": "Bearer wrong"}
        assert c.post("/api/scene/playback", json=body, headers=wrong).status_code == 403
        good = {"Authorization": "Bearer s3cret-token"}
        r = c.post("/api/scene/playback", json=body, headers=good)
        assert r.status_code in (404, 409)  # past the guard: no such run, or no scene
        assert c.get("/api/scene").status_code == 200  # reads stay open


def test_playback_rejects_unknown_fields(tmp_path) -> None:
    app = create_app(make_settings(tmp_path, workers=1))
    with TestClient(app, raise_server_exceptions=False) as c:
        r = c.post("/api/scene/playback", json={"run_id": "x", "speed": 2})
        assert r.status_code == 422
        assert r.json()["detail"][0]["loc"] == ["body", "speed"]
