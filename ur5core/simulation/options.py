"""The options of one simulation: :class:`SimOptions`, every keyword of ``simulate`` in one
frozen, validated value (so :func:`~ur5core.simulation.simulate` and
:class:`~ur5core.simulation.Simulation` share it instead of repeating a signature)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import as_vector, positive
from ..collision import Environment
from ..errors import InvalidParameterError
from ..params import UR5Params

__all__ = [
    "MAX_CONTROL_RATE",
    "MAX_CONTROL_SAMPLES",
    "MAX_DURATION",
    "MAX_OUTPUT_RATE",
    "MAX_SAMPLES",
    "METHODS",
    "SimOptions",
]

MAX_DURATION = 3600.0
MAX_OUTPUT_RATE = 10000.0
MAX_SAMPLES = 2_000_000
MAX_CONTROL_RATE = 100000.0
MAX_CONTROL_SAMPLES = 1_000_000
#: The solvers ``method`` may name besides ``"auto"`` (its choice: ``"odeint"``).
#: ``"odeint"``: ODEPACK's LSODA over each span in one ``scipy.integrate.odeint`` call;
#: the others: ``scipy.integrate.solve_ivp``'s solvers, stepped from Python.
METHODS = ("odeint", "LSODA", "BDF", "Radau")


@dataclass(frozen=True, eq=False)
class SimOptions:
    """How to run one closed-loop simulation (validated on construction).

    Compared by identity: ``reference`` may be an array or a trajectory object.

    Attributes:
        duration: simulated time [s], at most 3600.
        q0, dq0: (6,) initial state [rad, rad/s], kept as tuples; None: zeros (Cartesian
            controllers: :data:`ur5core.controllers.Q0_CARTESIAN`, a regular posture).
        reference: overrides the controller's target: ``qd`` (6,) for regulation; a
            ``JointInterpolation`` (or anything with ``evaluate(t)``) or ``qf`` (6,) for
            tracking; ``p_d`` (3,) or a pose ``T_d`` (4, 4) for Cartesian control.
        plant: the simulated arm's :class:`UR5Params` (payload, armature, friction, ...);
            None: the robot's own params.
        output_rate: output grid rate [Hz].
        control_rate: None for the continuous-time controller of the report; a rate [Hz]
            for a sampled controller with zero-order hold.
        torque_limits: clip tau to ``plant.tau_max``.
        joint_limits: a stiff, damped end stop at ``plant.q_min``/``q_max`` (see
            :data:`~ur5core.simulation.closed_loop.END_STOP_STIFFNESS`): a model of a hard
            stop, not UR's controller. Either way a ``"joint_limit"`` event reports a joint
            leaving its range.
        rtol, atol: the solver's tolerances; ``atol`` [rad] applies to q and the controller
            states, 100 ``atol`` to the velocities. The defaults keep every scenario within
            1e-6 rad of a run at 1e-4 times tighter tolerances.
        max_speed: ``|dq|`` [rad/s] above which the run has diverged.
        max_torque: ``|tau|`` [N m] above which the run has diverged.
        max_steps: the solver's step budget; None: far above what a stable run needs
            (:meth:`step_budget`).
        method: ``"auto"`` (``"odeint"``) or one of :data:`METHODS`. ``"odeint"`` checks
            ``max_speed`` on the output samples and on every state the solver evaluates
            (see :mod:`~ur5core.simulation.span`), the others on every solver step.
        label: JSON-friendly entries added to the run's ``config``.
        environment: the floor and boxes of the run's contact check (None: the default
            :class:`~ur5core.collision.Environment`, the floor at the mounting plane). The
            check only reports (a ``"contact"`` event, the ``min_clearance`` metric): there
            are no contact dynamics, the simulated arm passes through.
    """

    duration: float = 10.0
    q0: ArrayLike | None = None
    dq0: ArrayLike | None = None
    reference: Any = None
    plant: UR5Params | None = None
    output_rate: float = 1000.0
    control_rate: float | None = None
    torque_limits: bool = False
    joint_limits: bool = False
    rtol: float = 5e-8
    atol: float = 1e-9
    max_speed: float = 100.0
    max_torque: float = 1e5
    max_steps: int | None = None
    method: str = "auto"
    label: dict[str, Any] | None = None
    environment: Environment | None = None

    def __post_init__(self) -> None:
        self._check_plant_and_rates()
        self._check_solver()
        self._check_state_and_label()

    @classmethod
    def of(cls, options: SimOptions | None = None, /, **changes: Any) -> SimOptions:
        """``options`` (default: the defaults) with the keyword ``changes`` applied.

        Raises:
            InvalidParameterError: an unknown option, or an invalid value.
        """
        if options is not None and not isinstance(options, SimOptions):
            raise InvalidParameterError(
                f"options must be a SimOptions, got {type(options).__name__}"
            )
        unknown = sorted(set(changes) - _FIELDS)
        if unknown:
            raise InvalidParameterError(
                f"unknown simulate option(s) {unknown}. Available: {sorted(_FIELDS)}"
            )
        if options is None:
            return cls(**changes)
        return dataclasses.replace(options, **changes) if changes else options

    def step_budget(self) -> int:
        """``max_steps``, or when None a budget far above what any stable run needs (about
        200 steps per simulated second, 20 per sample when digital): only a runaway run
        exhausts it."""
        if self.max_steps is not None:
            return self.max_steps
        per_s = 5000.0 + (20.0 * self.control_rate if self.control_rate else 0.0)
        return int(50_000 + per_s * self.duration)

    def output_grid(self) -> np.ndarray:
        """(N,) the output times ``k / output_rate`` [s] up to ``duration``."""
        return np.arange(self._n_samples()) / self.output_rate

    # -- validation (in the order of the fields' dependencies) -----------------------------

    def _set(self, name: str, value: Any) -> None:
        object.__setattr__(self, name, value)

    def _n_samples(self) -> int:
        return int(math.floor(self.duration * self.output_rate + 1e-9)) + 1

    def _check_plant_and_rates(self) -> None:
        if self.plant is not None and not isinstance(self.plant, UR5Params):
            raise InvalidParameterError(
                f"plant must be a UR5Params, got {type(self.plant).__name__}"
            )
        self._set("duration", positive(self.duration, "duration", hi=MAX_DURATION))
        self._set("output_rate", positive(self.output_rate, "output_rate", hi=MAX_OUTPUT_RATE))
        if self.control_rate is not None:
            rate = positive(self.control_rate, "control_rate", hi=MAX_CONTROL_RATE)
            self._set("control_rate", rate)
            n_ctrl = math.floor(self.duration * rate + 1e-9)
            if n_ctrl > MAX_CONTROL_SAMPLES:
                # every controller sample restarts the solver (about 0.1 ms each)
                raise InvalidParameterError(
                    f"control_rate {rate:g} Hz over {self.duration:g} s gives "
                    f"{n_ctrl} controller samples, more than {MAX_CONTROL_SAMPLES}; lower "
                    "control_rate or shorten the run"
                )
        if not isinstance(self.torque_limits, bool | np.bool_):
            raise InvalidParameterError(
                f"torque_limits must be a boolean, got {type(self.torque_limits).__name__}"
            )
        self._set("torque_limits", bool(self.torque_limits))
        if not isinstance(self.joint_limits, bool | np.bool_):
            raise InvalidParameterError(
                f"joint_limits must be a boolean, got {type(self.joint_limits).__name__}"
            )
        self._set("joint_limits", bool(self.joint_limits))

    def _check_solver(self) -> None:
        self._set("rtol", positive(self.rtol, "rtol", hi=1.0))
        self._set("atol", positive(self.atol, "atol", hi=1.0))
        self._set("max_speed", positive(self.max_speed, "max_speed", hi=1e6))
        self._set("max_torque", positive(self.max_torque, "max_torque", hi=1e12))
        if self.max_steps is not None:
            self._set("max_steps", int(positive(self.max_steps, "max_steps", hi=1e10)))
        method = self.method
        if not isinstance(method, str) or (method != "auto" and method not in METHODS):
            raise InvalidParameterError(
                f"method must be 'auto' or one of {list(METHODS)}, got {method!r}"
            )

    def _check_state_and_label(self) -> None:
        if self.q0 is not None:
            self._set("q0", tuple(as_vector(self.q0, "q0", 6).tolist()))
        if self.dq0 is not None:
            dq0 = as_vector(self.dq0, "dq0", 6)
            if np.max(np.abs(dq0)) > self.max_speed:
                raise InvalidParameterError(
                    f"|dq0| must not exceed max_speed = {self.max_speed:g} rad/s, got "
                    f"{dq0.tolist()}"
                )
            self._set("dq0", tuple(dq0.tolist()))
        n = self._n_samples()
        if n > MAX_SAMPLES:
            raise InvalidParameterError(
                f"duration * output_rate gives {n} samples, more than {MAX_SAMPLES}"
            )
        if self.label is not None and not isinstance(self.label, dict):
            raise InvalidParameterError(f"label must be a dict, got {type(self.label).__name__}")
        if self.environment is not None and not isinstance(self.environment, Environment):
            raise InvalidParameterError(
                "environment must be an ur5core.collision.Environment or None, got "
                f"{type(self.environment).__name__}"
            )


_FIELDS = frozenset(f.name for f in dataclasses.fields(SimOptions))
