"""Array <-> JSON conversions shared by the routers (no numerics beyond representation)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation


def quaternion_wxyz(T: NDArray[np.float64]) -> NDArray[np.float64]:
    """(..., 4, 4) poses -> (..., 4) unit quaternions w, x, y, z with w >= 0."""
    R = T[..., :3, :3]
    if R.ndim == 2:  # one pose: Pinocchio's Eigen conversion (about 1 us; scipy's is 60 us)
        x, y, z, w = pin.Quaternion(np.ascontiguousarray(R)).normalized().coeffs()
        quat1 = np.array([w, x, y, z])
        return quat1 if w >= 0 else -quat1
    quat = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_quat(scalar_first=True)
    quat *= np.where(quat[:, :1] < 0, -1.0, 1.0)
    return quat.reshape(R.shape[:-2] + (4,))


def pose_from_position_quaternion(
    position: list[float], quaternion_wxyz: list[float]
) -> NDArray[np.float64]:
    """4x4 ``T`` from a position [m] and a (not necessarily unit) quaternion w, x, y, z."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(quaternion_wxyz, scalar_first=True).as_matrix()
    T[:3, 3] = position
    return T
