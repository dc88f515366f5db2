"""The excitation's trajectory family: a finite Fourier series per joint (Swevers et al.,
1997), linear in its coefficients (see :mod:`.excitation`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["FourierTrajectory", "basis", "joint_columns"]

F64 = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class FourierTrajectory:
    """A periodic joint trajectory: a finite Fourier series per joint (module docstring).

    Attributes:
        q0: (6,) offsets [rad].
        a, b: (6, harmonics) coefficients [rad/s] (velocity amplitudes).
        period: base period ``2 pi / w`` [s].
    """

    q0: F64
    a: F64
    b: F64
    period: float

    @property
    def harmonics(self) -> int:
        """Number of harmonics per joint."""
        return int(self.a.shape[1])

    def evaluate(self, t: ArrayLike) -> tuple[F64, F64, F64]:
        """``(q, dq, ddq)`` at time(s) ``t`` [s]: each (6,) for a scalar, ``t.shape + (6,)``
        for an array [rad, rad/s, rad/s^2]. The simulator's reference interface."""
        tt = np.asarray(t, dtype=np.float64)
        w = 2 * np.pi / self.period
        wl = w * np.arange(1, self.harmonics + 1)
        phase = tt[..., None] * wl  # (..., H)
        s, c = np.sin(phase)[..., None, :], np.cos(phase)[..., None, :]
        q = self.q0 + np.sum((self.a * s - self.b * c) / wl, axis=-1)
        dq = np.sum(self.a * c + self.b * s, axis=-1)
        ddq = np.sum((self.b * c - self.a * s) * wl, axis=-1)
        return q, dq, ddq

    def to_vector(self) -> F64:
        """The design variables ``[q0, a.ravel(), b.ravel()]``, (6 (2 H + 1),)."""
        return np.concatenate([self.q0, self.a.ravel(), self.b.ravel()])

    @classmethod
    def from_vector(cls, x: ArrayLike, period: float) -> FourierTrajectory:
        """Inverse of :meth:`to_vector`."""
        v = np.asarray(x, dtype=np.float64)
        h = (v.size - 6) // 12
        return cls(
            v[:6].copy(), v[6 : 6 + 6 * h].reshape(6, h), v[6 + 6 * h :].reshape(6, h), period
        )


def basis(t: F64, h: int, period: float) -> tuple[F64, F64, F64]:
    """Per-joint maps from ``[q0, a_1..a_H, b_1..b_H]`` to q, dq, ddq at times ``t``: each
    (len(t), 2 H + 1)."""
    wl = 2 * np.pi / period * np.arange(1, h + 1)
    s, c = np.sin(np.outer(t, wl)), np.cos(np.outer(t, wl))
    one, zero = np.ones((t.size, 1)), np.zeros((t.size, 1))
    Bq = np.hstack([one, s / wl, -c / wl])
    Bv = np.hstack([zero, c, s])
    Ba = np.hstack([zero, -s * wl, c * wl])
    return Bq, Bv, Ba


def joint_columns(i: int, h: int) -> NDArray[np.intp]:
    """Indices of joint i's ``[q0_i, a_i., b_i.]`` in :meth:`FourierTrajectory.to_vector`."""
    return np.concatenate([[i], 6 + i * h + np.arange(h), 6 + 6 * h + i * h + np.arange(h)])
