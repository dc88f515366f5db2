"""``UR5``: the convenience object that bundles a :class:`UR5Params` with the algorithms.

The algorithms are free functions of (params, inputs) in their own modules; this class only
holds the description and the (lazily built) Pinocchio workspace so that users can write
``robot.fk(q)``.
"""

from __future__ import annotations

from functools import cached_property
from typing import TYPE_CHECKING, Any

from numpy.typing import ArrayLike, NDArray

from . import kinematics
from .errors import InvalidParameterError
from .params import UR5Params, default_params

if TYPE_CHECKING:
    from .clearance import PathClearance
    from .collision import Collision, Environment
    from .dynamics import RigidBodyModel
    from .ik import BranchCollision, IKSolutions
    from .regressor import BaseParameters, Identification
    from .singularity import Singularity

__all__ = ["UR5"]


class UR5:
    """A UR5 arm: ``UR5()`` for the defaults, ``UR5(params)`` for any other description."""

    def __init__(self, params: UR5Params | None = None) -> None:
        if params is not None and not isinstance(params, UR5Params):
            raise InvalidParameterError(f"UR5(params) needs a UR5Params, got {params!r}")
        self.params = default_params() if params is None else params

    def __repr__(self) -> str:
        return f"UR5(masses={self.params.masses.tolist()})"

    # -- kinematics ------------------------------------------------------------------------

    def fk(self, q: ArrayLike) -> NDArray:
        """(..., 6) -> (..., 4, 4) ``T_base_flange``."""
        return kinematics.fk(self.params, q)

    def frames(self, q: ArrayLike) -> NDArray:
        """(..., 6) -> (..., 7, 4, 4) ``T_base_i`` for DH frames 0..6."""
        return kinematics.frames(self.params, q)

    def jacobian(self, q: ArrayLike) -> NDArray:
        """(..., 6) -> (..., 6, 6) geometric Jacobian, rows [v; w], base frame."""
        return kinematics.jacobian(self.params, q)

    def ik(self, T: ArrayLike, q6_ref: ArrayLike = 0.0) -> IKSolutions:
        """All eight closed-form IK branches of ``T_base_flange`` (..., 4, 4)."""
        from . import ik

        return ik.ik(self.params, T, q6_ref=q6_ref)

    def ik_nearest(
        self,
        T: ArrayLike,
        q_ref: ArrayLike,
        *,
        collision_free: bool = False,
        environment: Environment | None = None,
    ) -> NDArray:
        """(..., 6): the valid IK solution closest to ``q_ref`` (2 pi aware, within limits;
        free of collision with ``environment`` when ``collision_free``)."""
        from . import ik

        return ik.ik_nearest(
            self.params, T, q_ref, collision_free=collision_free, environment=environment
        )

    def branch(self, q: ArrayLike) -> NDArray:
        """(...) int branch index in 0..7 of configurations ``q``."""
        from . import ik

        return ik.branch(self.params, q)

    def singularity(self, q: ArrayLike, **thresholds: float) -> Singularity:
        """det J, its three factors, manipulability, condition number, nearness flags."""
        from . import singularity

        return singularity.singularity(self.params, q, **thresholds)

    def collision(
        self, q: ArrayLike, environment: Environment | None = None, margin: float = 0.0
    ) -> Collision:
        """Self, floor and box distances of ``q`` (..., 6); see :mod:`ur5core.collision`."""
        from . import collision

        return collision.collision(self.params, q, environment, margin=margin)

    def ik_collision(
        self, solutions: IKSolutions, environment: Environment | None = None, margin: float = 0.0
    ) -> BranchCollision:
        """The collision state of the valid slots of ``ik(...)`` solutions, (..., 8)."""
        from . import ik

        return ik.ik_collision(self.params, solutions, environment, margin=margin)

    def path_clearance(
        self, path: Any, environment: Environment | None = None, **options: Any
    ) -> PathClearance:
        """First colliding sample and smallest distance along a path; see
        :func:`ur5core.clearance.path_clearance` (``t``, ``margin``, ``tol``, ``max_checks``)."""
        from . import clearance

        return clearance.path_clearance(self.params, path, environment, **options)

    # -- dynamics --------------------------------------------------------------------------

    @cached_property
    def dynamics(self) -> RigidBodyModel:
        """The Pinocchio model built from ``params`` (built on first use)."""
        from .dynamics import RigidBodyModel

        return RigidBodyModel(self.params)

    def mass_matrix(self, q: ArrayLike) -> NDArray:
        """(..., 6) -> (..., 6, 6) joint-space inertia matrix M(q)."""
        return self.dynamics.mass_matrix(q)

    def coriolis(self, q: ArrayLike, dq: ArrayLike) -> NDArray:
        """(..., 6, 6) Christoffel-symbol Coriolis matrix C(q, dq); dM/dt - 2C is skew."""
        return self.dynamics.coriolis(q, dq)

    def gravity(self, q: ArrayLike) -> NDArray:
        """(..., 6) gravity torque g(q) = dV/dq."""
        return self.dynamics.gravity(q)

    def inverse_dynamics(self, q: ArrayLike, dq: ArrayLike, ddq: ArrayLike) -> NDArray:
        """(..., 6) tau = M ddq + C dq + g (+ friction)."""
        return self.dynamics.inverse_dynamics(q, dq, ddq)

    def forward_dynamics(self, q: ArrayLike, dq: ArrayLike, tau: ArrayLike) -> NDArray:
        """(..., 6) ddq solving M ddq = tau - C dq - g (- friction)."""
        return self.dynamics.forward_dynamics(q, dq, tau)

    def kinetic_energy(self, q: ArrayLike, dq: ArrayLike) -> NDArray:
        """(...) kinetic energy [J]."""
        return self.dynamics.kinetic_energy(q, dq)

    def potential_energy(self, q: ArrayLike) -> NDArray:
        """(...) gravitational potential energy [J]."""
        return self.dynamics.potential_energy(q)

    # -- linear parametrisation ------------------------------------------------------------

    def regressor(self, q: ArrayLike, dq: ArrayLike, ddq: ArrayLike) -> NDArray:
        """(..., 6, 60) Y with ``Y @ parameter_vector() == inverse_dynamics``."""
        from . import regressor

        return regressor.regressor(self.params, q, dq, ddq)

    def parameter_vector(self) -> NDArray:
        """(60,) standard inertial parameters, order documented in ``ur5core.regressor``."""
        from . import regressor

        return regressor.parameter_vector(self.params)

    def base_parameters(self) -> BaseParameters:
        """The identifiable base parameters (QR with column pivoting)."""
        from . import regressor

        return regressor.base_parameters(self.params)

    def identify(
        self, q: ArrayLike, dq: ArrayLike, ddq: ArrayLike, tau: ArrayLike
    ) -> Identification:
        """Least-squares estimate of the base parameters from samples."""
        from . import regressor

        return regressor.identify(self.params, q, dq, ddq, tau)
