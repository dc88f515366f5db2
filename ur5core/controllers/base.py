"""The controller base class and the machine-readable catalog entry it derives.

A controller is a configured control law: a frozen parameter dataclass (the report's gains
by default, validated against declared bounds; :mod:`.params`), the controller's own dynamic
model (the *hats*: ``model`` may differ from the simulated plant, which is how model errors
enter), and explicitly declared internal state:

* continuous states ``z`` (``n_states`` of them, e.g. the PID integral), integrated by the
  simulator in the same state vector as ``(q, dq)`` with ``dz/dt = state_derivative(...)``;
* discrete memory (the ILC feedforward ``u_hat``), changed only by :meth:`Controller.update`
  at the instants :meth:`Controller.update_times` returns; the simulator restarts the
  integration there.

A controller class declares its parameters once, ``Params = ...``, and what it is,
``about = About(id, section, title, law, description, ...)``; its family base class gives
``family`` and ``reference_kind``. Defining the class derives its :class:`ControllerInfo`
(``info``: parameters, bounds, JSON Schema); registering it is one line in
:mod:`ur5core.controllers`.

The simulator calls :meth:`Controller.reset` once per run with the initial configuration and
the (optional) reference override, then :meth:`torque` (hot path, (6,) inputs, unchecked),
:meth:`jacobian` (partial derivatives for the stiff solver, exact or a close approximation)
and, on the output grid, :meth:`torque` again with batched (N, 6) inputs.

A controller object is used by one simulation at a time (``reset`` re-initialises it).
"""

from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any, ClassVar, Literal, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..batch_rnea import BatchRNEA
from ..errors import InvalidParameterError
from ..params import UR5Params, default_params
from .params import ControllerParams, ParamInfo
from .targets import CartesianTarget, JointTarget

__all__ = [
    "About",
    "CartesianTarget",
    "Controller",
    "ControllerInfo",
    "Family",
    "JointTarget",
    "ReferenceKind",
]

F64 = NDArray[np.float64]
_EYE6 = np.eye(6)
Family = Literal["regulation", "tracking", "cartesian"]
ReferenceKind = Literal["joint_setpoint", "joint_trajectory", "cartesian_point"]


class About(NamedTuple):
    """What a controller class says about itself (the rest of its :class:`ControllerInfo`
    comes from its ``Params`` and its family base class).

    Attributes:
        id: stable id, e.g. ``"pd_gravity"``.
        section: the report's section, e.g. ``"4.1.2"``.
        title: short human title.
        law: the control law in LaTeX.
        description: one paragraph (states, units, notes).
        states: names of the internal states (continuous and discrete), for documentation.
        model_based: True if the law uses the controller's dynamic model (the hats).
    """

    id: str
    section: str
    title: str
    law: str
    description: str
    states: tuple[str, ...] = ()
    model_based: bool = True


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


class Controller(ABC):
    """Base class of the controllers.

    A concrete subclass declares ``Params`` (its frozen :class:`ControllerParams` dataclass)
    and ``about`` (an :class:`About`), and ``n_states`` when it has continuous states; its
    family base class declares ``family`` and ``reference_kind`` and implements
    :meth:`resolve_reference`. Defining the class sets ``info``, its :class:`ControllerInfo`.
    Subclasses implement :meth:`torque` and :meth:`jacobian`, and override
    :meth:`state_derivative`, :meth:`update_times` and :meth:`update` when they have
    internal state.

    Attributes:
        params: the validated, frozen parameters.
        k: the float parameters as (6,) vectors (``k.kp``, ``k.kd``, ...) for the laws'
            joint-space products.
        model: the controller's own :class:`UR5Params` (the hats).
        dyn: the controller's :class:`~ur5core.dynamics.RigidBodyModel` (built from ``model``).
        target: the resolved reference, set by :meth:`reset`.
    """

    info: ClassVar[ControllerInfo]
    about: ClassVar[About]
    Params: ClassVar[type[ControllerParams]]
    family: ClassVar[Family]
    reference_kind: ClassVar[ReferenceKind]
    n_states: ClassVar[int] = 0
    #: The name under which a run stores the continuous states (N, n_states), e.g.
    #: ``"theta_hat"``; None: not stored (the PID integral is not a signal of its own).
    state_signal: ClassVar[str | None] = None

    def __init_subclass__(cls, **kwargs: Any) -> None:
        """Derive ``info`` from the class's own ``about`` and its ``Params``."""
        super().__init_subclass__(**kwargs)
        own = cls.__dict__
        if "about" not in own:
            if "Params" in own:  # new parameters without a description of their own
                raise TypeError(f"{cls.__name__} declares Params but no about = About(...)")
            return  # a family base class, or a variant that declares nothing new
        params = getattr(cls, "Params", None)
        if not (isinstance(params, type) and issubclass(params, ControllerParams)):
            raise TypeError(f"{cls.__name__}.Params must be a ControllerParams dataclass")
        if not (hasattr(cls, "family") and hasattr(cls, "reference_kind")):
            raise TypeError(f"{cls.__name__} needs a family base class (family, reference_kind)")
        a = cls.about
        cls.info = ControllerInfo(
            id=a.id,
            family=cls.family,
            section=a.section,
            title=a.title,
            law=a.law,
            params=params.declarations(),
            model_based=a.model_based,
            reference=cls.reference_kind,
            description=a.description,
            states=a.states,
        )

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
        # The float parameters as (6,) vectors for the laws' joint-space products (``self.k.kp
        # * e``): numpy multiplies two (6,) arrays about twice as fast as an array by a Python
        # float, with the same products. Read-only, like the params they copy.
        self.k: Any = SimpleNamespace(
            **{
                f.name: _read_only(np.full(6, getattr(params, f.name)))
                for f in dataclasses.fields(params)
                if isinstance(getattr(params, f.name), float)
            }
        )
        self.model = default_params() if model is None else model
        self.dyn = RigidBodyModel(self.model)
        self._pmodel = self.dyn.model
        self._pdata = self._pmodel.createData()
        self.target: JointTarget | CartesianTarget | None = None
        self._batch_rnea: BatchRNEA | None = None
        self._pd_blocks: tuple[F64, F64, F64] | None = None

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
        return self._batch().rnea(q)

    def _batch(self) -> BatchRNEA:
        """The model's inverse dynamics over the rows of a batch (the simulator's output grid:
        about twice as fast as one Pinocchio call per row)."""
        if self._batch_rnea is None:
            self._batch_rnea = BatchRNEA(self._pmodel)
        return self._batch_rnea

    def _gravity_gradient(self, q: F64) -> F64:
        """(6, 6) dg/dq of the controller's model at one configuration."""
        return pin.computeGeneralizedGravityDerivatives(self._pmodel, self._pdata, q).copy()

    def _pd_gain(self) -> float:
        """The law's proportional gain on the joint error (``Kp``; the ILC's ``gamma Kp``)."""
        return float(self.params.kp)

    def _pd_jacobian(self) -> tuple[F64, F64, F64]:
        """``(-kp I, -Kd I, (6, 0) zeros)``, the constant partials of a joint-space PD law with
        the proportional gain ``kp = _pd_gain()``; computed once (the parameters are frozen)
        and read-only."""
        blocks = self._pd_blocks
        if blocks is None:
            blocks = (-self._pd_gain() * _EYE6, -self.params.kd * _EYE6, np.zeros((6, 0)))
            for b in blocks:
                b.setflags(write=False)
            self._pd_blocks = blocks
        return blocks

    def _rnea(self, q: F64, dq: F64, ddq: F64) -> F64:
        if q.ndim == 1:
            return self.dyn.rnea_unchecked(q, dq, ddq)
        tau = self._batch().rnea(q, dq, ddq)
        if self.dyn.has_friction:
            tau += self.dyn.friction_unchecked(dq)
        return tau


def _read_only(a: F64) -> F64:
    a.flags.writeable = False
    return a
