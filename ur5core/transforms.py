"""Rotations, quaternions and poses: the one conversion between them in UR5 Studio.

Conventions (the same as viser's, so the scene passes values through unchanged):

* A pose ``T_a_b`` of shape (..., 4, 4) is the pose of frame b in frame a, a homogeneous
  transform: ``p_a = T_a_b @ [p_b; 1]``; its rotation part is ``R_a_b`` (..., 3, 3) and its
  translation the origin of b in a [m].
* Quaternions are ordered **w, x, y, z** (scalar first), shape (..., 4). Results are unit
  quaternions with ``w >= 0`` (q and -q are the same rotation; one of them is returned).

Every function broadcasts over leading (batch) axes, like the rest of :mod:`ur5core`. Bad
input (wrong shape, NaN or inf, a matrix that is not a rotation, a zero quaternion) raises
a :class:`~ur5core.errors.UR5Error`.

>>> import numpy as np
>>> from ur5core.transforms import quaternion_wxyz, rotation_matrix
>>> quaternion_wxyz(np.eye(4)).tolist()
[1.0, 0.0, 0.0, 0.0]
>>> np.allclose(rotation_matrix([0.0, 0.0, 0.0, 1.0]), np.diag([-1.0, -1.0, 1.0]))
True
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from ._validation import as_array
from .errors import InvalidParameterError, ShapeError

__all__ = [
    "COS_SIN_MIN",
    "QUATERNION_MIN_NORM",
    "ROTATION_TOL",
    "cos_sin",
    "cross_columns",
    "dot_columns",
    "pose_from_position_quaternion",
    "quaternion_wxyz",
    "rotation_log_unchecked",
    "rotation_matrix",
]

#: A rotation matrix must be orthonormal and right-handed to this tolerance (as IK's poses).
ROTATION_TOL = 1e-6
#: Quaternions are normalized; below this norm there is no direction to normalize.
QUATERNION_MIN_NORM = 1e-9
#: Pinocchio's log3 uses its series where ``tr R > 3 - prec`` (near 0) and its singular form
#: where ``cos theta < -1 + prec`` (near pi), ``prec`` =
#: ``TaylorSeriesExpansion<double>::precision<2>()`` = eps^(1/3).
_EPS64 = float(np.finfo(np.float64).eps)
_LOG3_PREC = _EPS64 ** (1.0 / 3.0)


def _rotation_part(M: ArrayLike, name: str) -> NDArray[np.float64]:
    """The (..., 3, 3) rotation part of rotations (..., 3, 3) or poses (..., 4, 4)."""
    try:
        shape: tuple[int, ...] | str = np.shape(M)
    except ValueError:  # ragged nested lists
        shape = "a ragged sequence"
    tail = (4, 4) if isinstance(shape, tuple) and shape[-2:] == (4, 4) else (3, 3)
    try:
        a = as_array(M, name, tail)
    except ShapeError:
        raise ShapeError(
            f"{name} must have shape (..., 3, 3) (rotations) or (..., 4, 4) (poses), got {shape}"
        ) from None
    R = a[..., :3, :3]
    # Orthonormal (R^T R = I) and right-handed (third column = first x second).
    gram = np.einsum("...ji,...jk->...ik", R, R) - np.eye(3)
    hand = np.cross(R[..., :, 0], R[..., :, 1]) - R[..., :, 2]
    err = np.maximum(np.abs(gram).max(axis=(-2, -1)), np.abs(hand).max(axis=-1))
    bad = int(np.count_nonzero(~(err <= ROTATION_TOL)))
    if bad:
        raise InvalidParameterError(
            f"{name}: {bad} of {err.size} matrices are not rotations (orthonormal and "
            f"right-handed to {ROTATION_TOL:g})"
        )
    return R


def quaternion_wxyz(M: ArrayLike) -> NDArray[np.float64]:
    """The orientation of rotations ``R_a_b`` (..., 3, 3) or poses ``T_a_b`` (..., 4, 4)
    as unit quaternions (..., 4), order w, x, y, z, with ``w >= 0``.

    Raises:
        ShapeError: ``M`` is neither (..., 3, 3) nor (..., 4, 4).
        NonFiniteError: an entry is NaN or inf.
        InvalidParameterError: a rotation part is not a rotation (see :data:`ROTATION_TOL`).
    """
    R = _rotation_part(M, "R/T")
    if R.ndim == 2:  # one rotation: Pinocchio's Eigen conversion (~1 us; scipy's ~60 us)
        x, y, z, w = pin.Quaternion(np.ascontiguousarray(R)).normalized().coeffs()
        one = np.array([w, x, y, z])
        return one if w >= 0 else -one
    quat = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_quat(scalar_first=True)
    quat *= np.where(quat[:, :1] < 0, -1.0, 1.0)
    return quat.reshape(R.shape[:-2] + (4,))


def _unit_quaternion(quaternion_wxyz: ArrayLike) -> NDArray[np.float64]:
    quat = as_array(quaternion_wxyz, "quaternion_wxyz", (4,))
    norm = np.linalg.norm(quat, axis=-1, keepdims=True)
    if np.any(norm < QUATERNION_MIN_NORM):
        raise InvalidParameterError(
            f"quaternion_wxyz must not be zero (norm at least {QUATERNION_MIN_NORM:g})"
        )
    return quat / norm


def rotation_matrix(quaternion_wxyz: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrices (..., 3, 3) of quaternions (..., 4), order w, x, y, z.

    The quaternions need not be unit: they are normalized (a zero one is an
    :class:`~ur5core.errors.InvalidParameterError`).
    """
    w, x, y, z = np.moveaxis(_unit_quaternion(quaternion_wxyz), -1, 0)
    # The textbook unit-quaternion matrix, written out: broadcasts over any batch shape.
    rows = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def pose_from_position_quaternion(
    position: ArrayLike, quaternion_wxyz: ArrayLike
) -> NDArray[np.float64]:
    """Poses ``T_a_b`` (..., 4, 4) from the origin of b in a (..., 3) [m] and the orientation
    of b in a (..., 4) (w, x, y, z; normalized). The two batch shapes broadcast."""
    p = as_array(position, "position", (3,))
    R = rotation_matrix(quaternion_wxyz)
    try:
        batch = np.broadcast_shapes(p.shape[:-1], R.shape[:-2])
    except ValueError:
        raise ShapeError(
            f"batch shapes do not broadcast: position{p.shape}, quaternion_wxyz{R.shape[:-2]}"
        ) from None
    T = np.zeros((*batch, 4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = p
    T[..., 3, 3] = 1.0
    return T


def rotation_log_unchecked(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation vectors ``theta * axis`` (..., 3) of rotations ``R`` (..., 3, 3): ``pin.log3``
    over a batch, ``R`` trusted (no validation: the batched io_fbl law's hot path).

    Pinocchio's own steps, vectorized: the columns renormalized (x and y unit, z = x cross y,
    x = y cross z); ``a = (R_21 - R_12, R_02 - R_20, R_10 - R_01) / 2``; the result ``t a``
    with ``t = theta / sin theta``, ``theta = acos((tr R - 1) / 2)`` (near ``theta = 0``:
    ``theta = sqrt(3 - tr R)`` and the series ``t = 1 + |a|^2 / 6 + 3 |a|^4 / 40``). The
    rows within its ``precision`` of ``theta = pi`` (its singular form) call ``pin.log3``.
    """
    batch = R.shape[:-2]
    R = R.reshape(-1, 3, 3)
    x, y = R[:, :, 0], R[:, :, 1]
    x = x / np.sqrt(x[:, 0] * x[:, 0] + x[:, 1] * x[:, 1] + x[:, 2] * x[:, 2])[:, None]
    y = y / np.sqrt(y[:, 0] * y[:, 0] + y[:, 1] * y[:, 1] + y[:, 2] * y[:, 2])[:, None]
    z = cross_columns(x.T, y.T).T  # rows (n, 3) as the (3, n) columns it takes
    x = cross_columns(y.T, z.T).T
    tr = x[:, 0] + y[:, 1] + z[:, 2]
    cos = (tr - 1.0) / 2.0
    prec = _LOG3_PREC
    a = np.empty((R.shape[0], 3))
    a[:, 0] = 0.5 * (y[:, 2] - z[:, 1])
    a[:, 1] = 0.5 * (z[:, 0] - x[:, 2])
    a[:, 2] = 0.5 * (x[:, 1] - y[:, 0])
    with np.errstate(invalid="ignore", divide="ignore"):
        expansion = np.sqrt(2.0 * (1.0 - cos) + _EPS64 * _EPS64)
        theta = np.where(tr <= 3.0 - prec, np.arccos(cos), expansion)
        n2 = a[:, 0] * a[:, 0] + a[:, 1] * a[:, 1] + a[:, 2] * a[:, 2]
        t = np.where(theta >= prec, theta / np.sin(theta), 1.0 + n2 / 6.0 + n2 * n2 * 3.0 / 40.0)
    out = t[:, None] * a
    for k in np.flatnonzero(~(cos >= -1.0 + prec)):
        out[k] = pin.log3(R[k])
    return out.reshape(batch + (3,))


#: Below this many values :func:`cos_sin` calls ``np.cos`` and ``np.sin`` (its five numpy
#: calls cost more than those two on a few values).
COS_SIN_MIN = 64


def cos_sin(x: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(cos x, sin x)`` elementwise from the half-angle tangent ``t = tan(x / 2)``:
    ``cos x = (1 - t^2) / (1 + t^2)``, ``sin x = 2 t / (1 + t^2)``.

    One transcendental function instead of two, and numpy vectorizes float64 ``tan`` with
    AVX-512 where its float64 ``cos`` and ``sin`` are scalar: (6, 5001) values in 60 us against
    555 us for ``np.cos`` and ``np.sin`` (the batched kinematics, RNEA and flange positions of
    the output grid). Within 2.3e-16 (absolute) of ``np.cos`` and ``np.sin``, about the
    rounding of the angle itself; ``x = 0`` gives ``(1, 0)`` exactly and ``x = pi`` gives
    ``np.sin(pi)``. The accuracy is absolute, not relative: near ``cos x = 0`` the cosine is
    within 2.3e-16 but not to its last digit (``x = pi / 2`` gives 1.1e-16 where ``np.cos``
    gives 6.1e-17), which is what kinematics and dynamics need. (``|tan(x / 2)|`` stays below
    about 1e19 for every double ``x``: ``t^2`` does not overflow.) Fewer than
    :data:`COS_SIN_MIN` values take ``np.cos`` and ``np.sin``, so a batch and its rows one by
    one may differ in the last bit.
    """
    if x.size < COS_SIN_MIN:
        return np.cos(x), np.sin(x)
    t = np.tan(0.5 * x)
    t2 = t * t
    d = 1.0 / (1.0 + t2)
    return (1.0 - t2) * d, 2.0 * t * d


def cross_columns(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """``a x b`` over axis -2 of (..., 3, N) arrays (one contiguous row per component, the
    layout of the batched kinematics and RNEA); ``a`` or ``b`` may broadcast, e.g. (3, 1)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    a0, a1, a2 = a[..., 0, :], a[..., 1, :], a[..., 2, :]
    b0, b1, b2 = b[..., 0, :], b[..., 1, :], b[..., 2, :]
    out[..., 0, :] = a1 * b2 - a2 * b1
    out[..., 1, :] = a2 * b0 - a0 * b2
    out[..., 2, :] = a0 * b1 - a1 * b0
    return out


def dot_columns(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """``a . b`` over axis -2 of (..., 3, N) arrays (the layout of :func:`cross_columns`); ``a``
    or ``b`` may broadcast."""
    out: NDArray[np.float64] = (
        a[..., 0, :] * b[..., 0, :] + a[..., 1, :] * b[..., 1, :] + a[..., 2, :] * b[..., 2, :]
    )
    return out
