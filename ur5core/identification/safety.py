"""Collision-free excitations: the self and floor clearance of a Fourier trajectory.

A trajectory is checked at :data:`CHECK_SAMPLES` configurations per period with
:func:`ur5core.clearance.path_clearance` (every sample's distance certified, so the first
contact is exact on that grid). One that touches is shrunk about its offset ``q0``
(``q0 + s (q - q0)``, which keeps every position, speed and acceleration limit, all linear in
``s``): bisection on ``s`` keeps the largest scale found clear, ``s = 0`` (standing at ``q0``)
being clear whenever ``q0`` is.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..clearance import PathClearance, path_clearance
from ..collision import Environment, collision
from ..params import UR5Params
from ..regressor import _model
from .fourier import FourierTrajectory, basis, joint_columns

__all__ = ["CHECK_SAMPLES", "FloorConstraint", "clearance", "shrink_until_clear"]

F64 = NDArray[np.float64]

#: Least height above the mounting plane [m] of the origins of joints 3 (elbow) to 6 during
#: the design: the link hulls' radius (~0.06 m) and, for the wrist, the flange's 0.08 m
#: beyond joint 6 whichever way it points. The exact check follows the design.
FLOOR_HEIGHTS = {3: 0.08, 4: 0.16, 5: 0.16, 6: 0.16}

CHECK_SAMPLES = 500
"""Configurations per period at which a trajectory's clearance is checked (0.02 s apart for
a 10 s period: at the 3.15 rad/s joint limit, 0.063 rad between checks)."""


def clearance(
    params: UR5Params, traj: FourierTrajectory, environment: Environment | None = None
) -> PathClearance:
    """The trajectory's clearance over one period (self pairs, the floor, boxes)."""
    t = np.linspace(0.0, traj.period, CHECK_SAMPLES, endpoint=False)
    return path_clearance(params, traj.evaluate(t)[0], environment, t=t, tol=1e-3)


def shrink_until_clear(
    params: UR5Params,
    traj: FourierTrajectory,
    environment: Environment | None = None,
    *,
    steps: int = 8,
) -> FourierTrajectory | None:
    """``traj`` if it is clear, else its oscillation scaled down until it is (module
    docstring); None when ``q0`` itself collides."""
    if not clearance(params, traj, environment).colliding:
        return traj
    if bool(collision(params, traj.q0, environment).colliding):
        return None
    lo, hi = 0.0, 1.0
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        if clearance(params, _scaled(traj, mid), environment).colliding:
            hi = mid
        else:
            lo = mid
    return _scaled(traj, lo)


def _scaled(traj: FourierTrajectory, s: float) -> FourierTrajectory:
    return FourierTrajectory(traj.q0, traj.a * s, traj.b * s, traj.period)


class FloorConstraint:
    """The design's floor constraint ``z_j(q(t_k)) - floor_z - FLOOR_HEIGHTS[j] >= 0`` at the design
    samples, with its exact Jacobian in the Fourier coefficients (Pinocchio's joint
    Jacobians chained with the linear map from coefficients to q): SLSQP keeps the wrist
    off the floor while it optimizes, instead of a shrink afterwards costing excitation."""

    def __init__(self, params: UR5Params, t: F64, harmonics: int, period: float,
                 floor_z: float = 0.0) -> None:  # fmt: skip
        """``floor_z``: the floor's height in the base frame [m] (``Environment.floor_z``);
        the heights are kept above it."""
        self.model = pin.Model(_model(params).model)
        self.data = self.model.createData()
        self.t, self.h, self.period = t, harmonics, period
        self.Bq = basis(t, harmonics, period)[0]
        self.joints = list(FLOOR_HEIGHTS)
        self.heights = np.array([FLOOR_HEIGHTS[j] for j in self.joints]) + float(floor_z)
        self._x: F64 | None = None
        self._value: F64 = np.zeros(0)
        self._jac: F64 = np.zeros((0, 0))

    def _update(self, x: F64) -> None:
        if self._x is not None and np.array_equal(x, self._x):
            return
        q = FourierTrajectory.from_vector(x, self.period).evaluate(self.t)[0]
        n, m = q.shape[0], len(self.joints)
        value, dz = np.empty((n, m)), np.empty((n, m, 6))
        for k in range(n):
            pin.computeJointJacobians(self.model, self.data, q[k])
            for c, j in enumerate(self.joints):
                value[k, c] = self.data.oMi[j].translation[2]
                J = pin.getJointJacobian(self.model, self.data, j, pin.LOCAL_WORLD_ALIGNED)
                dz[k, c] = J[2]
        jac = np.zeros((n, m, x.size))
        for i in range(6):
            jac[:, :, joint_columns(i, self.h)] = dz[:, :, i, None] * self.Bq[:, None, :]
        self._x, self._value = x.copy(), (value - self.heights).ravel()
        self._jac = jac.reshape(n * m, x.size)

    def fun(self, x: F64) -> F64:
        """(N 4,) heights above the bounds [m] (>= 0 where the constraint holds)."""
        self._update(x)
        return self._value

    def jac(self, x: F64) -> F64:
        """(N 4, n_x) their derivatives in the design variables."""
        self._update(x)
        return self._jac
