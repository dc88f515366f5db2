"""What a controller follows: joint and Cartesian targets, and the checks of user references.

:meth:`Controller.resolve_reference <ur5core.controllers.base.Controller.resolve_reference>`
turns the parameters' target, or the reference a run gives, into a :class:`JointTarget` (a
set-point or a trajectory, evaluated in the simulator's hot loop) or a
:class:`CartesianTarget`. The checks here give a clear :class:`~ur5core.errors.UR5Error` for
a reference of the wrong shape, kind or range.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._validation import as_vector
from ..errors import InvalidParameterError, NonFiniteError, ShapeError, UR5Error
from ..trajectory import JointInterpolation, profile

__all__ = [
    "PD_REPORT",
    "P_BOUND",
    "QD_REPORT",
    "CartesianTarget",
    "JointTarget",
    "cartesian_reference",
    "check_cartesian_target",
    "check_trajectory",
    "joint_vector",
]

F64 = NDArray[np.float64]
Sample = tuple[F64, F64, F64]

#: The report's regulation target (section 4.1.1) [rad].
QD_REPORT = (math.pi / 4, math.pi / 2, math.pi / 8, math.pi / 3, math.pi / 4, math.pi / 5)
#: The report's Cartesian target (section 4.3) [m], base frame.
PD_REPORT = (0.1, 0.2, 0.3)
#: Every coordinate of a Cartesian set-point lies in [-P_BOUND, P_BOUND] [m] (the range of
#: the parameter ``p_d``).
P_BOUND = 2.0


def _scalar_move(move: JointInterpolation, zero: F64) -> Callable[[float], Sample]:
    """``move`` evaluated on a float time with its profile on floats (the hot loop's path).

    The start, the increment and the end are taken once; every call is a few array ops.
    """
    q0 = np.array(move.q0)
    delta = np.array(move.qf) - q0
    T = float(move.duration)
    kind = move.kind
    qf = q0 + delta

    def at(t: float) -> Sample:
        if t <= 0.0:
            return q0, zero, zero
        if t >= T:
            return qf, zero, zero
        s, ds, dds = profile(kind, t / T)
        return q0 + s * delta, (ds / T) * delta, (dds / (T * T)) * delta

    return at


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
        self._fast: Callable[[float], Sample] | None = None
        self._last_t = math.nan
        self._last: Sample = (self._zero, self._zero, self._zero)
        if isinstance(trajectory, JointInterpolation):
            self._fast = _scalar_move(trajectory, self._zero)

    def at(self, t: float) -> Sample:
        """(qd, dqd, ddqd), each (6,), at scalar time ``t`` [s] (hot path; the arrays are
        shared, not to be written to).

        The last time's sample is kept: a stiff solver evaluates the loop several times at
        one time (its Newton iterations, the torque and the Jacobian).
        """
        if self.qd_const is not None:
            return self.qd_const, self._zero, self._zero
        if self._fast is not None:
            if t != self._last_t:
                self._last = self._fast(t)
                self._last_t = t
            return self._last
        q, dq, ddq = self.trajectory.evaluate(t)
        return (
            np.asarray(q, dtype=np.float64),
            np.asarray(dq, dtype=np.float64),
            np.asarray(ddq, dtype=np.float64),
        )

    def sample(self, t: F64) -> Sample:
        """(qd, dqd, ddqd), each (N, 6), on the time grid ``t`` (N,)."""
        n = t.shape[0]
        if self.qd_const is not None:
            return np.tile(self.qd_const, (n, 1)), np.zeros((n, 6)), np.zeros((n, 6))
        try:
            q, dq, ddq = self.trajectory.evaluate(t)
            return (  # copies: the run's arrays are not the trajectory's own
                np.array(q, dtype=np.float64).reshape(n, 6),
                np.array(dq, dtype=np.float64).reshape(n, 6),
                np.array(ddq, dtype=np.float64).reshape(n, 6),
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


def check_trajectory(traj: Any) -> None:
    """A reference's ``evaluate(t)`` must give three finite (6,) vectors (checked at t = 0).

    Raises:
        InvalidParameterError: ``evaluate`` fails; ShapeError: it returns anything but three
            (6,) vectors; NonFiniteError: they hold NaN or inf.
    """
    try:
        out = traj.evaluate(0.0)
        arrays = [np.asarray(x, dtype=np.float64) for x in out]
    except UR5Error:
        raise
    except Exception as exc:  # a user object: any failure is a bad reference
        raise InvalidParameterError(
            f"reference.evaluate(t) must return (qd, dqd, ddqd), each (6,): {exc}"
        ) from None
    if len(arrays) != 3 or any(a.shape != (6,) for a in arrays):
        raise ShapeError(
            "reference.evaluate(t) must return (qd, dqd, ddqd), each of shape (6,), got "
            f"{[a.shape for a in arrays]}"
        )
    if not all(np.all(np.isfinite(a)) for a in arrays):
        raise NonFiniteError("reference.evaluate(0) returned NaN or inf")


def cartesian_reference(reference: Any) -> tuple[F64, F64 | None]:
    """``(p_d (3,) [m], R_d (3, 3) or None)`` from a run's reference: a
    :class:`CartesianTarget`, a position (3,) or a flange pose ``T_base_flange`` (4, 4).

    Only the shape and finiteness are checked here; :func:`check_cartesian_target` checks
    the values.
    """
    if isinstance(reference, CartesianTarget):
        return reference.p_d, reference.R_d
    try:
        a = np.array(reference, dtype=np.float64)
    except (TypeError, ValueError):
        raise ShapeError(
            f"a Cartesian reference is p_d (3,) or T_d (4, 4), got {reference!r}"
        ) from None
    if not np.all(np.isfinite(a)):
        raise NonFiniteError("the Cartesian reference must be finite")
    if a.shape == (3,):
        return a.copy(), None
    if a.shape == (4, 4):
        return a[:3, 3].copy(), a[:3, :3].copy()
    raise ShapeError(f"a Cartesian reference is p_d (3,) or T_d (4, 4), got shape {a.shape}")


def check_cartesian_target(p_d: Any, R_d: Any) -> tuple[F64, F64 | None]:
    """A finite (3,) ``p_d`` [m] within :data:`P_BOUND` and a rotation ``R_d`` (3, 3) or None.

    Raises:
        ShapeError, NonFiniteError: wrong shapes, NaN or inf.
        InvalidParameterError: ``p_d`` out of range, ``R_d`` not a rotation (to 1e-6).
    """
    try:
        p = np.array(p_d, dtype=np.float64)
        R = None if R_d is None else np.array(R_d, dtype=np.float64)
    except (TypeError, ValueError):
        raise ShapeError("a Cartesian target is p_d (3,) [m] and R_d (3, 3) or None") from None
    if p.shape != (3,) or (R is not None and R.shape != (3, 3)):
        raise ShapeError(
            f"a Cartesian target is p_d (3,) and R_d (3, 3) or None, got {p.shape} and "
            f"{None if R is None else R.shape}"
        )
    if not np.all(np.isfinite(p)) or (R is not None and not np.all(np.isfinite(R))):
        raise NonFiniteError("the Cartesian reference must be finite")
    if np.any(np.abs(p) > P_BOUND):
        raise InvalidParameterError(
            f"the Cartesian reference p_d must lie in [-{P_BOUND:g}, {P_BOUND:g}] m, got "
            f"{p.tolist()}"
        )
    if R is not None and (np.max(np.abs(R.T @ R - np.eye(3))) > 1e-6 or np.linalg.det(R) < 0.0):
        raise InvalidParameterError("the reference orientation must be a rotation matrix")
    return p, R
