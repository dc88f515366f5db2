"""Rigid-body dynamics of the UR5: a Pinocchio model built from :class:`UR5Params` (section 3).

The equation of motion (report section 3, plus optional joint friction)::

    M(q) ddq + C(q, dq) dq + g(q) + tau_f(dq) = tau

* ``M``: joint-space inertia (section 3.1), Pinocchio's CRBA, armature on the diagonal.
* ``C``: the Christoffel-symbol Coriolis/centrifugal matrix (section 3.2), so that
  ``dM/dt - 2 C`` is skew-symmetric (Pinocchio's ``computeCoriolisMatrix``).
* ``g = dV/dq``: gravity torque (section 3.3).
* ``tau_f = friction_viscous * dq + friction_coulomb * tanh(dq / FRICTION_EPS)``: joint
  friction, zero by default. The Coulomb term uses ``tanh`` as a smooth sign so that stiff,
  error-controlled integrators do not chatter at ``dq = 0``; ``FRICTION_EPS = 1e-2 rad/s``
  reaches 76 % of the Coulomb torque at 0.01 rad/s and 99.9 % at 0.04 rad/s.

The model is built programmatically (never parsed from a URDF) so that every parameter stays
editable. Joint i rotates about ``z`` of DH frame i-1; its Pinocchio *joint frame* is DH frame
i-1 turned by ``theta_i = q_i + theta_offset_i`` about that axis (origin ``o_{i-1}``, ``z``
axis ``z_{i-1}``, ``x`` axis ``x_i``). The body frame of link i is DH frame i, reached from the
joint frame by ``Tz(d_i) Tx(a_i) Rx(alpha_i)``. Masses, COMs and inertia tensors are given in
DH frame i (``UR5Params.coms``, ``UR5Params.inertias``) and moved into the joint frames once.

The batched methods broadcast over leading axes and loop the Pinocchio call in a tight loop;
the ``*_unchecked`` methods are the simulator's hot path (no validation, (6,) float64 inputs).
A single (6,) float64 configuration takes a fast path through the checked methods too.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import Any, TypeGuard

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ._validation import as_joints, flat_joints
from .errors import NonFiniteError
from .params import UR5Params, cached_per_params

__all__ = ["FRICTION_EPS", "RigidBodyModel", "build_model"]

FRICTION_EPS = 1e-2
"""Velocity scale of the smooth Coulomb friction ``tanh(dq / FRICTION_EPS)`` [rad/s]."""

_NDARRAY = np.ndarray
_F64 = np.dtype(np.float64)
_SHAPE6 = (6,)
_isfinite = math.isfinite
_sum = sum

F64 = NDArray[np.float64]


def _single(x: Any, *more: Any) -> TypeGuard[F64]:
    """Whether ``x`` and every one of ``more`` is a (6,) float64 ndarray with finite entries:
    a single configuration, which the methods take on a fast path (no copy, no conversion).

    Finiteness is tested on one scalar per array: the sum of the entries is NaN or inf whenever
    an entry is; an overflow of finite huge entries only falls back to the full check, so the
    test is exact. For mypy it narrows ``x`` (the caller passes first the array it uses as an
    ndarray). See benchmarks/dynamics.py for the cost against the bare Pinocchio call.
    """
    if type(x) is not _NDARRAY or x.dtype is not _F64 or x.shape != _SHAPE6:
        return False
    total = _sum(x.tolist())
    for y in more:
        if type(y) is not _NDARRAY or y.dtype is not _F64 or y.shape != _SHAPE6:
            return False
        total += _sum(y.tolist())
    return _isfinite(total)


def _finite_result(method: Callable[..., F64]) -> Callable[..., F64]:
    """Raise a :class:`NonFiniteError` when ``method`` returns a non-finite entry.

    The inputs are already checked finite, so a NaN/inf result means float64 overflowed inside
    Pinocchio (e.g. ``dq = 1e200`` squares to inf in the Coriolis terms): name the input of
    largest magnitude rather than hand back an all-NaN array. One ``isfinite`` on the result
    costs about a microsecond; the ``*_unchecked`` hot path is not wrapped.
    """
    names = method.__code__.co_varnames[1 : method.__code__.co_argcount]

    @functools.wraps(method)
    def wrapped(self: Any, *args: Any) -> F64:
        out = method(self, *args)
        if not np.isfinite(out).all():
            mags = [float(np.max(np.abs(np.asarray(a, dtype=np.float64)))) for a in args]
            k = int(np.argmax(mags))
            raise NonFiniteError(
                f"{method.__name__} overflowed: the result is not finite for {names[k]} of "
                f"magnitude {mags[k]:.3g} (float64 cannot hold the products of such inputs)"
            )
        return out

    return wrapped


def _dh_se3(a: float, d: float, alpha: float, theta: float = 0.0) -> pin.SE3:
    """``Rz(theta) Tz(d) Tx(a) Rx(alpha)`` as an SE3."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    R = np.array([[ct, -st * ca, st * sa], [st, ct * ca, -ct * sa], [0.0, sa, ca]])
    p = np.array([a * ct, a * st, d])
    return pin.SE3(R, p)


def build_model(params: UR5Params) -> pin.Model:
    """The Pinocchio model of ``params`` (joints ``joint1..6``, frame ``flange`` = DH frame 6).

    Joint i+1 is placed in joint i's frame at ``Tz(d_i) Tx(a_i) Rx(alpha_i) Rz(offset_{i+1})``;
    link i's inertia, given in DH frame i, is moved by ``Tz(d_i) Tx(a_i) Rx(alpha_i)``.
    """
    model = pin.Model()
    model.name = "ur5"
    model.gravity = pin.Motion(np.asarray(params.gravity, dtype=np.float64), np.zeros(3))
    parent = 0
    placement = _dh_se3(0.0, 0.0, 0.0, float(params.theta_offset[0]))
    for i in range(6):
        jid = model.addJoint(parent, pin.JointModelRZ(), placement, f"joint{i + 1}")
        X_joint_link = _dh_se3(float(params.a[i]), float(params.d[i]), float(params.alpha[i]))
        inertia_link = pin.Inertia(
            float(params.masses[i]),
            np.array(params.coms[i], dtype=np.float64),
            np.array(params.inertias[i], dtype=np.float64),
        )
        model.appendBodyToJoint(jid, X_joint_link.act(inertia_link), pin.SE3.Identity())
        model.addFrame(pin.Frame(f"link{i + 1}", jid, X_joint_link, pin.FrameType.BODY), False)
        parent = jid
        if i < 5:
            placement = X_joint_link * _dh_se3(0.0, 0.0, 0.0, float(params.theta_offset[i + 1]))
    model.addFrame(pin.Frame("flange", parent, X_joint_link, pin.FrameType.OP_FRAME), False)
    model.armature = np.array(params.armature, dtype=np.float64)
    model.lowerPositionLimit = np.array(params.q_min, dtype=np.float64)
    model.upperPositionLimit = np.array(params.q_max, dtype=np.float64)
    model.velocityLimit = np.array(params.dq_max, dtype=np.float64)
    model.effortLimit = np.array(params.tau_max, dtype=np.float64)
    return model


#: :func:`build_model` once per parameter object (a run's plant and its controller's model).
_shared_model = cached_per_params(build_model)


def _returns_fresh_arrays() -> bool:
    """Whether this Pinocchio's Python bindings return new arrays (not views of ``data``).

    Pinocchio 3/4 copy their results into new numpy arrays; if a version returned views of
    its workspace, every call below would need a ``.copy()``. Probed once at import.
    """
    model = pin.Model()
    jid = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "j")
    model.appendBodyToJoint(jid, pin.Inertia.Random(), pin.SE3.Identity())
    data = model.createData()
    z, one = np.zeros(1), np.ones(1)
    probes: list[Callable[[np.ndarray], np.ndarray]] = [
        lambda x: pin.crba(model, data, x),
        lambda x: pin.rnea(model, data, x, x, x),
        lambda x: pin.aba(model, data, x, x, x),
        lambda x: pin.computeGeneralizedGravity(model, data, x),
        lambda x: pin.nonLinearEffects(model, data, x, x),
        lambda x: pin.computeCoriolisMatrix(model, data, x, x),
    ]
    for fn in probes:
        first = fn(one)
        kept = np.array(first, copy=True)
        fn(z)
        if not np.array_equal(first, kept):
            return False
    return True


def _copying(fn: Callable[..., F64]) -> Callable[..., F64]:
    def wrapped(*args: Any) -> F64:
        return np.array(fn(*args), copy=True)

    return wrapped


if _returns_fresh_arrays():
    _crba, _rnea, _aba = pin.crba, pin.rnea, pin.aba
    _gravity, _nle, _coriolis = (
        pin.computeGeneralizedGravity,
        pin.nonLinearEffects,
        pin.computeCoriolisMatrix,
    )
else:  # pragma: no cover - depends on the installed Pinocchio
    _crba, _rnea, _aba = _copying(pin.crba), _copying(pin.rnea), _copying(pin.aba)
    _gravity, _nle, _coriolis = (
        _copying(pin.computeGeneralizedGravity),
        _copying(pin.nonLinearEffects),
        _copying(pin.computeCoriolisMatrix),
    )


class RigidBodyModel:
    """The dynamics of one :class:`UR5Params`: a Pinocchio ``model`` and its ``data``.

    Every public method validates its input (raising a :class:`~ur5core.UR5Error`) and
    broadcasts over leading axes: ``q``, ``dq``, ``ddq``, ``tau`` are (..., 6) [rad, rad/s,
    rad/s^2, N m]. A single (6,) float64 configuration takes a fast path.

    Not thread-safe: ``data`` is one shared workspace (make one model per thread). ``model``,
    the Pinocchio model, is shared by every RigidBodyModel of the same parameter object: read
    it, never change it (copy it with ``pin.Model(model)`` to change one).
    """

    def __init__(self, params: UR5Params) -> None:
        self.params = params
        # one model per parameter object, shared (Pinocchio's algorithms only read it)
        self.model: pin.Model = _shared_model(params)
        self.data: pin.Data = self.model.createData()
        #: (6,) g(q), ``q`` trusted: Pinocchio's call bound to this workspace (no Python frame
        #: of its own: the controllers' right-hand sides call it once per evaluation)
        self.gravity_unchecked: Callable[[F64], F64] = functools.partial(
            _gravity, self.model, self.data
        )
        self._viscous = np.array(params.friction_viscous, dtype=np.float64)
        self._coulomb = np.array(params.friction_coulomb, dtype=np.float64)
        self._has_friction = bool(np.any(self._viscous) or np.any(self._coulomb))
        self._flange_id = self.model.getFrameId("flange")
        if not self._has_friction:  # the simulator's right-hand side: the bound call itself
            self.aba_unchecked = functools.partial(_aba, self.model, self.data)  # type: ignore[method-assign]

    def __repr__(self) -> str:
        return f"RigidBodyModel(masses={self.params.masses.tolist()})"

    # -- friction ---------------------------------------------------------------------------

    @property
    def has_friction(self) -> bool:
        """Whether any joint has viscous or Coulomb friction (else ``tau_f = 0``)."""
        return self._has_friction

    def friction(self, dq: ArrayLike) -> F64:
        """(..., 6) joint friction torque ``fv * dq + fc * tanh(dq / FRICTION_EPS)`` [N m].

        ``dq``: (..., 6) joint velocities [rad/s]; ``fv``, ``fc`` are
        ``UR5Params.friction_viscous`` [N m s/rad] and ``friction_coulomb`` [N m].
        """
        return self.friction_unchecked(as_joints(dq, "dq"))

    def friction_slope(self, dq: ArrayLike) -> F64:
        """(..., 6) ``d tau_f / d dq`` [N m s/rad], the diagonal of the friction's Jacobian.

        ``fv + fc / FRICTION_EPS / cosh(dq / FRICTION_EPS)^2`` (friction acts joint by joint,
        so the Jacobian ``d tau_f / d dq`` is this diagonal).
        """
        return self.friction_slope_unchecked(as_joints(dq, "dq"))

    def friction_unchecked(self, dq: F64) -> F64:
        """:meth:`friction` without validation (``dq`` trusted (..., 6) float64)."""
        return self._viscous * dq + self._coulomb * np.tanh(dq / FRICTION_EPS)

    def friction_slope_unchecked(self, dq: F64) -> F64:
        """:meth:`friction_slope` without validation (``dq`` trusted (..., 6) float64)."""
        return self._viscous + self._coulomb / FRICTION_EPS / np.cosh(dq / FRICTION_EPS) ** 2

    # -- unchecked single-configuration hot path ----------------------------------------------

    def crba_unchecked(self, q: F64) -> F64:
        """(6, 6) symmetric M(q) (armature included); ``q`` trusted (6,) float64."""
        return _crba(self.model, self.data, q)

    def rnea_unchecked(self, q: F64, dq: F64, ddq: F64) -> F64:
        """(6,) inverse dynamics with friction; inputs trusted."""
        tau = _rnea(self.model, self.data, q, dq, ddq)
        if self._has_friction:
            tau += self.friction_unchecked(dq)
        return tau

    def aba_unchecked(self, q: F64, dq: F64, tau: F64) -> F64:
        """(6,) forward dynamics with friction; inputs trusted."""
        if self._has_friction:
            tau = tau - self.friction_unchecked(dq)
        return _aba(self.model, self.data, q, dq, tau)

    def nle_unchecked(self, q: F64, dq: F64) -> F64:
        """(6,) C(q, dq) dq + g(q) + friction; inputs trusted."""
        n = _nle(self.model, self.data, q, dq)
        if self._has_friction:
            n += self.friction_unchecked(dq)
        return n

    def coriolis_unchecked(self, q: F64, dq: F64) -> F64:
        """(6, 6) Christoffel C(q, dq); inputs trusted."""
        return _coriolis(self.model, self.data, q, dq)

    # -- batching helpers -------------------------------------------------------------------

    def _batch1(self, fn: Callable[..., F64], q: ArrayLike, tail: tuple[int, ...]) -> F64:
        qa = as_joints(q, "q")
        model, data = self.model, self.data
        out = np.array([fn(model, data, x) for x in qa.reshape(-1, 6)], dtype=np.float64)
        return out.reshape(qa.shape[:-1] + tail)

    def _batch2(
        self,
        fn: Callable[..., F64],
        names: tuple[str, ...],
        tail: tuple[int, ...],
        *xs: ArrayLike,
    ) -> F64:
        shape, flats = flat_joints(xs, names)
        model, data = self.model, self.data
        if len(flats) == 2:
            a, b = flats
            out = np.array(
                [fn(model, data, x, y) for x, y in zip(a, b, strict=True)], dtype=np.float64
            )
        else:
            a, b, c = flats
            out = np.array(
                [fn(model, data, x, y, z) for x, y, z in zip(a, b, c, strict=True)],
                dtype=np.float64,
            )
        return out.reshape(shape + tail)

    # -- public, validated, batched ---------------------------------------------------------

    # Each method takes the fast path when `_single` accepts its arguments.

    @_finite_result
    def mass_matrix(self, q: ArrayLike) -> F64:
        """Joint-space inertia M(q), symmetric positive definite, (..., 6, 6) [kg m^2]."""
        if _single(q):
            return _crba(self.model, self.data, q)
        return self._batch1(_crba, q, (6, 6))

    @_finite_result
    def coriolis(self, q: ArrayLike, dq: ArrayLike) -> F64:
        """Christoffel-symbol Coriolis matrix C(q, dq), (..., 6, 6): ``dM/dt - 2C`` is skew.

        ``C[k, j] = sum_i c_ijk dq_i``, ``c_ijk = (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k) / 2``
        (section 3.2). Friction is not part of C.
        """
        if _single(q, dq):
            return _coriolis(self.model, self.data, q, dq)
        return self._batch2(_coriolis, ("q", "dq"), (6, 6), q, dq)

    @_finite_result
    def gravity(self, q: ArrayLike) -> F64:
        """Gravity torque g(q) = dV/dq, (..., 6) [N m]."""
        if _single(q):
            return _gravity(self.model, self.data, q)
        return self._batch1(_gravity, q, (6,))

    @_finite_result
    def nonlinear_effects(self, q: ArrayLike, dq: ArrayLike) -> F64:
        """``C(q, dq) dq + g(q) + tau_f(dq)``, (..., 6) [N m]."""
        if _single(dq, q):
            n = _nle(self.model, self.data, q, dq)
            if self._has_friction:
                n += self.friction_unchecked(dq)
            return n
        n = self._batch2(_nle, ("q", "dq"), (6,), q, dq)
        if self._has_friction:
            n += self.friction_unchecked(np.broadcast_to(as_joints(dq, "dq"), n.shape))
        return n

    @_finite_result
    def inverse_dynamics(self, q: ArrayLike, dq: ArrayLike, ddq: ArrayLike) -> F64:
        """``tau = M ddq + C dq + g + tau_f``, (..., 6) [N m] (Pinocchio's RNEA)."""
        if _single(dq, q, ddq):
            tau = _rnea(self.model, self.data, q, dq, ddq)
            if self._has_friction:
                tau += self.friction_unchecked(dq)
            return tau
        tau = self._batch2(_rnea, ("q", "dq", "ddq"), (6,), q, dq, ddq)
        if self._has_friction:
            tau += self.friction_unchecked(np.broadcast_to(as_joints(dq, "dq"), tau.shape))
        return tau

    @_finite_result
    def forward_dynamics(self, q: ArrayLike, dq: ArrayLike, tau: ArrayLike) -> F64:
        """``ddq = M^-1 (tau - C dq - g - tau_f)``, (..., 6) [rad/s^2] (Pinocchio's ABA)."""
        if _single(dq, q, tau):
            if self._has_friction:
                tau = np.subtract(tau, self.friction_unchecked(dq))
            return _aba(self.model, self.data, q, dq, tau)
        if self._has_friction:
            shape, (qf, vf, tf) = flat_joints((q, dq, tau), ("q", "dq", "tau"))
            tf = tf - self.friction_unchecked(vf)
            return self._batch2(_aba, ("q", "dq", "tau"), (6,), qf, vf, tf).reshape(shape + (6,))
        return self._batch2(_aba, ("q", "dq", "tau"), (6,), q, dq, tau)

    @_finite_result
    def kinetic_energy(self, q: ArrayLike, dq: ArrayLike) -> F64:
        """``dq^T M(q) dq / 2``, (...) [J] (armature included)."""
        shape, (qf, vf) = flat_joints((q, dq), ("q", "dq"))
        out = np.empty(qf.shape[0])
        model, data = self.model, self.data
        with np.errstate(over="ignore"):  # an overflow is reported by _finite_result
            for k in range(qf.shape[0]):
                v = vf[k]
                out[k] = 0.5 * v @ _crba(model, data, qf[k]) @ v
        return out.reshape(shape)

    @_finite_result
    def potential_energy(self, q: ArrayLike) -> F64:
        """Gravitational potential ``V(q) = -sum_i m_i g . p_ci``, (...) [J]; V = 0 at the base."""
        qa = as_joints(q, "q")
        flat = qa.reshape(-1, 6)
        out = np.empty(flat.shape[0])
        model, data = self.model, self.data
        fn = pin.computePotentialEnergy
        for k in range(flat.shape[0]):
            out[k] = fn(model, data, flat[k])
        return out.reshape(qa.shape[:-1])

    def flange_pose(self, q: ArrayLike) -> F64:
        """``T_base_flange`` from the Pinocchio model, (..., 4, 4) (agrees with ``fk``)."""
        qa = as_joints(q, "q")
        flat = qa.reshape(-1, 6)
        out = np.empty((flat.shape[0], 4, 4))
        model, data, fid = self.model, self.data, self._flange_id
        for k in range(flat.shape[0]):
            pin.forwardKinematics(model, data, flat[k])
            out[k] = pin.updateFramePlacement(model, data, fid).homogeneous
        return out.reshape(qa.shape[:-1] + (4, 4))
