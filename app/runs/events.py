"""The event log of one run: appended by the service's threads, read by SSE clients.

Events have consecutive integer ids from 1. ``samples`` events hold arrays (encoded to JSON
once, on first read); the others hold small dicts. A client reads everything after the id
it has seen (``Last-Event-ID``), then waits for the live rest: late clients and resumed
clients get exactly the events they missed.
"""

from __future__ import annotations

import asyncio
import json
import threading
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._json import nested

__all__ = ["Event", "EventLog", "samples_json"]


def samples_json(start_index: int, arrays: dict[str, NDArray[Any]]) -> str:
    """The ``data`` of a ``samples`` event: ``{"start_index", "n", <signal>: [...]}``."""
    n = int(len(arrays["t"])) if "t" in arrays else 0
    payload: dict[str, Any] = {"start_index": int(start_index), "n": n}
    payload.update({name: nested(np.asarray(a)) for name, a in arrays.items()})
    return json.dumps(payload, allow_nan=False)


@dataclass
class Event:
    """One server-sent event; ``raw`` is its JSON ``data``, encoded on first use."""

    id: int
    name: str
    data: dict[str, Any] | None = None
    start_index: int = 0
    arrays: dict[str, NDArray[Any]] | None = None
    _raw: str | None = field(default=None, repr=False)

    @property
    def raw(self) -> str:
        if self._raw is None:
            if self.arrays is not None:
                self._raw = samples_json(self.start_index, self.arrays)
            else:
                self._raw = json.dumps(self.data, allow_nan=False, default=str)
        return self._raw


class EventLog:
    """Append-only, thread-safe; ``closed`` once ``done`` or ``error`` is appended."""

    def __init__(self) -> None:
        self._events: list[Event] = []
        self._lock = threading.Lock()
        self._waiters: list[tuple[asyncio.AbstractEventLoop, asyncio.Event]] = []
        self.closed = False

    def append(
        self,
        name: str,
        data: dict[str, Any] | None = None,
        *,
        start_index: int = 0,
        arrays: dict[str, NDArray[Any]] | None = None,
        close: bool = False,
    ) -> Event:
        with self._lock:
            if self.closed:
                raise RuntimeError("the event log of this run is closed")
            event = Event(len(self._events) + 1, name, data, start_index, arrays)
            self._events.append(event)
            self.closed = close
            waiters, self._waiters = self._waiters, []
        for loop, flag in waiters:
            try:
                loop.call_soon_threadsafe(flag.set)
            except RuntimeError:  # that client's loop is gone
                pass
        return event

    def since(self, last_id: int) -> tuple[list[Event], bool]:
        """Events with id > ``last_id``, and whether the log is closed."""
        with self._lock:
            return self._events[max(last_id, 0) :], self.closed

    def __len__(self) -> int:
        return len(self._events)

    async def wait(self, last_id: int, timeout: float) -> None:
        """Until an event after ``last_id`` exists, the log closes, or ``timeout`` [s]."""
        flag = asyncio.Event()
        with self._lock:
            if len(self._events) > last_id or self.closed:
                return
            self._waiters.append((asyncio.get_running_loop(), flag))
        try:
            await asyncio.wait_for(flag.wait(), timeout)
        except TimeoutError:
            with self._lock:
                self._waiters = [w for w in self._waiters if w[1] is not flag]
