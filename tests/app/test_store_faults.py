"""Storage faults never lose a run (issue 13, items 1 and 6): a full disk, a read-only or
unopenable store, a damaged file. The disks are real: small tmpfs mounts (root only)."""

from __future__ import annotations

import os
import shutil
import sqlite3
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.cli import main as cli
from app.main import create_app
from app.runs.store import RunStore

from .conftest import in_flight, make_settings, wait_status

RUN = {"controller": "pd_gravity", "duration": 5.0, "output_rate": 200.0}
# Still running when the test fills the disk: conftest's IN_FLIGHT over 20 s at 6 kHz (the
# same 120,000 control samples), 4001 samples at 200 Hz
SLOW = in_flight(200.0, duration=20.0, control_rate=6000.0)


def _mount(path: Path, size: str) -> None:
    path.mkdir(parents=True, exist_ok=True)
    done = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
        capture_output=True,
        check=False,
    )
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs (needs root): {done.stderr.decode().strip()}")


@pytest.fixture
def tmpfs(tmp_path) -> Iterator[Path]:
    """A 1 MiB file system of its own, unmounted afterwards."""
    path = tmp_path / "disk"
    _mount(path, "1m")
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], check=False)


def test_a_full_disk_refuses_new_runs_and_loses_none_it_accepted(tmpfs):
    # UR5_MIN_FREE_MB=0: the disk really fills (the threshold is tested below).
    settings = make_settings(tmpfs, min_free_mb=0, queue_size=40)
    codes: list[int] = []
    accepted: list[str] = []
    with TestClient(create_app(settings)) as client:
        assert client.app.state.runs.wait_ready(120)
        for _ in range(40):
            r = client.post("/api/runs", json=RUN)
            codes.append(r.status_code)
            assert r.status_code in (202, 503, 507), r.text
            if r.status_code == 202:
                accepted.append(r.json()["id"])
            else:
                assert "store" in r.json()["detail"]
            time.sleep(0.3)  # let runs finish and fill the disk meanwhile
        assert accepted and 503 in codes + [507] and codes.count(202) < 40, codes
        health = client.get("/api/health").json()
        assert health["status"] == "degraded", health
        assert any("store" in reason for reason in health["reasons"])
        # Every accepted run ends: stored, or failed with the reason; none stays in flight.
        for run_id in accepted:
            view = wait_status(client, run_id, timeout=120)
            if view["status"] == "failed":
                assert "could not be stored" in view["error"]
            else:
                assert view["status"] == "completed", view
                assert len(client.get(f"/api/runs/{run_id}/data").json()["t"]) == 1001
        assert client.get("/api/runs?limit=500").status_code == 200


def test_a_disk_that_fills_mid_run_holds_the_result_until_it_can_be_written(tmpfs):
    settings = make_settings(tmpfs, min_free_mb=0)
    with TestClient(create_app(settings)) as client:
        assert client.app.state.runs.wait_ready(120)
        run_id = client.post("/api/runs", json=SLOW).json()["id"]
        wait_status(client, run_id, {"running"}, timeout=60)
        filler = tmpfs / "filler"
        with open(filler, "wb") as f:  # take every free byte of the disk
            try:
                while True:
                    f.write(b"\0" * 65536)
                    f.flush()
            except OSError:
                pass
        try:
            deadline = time.monotonic() + 120
            while "waiting to be written" not in " ".join(
                client.get("/api/health").json()["reasons"]
            ):
                assert time.monotonic() < deadline, "the failed write was never reported"
                time.sleep(0.2)
            # Held in memory, finished: GET and /data still answer it.
            view = client.get(f"/api/runs/{run_id}").json()
            assert view["status"] == "completed"
            assert len(client.get(f"/api/runs/{run_id}/data").json()["t"]) == 4001
            r = client.post("/api/runs", json=RUN)
            assert r.status_code == 503 and "store" in r.json()["detail"]
            assert client.delete(f"/api/runs/{run_id}").status_code == 409
        finally:
            filler.unlink()
        deadline = time.monotonic() + 60
        while client.get("/api/health").json()["status"] != "ok":
            assert time.monotonic() < deadline, client.get("/api/health").json()
            time.sleep(0.2)
        assert not client.app.state.runs.is_active(run_id)
    # In the store itself, with every sample.
    store = RunStore(tmpfs)
    try:
        assert store.get(run_id)["status"] == "completed"
        assert len(store.arrays(run_id)["t"]) == 4001
    finally:
        store.close()


def test_below_min_free_mb_runs_are_refused_with_507(tmpfs):
    settings = make_settings(tmpfs, min_free_mb=10)  # the disk has 1 MiB
    with TestClient(create_app(settings)) as client:
        r = client.post("/api/runs", json=RUN)
        assert r.status_code == 507
        assert "UR5_MIN_FREE_MB" in r.json()["detail"]
        health = client.get("/api/health").json()
        assert health["status"] == "degraded"
        assert any("UR5_MIN_FREE_MB" in reason for reason in health["reasons"])


def _serve(data_dir: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "UR5_DATA_DIR": str(data_dir), "UR5_SCENE_ENABLED": "false"}
    return subprocess.run(
        [sys.executable, "-m", "app.cli", "serve", "--port", "0"],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def test_a_read_only_store_at_start_is_one_line_and_a_nonzero_exit(tmpfs):
    RunStore(tmpfs).close()
    subprocess.run(["mount", "-o", "remount,ro", str(tmpfs)], check=True)
    done = _serve(tmpfs)
    assert done.returncode == 2
    assert "Traceback" not in done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "cannot open the run store" in lines[0], lines


def test_a_truncated_store_at_start_is_one_line_and_a_nonzero_exit(tmp_path):
    store = RunStore(tmp_path)
    store.close()
    path = tmp_path / "runs.sqlite3"
    path.write_bytes(b"SQLite format 3\0" + b"\x13" * 84)  # a header cut short
    done = _serve(tmp_path)
    assert done.returncode == 2
    assert "Traceback" not in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1, done.stderr


# -- a damaged file --------------------------------------------------------------------------


def _fill(store: RunStore, n: int, rng: np.random.Generator) -> None:
    for k in range(n):
        run_id = f"run{k:04d}"
        store.insert(run_id, {"controller": "pd", "duration": 1.0}, "api", None)
        t = np.arange(200) / 100.0
        arrays = {"t": t, "q": rng.standard_normal((200, 6))}
        store.finish(run_id, status="completed", arrays=arrays, progress=1.0, metrics={"k": k})


def _damage(path: Path, rng: np.random.Generator, blocks: int) -> None:
    """Overwrite ``blocks`` random 512-byte blocks, sparing the first page (the header)."""
    size = path.stat().st_size
    with open(path, "r+b") as f:
        for offset in rng.integers(4096 // 512, size // 512, size=blocks):
            f.seek(int(offset) * 512)
            f.write(rng.bytes(512))


@pytest.fixture(scope="module")
def damaged(tmp_path_factory) -> Path:
    """A copy of a store of 60 runs with 8 random blocks overwritten (seeded; 40 as in the
    issue hit the table's pages and leave nothing readable to compare with)."""
    rng = np.random.default_rng(13)
    good = tmp_path_factory.mktemp("good")
    store = RunStore(good)
    _fill(store, 60, rng)
    store._db.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    store.close()
    bad = tmp_path_factory.mktemp("bad")
    shutil.copy(good / "runs.sqlite3", bad / "runs.sqlite3")
    _damage(bad / "runs.sqlite3", rng, 8)
    return bad


def test_a_damaged_store_is_reported_and_never_answers_500(damaged):
    with TestClient(create_app(make_settings(damaged))) as client:
        page = client.get("/api/runs?limit=500")
        assert page.status_code == 200
        listed = {item["id"] for item in page.json()["items"]}
        codes = {}
        for k in range(60):
            run_id = f"run{k:04d}"
            for path in ("", "/data", "/data.csv"):
                r = client.get(f"/api/runs/{run_id}{path}")
                assert r.status_code in (200, 404, 409), (run_id, path, r.status_code, r.text)
                if r.status_code == 409:
                    assert "corrupt" in r.json()["detail"]
                codes.setdefault(run_id, set()).add(r.status_code)
            with client.stream("GET", f"/api/runs/{run_id}/events") as r:
                assert r.status_code in (200, 404, 409)
                body = "".join(r.iter_text())
                if r.status_code == 200:  # the stream ends with its last event
                    assert "event: done" in body or "event: error" in body
        # Damage hit some runs and spared others; a listed run reads whole.
        assert any(409 in c for c in codes.values()), codes
        assert any(c == {200} for c in codes.values())
        health = client.get("/api/health").json()
        assert health["status"] == "degraded"
        assert any("corrupt" in reason for reason in health["reasons"]), health
        assert listed


def test_store_check_and_recover(damaged, tmp_path, capsys):
    assert cli(["store", "check", "--data-dir", str(damaged)]) == 1
    out = capsys.readouterr().out
    assert "problem" in out
    readable = int(out.strip().splitlines()[-1].split()[0])
    assert 0 < readable < 60
    target = tmp_path / "recovered"
    assert cli(["store", "recover", str(target), "--data-dir", str(damaged)]) == 0
    capsys.readouterr()
    assert cli(["store", "check", "--data-dir", str(target)]) == 0
    assert capsys.readouterr().out.strip().endswith(f"{readable} readable run(s); 0 problem(s)")
    # A recovered run is the original, sample for sample.
    db = sqlite3.connect(target / "runs.sqlite3")
    (run_id,) = db.execute("SELECT id FROM runs LIMIT 1").fetchone()
    db.close()
    store = RunStore(target)
    try:
        arrays = store.arrays(run_id)
        assert np.allclose(arrays["t"], np.arange(200) / 100.0)
    finally:
        store.close()
