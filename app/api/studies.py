"""Studies: sweeps and Monte Carlo over runs (``/api/studies``), executed on Dask.

The routes hand everything to ``app.state.studies`` (:class:`app.studies.service.StudyService`).
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import AsyncIterator
from typing import Annotated, Any

from fastapi import APIRouter, Body, Depends, HTTPException, Path, Query, Request, Response
from fastapi.responses import JSONResponse
from fastapi.sse import EventSourceResponse, ServerSentEvent
from pydantic import BaseModel, ConfigDict, Field

from ..deps import RequireToken, accepted, app_service
from ..errors import NotFoundError
from ..studies.service import ConflictError, StudyService

router = APIRouter(prefix="/api/studies", tags=["studies"])

StudyId = Annotated[str, Path(min_length=1, max_length=64, description="the study's id")]

EXAMPLE = {
    "base": {"controller": "pd_gravity", "duration": 2.0},
    "grid": {"params.kp": [100.0, 200.0, 300.0], "params.kd": [10.0, 20.0, 40.0]},
    "metrics": ["max_final_error", "max_settling_time"],
}


class StudyRequest(BaseModel):
    """A study (checked in full by :func:`ur5core.studies.parse_spec`: 422 naming the field)."""

    model_config = ConfigDict(extra="forbid")

    base: dict[str, Any] = Field(description="the body of POST /api/runs")
    grid: dict[str, list[Any]] | None = Field(None, description="dotted path -> values")
    samples: dict[str, Any] | None = Field(
        None, description="n, seed, dotted path -> {uniform|normal|choice: [...]}"
    )
    metrics: list[str] | None = Field(None, max_length=64, description="figures kept")
    success: dict[str, float] | None = Field(None, description="metric -> upper bound")
    keep_trajectories: bool | None = None
    label: str | None = Field(None, max_length=120)


async def get_studies(request: Request) -> StudyService:
    service: StudyService = app_service(request, "studies", "the study service")
    return service


StudiesDep = Annotated[StudyService, Depends(get_studies)]


def _existing(study_id: StudyId, service: StudiesDep) -> str:
    if not service.exists(study_id):
        raise NotFoundError(f"no study {study_id!r}")
    return study_id


ExistingStudy = Annotated[str, Depends(_existing)]


@router.post(
    "",
    status_code=202,
    dependencies=[RequireToken],
    responses={
        422: {"description": "a field is invalid (detail[].loc names it)"},
        429: {"description": "the study queue is full"},
    },
)
def create_study(
    service: StudiesDep,
    body: Annotated[StudyRequest, Body(openapi_examples={"grid": {"value": EXAMPLE}})],
) -> JSONResponse:
    """Queue a study: ``base`` (the body of ``POST /api/runs``) and ``grid`` ({dotted path:
    [values]}) or ``samples`` ({n, seed, dotted path: {"uniform": [lo, hi]} | {"normal":
    [mean, sd]} | {"choice": [...]}}); optional ``metrics``, ``success`` ({metric: upper
    bound}), ``keep_trajectories``, ``label``. Answers 202 with its id and URLs."""
    view = service.submit(body.model_dump(exclude_none=True))
    return accepted(view)


@router.get("")
def list_studies(
    service: StudiesDep,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
    offset: Annotated[int, Query(ge=0, le=10**9)] = 0,
) -> dict[str, Any]:
    """Studies, newest first: ``{"items", "total", "limit", "offset"}``."""
    return service.list(limit, offset)


@router.get("/presets")
def study_presets() -> dict[str, Any]:
    """Studies that answer the report's questions (POST one to run it): ILC convergence over
    Kp x gamma, payload robustness of PD + gravity and FBL-PD, 4.2.x under model error."""
    from ..studies.presets import PRESETS

    return PRESETS


@router.get("/{study_id}")
def get_study(study_id: ExistingStudy, service: StudiesDep) -> dict[str, Any]:
    """Status, progress, counts per member status and the summary: per metric
    min/median/max/mean and quantiles over completed members, success rate, marginals."""
    view = service.view(study_id)
    if view is None:
        raise NotFoundError(f"no study {study_id!r}")
    return view


@router.get("/{study_id}/results")
def study_results(study_id: ExistingStudy, service: StudiesDep) -> dict[str, Any]:
    """Finished members in index order: index, values, status, reason, success, metrics."""
    return {"items": [r.to_dict() for r in service.results(study_id)]}


@router.get("/{study_id}/results.csv", response_class=Response)
def study_results_csv(study_id: ExistingStudy, service: StudiesDep) -> Response:
    """The member table as CSV: index, one column per swept path, status, success, the
    metrics (empty where undefined), reason."""
    view = service.view(study_id, summary=False)
    assert view is not None
    return Response(
        results_csv(view["paths"], view["metrics"], service.results(study_id)),
        media_type="text/csv",
        headers={"Content-Disposition": f'attachment; filename="study-{study_id}.csv"'},
    )


def results_csv(paths: list[str], metrics: list[str], results: list[Any]) -> str:
    """The CSV text of a member table (shared with ``ur5 study --out``)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["index", *paths, "status", "success", *metrics, "reason"])
    for r in results:
        vals = [json.dumps(v) if isinstance(v, list) else v for v in map(r.values.get, paths)]
        figs = ["" if r.metrics.get(m) is None else repr(r.metrics[m]) for m in metrics]
        w.writerow([r.index, *vals, r.status, int(r.success), *figs, r.reason or ""])
    return buf.getvalue()


@router.get("/{study_id}/members/{index}")
def study_member(
    study_id: ExistingStudy, index: Annotated[int, Path(ge=0)], service: StudiesDep
) -> dict[str, Any]:
    """One member: its swept values, the run request that reproduces it (``POST /api/runs``
    it to get the trajectory) and its result once finished."""
    member = service.member(study_id, index)
    if member is None:
        raise NotFoundError(f"no study {study_id!r}")
    return member


@router.get("/{study_id}/events", response_class=EventSourceResponse)
async def study_events(
    study_id: ExistingStudy, service: StudiesDep
) -> AsyncIterator[ServerSentEvent]:
    """Server-sent events: ``progress`` ({status, done, total, progress, counts}), ``result``
    (one member, as in ``/results``) as members finish, then ``done`` ({status, summary}) or
    ``error``."""
    async for name, data in service.stream(study_id):
        yield ServerSentEvent(raw_data=json.dumps(data, allow_nan=False), event=name)


@router.post("/{study_id}/cancel", status_code=202, dependencies=[RequireToken])
def cancel_study(study_id: ExistingStudy, service: StudiesDep) -> dict[str, Any]:
    """Cancel a queued or running study (its outstanding tasks); 409 once finished."""
    try:
        return service.cancel(study_id)
    except ConflictError as exc:
        raise HTTPException(409, str(exc)) from None


@router.delete("/{study_id}", status_code=204, dependencies=[RequireToken])
def delete_study(study_id: ExistingStudy, service: StudiesDep) -> Response:
    """Delete a finished study and its members; 409 while it is queued or running."""
    try:
        service.delete(study_id)
    except ConflictError as exc:
        raise HTTPException(409, str(exc)) from None
    return Response(status_code=204)
