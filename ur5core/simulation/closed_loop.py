"""The closed loop as an ODE for the stiff solver: its right-hand side and analytic Jacobian.

The state is ``y = (q, dq, z)`` (``z``: the controller's continuous states, e.g. the PID
integral), of size ``12 + n_z``, and

    dy/dt = (dq, ABA_plant(q, dq, tau(t, q, dq, z)), dz/dt(t, q, dq, z)).

The Jacobian chains Pinocchio's ABA derivatives of the plant (with the friction slope of
:meth:`~ur5core.dynamics.RigidBodyModel.friction_slope_unchecked`) with the controller's
``d tau / d(q, dq, z)``. With a sampled controller (zero-order hold) ``tau`` and ``dz/dt``
are constants between samples, so they contribute no partial derivatives.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..controllers.base import Controller
from ..dynamics import RigidBodyModel
from ..params import UR5Params
from .schedule import ZeroOrderHold

__all__ = ["END_STOP_DAMPING", "END_STOP_STIFFNESS", "ClosedLoop"]

F64 = NDArray[np.float64]

END_STOP_STIFFNESS = 1e5
"""Stiffness of the optional joint end stop [N m/rad]: 150 N m (the UR5's largest tau_max)
pushes a joint 1.5 mrad past its limit. A penalty model of a hard stop, not UR's controller
(which brakes the arm before a joint reaches its limit)."""

END_STOP_DAMPING = 1000.0
"""Damping of the end stop while a joint is past its limit [N m s/rad]: about critical for a
joint inertia of 2.5 kg m^2 (the base with the arm stretched) against
:data:`END_STOP_STIFFNESS`, overdamped for the wrist; it absorbs the impact."""


class ClosedLoop:
    """The plant ``plant`` under ``controller``, continuous or sampled.

    Attributes:
        controller: the control law (reset by the caller).
        dynamics: the plant's :class:`~ur5core.dynamics.RigidBodyModel`.
        size: the state's length ``12 + n_z``.
        hold: the held controller output when sampled (``sample`` fills it), else None.
        evaluations, jacobian_evaluations: how often the solver called :meth:`derivative`
            and :meth:`jacobian`.
    """

    def __init__(
        self,
        plant: UR5Params,
        controller: Controller,
        *,
        torque_limits: bool,
        sampled: bool,
        joint_limits: bool = False,
    ) -> None:
        self.controller = controller
        self.dynamics = RigidBodyModel(plant)
        # The ABA derivatives get a workspace of their own, apart from the dynamics' one.
        self._model = self.dynamics.model
        self._data = self._model.createData()
        self._limit = np.array(plant.tau_max) if torque_limits else None
        self._n_z = controller.n_states
        self.size = 12 + self._n_z
        self.hold = ZeroOrderHold() if sampled else None
        self.evaluations = 0
        self.jacobian_evaluations = 0
        # d(dq)/d(dq) = I in every Jacobian: a template copied per call
        self._jacobian0 = np.zeros((self.size, self.size))
        self._jacobian0[:6, 6:12] = np.eye(6)
        self._no_z = np.zeros(0)
        self._stops = (np.array(plant.q_min), np.array(plant.q_max)) if joint_limits else None
        # Pinocchio's ABA bound to the plant's workspace when no friction enters
        self._aba = self.dynamics.aba_unchecked

    def initial_state(self, q0: F64, dq0: F64) -> F64:
        """(12 + n_z,) ``y(0)`` from ``q0``, ``dq0`` (6,) and the controller's initial states."""
        return np.concatenate([q0, dq0, self.controller.initial_state(q0, dq0)])

    def torque(self, t: Any, q: F64, dq: F64, z: F64) -> F64:
        """The law's torque [N m], clipped to the plant's ``tau_max`` with torque limits.

        Single (t float, (6,) arrays) or batched ((m,) times, (m, 6) states).
        """
        tau = self.controller.torque(t, q, dq, z)
        if self._limit is not None:
            tau = np.clip(tau, -self._limit, self._limit)
        return tau

    def sample(self, t: float, y: F64) -> None:
        """Take the sampled controller's sample at ``t`` into :attr:`hold`."""
        assert self.hold is not None
        q, dq, z = y[:6], y[6:12], y[12:]
        tau = self.torque(t, q, dq, z)
        dz = self.controller.state_derivative(t, q, dq, z) if self._n_z else np.zeros(0)
        self.hold.hold(tau, dz)

    def end_stop(self, q: F64, dq: F64) -> tuple[F64, F64, F64]:
        """The end stop's torque [N m] on each joint past ``[q_min, q_max]`` (zero inside),
        and its diagonal slopes d tau / dq, d tau / d dq, all (6,); zeros without end stops.

        ``tau = -K (q - q_lim) - D dq`` while past the limit: continuous in ``q`` at the limit,
        the damping switched on with the contact (a Kelvin-Voigt stop).
        """
        zero = np.zeros(6)
        if self._stops is None:
            return zero, zero, zero
        lo, hi = self._stops
        pen = np.where(q > hi, q - hi, np.where(q < lo, q - lo, 0.0))
        past = (pen != 0.0).astype(float)
        tau = -END_STOP_STIFFNESS * pen - END_STOP_DAMPING * dq * past
        return tau, -END_STOP_STIFFNESS * past, -END_STOP_DAMPING * past

    def derivative(self, t: float, y: F64) -> F64:
        """(12 + n_z,) ``dy/dt`` (a fresh array: the solvers keep it).

        The solver's hot path (one call per evaluation): no validation, the plant's ABA
        called directly when it has no friction, one ``concatenate`` for the result.
        """
        self.evaluations += 1
        q, dq = y[:6], y[6:12]
        hold = self.hold
        if hold is not None:
            tau = hold.tau
        else:
            tau = self.controller.torque(t, q, dq, y[12:] if self._n_z else self._no_z)
            if self._limit is not None:
                tau = np.clip(tau, -self._limit, self._limit)
        if self._stops is not None:
            tau = tau + self.end_stop(q, dq)[0]
        ddq = self._aba(q, dq, tau)
        if not self._n_z:
            return np.concatenate((dq, ddq))
        if hold is not None:
            return np.concatenate((dq, ddq, hold.dz))
        return np.concatenate((dq, ddq, self.controller.state_derivative(t, q, dq, y[12:])))

    def jacobian(self, t: float, y: F64) -> F64:
        """(12 + n_z, 12 + n_z) ``d(dy/dt) / dy``."""
        self.jacobian_evaluations += 1
        q, dq, z = y[:6], y[6:12], y[12:]
        J = self._jacobian0.copy()
        tau = self.hold.tau if self.hold is not None else self.torque(t, q, dq, z)
        if self._stops is None:
            ddq_dq, ddq_dv, minv = self._plant_derivatives(q, dq, tau)
        else:
            stop, stop_q, stop_dq = self.end_stop(q, dq)
            ddq_dq, ddq_dv, minv = self._plant_derivatives(q, dq, tau + stop)
            ddq_dq = ddq_dq + minv * stop_q[None, :]
            ddq_dv = ddq_dv + minv * stop_dq[None, :]
        if self.hold is not None:
            J[6:12, :6] = ddq_dq
            J[6:12, 6:12] = ddq_dv
            return J
        tq, tdq, tz = self.controller.jacobian(t, q, dq, z)
        if self._limit is not None:
            # a clipped torque does not move with the state
            free = (np.abs(tau) < self._limit).astype(float)[:, None]
            tq, tdq, tz = tq * free, tdq * free, tz * free
        J[6:12, :6] = ddq_dq + minv.dot(tq)  # ndarray.dot: the same product as @, cheaper
        J[6:12, 6:12] = ddq_dv + minv.dot(tdq)
        if self._n_z:
            J[6:12, 12:] = minv.dot(tz)
            zq, zdq, zz = self.controller.state_jacobian(t, q, dq, z)
            J[12:, :6], J[12:, 6:12], J[12:, 12:] = zq, zdq, zz
        return J

    def _plant_derivatives(self, q: F64, dq: F64, tau: F64) -> tuple[F64, F64, F64]:
        """``d ddq / dq``, ``d ddq / d dq`` (6, 6) at the applied ``tau``, and ``M^-1`` (6, 6).

        Friction ``tau_f(dq)`` enters as ``ddq = ABA(q, dq, tau - tau_f(dq))``, so its slope
        (diagonal) adds ``-M^-1 diag(d tau_f / d dq)`` to the velocity derivative.
        """
        dynamics = self.dynamics
        tau_a = tau
        if dynamics.has_friction:
            tau_a = tau - dynamics.friction_unchecked(dq)
        ddq_dq, ddq_dv, minv = pin.computeABADerivatives(self._model, self._data, q, dq, tau_a)
        if dynamics.has_friction:
            ddq_dv = ddq_dv - minv * dynamics.friction_slope_unchecked(dq)[None, :]
        return ddq_dq, ddq_dv, minv
