"""Operations without a subprocess: /api/health's store and workers (and its "degraded"
answer), the offline API docs, the log line formats, and the settings table of
docs/deployment.md."""

from __future__ import annotations

import json
import logging
import re
import shlex
import sqlite3
from html.parser import HTMLParser

from fastapi.testclient import TestClient

from app.config import Settings
from app.logging import JsonFormatter, TextFormatter
from app.main import create_app

from .test_dockerfile import ROOT


def _settings(tmp_path, **kw) -> Settings:
    return Settings(scene_enabled=False, data_dir=tmp_path, workers=1, **kw)


def test_health_reports_store_and_workers(tmp_path) -> None:
    with TestClient(create_app(_settings(tmp_path, queue_size=7))) as client:
        app = client.app
        assert app.state.runs.wait_ready(60)
        first = client.get("/api/health").json()
        r = client.post("/api/runs", json={"controller": "pd_gravity", "duration": 0.2})
        assert r.status_code == 202
        second = client.get("/api/health").json()
    assert first["status"] == "ok" and first["reasons"] == []
    store = first["store"]
    assert store["reachable"] and store["path"] == str(tmp_path / "runs.sqlite3")
    assert store["schema_version"] == 0
    # Counted by the endpoint as sqlite3 counts the file's rows.
    with sqlite3.connect(tmp_path / "runs.sqlite3") as db:
        (rows,) = db.execute("SELECT COUNT(*) FROM runs").fetchone()
    assert (store["runs"], second["store"]["runs"]) == (0, 1) and rows == 1
    workers = first["workers"]
    assert workers["pool_size"] == workers["total"] == 1
    assert workers["alive"] == workers["ready"] == 1
    assert workers["queue_length"] == workers["queued"] == 0
    assert workers["queue_capacity"] == 7


def test_health_is_degraded_not_500_when_the_store_breaks(tmp_path) -> None:
    with TestClient(create_app(_settings(tmp_path))) as client:
        assert client.get("/api/health").json()["status"] == "ok"
        # The store's file vanishes under the running service (a volume gone, a bad cleanup).
        for suffix in ("", "-wal", "-shm"):
            (tmp_path / f"runs.sqlite3{suffix}").unlink(missing_ok=True)
        r = client.get("/api/health")
        assert r.status_code == 200
        body = r.json()
        assert body["status"] == "degraded"
        assert body["store"]["reachable"] is False
        assert any("store" in reason for reason in body["reasons"]), body
        assert "unable to open" in body["store"]["error"]


def test_health_is_degraded_without_the_run_service(tmp_path) -> None:
    # No lifespan (no `with`): the run service never started.
    client = TestClient(create_app(_settings(tmp_path)))
    r = client.get("/api/health")
    assert r.status_code == 200 and r.json()["status"] == "degraded"
    assert r.json()["workers"] is None


class _Links(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.urls: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.urls += [v for k, v in attrs if k in ("src", "href") and v]


def test_api_docs_load_only_local_files(tmp_path) -> None:
    with TestClient(create_app(_settings(tmp_path))) as client:
        for page in ("/docs", "/redoc"):
            r = client.get(page)
            assert r.status_code == 200
            parser = _Links()
            parser.feed(r.text)
            # The spec the page loads, from its script.
            spec = re.findall(r"""(?:url:|spec-url=)\s*["']([^"']+)["']""", r.text)
            assert spec == ["/openapi.json"], r.text
            urls = parser.urls + spec
            assert len(urls) >= 2
            for url in urls:
                assert url.startswith("/") and not url.startswith("//"), (page, url)
                got = client.get(url)
                assert got.status_code == 200 and len(got.content) > 100, (page, url)
            # Nothing else that a browser would fetch from elsewhere.
            assert "cdn." not in r.text and "fonts.googleapis" not in r.text


def _record(msg: str, **extra: object) -> logging.LogRecord:
    record = logging.LogRecord("ur5studio.test", logging.INFO, __file__, 1, msg, None, None)
    record.__dict__.update(extra)
    return record


def test_log_formats_keep_every_field() -> None:
    extra = {"run_id": "abc123", "status": "interrupted", "duration_s": 1.25, "path": '/a b"c'}
    line = JsonFormatter().format(_record("run finished", **extra))
    assert "\n" not in line
    assert json.loads(line) == {
        "ts": json.loads(line)["ts"],
        "level": "info",
        "logger": "ur5studio.test",
        "msg": "run finished",
        **extra,
    }
    text = TextFormatter().format(_record("run finished", **extra))
    assert "\n" not in text
    ts, *pairs = shlex.split(text)
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}Z", ts)
    fields = dict(p.split("=", 1) for p in pairs)
    assert fields == {
        "level": "info",
        "logger": "ur5studio.test",
        "msg": "run finished",
        **{k: str(v) for k, v in extra.items()},
    }


def _documented_settings_table() -> dict[str, str]:
    deployment = ROOT.joinpath("docs", "deployment.md").read_text(encoding="utf-8")
    rows = re.findall(r"^\| `(UR5_[A-Z_]+)` \| ([^|]+) \|", deployment, re.M)
    return {name: default.strip() for name, default in rows}


def test_every_setting_is_in_the_deployment_page_with_its_default() -> None:
    table = _documented_settings_table()
    expected = {}
    for name, field in Settings.model_fields.items():
        default = field.get_default(call_default_factory=True)
        if default is None or default == []:
            shown = "none"
        elif isinstance(default, bool):
            shown = f"`{str(default).lower()}`"
        elif isinstance(default, float) and default.is_integer():
            shown = f"`{int(default)}`"
        else:
            shown = f"`{default}`"
        expected[f"UR5_{name.upper()}"] = shown
    assert table == expected
    # And the settings really are read from those variables.
    assert Settings.model_config["env_prefix"] == "UR5_"
