"""ur5core: a correct, fast, scriptable model of the Universal Robots UR5.

Kinematics (FK, all eight closed-form IK branches, Jacobian, singularities, trajectories),
dynamics (Pinocchio model built from :class:`UR5Params`), the linear-in-parameters regressor,
the thirteen controllers of the report and a stiff closed-loop simulator.

>>> import ur5core
>>> robot = ur5core.UR5()
>>> robot.fk([0, 0, 0, 0, 0, 0]).shape
(4, 4)

ur5core imports numpy, scipy and pinocchio only; never fastapi, viser or pydantic. On glibc
it keeps the heap between a run's stages (``ur5core._heap``; ``UR5_KEEP_HEAP=0`` does not).
"""

from __future__ import annotations

import importlib
from typing import Any

from . import _heap
from .errors import (
    InvalidParameterError,
    NonFiniteError,
    ShapeError,
    UnknownNameError,
    UR5Error,
)
from .params import UR5Params
from .robot import UR5

__version__ = "0.1.0"

_heap.keep_heap()

# Heavier submodules load on first use, so `import ur5core` stays cheap. The simulator
# is the package `simulation/` (no submodule is named `simulate`), so that the function
# `ur5core.simulate` is never shadowed by a submodule of the same name.
_LAZY_MODULES = {
    "kinematics",
    "ik",
    "collision",
    "singularity",
    "trajectory",
    "dynamics",
    "regressor",
    "identification",
    "controllers",
    "scenarios",
    "metrics",
    "simulation",
    "transforms",
}
_LAZY_ATTRS = {
    "simulate": ("ur5core.simulation", "simulate"),
    "Run": ("ur5core.simulation", "Run"),
    "RunStatus": ("ur5core.simulation", "RunStatus"),
    "SimOptions": ("ur5core.simulation", "SimOptions"),
}

__all__ = [
    "UR5",
    "InvalidParameterError",
    "NonFiniteError",
    "Run",
    "RunStatus",
    "ShapeError",
    "SimOptions",
    "UR5Error",
    "UR5Params",
    "UnknownNameError",
    "collision",
    "controllers",
    "dynamics",
    "identification",
    "ik",
    "kinematics",
    "metrics",
    "regressor",
    "scenarios",
    "simulate",
    "simulation",
    "singularity",
    "trajectory",
    "transforms",
]


def __getattr__(name: str) -> Any:
    if name in _LAZY_ATTRS:
        module, attr = _LAZY_ATTRS[name]
        value = getattr(importlib.import_module(module), attr)
        globals()[name] = value
        return value
    if name in _LAZY_MODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module 'ur5core' has no attribute {name!r}")
