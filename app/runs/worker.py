"""The worker process: builds each run's :class:`ur5core.simulation.Simulation` and streams it.

A worker is a ``multiprocessing`` *spawn* process that stays warm (ur5core imported, the
Pinocchio model built, one tiny run done) and executes one run at a time. Messages:

Both directions go over one duplex ``Pipe`` per worker (sent synchronously: no feeder thread
that would wait for the GIL while the simulation computes):

* parent -> worker: ``("run", seq, run_id, spec)`` or ``("stop",)``.
* worker -> parent: ``("ready", worker)``,
  ``("started", worker, run_id, info)``, ``("chunk", worker, run_id, start_index, arrays,
  progress, t)``, ``("done", worker, run_id, result, arrays)``,
  ``("failed", worker, run_id, message)``.

Cancelling: the parent writes the run's ``seq`` into the worker's shared ``cancel`` value; a
watcher thread sees it and calls ``Simulation.cancel()``, which ends the run as
``cancelled`` at its next step. The same thread exits the process if the parent died (so a
SIGKILLed service leaves no orphan computing).
"""

from __future__ import annotations

import logging
import os
import signal
import threading
import time
import traceback
from typing import Any

log = logging.getLogger("ur5studio.runs")

__all__ = ["worker_main"]

_POLL = 0.02  # [s] cancel / parent-liveness polling period


def _watch(cancel: Any, current: dict[str, Any], parent_pid: int, stop: threading.Event) -> None:
    while not stop.wait(_POLL):
        if os.getppid() != parent_pid:
            os._exit(0)
        sim, seq = current.get("sim"), current.get("seq")
        if sim is not None and seq is not None and cancel.value == seq:
            sim.cancel()


def _warm_up() -> None:
    """Import and exercise the numerics once so that the first real run starts fast."""
    from .spec import warm_up

    try:
        warm_up()
    except Exception:  # a warm-up failure must not kill the worker; the real run will tell
        log.exception("worker warm-up failed")


def worker_main(index: int, conn: Any, cancel: Any, parent_pid: int, chunk_duration: float) -> None:
    """Entry point of a worker process (see the module docstring)."""
    # Ctrl-C in a terminal signals the whole process group: the parent stops the workers.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    current: dict[str, Any] = {}
    stop = threading.Event()
    watcher = threading.Thread(target=_watch, args=(cancel, current, parent_pid, stop), daemon=True)
    watcher.start()
    _warm_up()
    try:
        conn.send(("ready", index))
        _serve(index, conn, cancel, current, chunk_duration)
    except (EOFError, OSError):  # the parent is gone: nothing to report to
        pass
    stop.set()


def _serve(
    index: int, conn: Any, cancel: Any, current: dict[str, Any], chunk_duration: float
) -> None:
    from .spec import build_simulation, result_payload

    while True:
        msg = conn.recv()
        if msg[0] != "run":
            return
        _, seq, run_id, spec = msg
        try:
            sim = build_simulation(spec)
            current.update(sim=sim, seq=seq)
            if cancel.value == seq:
                sim.cancel()
            conn.send(("started", index, run_id, {"t0": time.time()}))
            for chunk in sim.chunks(chunk_duration=spec.get("chunk_duration", chunk_duration)):
                conn.send(
                    (
                        "chunk",
                        index,
                        run_id,
                        int(chunk.start_index),
                        dict(chunk.arrays),
                        float(chunk.progress),
                        float(chunk.t),
                    )
                )
            run = sim.result()
            result, arrays = result_payload(run)
            conn.send(("done", index, run_id, result, arrays))
        except OSError:
            raise
        except Exception as exc:
            log.debug("run %s failed:\n%s", run_id, traceback.format_exc())
            conn.send(("failed", index, run_id, f"{type(exc).__name__}: {exc}"))
        finally:
            current.clear()
