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

import math
from dataclasses import dataclass
from typing import Literal, NamedTuple, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validation import as_array, as_vector, positive
from .errors import InvalidParameterError, ShapeError
from .kinematics import _position_jacobian, fk
from .params import UR5Params

__all__ = [
    "CartesianDLSResult",
    "JointInterpolation",
    "JointTrajectory",
    "cartesian_dls",
    "joint_trajectory",
]

Kind = Literal["quintic", "cubic"]
_KINDS = ("quintic", "cubic")

_Tau = TypeVar("_Tau", float, NDArray[np.float64])


def _profile(kind: str, tau: _Tau) -> tuple[_Tau, _Tau, _Tau]:
    """s(tau), ds/dtau, d2s/dtau2 of the normalised rest-to-rest profile, tau in [0, 1].

    Plain arithmetic: a float ``tau`` works too (the simulator's hot loop uses that).
    """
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
        q0 = as_vector(self.q0, "q0", 6)
        qf = as_vector(self.qf, "qf", 6)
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
        T = self.duration
        if isinstance(t, float | int) and math.isfinite(t):  # scalar fast path
            zero = np.zeros(6)
            if t <= 0.0:
                return self.q0.copy(), zero, zero.copy()
            if t >= T:
                return self.qf.copy(), zero, zero.copy()
            s, ds, dds = _profile(self.kind, t / T)
            d = self.qf - self.q0
            return self.q0 + s * d, (ds / T) * d, (dds / (T * T)) * d
        t_arr = as_array(t, "t", ())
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


# -- Cartesian 5-DoF task with damped least squares (report section 2.5) ---------------------

#: Upper bound on the number of integration steps of one :func:`cartesian_dls` call.
MAX_STEPS = 200_000


@dataclass(frozen=True)
class CartesianDLSResult:
    """Samples of a :func:`cartesian_dls` run on its uniform grid (N samples).

    Attributes:
        t: (N,) times [s].
        q, dq: (N, 6) joint positions [rad] and the commanded velocities [rad/s].
        position, axis: (N, 3) flange position [m] and tool axis (flange z, unit) reached.
        position_desired, axis_desired: (N, 3) the cubic-interpolated path.
        position_error: (N,) ``|p_d - p|`` [m].
        axis_error: (N,) angle between the tool axis and the desired one [rad].
        task_error: (N,) ``sqrt(position_error^2 + axis_error^2)`` (metres and radians
            combined, as the 5-vector the DLS works on).
        manipulability: (N,) ``sqrt(det(J5 J5^T))`` of the 5-row task Jacobian.
        sigma_min: (N,) smallest singular value of the task Jacobian.
        damping: (N,) the damping ``mu`` used at each step (0 away from singularities).
    """

    t: NDArray[np.float64]
    q: NDArray[np.float64]
    dq: NDArray[np.float64]
    position: NDArray[np.float64]
    axis: NDArray[np.float64]
    position_desired: NDArray[np.float64]
    axis_desired: NDArray[np.float64]
    position_error: NDArray[np.float64]
    axis_error: NDArray[np.float64]
    task_error: NDArray[np.float64]
    manipulability: NDArray[np.float64]
    sigma_min: NDArray[np.float64]
    damping: NDArray[np.float64]

    @property
    def final_error(self) -> float:
        """Task error at the last sample."""
        return float(self.task_error[-1])


def _unit(v: ArrayLike, name: str) -> NDArray[np.float64]:
    a = as_vector(v, name, 3)
    n = float(np.linalg.norm(a))
    if n < 1e-9:
        raise InvalidParameterError(f"{name} must be a non-zero direction, got {a.tolist()}")
    return a / n


def _cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Cross product of two 3-vectors (``np.cross`` costs ~10x more for one pair)."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def _perpendicular(z: NDArray[np.float64]) -> NDArray[np.float64]:
    """A unit vector perpendicular to the unit vector z."""
    e = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e = e - (e @ z) * z
    return e / np.linalg.norm(e)


def cartesian_dls(
    params: UR5Params,
    q0: ArrayLike,
    p_goal: ArrayLike,
    axis_goal: ArrayLike | None = None,
    *,
    duration: float = 5.0,
    hold: float = 1.0,
    dt: float = 1e-3,
    gain: float = 20.0,
    sigma_threshold: float = 0.05,
    damping_max: float = 0.05,
) -> CartesianDLSResult:
    """A 5-DoF Cartesian move (position plus tool-axis direction) by damped least squares.

    The task is the flange position and the direction of its z axis (the tool axis), free
    about that axis, as for welding (section 2.5). The desired path is the cubic
    ``s = 3 tau^2 - 2 tau^3`` (``tau = t / duration``) from the start pose to the goal: a
    straight line for the position and a rotation of the axis about ``z0 x z_goal``. It is
    then held for ``hold`` seconds. Each step commands

        dq = J5^T (J5 J5^T + mu^2 I)^-1 (dr_d + gain * e),

    with ``J5`` the rows of the geometric Jacobian for the linear velocity and for the two
    angular-velocity components perpendicular to the current tool axis, ``dr_d`` the path's
    velocity and ``e`` the position error and ``z x z_d`` (closed-loop correction), and
    integrates ``q`` with explicit Euler steps of ``dt`` (the closed loop removes the drift).
    The damping grows only near singularities (Nakamura and Hanafusa 1986; Chiaverini 1997):
    ``mu^2 = damping_max^2 (1 - (sigma_min / sigma_threshold)^2)`` when the smallest singular
    value of ``J5`` is below ``sigma_threshold``, else 0. Since joint 6 turns about the tool
    axis, ``det J`` equals the 5x5 minor of ``J5`` and the task is singular exactly where the
    arm is (shoulder, elbow, wrist): the damping keeps ``dq`` bounded there at the price of a
    transient task error that the correction term removes afterwards.

    Args:
        params: the arm.
        q0: (6,) start configuration [rad].
        p_goal: (3,) goal flange position in the base frame [m].
        axis_goal: (3,) goal tool-axis direction (normalised here); None keeps the start's.
        duration: length of the path [s] (> 0).
        hold: time the goal is held after the path [s] (>= 0).
        dt: integration and output step [s].
        gain: closed-loop error gain [1/s] (>= 0, with ``gain * dt < 1``).
        sigma_threshold: singular value below which damping starts (> 0).
        damping_max: damping at an exact singularity (>= 0).

    Returns:
        :class:`CartesianDLSResult` on the grid ``0, dt, ..., duration + hold``.
    """
    q = as_vector(q0, "q0", 6)
    p_goal_a = as_vector(p_goal, "p_goal", 3)
    T_len = positive(duration, "duration")
    hold = positive(hold, "hold", allow_zero=True)
    dt = positive(dt, "dt")
    gain = positive(gain, "gain", allow_zero=True)
    eps = positive(sigma_threshold, "sigma_threshold")
    mu_max = positive(damping_max, "damping_max", allow_zero=True)
    if gain * dt >= 1.0:
        raise InvalidParameterError(
            f"gain * dt must be below 1 (explicit Euler on the closed loop), got {gain * dt:g}"
        )
    n_steps = int(round((T_len + hold) / dt))
    if n_steps < 1 or n_steps > MAX_STEPS:
        raise InvalidParameterError(
            f"(duration + hold) / dt must give 1..{MAX_STEPS} steps, got {n_steps}"
        )

    T0 = fk(params, q)
    p0, z0 = T0[:3, 3].copy(), T0[:3, 2].copy()
    zf = z0 if axis_goal is None else _unit(axis_goal, "axis_goal")
    cross = np.cross(z0, zf)
    theta = math.atan2(float(np.linalg.norm(cross)), float(z0 @ zf))
    if np.linalg.norm(cross) < 1e-9:  # same or opposite directions: any perpendicular axis
        n_rot = _perpendicular(z0)
    else:
        n_rot = cross / np.linalg.norm(cross)
    m_rot = np.cross(n_rot, z0)  # z_d(phi) = cos(phi) z0 + sin(phi) m_rot
    dp = p_goal_a - p0

    n = n_steps + 1
    t = np.arange(n, dtype=np.float64) * dt
    out_q = np.empty((n, 6))
    out_dq = np.empty((n, 6))
    pos = np.empty((n, 3))
    axis = np.empty((n, 3))
    pos_d = np.empty((n, 3))
    axis_d = np.empty((n, 3))
    manip = np.empty(n)
    smin = np.empty(n)
    mu_out = np.empty(n)
    for k in range(n):
        s, ds_dtau, _ = _profile("cubic", min(t[k] / T_len, 1.0))
        ds = ds_dtau / T_len if t[k] < T_len else 0.0
        phi = s * theta
        zd = math.cos(phi) * z0 + math.sin(phi) * m_rot
        pd = p0 + s * dp
        p, J = _position_jacobian(params, q)
        Jv, Jw = J[:3], J[3:]
        z = Jw[:, 5]
        e1 = _perpendicular(z)
        e2 = _cross(z, e1)
        J5 = np.vstack([Jv, e1 @ Jw, e2 @ Jw])
        w = ds * theta * n_rot + gain * _cross(z, zd)
        u = np.concatenate([ds * dp + gain * (pd - p), [e1 @ w, e2 @ w]])
        lam, V = np.linalg.eigh(J5 @ J5.T)
        lam = np.maximum(lam, 0.0)
        sigma = math.sqrt(lam[0])
        mu2 = mu_max * mu_max * (1.0 - (sigma / eps) ** 2) if sigma < eps else 0.0
        # (J5 J5^T + mu^2 I)^-1 through the eigen-decomposition; a zero direction stays zero.
        den = lam + mu2
        inv = np.divide(1.0, den, out=np.zeros(5), where=den > 1e-300)
        dq = J5.T @ (V @ (inv * (V.T @ u)))
        out_q[k], out_dq[k] = q, dq
        pos[k], axis[k], pos_d[k], axis_d[k] = p, z, pd, zd
        manip[k] = math.sqrt(float(np.prod(lam)))
        smin[k] = sigma
        mu_out[k] = math.sqrt(mu2)
        q = q + dt * dq
    e_pos = np.linalg.norm(pos_d - pos, axis=1)
    e_axis = np.arctan2(
        np.linalg.norm(np.cross(axis, axis_d), axis=1), np.einsum("ij,ij->i", axis, axis_d)
    )
    return CartesianDLSResult(
        t=t,
        q=out_q,
        dq=out_dq,
        position=pos,
        axis=axis,
        position_desired=pos_d,
        axis_desired=axis_d,
        position_error=e_pos,
        axis_error=e_axis,
        task_error=np.sqrt(e_pos**2 + e_axis**2),
        manipulability=manip,
        sigma_min=smin,
        damping=mu_out,
    )
