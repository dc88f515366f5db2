"""Input checks shared by the public functions (public boundaries only)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InvalidParameterError, NonFiniteError, ShapeError


def all_finite(a: NDArray[np.float64]) -> bool:
    """Whether every entry of ``a`` is finite, at the cost of one sum when they are (a sum of
    finite values is finite unless it overflows: then the entry-wise test). The sum of huge
    values may warn of an overflow: the simulator's callers run under ``np.errstate``."""
    return math.isfinite(float(a.sum())) or bool(np.isfinite(a).all())


def as_array(
    x: ArrayLike, name: str, tail: Sequence[int], *, finite: bool = True
) -> NDArray[np.float64]:
    """``x`` as a float64 array whose trailing axes are ``tail``; leading axes are a batch.

    Raises:
        ShapeError: the trailing axes are not ``tail``.
        NonFiniteError: ``finite`` and some entry is NaN or inf.
    """
    want = f"a real numeric array of shape (..., {', '.join(map(str, tail))})"
    try:
        raw = x if isinstance(x, np.ndarray) else np.asarray(x)
        # numpy alone would drop imaginary parts (with only a warning), turn None into NaN and
        # parse strings: each is refused here.
        kind = raw.dtype.kind
        if kind == "c":
            raise ShapeError(f"{name} must be {want}, got complex numbers")
        if kind == "O" and any(v is None for v in raw.flat):
            raise ShapeError(f"{name} must be {want}, got None entries")
        if kind not in "biufO":
            raise ShapeError(f"{name} must be {want}, got {raw.dtype} entries")
        a = raw.astype(np.float64, copy=False)
    except (TypeError, ValueError) as exc:
        if isinstance(exc, ShapeError):
            raise
        raise ShapeError(f"{name} must be {want}: {exc}") from None
    k = len(tail)
    if a.ndim < k or tuple(a.shape[a.ndim - k :]) != tuple(tail):
        want = "(..., " + ", ".join(map(str, tail)) + ")"
        raise ShapeError(f"{name} must have shape {want}, got {a.shape}")
    if finite and not np.all(np.isfinite(a)):
        bad = int(np.size(a) - np.count_nonzero(np.isfinite(a)))
        raise NonFiniteError(f"{name} must be finite, but {bad} entries are NaN or inf")
    return a


def as_vector(x: ArrayLike, name: str, n: int) -> NDArray[np.float64]:
    """A single finite vector of shape exactly (n,) (no batch axes)."""
    a = as_array(x, name, (n,))
    if a.shape != (n,):
        raise ShapeError(f"{name} must have shape ({n},), got {a.shape}")
    return a


def as_joints(q: ArrayLike, name: str = "q") -> NDArray[np.float64]:
    """Joint-space array of shape (..., 6)."""
    return as_array(q, name, (6,))


def as_pose(T: ArrayLike, name: str = "T") -> NDArray[np.float64]:
    """Homogeneous transform(s) of shape (..., 4, 4)."""
    return as_array(T, name, (4, 4))


def broadcast_joints(*arrays: NDArray[np.float64], names: Sequence[str]) -> list[NDArray]:
    """Broadcast several (..., 6) arrays to one batch shape, naming them on failure."""
    try:
        return list(np.broadcast_arrays(*arrays))
    except ValueError:
        shapes = ", ".join(f"{n}{a.shape}" for n, a in zip(names, arrays, strict=True))
        raise ShapeError(f"batch shapes do not broadcast: {shapes}") from None


def flat_joints(
    xs: Sequence[ArrayLike], names: Sequence[str]
) -> tuple[tuple[int, ...], list[NDArray[np.float64]]]:
    """Validate several (..., 6) inputs, broadcast them together and flatten them.

    Returns the common batch shape and each input as a C-contiguous (N, 6) array.
    """
    arrays = [as_joints(x, n) for x, n in zip(xs, names, strict=True)]
    arrays = broadcast_joints(*arrays, names=names)
    return arrays[0].shape[:-1], [np.ascontiguousarray(a.reshape(-1, 6)) for a in arrays]


def positive(
    value: float, name: str, *, allow_zero: bool = False, hi: float | None = None
) -> float:
    """A finite positive scalar; with ``hi``, one in ``(0, hi]``."""
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        raise InvalidParameterError(f"{name} must be a number, got {value!r}") from None
    if hi is not None:
        if not np.isfinite(v) or v <= 0 or v > hi:
            raise InvalidParameterError(f"{name} must lie in (0, {hi:g}], got {value!r}")
        return v
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        kind = "non-negative" if allow_zero else "positive"
        raise InvalidParameterError(f"{name} must be a finite {kind} number, got {value!r}")
    return v
