"""Forward kinematics, DH frames and the geometric Jacobian (report section 2.1, 2.3).

Convention: ``T_a_b`` is the pose of frame b in frame a, ``p_a = T_a_b @ p_b``. The base frame
is DH frame 0 (z up along joint 1); the flange is DH frame 6. Every function broadcasts over
the leading axes of ``q``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validation import as_joints
from .params import UR5Params

__all__ = ["dh_transforms", "fk", "frames", "jacobian"]


def dh_transforms(params: UR5Params, q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Link transforms ``T_{i-1,i} = Rz(theta) Tz(d) Tx(a) Rx(alpha)``, (..., 6, 4, 4).

    ``q`` is trusted here (already validated); this is the hot path.
    """
    theta = q + params.theta_offset
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(params.alpha), np.sin(params.alpha)
    A = np.zeros(q.shape + (4, 4))
    A[..., 0, 0] = ct
    A[..., 0, 1] = -st * ca
    A[..., 0, 2] = st * sa
    A[..., 0, 3] = params.a * ct
    A[..., 1, 0] = st
    A[..., 1, 1] = ct * ca
    A[..., 1, 2] = -ct * sa
    A[..., 1, 3] = params.a * st
    A[..., 2, 1] = sa
    A[..., 2, 2] = ca
    A[..., 2, 3] = params.d
    A[..., 3, 3] = 1.0
    return A


def frames(params: UR5Params, q: ArrayLike) -> NDArray[np.float64]:
    """Poses ``T_base_i`` of DH frames 0..6, shape (..., 7, 4, 4).

    Args:
        q: (..., 6) joint angles [rad].
    """
    q = as_joints(q)
    A = dh_transforms(params, q)
    out = np.empty(q.shape[:-1] + (7, 4, 4))
    out[..., 0, :, :] = np.eye(4)
    for i in range(6):
        out[..., i + 1, :, :] = out[..., i, :, :] @ A[..., i, :, :]
    return out


def fk(params: UR5Params, q: ArrayLike) -> NDArray[np.float64]:
    """Flange pose ``T_base_flange``, shape (..., 4, 4).

    Args:
        q: (..., 6) joint angles [rad].
    """
    q = as_joints(q)
    A = dh_transforms(params, q)
    T = A[..., 0, :, :]
    for i in range(1, 6):
        T = T @ A[..., i, :, :]
    return T


def jacobian(params: UR5Params, q: ArrayLike) -> NDArray[np.float64]:
    """Geometric Jacobian of the flange, shape (..., 6, 6), base frame.

    Rows ``[v; w]``: linear velocity of the flange origin, then angular velocity, so that
    ``[v; w] = J @ dq``. Column i is ``[z_{i-1} x (o_6 - o_{i-1}); z_{i-1}]`` (section 2.3).
    """
    F = frames(params, q)
    z = F[..., :6, :3, 2]
    o = F[..., :6, :3, 3]
    o_e = F[..., 6:7, :3, 3]
    J = np.empty(F.shape[:-3] + (6, 6))
    J[..., :3, :] = np.swapaxes(np.cross(z, o_e - o), -1, -2)
    J[..., 3:, :] = np.swapaxes(z, -1, -2)
    return J
