"""Runs through the API and the in-process RunService: SSE vs stored data, resume, cancel,
queue full, validation against the controller's schema, plant variations, history."""

from __future__ import annotations

import json
import threading
import time

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.errors import FieldError, QueueFullError
from app.main import create_app

from .conftest import in_flight, make_settings, read_sse, wait_status

LONG = in_flight(10.0)  # conftest: in flight for seconds, stable
SHORT = {"controller": "pd_gravity", "duration": 2.0, "output_rate": 100.0}
# odeint hands out a continuous run's samples once per 10 s span: an ILC run updating every
# 0.25 s streams a chunk per update (eight in 2 s)
STREAMED = {
    "controller": "ilc_gravity",
    "params": {"period": 0.25},
    "duration": 2.0,
    "output_rate": 100.0,
}


@pytest.fixture(scope="module")
def runs_client(tmp_path_factory):
    settings = make_settings(
        tmp_path_factory.mktemp("runs"),
        workers=1,
        queue_size=1,
        max_duration=3600.0,
        max_samples=1_000_000,
    )
    with TestClient(create_app(settings), raise_server_exceptions=False) as c:
        assert c.app.state.runs.wait_ready(120)
        yield c


def concat_samples(events: list[dict]) -> dict[str, np.ndarray]:
    chunks = [e["data"] for e in events if e["event"] == "samples"]
    expected_start = 0
    for c in chunks:
        assert c["start_index"] == expected_start
        expected_start += c["n"]
    names = [k for k in chunks[0] if k not in ("start_index", "n")]
    return {n: np.concatenate([np.array(c[n], dtype=float) for c in chunks]) for n in names}


def as_float(value) -> np.ndarray:
    return np.array(json.loads(json.dumps(value).replace("null", "NaN")), dtype=float)


def test_run_streamed_over_sse_matches_its_stored_data(runs_client) -> None:
    c = runs_client
    r = c.post("/api/runs", json=SHORT)
    assert r.status_code == 202
    body = r.json()
    run_id = body["id"]
    assert body["status"] in ("queued", "running")
    assert body["urls"] == {
        "self": f"/api/runs/{run_id}",
        "data": f"/api/runs/{run_id}/data",
        "csv": f"/api/runs/{run_id}/data.csv",
        "events": f"/api/runs/{run_id}/events",
    }
    events = read_sse(c, body["urls"]["events"])
    # a large samples event is sent in pieces, the id on its last one
    assert [e["id"] for e in events if e["id"] is not None] == list(
        range(1, len([e for e in events if e["id"] is not None]) + 1)
    )
    assert events[-1]["id"] is not None
    assert events[-1]["event"] == "done"
    assert {e["event"] for e in events} == {"progress", "samples", "done"}
    progress = [e["data"]["progress"] for e in events if e["event"] == "progress"]
    assert progress == sorted(progress) and progress[-1] == pytest.approx(1.0)
    streamed = concat_samples(events)

    stored = c.get(body["urls"]["data"]).json()
    assert {"t", "q", "dq", "tau", "qd", "dqd", "e", "p", "p_d"} <= set(stored)
    assert set(streamed) == set(stored)
    for name, values in stored.items():
        np.testing.assert_array_equal(streamed[name], as_float(values), err_msg=name)
    t = np.array(stored["t"])
    assert len(t) == 201 and t[-1] == pytest.approx(2.0)

    status = c.get(f"/api/runs/{run_id}").json()
    assert status["status"] == "completed" and status["progress"] == 1.0
    assert status["metrics"] == events[-1]["data"]["metrics"]
    assert status["config"]["controller"] == "pd_gravity"
    # the report's claim: PD + gravity compensation converges to qd
    e_final = np.abs(np.array(stored["e"])[-1])
    assert e_final.max() < 0.05

    # CSV: a header with one column per component, the same numbers
    lines = c.get(body["urls"]["csv"]).text.strip().splitlines()
    header = lines[0].split(",")
    assert header[:8] == ["t", "q1", "q2", "q3", "q4", "q5", "q6", "dq1"]
    assert {"tau6", "p_x", "p_y", "p_z", "p_d_z"} <= set(header)
    assert len(lines) == 1 + len(t)
    row = np.array(lines[-1].split(","), dtype=float)
    assert row[header.index("q3")] == pytest.approx(stored["q"][-1][2], rel=1e-10)
    assert row[header.index("p_y")] == pytest.approx(stored["p"][-1][1], rel=1e-10)


def test_late_client_gets_the_same_stream_and_last_event_id_resumes(runs_client) -> None:
    c = runs_client
    run_id = c.post("/api/runs", json=STREAMED).json()["id"]
    live = read_sse(c, f"/api/runs/{run_id}/events")
    assert len(live) > 8 and [e["id"] for e in live] == list(range(1, len(live) + 1))
    wait_status(c, run_id, {"completed"})
    late = read_sse(c, f"/api/runs/{run_id}/events")  # replayed from the store
    assert late == live
    resumed = read_sse(c, f"/api/runs/{run_id}/events", headers={"Last-Event-ID": "5"})
    assert resumed == live[5:]
    assert read_sse(c, f"/api/runs/{run_id}/events?after=7") == live[7:]


def test_cancel_a_running_run_then_delete_it(runs_client) -> None:
    c = runs_client
    run_id = c.post("/api/runs", json=LONG).json()["id"]
    wait_status(c, run_id, {"running"})
    t0 = time.monotonic()
    r = c.post(f"/api/runs/{run_id}/cancel")
    assert r.status_code == 202
    events = read_sse(c, f"/api/runs/{run_id}/events")
    assert events[-1]["event"] == "done"
    assert events[-1]["data"]["status"] == "cancelled"
    assert time.monotonic() - t0 < 10
    body = wait_status(c, run_id, {"cancelled"})
    assert body["progress"] < 0.5
    n = len(c.get(f"/api/runs/{run_id}/data").json().get("t", []))
    assert n < int(LONG["duration"] * LONG["output_rate"]) + 1  # fewer than the whole run
    assert c.delete(f"/api/runs/{run_id}").status_code == 204
    assert c.get(f"/api/runs/{run_id}").status_code == 404


def test_queue_full_answers_429_with_retry_after(runs_client) -> None:
    c = runs_client
    a = c.post("/api/runs", json=LONG).json()["id"]
    wait_status(c, a, {"running"})
    b = c.post("/api/runs", json=LONG)
    assert b.status_code == 202 and b.json()["status"] == "queued"
    full = c.post("/api/runs", json=SHORT)
    assert full.status_code == 429
    assert int(full.headers["Retry-After"]) >= 1
    # cancelling the queued one frees its slot at once
    assert c.post(f"/api/runs/{b.json()['id']}/cancel").status_code == 202
    assert c.get(f"/api/runs/{b.json()['id']}").json()["status"] == "cancelled"
    assert c.post(f"/api/runs/{a}/cancel").status_code == 202
    wait_status(c, a, {"cancelled"})


@pytest.mark.parametrize(
    ("body", "loc"),
    [
        ({"controller": "pd", "params": {"kq": 1.0}}, ["body", "params", "kq"]),
        ({"controller": "pd", "params": {"kp": -5.0}}, ["body", "params", "kp"]),
        ({"controller": "pd", "params": {"kp": 1e12}}, ["body", "params", "kp"]),
        ({"controller": "pd", "params": {"qd": [0.0] * 5}}, ["body", "params", "qd"]),
        ({"controller": "pd", "params": {"kp": "high"}}, ["body", "params", "kp"]),
        (
            {"controller": "adaptive_slotine_li", "params": {"gamma_weights": [1.0] * 35}},
            ["body", "params", "gamma_weights"],
        ),
        (
            {"controller": "adaptive_gravity", "params": {"gamma_weights": [1.0] * 35 + [-1.0]}},
            ["body", "params", "gamma_weights"],
        ),
        (
            {"controller": "adaptive_slotine_li", "params": {"gamma_weights": [0.0] * 36}},
            ["body", "params", "gamma_weights"],
        ),
        ({"controller": "nope"}, ["body", "controller"]),
        ({"scenario": "9.9.9"}, ["body", "scenario"]),
        ({"controller": "pd", "duration": 4000.0}, ["body", "duration"]),
        ({"controller": "pd", "duration": -1.0}, ["body", "duration"]),
        ({"controller": "pd", "duration": 3600.0, "output_rate": 2000.0}, ["body", "output_rate"]),
        ({"controller": "pd", "q0": [0.0] * 7}, ["body", "q0"]),
        ({"controller": "pd", "target": [0.1, 0.2, 0.3, 0.4]}, ["body", "target"]),
        ({"controller": "pd", "plant": {"payload": {"mass": -1.0}}}, ["body", "plant", "payload"]),
        ({"controller": "pd", "model": {"scale": {"mass": 0.0}}}, ["body", "model", "scale"]),
        ({"controller": "pd", "unknown_field": 1}, ["body", "unknown_field"]),
    ],
)
def test_bad_run_requests_get_422_naming_the_field(runs_client, body, loc) -> None:
    r = runs_client.post("/api/runs", json=body)
    assert r.status_code == 422, r.text
    locs = [d["loc"][: len(loc)] for d in r.json()["detail"]]
    assert loc in locs, r.json()


def test_an_unmodelled_payload_leaves_the_offset_gravity_compensation_cannot_cancel(
    runs_client,
) -> None:
    c = runs_client
    base = {"controller": "pd_gravity", "duration": 4.0, "output_rate": 50.0}
    nominal = c.post("/api/runs", json=base).json()["id"]
    loaded = c.post(
        "/api/runs", json={**base, "plant": {"payload": {"mass": 3.0, "com": [0, 0, 0.05]}}}
    ).json()["id"]
    for run_id in (nominal, loaded):
        wait_status(c, run_id, {"completed"})
    e_nom = np.abs(np.array(c.get(f"/api/runs/{nominal}/data").json()["e"])[-1]).max()
    e_load = np.abs(np.array(c.get(f"/api/runs/{loaded}/data").json()["e"])[-1]).max()
    # static equilibrium Kp e = g_plant(q) - g_model(q): a 3 kg load at the flange gives
    # several N m on the shoulder, i.e. an error of order 1e-2 rad with Kp = 300
    assert e_nom < 5e-3 < e_load < 0.2
    # the same payload in the controller's model cancels the offset again
    matched = c.post(
        "/api/runs",
        json={
            **base,
            "plant": {"payload": {"mass": 3.0, "com": [0, 0, 0.05]}},
            "model": {"payload": {"mass": 3.0, "com": [0, 0, 0.05]}},
        },
    ).json()["id"]
    wait_status(c, matched, {"completed"})
    e_match = np.abs(np.array(c.get(f"/api/runs/{matched}/data").json()["e"])[-1]).max()
    assert e_match < 5e-3


def test_history_is_paginated_newest_first(runs_client) -> None:
    c = runs_client
    ids = []
    for _ in range(3):
        ids.append(c.post("/api/runs", json={**SHORT, "duration": 0.5}).json()["id"])
        wait_status(c, ids[-1], {"completed"})
    page = c.get("/api/runs?limit=2&offset=0").json()
    assert [item["id"] for item in page["items"]] == ids[::-1][:2]
    assert page["total"] >= 3 and page["limit"] == 2
    nxt = c.get("/api/runs?limit=2&offset=2").json()
    assert nxt["items"][0]["id"] == ids[0]
    assert c.get("/api/runs?limit=0").status_code == 422
    assert c.get("/api/runs?offset=-1").status_code == 422


def test_run_service_for_in_process_callers_is_thread_safe(runs_client) -> None:
    service = runs_client.app.state.runs
    with pytest.raises(FieldError) as err:
        service.submit({"controller": "pd", "params": {"kp": -1.0}})
    assert err.value.details[0]["loc"] == ["body", "params", "kp"]
    with pytest.raises(FieldError):
        service.submit({"controller": "pd", "duration": "long"})

    results, errors = [], []

    def launch() -> None:
        try:
            results.append(service.submit({**SHORT, "duration": 0.5}, source="scene"))
        except QueueFullError as exc:  # one worker, one queue slot: some may be refused
            errors.append(exc)

    threads = [threading.Thread(target=launch) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert results and len(results) + len(errors) == 4
    for view in results:
        wait_status(runs_client, view["id"], {"completed"})
        got = service.get(view["id"])
        assert got["status"] == "completed" and got["source"] == "scene"
        data = service.data(view["id"])
        assert data["q"].shape == (51, 6)
        np.testing.assert_array_equal(
            data["t"], as_float(runs_client.get(f"/api/runs/{view['id']}/data").json()["t"])
        )
    listed = [item["id"] for item in service.list(limit=100)["items"]]
    assert {v["id"] for v in results} <= set(listed)
    assert service.get("nope") is None and service.data("nope") is None


def test_cartesian_run_streams_nan_references_as_null(runs_client) -> None:
    c = runs_client
    run_id = c.post("/api/runs", json={"scenario": "4.3.2", "duration": 0.5}).json()["id"]
    events = read_sse(c, f"/api/runs/{run_id}/events")
    assert events[-1]["event"] == "done"
    streamed = concat_samples(events)
    stored = c.get(f"/api/runs/{run_id}/data.json").json()
    # a Cartesian controller has no joint reference: NaN in ur5core, null in JSON
    assert stored["qd"][0] == [None] * 6
    np.testing.assert_array_equal(streamed["qd"], as_float(stored["qd"]))
    np.testing.assert_array_equal(streamed["p_d"], as_float(stored["p_d"]))
    assert np.all(np.isfinite(as_float(stored["p_d"])))
    assert ",nan," in c.get(f"/api/runs/{run_id}/data.csv").text.splitlines()[1]


def test_store_is_sqlite_in_wal_mode(runs_client) -> None:
    import sqlite3

    path = runs_client.app.state.settings.data_dir / "runs.sqlite3"
    with sqlite3.connect(path) as db:
        assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        statuses = {row[0] for row in db.execute("SELECT status FROM runs")}
    assert "completed" in statuses


def test_a_client_joining_mid_run_gets_the_missed_events_then_the_live_rest(runs_client) -> None:
    c = runs_client
    run_id = c.post(
        "/api/runs", json={"controller": "ilc_gravity", "duration": 300.0, "output_rate": 10.0}
    ).json()["id"]
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        view = c.get(f"/api/runs/{run_id}").json()
        if view["n_samples"] > 0:
            break
        time.sleep(0.01)
    assert view["status"] == "running", "the run must still be live when the client joins"
    joined = read_sse(c, f"/api/runs/{run_id}/events")
    assert [e["id"] for e in joined] == list(range(1, len(joined) + 1))
    assert joined[0]["data"]["status"] == "queued" and joined[-1]["event"] == "done"
    streamed = concat_samples(joined)
    stored = c.get(f"/api/runs/{run_id}/data").json()
    np.testing.assert_array_equal(streamed["q"], as_float(stored["q"]))
    assert len(streamed["t"]) == 3001


def test_run_data_json_is_streamed_in_pieces_that_parse_to_the_arrays() -> None:
    """/data is sent in pieces (a long run is ~100 MB of JSON); together they are the object
    of every signal, NaN as null, whatever the piece size."""
    from app.api.runs import _json_chunks

    rng = np.random.default_rng(0)
    q = rng.normal(size=(7, 6))
    q[3, 2] = np.nan
    arrays = {"t": np.arange(7) * 0.1, "q": q, "M": rng.normal(size=(7, 2, 2)), "x": np.zeros(0)}
    for rows in (1, 3, 7, 100):
        pieces = list(_json_chunks(arrays, rows=rows))
        assert len(pieces) > 4
        got = json.loads(b"".join(pieces))
        assert list(got) == ["t", "q", "M", "x"]
        np.testing.assert_array_equal(got["t"], arrays["t"])
        assert got["q"][3][2] is None
        np.testing.assert_array_equal(np.array(got["q"], dtype=float), q)
        np.testing.assert_array_equal(got["M"], arrays["M"])
        assert got["x"] == []
