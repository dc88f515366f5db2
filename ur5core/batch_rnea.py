"""Recursive Newton-Euler over a batch of states in numpy: ``tau`` (N, 6) for N rows at once.

The simulator evaluates the control law on its whole output grid (10^4 samples for a 10 s
run); one Pinocchio call per sample costs a few microseconds of binding overhead each, more
than the run's own integration. This is the same algorithm as Pinocchio's ``rnea`` (and
``computeGeneralizedGravity`` with ``dq = ddq = 0``), in each joint's frame, vectorized over
the rows: for a chain of revolute-z joints, with joint i's placement ``(R_i, p_i)`` in its
parent and its link inertia (mass ``m``, centre of mass ``c``, rotational inertia ``I_c``
about it)::

    w_i  = Rz(q_i)^T R_i^T w_{i-1} + z dq_i
    v_i  = Rz(q_i)^T R_i^T (v_{i-1} - p_i x w_{i-1})
    (a, alpha) likewise from (a_{i-1}, alpha_{i-1}), plus z ddq_i and (v_i, w_i) x z dq_i
    f_i  = I_i (a_i, alpha_i) + (v_i, w_i) x* I_i (v_i, w_i);  tau_i = n_i . z + armature ddq_i

and the forces carried back to the parent by ``(R_i Rz(q_i), p_i)``. The base accelerates at
``-gravity``. Agrees with Pinocchio to rounding (the tests compare, 1e-12 relative).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from .errors import InvalidParameterError
from .transforms import cos_sin
from .transforms import cross_columns as _cross

__all__ = ["BatchRNEA"]

F64 = NDArray[np.float64]


def _rz(x: F64, c: F64, s: F64, sign: float) -> F64:
    """``Rz(q) x`` (``sign`` 1) or ``Rz(q)^T x`` (-1) column-wise, ``c = cos q``, ``s = sin q``."""
    out = np.empty_like(x)
    if sign > 0.0:
        out[0] = c * x[0] - s * x[1]
        out[1] = s * x[0] + c * x[1]
    else:
        out[0] = c * x[0] + s * x[1]
        out[1] = c * x[1] - s * x[0]
    out[2] = x[2]
    return out


def _cross_const(c: tuple[float, float, float], b: F64) -> F64 | None:
    """``c x b`` for a constant ``c`` (3 floats) and ``b`` (3, N), the products with zero
    components of ``c`` left out (the same values: ``0 * b_j - x`` is ``-x``); None for
    ``c = 0``."""
    if not any(c):
        return None
    out = np.empty(b.shape)
    for k, (i, j) in enumerate(((1, 2), (2, 0), (0, 1))):
        ci, cj = c[i], c[j]
        if ci and cj:
            out[k] = ci * b[j] - cj * b[i]
        elif ci:
            out[k] = ci * b[j]
        elif cj:
            out[k] = -cj * b[i]
        else:
            out[k] = 0.0
    return out


def _minus(a: F64, b: F64 | None) -> F64:
    return a if b is None else a - b


def _plus(a: F64, b: F64 | None) -> F64:
    return a if b is None else a + b


class BatchRNEA:
    """The inverse dynamics of a Pinocchio chain of revolute-z joints (``ur5core``'s models),
    over batches.

    Attributes:
        n: the number of joints.
    """

    def __init__(self, model: pin.Model) -> None:
        self.n = model.nv
        if model.nq != self.n or any(j.shortname() != "JointModelRZ" for j in model.joints[1:]):
            raise InvalidParameterError("BatchRNEA needs a chain of revolute-z joints")
        if list(model.parents[1:]) != list(range(self.n)):
            raise InvalidParameterError("BatchRNEA needs a serial chain (joint i's parent i-1)")
        # Rotations that are exactly I (None) and the zero components of the offsets and
        # centres of mass are left out of the products: the same values, fewer operations.
        self._R = [
            None if np.array_equal(m.rotation, np.eye(3)) else np.array(m.rotation)
            for m in model.jointPlacements[1:]
        ]
        self._p = [_floats3(m.translation) for m in model.jointPlacements[1:]]
        self._mass = [float(i.mass) for i in model.inertias[1:]]
        self._com = [_floats3(i.lever) for i in model.inertias[1:]]
        self._inertia = [np.array(i.inertia) for i in model.inertias[1:]]
        self._gravity = np.array(model.gravity.linear)
        self._armature = np.array(model.armature)

    def _inertia_times(self, i: int, v: F64, w: F64) -> tuple[F64, F64]:
        """(force, torque) (3, N) of link i's spatial inertia times the motion ``(v, w)``."""
        f = self._mass[i] * _minus(v, _cross_const(self._com[i], w))
        return f, _plus(self._inertia[i] @ w, _cross_const(self._com[i], f))

    def rnea(self, q: F64, dq: F64 | None = None, ddq: F64 | None = None) -> F64:
        """(N, 6) ``tau`` at rows ``q``, ``dq``, ``ddq`` (N, 6) (None: zeros, so ``rnea(q)``
        is ``g(q)``), armature included, friction not. Inputs trusted float64.

        Vectors are held as (3, N) arrays (one contiguous row per component).
        """
        rows = q.shape[0]
        qt = np.ascontiguousarray(q.T)
        c, s = cos_sin(qt)
        if dq is None and ddq is None:
            return self._gravity_torques(rows, c, s)
        qd = None if dq is None else np.ascontiguousarray(dq.T)
        qdd = None if ddq is None else np.ascontiguousarray(ddq.T)
        w = v = alpha = np.zeros((3, rows))
        a: F64 = np.repeat(-self._gravity[:, None], rows, axis=1)
        links: list[tuple[F64, F64]] = []
        for i in range(self.n):
            R, p, ci, si = self._R[i], self._p[i], c[i], s[i]
            # the parent's motion in joint i's frame (Rz(q_i)^T R_i^T), then the joint's own
            v, a = _minus(v, _cross_const(p, w)), _minus(a, _cross_const(p, alpha))
            if R is not None:
                Rt = R.T
                v, w, a, alpha = Rt @ v, Rt @ w, Rt @ a, Rt @ alpha
            v, w = _rz(v, ci, si, -1.0), _rz(w, ci, si, -1.0)
            a, alpha = _rz(a, ci, si, -1.0), _rz(alpha, ci, si, -1.0)
            if qd is not None:
                qi = qd[i]
                w[2] += qi
                # (v, w) x (0, z dq): v x z dq and w x z dq
                a[0] += v[1] * qi
                a[1] -= v[0] * qi
                alpha[0] += w[1] * qi
                alpha[1] -= w[0] * qi
            if qdd is not None:
                alpha[2] += qdd[i]
            f, n = self._inertia_times(i, a, alpha)
            if qd is not None:  # + (v, w) x* I (v, w)
                hf, hn = self._inertia_times(i, v, w)
                f, n = f + _cross(w, hf), n + _cross(w, hn) + _cross(v, hf)
            links.append((f, n))
        tau = self._backward(links, c, s, rows)
        if ddq is not None:
            tau += self._armature * ddq
        return tau

    def _gravity_torques(self, rows: int, c: F64, s: F64) -> F64:
        """(N, 6) ``g(q)`` from ``c = cos q``, ``s = sin q`` (6, N): :meth:`rnea` at rest, where
        the velocities and ``alpha`` are zero, so only the base's ``-gravity`` travels out."""
        a: F64 = np.repeat(-self._gravity[:, None], rows, axis=1)
        links: list[tuple[F64, F64]] = []
        for i in range(self.n):
            R = self._R[i]
            a = _rz(a if R is None else R.T @ a, c[i], s[i], -1.0)
            f = self._mass[i] * a
            n = _cross_const(self._com[i], f)
            links.append((f, np.zeros_like(f) if n is None else n))
        return self._backward(links, c, s, rows)

    def _backward(self, links: list[tuple[F64, F64]], c: F64, s: F64, rows: int) -> F64:
        """(N, 6) the joint torques: each link's (force, torque) (3, N), accumulated from the
        tip, projected on its joint axis."""
        tau = np.empty((rows, self.n))
        f_child = n_child = np.zeros((3, rows))
        for i in range(self.n - 1, -1, -1):
            f, n = links[i]
            f, n = f + f_child, n + n_child
            tau[:, i] = n[2]
            R, p, ci, si = self._R[i], self._p[i], c[i], s[i]
            f_child, n_child = _rz(f, ci, si, 1.0), _rz(n, ci, si, 1.0)
            if R is not None:
                f_child, n_child = R @ f_child, R @ n_child
            n_child = _plus(n_child, _cross_const(p, f_child))
        return tau


def _floats3(x: F64) -> tuple[float, float, float]:
    return float(x[0]), float(x[1]), float(x[2])
