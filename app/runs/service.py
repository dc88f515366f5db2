"""The run service: a bounded queue, a pool of warm worker processes, the store, the events.

``RunService`` is what ``POST /api/runs`` and the 3D scene both use (``app.state.runs``), so
every run, whoever launched it, shows in the dashboard's history.
"""

from __future__ import annotations

import asyncio
import itertools
import logging
import multiprocessing as mp
import multiprocessing.connection as mp_connection
import os
import threading
import time
import uuid
from collections import deque
from collections.abc import AsyncIterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pydantic import ValidationError

from ..config import Settings
from ..errors import FieldError, NotFoundError, QueueFullError
from ..schemas import RunRequest
from .events import Event, EventLog
from .spec import normalize
from .store import RunStore
from .worker import worker_main

log = logging.getLogger("ur5studio.runs")

__all__ = ["RunService"]

_CANCEL_GRACE = 10.0  # [s] a run that ignores cancel() this long loses its worker process


@dataclass
class _Worker:
    index: int
    process: Any
    cancel: Any
    conn: Any
    closed: bool = False
    ready: bool = False
    run_id: str | None = None
    failures: int = 0
    retry_at: float | None = None


@dataclass
class _LiveRun:
    id: str
    seq: int
    spec: dict[str, Any]
    request: dict[str, Any]
    source: str
    label: str | None
    created_at: float
    status: str = "queued"
    progress: float = 0.0
    t: float = 0.0
    started_at: float | None = None
    worker: int | None = None
    cancel_requested: bool = False
    final: dict[str, Any] | None = None
    chunks: list[tuple[int, dict[str, NDArray[Any]]]] = field(default_factory=list)
    log: EventLog = field(default_factory=EventLog)


def _concat(chunks: list[tuple[int, dict[str, NDArray[Any]]]]) -> dict[str, NDArray[Any]]:
    if not chunks:
        return {}
    names = chunks[0][1].keys()
    return {n: np.concatenate([np.asarray(c[n]) for _, c in chunks]) for n in names}


class RunService:
    """Launch, follow, list and cancel controller runs; thread-safe.

    Runs execute in ``settings.workers`` warm worker processes (multiprocessing *spawn*),
    never in the caller's thread nor on the event loop; at most ``settings.queue_size`` wait
    for a worker. Results persist in SQLite under ``settings.data_dir``.

    Methods (all thread-safe; the 3D scene calls them from viser's callback threads):

    * ``submit(request: dict, source="api") -> dict``: the body of ``POST /api/runs``
      (``{"scenario": "4.1.2", ...}`` or ``{"controller": "pd", "params": {...}, ...}``),
      validated exactly as the endpoint does. Returns the run's status dict (as
      ``get``), with ``id`` and ``urls``. Raises :class:`app.errors.FieldError` (a
      ``ValueError`` whose ``details`` name the fields) on invalid input and
      :class:`app.errors.QueueFullError` when the queue is full.
    * ``get(run_id) -> dict | None``: status (queued, running, completed, diverged,
      cancelled, interrupted, failed), progress in [0, 1], request, config, metrics, info
      (e.g. the ILC convergence bound), events, error; ``None`` for an unknown id.
    * ``data(run_id) -> dict[str, np.ndarray] | None``: every signal ("t", "q", "dq",
      "tau", "qd", "dqd", "e", "p", "p_d", ...), the samples so far while running.
    * ``list(limit=50, offset=0) -> dict``: ``{"items": [...], "total", "limit",
      "offset"}``, newest first.
    * ``cancel(run_id) -> dict | None``: cancels a queued or running run (it ends
      ``cancelled``); finished runs are left alone. ``delete(run_id)`` removes a finished
      one.
    * ``stream(run_id, last_event_id=0)``: async iterator of :class:`Event` (the SSE feed).
    """

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self.store = RunStore(settings.data_dir)
        interrupted = self.store.mark_interrupted()
        if interrupted:
            log.warning(
                "%d run(s) in flight when the service last stopped: interrupted", interrupted
            )
        self._lock = threading.RLock()
        self._live: dict[str, _LiveRun] = {}
        self._pending: deque[str] = deque()
        self._to_persist: list[_LiveRun] = []
        self._seq = itertools.count(1)
        self._ctx = mp.get_context("spawn")
        self._workers: list[_Worker] = []
        self._reader: threading.Thread | None = None
        self._stopping = threading.Event()
        self.started = False

    # -- lifecycle ---------------------------------------------------------------------------

    def start(self) -> None:
        """Spawn the worker processes (they warm up in the background) and the reader."""
        with self._lock:
            if self.started:
                return
            self._workers = [self._spawn(i) for i in range(self.settings.workers)]
            self._reader = threading.Thread(target=self._read, name="ur5-runs", daemon=True)
            self._reader.start()
            self.started = True
        # Import and exercise the validation path once, so the first POST is fast too.
        try:
            normalize(RunRequest(controller="pd_gravity", duration=0.1), self.settings)
        except Exception:  # a warm-up: real requests report real errors
            log.exception("run validation warm-up failed")

    def interrupt(self) -> None:
        """The first half of :meth:`stop` (on SIGTERM, before open connections are closed):
        accept no more runs, end the running and queued ones ``interrupted`` (their event
        streams get that last event and end), store them, and stop the workers. Reads keep
        working until :meth:`stop`."""
        with self._lock:
            if not self.started or self._stopping.is_set():
                return
            self._stopping.set()
            for w in self._workers:
                try:
                    w.conn.send(("stop",))
                except (OSError, ValueError):
                    pass
            # Busy or still warming up: they would read "stop" only when done.
            busy = [w for w in self._workers if w.run_id is not None or not w.ready]
            live = [run for run in self._live.values() if run.final is None]
            for run in live:
                self._finish(run, "interrupted", error="the service stopped during the run")
        for w in busy:
            w.process.terminate()
        self._flush()
        log.info("run service stopping", extra={"interrupted": len(live)})

    def stop(self) -> None:
        """Cancel what is in flight (marked ``interrupted``), stop workers, close the store."""
        with self._lock:
            if not self.started:
                self.store.close()
                return
        self.interrupt()
        for w in self._workers:
            w.process.join(timeout=3)
            if w.process.is_alive():
                w.process.kill()
                w.process.join(timeout=3)
        if self._reader is not None:
            self._reader.join(timeout=3)
        self._flush()
        for w in self._workers:
            w.conn.close()
        self.store.close()
        self.started = False

    def workers_status(self) -> dict[str, int]:
        """``{"total", "ready", "alive", "busy", "queued"}``: the pool at a glance."""
        with self._lock:
            return {
                "total": len(self._workers),
                "ready": sum(1 for w in self._workers if w.ready and w.process.is_alive()),
                "alive": sum(1 for w in self._workers if w.process.is_alive()),
                "busy": sum(1 for w in self._workers if w.run_id is not None),
                "queued": len(self._pending),
            }

    def wait_ready(self, timeout: float = 60.0) -> bool:
        """Block until every worker is warm (tests and benchmarks use this)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self._lock:
                if self._workers and all(w.ready for w in self._workers):
                    return True
            time.sleep(0.05)
        return False

    def _spawn(self, index: int) -> _Worker:
        conn, child = self._ctx.Pipe(duplex=True)
        cancel = self._ctx.Value("q", 0, lock=False)
        process = self._ctx.Process(
            target=worker_main,
            args=(index, child, cancel, os.getpid(), self.settings.run_chunk_duration),
            name=f"ur5-worker-{index}",
            daemon=True,
        )
        process.start()
        child.close()
        return _Worker(index, process, cancel, conn)

    # -- public API --------------------------------------------------------------------------

    def submit(self, request: dict[str, Any] | RunRequest, source: str = "api") -> dict[str, Any]:
        """Validate and enqueue a run (see the class docstring); returns its status dict."""
        if isinstance(request, RunRequest):
            body = request
        else:
            try:
                body = RunRequest.model_validate(request)
            except ValidationError as exc:
                raise FieldError.from_errors(
                    [{**e, "loc": ("body", *e["loc"])} for e in exc.errors()]
                ) from None
        spec = normalize(body, self.settings)
        with self._lock:
            if not self.started or self._stopping.is_set():
                raise QueueFullError("the run service is not running", retry_after=5)
            free = sum(1 for w in self._workers if w.run_id is None)
            if len(self._pending) >= self.settings.queue_size + free:
                raise QueueFullError(
                    f"the run queue is full ({self.settings.queue_size} waiting); retry later",
                    retry_after=max(1, int(self.settings.run_chunk_duration * 8)),
                )
            run_id = uuid.uuid4().hex[:16]
            request_json = body.model_dump(exclude_none=True)
            self.store.insert(run_id, request_json, source, body.label)
            run = _LiveRun(
                id=run_id,
                seq=next(self._seq),
                spec=spec,
                request=request_json,
                source=source,
                label=body.label,
                created_at=time.time(),
            )
            run.log.append("progress", {"status": "queued", "progress": 0.0, "t": 0.0})
            self._live[run_id] = run
            self._pending.append(run_id)
            log.info(
                "run queued",
                extra={"run_id": run_id, "source": source, "queue_length": len(self._pending)},
            )
            self._dispatch()
            return self._live_view(run)

    def get(self, run_id: str) -> dict[str, Any] | None:
        with self._lock:
            run = self._live.get(run_id)
            if run is not None:
                return self._live_view(run)
        row = self.store.get(run_id)
        return None if row is None else self._row_view(row)

    def data(self, run_id: str) -> dict[str, NDArray[Any]] | None:
        with self._lock:
            run = self._live.get(run_id)
            if run is not None:
                if run.final is not None and run.final["arrays"]:
                    return dict(run.final["arrays"])
                return _concat(list(run.chunks))
        if not self.store.exists(run_id):
            return None
        return self.store.arrays(run_id) or {}

    def list(self, limit: int = 50, offset: int = 0) -> dict[str, Any]:
        rows, total = self.store.list(limit, offset)
        items = []
        with self._lock:
            for row in rows:
                run = self._live.get(row["id"])
                items.append(self._live_view(run) if run is not None else self._row_view(row))
        return {"items": items, "total": total, "limit": limit, "offset": offset}

    def cancel(self, run_id: str) -> dict[str, Any] | None:
        with self._lock:
            run = self._live.get(run_id)
            if run is None or run.final is not None:
                return self.get(run_id)
            run.cancel_requested = True
            if run_id in self._pending:
                self._pending.remove(run_id)
                self._finish(run, "cancelled", reason="cancelled before it started")
            elif run.worker is not None:
                self._workers[run.worker].cancel.value = run.seq
                timer = threading.Timer(_CANCEL_GRACE, self._force_cancel, (run_id, run.seq))
                timer.daemon = True
                timer.start()
        self._flush()
        return self.get(run_id)

    def delete(self, run_id: str) -> bool:
        """Remove a finished run from the store (active runs: use ``cancel``)."""
        self._flush()
        if self.is_active(run_id):
            return False
        return self.store.delete(run_id)

    def is_active(self, run_id: str) -> bool:
        """Queued or running (a finished run is not, even before it reaches the store)."""
        with self._lock:
            run = self._live.get(run_id)
            return run is not None and run.final is None

    def exists(self, run_id: str) -> bool:
        with self._lock:
            if run_id in self._live:
                return True
        return self.store.exists(run_id)

    async def stream(self, run_id: str, last_event_id: int = 0) -> AsyncIterator[Event]:
        """Events after ``last_event_id``: what was missed first, then live until the end."""
        with self._lock:
            run = self._live.get(run_id)
        if run is None:
            # Reading and decompressing a stored run is blocking work: off the event loop.
            row = await asyncio.to_thread(self.store.get, run_id)
            if row is None:
                raise NotFoundError(f"no run {run_id!r}")
            for event in await asyncio.to_thread(self._replay, row):
                if event.id > last_event_id:
                    yield event
            return
        last = last_event_id
        while True:
            events, closed = run.log.since(last)
            for event in events:
                yield event
                last = event.id
            if closed and not events:
                return
            if not events:
                await run.log.wait(last, timeout=15.0)

    # -- views -------------------------------------------------------------------------------

    def urls(self, run_id: str) -> dict[str, str]:
        base = f"/api/runs/{run_id}"
        return {
            "self": base,
            "data": f"{base}/data",
            "csv": f"{base}/data.csv",
            "events": f"{base}/events",
        }

    def _live_view(self, run: _LiveRun) -> dict[str, Any]:
        return {
            "id": run.id,
            "status": run.status,
            "progress": run.progress,
            "t": run.t,
            "source": run.source,
            "label": run.label,
            "created_at": run.created_at,
            "started_at": run.started_at,
            "finished_at": None,
            "request": run.request,
            "config": run.spec.get("config"),
            "metrics": None,
            "info": None,
            "events": [],
            "reason": None,
            "error": None,
            "n_samples": sum(len(c.get("t", ())) for _, c in run.chunks),
            "cancel_requested": run.cancel_requested,
            "urls": self.urls(run.id),
        } | self._final_view(run)

    @staticmethod
    def _final_view(run: _LiveRun) -> dict[str, Any]:
        if run.final is None:
            return {}
        f = run.final
        view = {
            k: f[k]
            for k in (
                "status",
                "progress",
                "config",
                "metrics",
                "info",
                "reason",
                "error",
                "finished_at",
            )
        }
        view["events"] = f["events"] or []
        if f["arrays"] and "t" in f["arrays"]:
            view["n_samples"] = len(f["arrays"]["t"])
        return view

    def _row_view(self, row: dict[str, Any]) -> dict[str, Any]:
        out = {
            k: row.get(k)
            for k in (
                "id",
                "status",
                "progress",
                "source",
                "label",
                "created_at",
                "started_at",
                "finished_at",
                "request",
                "config",
                "metrics",
                "info",
                "reason",
                "error",
                "n_samples",
            )
        }
        out["events"] = row.get("events") or []
        out["t"] = None
        out["cancel_requested"] = False
        out["urls"] = self.urls(row["id"])
        return out

    def _replay(self, row: dict[str, Any]) -> list[Event]:
        """The stream of a finished run, with the ids it had live."""
        stream = row.get("stream")
        if not stream:
            events = [Event(1, "progress", {"status": "queued", "progress": 0.0, "t": 0.0})]
            events.append(
                Event(2, "error", {"status": row["status"], "message": row.get("error") or ""})
            )
            return events
        arrays = self.store.arrays(row["id"]) or {}
        out = []
        for item in stream:
            if item["event"] == "samples":
                s, n = int(item["start_index"]), int(item["n"])
                chunk = {k: v[s : s + n] for k, v in arrays.items()}
                out.append(Event(item["id"], "samples", start_index=s, arrays=chunk))
            else:
                out.append(Event(item["id"], item["event"], item.get("data")))
        return out

    # -- internals ---------------------------------------------------------------------------

    def _dispatch(self) -> None:
        """Hand pending runs to idle warm workers (caller holds the lock)."""
        for w in self._workers:
            if not self._pending:
                return
            if w.ready and w.run_id is None and w.process.is_alive():
                run = self._live[self._pending.popleft()]
                w.run_id, run.worker = run.id, w.index
                try:
                    w.conn.send(("run", run.seq, run.id, run.spec))
                except OSError:  # it died just now: _check_workers fails the run
                    w.closed = True

    def _finish(
        self,
        run: _LiveRun,
        status: str,
        *,
        result: dict[str, Any] | None = None,
        arrays: dict[str, NDArray[Any]] | None = None,
        error: str | None = None,
        reason: str | None = None,
    ) -> None:
        """Record the end of a run and close its event log (lock held); ``_flush`` stores it."""
        if run.final is not None:  # already ended (e.g. a late message after a cancel)
            return
        result = result or {}
        if arrays is None:
            arrays = _concat(run.chunks)
        payload = {
            "status": status,
            "reason": result.get("reason", reason),
            "metrics": result.get("metrics"),
            "info": result.get("info"),
        }
        if status in ("failed", "interrupted"):
            run.log.append("error", {**payload, "message": error or ""}, close=True)
        else:
            run.log.append("done", payload, close=True)
        stream = []
        for e in run.log.since(0)[0]:
            if e.name == "samples":
                n = len(e.arrays["t"]) if e.arrays and "t" in e.arrays else 0
                stream.append({"id": e.id, "event": e.name, "start_index": e.start_index, "n": n})
            else:
                stream.append({"id": e.id, "event": e.name, "data": e.data})
        run.status = status
        if status == "completed":
            run.progress = 1.0
        run.final = {
            "status": status,
            "arrays": arrays or None,
            "progress": run.progress,
            "config": result.get("config", run.spec.get("config")),
            "metrics": result.get("metrics"),
            "info": result.get("info"),
            "events": result.get("events"),
            "reason": payload["reason"],
            "error": error,
            "stream": stream,
            "started_at": run.started_at,
            "finished_at": time.time(),
        }
        # Compressing and writing happen in _flush, outside the service's lock; the run
        # stays in memory (finished) until it is in the store.
        self._to_persist.append(run)
        log.log(
            logging.WARNING if status in ("failed", "interrupted") else logging.INFO,
            "run finished",
            extra={
                "run_id": run.id,
                "status": status,
                "duration_s": round(
                    run.final["finished_at"] - (run.started_at or run.created_at), 3
                ),
                "n_samples": len(arrays["t"]) if arrays and "t" in arrays else 0,
                "reason": payload["reason"],
                "error": error,
            },
        )
        if run.worker is not None and self._workers[run.worker].run_id == run.id:
            self._workers[run.worker].run_id = None

    def _flush(self) -> None:
        """Write finished runs to the store (caller must NOT hold the lock)."""
        while True:
            with self._lock:
                if not self._to_persist:
                    return
                run = self._to_persist.pop(0)
            final = dict(run.final or {})
            final.pop("finished_at", None)  # the store stamps it
            try:
                self.store.finish(run.id, **final)
            except Exception:  # the store must not take the service down
                log.exception("could not store the end of run %s", run.id)
            with self._lock:
                self._live.pop(run.id, None)

    def _force_cancel(self, run_id: str, seq: int) -> None:
        with self._lock:
            run = self._live.get(run_id)
            if run is None or run.seq != seq or run.worker is None:
                return
            w = self._workers[run.worker]
            log.warning("run %s ignored cancel(); terminating its worker", run_id)
            w.process.terminate()

    def _read(self) -> None:
        while not self._stopping.is_set():
            with self._lock:
                conns = {w.conn: w for w in self._workers if not w.closed}
            ready = mp_connection.wait(list(conns), timeout=0.2) if conns else []
            if not conns:
                time.sleep(0.2)
            for conn in ready:
                try:
                    msg = conn.recv()  # type: ignore[union-attr]
                except (EOFError, OSError, ValueError):
                    conns[conn].closed = True  # the process ended; _check_workers decides
                    continue
                try:
                    with self._lock:
                        self._handle(msg)
                except Exception:
                    log.exception("run service message %r failed", msg[:3])
            self._check_workers()
            self._flush()

    def _handle(self, msg: tuple[Any, ...]) -> None:
        kind, index = msg[0], msg[1]
        worker = self._workers[index] if index < len(self._workers) else None
        if kind == "ready":
            if worker is not None:
                worker.ready = True
            self._dispatch()
            return
        run = self._live.get(msg[2])
        if run is None:
            if kind in ("done", "failed") and worker is not None and worker.run_id == msg[2]:
                worker.run_id = None
                self._dispatch()
            return
        if kind == "started":
            run.status, run.started_at = "running", time.time()
            log.info(
                "run started",
                extra={
                    "run_id": run.id,
                    "worker": index,
                    "waited_s": round(run.started_at - run.created_at, 3),
                },
            )
            self.store.update(run.id, status="running", started_at=run.started_at)
            run.log.append("progress", {"status": "running", "progress": 0.0, "t": 0.0})
        elif kind == "chunk":
            _, _, _, start, arrays, progress, t = msg
            run.chunks.append((start, arrays))
            run.progress, run.t = progress, t
            run.log.append("samples", start_index=start, arrays=arrays)
            run.log.append("progress", {"status": "running", "progress": progress, "t": t})
        elif kind == "done":
            result, arrays = msg[3], msg[4]
            self._finish(run, str(result.get("status", "completed")), result=result, arrays=arrays)
            self._dispatch()
        elif kind == "failed":
            self._finish(run, "failed", error=str(msg[3]))
            self._dispatch()

    def _check_workers(self) -> None:
        with self._lock:
            if self._stopping.is_set():
                return
            now = time.monotonic()
            for i, w in enumerate(self._workers):
                if w.process.is_alive():
                    continue
                if not w.ready:
                    # Died while starting: retry with a back-off instead of a spawn loop.
                    if w.retry_at is None:
                        w.failures += 1
                        w.retry_at = now + min(2.0**w.failures, 60.0)
                        log.error("worker %d failed to start (code %s)", i, w.process.exitcode)
                    if now < w.retry_at:
                        continue
                else:
                    log.warning("worker %d exited (code %s)", i, w.process.exitcode)
                run = self._live.get(w.run_id) if w.run_id else None
                if run is not None:
                    if run.cancel_requested:
                        self._finish(run, "cancelled", reason="cancelled")
                    else:
                        self._finish(run, "failed", error="the worker process died")
                failures = w.failures if not w.ready else 0
                w.conn.close()
                self._workers[i] = self._spawn(i)
                self._workers[i].failures = failures
            self._dispatch()
