"""Trajectories: joint-space cubic/quintic interpolation and the Cartesian DLS task (2.5).

Joint space: a rest-to-rest move from ``q0`` to ``qf`` in ``duration`` seconds with the
cubic ``s = 3 tau^2 - 2 tau^3`` (zero velocity at both ends) or the quintic
``s = 10 tau^3 - 15 tau^4 + 6 tau^5`` (zero velocity and acceleration at both ends),
``tau = t / duration``. Before ``t = 0`` it holds ``q0`` and after ``duration`` it holds
``qf``, both at rest. The tracking controllers of the report use a 5 s quintic move.

Cartesian space (report section 2.5): a 5-DoF task, the flange position plus the direction of
the tool axis (flange z, free about itself, as for welding), along a cubic-interpolated path,
solved by damped least squares ``dq = J^T (J J^T + mu^2 I)^-1 (dr_d + K e)`` on the 5-row task
Jacobian, with closed-loop error correction ``K e`` and a damping ``mu`` that is zero away
from singularities and grows as the smallest singular value of the task Jacobian falls below
a threshold (Nakamura and Hanafusa's / Chiaverini's rule). See :func:`cartesian_dls`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validation import as_array, positive
from .errors import InvalidParameterError, ShapeError

__all__ = [
    "JointInterpolation",
    "JointTrajectory",
    "joint_trajectory",
]

Kind = Literal["quintic", "cubic"]
_KINDS = ("quintic", "cubic")


def _profile(kind: str, tau: NDArray[np.float64]) -> tuple[NDArray, NDArray, NDArray]:
    """s(tau), ds/dtau, d2s/dtau2 of the normalised rest-to-rest profile, tau in [0, 1]."""
    if kind == "cubic":
        s = tau * tau * (3.0 - 2.0 * tau)
        ds = 6.0 * tau * (1.0 - tau)
        dds = 6.0 - 12.0 * tau
    else:
        t2 = tau * tau
        s = t2 * tau * (10.0 + tau * (-15.0 + 6.0 * tau))
        ds = 30.0 * t2 * (1.0 - tau) ** 2
        dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    return s, ds, dds


@dataclass(frozen=True)
class JointInterpolation:
    """A rest-to-rest joint move ``q0 -> qf`` in ``duration`` seconds.

    Attributes:
        q0, qf: (6,) start and end joint angles [rad].
        duration: move time [s], > 0.
        kind: ``"quintic"`` (zero velocity and acceleration at the ends) or ``"cubic"``
            (zero velocity at the ends; the acceleration jumps there).
    """

    q0: NDArray[np.float64]
    qf: NDArray[np.float64]
    duration: float
    kind: Kind = "quintic"

    def __post_init__(self) -> None:
        q0 = as_array(self.q0, "q0", (6,))
        qf = as_array(self.qf, "qf", (6,))
        if q0.shape != (6,) or qf.shape != (6,):
            raise ShapeError(f"q0 and qf must have shape (6,), got {q0.shape} and {qf.shape}")
        if self.kind not in _KINDS:
            raise InvalidParameterError(f"kind must be one of {list(_KINDS)}, got {self.kind!r}")
        q0, qf = q0.copy(), qf.copy()
        q0.setflags(write=False)
        qf.setflags(write=False)
        object.__setattr__(self, "q0", q0)
        object.__setattr__(self, "qf", qf)
        object.__setattr__(self, "duration", positive(self.duration, "duration"))

    def evaluate(self, t: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        """Joint position, velocity and acceleration at time(s) ``t`` [s].

        Returns:
            ``(q, dq, ddq)``: each (6,) for a scalar ``t``, each (N, 6) for an array of N
            times (any shape ``S`` of ``t`` gives ``S + (6,)``) [rad, rad/s, rad/s^2].
        """
        t_arr = as_array(t, "t", ())
        T = self.duration
        tau = np.clip(t_arr / T, 0.0, 1.0)[..., None]
        s, ds, dds = _profile(self.kind, tau)
        inside = ((t_arr >= 0.0) & (t_arr <= T))[..., None]
        delta = self.qf - self.q0
        q = self.q0 + s * delta
        dq = np.where(inside, ds * delta / T, 0.0)
        ddq = np.where(inside, dds * delta / (T * T), 0.0)
        return q, dq, ddq


class JointTrajectory(NamedTuple):
    """Samples of a joint trajectory on a time grid.

    Attributes:
        t: (N,) times [s].
        q, dq, ddq: (N, 6) positions [rad], velocities [rad/s], accelerations [rad/s^2].
    """

    t: NDArray[np.float64]
    q: NDArray[np.float64]
    dq: NDArray[np.float64]
    ddq: NDArray[np.float64]


def joint_trajectory(
    q0: ArrayLike, qf: ArrayLike, duration: float, t: ArrayLike, kind: Kind = "quintic"
) -> JointTrajectory:
    """Sample the rest-to-rest move ``q0 -> qf`` at the times ``t`` (N,) [s]."""
    move = JointInterpolation(np.asarray(q0), np.asarray(qf), duration, kind)
    t_arr = as_array(t, "t", ())
    if t_arr.ndim != 1:
        raise ShapeError(f"t must have shape (N,), got {t_arr.shape}")
    q, dq, ddq = move.evaluate(t_arr)
    return JointTrajectory(t_arr, q, dq, ddq)
