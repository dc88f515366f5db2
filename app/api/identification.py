"""Identification: ``POST /api/identification`` -> design, experiment, estimates, validation;
``POST /api/identification/import`` -> the same from measured recordings (CSV or RTDE).

Routes translate, :mod:`ur5core.identification` computes: an optimized Fourier excitation,
a simulated experiment on the requested plant (ideal tracking, the measurement model and
the standard processing), OLS or WLS estimates of the 36 base parameters and 12 friction
terms with their standard deviations, the physical-consistency check, and the torque
prediction on a second trajectory. An import parses the uploaded files' text
(:func:`ur5core.identification.parse_recording`; a bad file is a 422 naming the row or
column) and processes it. The app's body limit bounds the files. Plain ``def`` routes run in
the thread pool; the synchronous identification is ``async`` so that it can watch its client
while the job table's worker computes.
"""

from __future__ import annotations

import asyncio
import logging
from typing import Annotated, Any

import numpy as np
from fastapi import APIRouter, Depends, Path, Request
from fastapi.responses import JSONResponse, Response

from ur5core import UR5Params
from ur5core import identification as idn
from ur5core.errors import UR5Error
from ur5core.regressor import base_parameters

from ..deps import RequireToken, accepted, app_service
from ..errors import FieldError
from ..jobs import JobTable, Report
from ..runs.spec import _params, _variation
from ..schemas.identification import (
    SERIES_POINTS,
    IdentificationImportRequest,
    IdentificationJob,
    IdentificationRequest,
    IdentificationResponse,
    IdentifiedParameter,
    RecordingFile,
    ValidationSeries,
)
from ..schemas.links import link_params
from .runs import queued_responses

router = APIRouter(prefix="/api", tags=["identification"])


def get_jobs(request: Request) -> JobTable:
    """The app's job table (made in the lifespan: ``queue_size`` waiting jobs, like runs)."""
    jobs: JobTable = app_service(request, "identification_jobs", "the identification job table")
    return jobs


JobsDep = Annotated[JobTable, Depends(get_jobs)]


def _plant(body: IdentificationRequest) -> Any:
    """The simulated arm. ``joint_limits`` (end stops of a run) is dropped: the excitation stays
    inside the joint range. An armature is refused: the identified model (the base parameters
    and friction) has no armature columns, so its errors against the plant would be wrong."""
    variation = _variation(body.plant)
    if variation:
        variation.pop("joint_limits", None)
        armature = variation.get("armature")
        if armature is not None and np.any(np.asarray(armature, dtype=float) != 0.0):
            raise FieldError(
                ["body", "plant", "armature"],
                "identification estimates the rigid-body base parameters and friction, not "
                "the armature: use a plant without armature",
            )
    plant = _params(variation)
    if body.friction is not None:
        plant = plant.replace(
            friction_viscous=np.array(body.friction.viscous),
            friction_coulomb=np.array(body.friction.coulomb),
        )
    return plant


def _measurement(body: IdentificationRequest, seed_offset: int) -> Any:
    m = body.measurement
    if m is None:
        return None
    return idn.MeasurementModel(
        sample_rate=m.sample_rate,
        encoder_resolution=m.encoder_resolution,
        q_noise=m.q_noise,
        tau_noise=m.tau_noise,
        seed=m.seed + seed_offset,
    )


def _experiment(trajectory: Any, plant: Any, body: IdentificationRequest, offset: int) -> Any:
    m = _measurement(body, offset)
    processing = idn.Processing() if m is not None else None
    return idn.experiment(trajectory, plant, measurement=m, processing=processing).data


def _rel(std: float, value: float) -> float | None:
    return None if value == 0 or not np.isfinite(std / abs(value)) else 100.0 * std / abs(value)


def _series(val: Any) -> ValidationSeries:
    stride = max(1, -(-val.t.shape[0] // SERIES_POINTS))
    return ValidationSeries(
        t=val.t[::stride].tolist(), measured=val.tau_measured[::stride].tolist(),
        predicted=val.tau_predicted[::stride].tolist(), stride=stride,
    )  # fmt: skip


def _response(result: Any, val: Any, *, true: Any = None, design: Any = None,
              source: str = "simulation") -> IdentificationResponse:  # fmt: skip
    """The response of both routes; ``true`` (the plant's values) and ``design`` only for
    simulated experiments. ``model``: :func:`ur5core.identification.consistent_fit` with the
    nominal arm as the (weak) prior, never the simulated plant."""
    fit = idn.consistent_fit(result, UR5Params())  # the nominal arm, not the plant, as prior
    truth = [None] * len(result.theta) if true is None else [float(t) for t in true]
    params = [
        IdentifiedParameter(
            name=name,
            value=float(v),
            std=float(s),
            rel_std=_rel(float(s), float(v)),
            true=t,
            error=None if t is None else float(v - t),
        )  # fmt: skip
        for name, v, s, t in zip(result.names, result.theta, result.std, truth, strict=True)
    ]
    return IdentificationResponse(
        source=source,
        condition=None if design is None else design.condition,
        condition_random=None if design is None else design.condition_random,
        improvement=None if design is None else design.condition_random / design.condition,
        iterations=None if design is None else design.iterations,
        n_samples=result.n_samples,
        method=result.method,
        data_condition=result.condition,
        parameters=params,
        sigma=result.sigma.tolist(),
        residual_rms=result.residual_rms.tolist(),
        positive_definite=result.consistency.positive_definite,
        min_eigenvalue=result.consistency.min_eigenvalue,
        validation_rms=None if val is None else val.rms.tolist(),
        validation_relative=None if val is None else val.relative.tolist(),
        validation_ratio_to_floor=(
            None if val is None or val.ratio_to_floor is None else val.ratio_to_floor.tolist()
        ),
        validation_series=None if val is None else _series(val),
        model=link_params(fit.params),
        model_fit_error=fit.max_relative_error,
    )


def _identify(body: IdentificationRequest, report: Report | None = None) -> IdentificationResponse:
    """The whole pipeline; ``report(fraction, stage)`` follows it (the design is ~80 %)."""
    say = report or (lambda _f, _s: None)
    plant = _plant(body)
    ex = body.excitation
    design_args = {"harmonics": ex.harmonics, "period": ex.period, "n_samples": ex.n_samples,
                   "n_random": ex.n_random}  # fmt: skip
    say(0.0, "design")
    design = idn.excitation(plant, max_iterations=ex.max_iterations, seed=ex.seed,
                            progress=lambda f: say(0.8 * f, "design"), **design_args)  # fmt: skip
    say(0.8, "experiment")
    data = _experiment(design.trajectory, plant, body, 0)
    say(0.88, "identify")
    result = idn.identify(data, plant, method=body.method)
    true = np.concatenate(
        [base_parameters(plant).values, plant.friction_viscous, plant.friction_coulomb]
    )
    val = None
    if body.validate_on == "second_trajectory":
        say(0.92, "validate")
        # One random draw (no optimization, no comparison): the validation trajectory only.
        other = idn.excitation(plant, max_iterations=0, seed=ex.seed + 1,
                               **{**design_args, "n_random": 1})  # fmt: skip
        val = idn.validate(result, _experiment(other.trajectory, plant, body, 1))
    return _response(result, val, true=true, design=design)


log = logging.getLogger("ur5studio.api")

#: A synchronous job that ended without a result or an error: cancelled behind its back.
_GONE = {"status": 503, "detail": "the identification job was cancelled"}

#: How often the synchronous route looks whether its client is still there [s].
DISCONNECT_POLL = 0.25


@router.post(
    "/identification",
    response_model=IdentificationResponse,
    responses={429: {"description": "the job queue is full (Retry-After)"}},
)
async def identification(body: IdentificationRequest, jobs: JobsDep, request: Request) -> Any:
    """Design an excitation (condition number vs random designs), simulate the experiment on
    the plant, identify the base parameters and friction (with standard deviations and the
    error against the plant's true values) and validate on a second trajectory. Synchronous,
    but run through the job table and waited for (tens of seconds at the defaults): it
    shares the jobs' one worker and queue bound (429 with ``Retry-After`` when full), and a
    client that goes away cancels its job (at the job's next progress step), so an abandoned
    request does not hold the worker. ``POST /api/identification/jobs`` runs the same in
    the background with progress."""
    _plant(body)  # the plant's 422s before queueing
    job = jobs.submit("identification", lambda report: _identify(body, report))
    # polled without blocking (no thread of the pool held for the tens of seconds of a job)
    while not jobs.wait(job["id"], 0):
        await asyncio.sleep(DISCONNECT_POLL)
        if await request.is_disconnected():
            log.info("identification job %s: the client went away, cancelling", job["id"])
            jobs.cancel(job["id"])
            return Response(status_code=499)  # nobody reads it
    view = jobs.get(job["id"])
    if view["status"] != "done":
        error = dict(view["error"] or _GONE)
        return JSONResponse(error, status_code=int(error.pop("status")))
    return view["result"]


@router.post(
    "/identification/jobs",
    status_code=202,
    dependencies=[RequireToken],
    responses=queued_responses(IdentificationJob, "poll urls.self"),
)
def identification_job(body: IdentificationRequest, jobs: JobsDep) -> JSONResponse:
    """``POST /api/identification`` as a background job (:mod:`app.jobs`): answers 202 with
    the job's id; ``GET /api/identification/jobs/{id}`` gives its status, progress and
    stage, and, once done, the same body as the synchronous route (``result``) or the error
    (``error``: the status and body the request would answer, :func:`app.errors.error_body`)."""
    _plant(body)  # the plant's 422s before queueing

    def work(report: Report) -> Any:
        return _identify(body, report).model_dump(mode="json")

    view = _job_view(jobs.submit("identification", work))
    return accepted(view)


@router.get("/identification/jobs", responses={200: {"model": list[IdentificationJob]}})
def identification_jobs(jobs: JobsDep) -> list[dict[str, Any]]:
    """The jobs kept in memory, newest first: queued, running and the newest 32 finished,
    including the synchronous route's (each a job of the same table), without their
    ``result`` (``GET urls.self`` has it)."""
    return [_job_view(view) for view in jobs.views()]


@router.get("/identification/jobs/{job_id}", responses={200: {"model": IdentificationJob}})
def identification_job_status(
    job_id: Annotated[str, Path(max_length=64)], jobs: JobsDep
) -> dict[str, Any]:
    """A job's status (``queued``, ``running``, ``done``, ``failed``, ``cancelled``),
    progress in [0, 1], stage (``starting``, ``design``, ``experiment``, ``identify``,
    ``validate``) and, when finished, its
    ``result`` or ``error``."""
    return _job_view(jobs.get(job_id))


@router.post(
    "/identification/jobs/{job_id}/cancel",
    status_code=202,
    dependencies=[RequireToken],
    responses={
        202: {"model": IdentificationJob},
        404: {"description": "no such job"},
        409: {"description": "the job has already finished"},
    },  # fmt: skip
)
def cancel_identification_job(
    job_id: Annotated[str, Path(max_length=64)], jobs: JobsDep
) -> dict[str, Any]:
    """Cancel a queued job (it ends ``cancelled`` at once) or a running one (it ends
    ``cancelled`` at its next progress step, within a design iteration, or, past its last
    step, when it returns, its result dropped); a finished job is
    a 409. The answer is the job's view after the request (``running`` until that step)."""
    return _job_view(jobs.cancel(job_id))


def _job_view(view: dict[str, Any]) -> dict[str, Any]:
    return {**view, "urls": {"self": f"/api/identification/jobs/{view['id']}"}}


def _imported(f: RecordingFile, processing: Any, field: str) -> Any:
    """Parse and process one uploaded recording; its errors name ``body.<field>``."""
    loc = ["body", field]
    if f.torque_constants is not None and f.torque == "moment":
        raise FieldError([*loc, "torque_constants"], "torque constants apply to torque='current'")
    try:
        rec = idn.parse_recording(
            f.content, source=f.name, format=f.format, torque=f.torque,
            torque_constants=f.torque_constants,
        )  # fmt: skip
    except UR5Error as exc:
        where = "torque_constants" if "torque_constants" in str(exc) else "content"
        raise FieldError([*loc, where], str(exc)) from None
    try:
        return idn.process(rec, processing)
    except UR5Error as exc:
        where = ["body", "processing", "cutoff"] if "cutoff" in str(exc) else [*loc, "content"]
        raise FieldError(where, f"{f.name}: {exc}") from None


@router.post("/identification/import")
def identification_import(body: IdentificationImportRequest) -> IdentificationResponse:
    """Identify the base parameters and friction from an uploaded recording (CSV or RTDE,
    processed: zero-phase low-pass, differentiation, trim, decimation) and, if a second
    recording is given, validate on it."""
    p = body.processing
    try:
        processing = idn.Processing(cutoff=p.cutoff, order=p.order, decimate=p.decimate,
                                    trim=p.trim, filter_torque=p.filter_torque)  # fmt: skip
    except UR5Error as exc:
        raise FieldError(["body", "processing"], str(exc)) from None
    data = _imported(body.recording, processing, "recording")
    try:
        result = idn.identify(data, method=body.method)
    except UR5Error as exc:
        raise FieldError(["body", "recording", "content"], str(exc)) from None
    val = None
    if body.validation is not None:
        val = idn.validate(result, _imported(body.validation, processing, "validation"))
    return _response(result, val, source=body.recording.name)
