"""/api/studies on an embedded Dask cluster: members equal single runs bitwise, the summary
against numpy on the member table, CSV and SSE, cancel, limits and bad specs (422 naming the
field)."""

from __future__ import annotations

import csv
import io
import json
import time
from collections.abc import Iterator

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.studies.execute import execute_member

from .conftest import make_settings, wait_status

BASE = {"controller": "pd_gravity", "duration": 0.4, "output_rate": 100.0}
GRID = {"base": BASE, "grid": {"params.kp": [100.0, 300.0, 900.0], "params.kd": [10.0, 30.0]}}


@pytest.fixture(scope="module")
def client(tmp_path_factory) -> Iterator[TestClient]:
    settings = make_settings(
        tmp_path_factory.mktemp("studies"), dask_workers=2, study_queue_size=1, max_study_runs=500
    )
    with TestClient(create_app(settings)) as c:
        yield c


def wait_study(client: TestClient, study_id: str, timeout: float = 300.0) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        body = client.get(f"/api/studies/{study_id}").json()
        if body["status"] not in ("queued", "running"):
            return body
        time.sleep(0.1)
    raise AssertionError(f"study {study_id} did not finish: {body}")


def test_a_member_is_bitwise_a_single_run(client: TestClient) -> None:
    request = {**BASE, "params": {"kp": 300.0, "kd": 30.0}, "plant": {"payload": {"mass": 1.5}}}
    run = client.post("/api/runs", json=request)
    assert run.status_code == 202
    single = wait_status(client, run.json()["id"])
    status, metrics, _ = execute_member(request, client.app.state.settings)
    assert status == single["status"] == "completed"
    assert json.loads(json.dumps(metrics)) == single["metrics"]  # every float bitwise

    spec = {"base": request, "grid": {"plant.payload.mass": [0.0, 1.5]}, "metrics": ["effort"]}
    sid = client.post("/api/studies", json=spec).json()["id"]
    assert wait_study(client, sid)["status"] == "completed"
    rows = client.get(f"/api/studies/{sid}/results").json()["items"]
    assert rows[1]["values"] == {"plant.payload.mass": 1.5}
    assert rows[1]["metrics"]["effort"] == single["metrics"]["effort"]


def test_grid_study_results_summary_csv_and_events(client: TestClient) -> None:
    r = client.post("/api/studies", json={**GRID, "metrics": ["max_final_error", "effort"]})
    assert r.status_code == 202, r.text
    sid = r.json()["id"]
    with client.stream("GET", f"/api/studies/{sid}/events") as s:
        events = _sse(s.iter_lines())
    names = [n for n, _ in events]
    assert names[0] == "progress" and names[-1] == "done"
    assert events[-1][1]["status"] == "completed"
    body = wait_study(client, sid)
    assert body["done"] == body["n"] == 6 and body["shape"] == [3, 2]
    assert body["counts"] == {"completed": 6}
    items = client.get(f"/api/studies/{sid}/results").json()["items"]
    assert [m["index"] for m in items] == list(range(6))
    assert [m["values"]["params.kp"] for m in items] == [100.0, 100.0, 300.0, 300.0, 900.0, 900.0]
    # Higher gains leave less error at 0.4 s: the physics the grid should show.
    err = np.array([m["metrics"]["max_final_error"] for m in items]).reshape(3, 2)
    assert err[2, 1] < err[0, 1]
    col = err.ravel()
    s = body["summary"]["metrics"]["max_final_error"]
    assert (s["min"], s["median"], s["max"]) == (col.min(), np.median(col), col.max())
    assert s["quantiles"]["0.95"] == np.quantile(col, 0.95)
    rows = list(csv.DictReader(io.StringIO(client.get(f"/api/studies/{sid}/results.csv").text)))
    assert [float(x["max_final_error"]) for x in rows] == list(col)
    assert rows[0]["params.kp"] == "100.0" and rows[0]["status"] == "completed"
    member = client.get(f"/api/studies/{sid}/members/5").json()
    assert member["request"]["params"] == {"kp": 900.0, "kd": 30.0}
    assert member["result"]["metrics"]["max_final_error"] == col[5]
    listed = client.get("/api/studies").json()
    assert sid in [x["id"] for x in listed["items"]]
    assert client.delete(f"/api/studies/{sid}").status_code == 204
    assert client.get(f"/api/studies/{sid}").status_code == 404


def _sse(lines: Iterator[str]) -> list[tuple[str, dict]]:
    out, name = [], None
    for line in lines:
        if line.startswith("event:"):
            name = line.split(":", 1)[1].strip()
        elif line.startswith("data:") and name:
            out.append((name, json.loads(line.split(":", 1)[1])))
            if name in ("done", "error"):
                break
    return out


def test_samples_study_is_seeded(client: TestClient) -> None:
    spec = {
        "base": BASE,
        "samples": {"n": 8, "seed": 3, "plant.scale.mass": {"uniform": [0.8, 1.2]}},
    }
    sid = client.post("/api/studies", json=spec).json()["id"]
    body = wait_study(client, sid)
    assert body["status"] == "completed" and body["summary"]["success_rate"] == 1.0
    items = client.get(f"/api/studies/{sid}/results").json()["items"]
    rng = np.random.default_rng([3, 4])
    assert items[4]["values"]["plant.scale.mass"] == rng.uniform(0.8, 1.2)


def test_a_member_out_of_bounds_fails_alone(client: TestClient) -> None:
    spec = {"base": BASE, "samples": {"n": 30, "seed": 1, "duration": {"normal": [0.2, 0.3]}}}
    sid = client.post("/api/studies", json=spec).json()["id"]
    body = wait_study(client, sid)
    assert body["status"] == "completed"
    items = client.get(f"/api/studies/{sid}/results").json()["items"]
    bad = [m for m in items if m["values"]["duration"] <= 0]
    assert bad and all(m["status"] == "failed" and "duration" in m["reason"] for m in bad)
    assert body["counts"]["completed"] == 30 - len(bad)


def test_cancel_and_the_queue_limit(client: TestClient) -> None:
    # 200 members of 4 s (about a second of two workers here, many times the few requests
    # below; one batch, 13 members, a fraction of that): the first study is still running
    # when it is cancelled
    long = {
        "base": {**BASE, "duration": 4.0},
        "grid": {"params.kp": [100.0 + i for i in range(200)]},
    }
    first = client.post("/api/studies", json=long).json()["id"]
    deadline = time.monotonic() + 30
    while client.get(f"/api/studies/{first}").json()["status"] == "queued":
        assert time.monotonic() < deadline
        time.sleep(0.05)
    second = client.post("/api/studies", json=long)
    assert second.status_code == 202  # waits in the one-place queue
    third = client.post("/api/studies", json=long)
    assert third.status_code == 429
    assert client.post(f"/api/studies/{second.json()['id']}/cancel").status_code == 202
    assert client.delete(f"/api/studies/{first}").status_code == 409  # still running
    assert client.post(f"/api/studies/{first}/cancel").status_code == 202
    body = wait_study(client, first)
    assert body["status"] == "cancelled" and body["done"] < 200
    assert client.post(f"/api/studies/{first}/cancel").status_code == 409
    assert wait_study(client, second.json()["id"])["status"] == "cancelled"
    # Single runs go on while studies execute, and after.
    run = client.post("/api/runs", json=BASE).json()["id"]
    assert wait_status(client, run)["status"] == "completed"


@pytest.mark.parametrize(
    ("spec", "loc"),
    [
        ({"base": BASE, "grid": {"params.nope": [1.0]}}, ["body", "grid", "params.nope"]),
        ({"base": BASE, "grid": {"params.kp": []}}, ["body", "grid", "params.kp"]),
        (
            {"base": BASE, "samples": {"n": 501, "params.kp": {"uniform": [1, 2]}}},
            ["body", "samples", "n"],
        ),
        (
            {"base": BASE, "grid": {"params.kp": [1.0] * 30, "params.kd": [1.0] * 30}},
            ["body", "grid"],
        ),
        ({"base": BASE, "grid": {"params.kp": [300.0, -5.0]}}, ["body", "grid", "params.kp", 1]),
        ({"base": BASE, "grid": {"duration": [1.0, 1e6]}}, ["body", "grid", "duration", 1]),
        (
            {"base": {**BASE, "duration": -1}, "grid": {"params.kp": [1.0]}},
            ["body", "base", "duration"],
        ),
        ({"base": BASE, "grid": {"params.kp": [1.0]}, "metrics": ["x"]}, ["body", "metrics", 0]),
        ({"base": BASE, "grid": {"params.kp": [1.0]}, "extra": 1}, ["body", "extra"]),
        (
            {"base": BASE, "grid": {"params.kp": [1.0]}, "keep_trajectories": True},
            ["body", "keep_trajectories"],
        ),
    ],
)
def test_bad_specs_are_422_naming_the_field(client: TestClient, spec: dict, loc: list) -> None:
    r = client.post("/api/studies", json=spec)
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"] == loc


def test_unknown_study_is_404(client: TestClient) -> None:
    assert client.get("/api/studies/nope").status_code == 404
    assert client.get("/api/studies/nope/results.csv").status_code == 404


@pytest.mark.parametrize(
    "name", ["ilc_convergence", "payload_robustness", "model_error_monte_carlo"]
)
def test_presets_are_valid_studies(name: str, tmp_path) -> None:
    from app.studies.presets import PRESETS
    from app.studies.service import StudyService

    spec = StudyService(make_settings(tmp_path)).validate(PRESETS[name])
    assert spec.n == {"ilc_convergence": 24, "payload_robustness": 22}.get(name, 1000)


def _allocator_environment() -> dict[str, str | None]:  # runs in each worker
    import os

    return {k: os.environ.get(k) for k in ("MALLOC_TRIM_THRESHOLD_", "OMP_NUM_THREADS")}


def test_embedded_workers_keep_glibcs_dynamic_mmap_threshold(client: TestClient) -> None:
    """Dask's default pre-spawn MALLOC_TRIM_THRESHOLD_ is unset for the embedded workers
    (app/studies/engine.py); the rest of Dask's pre-spawn environment is kept."""
    import dask
    import distributed  # noqa: F401 - loads Dask's distributed.yaml defaults

    dask_default = dask.config.get("distributed.nanny.pre-spawn-environ")
    assert dask_default["MALLOC_TRIM_THRESHOLD_"] is not None  # what the engine undoes
    engine = client.app.state.studies.engine
    seen = engine.client().run(_allocator_environment)
    assert len(seen) == 2
    for env in seen.values():
        assert env == {"MALLOC_TRIM_THRESHOLD_": None, "OMP_NUM_THREADS": "1"}
