"""The controller base class, its parameter declarations and the machine-readable catalog.

A controller is a configured control law: a frozen parameter dataclass (the report's gains
by default, validated against declared bounds), the controller's own dynamic model (the
*hats*: ``model`` may differ from the simulated plant, which is how model errors enter), and
explicitly declared internal state:

* continuous states ``z`` (``n_states`` of them, e.g. the PID integral), integrated by the
  simulator in the same state vector as ``(q, dq)`` with ``dz/dt = state_derivative(...)``;
* discrete memory (the ILC feedforward ``u_hat``), changed only by :meth:`Controller.update`
  at the instants :meth:`Controller.update_times` returns; the simulator restarts the
  integration there.

The simulator calls :meth:`Controller.reset` once per run with the initial configuration and
the (optional) reference override, then :meth:`torque` (hot path, (6,) inputs, unchecked),
:meth:`jacobian` (partial derivatives for the stiff solver, exact or a close approximation)
and, on the output grid, :meth:`torque` again with batched (N, 6) inputs.

A controller object is used by one simulation at a time (``reset`` re-initialises it).
"""

from __future__ import annotations

import dataclasses
import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from .._validation import as_array, as_vector
from ..errors import InvalidParameterError, UR5Error
from ..params import UR5Params

__all__ = [
    "CartesianTarget",
    "Controller",
    "ControllerInfo",
    "ControllerParams",
    "Family",
    "JointTarget",
    "ParamInfo",
    "ParamKind",
    "ReferenceKind",
    "info_factory",
    "param",
]

F64 = NDArray[np.float64]
ParamKind = Literal["float", "int", "bool", "vector6", "vector3"]
Family = Literal["regulation", "tracking", "cartesian"]
ReferenceKind = Literal["joint_setpoint", "joint_trajectory", "cartesian_point"]

#: The report's regulation target (section 4.1.1) [rad].
QD_REPORT = (math.pi / 4, math.pi / 2, math.pi / 8, math.pi / 3, math.pi / 4, math.pi / 5)
#: The report's Cartesian target (section 4.3) [m], base frame.
PD_REPORT = (0.1, 0.2, 0.3)

_VECTOR_LEN = {"vector6": 6, "vector3": 3}


# -- parameter declarations ---------------------------------------------------------------


@dataclass(frozen=True)
class ParamInfo:
    """One controller parameter: name, kind, default, bounds (inclusive), unit, description.

    Vector kinds bound every entry by ``minimum`` and ``maximum``.
    """

    name: str
    kind: ParamKind
    default: Any
    minimum: float | None
    maximum: float | None
    unit: str
    description: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly view (tuples as lists)."""
        d = dataclasses.asdict(self)
        if isinstance(d["default"], tuple):
            d["default"] = list(d["default"])
        return d

    def json_schema(self) -> dict[str, Any]:
        """The JSON Schema of this parameter's value."""
        desc = f"{self.description} [{self.unit}]" if self.unit else self.description
        bounds = {
            k: v for k, v in (("minimum", self.minimum), ("maximum", self.maximum)) if v is not None
        }
        if self.kind in _VECTOR_LEN:
            n = _VECTOR_LEN[self.kind]
            return {
                "type": "array",
                "items": {"type": "number", **bounds},
                "minItems": n,
                "maxItems": n,
                "default": list(self.default),
                "description": desc,
            }
        schema: dict[str, Any] = {
            "type": {"float": "number", "int": "integer", "bool": "boolean"}[self.kind],
            "default": self.default,
            "description": desc,
        }
        if self.kind != "bool":
            schema.update(bounds)
        return schema

    def validate(self, value: Any) -> Any:
        """``value`` converted to this parameter's kind, or :class:`InvalidParameterError`."""
        name = self.name
        if self.kind == "bool":
            if isinstance(value, bool | np.bool_):
                return bool(value)
            raise InvalidParameterError(f"parameter {name!r} must be a boolean, got {value!r}")
        if self.kind in _VECTOR_LEN:
            n = _VECTOR_LEN[self.kind]
            try:
                arr = as_array(value, name, (n,))
            except UR5Error as exc:
                raise InvalidParameterError(f"parameter {name!r}: {exc}") from None
            if arr.shape != (n,):
                raise InvalidParameterError(
                    f"parameter {name!r} must be a list of {n} numbers, got shape {arr.shape}"
                )
            self._check_range(arr)
            return tuple(float(x) for x in arr)
        if isinstance(value, bool | np.bool_) or not isinstance(
            value, int | float | np.integer | np.floating
        ):
            raise InvalidParameterError(f"parameter {name!r} must be a number, got {value!r}")
        if self.kind == "int":
            if not math.isfinite(float(value)) or float(value) != int(value):
                raise InvalidParameterError(f"parameter {name!r} must be an integer, got {value}")
            v: Any = int(value)
        else:
            v = float(value)
            if not math.isfinite(v):
                raise InvalidParameterError(f"parameter {name!r} must be finite, got {value!r}")
        self._check_range(np.array([v], dtype=float))
        return v

    def _check_range(self, arr: F64) -> None:
        lo = -math.inf if self.minimum is None else self.minimum
        hi = math.inf if self.maximum is None else self.maximum
        if np.any(arr < lo) or np.any(arr > hi):
            shown = arr.tolist() if arr.size > 1 else float(arr[0])
            raise InvalidParameterError(
                f"parameter {self.name!r} must lie in [{lo}, {hi}] {self.unit}, got {shown}"
            )


def param(  # noqa: PLR0917
    default: Any,
    kind: ParamKind,
    minimum: float | None,
    maximum: float | None,
    unit: str,
    description: str,
) -> Any:
    """A dataclass field of a :class:`ControllerParams` with its declaration in metadata."""
    meta = {
        "kind": kind,
        "minimum": minimum,
        "maximum": maximum,
        "unit": unit,
        "description": description,
    }
    return dataclasses.field(default=default, metadata=meta)


@dataclass(frozen=True)
class ControllerParams:
    """Base of the frozen parameter dataclasses; validates every field on construction."""

    def __post_init__(self) -> None:
        for info in self.declarations():
            object.__setattr__(self, info.name, info.validate(getattr(self, info.name)))

    @classmethod
    def declarations(cls) -> tuple[ParamInfo, ...]:
        """The :class:`ParamInfo` of every field, in declaration order."""
        out = []
        for f in dataclasses.fields(cls):
            m = f.metadata
            out.append(
                ParamInfo(
                    f.name,
                    m["kind"],
                    f.default,
                    m["minimum"],
                    m["maximum"],
                    m["unit"],
                    m["description"],
                )
            )
        return tuple(out)

    @classmethod
    def create(cls, values: Mapping[str, Any]) -> ControllerParams:
        """Validated parameters from a mapping; unknown names raise, naming them."""
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(values) - set(names))
        if unknown:
            raise InvalidParameterError(f"unknown parameter(s) {unknown}. Available: {names}")
        return cls(**values)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly values (tuples as lists)."""
        return {
            k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(self).items()
        }


@dataclass(frozen=True)
class ControllerInfo:
    """The machine-readable description of one controller (what the API serves).

    Attributes:
        id: stable id, e.g. ``"pd_gravity"``.
        family: ``"regulation"``, ``"tracking"`` or ``"cartesian"``.
        section: the report's section, e.g. ``"4.1.2"``.
        title: short human title.
        law: the control law in LaTeX.
        params: the parameters, in order.
        model_based: True if the law uses the controller's dynamic model (the hats).
        reference: what the controller follows: ``"joint_setpoint"``, ``"joint_trajectory"``
            or ``"cartesian_point"``.
        description: one paragraph (states, units, notes).
        states: names of the internal states (continuous and discrete), for documentation.
    """

    id: str
    family: Family
    section: str
    title: str
    law: str
    params: tuple[ParamInfo, ...]
    model_based: bool
    reference: ReferenceKind
    description: str = ""
    states: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly view, including the parameter schema."""
        return {
            "id": self.id,
            "family": self.family,
            "section": self.section,
            "title": self.title,
            "law": self.law,
            "params": [p.to_dict() for p in self.params],
            "model_based": self.model_based,
            "reference": self.reference,
            "description": self.description,
            "states": list(self.states),
            "schema": self.json_schema(),
        }

    def json_schema(self) -> dict[str, Any]:
        """A JSON Schema object of the parameters (all optional; defaults are the report's)."""
        return {
            "type": "object",
            "title": f"{self.id} parameters",
            "properties": {p.name: p.json_schema() for p in self.params},
            "additionalProperties": False,
        }

    def defaults(self) -> dict[str, Any]:
        """Default parameter values (JSON-friendly)."""
        return {
            p.name: list(p.default) if isinstance(p.default, tuple) else p.default
            for p in self.params
        }


def info_factory(family: Family, reference: ReferenceKind) -> Callable[..., ControllerInfo]:
    """The :class:`ControllerInfo` builder of one family, whose family and kind of reference
    are fixed: ``make(id, section, title, law, params_cls, description, states=(), *,
    model_based=True)``."""

    def make(  # noqa: PLR0917
        cid: str,
        section: str,
        title: str,
        law: str,
        params: type[ControllerParams],
        description: str,
        states: tuple[str, ...] = (),
        *,
        model_based: bool = True,
    ) -> ControllerInfo:
        return ControllerInfo(
            id=cid,
            family=family,
            section=section,
            title=title,
            law=law,
            params=params.declarations(),
            model_based=model_based,
            reference=reference,
            description=description,
            states=states,
        )

    return make


# -- targets ------------------------------------------------------------------------------


class JointTarget:
    """A joint-space reference ``qd(t)``, ``dqd(t)``, ``ddqd(t)``.

    Either a constant set-point or any object with ``evaluate(t) -> (q, dq, ddq)`` (for
    instance :class:`ur5core.trajectory.JointInterpolation`). A ``JointInterpolation`` takes a
    scalar fast path (its profile evaluated on floats) in the simulator's hot loop.
    """

    def __init__(self, qd: F64 | None = None, trajectory: Any = None) -> None:
        self.trajectory = trajectory
        self.qd_const = None if qd is None else np.array(qd, dtype=np.float64)
        self._zero = np.zeros(6)
        self._fast: Callable[[float], tuple[F64, F64, F64]] | None = None
        from ..trajectory import JointInterpolation, _profile

        if isinstance(trajectory, JointInterpolation):
            q0 = np.array(trajectory.q0)
            delta = np.array(trajectory.qf) - q0
            T = float(trajectory.duration)
            kind = trajectory.kind
            zero = self._zero
            qf = q0 + delta

            def fast(t: float) -> tuple[F64, F64, F64]:
                if t <= 0.0:
                    return q0, zero, zero
                if t >= T:
                    return qf, zero, zero
                s, ds, dds = _profile(kind, t / T)
                return q0 + s * delta, (ds / T) * delta, (dds / (T * T)) * delta

            self._fast = fast

    def at(self, t: float) -> tuple[F64, F64, F64]:
        """(qd, dqd, ddqd), each (6,), at scalar time ``t`` [s] (hot path)."""
        if self.qd_const is not None:
            return self.qd_const, self._zero, self._zero
        if self._fast is not None:
            return self._fast(t)
        q, dq, ddq = self.trajectory.evaluate(t)
        return (
            np.asarray(q, dtype=np.float64),
            np.asarray(dq, dtype=np.float64),
            np.asarray(ddq, dtype=np.float64),
        )

    def sample(self, t: F64) -> tuple[F64, F64, F64]:
        """(qd, dqd, ddqd), each (N, 6), on the time grid ``t`` (N,)."""
        n = t.shape[0]
        if self.qd_const is not None:
            return np.tile(self.qd_const, (n, 1)), np.zeros((n, 6)), np.zeros((n, 6))
        try:
            q, dq, ddq = self.trajectory.evaluate(t)
            return (
                np.asarray(q, dtype=np.float64).reshape(n, 6),
                np.asarray(dq, dtype=np.float64).reshape(n, 6),
                np.asarray(ddq, dtype=np.float64).reshape(n, 6),
            )
        except (TypeError, ValueError):  # a reference that only takes scalar times
            rows = [self.at(float(tk)) for tk in t]
            return tuple(  # type: ignore[return-value]
                np.array([r[i] for r in rows], dtype=np.float64).reshape(n, 6) for i in range(3)
            )

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly description."""
        if self.qd_const is not None:
            return {"kind": "joint_setpoint", "qd": self.qd_const.tolist()}
        tr = self.trajectory
        out: dict[str, Any] = {"kind": "joint_trajectory", "type": type(tr).__name__}
        for name in ("q0", "qf", "duration", "kind"):
            if hasattr(tr, name):
                v = getattr(tr, name)
                out[name] = v.tolist() if isinstance(v, np.ndarray) else v
        return out


@dataclass(frozen=True)
class CartesianTarget:
    """A Cartesian set-point: flange position ``p_d`` (3,) [m] and, optionally, ``R_d`` (3, 3)."""

    p_d: F64
    R_d: F64 | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly description."""
        out: dict[str, Any] = {"kind": "cartesian_point", "p_d": self.p_d.tolist()}
        if self.R_d is not None:
            out["R_d"] = self.R_d.tolist()
        return out


# -- the controller ---------------------------------------------------------------------


class Controller(ABC):
    """Base class of the thirteen controllers.

    Subclasses declare ``info`` (their :class:`ControllerInfo`, built from ``Params``),
    ``Params`` (their frozen parameter dataclass) and ``n_states``; they implement
    :meth:`torque` and :meth:`jacobian`, and override :meth:`state_derivative`,
    :meth:`update_times` and :meth:`update` when they have internal state.

    Attributes:
        params: the validated, frozen parameters.
        model: the controller's own :class:`UR5Params` (the hats).
        dyn: the controller's :class:`~ur5core.dynamics.RigidBodyModel` (built from ``model``).
        target: the resolved reference, set by :meth:`reset`.
    """

    info: ClassVar[ControllerInfo]
    Params: ClassVar[type[ControllerParams]]
    n_states: ClassVar[int] = 0

    def __init__(self, params: ControllerParams, model: UR5Params | None = None) -> None:
        if not isinstance(params, self.Params):
            raise InvalidParameterError(
                f"{self.info.id} takes {self.Params.__name__}, got {type(params).__name__}"
            )
        if model is not None and not isinstance(model, UR5Params):
            raise InvalidParameterError(
                f"model must be a UR5Params or None, got {type(model).__name__}"
            )
        from ..dynamics import RigidBodyModel

        self.params: Any = params
        self.model = UR5Params() if model is None else model
        self.dyn = RigidBodyModel(self.model)
        self._pmodel = self.dyn.model
        self._pdata = self._pmodel.createData()
        self.target: JointTarget | CartesianTarget | None = None

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.params})"

    # -- lifecycle ------------------------------------------------------------------------

    def reset(self, q0: F64, dq0: F64, reference: Any = None) -> None:
        """Prepare a run from ``(q0, dq0)``; ``reference`` overrides the parameter target."""
        self.target = self.resolve_reference(q0, reference)

    @abstractmethod
    def resolve_reference(self, q0: F64, reference: Any) -> JointTarget | CartesianTarget:
        """The target of a run starting at ``q0`` (``reference`` None: the parameters')."""

    def default_q0(self) -> F64:
        """(6,) start configuration when the run gives none (zeros; Cartesian: regular)."""
        return np.zeros(6)

    def initial_state(self, q0: F64, dq0: F64) -> F64:
        """(n_states,) continuous states at t = 0 (zeros by default)."""
        return np.zeros(self.n_states)

    def state_derivative(self, t: float, q: F64, dq: F64, z: F64) -> F64:
        """(n_states,) dz/dt."""
        return np.zeros(0)

    def state_jacobian(self, t: float, q: F64, dq: F64, z: F64) -> tuple[F64, F64, F64]:
        """Partials of dz/dt with respect to (q, dq, z): (n, 6), (n, 6), (n, n)."""
        n = self.n_states
        return np.zeros((n, 6)), np.zeros((n, 6)), np.zeros((n, n))

    def update_times(self, duration: float) -> tuple[float, ...]:
        """Instants in (0, duration) at which :meth:`update` changes the discrete memory."""
        return ()

    def update(self, t: float, q: F64, dq: F64, z: F64) -> dict[str, Any] | None:
        """Apply the discrete update at ``t``; returns the event data (JSON-friendly)."""
        return None

    def run_info(self, plant: UR5Params) -> dict[str, Any]:
        """JSON-friendly facts about this controller on ``plant`` for the run's ``info``."""
        return {}

    # -- the law --------------------------------------------------------------------------

    @abstractmethod
    def torque(self, t: Any, q: F64, dq: F64, z: F64) -> F64:
        """Joint torque command [N m].

        Hot path: ``t`` float, ``q``, ``dq`` (6,), ``z`` (n_states,) -> (6,). Also accepts a
        batch (``t`` (N,), ``q``, ``dq`` (N, 6), ``z`` (N, n_states)) -> (N, 6) for the output
        grid. Inputs are trusted.
        """

    @abstractmethod
    def jacobian(self, t: float, q: F64, dq: F64, z: F64) -> tuple[F64, F64, F64]:
        """d tau / d(q, dq, z): (6, 6), (6, 6), (6, n_states); exact or a close approximation.

        Only the stiff solver's Newton iteration uses it; accuracy is controlled by the
        solver's error estimate, so an approximation costs steps, never accuracy.
        """

    # -- helpers for subclasses -----------------------------------------------------------

    def _gravity(self, q: F64) -> F64:
        if q.ndim == 1:
            return self.dyn.gravity_unchecked(q)
        return self.dyn.gravity(q)

    def _gravity_gradient(self, q: F64) -> F64:
        """(6, 6) dg/dq of the controller's model at one configuration."""
        return pin.computeGeneralizedGravityDerivatives(self._pmodel, self._pdata, q).copy()

    def _rnea(self, q: F64, dq: F64, ddq: F64) -> F64:
        if q.ndim == 1:
            return self.dyn.rnea_unchecked(q, dq, ddq)
        return self.dyn.inverse_dynamics(q, dq, ddq)


def joint_vector(value: Any, name: str, bound: float | None = None) -> F64:
    """A (6,) finite joint vector from user input, else :class:`ShapeError`.

    With ``bound``, every entry must lie in ``[-bound, bound]`` (:class:`InvalidParameterError`
    otherwise), the same range as the corresponding controller parameter.
    """
    a = as_vector(value, name, 6)
    if bound is not None and np.any(np.abs(a) > bound):
        raise InvalidParameterError(
            f"{name} must lie in [{-bound:g}, {bound:g}] on every joint, got {a.tolist()}"
        )
    return a.copy()
