"""``/guide/`` (app/guide.py): the built site's files, or a page that says how to build it."""

from __future__ import annotations

import logging
from pathlib import Path

import anyio
from fastapi.testclient import TestClient

from app.main import create_app
from tests.app.conftest import make_settings


def _client(tmp_path: Path, guide_dir: Path) -> TestClient:
    return TestClient(create_app(make_settings(tmp_path, guide_dir=guide_dir)))


def test_not_built_answers_404_with_how_to_build_it(tmp_path: Path, caplog) -> None:
    missing = tmp_path / "no-site"
    with caplog.at_level(logging.WARNING, "ur5studio.guide"), _client(tmp_path, missing) as client:
        for path in ("/guide/", "/guide/kinematics.html", "/guide/search/search_index.js"):
            r = client.get(path)
            assert r.status_code == 404, path
            assert r.headers["content-type"].startswith("text/html")
            assert "make docs" in r.text
            # the server's folder is for its log, not for any client
            assert str(tmp_path) not in r.text and "no-site" not in r.text
            assert r.headers["cache-control"] == "no-store"
        logged = [m for m in caplog.messages if str(missing) in m]
        assert len(logged) == 1, caplog.messages  # said once, not on every request
        assert client.head("/guide/").status_code == 404
        assert client.get("/docs").status_code == 200  # the OpenAPI docs do not need it


def test_an_empty_folder_is_not_a_built_site(tmp_path: Path) -> None:
    (tmp_path / "site").mkdir()
    with _client(tmp_path, tmp_path / "site") as client:
        assert "make docs" in client.get("/guide/").text


def test_a_site_built_while_running_appears_without_a_restart(tmp_path: Path) -> None:
    site = tmp_path / "site"
    site.mkdir()
    with _client(tmp_path, site) as client:
        assert client.get("/guide/").status_code == 404
        (site / "index.html").write_text("<h1>home</h1>", encoding="utf-8")
        (site / "reference").mkdir()
        (site / "reference" / "robot.html").write_text("<h1>robot</h1>", encoding="utf-8")
        home = client.get("/guide/")
        assert home.status_code == 200 and home.text == "<h1>home</h1>"
        assert client.get("/guide/reference/robot.html").text == "<h1>robot</h1>"
        assert client.get("/guide/nope.html").status_code == 404
        # Without the slash, relative links would resolve against /: redirected to /guide/.
        r = client.get("/guide", follow_redirects=False)
        assert r.status_code in (301, 307) and r.headers["location"].endswith("/guide/")


def _raw_get(client: TestClient, path: str) -> tuple[int, bytes]:
    """GET ``path`` exactly as written: an HTTP client resolves ``..`` before sending, a
    hostile one need not."""
    messages: list[dict] = []
    asked: list[bool] = []

    async def receive() -> dict:
        if not asked:
            asked.append(True)
            return {"type": "http.request", "body": b"", "more_body": False}
        await anyio.sleep_forever()  # no disconnect until the response is sent (then cancelled)
        raise AssertionError("unreachable")

    async def send(message: dict) -> None:
        messages.append(message)

    scope = {
        "type": "http",
        "asgi": {"version": "3.0"},
        "http_version": "1.1",
        "method": "GET",
        "scheme": "http",
        "path": path,
        "raw_path": path.encode(),
        "query_string": b"",
        "root_path": "",
        "headers": [(b"host", b"testserver")],
        "client": ("127.0.0.1", 50000),
        "server": ("testserver", 80),
    }
    client.portal.call(client.app, scope, receive, send)  # type: ignore[union-attr]
    start = next(m for m in messages if m["type"] == "http.response.start")
    body = b"".join(m.get("body", b"") for m in messages if m["type"] == "http.response.body")
    return start["status"], body


def test_nothing_outside_the_site_is_served(tmp_path: Path) -> None:
    """Neither ``..`` (plain or percent-encoded) nor a symlink (to a file or to a folder)
    reaches a file outside the site folder."""
    site = tmp_path / "site"
    site.mkdir()
    (site / "index.html").write_text("<h1>home</h1>", encoding="utf-8")
    secret = "outside the site"
    (tmp_path / "secret.txt").write_text(secret, encoding="utf-8")
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "elsewhere" / "notes.txt").write_text(secret, encoding="utf-8")
    (site / "file-link.txt").symlink_to(tmp_path / "secret.txt")
    (site / "folder-link").symlink_to(tmp_path / "elsewhere", target_is_directory=True)
    assert (site / "folder-link" / "notes.txt").read_text(encoding="utf-8") == secret
    with _client(tmp_path, site) as client:
        assert _raw_get(client, "/guide/index.html") == (200, b"<h1>home</h1>")  # the helper
        for path in ("/guide/../secret.txt", "/guide/./../secret.txt", "/guide/a/../../secret.txt"):
            status, body = _raw_get(client, path)
            assert status == 404 and secret.encode() not in body, path
        for path in (
            "/guide/%2e%2e/secret.txt",
            "/guide/%2E%2E/secret.txt",
            "/guide/..%2fsecret.txt",
            "/guide/file-link.txt",
            "/guide/folder-link/notes.txt",
        ):
            r = client.get(path)
            assert r.status_code == 404 and secret not in r.text, path
