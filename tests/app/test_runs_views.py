"""One RunRecord for every view of a run, the lifecycle table, and the typed worker messages.

References: the API's own schema (``RunView``), SQLite (a record written and read back), a
fresh service reading only the store, and a real worker process spoken to over its pipe.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import pickle
import threading
import time
import typing
from dataclasses import FrozenInstanceError, replace

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.runs.events import EventLog, concat_samples, replay
from app.runs.service import RunService
from app.runs.spec import normalize, validate
from app.runs.store import RunStore
from app.runs.views import ACTIVE, ERRORS, FINISHED, TRANSITIONS, RunRecord, RunStatus
from app.runs.worker import (
    RunDone,
    RunFailed,
    RunSamples,
    RunStarted,
    StartRun,
    StopWorker,
    WorkerReady,
    worker_main,
)
from app.schemas import RunView

from .conftest import in_flight, make_settings, wait_status

# -- the lifecycle ---------------------------------------------------------------------------


def test_the_statuses_are_those_the_api_documents() -> None:
    documented = typing.get_args(RunView.model_fields["status"].annotation)
    assert sorted(documented) == sorted(s.value for s in RunStatus)
    assert set(ACTIVE) == {"queued", "running"}
    assert set(ACTIVE) | set(FINISHED) == set(RunStatus) and not set(ACTIVE) & set(FINISHED)


def test_no_run_can_stay_in_flight_and_a_finished_run_moves_nowhere() -> None:
    # stop() interrupts, a dead worker fails or cancels: every active status must allow them
    for status in ACTIVE:
        assert {RunStatus.INTERRUPTED, RunStatus.FAILED, RunStatus.CANCELLED} <= TRANSITIONS[status]
    record = RunRecord("r", RunStatus.QUEUED, "api", None, 1.0, {}, None)
    with pytest.raises(ValueError, match="cannot become"):
        record.moved_to(RunStatus.COMPLETED)  # it never ran
    running = record.moved_to(RunStatus.RUNNING, started_at=2.0)
    for end in FINISHED:
        done = running.ended(end, finished_at=3.0)
        assert done.status.finished and done.t is None and not done.cancel_requested
        assert (done.last_event()[0] == "error") == (end in ERRORS)
        for target in RunStatus:
            with pytest.raises(ValueError):
                done.moved_to(target)
    assert running.ended(RunStatus.COMPLETED, finished_at=3.0).progress == 1.0
    with pytest.raises(ValueError):
        running.ended(RunStatus.RUNNING)


def test_a_final_record_reads_back_from_the_store_as_the_same_view(tmp_path) -> None:
    store = RunStore(tmp_path)
    try:
        queued = RunRecord(
            id="0123456789abcdef",
            status=RunStatus.QUEUED,
            source="scene",
            label="a label",
            created_at=1_700_000_000.125,
            request={"controller": "pd", "duration": 0.04},
            config={"controller": "pd", "duration": 0.04},
        )
        store.insert(queued.id, queued.request, "scene", queued.label, created_at=queued.created_at)
        running = queued.moved_to(RunStatus.RUNNING, started_at=1_700_000_001.5)
        store.update(queued.id, status="running", started_at=running.started_at)
        arrays = {"t": np.array([0.0, 0.02, 0.04]), "q": np.arange(18.0).reshape(3, 6)}
        final = running.advanced(0.5, 0.02, 2).ended(
            RunStatus.COMPLETED,
            finished_at=1_700_000_002.75,
            n_samples=3,
            metrics={"e_final": 1e-3},
            info={"nfev": 12},
            events=[{"kind": "ilc_update", "t": 0.02}],
            reason=None,
        )
        store.finish(final.id, arrays=arrays, stream=[], **final.final_columns())
        row = store.get(final.id)
        assert RunRecord.from_row(row).view() == final.view()
        stored = store.arrays(final.id)
        for name, a in arrays.items():
            np.testing.assert_array_equal(stored[name], a)
    finally:
        store.close()


def test_a_stored_stream_replays_as_it_was_appended() -> None:
    log = EventLog()
    chunks = [(0, {"t": np.array([0.0, 0.1])}), (2, {"t": np.array([0.2])})]
    log.append("progress", {"status": "queued", "progress": 0.0, "t": 0.0})
    for start, arrays in chunks:
        log.append("samples", start_index=start, arrays=arrays)
    log.append("done", {"status": "completed"}, close=True)
    live = log.since(0)[0]
    replayed = replay(log.index(), concat_samples(chunks), "completed", None)
    assert [(e.id, e.name, e.raw) for e in replayed] == [(e.id, e.name, e.raw) for e in live]
    # a run stored without its stream (the process died): queued, then the error
    lost = replay(None, {}, "interrupted", "the service stopped")
    assert [e.name for e in lost] == ["progress", "error"]
    assert lost[-1].data == {"status": "interrupted", "message": "the service stopped"}


# -- the views of one run, through the API ---------------------------------------------------


def test_the_live_final_and_stored_views_of_one_run_agree(tmp_path, monkeypatch) -> None:
    settings = make_settings(tmp_path, workers=1, max_duration=3600.0)
    body = in_flight(50.0, label="v")  # conftest: in flight for seconds; 3001 samples
    with TestClient(create_app(settings)) as c:
        service = c.app.state.runs
        assert service.wait_ready(120)
        # Hold the store write, as a slow disk would: the run stays finished in memory.
        gate, real_finish = threading.Event(), service.store.finish

        def slow_finish(*args, **kwargs):
            gate.wait(60)
            return real_finish(*args, **kwargs)

        monkeypatch.setattr(service.store, "finish", slow_finish)
        accepted = c.post("/api/runs", json=body).json()
        run_id = accepted["id"]
        running = wait_status(c, run_id, {"running"})
        final_live = wait_status(c, run_id, {"completed"})
        assert service.store.get(run_id)["status"] == "running", "not stored yet"
        gate.set()
        deadline = time.monotonic() + 30
        while service.store.get(run_id)["status"] != "completed":
            assert time.monotonic() < deadline
            time.sleep(0.02)
        stored = c.get(f"/api/runs/{run_id}").json()
        listed = next(i for i in c.get("/api/runs").json()["items"] if i["id"] == run_id)

    assert final_live == stored == listed
    fresh = RunService(settings)  # another process's view: the store only, no workers
    try:
        assert fresh.get(run_id) == stored
    finally:
        fresh.stop()
    fixed = ("id", "source", "label", "created_at", "request", "urls")
    for view in (accepted, running):
        assert {k: view[k] for k in fixed} == {k: stored[k] for k in fixed}
    assert running["started_at"] == stored["started_at"] < stored["finished_at"]
    assert stored["n_samples"] == 3001 and stored["progress"] == 1.0
    assert stored["t"] is None and stored["cancel_requested"] is False
    assert RunView.model_validate(stored).id == run_id


# -- the worker process and its messages -----------------------------------------------------


def test_messages_are_frozen_values_that_cross_a_process_boundary() -> None:
    msg = RunSamples(0, "r", 10, {"t": np.array([1.0, 2.0])}, 0.5, 2.0)
    with pytest.raises(FrozenInstanceError):
        msg.progress = 1.0  # type: ignore[misc]
    back = pickle.loads(pickle.dumps(msg))
    assert replace(back, arrays={}) == replace(msg, arrays={})
    np.testing.assert_array_equal(back.arrays["t"], msg.arrays["t"])
    for m in (StartRun(1, "r", {"a": 1}), StopWorker(), WorkerReady(3), RunFailed(1, "r", "x")):
        assert pickle.loads(pickle.dumps(m)) == m


def _recv(conn, timeout: float = 120.0):
    assert conn.poll(timeout), "the worker sent nothing"
    return conn.recv()


def test_a_worker_process_speaks_the_typed_protocol(tmp_path) -> None:
    ctx = mp.get_context("spawn")
    conn, child = ctx.Pipe(duplex=True)
    cancel = ctx.Value("q", 0, lock=False)
    process = ctx.Process(target=worker_main, args=(7, child, cancel, os.getpid(), 0.1))
    process.start()
    child.close()
    try:
        assert _recv(conn) == WorkerReady(7)
        spec = normalize(
            validate({"controller": "pd_gravity", "duration": 0.3, "output_rate": 100.0}),
            make_settings(tmp_path),
        )
        conn.send(StartRun(1, "run-a", spec))
        messages = [_recv(conn)]
        while not isinstance(messages[-1], RunDone | RunFailed):
            messages.append(_recv(conn))
        started, *samples, done = messages
        assert isinstance(started, RunStarted) and started.run_id == "run-a"
        assert samples and all(isinstance(s, RunSamples) for s in samples)
        assert isinstance(done, RunDone) and done.status == "completed", done
        # the chunks tile the run's samples, and the progress ends at 1
        assert [s.start_index for s in samples] == list(
            np.cumsum([0] + [len(s.arrays["t"]) for s in samples[:-1]])
        )
        streamed = concat_samples([(s.start_index, s.arrays) for s in samples])
        assert len(done.arrays["t"]) == 31 and done.arrays["t"][-1] == pytest.approx(0.3)
        for name, a in done.arrays.items():
            np.testing.assert_array_equal(streamed[name], a, err_msg=name)
        assert samples[-1].progress == pytest.approx(1.0)

        conn.send(StartRun(2, "run-b", {**spec, "controller": "no_such_controller"}))
        failed = _recv(conn)
        assert isinstance(failed, RunFailed) and failed.run_id == "run-b"
        assert failed.message.split(":")[0].endswith("Error")

        conn.send(StopWorker())
        process.join(30)
        assert process.exitcode == 0
    finally:
        if process.is_alive():
            process.kill()
        conn.close()
