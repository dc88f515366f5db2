"""Joint-space regulation to a set-point ``qd`` (report section 4.1).

Every law here is ``tau = u(q, dq)`` with diagonal gains ``K = k I`` (the report's scalar
gains on every joint). The set-point defaults to the report's
``qd = [pi/4, pi/2, pi/8, pi/3, pi/4, pi/5]``; runs start from ``q0 = 0`` by default.

Theory the tests check (equilibria of ``M ddq + C dq + g = tau`` at rest):

* ``pd``: ``Kp (qd - q) = g(q)``, an offset ``e ~ Kp^-1 g(qd)`` to first order.
* ``pd_gravity``: ``q = qd`` is globally asymptotically stable (Takegaki-Arimoto).
* ``pd_gravity_inexact`` with ``g_hat = s g``: ``Kp (qd - q) = (1 - s) g(q)``.
* ``pd_gravity_desired``: ``q = qd`` if ``lambda_min(Kp) > alpha`` (Tomei 1991).
* ``pid``: zero steady-state error (locally, for small enough Ki).
* ``ilc_gravity``: De Luca and Panzieri's iterative scheme; see
  :func:`ur5core.controllers.bounds.ilc_bound`.

:class:`Regulation` is the family's base class: a new set-point law subclasses it and gets
the target handling.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from ..params import UR5Params
from .base import About, Controller, Family, ReferenceKind
from .bounds import ilc_bound
from .params import ControllerParams, param
from .targets import QD_REPORT, JointTarget, joint_vector

__all__ = [
    "ILCGravity",
    "PD",
    "PDGravity",
    "PDGravityDesired",
    "PDGravityInexact",
    "PID",
    "Regulation",
]

F64 = NDArray[np.float64]
_TWO_PI = 2 * math.pi
_EYE = np.eye(6)


def _kp() -> Any:
    return param(300.0, "float", 0.0, 1e5, "N m/rad", "proportional gain Kp (Kp I on every joint)")


def _kd() -> Any:
    return param(20.0, "float", 0.0, 1e4, "N m s/rad", "derivative gain Kd (Kd I on every joint)")


def _qd() -> Any:
    return param(QD_REPORT, "vector6", -_TWO_PI, _TWO_PI, "rad", "joint set-point qd")


@dataclass(frozen=True)
class PDParams(ControllerParams):
    """Gains and set-point of the PD family (section 4.1.1)."""

    kp: float = _kp()
    kd: float = _kd()
    qd: tuple[float, ...] = _qd()


@dataclass(frozen=True)
class PDInexactParams(ControllerParams):
    """PD + scaled gravity (section 4.1.3)."""

    kp: float = _kp()
    kd: float = _kd()
    qd: tuple[float, ...] = _qd()
    gravity_scale: float = param(
        0.9,
        "float",
        0.0,
        2.0,
        "",
        "factor s of the compensated gravity g_hat = s g(q) (0.9: a 10 % error)",
    )


@dataclass(frozen=True)
class PIDParams(ControllerParams):
    """PID without gravity compensation (section 4.1.5)."""

    kp: float = _kp()
    kd: float = _kd()
    ki: float = param(50.0, "float", 0.0, 1e5, "N m/(rad s)", "integral gain Ki")
    qd: tuple[float, ...] = _qd()


@dataclass(frozen=True)
class ILCParams(ControllerParams):
    """Iterative learning of gravity compensation (section 4.1.6)."""

    kp: float = _kp()
    kd: float = _kd()
    gamma: float = param(3.0, "float", 0.01, 100.0, "", "gain factor gamma of the PD action")
    period: float = param(
        2.5, "float", 0.01, 1000.0, "s", "time between updates of the feedforward u_hat"
    )
    qd: tuple[float, ...] = _qd()


class Regulation(Controller):
    """Base of the regulation family: a constant target ``qd`` (the parameter ``qd``, or the
    reference override), kept as ``self._qd`` (6,) [rad] for the law."""

    family: ClassVar[Family] = "regulation"
    reference_kind: ClassVar[ReferenceKind] = "joint_setpoint"
    _qd: F64

    def resolve_reference(self, q0: F64, reference: Any) -> JointTarget:
        if reference is None:
            qd = np.array(self.params.qd)
        else:
            qd = joint_vector(reference, "reference (qd)", _TWO_PI)
        self._qd = qd
        return JointTarget(qd=qd)


class PD(Regulation):
    """PD without gravity compensation (section 4.1.1): ``u = Kp (qd - q) - Kd dq``.

    Leaves the steady-state offset solving ``Kp (qd - q) = g(q)``.
    """

    Params = PDParams
    about = About(
        "pd",
        "4.1.1",
        "PD, no gravity compensation",
        r"u = K_P (q_d - q) - K_D \dot q",
        "Joint PD. At rest Kp (qd - q) = g(q): an offset of about Kp^-1 g(qd) remains.",
        model_based=False,
    )

    def torque(self, t: Any, q: F64, dq: F64, z: F64) -> F64:
        k = self.k
        return k.kp * (self._qd - q) - k.kd * dq

    def jacobian(self, t: float, q: F64, dq: F64, z: F64) -> tuple[F64, F64, F64]:
        return self._pd_jacobian()


class PDGravity(Regulation):
    """PD with exact gravity compensation (section 4.1.2): ``u = Kp e - Kd dq + g_hat(q)``.

    ``g_hat`` is the controller model's gravity (exact when the model is the plant's).
    """

    Params: ClassVar[type[ControllerParams]] = PDParams  # a variant below has its own
    about = About(
        "pd_gravity",
        "4.1.2",
        "PD + gravity compensation",
        r"u = K_P (q_d - q) - K_D \dot q + \hat g(q)",
        "Joint PD plus the model's gravity g_hat(q). With an exact model q -> qd globally.",
        model_based=True,
    )

    def _compensation(self, q: F64) -> F64:
        """``s g_hat(q)`` (here ``s = 1``, no product)."""
        return self._gravity(q)

    def _compensation_gradient(self, q: F64) -> F64:
        """(6, 6) ``s dg_hat/dq`` at one configuration (here ``s = 1``, no product)."""
        return self._gravity_gradient(q)

    def torque(self, t: Any, q: F64, dq: F64, z: F64) -> F64:
        k = self.k
        if q.ndim == 1:  # the right-hand side: g_hat(q) by the bound Pinocchio call
            return k.kp * (self._qd - q) - k.kd * dq + self._compensation1(q)
        return k.kp * (self._qd - q) - k.kd * dq + self._compensation(q)

    def __init__(self, params: ControllerParams, model: Any = None) -> None:
        super().__init__(params, model)
        # ``_compensation`` of one configuration; g_hat itself when not overridden
        plain = type(self)._compensation is PDGravity._compensation
        self._compensation1 = self.dyn.gravity_unchecked if plain else self._compensation

    def jacobian(self, t: float, q: F64, dq: F64, z: F64) -> tuple[F64, F64, F64]:
        kp_eye, kd_eye, tz = self._pd_jacobian()
        return self._compensation_gradient(q) + kp_eye, kd_eye, tz


class PDGravityInexact(PDGravity):
    """PD with inexact gravity (section 4.1.3): ``u = Kp e - Kd dq + s g_hat(q)``.

    The report "multiplies the output of the G block by 10 %", which reads either as
    ``s = 0.1`` or as a 10 % error; the factor is the parameter ``gravity_scale`` (default 0.9,
    a 10 % error). The offset solves ``Kp (qd - q) = g(q) - s g_hat(q)``.
    """

    Params = PDInexactParams
    about = About(
        "pd_gravity_inexact",
        "4.1.3",
        "PD + inexact gravity compensation",
        r"u = K_P (q_d - q) - K_D \dot q + s\,\hat g(q)",
        "Joint PD plus a scaled gravity s g_hat(q): the offset solves "
        "Kp (qd - q) = g(q) - s g_hat(q), about (1 - s) Kp^-1 g(qd).",
        model_based=True,
    )

    def _compensation(self, q: F64) -> F64:
        return self.k.gravity_scale * self._gravity(q)

    def _compensation_gradient(self, q: F64) -> F64:
        return float(self.params.gravity_scale) * self._gravity_gradient(q)


class PDGravityDesired(Regulation):
    """PD with gravity at the set-point (section 4.1.4): ``u = Kp e - Kd dq + g_hat(qd)``.

    Converges to ``qd`` when ``lambda_min(Kp) > alpha``, ``alpha`` bounding ``||dg/dq||``
    (Tomei 1991); see :func:`ilc_bound` for alpha.
    """

    Params = PDParams
    about = About(
        "pd_gravity_desired",
        "4.1.4",
        "PD + gravity at the set-point",
        r"u = K_P (q_d - q) - K_D \dot q + \hat g(q_d)",
        "Joint PD plus the constant g_hat(qd); converges to qd when Kp > alpha.",
        model_based=True,
    )
    _gd: F64

    def reset(self, q0: F64, dq0: F64, reference: Any = None) -> None:
        super().reset(q0, dq0, reference)
        self._gd = self.dyn.gravity_unchecked(self._qd)

    def torque(self, t: Any, q: F64, dq: F64, z: F64) -> F64:
        k = self.k
        return k.kp * (self._qd - q) - k.kd * dq + self._gd

    def jacobian(self, t: float, q: F64, dq: F64, z: F64) -> tuple[F64, F64, F64]:
        return self._pd_jacobian()


class PID(Regulation):
    """PID without gravity compensation (section 4.1.5).

    ``u = Kp (qd - q) + Ki z - Kd dq`` with the state ``z = int_0^t (qd - q) dt`` (6,),
    ``z(0) = 0``.
    """

    Params = PIDParams
    n_states = 6
    about = About(
        "pid",
        "4.1.5",
        "PID, no gravity compensation",
        r"u = K_P (q_d - q) + K_I \int_0^t (q_d - q)\,d\tau - K_D \dot q",
        "Joint PID; the integral state z = int (qd - q) dt learns g(qd): zero offset.",
        ("z: integral of qd - q [rad s] (continuous, 6)",),
        model_based=False,
    )

    _ki_eye: F64 | None = None

    def torque(self, t: Any, q: F64, dq: F64, z: F64) -> F64:
        k = self.k
        return k.kp * (self._qd - q) + k.ki * z - k.kd * dq

    def jacobian(self, t: float, q: F64, dq: F64, z: F64) -> tuple[F64, F64, F64]:
        kp_eye, kd_eye, _ = self._pd_jacobian()
        if self._ki_eye is None:
            self._ki_eye = self.params.ki * _EYE
            self._ki_eye.setflags(write=False)
        return kp_eye, kd_eye, self._ki_eye

    def state_derivative(self, t: float, q: F64, dq: F64, z: F64) -> F64:
        return self._qd - q

    def state_jacobian(self, t: float, q: F64, dq: F64, z: F64) -> tuple[F64, F64, F64]:
        return -_EYE, np.zeros((6, 6)), np.zeros((6, 6))


class ILCGravity(Regulation):
    """Iterative learning of gravity compensation (section 4.1.6; De Luca and Panzieri).

    ``u = gamma Kp (qd - q) - Kd dq + u_hat_{i-1}`` during iteration i, and at the end of
    each iteration (every ``period`` seconds) ``u_hat_i = gamma Kp (qd - q_i) + u_hat_{i-1}``,
    ``u_hat_0 = 0``. At a steady state ``u_hat_i = g(q_i)``: the scheme learns ``g(qd)``.
    Discrete memory: ``u_hat`` (6,) and the iteration counter.
    """

    Params = ILCParams
    about = About(
        "ilc_gravity",
        "4.1.6",
        "Iterative learning of gravity compensation",
        r"u = \gamma K_P (q_d - q) - K_D \dot q + \hat u_{i-1},\quad "
        r"\hat u_i = \gamma K_P (q_d - q_i) + \hat u_{i-1},\ \hat u_0 = 0",
        "PD plus a feedforward u_hat updated every period; converges to qd when "
        "lambda_min(Kp) > alpha and gamma >= 2 (De Luca and Panzieri).",
        ("u_hat: learnt feedforward [N m] (discrete, 6)", "iteration: update counter"),
        model_based=False,
    )

    u_hat: F64
    iteration: int

    def reset(self, q0: F64, dq0: F64, reference: Any = None) -> None:
        super().reset(q0, dq0, reference)
        self.u_hat = np.zeros(6)
        self.iteration = 0
        self._gkp = np.full(6, self._pd_gain())

    def _pd_gain(self) -> float:
        return float(self.params.gamma * self.params.kp)

    def torque(self, t: Any, q: F64, dq: F64, z: F64) -> F64:
        return self._gkp * (self._qd - q) - self.k.kd * dq + self.u_hat

    def jacobian(self, t: float, q: F64, dq: F64, z: F64) -> tuple[F64, F64, F64]:
        return self._pd_jacobian()

    def update_times(self, duration: float) -> tuple[float, ...]:
        period = float(self.params.period)
        n = int(math.floor(duration / period + 1e-9))
        return tuple(k * period for k in range(1, n + 1) if k * period < duration - 1e-12)

    def update(self, t: float, q: F64, dq: F64, z: F64) -> dict[str, Any]:
        p = self.params
        e = self._qd - q
        self.u_hat = p.gamma * p.kp * e + self.u_hat
        self.iteration += 1
        return {
            "iteration": self.iteration,
            "error": e.tolist(),
            "error_norm": float(np.linalg.norm(e)),
            "speed_norm": float(np.linalg.norm(dq)),
            "u_hat": self.u_hat.tolist(),
        }

    def run_info(self, plant: UR5Params) -> dict[str, Any]:
        p = self.params
        bound = ilc_bound(plant, gamma=p.gamma)
        return {"ilc_bound": bound.to_dict(kp=p.kp)}
