"""The Dask client: an embedded ``LocalCluster`` (started on first use) or an existing cluster.

``UR5_DASK_SCHEDULER=tcp://host:8786`` connects to that scheduler and starts nothing locally;
otherwise ``UR5_DASK_WORKERS`` worker processes (default: the core count, one thread each:
the simulations hold the GIL) form an embedded cluster without its web dashboard.

The embedded workers are spawned without Dask's default ``MALLOC_TRIM_THRESHOLD_=65536``
(``distributed.nanny.pre-spawn-environ``). Setting it fixes glibc's mmap threshold at 128 KiB, so
every output-grid array of a member (10,001 x 6 float64 is 480 KB) is mapped and unmapped
again, page by page: a 4.1.2 member cost 65 ms of CPU with it against 45 ms without (one
process, best of 20). ``ur5core`` replaces it anyway when a worker imports it
(``ur5core._heap``), unless ``UR5_KEEP_HEAP=0``; for those workers the image's ``dask worker``
processes get the same from ``docker/dask.yaml`` (installed as ``/etc/dask/ur5studio.yaml``),
and a cluster of your own can use that file (docs/simulation.md).
"""

from __future__ import annotations

import logging
import os
import threading
from typing import Any

log = logging.getLogger("ur5studio.studies")

# None unsets a variable of Dask's pre-spawn environment (distributed.nanny).
WORKER_CONFIG = {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}

__all__ = ["DaskEngine"]


class DaskEngine:
    """A lazily created ``distributed.Client``; :meth:`close` stops what it started."""

    def __init__(self, scheduler: str | None, workers: int | None) -> None:
        self.scheduler = scheduler
        self.workers = workers or os.cpu_count() or 1
        self._client: Any = None
        self._cluster: Any = None
        self._lock = threading.Lock()

    @property
    def embedded(self) -> bool:
        return self.scheduler is None

    def client(self) -> Any:
        with self._lock:
            if self._client is None:
                import dask
                from distributed import Client, LocalCluster

                if self.scheduler is not None:
                    log.info("studies: connecting to the Dask scheduler at %s", self.scheduler)
                    self._client = Client(self.scheduler, timeout="10s")
                else:
                    log.info("studies: starting an embedded Dask cluster of %d", self.workers)
                    with dask.config.set(WORKER_CONFIG):  # the nannies read it when made
                        self._cluster = LocalCluster(
                            n_workers=self.workers,
                            threads_per_worker=1,
                            processes=True,
                            dashboard_address=None,
                            host="127.0.0.1",
                        )
                    self._client = Client(self._cluster)
            return self._client

    def worker_count(self) -> int:
        """Workers the scheduler knows now (the embedded count before the first use)."""
        if self._client is None:
            return self.workers
        return max(1, len(self._client.scheduler_info().get("workers", {})))

    def close(self) -> None:
        with self._lock:
            for thing in (self._client, self._cluster):
                if thing is not None:
                    try:
                        thing.close()
                    except Exception:  # noqa: BLE001 - shutting down: log, keep going
                        log.exception("studies: closing the Dask client/cluster failed")
            self._client = self._cluster = None
