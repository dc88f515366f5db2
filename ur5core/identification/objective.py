"""The excitation design's objective: a smooth log condition number and its exact gradient."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..dynamics import FRICTION_EPS
from ..params import UR5Params
from ..regressor import _model, base_parameters
from .fourier import FourierTrajectory, basis, joint_columns
from .stacked import stacked_regressor

__all__ = ["LogCondition", "soft_log_condition"]

F64 = NDArray[np.float64]


class LogCondition:
    """``log cond(W(x))`` and its exact gradient in the design variables ``x``.

    With ``W^T W v = lam v``, ``d lam = 2 (W v)^T (dW v)``, and ``W v`` at sample k is the
    torque of a (non-physical) parameter vector: ``Y_b v_b = RNEA(pi_v)`` with ``pi_v`` the
    60 standard parameters holding ``v_b`` at the base columns (the regressor is exact:
    RNEA is linear in the parameters). Its derivatives in ``(q, dq, ddq)`` are Pinocchio's
    RNEA derivatives; ``RNEA(pi_v) = RNEA(c pi_0 + pi_v) - RNEA(c pi_0)`` keeps every link
    mass positive (``pi_0`` the nominal parameters, ``c = 10``), which Pinocchio's inertia
    needs. Positions, velocities and accelerations are linear in ``x`` (:func:`_basis`).
    """

    _SHIFT = 10.0

    def __init__(
        self, params: UR5Params, t: F64, harmonics: int, period: float, sharpness: float = 8.0
    ) -> None:
        self.params, self.t, self.h, self.period = params, t, harmonics, period
        self.sharpness = sharpness
        self._a0: list[tuple[F64, F64, F64]] | None = None
        self.basis = basis(t, harmonics, period)
        self.base = base_parameters(params)
        nominal = _model(params).model
        self.pi0 = self._SHIFT * np.concatenate(
            [nominal.inertias[j].toDynamicParameters() for j in range(1, 7)]
        )
        self.models = [pin.Model(nominal) for _ in range(3)]
        self._set(self.models[0], np.zeros(60))
        self.datas = [m.createData() for m in self.models]

    def _set(self, model: pin.Model, pi_v: F64) -> None:
        pi = self.pi0 + pi_v
        for j in range(1, 7):
            model.inertias[j] = pin.Inertia.FromDynamicParameters(pi[10 * (j - 1) : 10 * j])

    def __call__(self, x: F64) -> tuple[float, F64]:
        traj = FourierTrajectory.from_vector(x, self.period)
        q, dq, ddq = traj.evaluate(self.t)
        W = stacked_regressor(self.params, q, dq, ddq)
        lam, vec = np.linalg.eigh(W.T @ W)
        if lam[0] <= 0:
            return 1e3, np.zeros_like(x)
        value, weights = soft_log_condition(lam, self.sharpness)
        grad = np.zeros_like(x)
        self._a0 = None  # the shifted model's derivatives: computed once per call
        # eigenvalue i moves the value by ~ weights_i lam_i: the negligible ones are skipped
        share = np.abs(weights * lam)
        for col in np.flatnonzero(share > 1e-7 * share.max()):
            v = vec[:, col]
            u = (W @ v).reshape(-1, 6)  # (N, 6) torques of the parameter vector v
            gq, gv, ga = self._torque_gradients(v, u, q, dq, ddq)
            grad += 2.0 * weights[col] * self._to_x(gq, gv, ga)
        return value, grad

    def _torque_gradients(self, v: F64, u: F64, q: F64, dq: F64, ddq: F64) -> tuple[F64, F64, F64]:
        """``J^T u`` per sample for ``J = d(W v)/d(q, dq, ddq)``, each (N, 6)."""
        nb = self.base.n
        pi_v = np.zeros(60)
        pi_v[self.base.independent] = v[:nb]
        self._set(self.models[1], pi_v)
        m0, m1 = self.models[0], self.models[1]
        d0, d1 = self.datas[0], self.datas[1]
        if self._a0 is None:
            self._a0 = [_copied(pin.computeRNEADerivatives(m0, d0, q[k], dq[k], ddq[k]))
                        for k in range(q.shape[0])]  # fmt: skip
        gq, gv, ga = np.empty_like(q), np.empty_like(q), np.empty_like(q)
        for k in range(q.shape[0]):
            a1 = pin.computeRNEADerivatives(m1, d1, q[k], dq[k], ddq[k])
            a0 = self._a0[k]
            Jq, Jv = a1[0] - a0[0], a1[1] - a0[1]
            Ma = np.triu(a1[2] - a0[2])
            Ma = Ma + np.triu(Ma, 1).T
            gq[k], gv[k], ga[k] = Jq.T @ u[k], Jv.T @ u[k], Ma @ u[k]
        fv, fc = v[nb : nb + 6], v[nb + 6 : nb + 12]
        gv += (fv + fc / FRICTION_EPS / np.cosh(dq / FRICTION_EPS) ** 2) * u
        return gq, gv, ga

    def _to_x(self, gq: F64, gv: F64, ga: F64) -> F64:
        Bq, Bv, Ba = self.basis
        per_joint = Bq.T @ gq + Bv.T @ gv + Ba.T @ ga  # (2 H + 1, 6)
        out = np.zeros(6 * (2 * self.h + 1))
        for i in range(6):
            out[joint_columns(i, self.h)] = per_joint[:, i]
        return out


def soft_log_condition(lam: F64, p: float) -> tuple[float, F64]:
    """A smooth upper bound on ``log cond(W)`` from the eigenvalues ``lam`` of ``W^T W``,
    and its derivatives in ``lam``.

    ``log cond = (max s - min s) / 2`` with ``s = log lam`` is not differentiable where the
    extreme eigenvalues cross, and SLSQP stalls there (the design's smallest directions --
    viscous against Coulomb friction of one joint, two wrist inertias -- cluster). The
    log-sum-exp ``(LSE_p(s) + LSE_p(-s)) / 2`` with ``LSE_p(s) = log(sum exp(p s)) / p`` is
    smooth, at least ``log cond`` and at most ``log cond + log(n) / p`` (``p = 8``: 0.48 for
    the 48 columns, a factor 1.6 on cond; the reported figures are exact condition numbers).
    """
    s = np.log(lam)
    hi, lo = np.exp(p * (s - s.max())), np.exp(-p * (s - s.min()))
    value = 0.5 * (s.max() + np.log(hi.sum()) / p - s.min() + np.log(lo.sum()) / p)
    weights = 0.5 * (hi / hi.sum() - lo / lo.sum()) / lam  # d value / d lam
    return float(value), weights


def _copied(derivatives: tuple[F64, F64, F64]) -> tuple[F64, F64, F64]:
    """Pinocchio's RNEA derivatives are views of its workspace: keep copies."""
    dq, dv, da = derivatives
    return np.array(dq), np.array(dv), np.array(da)
