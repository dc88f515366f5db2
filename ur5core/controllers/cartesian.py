"""Cartesian regulation of the flange (report section 4.3).

Target: the flange position ``p_d = [0.1, 0.2, 0.3]`` m in the base frame (DH frame 0).
``p`` is the flange origin, ``J`` the geometric Jacobian (rows ``[v; w]``, base frame),
``Jv`` its first three rows; both from the controller model's kinematics (Pinocchio's frame
``flange``, which agrees with :func:`ur5core.kinematics.fk` and ``jacobian``).

Runs start by default from :data:`Q0_CARTESIAN` ``= [0, -pi/2, pi/2, -pi/2, -pi/2, 0]``, the
UR "home" posture: regular (``s3 = 1``, ``s5 = -1``, shoulder factor -0.49 m), unlike
``q = 0``, which is doubly singular (``s3 = s5 = 0``).

``task_p_joint_d`` and ``task_pd`` control the 3-D position only; the arm's three remaining
degrees of freedom are free (``task_pd`` damps only the task-space velocity, so self-motions
are undamped; the optional ``kd_joint`` adds joint damping). ``io_fbl`` controls the full
6-D pose (orientation held at the start's unless the reference is a 4x4 pose), so ``J`` is
square and there are no internal dynamics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray
from scipy.linalg.lapack import dgesv as _dgesv

from .. import kinematics
from ..transforms import cross_columns, rotation_log_unchecked
from .base import About, Controller, Family, ReferenceKind
from .params import ControllerParams, param
from .targets import (
    P_BOUND,
    PD_REPORT,
    CartesianTarget,
    cartesian_reference,
    check_cartesian_target,
)

__all__ = ["Q0_CARTESIAN", "Cartesian", "IOFeedbackLinearization", "TaskPD", "TaskPJointD"]

F64 = NDArray[np.float64]
_EYE = np.eye(6)
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_ZERO6 = np.zeros(6)

#: Default start of the Cartesian runs: the UR home posture, away from every singularity.
Q0_CARTESIAN = (0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0)


def _running_sum(x: F64) -> F64:
    """``x`` summed cumulatively over axis 0, in place: ``np.cumsum(x, axis=0)`` (the same
    additions in the same order), which is about ten times slower on (6, 3, N) arrays (timed at
    N = 5001: 340 us against 32)."""
    for i in range(1, x.shape[0]):
        np.add(x[i], x[i - 1], out=x[i])
    return x


def _pd() -> Any:
    return param(
        PD_REPORT, "vector3", -P_BOUND, P_BOUND, "m", "flange position set-point p_d (base)"
    )


@dataclass(frozen=True)
class TaskPJointDParams(ControllerParams):
    """Section 4.3.1: task-space stiffness, joint damping."""

    kp: float = param(2000.0, "float", 0.0, 1e6, "N/m", "task-space stiffness Kp")
    kd: float = param(20.0, "float", 0.0, 1e4, "N m s/rad", "joint damping Kd")
    p_d: tuple[float, ...] = _pd()


@dataclass(frozen=True)
class TaskPDParams(ControllerParams):
    """Section 4.3.2: task-space stiffness and damping."""

    kp: float = param(200.0, "float", 0.0, 1e6, "N/m", "task-space stiffness Kp")
    kd: float = param(20.0, "float", 0.0, 1e5, "N s/m", "task-space damping Kd")
    kd_joint: float = param(
        0.0, "float", 0.0, 1e4, "N m s/rad", "optional joint damping of the self-motions"
    )
    p_d: tuple[float, ...] = _pd()


@dataclass(frozen=True)
class IOFBLParams(ControllerParams):
    """Section 4.3.3: input/output linearization of the 6-D flange pose."""

    kp: float = param(100.0, "float", 0.0, 1e5, "1/s^2", "pose stiffness Kp (position, angle)")
    kd: float = param(20.0, "float", 0.0, 1e4, "1/s", "pose damping Kd")
    p_d: tuple[float, ...] = _pd()
    damping: float = param(
        0.05, "float", 0.0, 1.0, "", "largest damping mu of the damped inverse of J"
    )
    singular_threshold: float = param(
        0.02, "float", 1e-6, 1.0, "", "smallest singular value of J below which mu > 0"
    )


class Cartesian(Controller):
    """Base of the Cartesian family: the target (``self._p_d`` (3,) [m], ``self._R_d``
    (3, 3), the start's orientation unless the reference gives one, both in
    ``self._target``) and the flange kinematics of the controller's model."""

    family: ClassVar[Family] = "cartesian"
    reference_kind: ClassVar[ReferenceKind] = "cartesian_point"
    _target: CartesianTarget
    _p_d: F64
    _R_d: F64

    def __init__(self, params: ControllerParams, model: Any = None) -> None:
        super().__init__(params, model)
        self._fid = self._pmodel.getFrameId("flange")

    def default_q0(self) -> F64:
        return np.array(Q0_CARTESIAN)

    def resolve_reference(self, q0: F64, reference: Any) -> CartesianTarget:
        if reference is None:
            p_d, R_d = np.array(self.params.p_d), None
        else:
            p_d, R_d = cartesian_reference(reference)
        p_d, R_d = check_cartesian_target(p_d, R_d)
        if R_d is None:
            R_d = kinematics.fk(self.model, q0)[:3, :3]
        self._p_d, self._R_d = p_d, np.array(R_d, dtype=float)
        self._target = CartesianTarget(p_d=p_d, R_d=self._R_d)
        return self._target

    def _pose_jacobian(self, q: F64) -> tuple[F64, F64, F64]:
        """(p (3,), R (3, 3), J (6, 6)) of the flange at one configuration."""
        model, data, fid = self._pmodel, self._pdata, self._fid
        J = pin.computeFrameJacobian(model, data, q, fid, _LWA)
        M = pin.updateFramePlacement(model, data, fid)
        return M.translation, M.rotation, J

    def _batch_kin(self, q: F64) -> tuple[F64, F64]:
        """(p (3, N), Jv (6, 3, N): column j of Jv, z_{j-1} x (p - o_{j-1})) by the batched
        numpy kinematics, in the (3, N) layout of :func:`kinematics.frame_axes_unchecked`."""
        _, _, z, o = kinematics.frame_axes_unchecked(self.model, q)
        return o[6], cross_columns(z[:6], o[6] - o[:6])


class TaskPJointD(Cartesian):
    """P in task space, D and g in joint space (section 4.3.1).

    ``u = Jv^T Kp (p_d - p) - Kd dq + g_hat(q)``. The report uses Kp = 2000 here (its 4.3.2
    says "Kp = 200 (one tenth of the previous section)").
    """

    Params = TaskPJointDParams
    about = About(
        "task_p_joint_d",
        "4.3.1",
        "P in task space, D and g in joint space",
        r"u = J_v^T(q) K_P (p_d - p) - K_D \dot q + \hat g(q)",
        "A task-space spring on the flange position, joint damping, gravity compensation.",
    )

    def torque(self, t: Any, q: F64, dq: F64, z: F64) -> F64:
        kp, kd = self.params.kp, self.params.kd
        if q.ndim == 1:
            p, _, J = self._pose_jacobian(q)
            # f . Jv is Jv^T f (bitwise), without the transposed view's slower matmul
            return (kp * (self._p_d - p)).dot(J[:3]) - self.k.kd * dq + self._gravity(q)
        p, Jv = self._batch_kin(q)
        f = kp * (self._p_d[:, None] - p)
        return (Jv * f).sum(axis=1).T - kd * dq + self._gravity(q)

    def jacobian(self, t: float, q: F64, dq: F64, z: F64) -> tuple[F64, F64, F64]:
        kp, kd = self.params.kp, self.params.kd
        _, _, J = self._pose_jacobian(q)
        Jv = J[:3]
        tq = self._gravity_gradient(q) - kp * (Jv.T @ Jv)
        return tq, -kd * _EYE, np.zeros((6, 0))


class TaskPD(Cartesian):
    """P and D in task space, g in joint space (section 4.3.2).

    ``u = Jv^T [Kp (p_d - p) - Kd dp] + g_hat(q) - kd_joint dq`` with ``dp = Jv dq``. The
    report prints the law of 4.3.1 again; its title and text ("P and D in task space") say
    this one. ``kd_joint`` is 0 in the report's law.
    """

    Params = TaskPDParams
    about = About(
        "task_pd",
        "4.3.2",
        "P and D in task space, g in joint space",
        r"u = J_v^T(q)[K_P (p_d - p) - K_D \dot p] + \hat g(q),\quad \dot p = J_v(q)\dot q",
        "A task-space spring and damper on the flange position, gravity compensation.",
    )

    def torque(self, t: Any, q: F64, dq: F64, z: F64) -> F64:
        pr = self.params
        if q.ndim == 1:
            p, _, J = self._pose_jacobian(q)
            Jv = J[:3]
            f = pr.kp * (self._p_d - p) - pr.kd * Jv.dot(dq)
            tau = f.dot(Jv) + self._gravity(q)
            return tau - self.k.kd_joint * dq if pr.kd_joint else tau
        p, Jvb = self._batch_kin(q)
        dp = (Jvb * dq.T[:, None]).sum(axis=0)
        f = pr.kp * (self._p_d[:, None] - p) - pr.kd * dp
        return (Jvb * f).sum(axis=1).T + self._gravity(q) - pr.kd_joint * dq

    def jacobian(self, t: float, q: F64, dq: F64, z: F64) -> tuple[F64, F64, F64]:
        pr = self.params
        _, _, J = self._pose_jacobian(q)
        JtJ = J[:3].T @ J[:3]
        tq = self._gravity_gradient(q) - pr.kp * JtJ
        return tq, -pr.kd * JtJ - pr.kd_joint * _EYE, np.zeros((6, 0))


class IOFeedbackLinearization(Cartesian):
    """Input/output feedback linearization of the 6-D flange pose (section 4.3.3).

    ``u = M_hat(q) J^-1(q) (a - dJ dq) + n_hat(q, dq)`` with
    ``a = ddx_d + Kd (dx_d - dx) + Kp (x_d - x)`` on the pose: position error ``p_d - p``,
    orientation error the rotation vector ``log(R_d R^T)`` (base frame), ``dx = J dq``, and a
    set-point (``dx_d = ddx_d = 0``). ``dJ dq`` is the flange's classical acceleration at
    ``ddq = 0`` (Pinocchio). ``J^-1`` is the damped inverse ``V diag(s / (s^2 + mu^2)) U^T``
    with ``mu^2 = (1 - (s_min / eps)^2) mu_max^2`` below the threshold ``eps`` and 0 above
    (Nakamura and Hanafusa), so the law stays bounded near singularities.
    """

    Params = IOFBLParams
    about = About(
        "io_fbl",
        "4.3.3",
        "Input/output feedback linearization (6-D pose)",
        r"u = \hat M(q) J^{-1}(q)\,(a - \dot J \dot q) + \hat n(q, \dot q),\quad "
        r"a = \ddot x_d + K_D(\dot x_d - \dot x) + K_P(x_d - x)",
        "Linearizes the flange pose dynamics to x'' = a; the report's Simulink could not run "
        "it beyond a few milliseconds, here it runs its whole duration.",
    )

    def __init__(self, params: ControllerParams, model: Any = None) -> None:
        super().__init__(params, model)
        # [I | b] of the LU solve in _accel (column 6 takes b)
        self._lu_rhs = np.asfortranarray(np.hstack([_EYE, np.zeros((6, 1))]))
        self._ur_layout = kinematics.has_ur_layout(self.model)

    def _accel(self, q: F64, dq: F64) -> F64:
        pr = self.params
        model, data, fid = self._pmodel, self._pdata, self._fid
        pin.forwardKinematics(model, data, q, dq, _ZERO6)
        M = pin.updateFramePlacement(model, data, fid)
        drift = pin.getFrameClassicalAcceleration(model, data, fid, _LWA).vector
        J = pin.computeFrameJacobian(model, data, q, fid, _LWA)
        e = np.empty(6)
        e[:3] = self._p_d - M.translation
        e[3:] = pin.log3(self._R_d.dot(M.rotation.T))
        b = self.k.kp * e - self.k.kd * J.dot(dq) - drift  # dot: as @, about half the cost
        # Where J is certainly regular (1 / |J^-1|_F, a lower bound of s_min, reaches eps) the
        # damping is 0 and the damped inverse is J^-1: one LU solve of J [X, x] = [I, b] gives
        # both (LAPACK's dgesv, about a tenth of numpy's SVD on a 6x6); the SVD only elsewhere.
        rhs = self._lu_rhs
        rhs[:, 6] = b
        _, _, x, info = _dgesv(J, rhs)
        if info == 0:
            inv = x[:, :6].ravel(order="F")
            if inv @ inv * (pr.singular_threshold * pr.singular_threshold) <= 1.0:
                return x[:, 6]
        return self._damped_svd(J, b)

    def _damped_svd(self, J: F64, b: F64) -> F64:
        """``V diag(s / (s^2 + mu^2)) U^T b`` (6,) with the damping law of the class docstring."""
        U, s, Vt = np.linalg.svd(J)
        mu2 = self._mu2(s[-1])
        return Vt.T @ ((s / (s * s + mu2)) * (U.T @ b))

    def _mu2(self, smin: Any) -> Any:
        """``mu^2`` of the damping law (class docstring) at the smallest singular value(s)."""
        eps, mu_max = self.params.singular_threshold, self.params.damping
        return np.where(smin < eps, (1.0 - (smin / eps) ** 2) * mu_max**2, 0.0)

    def _accel_batch(self, q: F64, dq: F64) -> F64:
        """:meth:`_accel` for (N, 6) inputs with ur5core's numpy kinematics, vectors in the
        (3, N) layout of :func:`kinematics.frame_axes_unchecked` (index 0: joint or frame).

        ``dJ dq`` from the frames: with ``w_j`` the angular velocity of DH frame j and
        ``v_j`` the velocity of its origin, column i of ``dJ/dt`` is
        ``[dz x (o_6 - o) + z x (v_6 - v); dz]`` at ``(z, o, dz) = (z_{i-1}, o_{i-1},
        w_{i-1} x z_{i-1})``; ``J dq`` is ``(v_6, w_6)``.
        """
        pr = self.params
        n = q.shape[0]
        x_e, y_e, z_all, o = kinematics.frame_axes_unchecked(self.model, q)
        z, o_e = z_all[:6], o[6]
        dqc = np.ascontiguousarray(dq.T)[:, None]  # (6, 1, N)
        w = _running_sum(z * dqc)  # w_1 .. w_6
        v = np.empty((7, 3, n))  # v_0 .. v_6
        v[0] = 0.0
        v[1:] = _running_sum(cross_columns(w, o[1:] - o[:6]))
        dz = np.empty((6, 3, n))
        dz[0] = 0.0  # w_0 = 0
        dz[1:] = cross_columns(w[:5], z[1:])
        arm = o_e - o[:6]
        lin = cross_columns(dz, arm) + cross_columns(z, v[6] - v[:6])
        # R_d R^T: row k of R^T is the flange's axis k
        E = np.tensordot(self._R_d, np.stack([x_e, y_e, z_all[6]]), axes=(1, 0))  # (3, 3, N)
        b = np.empty((6, n))
        b[:3] = pr.kp * (self._p_d[:, None] - o_e) - pr.kd * v[6] - (lin * dqc).sum(axis=0)
        b[3:] = pr.kp * rotation_log_unchecked(E.transpose(2, 0, 1)).T - pr.kd * w[5]
        b[3:] -= (dz * dqc).sum(axis=0)
        # Where J is regular (no damping) the damped inverse is J^-1. A row is certainly
        # regular when 1 / |J^-1|_F (a lower bound of s_min) reaches eps: those take J^-1 b,
        # the SVD only the others (the batched SVD costs several times the inverse). J^-1 of
        # the UR layout in closed form (6, 6, N); LAPACK's batched inverse (N, 6, 6) else.
        eps = pr.singular_threshold
        J: F64 | None = None
        if self._ur_layout:
            inv = kinematics.ur_jacobian_inverse_unchecked(z_all, o)
            near = ~(np.sqrt(np.einsum("kmn,kmn->n", inv, inv)) * eps <= 1.0)
            out = np.einsum("kmn,mn->nk", inv, b)
        else:
            J = self._jacobians(z, arm)
            try:
                inv_n = np.linalg.inv(J)
                near = ~(np.sqrt(np.einsum("nij,nij->n", inv_n, inv_n)) * eps <= 1.0)
            except np.linalg.LinAlgError:  # an exactly singular row
                inv_n, near = J, np.ones(n, dtype=bool)
            out = np.einsum("nij,jn->ni", inv_n, b)
        if near.any():
            J = self._jacobians(z, arm) if J is None else J
            U, sv, Vt = np.linalg.svd(J[near])
            c = (sv / (sv * sv + self._mu2(sv[:, -1])[:, None])) * np.einsum(
                "nji,jn->ni", U, b[:, near]
            )
            out[near] = np.einsum("nji,nj->ni", Vt, c)
        return out

    @staticmethod
    def _jacobians(z: F64, arm: F64) -> F64:
        """(N, 6, 6) Jacobians from the joint axes ``z`` and the arms ``o_6 - o`` (6, 3, N)."""
        J = np.empty((z.shape[2], 6, 6))
        J[:, :3] = cross_columns(z, arm).transpose(2, 1, 0)
        J[:, 3:] = z.transpose(2, 1, 0)
        return J

    def torque(self, t: Any, q: F64, dq: F64, z: F64) -> F64:
        if q.ndim == 1:
            return self._rnea(q, dq, self._accel(q, dq))
        return self._rnea(q, dq, self._accel_batch(q, dq))

    def jacobian(self, t: float, q: F64, dq: F64, z: F64) -> tuple[F64, F64, F64]:
        pr = self.params
        M = self.dyn.crba_unchecked(q)
        # With J invertible, J^-1 (k J) = k I: the linearized loop is M (-Kp dq - Kd d dq).
        return self._gravity_gradient(q) - pr.kp * M, -pr.kd * M, np.zeros((6, 0))
