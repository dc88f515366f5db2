"""The dynamics linear in the inertial parameters (report section 3.4).

``tau = Y(q, dq, ddq) @ pi`` with the (..., 6, 60) regressor ``Y`` of Pinocchio's
``computeJointTorqueRegressor`` and the (60,) standard parameter vector ``pi``, ten per link::

    pi[10*(i-1) : 10*i] = [m_i, mx_i, my_i, mz_i, Ixx_i, Ixy_i, Iyy_i, Ixz_i, Iyz_i, Izz_i]

for links i = 1..6, where ``mx_i = m_i * cx_i`` (first moments, the COM times the mass) and
``I_i`` is the inertia tensor **about the origin of the joint frame of joint i** (not about
the COM: ``I = I_c + m S(c)^T S(c)``). Joint frame i is DH frame i-1 turned by ``theta_i``
about its ``z`` axis (the axis of joint i): origin ``o_{i-1}``, ``z = z_{i-1}``, ``x = x_i``.
It is the natural frame of the classic regrouping results (Gautier & Khalil 1990).

``Y @ pi`` is the rigid-body torque: it equals :meth:`RigidBodyModel.inverse_dynamics` when
friction and armature are zero (the defaults); otherwise add ``armature * ddq`` and the
friction torque, or use :func:`identify` with ``friction=True`` (an extension that estimates
viscous and Coulomb coefficients besides the 60).

Base parameters: only ``n_b`` linear combinations of the 60 affect the torques. The report
(section 3.4) lists 26 (two of them repeated) under the simplifying assumption that the arm
splits into two independent groups (base-shoulder-elbow and wrist) and that the last joint's
row vanishes; the exact count for the UR5 is 36, found here by QR decomposition with column
pivoting of regressors stacked over random samples (no splitting, no assumption). The
coupling terms the report drops are real: e.g. ``Izz1`` regroups ``Iyy2 + Iyy3 + Iyy4`` and
the wrist masses through ``a2``, ``a3``, ``d4``.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import pinocchio as pin
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from ._validation import as_joints, flat_joints
from .dynamics import FRICTION_EPS, RigidBodyModel
from .errors import InvalidParameterError
from .params import UR5Params

__all__ = [
    "PARAMETER_NAMES",
    "BaseParameters",
    "Identification",
    "base_parameters",
    "identify",
    "parameter_vector",
    "regressor",
]

F64 = NDArray[np.float64]

_PER_LINK = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
PARAMETER_NAMES: tuple[str, ...] = tuple(f"{p}{i}" for i in range(1, 7) for p in _PER_LINK)
"""Names of the 60 standard parameters, in the order of :func:`parameter_vector`."""

# Length dimension of each parameter (m: 0, first moment: 1, inertia: 2), for readable names.
_DEGREE = np.array([0, 1, 1, 1, 2, 2, 2, 2, 2, 2] * 6)

# Preferred order of the kept (independent) columns: inertias before first moments before
# masses, Iyy last among inertias, lower links first. With this order the dependent columns
# are regrouped into the classic combinations (e.g. Izz2 + a2^2 (m3 + m4 + m5 + m6)).
_PREFERENCE = tuple(
    10 * i + _PER_LINK.index(p)
    for p in ("Izz", "Ixx", "Ixy", "Ixz", "Iyz", "Iyy", "mx", "my", "mz", "m")
    for i in range(6)
)

_N_SAMPLES = 100
_SEED = 20261213
_RANK_RTOL = 1e-9


def _check_params(params: object) -> None:
    if not isinstance(params, UR5Params):
        raise InvalidParameterError(f"params must be a UR5Params, got {type(params).__name__}")


@lru_cache(maxsize=32)
def _cached_model(params: UR5Params) -> RigidBodyModel:
    return RigidBodyModel(params)


def _model(params: UR5Params) -> RigidBodyModel:
    _check_params(params)
    return _cached_model(params)


def _stacked(model: RigidBodyModel, qf: F64, vf: F64, af: F64) -> F64:
    out = np.empty((qf.shape[0], 6, 60))
    m, d, fn = model.model, model.data, pin.computeJointTorqueRegressor
    for k in range(qf.shape[0]):
        out[k] = fn(m, d, qf[k], vf[k], af[k])
    return out


def regressor(params: UR5Params, q: ArrayLike, dq: ArrayLike, ddq: ArrayLike) -> F64:
    """Joint torque regressor ``Y``, (..., 6, 60), with ``Y @ parameter_vector(params)`` the
    rigid-body torque (no friction, no armature).

    Args:
        q: (..., 6) joint positions [rad].
        dq: (..., 6) joint velocities [rad/s].
        ddq: (..., 6) joint accelerations [rad/s^2]; the three broadcast together.
    """
    shape, (qf, vf, af) = flat_joints((q, dq, ddq), ("q", "dq", "ddq"))
    return _stacked(_model(params), qf, vf, af).reshape(shape + (6, 60))


def parameter_vector(params: UR5Params) -> F64:
    """The (60,) standard inertial parameters, order :data:`PARAMETER_NAMES` (module doc)."""
    model = _model(params).model
    return np.concatenate([model.inertias[j].toDynamicParameters() for j in range(1, 7)])


# -- base parameters ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class BaseParameters:
    """The identifiable combinations of the standard parameters: ``values = projection @ pi``.

    Attributes:
        values: (n,) base parameter values [kg, kg m, kg m^2 as their units].
        names: readable combinations of :data:`PARAMETER_NAMES` and DH lengths, e.g.
            ``"Izz2 + a2^2*m3 + a2^2*m4 + ..."`` (``a2^2`` is ``params.a[1]**2``).
        numeric_names: the same with numeric coefficients, e.g. ``"Izz2 + 0.180625*m3"``.
        n: number of base parameters.
        projection: (n, 60) map from the standard parameters to the base ones.
        independent: (n,) indices of the standard parameters kept (one per base parameter);
            the base regressor is ``Y[..., independent]``.
        dependent: indices of the standard parameters regrouped into the kept ones.
        unidentifiable: indices of standard parameters that do not affect torque at all.
        singular_gap: ratio of the smallest kept to the largest dropped |R_ii| of the
            pivoted QR (how clear the numerical rank decision is).
        params: the description the base parameters belong to.
    """

    values: F64
    names: tuple[str, ...]
    numeric_names: tuple[str, ...]
    n: int
    projection: F64
    independent: NDArray[np.intp]
    dependent: NDArray[np.intp]
    unidentifiable: NDArray[np.intp]
    singular_gap: float
    params: UR5Params = field(repr=False)

    def regressor(self, q: ArrayLike, dq: ArrayLike, ddq: ArrayLike) -> F64:
        """Base regressor ``Y_b``, (..., 6, n): ``Y_b @ values == Y @ pi``."""
        return regressor(self.params, q, dq, ddq)[..., self.independent]

    def __repr__(self) -> str:
        """The count and the first three names (the projection is 36 x 60 for the UR5)."""
        return f"BaseParameters(n={self.n}, names={self.names[:3]}...)"


def _random_stack(params: UR5Params, n: int, seed: int) -> F64:
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (n, 6))
    dq = rng.uniform(-3.0, 3.0, (n, 6))
    ddq = rng.uniform(-10.0, 10.0, (n, 6))
    return _stacked(_model(params), q, dq, ddq).reshape(-1, 60)


def _lengths(params: UR5Params) -> tuple[tuple[str, float], ...]:
    out: list[tuple[str, float]] = []
    for i in range(6):
        for sym, val in (("d", params.d[i]), ("a", params.a[i])):
            if abs(val) > 1e-12:
                out.append((f"{sym}{i + 1}", float(val)))
    return tuple(out)


def _monomials(degree: int, lengths: tuple[tuple[str, float], ...]) -> list[tuple[str, float]]:
    if degree == 0:
        return [("", 1.0)]
    if degree == 1:
        return list(lengths)
    if degree == 2:
        return [
            (f"{a}^2" if a == b else f"{a}*{b}", x * y)
            for (a, x), (b, y) in itertools.combinations_with_replacement(lengths, 2)
        ]
    return []


_SIGNS = (1, -1, 2, -2)


@lru_cache(maxsize=64)
def _sums(
    degree: int, lengths: tuple[tuple[str, float], ...], k: int
) -> tuple[NDArray[np.intp], NDArray[np.intp], F64]:
    """All signed sums of ``k`` distinct monomials: (combos, signs, values (n_c, n_s))."""
    monos = _monomials(degree, lengths)
    if len(monos) < k:
        return np.zeros((0, k), np.intp), np.zeros((0, k), np.intp), np.zeros((0, 0))
    combos = np.array(list(itertools.combinations(range(len(monos)), k)), dtype=np.intp)
    signs = np.array(list(itertools.product(_SIGNS, repeat=k)), dtype=np.intp)
    vals = np.array([v for _, v in monos])[combos]
    return combos, signs, np.einsum("ck,sk->cs", vals, signs.astype(float))


def _symbolic(
    coef: float, degree: int, lengths: tuple[tuple[str, float], ...]
) -> tuple[str, float] | None:
    """``coef`` as a short signed sum of DH-length monomials of the given degree: the text and
    its exact value, or None.

    Fewest terms first, then smallest integer factors; a match must hold to 1e-9 relative.
    """
    monos = _monomials(degree, lengths)
    tol = 1e-9 * max(abs(coef), 1e-12)
    for k in (1, 2, 3):
        combos, signs, vals = _sums(degree, lengths, k)
        if vals.size == 0:
            continue
        hit = np.argwhere(np.abs(vals - coef) < tol)
        if hit.size == 0:
            continue
        c, si = min(hit, key=lambda h: (int(np.abs(signs[h[1]]).sum()), h[0], h[1]))
        parts = []
        for s, m in zip(signs[si], combos[c], strict=True):
            name = monos[m][0]
            mag = (f"{abs(s)}*{name}" if abs(s) != 1 else name) if name else str(abs(s))
            parts.append(("-" if s < 0 else "+", mag))
        return _join(parts), float(vals[c, si])
    return None


def _join(parts: list[tuple[str, str]]) -> str:
    head = ("-" if parts[0][0] == "-" else "") + parts[0][1]
    return head + "".join(f" {s} {t}" for s, t in parts[1:])


def _name(kept: int, terms: list[tuple[int, float]], lengths: tuple[tuple[str, float], ...]) -> str:
    out = PARAMETER_NAMES[kept]
    for j, c in terms:
        found = _symbolic(c, int(_DEGREE[kept] - _DEGREE[j]), lengths)
        sym = None if found is None else found[0]
        pname = PARAMETER_NAMES[j]
        if sym is None:
            out += f" {'-' if c < 0 else '+'} {abs(c):.12g}*{pname}"
        elif sym in ("1", "-1"):
            out += f" {sym[0] if sym[0] == '-' else '+'} {pname}"
        elif " " in sym:
            out += f" + ({sym})*{pname}"
        elif sym.startswith("-"):
            out += f" - {sym[1:]}*{pname}"
        else:
            out += f" + {sym}*{pname}"
    return out


def base_parameters(params: UR5Params) -> BaseParameters:
    """Base parameters of ``params`` (cached); see :func:`_base_parameters`."""
    _check_params(params)
    return _base_parameters(params)


@lru_cache(maxsize=32)
def _base_parameters(params: UR5Params) -> BaseParameters:
    """Base parameters of ``params`` by QR decomposition of stacked regressors (cached).

    ``W`` stacks the regressors of 100 random (q, dq, ddq) samples (600 x 60). Its numerical
    rank ``n`` comes from QR with column pivoting (``scipy.linalg.qr(pivoting=True)``): the
    |R_ii| fall by ~1e15 after the n-th (:attr:`BaseParameters.singular_gap`). The kept
    columns are then chosen deterministically by a sequential (unpivoted) QR in a preferred
    order (inertias, then first moments, then masses; lower links first), the classic rule
    that yields readable regroupings; both QRs must agree on ``n``. The dependent columns
    are ``W_dep = W_ind @ beta`` (least squares, exact to rounding) and the base parameters
    are ``pi_ind + beta @ pi_dep``. Coefficients are recognised as sums of DH-length
    monomials of the right dimension for :attr:`BaseParameters.names`.
    """
    W = _random_stack(params, _N_SAMPLES, _SEED)
    _, R, _ = scipy.linalg.qr(W, mode="economic", pivoting=True)
    diag = np.abs(np.diag(R))
    rank = int(np.sum(diag > _RANK_RTOL * diag[0]))
    gap = float(diag[rank - 1] / max(diag[rank], np.finfo(float).tiny)) if rank < 60 else np.inf

    order = np.array(_PREFERENCE)
    _, R2 = scipy.linalg.qr(W[:, order], mode="economic")
    keep = np.abs(np.diag(R2)) > _RANK_RTOL * diag[0]
    independent = order[keep]
    dependent = order[~keep]
    if independent.size != rank:  # pragma: no cover - numerical safety net
        raise InvalidParameterError(
            f"ambiguous base parameter rank for these parameters ({rank} vs {independent.size})"
        )
    col_scale = np.linalg.norm(W, axis=0)
    unidentifiable = np.flatnonzero(col_scale <= _RANK_RTOL * diag[0])

    W_ind = W[:, independent]
    beta = np.linalg.lstsq(W_ind, W[:, dependent], rcond=None)[0]
    beta[np.abs(beta) < 1e-10] = 0.0

    lengths = _lengths(params)
    names, numeric = [], []
    for r, kept in enumerate(independent):
        terms = [(int(dependent[c]), float(beta[r, c])) for c in np.flatnonzero(beta[r])]
        # snap recognised coefficients to their exact value
        for t, (j, c) in enumerate(terms):
            found = _symbolic(c, int(_DEGREE[kept] - _DEGREE[j]), lengths)
            if found is not None:
                exact = found[1]
                beta[r, np.flatnonzero(dependent == j)[0]] = exact
                terms[t] = (j, exact)
        names.append(_name(int(kept), terms, lengths))
        numeric.append(
            PARAMETER_NAMES[kept]
            + "".join(f" {'-' if c < 0 else '+'} {_coef(c)}{PARAMETER_NAMES[j]}" for j, c in terms)
        )

    K = np.zeros((rank, 60))
    K[np.arange(rank), independent] = 1.0
    K[:, dependent] = beta
    values = K @ parameter_vector(params)
    for a in (K, values, independent, dependent, unidentifiable):
        a.setflags(write=False)
    return BaseParameters(
        values=values,
        names=tuple(names),
        numeric_names=tuple(numeric),
        n=rank,
        projection=K,
        independent=independent,
        dependent=dependent,
        unidentifiable=unidentifiable,
        singular_gap=gap,
        params=params,
    )


def _coef(c: float) -> str:
    return "" if abs(abs(c) - 1.0) < 1e-12 else f"{abs(c):.6g}*"


# -- identification ----------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Identification:
    """Least-squares estimate of the base parameters from samples.

    Attributes:
        values: (n,) estimated base parameters, same order as ``base.names``.
        standard_errors: (n,) their standard errors ``sqrt(diag(s^2 (W^T W)^-1))``, with
            ``s^2 = |residual|^2 / (6 N - n_unknowns)``.
        residual: (N, 6) ``tau - W theta`` at the samples [N m].
        residual_rms: RMS of the residual [N m].
        condition: 2-norm condition number of the stacked base regressor (of the columns used).
        n_samples: number N of (q, dq, ddq, tau) samples.
        friction_viscous, friction_coulomb: (6,) estimates when ``friction=True``, else None.
        base: the :class:`BaseParameters` estimated.
    """

    values: F64
    standard_errors: F64
    residual: F64
    residual_rms: float
    condition: float
    n_samples: int
    friction_viscous: F64 | None
    friction_coulomb: F64 | None
    base: BaseParameters = field(repr=False)

    @property
    def error(self) -> F64:
        """(n,) estimate minus the base parameters of the nominal ``params``."""
        return self.values - self.base.values


def identify(
    params: UR5Params,
    q: ArrayLike,
    dq: ArrayLike,
    ddq: ArrayLike,
    tau: ArrayLike,
    *,
    friction: bool = False,
) -> Identification:
    """Estimate the base parameters of ``params``'s geometry from measured torques.

    Solves ``min |W theta - tau|`` with ``W`` the base regressors stacked over the samples
    (``scipy.linalg.lstsq``). With ``friction=True`` the unknowns also hold per-joint viscous
    and Coulomb coefficients (columns ``dq`` and ``tanh(dq / FRICTION_EPS)``). A poorly
    exciting data set is a *result* (a large ``condition``), not an error.

    Args:
        q: (N, 6) or any (..., 6) joint positions [rad].
        dq: joint velocities [rad/s], the same shape or broadcastable.
        ddq: joint accelerations [rad/s^2], likewise.
        tau: joint torques [N m], likewise.
        friction: estimate joint friction too.
    """
    _check_params(params)
    if not isinstance(friction, bool | np.bool_):
        raise InvalidParameterError(f"friction must be a boolean, got {friction!r}")
    shape, (qf, vf, af) = flat_joints((q, dq, ddq), ("q", "dq", "ddq"))
    t = as_joints(tau, "tau")
    try:
        tf = np.broadcast_to(t, shape + (6,)).reshape(-1, 6)
    except ValueError:
        raise InvalidParameterError(
            f"tau{t.shape} does not broadcast with the samples {shape + (6,)}"
        ) from None
    base = base_parameters(params)
    Wb = _stacked(_model(params), qf, vf, af)[..., base.independent]
    n_s = qf.shape[0]
    if friction:
        eye = np.eye(6)
        Fv = vf[:, :, None] * eye
        Fc = np.tanh(vf / FRICTION_EPS)[:, :, None] * eye
        Wb = np.concatenate([Wb, Fv, Fc], axis=2)
    W = Wb.reshape(-1, Wb.shape[-1])
    n_unknowns = W.shape[1]
    if W.shape[0] < n_unknowns:
        raise InvalidParameterError(
            f"identify needs at least {int(np.ceil(n_unknowns / 6))} samples, got {n_s}"
        )
    y = tf.reshape(-1)
    theta, _, _, sv = scipy.linalg.lstsq(W, y)
    res = y - W @ theta
    dof = max(W.shape[0] - n_unknowns, 1)
    s2 = float(res @ res) / dof
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else float(np.inf)
    try:
        cov = s2 * np.linalg.inv(W.T @ W)
        se = np.sqrt(np.abs(np.diag(cov)))
    except np.linalg.LinAlgError:
        se = np.full(n_unknowns, np.inf)
    nb = base.n
    return Identification(
        values=theta[:nb],
        standard_errors=se[:nb],
        residual=res.reshape(n_s, 6),
        residual_rms=float(np.sqrt(np.mean(res**2))),
        condition=cond,
        n_samples=n_s,
        friction_viscous=theta[nb : nb + 6] if friction else None,
        friction_coulomb=theta[nb + 6 :] if friction else None,
        base=base,
    )
