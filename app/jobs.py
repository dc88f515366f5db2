"""A small table of background jobs with progress: the long identification steps.

Chosen over the run service (:mod:`app.runs`) because a run is a controller simulation with
a fixed shape (worker processes speaking its messages, samples streamed, a SQLite record);
an identification is one function call whose result is a response body. The table keeps
what runs promise a client: a bounded queue (``queue_size`` waiting jobs, beyond it a 429
with ``Retry-After``), a status the client polls (``queued -> running -> done | failed``),
and a progress fraction the job reports as it goes (``report(fraction, stage)``).

Jobs execute one at a time (``workers`` threads, default 1) in this process: the work is
numpy, scipy and Pinocchio, which release the interpreter in their kernels, so the event
loop keeps answering. Finished jobs are kept in memory (the newest ``keep``; older ones are
forgotten, a 404) and are lost on restart: a result is a response, not a record.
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

from .errors import FieldError, NotFoundError, QueueFullError

__all__ = ["Job", "JobTable", "Report"]

Report = Callable[[float, str], None]
"""``report(fraction in [0, 1], stage)``: what a job calls as it progresses."""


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

    def submit(self, kind: str, fn: Callable[[Report], Any]) -> dict[str, Any]:
        """Queue ``fn``; a 429 (:class:`QueueFullError`) when ``queue_size`` already wait."""
        with self._lock:
            pending = sum(j.status in ("queued", "running") for j in self._jobs.values())
            waiting = max(0, pending - self.workers)
            if waiting >= self.queue_size and pending >= self.workers:
                raise QueueFullError(
                    f"{waiting} identification jobs are waiting (UR5_QUEUE_SIZE "
                    f"{self.queue_size}); retry later",
                    retry_after=self._retry_after(waiting),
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
                raise NotFoundError(f"no identification job {job_id!r} (kept: the newest "
                                    f"{self.keep} finished)")  # fmt: skip
            return job.view()

    def shutdown(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)

    def _run(self, job: Job, fn: Callable[[Report], Any]) -> None:
        with self._lock:
            job.status, job.stage, job.started = "running", "starting", time.time()

        def report(fraction: float, stage: str) -> None:
            with self._lock:
                job.progress = min(1.0, max(job.progress, float(fraction)))
                job.stage = stage

        try:
            result = fn(report)
        except FieldError as exc:  # a value only the computation could judge: the 422 body
            self._end(job, "failed", error={"status": 422, "detail": exc.to_detail()})
        except Exception as exc:  # noqa: BLE001 (reported to the client, not raised)
            self._end(job, "failed", error={"status": 500, "detail": f"{type(exc).__name__}: "
                                            f"{exc}"})  # fmt: skip
        else:
            self._end(job, "done", result=result)

    def _end(self, job: Job, status: str, *, result: Any = None, error: Any = None) -> None:
        with self._lock:
            job.status, job.result, job.error, job.finished = status, result, error, time.time()
            job.stage = status
            if status == "done":
                job.progress = 1.0
            if job.started is not None:
                self._durations = [*self._durations[-9:], job.finished - job.started]

    def _retry_after(self, waiting: int) -> int:
        """Seconds until a place frees: the waiting jobs at the mean of the last durations."""
        mean = sum(self._durations) / len(self._durations) if self._durations else 2.0
        return max(1, round(mean * max(1, waiting) / 2))

    def _forget_old(self) -> None:
        done = [k for k, j in self._jobs.items() if j.status in ("done", "failed")]
        for k in done[: max(0, len(done) - self.keep)]:
            del self._jobs[k]
