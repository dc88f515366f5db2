"""Adaptive control on the base parameters: Slotine-Li tracking and adaptive gravity.

Both laws hold the estimate ``theta_hat`` of the n = 36 base parameters
(:func:`ur5core.regressor.base_parameters` of the controller's model) as continuous
controller states: the simulator integrates ``d theta_hat / dt`` in the same stiff ODE as
``(q, dq)``. ``theta_hat(0)`` is the base parameter vector of the controller's model (the
hats), so a run starts from the same wrong model as 4.2.3 and corrects it on line. The run
stores the estimate as the array ``theta_hat`` (N, n).

``adaptive_slotine_li`` (J.-J. E. Slotine and W. Li, "On the adaptive control of robot
manipulators", IJRR 1987): with ``e = qd - q``, the reference velocity ``dq_r = dqd +
Lambda e``, ``s = dq_r - dq``::

    tau = Y(q, dq, dq_r, ddq_r) theta_hat + K_D s,    d theta_hat / dt = Gamma Y^T s,

``Y`` the mixed regressor (:mod:`.mixed_regressor`). Along the closed loop of a rigid plant
``M ddq + C dq + g = tau`` whose base parameters are ``theta``, ``V = 1/2 s^T M s + 1/2
theta_tilde^T Gamma^-1 theta_tilde`` (``theta_tilde = theta_hat - theta``) has ``dV/dt =
-s^T K_D s <= 0`` (``dM/dt - 2 C`` is skew), so ``s -> 0`` and ``e -> 0``; the estimate
converges to ``theta`` only along persistently exciting references.

``adaptive_gravity`` (regulation; a PD plus an adapted gravity term in the spirit of Tomei,
"Adaptive PD controller for robot manipulators", IEEE TRA 1991)::

    tau = K_P e - K_D dq + Y_g(q) theta_hat,   d theta_hat / dt = Gamma Y_g(q)^T (eps e - dq)

The ``- dq`` part alone makes ``1/2 dq^T M dq + 1/2 e^T K_P e + 1/2 theta_tilde^T Gamma^-1
theta_tilde`` non-increasing; the ``eps e`` part (an integral action in parameter space)
removes the offset that the velocity part leaves at rest (``K_P e = Y_g theta_tilde``).

The laws use the rigid-body part of the dynamics only: the model's armature and friction
are not estimated (a plant with them is outside the Lyapunov argument).

Gains: ``Lambda = lam I`` [1/s], ``K_D = kd I`` [N m s/rad] on every joint, and a diagonal
``Gamma = gamma diag(gamma_weights)`` (units of the parameters squared per N m rad): the
scalar ``gamma`` times one positive weight per base parameter (default all 1, ``gamma I``),
so that parameters of very different sizes (a link mass and a wrist inertia) adapt at
comparable relative rates. The weights must be positive (Gamma positive definite, as the
Lyapunov function's ``Gamma^-1`` needs) and 36 (one per base parameter).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidParameterError
from ..params import UR5Params
from ..regressor import base_parameters
from .base import About, Controller
from .mixed_regressor import MixedRegressor
from .params import ControllerParams, param
from .regulation import Regulation, _kd, _kp, _qd
from .tracking import Tracking, _move, _qf

__all__ = ["AdaptiveGravity", "AdaptiveSlotineLi"]

F64 = NDArray[np.float64]
_EYE = np.eye(6)
_N_BASE = 36  # base parameters of the UR5's geometry (ur5core.regressor)
_FD_STEP = 1e-6  # [rad, rad/s] central differences of the adaptation law (see jacobians)


def _partials(f: Callable[[F64], F64], x: F64) -> F64:
    """(n, 6) central differences of ``f`` (6,) -> (n,) at ``x`` (step :data:`_FD_STEP`)."""
    cols = []
    for j in range(6):
        hi, lo = x.copy(), x.copy()
        hi[j] += _FD_STEP
        lo[j] -= _FD_STEP
        cols.append((f(hi) - f(lo)) / (2 * _FD_STEP))
    return np.column_stack(cols)


def _gamma_weights() -> Any:
    return param(
        (1.0,) * _N_BASE,
        "vector36",
        1e-9,
        1e6,
        "",
        "positive weights w of Gamma = gamma diag(w), one per base parameter",
    )


def _gamma(default: float) -> Any:
    return param(
        default,
        "float",
        0.0,
        1e4,
        "",
        "adaptation gain gamma (Gamma = gamma diag(gamma_weights) on the base parameters)",
    )


@dataclass(frozen=True)
class SlotineLiParams(ControllerParams):
    """Slotine-Li gains (Lambda, K_D, Gamma) and the 4.2 move."""

    lam: float = param(10.0, "float", 0.0, 1e4, "1/s", "Lambda: dq_r = dqd + Lambda (qd - q)")
    kd: float = param(50.0, "float", 0.0, 1e4, "N m s/rad", "K_D on s = dq_r - dq")
    gamma: float = _gamma(2.0)
    gamma_weights: tuple[float, ...] = _gamma_weights()
    qf: tuple[float, ...] = _qf()
    move_duration: float = _move()


@dataclass(frozen=True)
class AdaptiveGravityParams(ControllerParams):
    """PD gains, adaptation gain and the cross-term weight eps of the adaptive gravity law."""

    kp: float = _kp()
    kd: float = _kd()
    gamma: float = _gamma(20.0)
    gamma_weights: tuple[float, ...] = _gamma_weights()
    eps: float = param(20.0, "float", 0.0, 1e3, "1/s", "weight eps of e in the adaptation law")
    qd: tuple[float, ...] = _qd()


class _Adaptive(Controller):
    """What both laws share: the regressor, the estimate's states and their stored array."""

    state_signal: ClassVar[str | None] = "theta_hat"

    def __init__(self, params: ControllerParams, model: UR5Params | None = None) -> None:
        super().__init__(params, model)
        self.regressor = MixedRegressor(self.model)
        if self.regressor.n != _N_BASE:
            raise InvalidParameterError(
                f"the adaptive laws need a model with the UR5's {_N_BASE} base parameters; "
                f"this model's geometry has {self.regressor.n}"
            )

    @property
    def gain(self) -> F64:
        """(n,) the diagonal of Gamma: ``gamma * gamma_weights``."""
        p: Any = self.params
        return p.gamma * np.asarray(p.gamma_weights)

    def initial_state(self, q0: F64, dq0: F64) -> F64:
        """(n,) ``theta_hat(0)``: the base parameters of the controller's model."""
        return self.regressor.nominal.copy()

    def run_info(self, plant: UR5Params) -> dict[str, Any]:
        true = base_parameters(plant)
        same = np.array_equal(true.independent, self.regressor.independent)
        return {
            "adaptive": {
                "n_parameters": self.regressor.n,
                "theta_hat0": self.regressor.nominal.tolist(),
                "theta_plant": true.values.tolist() if same else None,
                "names": list(true.names),
            }
        }


class AdaptiveSlotineLi(_Adaptive, Tracking):
    """Slotine-Li adaptive computed torque on the base parameters (module doc)."""

    Params = SlotineLiParams
    n_states = _N_BASE
    about = About(
        "adaptive_slotine_li",
        "4.2.5",
        "Slotine-Li adaptive control",
        r"\tau = Y(q, \dot q, \dot q_r, \ddot q_r)\hat\theta + K_D s,\quad "
        r"\dot{\hat\theta} = \Gamma Y^T s,\quad s = \dot q_r - \dot q,\ "
        r"\dot q_r = \dot q_d + \Lambda (q_d - q)",
        "Adaptive computed torque: the 36 base parameters are controller states, started at "
        "the model's and adapted along s; V = s^T M s / 2 + theta~^T Gamma^-1 theta~ / 2 "
        "never increases, the tracking error goes to zero with any model error.",
        ("theta_hat: base parameter estimate (continuous, 36)",),
    )

    _memo: tuple[float, F64, F64, F64, F64, F64, F64] | None = None

    def reset(self, q0: F64, dq0: F64, reference: Any = None) -> None:
        super().reset(q0, dq0, reference)
        self._memo = None  # a new reference: nothing evaluated holds

    def _signals(self, t: float, q: F64, dq: F64) -> tuple[F64, F64, F64, F64]:
        """(v = dq_r, a = ddq_r, s, Y) at one state; the last evaluation is kept (the
        simulator asks for the torque and the state derivative of the same state)."""
        m = self._memo
        if m is not None and m[0] == t and (m[1] == q).all() and (m[2] == dq).all():
            return m[3], m[4], m[5], m[6]
        v, a, s, Y = self._evaluate(t, q, dq)
        self._memo = (t, q.copy(), dq.copy(), v, a, s, Y)
        return v, a, s, Y

    def _evaluate(self, t: float, q: F64, dq: F64) -> tuple[F64, F64, F64, F64]:
        lam = self.params.lam
        qd, dqd, ddqd = self._ref.at(t)
        v = dqd + lam * (qd - q)
        a = ddqd + lam * (dqd - dq)
        return v, a, v - dq, self.regressor(q, dq, v, a)

    def torque(self, t: Any, q: F64, dq: F64, z: F64) -> F64:
        kd = self.params.kd
        if np.ndim(t) == 0:
            _, _, s, Y = self._signals(float(t), q, dq)
            return Y @ z + kd * s
        out = np.empty((len(t), 6))
        for k, tk in enumerate(t.tolist()):  # the output grid: no memo to keep
            _, _, s, Y = self._evaluate(tk, q[k], dq[k])
            out[k] = Y @ z[k] + kd * s
        return out

    def state_derivative(self, t: float, q: F64, dq: F64, z: F64) -> F64:
        _, _, s, Y = self._signals(t, q, dq)
        return self.gain * (Y.T @ s)

    def jacobian(self, t: float, q: F64, dq: F64, z: F64) -> tuple[F64, F64, F64]:
        """Exact: ``d(Y theta_hat)`` from RNEA derivatives, chained through ``dq_r(q)`` and
        ``ddq_r(dq)``; ``d tau / d theta_hat = Y``."""
        p = self.params
        v, a, _, Y = self._signals(t, q, dq)
        d = self.regressor.derivatives(z, q, dq, v, a)
        tq = d.dq - p.lam * d.dv - p.kd * p.lam * _EYE
        tdq = d.ddq - p.lam * d.da - p.kd * _EYE
        return tq, tdq, Y.copy()

    def state_jacobian(self, t: float, q: F64, dq: F64, z: F64) -> tuple[F64, F64, F64]:
        """``Gamma Y^T s`` does not depend on theta_hat; its (q, dq) partials are central
        differences (step 1e-6, relative error ~1e-9: the Newton iteration's approximation,
        the solver's error estimate controls the accuracy)."""
        zq = _partials(lambda x: self.state_derivative(t, x, dq, z), q)
        zdq = _partials(lambda x: self.state_derivative(t, q, x, z), dq)
        return zq, zdq, np.zeros((self.n_states, self.n_states))


class AdaptiveGravity(_Adaptive, Regulation):
    """PD plus an adapted gravity compensation on the base parameters (module doc)."""

    Params = AdaptiveGravityParams
    n_states = _N_BASE
    about = About(
        "adaptive_gravity",
        "4.1.7",
        "PD + adaptive gravity compensation",
        r"\tau = K_P (q_d - q) - K_D \dot q + Y_g(q)\hat\theta,\quad "
        r"\dot{\hat\theta} = \Gamma Y_g(q)^T (\varepsilon (q_d - q) - \dot q)",
        "PD plus the gravity of the estimated base parameters, adapted on line from the "
        "model's: removes the offset of a gravity model error (4.1.3) without an integrator "
        "on the joints.",
        ("theta_hat: base parameter estimate (continuous, 36)",),
    )

    def torque(self, t: Any, q: F64, dq: F64, z: F64) -> F64:
        p = self.params
        if q.ndim == 1:
            return p.kp * (self._qd - q) - p.kd * dq + self.regressor.gravity(q) @ z
        return np.array([self.torque(0.0, q[k], dq[k], z[k]) for k in range(q.shape[0])])

    def state_derivative(self, t: float, q: F64, dq: F64, z: F64) -> F64:
        p = self.params
        return self.gain * (self.regressor.gravity(q).T @ (p.eps * (self._qd - q) - dq))

    def jacobian(self, t: float, q: F64, dq: F64, z: F64) -> tuple[F64, F64, F64]:
        """Exact: ``d(Y_g theta_hat)/dq`` is the gravity gradient of the estimate."""
        p = self.params
        d = self.regressor.derivatives(z, q, _ZERO6, _ZERO6, _ZERO6)
        return d.dq - p.kp * _EYE, -p.kd * _EYE, self.regressor.gravity(q).copy()

    def state_jacobian(self, t: float, q: F64, dq: F64, z: F64) -> tuple[F64, F64, F64]:
        """dq partial exact (``-Gamma Y_g^T``); q partial by central differences."""
        n = self.n_states
        zq = _partials(lambda x: self.state_derivative(t, x, dq, z), q)
        zdq = -self.gain[:, None] * self.regressor.gravity(q).T
        return zq, zdq, np.zeros((n, n))


_ZERO6 = np.zeros(6)
