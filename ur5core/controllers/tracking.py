"""Joint-space trajectory tracking (report section 4.2).

The reference is a rest-to-rest quintic move ``q0 -> qf`` in ``move_duration`` seconds
(:class:`ur5core.trajectory.JointInterpolation`; the report: "the same final values, except
that it takes about 5 seconds to reach there"), starting at the run's initial configuration,
or any reference given to the simulator (a ``JointInterpolation``, any object with
``evaluate(t) -> (q, dq, ddq)``, or a final configuration ``qf``).

``e = qd - q``, ``de = dqd - dq``. Hats are the controller's model (``model``), which may
differ from the plant's: with an exact model and ``q(0) = qd(0)`` every law here tracks
exactly, so the remaining errors of the report come from model errors.

Gain units: ``ffw_pd`` acts in torque (N m/rad, N m s/rad); the three laws whose PD action is
multiplied by an inertia matrix (``ffw_variable_pd``, ``fbl_pd``, ``fbl_pid``) have gains in
1/s^2, 1/s (and 1/s^3 for Ki): ``e'' + Kd e' + Kp e (+ Ki int e) = 0`` for an exact model.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..trajectory import JointInterpolation
from .base import About, Controller, Family, ReferenceKind
from .params import ControllerParams, param
from .targets import QD_REPORT, JointTarget, check_trajectory, joint_vector

__all__ = ["FBLPD", "FBLPID", "FFWPD", "FFWVariablePD", "Tracking"]

F64 = NDArray[np.float64]
_EYE = np.eye(6)
_TWO_PI = 2 * np.pi


def _qf() -> Any:
    return param(QD_REPORT, "vector6", -_TWO_PI, _TWO_PI, "rad", "final configuration qf")


def _move() -> Any:
    return param(5.0, "float", 0.01, 1000.0, "s", "duration of the quintic move q0 -> qf")


@dataclass(frozen=True)
class FFWPDParams(ControllerParams):
    """Torque-unit PD gains (section 4.2.1)."""

    kp: float = param(300.0, "float", 0.0, 1e5, "N m/rad", "proportional gain Kp")
    kd: float = param(20.0, "float", 0.0, 1e4, "N m s/rad", "derivative gain Kd")
    qf: tuple[float, ...] = _qf()
    move_duration: float = _move()


@dataclass(frozen=True)
class AccelPDParams(ControllerParams):
    """Acceleration-unit PD gains (sections 4.2.2, 4.2.3)."""

    kp: float = param(300.0, "float", 0.0, 1e5, "1/s^2", "proportional gain Kp")
    kd: float = param(20.0, "float", 0.0, 1e4, "1/s", "derivative gain Kd")
    qf: tuple[float, ...] = _qf()
    move_duration: float = _move()


@dataclass(frozen=True)
class AccelPIDParams(ControllerParams):
    """Acceleration-unit PID gains (section 4.2.4)."""

    kp: float = param(300.0, "float", 0.0, 1e5, "1/s^2", "proportional gain Kp")
    kd: float = param(20.0, "float", 0.0, 1e4, "1/s", "derivative gain Kd")
    ki: float = param(1000.0, "float", 0.0, 1e6, "1/s^3", "integral gain Ki")
    qf: tuple[float, ...] = _qf()
    move_duration: float = _move()


class Tracking(Controller):
    """Base of the tracking family: a :class:`JointTarget` over a trajectory, ``self._ref``
    (the parameters' quintic move from the run's start, or the reference override)."""

    family: ClassVar[Family] = "tracking"
    reference_kind: ClassVar[ReferenceKind] = "joint_trajectory"
    _ref: JointTarget

    def resolve_reference(self, q0: F64, reference: Any) -> JointTarget:
        p = self.params
        if reference is None:
            traj: Any = JointInterpolation(q0, np.array(p.qf), p.move_duration, "quintic")
        elif hasattr(reference, "evaluate"):
            traj = reference
            check_trajectory(traj)
        else:
            qf = joint_vector(reference, "reference (qf)", _TWO_PI)
            traj = JointInterpolation(q0, qf, p.move_duration, "quintic")
        self._ref = JointTarget(trajectory=traj)
        return self._ref

    def _reference(self, t: Any) -> tuple[F64, F64, F64]:
        """(qd, dqd, ddqd) at a scalar ``t`` [s], each (6,), or on a grid (N,), each (N, 6)."""
        if isinstance(t, float | int) or np.ndim(t) == 0:  # floats first: np.ndim costs more
            return self._ref.at(float(t))
        return self._ref.sample(np.asarray(t, dtype=np.float64))


class FFWPD(Tracking):
    """Inverse-dynamics feedforward + PD (section 4.2.1).

    ``u = u_hat_d + Kp e + Kd de`` with ``u_hat_d = M_hat(qd) ddqd + n_hat(qd, dqd)``.
    """

    Params = FFWPDParams
    about = About(
        "ffw_pd",
        "4.2.1",
        "Inverse-dynamics feedforward + PD",
        r"u = \hat u_d + K_P (q_d - q) + K_D (\dot q_d - \dot q),\quad "
        r"\hat u_d = \hat M(q_d)\ddot q_d + \hat n(q_d, \dot q_d)",
        "Feedforward of the model's inverse dynamics along the reference plus a joint PD.",
    )

    def torque(self, t: Any, q: F64, dq: F64, z: F64) -> F64:
        k = self.k
        qd, dqd, ddqd = self._reference(t)
        return self._rnea(qd, dqd, ddqd) + k.kp * (qd - q) + k.kd * (dqd - dq)

    def jacobian(self, t: float, q: F64, dq: F64, z: F64) -> tuple[F64, F64, F64]:
        return self._pd_jacobian()


class FFWVariablePD(Tracking):
    """Inverse-dynamics feedforward + variable PD (section 4.2.2).

    ``u = u_hat_d + M_hat(qd) [Kp e + Kd de]``: the PD action is scaled by the model's
    inertia along the reference.
    """

    Params = AccelPDParams
    about = About(
        "ffw_variable_pd",
        "4.2.2",
        "Inverse-dynamics feedforward + variable PD",
        r"u = \hat u_d + \hat M(q_d)[K_P (q_d - q) + K_D (\dot q_d - \dot q)]",
        "Feedforward of the model's inverse dynamics plus a PD scaled by M_hat(qd).",
    )

    def torque(self, t: Any, q: F64, dq: F64, z: F64) -> F64:
        k = self.k
        qd, dqd, ddqd = self._reference(t)
        # RNEA(qd, dqd, ddqd + v) = u_hat_d + M_hat(qd) v: one pass gives both terms.
        return self._rnea(qd, dqd, ddqd + k.kp * (qd - q) + k.kd * (dqd - dq))

    def jacobian(self, t: float, q: F64, dq: F64, z: F64) -> tuple[F64, F64, F64]:
        p = self.params
        Md = self.dyn.crba_unchecked(self._ref.at(t)[0])
        return -p.kp * Md, -p.kd * Md, np.zeros((6, 0))


class FBLPD(Tracking):
    """Feedback linearization + [PD + FFW] (section 4.2.3).

    ``u = M_hat(q) [ddqd + Kp e + Kd de] + n_hat(q, dq)``, computed as one RNEA pass.
    """

    Params: ClassVar[type[ControllerParams]] = AccelPDParams  # a variant below has its own
    about = About(
        "fbl_pd",
        "4.2.3",
        "Feedback linearization + PD + feedforward",
        r"u = \hat M(q)[\ddot q_d + K_P (q_d - q) + K_D (\dot q_d - \dot q)] + \hat n(q, \dot q)",
        "Computed torque: exact linearization with an exact model; a model error leaves an "
        "offset Kp^-1 M_hat^-1 (g - g_hat) at rest.",
    )

    def _command(self, t: Any, q: F64, dq: F64, z: F64) -> F64:
        k = self.k
        qd, dqd, ddqd = self._reference(t)
        return ddqd + k.kp * (qd - q) + k.kd * (dqd - dq)

    def torque(self, t: Any, q: F64, dq: F64, z: F64) -> F64:
        return self._rnea(q, dq, self._command(t, q, dq, z))

    def jacobian(self, t: float, q: F64, dq: F64, z: F64) -> tuple[F64, F64, F64]:
        p = self.params
        a = self._command(t, q, dq, z)
        dtq, dtv, M = pin.computeRNEADerivatives(self._pmodel, self._pdata, q, dq, a)
        M = np.triu(M) + np.triu(M, 1).T
        tz = self._tz(M)
        return dtq - p.kp * M, dtv - p.kd * M, tz

    def _tz(self, M: F64) -> F64:
        return np.zeros((6, 0))


class FBLPID(FBLPD):
    """Feedback linearization + [PID + FFW] (section 4.2.4).

    ``u = M_hat(q) [ddqd + Kp e + Kd de + Ki z] + n_hat(q, dq)``, ``z = int_0^t e dt`` (6,).
    """

    Params = AccelPIDParams
    n_states = 6
    about = About(
        "fbl_pid",
        "4.2.4",
        "Feedback linearization + PID + feedforward",
        r"u = \hat M(q)[\ddot q_d + K_P (q_d - q) + K_D (\dot q_d - \dot q) "
        r"+ K_I \int_0^t (q_d - q)\,d\tau] + \hat n(q, \dot q)",
        "Computed torque with an integral action: removes the offset of a model error.",
        ("z: integral of qd - q [rad s] (continuous, 6)",),
    )

    def _command(self, t: Any, q: F64, dq: F64, z: F64) -> F64:
        return super()._command(t, q, dq, z) + self.k.ki * z

    def _tz(self, M: F64) -> F64:
        return self.params.ki * M

    def state_derivative(self, t: float, q: F64, dq: F64, z: F64) -> F64:
        return self._ref.at(t)[0] - q

    def state_jacobian(self, t: float, q: F64, dq: F64, z: F64) -> tuple[F64, F64, F64]:
        return -_EYE, np.zeros((6, 6)), np.zeros((6, 6))
