"""The thirteen controllers of the report (section 4), registered under stable ids.

>>> from ur5core import controllers
>>> controllers.names()[:3]
('pd', 'pd_gravity', 'pd_gravity_inexact')
>>> ctrl = controllers.make("pd_gravity", kp=300.0, kd=20.0)
>>> controllers.describe("pid").section
'4.1.5'

One module per family: :mod:`.regulation` (4.1), :mod:`.tracking` (4.2),
:mod:`.cartesian` (4.3); the base class and parameter declarations in :mod:`.base`.
``make(id, model=...)`` gives a controller its own dynamic model (the hats), which may differ
from the simulated plant's: that is how model errors enter.
"""

from __future__ import annotations

from typing import Any

from ..errors import UnknownNameError
from ..params import UR5Params
from .base import (
    CartesianTarget,
    Controller,
    ControllerInfo,
    ControllerParams,
    JointTarget,
    ParamInfo,
)
from .cartesian import Q0_CARTESIAN, IOFeedbackLinearization, TaskPD, TaskPJointD
from .regulation import (
    PD,
    PID,
    ILCBound,
    ILCGravity,
    PDGravity,
    PDGravityDesired,
    PDGravityInexact,
    ilc_bound,
)
from .tracking import FBLPD, FBLPID, FFWPD, FFWVariablePD

__all__ = [
    "FBLPD",
    "FBLPID",
    "FFWPD",
    "PD",
    "PID",
    "Q0_CARTESIAN",
    "CartesianTarget",
    "Controller",
    "ControllerInfo",
    "ControllerParams",
    "FFWVariablePD",
    "ILCBound",
    "ILCGravity",
    "IOFeedbackLinearization",
    "JointTarget",
    "PDGravity",
    "PDGravityDesired",
    "PDGravityInexact",
    "ParamInfo",
    "TaskPD",
    "TaskPJointD",
    "catalog",
    "describe",
    "ilc_bound",
    "make",
    "names",
]

_REGISTRY: dict[str, type[Controller]] = {
    cls.info.id: cls
    for cls in (
        PD,
        PDGravity,
        PDGravityInexact,
        PDGravityDesired,
        PID,
        ILCGravity,
        FFWPD,
        FFWVariablePD,
        FBLPD,
        FBLPID,
        TaskPJointD,
        TaskPD,
        IOFeedbackLinearization,
    )
}


def names() -> tuple[str, ...]:
    """The thirteen stable ids, in the report's order."""
    return tuple(_REGISTRY)


def _cls(controller_id: str) -> type[Controller]:
    try:
        return _REGISTRY[controller_id]
    except (KeyError, TypeError):
        raise UnknownNameError(
            f"unknown controller {controller_id!r}. Available: {list(_REGISTRY)}"
        ) from None


def describe(controller_id: str) -> ControllerInfo:
    """The machine-readable description of one controller."""
    return _cls(controller_id).info


def catalog() -> tuple[ControllerInfo, ...]:
    """Every controller's description, in the report's order."""
    return tuple(cls.info for cls in _REGISTRY.values())


def make(controller_id: str, *, model: UR5Params | None = None, **params: Any) -> Controller:
    """A configured controller.

    Args:
        controller_id: one of :func:`names`.
        model: the controller's own dynamic model (default ``UR5Params()``); may differ from
            the plant's (e.g. ``UR5Params().scaled(mass=0.9)``).
        **params: parameter values (see ``describe(controller_id).params``); the others take
            the report's defaults.

    Raises:
        UnknownNameError: unknown id (the message lists the valid ones).
        InvalidParameterError: unknown parameter name or a value of the wrong kind or range.
    """
    cls = _cls(controller_id)
    return cls(cls.Params.create(params), model=model)  # the constructor checks the model
