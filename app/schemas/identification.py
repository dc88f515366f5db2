"""Request and response models of ``POST /api/identification``."""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, Field, model_validator

from .common import Model
from .links import LinkParams
from .runs import PlantVariation

__all__ = [
    "ExcitationSpec",
    "FrictionSpec",
    "IdentificationImportRequest",
    "IdentificationJob",
    "IdentificationRequest",
    "IdentificationResponse",
    "IdentifiedParameter",
    "MeasurementSpec",
    "ProcessingSpec",
    "RecordingFile",
    "ValidationSeries",
]

#: Most samples of the validation time series in a response (decimated beyond).
SERIES_POINTS = 2000

_Vec6 = Annotated[
    list[Annotated[float, Field(ge=0.0, le=100.0)]], Field(min_length=6, max_length=6)
]
_Constants = Annotated[
    list[Annotated[float, Field(gt=0.0, le=1000.0)]], Field(min_length=6, max_length=6)
]


#: Most cost units of a design (:meth:`ExcitationSpec.cost`). Measured (CPU time of one worker,
#: load ~7 on 2 cores): a unit (one regressor sample of one harmonic in one SLSQP iteration or
#: draw) ~2.5 ms, so the bound is ~25 s of CPU; a random draw with its collision check at
#: 500 configurations (and redraws) 0.04-0.07 s, i.e. 15-30 units, counted as DRAW_COST.
MAX_DESIGN_COST = 10_000
DRAW_COST = 30


_HARMONICS, _N_SAMPLES, _N_RANDOM = 6, 60, 5  # the library's family (6 harmonics of 20 s)

#: The default SLSQP iterations of a request: the most within MAX_DESIGN_COST for the
#: library's family and draws (:meth:`ExcitationSpec.cost` solved for the iterations: 21):
#: condition number 44, 25x the random draws of that family, in ~30 s (docs/identification.md;
#: the dashboard's form repeats the 21).
DEFAULT_ITERATIONS = (MAX_DESIGN_COST - 2 * _N_RANDOM * DRAW_COST) // (
    _N_SAMPLES * _HARMONICS
) - _N_RANDOM


class ExcitationSpec(Model):
    """The Fourier excitation (``ur5core.identification.excitation``): by default the
    library's family and samples, with the iterations the cost bound allows. The
    optimization is the expensive step: ``max_iterations = 0`` keeps the best random draw."""

    harmonics: int = Field(_HARMONICS, ge=2, le=8, description="Fourier harmonics per joint "
                           "(at rest at t = 0 leaves a single harmonic no motion)")  # fmt: skip
    period: float = Field(20.0, gt=0.5, le=60.0, description="base period = experiment length [s]")
    n_samples: int = Field(
        _N_SAMPLES, ge=10, le=200, description="samples per period of the design"
    )
    max_iterations: int = Field(
        DEFAULT_ITERATIONS, ge=0, le=100, description="SLSQP iterations (the default: the most "
        "the cost bound allows with the other defaults; the library's is 60)"
    )  # fmt: skip
    n_random: int = Field(_N_RANDOM, ge=1, le=20, description="random draws (start and comparison)")
    seed: int = Field(1, ge=0, le=2**31 - 1, description="seeds the design (the library's "
                      "default, the seed of the documented figures)")  # fmt: skip

    @property
    def cost(self) -> int:
        """Cost units of the design: each SLSQP iteration and each of the ``n_random`` starting
        draws evaluates the stacked regressor on ``n_samples x harmonics``, and each of the
        ``2 n_random`` draws (starts and comparison) checks its collisions (DRAW_COST)."""
        regressor = (self.max_iterations + self.n_random) * self.n_samples * self.harmonics
        return regressor + 2 * self.n_random * DRAW_COST

    @model_validator(mode="after")
    def _bounded(self) -> ExcitationSpec:
        # The request waits for the design (synchronous or a job): its cost is bounded here.
        if self.cost > MAX_DESIGN_COST:
            raise ValueError(
                f"the design's cost, (max_iterations + n_random) x n_samples x harmonics + "
                f"2 n_random x {DRAW_COST}, is {self.cost}, at most {MAX_DESIGN_COST}: use "
                "fewer iterations, samples, harmonics or random draws"
            )
        return self


class MeasurementSpec(Model):
    """The measurement model (``ur5core.identification.MeasurementModel``)."""

    sample_rate: float = Field(500.0, ge=50.0, le=2000.0, description="logging rate [Hz]")
    encoder_resolution: float = Field(
        2 * math.pi / 2**18, ge=0.0, le=0.01, description="quantization step of q [rad]"
    )
    q_noise: float = Field(0.0, ge=0.0, le=0.01, description="white noise on q [rad]")
    tau_noise: Annotated[float, Field(ge=0.0, le=100.0)] | _Vec6 = Field(
        [0.3, 0.3, 0.3, 0.05, 0.05, 0.05], description="white torque noise, one or six [N m]"
    )
    seed: int = Field(0, ge=0, le=2**31 - 1, description="seeds the noise")


class FrictionSpec(Model):
    """Joint friction of the simulated plant (identified with the base parameters)."""

    viscous: _Vec6 = Field([0.0] * 6, description="viscous coefficients [N m s/rad]")
    coulomb: _Vec6 = Field([0.0] * 6, description="Coulomb torques [N m]")


class IdentificationRequest(Model):
    """Design an excitation, simulate the experiment on ``plant``, identify, validate."""

    plant: PlantVariation | None = Field(None, description="the true arm (default nominal)")
    friction: FrictionSpec | None = None
    excitation: ExcitationSpec = ExcitationSpec()
    measurement: MeasurementSpec | None = Field(
        MeasurementSpec(), description="null: exact samples (no noise, no filtering)"
    )
    method: Literal["ols", "wls"] = "wls"
    validate_on: Literal["second_trajectory", "none"] = Field(
        "second_trajectory",
        description="predict the torque of another excitation (seed + 1, one random draw, "
        "not optimized)",
    )


class ProcessingSpec(Model):
    """The processing of a recording (``ur5core.identification.Processing``)."""

    cutoff: float = Field(5.0, gt=0.0, le=1000.0, description="low-pass cutoff [Hz]")
    order: int = Field(4, ge=1, le=12, description="Butterworth order")
    decimate: int = Field(10, ge=1, le=1000, description="keep every n-th sample")
    trim: float = Field(0.5, ge=0.0, le=60.0, description="cut at each end [s]")
    filter_torque: bool = Field(False, description="low-pass the torque too")


class RecordingFile(Model):
    """A measurement file's contents (``ur5core.identification.files``): this project's CSV
    (``t, q1..q6, tau1..tau6[, dq1..dq6]``) or an RTDE recording (``timestamp,
    actual_q_*[, actual_qd_*]`` and ``target_moment_*`` or ``actual_current_*``)."""

    content: str = Field(description="the file's text (UTF-8); the body limit applies")
    name: str = Field("upload", max_length=200, description="the file's name (provenance)")
    format: Literal["auto", "csv", "rtde"] = Field("auto", description="auto: RTDE if timestamp")
    torque: Literal["auto", "moment", "current"] = Field(
        "auto", description="RTDE: target_moment_*, or actual_current_* x torque_constants"
    )
    torque_constants: _Constants | None = Field(
        None, description="(6,) joint torque constants for currents [N m/A]"
    )


class IdentificationImportRequest(Model):
    """Identify from a measured recording; validate on a second one if given."""

    recording: RecordingFile
    validation: RecordingFile | None = Field(None, description="a second trajectory's recording")
    processing: ProcessingSpec = ProcessingSpec()
    method: Literal["ols", "wls"] = "wls"


class ValidationSeries(BaseModel):
    """Measured and predicted torques on the validation data, at most
    :data:`SERIES_POINTS` samples (every ``stride``-th)."""

    t: list[float] = Field(description="(N,) [s]")
    measured: list[list[float]] = Field(description="(N, 6) [N m]")
    predicted: list[list[float]] = Field(description="(N, 6) [N m]")
    stride: int = Field(description="every stride-th processed sample is shown")


class IdentifiedParameter(BaseModel):
    """One unknown: a base parameter (a combination of standard ones) or a friction term."""

    name: str
    value: float
    std: float = Field(description="standard deviation")
    rel_std: float | None = Field(description="std in percent of |value| (null: value 0)")
    true: float | None = Field(description="the simulated plant's value (null: imported data)")
    error: float | None = Field(description="value - true")


class IdentificationResponse(BaseModel):
    """The design's conditioning, the estimates and the validation."""

    source: str = Field("simulation", description="simulation, or the imported file's name")
    condition: float | None = Field(description="condition number of the optimized design")
    condition_random: float | None = Field(description="median over random designs, same bounds")
    improvement: float | None = Field(description="condition_random / condition")
    iterations: int | None
    n_samples: int = Field(description="samples identified on (after processing)")
    method: str
    data_condition: float = Field(description="condition number of the stacked data regressor")
    parameters: list[IdentifiedParameter]
    sigma: list[float] = Field(description="per-joint residual noise estimate [N m]")
    residual_rms: list[float] = Field(description="per-joint RMS residual [N m]")
    positive_definite: bool = Field(description="identified M(q) positive definite on the data")
    min_eigenvalue: float = Field(description="smallest eigenvalue of M(q) on the data")
    validation_rms: list[float] | None = Field(description="per joint [N m]")
    validation_relative: list[float] | None = None
    validation_ratio_to_floor: list[float] | None = Field(
        None, description="validation RMS / torque noise RMS (1: as good as the noise allows)"
    )
    validation_series: ValidationSeries | None = None
    model: LinkParams = Field(
        description="a physically consistent standard-parameter set fitted to the estimates "
        "(pulled weakly towards the nominal UR5): a run's model.links"
    )
    model_fit_error: float = Field(
        description="largest relative deviation of the model's base parameters from the estimates"
    )


class IdentificationJob(BaseModel):
    """A background identification (``POST /api/identification/jobs``): poll ``urls.self``."""

    id: str
    kind: str = Field(description="identification")
    status: Literal["queued", "running", "done", "failed", "cancelled"]
    progress: float = Field(description="fraction done in [0, 1]")
    stage: str = Field(
        description="queued, starting, design, experiment, identify, validate, done, failed, "
        "cancelled"
    )
    created: float = Field(description="Unix time [s]")
    started: float | None = None
    finished: float | None = None
    result: IdentificationResponse | None = Field(None, description="once done")
    error: dict[str, object] | None = Field(
        None,
        description="once failed: {status, detail} as the request would answer (422 naming "
        "the field; 503 when the server shut down first; 500 with only an error_id, logged)",
    )
    urls: dict[str, str]
