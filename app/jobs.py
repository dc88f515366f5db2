"""A small table of background jobs with progress: the long identification steps.

Chosen over the run service (:mod:`app.runs`) because a run is a controller simulation with
a fixed shape (worker processes speaking its messages, samples streamed, a SQLite record);
an identification is one function call whose result is a response body. The table keeps
what runs promise a client: a bounded queue (``queue_size`` waiting jobs, beyond it a 429
with ``Retry-After``), a status the client polls (``queued -> running -> done | failed``),
and a progress fraction the job reports as it goes (``report(fraction, stage)``), and
cancel (:meth:`JobTable.cancel`: a queued job ends at once, a running one at its next
``report``, or, past its last report, when it returns, its result dropped; either ends
``cancelled``).

Jobs execute one at a time (``workers`` threads, default 1) in this process: the work is
numpy, scipy and Pinocchio, which release the interpreter in their kernels, so the event
loop keeps answering. Finished jobs are kept in memory (the newest ``keep``; older ones are
forgotten, a 404) and are lost on restart: a result is a response, not a record.

A failed job's ``error`` is ``{"status", "detail"[, "error_id"]}`` as
:func:`app.errors.error_body` answers the same exception on a request (a ``UR5Error`` a
422, an unexpected exception a logged 500 with only an ``error_id``). :meth:`JobTable.submit`
then :meth:`JobTable.wait` is the synchronous form, so a synchronous route shares the queue
bound (and cancels its job when its client goes away).
On :meth:`JobTable.shutdown` the queued jobs are dropped and a running job's next
``report`` raises :class:`JobCancelled`, so it stops within one progress step instead of
holding the process past a container's stop grace period.
"""

from __future__ import annotations

import threading
import time
import uuid
from collections import OrderedDict
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

from .errors import ConflictError, NotFoundError, QueueFullError, error_body

__all__ = ["Job", "JobCancelled", "JobTable", "Report"]

#: How long :meth:`JobTable.shutdown` waits for a running job to reach its next report [s].
SHUTDOWN_WAIT = 5.0

Report = Callable[[float, str], None]
"""``report(fraction in [0, 1], stage)``: what a job calls as it progresses."""


class JobCancelled(Exception):  # noqa: N818 (a signal, not an error of the job)
    """Raised by ``report`` once the table shuts down or the job is cancelled: it stops there."""


@dataclass
class Job:
    """One job's state (mutated under the table's lock; :meth:`view` is a snapshot)."""

    id: str
    kind: str
    status: str = "queued"
    progress: float = 0.0
    stage: str = "queued"
    created: float = field(default_factory=time.time)
    started: float | None = None
    finished: float | None = None
    result: Any = None
    error: Any = None
    cancel_requested: bool = False
    ended: threading.Event = field(default_factory=threading.Event, repr=False)

    def view(self) -> dict[str, Any]:
        return {"id": self.id, "kind": self.kind, "status": self.status,
                "progress": self.progress, "stage": self.stage, "created": self.created,
                "started": self.started, "finished": self.finished,
                "result": self.result, "error": self.error}  # fmt: skip


class JobTable:
    """Submit functions ``fn(report) -> result`` and follow them by id; thread-safe."""

    def __init__(self, queue_size: int, *, workers: int = 1, keep: int = 32) -> None:
        self.queue_size, self.workers, self.keep = queue_size, workers, keep
        self._jobs: OrderedDict[str, Job] = OrderedDict()
        self._lock = threading.Lock()
        self._pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="ur5-job")
        self._durations: list[float] = []
        self._closing = False

    def wait(self, job_id: str, timeout: float | None = None) -> bool:
        """Wait up to ``timeout`` seconds for the job to end; whether it has."""
        with self._lock:
            job = self._jobs.get(job_id)
        return True if job is None else job.ended.wait(timeout)

    def cancel(self, job_id: str) -> dict[str, Any]:
        """Cancel a queued job (it ends now) or a running one (it ends at its next report);
        a 404 for an unknown id, a 409 (:class:`ConflictError`) for a finished job."""
        with self._lock:
            job = self._jobs.get(job_id)
            if job is None:
                raise self._unknown(job_id)
            if job.status not in ACTIVE:
                raise ConflictError(f"identification job {job_id!r} has already finished "
                                    f"({job.status})")  # fmt: skip
            job.cancel_requested = True
            if job.status == "queued":  # ended here: its worker, when it comes, returns
                self._finish(job, "cancelled")
            return job.view()

    def submit(self, kind: str, fn: Callable[[Report], Any]) -> dict[str, Any]:
        """Queue ``fn``: its view as queued (before a worker can start it); a 429
        (:class:`QueueFullError`) when ``queue_size`` already wait."""
        with self._lock:
            pending = sum(j.status in ACTIVE for j in self._jobs.values())
            waiting = max(0, pending - self.workers)
            if waiting >= self.queue_size and pending >= self.workers:
                raise QueueFullError(
                    f"{waiting} identification jobs are waiting (UR5_QUEUE_SIZE "
                    f"{self.queue_size}); retry later",
                    retry_after=self._retry_after(),
                )
            job = Job(id=uuid.uuid4().hex[:12], kind=kind)
            self._jobs[job.id] = job
            self._forget_old()
            view = job.view()
        self._pool.submit(self._run, job, fn)
        return view

    def get(self, job_id: str) -> dict[str, Any]:
        with self._lock:
            job = self._jobs.get(job_id)
            if job is None:
                raise self._unknown(job_id)
            return job.view()

    def views(self) -> list[dict[str, Any]]:
        """Every job the table keeps (queued, running and the newest finished), newest first,
        without their results (:meth:`get` has them)."""
        with self._lock:
            return [{**job.view(), "result": None} for job in reversed(self._jobs.values())]

    def _unknown(self, job_id: str) -> NotFoundError:
        return NotFoundError(f"no identification job {job_id!r} (kept: the newest "
                             f"{self.keep} finished)")  # fmt: skip

    def shutdown(self, wait: float = SHUTDOWN_WAIT) -> None:
        """Drop the queued jobs, make the running ones' next report raise
        :class:`JobCancelled`, and wait up to ``wait`` seconds for them to stop."""
        with self._lock:
            self._closing = True
            queued = [j for j in self._jobs.values() if j.status == "queued"]
            running = [j for j in self._jobs.values() if j.status == "running"]
        self._pool.shutdown(wait=False, cancel_futures=True)
        with self._lock:
            for job in queued:
                self._finish(job, "failed", error=_CANCELLED)
        end = time.monotonic() + wait
        for job in running:
            job.ended.wait(max(0.0, end - time.monotonic()))

    def _run(self, job: Job, fn: Callable[[Report], Any]) -> None:
        with self._lock:
            if job.status != "queued":  # dropped by shutdown or cancelled meanwhile
                return
            job.status, job.stage, job.started = "running", "starting", time.time()

        def report(fraction: float, stage: str) -> None:
            with self._lock:
                if self._closing or job.cancel_requested:
                    raise JobCancelled(job.id)
                job.progress = min(1.0, max(job.progress, float(fraction)))
                job.stage = stage

        try:
            result = fn(report)
        except JobCancelled:
            self._end(job, "cancelled")
        except Exception as exc:  # noqa: BLE001 (answered like the same request's error)
            status, body, _headers = error_body(exc, f"{job.kind} job {job.id}")
            self._end(job, "failed", error={"status": status, **body})
        else:  # a cancel after the job's last report still wins: its result is dropped
            self._end(job, "done", result=result)

    def _end(self, job: Job, status: str, *, result: Any = None, error: Any = None) -> None:
        with self._lock:
            if job.cancel_requested and status != "failed":
                status, result = "cancelled", None
            if self._closing and status == "cancelled":
                status, error = "failed", _CANCELLED
            self._finish(job, status, result=result, error=error)

    def _finish(self, job: Job, status: str, *, result: Any = None, error: Any = None) -> None:
        """End ``job`` (called under the lock); a job ends once (cancel vs shutdown)."""
        if job.finished is not None:
            return
        job.status, job.result, job.error, job.finished = status, result, error, time.time()
        job.stage = status
        if status == "done":
            job.progress = 1.0
            if job.started is not None:  # Retry-After learns from whole jobs only
                self._durations = [*self._durations[-9:], job.finished - job.started]
        job.ended.set()

    def _retry_after(self) -> int:
        """Seconds until a place in the full queue frees (called under the lock): the queue
        moves when a running job ends, so the soonest running job's expected remaining time
        (the mean of the last durations, 2 s before any, less its elapsed time). Not the
        wait until a new job would start (that adds the queued jobs ahead): a retry after
        this long finds a free place, which is what ``Retry-After`` promises."""
        mean = sum(self._durations) / len(self._durations) if self._durations else 2.0
        now = time.time()
        left = [mean - (now - j.started) for j in self._jobs.values()
                if j.status == "running" and j.started is not None]  # fmt: skip
        return max(1, round(min(left, default=mean)))

    def _forget_old(self) -> None:
        done = [k for k, j in self._jobs.items() if j.status in FINISHED]
        for k in done[: max(0, len(done) - self.keep)]:
            del self._jobs[k]


#: The statuses of a job that has ended.
ACTIVE = ("queued", "running")
FINISHED = ("done", "failed", "cancelled")

_CANCELLED = {"status": 503, "detail": "the server shut down before the job finished"}
