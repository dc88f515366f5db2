"""Runs: launch (``POST /api/runs``), follow (SSE), list, fetch data (JSON, CSV), cancel/delete.

The routes hand everything to ``app.state.runs`` (:class:`app.runs.service.RunService`);
runs execute in worker processes, never on the event loop.
"""

from __future__ import annotations

import json
from collections.abc import AsyncIterator, Callable, Iterator
from typing import Annotated, Any

import numpy as np
from fastapi import APIRouter, Depends, Header, Path, Query, Response
from fastapi.responses import JSONResponse, StreamingResponse
from fastapi.sse import EventSourceResponse, ServerSentEvent
from starlette.concurrency import run_in_threadpool

from .._json import nested
from ..deps import RequireToken, RunsDep, accepted
from ..errors import NotFoundError
from ..schemas import RunAccepted, RunPage, RunRequest, RunView
from .streams import SharedArrays, csv_blocks, off_stride_tail, sse_pieces

router = APIRouter(prefix="/api/runs", tags=["runs"])

RunId = Annotated[str, Path(min_length=1, max_length=64, description="the run's id")]

#: Column order of the CSV (then any other signal, alphabetically).
SIGNAL_ORDER = ("t", "q", "dq", "tau", "qd", "dqd", "ddqd", "e", "de", "p", "p_d", "e_p")


def _existing(run_id: RunId, runs: RunsDep) -> str:
    if not runs.exists(run_id):
        raise NotFoundError(f"no run {run_id!r}")
    return run_id


ExistingRun = Annotated[str, Depends(_existing)]


def queued_responses(model: Any, follow: str) -> dict[int | str, dict[str, Any]]:
    """The documented answers of a route that queues work: 202, 422, 429."""
    return {
        202: {"model": model, "description": f"queued; {follow}"},
        422: {"description": "a field is invalid (detail[].loc names it)"},
        429: {"description": "the queue is full; retry after Retry-After seconds"},
    }


@router.post(
    "",
    status_code=202,
    dependencies=[RequireToken],
    responses=queued_responses(RunAccepted, "follow it at urls.events"),
)
def create_run(body: RunRequest, runs: RunsDep) -> JSONResponse:
    """Launch a run: a scenario of the report (``{"scenario": "4.1.2"}``, other fields
    override it) or a controller by id with its parameters, validated against the
    controller's schema. Answers 202 with the run's id, status and URLs."""
    view = runs.submit(body, source="api")
    return accepted(view)


@router.get("", responses={200: {"model": RunPage}})
def list_runs(
    runs: RunsDep,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
    offset: Annotated[int, Query(ge=0, le=10**9)] = 0,
) -> dict[str, Any]:
    """The history, newest first: ``{"items": [...], "total", "limit", "offset"}``."""
    return runs.list(limit, offset)


@router.get("/{run_id}", responses={200: {"model": RunView}})
def get_run(run_id: ExistingRun, runs: RunsDep) -> dict[str, Any]:
    """Status (queued, running, completed, diverged, cancelled, interrupted, failed),
    progress, request, config, metrics, info (e.g. the ILC convergence bound), events."""
    view = runs.get(run_id)
    if view is None:
        raise NotFoundError(f"no run {run_id!r}")
    return view


def _ordered(arrays: dict[str, np.ndarray] | None, run_id: str) -> dict[str, np.ndarray]:
    if arrays is None:
        raise NotFoundError(f"no run {run_id!r}")
    order = [n for n in SIGNAL_ORDER if n in arrays]
    order += sorted(n for n in arrays if n not in SIGNAL_ORDER)
    return {n: np.asarray(arrays[n]) for n in order}


_shared = SharedArrays()


async def _streamed(
    run_id: str, runs: Any, body: Callable[[dict[str, np.ndarray]], AsyncIterator[bytes]]
) -> AsyncIterator[bytes]:
    """``body(arrays)`` of the run; a finished run's arrays are decoded once (in a thread)
    for all its concurrent readers, a running run's are the samples so far."""
    if runs.is_active(run_id):
        arrays = _ordered(await run_in_threadpool(runs.data, run_id), run_id)
        async for piece in body(arrays):
            yield piece
        return
    load = lambda: run_in_threadpool(runs.data, run_id)  # noqa: E731
    async with _shared.use(("data", run_id), load) as stored:
        async for piece in body(_ordered(stored, run_id)):
            yield piece


async def _first_then_rest(pieces: AsyncIterator[bytes]) -> AsyncIterator[bytes]:
    """``pieces``, after their first one has been computed (so a 404 is still a status)."""
    first = await anext(pieces)

    async def rest() -> AsyncIterator[bytes]:
        yield first
        async for piece in pieces:
            yield piece

    return rest()


# For plots: a 60 s run at 2 kHz is 120,001 samples (~100 MB of JSON) where a screen shows
# a few thousand points; the dashboard asks for every n-th sample (downloads keep all).
Every = Annotated[
    int,
    Query(
        ge=1,
        le=1_000_000,
        description="only every n-th sample (raw indices 0, n, 2n, ...), for display",
    ),
]


def _with_last(arrays: dict[str, np.ndarray], every: int) -> dict[str, np.ndarray]:
    """Every ``every``-th sample and the last one (where the run ended, or has got to)."""
    n = next((len(a) for a in arrays.values() if np.ndim(a)), 0)
    if every == 1 or n == 0:
        return arrays
    rows = np.arange(0, n, every)
    if rows[-1] != n - 1:
        rows = np.append(rows, n - 1)
    return {k: a[rows] if np.ndim(a) else a for k, a in arrays.items()}


@router.get("/{run_id}/data")
@router.get("/{run_id}/data.json", include_in_schema=False)
async def run_data(run_id: ExistingRun, runs: RunsDep, every: Every = 1) -> StreamingResponse:
    """Every signal as JSON arrays: ``t`` (N,), ``q``, ``dq``, ``tau``, ``qd``, ``dqd``, ``e``
    (N, 6), ``p``, ``p_d`` (N, 3), ... (the samples so far while the run is in flight).
    ``every=n``: samples 0, n, 2n, ... and the last one."""

    async def body(arrays: dict[str, np.ndarray]) -> AsyncIterator[bytes]:
        for piece in _json_chunks(_with_last(arrays, every)):  # each a block of rows: small
            yield piece

    pieces = await _first_then_rest(_streamed(run_id, runs, body))
    return StreamingResponse(pieces, media_type="application/json")


def _json_chunks(arrays: dict[str, np.ndarray], rows: int = 2000) -> Iterator[bytes]:
    """The JSON object ``{name: nested(array)}`` in pieces of ``rows`` samples.

    A long run is about 100 MB of JSON: encoding it in one ``json.dumps`` call would hold the
    GIL for seconds and stall every other request; pieces let the event loop serve them.
    """

    def dumps(value: Any) -> str:
        return json.dumps(value, separators=(",", ":"), allow_nan=False)

    yield b"{"
    for k, (name, a) in enumerate(arrays.items()):
        head = ("," if k else "") + dumps(name) + ":"
        if a.ndim == 0:
            yield (head + dumps(nested(a))).encode()
            continue
        yield (head + "[").encode()
        for i in range(0, len(a), rows):
            yield (("," if i else "") + dumps(nested(a[i : i + rows]))[1:-1]).encode()
        yield b"]"
    yield b"}"


def csv_columns(name: str, a: np.ndarray) -> list[str]:
    """Column names of one signal: ``t``; ``q1..q6``; ``p_x, p_y, p_z``; ``M_1_1``..."""
    if a.ndim == 1:
        return [name]
    shape = a.shape[1:]
    if len(shape) == 1:
        if shape[0] == 3:  # Cartesian 3-vectors: p, p_d, e_p
            return [f"{name}_{c}" for c in "xyz"]
        return [f"{name}{i + 1}" for i in range(shape[0])]
    return [name + "_" + "_".join(str(i + 1) for i in idx) for idx in np.ndindex(*shape)]


@router.get("/{run_id}/data.csv", response_class=Response)
async def run_data_csv(run_id: ExistingRun, runs: RunsDep) -> StreamingResponse:
    """The same signals as CSV: one column per component, with a header row (streamed in
    blocks of rows, each encoded in a worker thread)."""

    def body(arrays: dict[str, np.ndarray]) -> AsyncIterator[bytes]:
        header = [c for name, a in arrays.items() for c in csv_columns(name, a)]
        return csv_blocks(arrays, header)

    pieces = await _first_then_rest(_streamed(run_id, runs, body))
    return StreamingResponse(
        pieces,
        media_type="text/csv",
        headers={"Content-Disposition": f'attachment; filename="run-{run_id}.csv"'},
    )


async def _events(run_id: str, runs: Any, start: int) -> AsyncIterator[Any]:
    """The run's events after id ``start``: a finished run's replay (its arrays decoded
    once) is shared by its concurrent readers; a queued or running run is followed live."""
    if runs.is_active(run_id):
        async for event in runs.stream(run_id, start):
            yield event
        return

    async def replay() -> list[Any]:  # finite: a finished run's stream ends
        return [event async for event in runs.stream(run_id, 0)]

    async with _shared.use(("events", run_id), replay) as events:
        for event in events:
            if event.id > start:
                yield event


@router.get("/{run_id}/events", response_class=EventSourceResponse)
async def run_events(
    run_id: ExistingRun,
    runs: RunsDep,
    last_event_id: Annotated[int | None, Header(alias="Last-Event-ID", ge=0)] = None,
    after: Annotated[int | None, Query(ge=0, description="same as Last-Event-ID")] = None,
    every: Every = 1,
) -> AsyncIterator[ServerSentEvent]:
    """Server-sent events: ``progress`` ({status, progress, t}), ``samples`` ({start_index,
    n, t, q, ...} as they are computed), then ``done`` ({status, metrics, info}) or
    ``error``. Ids count from 1; a late client gets what it missed first, and
    ``Last-Event-ID`` (or ``?after=``) resumes after that id. ``every=n``: the samples
    events carry only raw samples 0, n, 2n, ... and their ``start_index`` counts those;
    before the last word, the run's last sample follows (without an id) when it is off the
    stride, so the stream ends as ``/data?every=n`` does."""
    start = last_event_id if last_event_id is not None else (after or 0)
    last_samples = None
    async for event in _events(run_id, runs, start):
        if event.name == "samples" and event.arrays:
            last_samples = event
        elif event.name in ("done", "error") and last_samples is not None:
            tail = off_stride_tail(last_samples, every)
            if tail is not None:
                yield ServerSentEvent(raw_data=tail, event="samples")
        # A big samples event goes in pieces of at most ~1 MB, encoded in a worker thread;
        # only the last piece carries the id, so a client that resumes (Last-Event-ID)
        # after a cut gets that whole event again, never half of it.
        async for raw, last in sse_pieces(event, every):
            event_id = str(event.id) if last else None
            yield ServerSentEvent(raw_data=raw, event=event.name, id=event_id)


@router.post(
    "/{run_id}/cancel",
    dependencies=[RequireToken],
    status_code=202,
    responses={
        202: {"model": RunView, "description": "the queued or running run is being cancelled"},
        404: {"description": "no such run"},
        409: {"description": "the run has already finished (it is kept)"},
    },
)
def cancel_run(run_id: ExistingRun, runs: RunsDep) -> JSONResponse:
    """Cancel a queued or running run: it ends ``cancelled`` with the samples computed so
    far. A finished run is left as it is (409)."""
    view = runs.cancel(run_id)
    if view is None:
        raise NotFoundError(f"no run {run_id!r}")
    return JSONResponse(view, status_code=202)


@router.delete(
    "/{run_id}",
    dependencies=[RequireToken],
    status_code=204,
    responses={
        204: {"description": "the finished run was deleted"},
        404: {"description": "no such run"},
        409: {"description": "the run is queued or running: cancel it first"},
    },
)
def delete_run(run_id: ExistingRun, runs: RunsDep) -> Response:
    """Delete a finished run (204); a queued or running one answers 409."""
    if not runs.delete(run_id):
        raise NotFoundError(f"no run {run_id!r}")
    return Response(status_code=204)


def openapi_3_1(schema: dict[str, Any]) -> dict[str, Any]:
    """Make FastAPI's document valid OpenAPI 3.1: its SSE responses use 3.2's ``itemSchema``.

    The per-event schema moves to ``x-itemSchema`` and the stream is described as text.
    """
    for path in schema.get("paths", {}).values():
        for op in path.values():
            for response in op.get("responses", {}).values() if isinstance(op, dict) else ():
                media = response.get("content", {}).get("text/event-stream")
                if media and "itemSchema" in media:
                    media["x-itemSchema"] = media.pop("itemSchema")
                    media["schema"] = {
                        "type": "string",
                        "description": "text/event-stream; each event as in x-itemSchema",
                    }
    return schema
