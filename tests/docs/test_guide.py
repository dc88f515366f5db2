"""``/guide/`` (app/guide.py): the built site's files, or a page that says how to build it."""

from __future__ import annotations

from pathlib import Path

from fastapi.testclient import TestClient

from app.main import create_app
from tests.app.conftest import make_settings


def _client(tmp_path: Path, guide_dir: Path) -> TestClient:
    return TestClient(create_app(make_settings(tmp_path, guide_dir=guide_dir)))


def test_not_built_answers_404_with_how_to_build_it(tmp_path: Path) -> None:
    missing = tmp_path / "no-site"
    with _client(tmp_path, missing) as client:
        for path in ("/guide/", "/guide/kinematics.html", "/guide/search/search_index.js"):
            r = client.get(path)
            assert r.status_code == 404, path
            assert r.headers["content-type"].startswith("text/html")
            assert "make docs" in r.text and str(missing) in r.text
            assert r.headers["cache-control"] == "no-store"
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
