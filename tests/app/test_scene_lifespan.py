"""The app's lifespan starts the viser scene on its own port and frees the port on shutdown."""

from __future__ import annotations

import socket

import httpx
from fastapi.testclient import TestClient

from app.config import Settings
from app.main import create_app


def _can_bind(port: int) -> bool:
    """Can a new server listen on ``port``? (SO_REUSEADDR, as servers bind: connections left
    in TIME_WAIT by our own request do not count, a listener still open does.)"""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("127.0.0.1", port))
            s.listen()
        except OSError:
            return False
        return True


def test_lifespan_starts_scene_and_frees_its_port(tmp_path) -> None:
    settings = Settings(host="127.0.0.1", scene_port=0, data_dir=tmp_path)
    app = create_app(settings)
    with TestClient(app) as client:
        info = client.get("/api/scene").json()
        port = info["port"]
        assert info["enabled"] is True and isinstance(port, int) and port > 0
        assert not _can_bind(port)  # viser holds it
        page = httpx.get(f"http://127.0.0.1:{port}/", timeout=10)
        assert page.status_code == 200 and "<html" in page.text.lower()
        state = info["state"]
        assert state["mode"] == "interactive"
        assert state["view"]["reachable"] is True
    assert _can_bind(port)
    # And the scene itself can start again on the same port.
    with TestClient(create_app(settings.model_copy(update={"scene_port": port}))) as client:
        assert client.get("/api/scene").json()["port"] == port
    assert _can_bind(port)


def test_scene_can_be_disabled(tmp_path) -> None:
    settings = Settings(host="127.0.0.1", scene_enabled=False, data_dir=tmp_path)
    with TestClient(create_app(settings)) as client:
        assert client.get("/api/scene").json()["enabled"] is False
        r = client.post("/api/scene/playback", json={"run_id": "nope"})
        assert r.status_code == 409
