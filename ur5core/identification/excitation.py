"""Excitation design: finite Fourier series per joint, optimized for the condition number.

Each joint follows the periodic trajectory of Swevers et al. (1997)::

    q_i(t)   = q0_i + sum_l  a_il / (w l) sin(w l t) - b_il / (w l) cos(w l t)
    dq_i(t)  =        sum_l  a_il cos(w l t) + b_il sin(w l t)
    ddq_i(t) =        sum_l -a_il w l sin(w l t) + b_il w l cos(w l t)

with ``w = 2 pi / period`` and ``l = 1..harmonics``. Positions, velocities and accelerations
are *linear* in the coefficients ``(q0, a, b)``, so the joint position, speed and acceleration
limits sampled on a time grid are linear inequalities, and "at rest at t = 0" (hence at every
period) is two linear equalities per joint (``sum_l a_il = 0``, ``sum_l l b_il = 0``): a real
arm can start the experiment from standstill.

The design minimizes ``log cond(W)`` of the stacked regressor ``W`` (base regressor plus the
12 friction columns ``dq_i`` and ``tanh(dq_i / FRICTION_EPS)``, the columns
:func:`ur5core.identification.identify` estimates, in SI units) sampled over one period, with
SLSQP (scipy.optimize) under the linear constraints, on a smooth upper bound of it
(:func:`.objective.soft_log_condition`: the plain ``log cond`` is not differentiable where
the extreme eigenvalues cross and SLSQP stalls there), from the best of ``n_random`` random
draws. The limits are linear constraints at the design's ``n_samples`` points per period,
and checked afterwards on a grid of 1000 points per period; the
oscillating part is shrunk about ``q0`` if a sample between grid points overshoots, which
keeps every limit (all three scale linearly with the amplitude), and again if the arm would
touch itself or the floor (:mod:`.safety`).

**The comparison.** ``condition_random`` is the median over ``n_random`` fresh random draws
of the same family (harmonics, period), the same bounds (scaled until the first limit is
active) and the same collision check, all condition numbers on one dense grid
(:data:`DENSE_SAMPLES`). What limits the design, measured: the Coulomb columns are at most 1
in magnitude while the gravity columns reach ~15 N m per kg m, so ``cond >= 16`` for any
trajectory in SI units, and the smallest directions are a joint's viscous against its Coulomb
friction (separated only by how much ``|dq|`` varies: for 3 harmonics of 10 s in a +-pi/2
window, measured, that pair alone has a smallest singular value at most 0.52 of a Coulomb
column's norm, against a largest of the whole matrix ~14-18 times it: cond >= ~27).

**The default family: 6 harmonics of a 20 s period** (Swevers' 10 s base period doubled). It
contains the 3 harmonics of 10 s (its harmonics 2, 4, 6) and adds the frequencies between,
so its optimum can only be better. Measured with seed 1: cond 39 at 6 harmonics, 20 s,
against 59 at 3 harmonics, 10 s (eight other seeded starts there: 53-67, and 52 after
sharpening the objective; started from that 52, the 6-harmonic design reaches 37; the
position window, not the speed or acceleration bounds, is what is active). A random draw of
the richer family is scaled down by the window at its slow base harmonic, so it moves less:
median 1106 (nine seeds) against 462 at 3 harmonics, 10 s. Both sides move: the ratio goes
from 7.8x to 28x, 1.5x of it from the design. Run time at the defaults: about a minute
(55-70 s measured on a loaded 2-core machine; the SLSQP iterations on 60 samples are most
of it), 3x the cost units of the 3-harmonic, 10 s design; an API job reports its progress.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from .._validation import as_array, positive
from ..collision import Environment
from ..errors import InvalidParameterError
from ..params import UR5Params
from .fourier import FourierTrajectory, basis, joint_columns
from .objective import LogCondition
from .safety import FloorConstraint, clearance, shrink_until_clear
from .stacked import condition_number, friction_columns, stacked_regressor

__all__ = [
    "DDQ_MAX",
    "Excitation",
    "FourierTrajectory",
    "condition_number",
    "excitation",
    "friction_columns",
    "random_fourier",
    "stacked_regressor",
]

F64 = NDArray[np.float64]

DENSE_SAMPLES = 1000
"""Samples per period at which the reported condition numbers are evaluated: a grid
independent of (and denser than) the design's ``n_samples``, the same for the design and the
random references, so that a design fitted to its own samples gains nothing."""

DDQ_MAX = 8.0
"""Default joint acceleration bound [rad/s^2]. The UR5 data sheet gives none for the joints;
this is a conservative value well inside what the controller accepts (``movej`` allows up to
40 rad/s^2 on a CB3)."""

#: Default position window about the home posture [rad]: +-2 pi is the joint range, but an
#: excitation that sweeps it would hit the floor; +-pi/2 about q_center keeps clear of it for
#: the default center (collision checks land with the collision module).
_Q_HALF_RANGE = np.pi / 2
_Q_CENTER = np.array([0.0, -np.pi / 2, 0.0, -np.pi / 2, 0.0, 0.0])


@dataclass(frozen=True, eq=False)
class Excitation:
    """An optimized excitation and its figures.

    Attributes:
        trajectory: the designed :class:`FourierTrajectory` (a reference for ``simulate``).
        condition: 2-norm condition number of the stacked regressor (base + friction columns,
            SI units) at :data:`DENSE_SAMPLES` points over one period.
        condition_random: the same for random Fourier trajectories of the same family
            (harmonics, period), bounds and collision check (:func:`random_fourier`): the
            median of ``n_random`` seeded draws other than the optimizer's start.
        condition_start: the condition number of the optimizer's starting point.
        min_clearance: the trajectory's smallest self/floor/box distance [m] (> 0: clear).
        n_samples: samples per period used for the condition number.
        iterations: optimizer iterations; ``success``: scipy's flag; ``message``: its text.
        q_min, q_max: (6,) position bounds [rad]; ``dq_max`` (6,) [rad/s]; ``ddq_max`` (6,)
            [rad/s^2]: the limits the trajectory keeps (checked on 1000 points per period).
        params: the description (geometry) the regressor belongs to.
    """

    trajectory: FourierTrajectory
    condition: float
    condition_random: float
    condition_start: float
    min_clearance: float
    n_samples: int
    iterations: int
    success: bool
    message: str
    q_min: F64
    q_max: F64
    dq_max: F64
    ddq_max: F64
    params: UR5Params = field(repr=False)

    @property
    def improvement(self) -> float:
        """``condition_random / condition`` (how much better than a random trajectory)."""
        return self.condition_random / self.condition


def _condition(params: UR5Params, traj: FourierTrajectory, t: F64) -> float:
    return condition_number(stacked_regressor(params, *traj.evaluate(t)))


# -- constraints -------------------------------------------------------------------------


def _linear_constraints(
    t: F64, h: int, period: float, bounds: tuple[F64, F64, F64, F64]
) -> tuple[F64, F64, F64]:
    """``G x <= g`` (the sampled limits) and ``E x = 0`` (at rest at t = 0)."""
    q_min, q_max, dq_max, ddq_max = bounds
    Bq, Bv, Ba = basis(t, h, period)
    n = 6 * (2 * h + 1)
    rows, rhs, eq = [], [], []
    for i in range(6):
        cols = joint_columns(i, h)
        for B, lo, hi in ((Bq, q_min[i], q_max[i]), (Bv, -dq_max[i], dq_max[i]),
                          (Ba, -ddq_max[i], ddq_max[i])):  # fmt: skip
            G = np.zeros((t.size, n))
            G[:, cols] = B
            rows += [G, -G]
            rhs += [np.full(t.size, hi), np.full(t.size, -lo)]
        # dq(0) = sum_l a_il = 0 and ddq(0) = w sum_l l b_il = 0
        e1, e2 = np.zeros(n), np.zeros(n)
        e1[cols[1 : h + 1]] = 1.0
        e2[cols[h + 1 :]] = np.arange(1, h + 1)
        eq += [e1, e2]
    return np.vstack(rows), np.concatenate(rhs), np.vstack(eq)


def _fit_bounds(traj: FourierTrajectory, bounds: tuple[F64, F64, F64, F64]) -> FourierTrajectory:
    """Shrink the oscillation about ``q0`` until the limits hold on a fine grid (1000 points
    per period). ``q0`` must lie inside the position window."""
    q_min, q_max, dq_max, ddq_max = bounds
    t = np.linspace(0.0, traj.period, 1000, endpoint=False)
    q, dq, ddq = traj.evaluate(t)
    dev = q - traj.q0
    with np.errstate(divide="ignore", invalid="ignore"):
        room = np.where(dev > 0, (q_max - traj.q0) / dev, (q_min - traj.q0) / dev)
        ratios = np.concatenate([
            np.where(np.abs(dev) > 0, room, np.inf).min(axis=0),
            dq_max / np.abs(dq).max(axis=0),
            ddq_max / np.abs(ddq).max(axis=0),
        ])  # fmt: skip
    scale = float(min(1.0, np.nanmin(ratios)))
    if scale >= 1.0:
        return traj
    return FourierTrajectory(traj.q0, traj.a * scale, traj.b * scale, traj.period)


def _resolve_bounds(
    params: UR5Params,
    q_center: ArrayLike | None,
    q_range: ArrayLike | float,
    dq_max: ArrayLike | None,
    ddq_max: ArrayLike | float,
) -> tuple[F64, F64, F64, F64]:
    center = _Q_CENTER if q_center is None else as_array(q_center, "q_center", (6,))
    half = np.broadcast_to(np.asarray(q_range, dtype=np.float64), (6,))
    if center.shape != (6,) or not np.all(np.isfinite(half)) or np.any(half <= 0):
        raise InvalidParameterError("q_center must be (6,) and q_range positive (one or six)")
    q_min = np.maximum(center - half, params.q_min)
    q_max = np.minimum(center + half, params.q_max)
    if np.any(q_min >= q_max):
        raise InvalidParameterError("q_center +- q_range lies outside the joint limits")
    v = params.dq_max if dq_max is None else as_array(dq_max, "dq_max", (6,))
    a = np.broadcast_to(np.asarray(ddq_max, dtype=np.float64), (6,)).copy()
    if np.any(v <= 0) or np.any(v > params.dq_max) or not np.all(np.isfinite(a)) or np.any(a <= 0):
        raise InvalidParameterError(
            f"dq_max must be positive and at most the joint limits {params.dq_max.tolist()}; "
            "ddq_max positive"
        )
    return q_min, q_max, np.array(v, dtype=np.float64), a


# -- design ------------------------------------------------------------------------------


def random_fourier(
    rng: np.random.Generator,
    harmonics: int,
    period: float,
    bounds: tuple[F64, F64, F64, F64],
) -> FourierTrajectory:
    """A random trajectory of the same family and bounds: ``q0`` uniform in the middle half
    of the window, coefficients uniform, at rest at t = 0, scaled to touch the limits."""
    q_min, q_max = bounds[0], bounds[1]
    mid, half = (q_min + q_max) / 2, (q_max - q_min) / 2
    q0 = mid + rng.uniform(-0.5, 0.5, 6) * half
    a = rng.uniform(-1, 1, (6, harmonics))
    b = rng.uniform(-1, 1, (6, harmonics))
    a[:, -1] -= a.sum(axis=1)  # sum_l a_l = 0 (dq(0) = 0)
    ls = np.arange(1, harmonics + 1)
    b[:, -1] -= (b @ ls) / harmonics  # sum_l l b_l = 0 (ddq(0) = 0)
    big = FourierTrajectory(q0, a * 1e3, b * 1e3, period)
    return _fit_bounds(big, bounds)


class _ClearDraws:
    """Random trajectories (:func:`random_fourier`) clear of self and floor collision: a
    draw that touches is redrawn (at most 20 times), the last one shrunk about its ``q0``."""

    def __init__(self, params: UR5Params, rng: np.random.Generator, harmonics: int,
                 period: float, bounds: tuple[F64, F64, F64, F64],
                 *, environment: Environment | None) -> None:  # fmt: skip
        self.params, self.rng, self.environment = params, rng, environment
        self.args = (harmonics, period, bounds)

    def __call__(self) -> FourierTrajectory:
        for _ in range(20):
            traj = random_fourier(self.rng, *self.args)
            if not clearance(self.params, traj, self.environment).colliding:
                return traj
        shrunk = shrink_until_clear(self.params, traj, self.environment)
        if shrunk is None:
            raise InvalidParameterError(
                "no collision-free random trajectory in the position window: move q_center "
                "away from the floor and obstacles or reduce q_range"
            )
        return shrunk


def _floor_constraints(p: UR5Params, t: F64, harmonics: int, period: float,
                       environment: Environment | None) -> list[dict[str, object]]:  # fmt: skip
    """The SLSQP floor constraint at the environment's floor (None: the mounting plane
    ``z = 0``), none when the environment has no floor."""
    floor_z = 0.0 if environment is None else environment.floor_z
    if floor_z is None:
        return []
    floor = FloorConstraint(p, t, harmonics, period, floor_z)
    return [{"type": "ineq", "fun": floor.fun, "jac": floor.jac}]


def _optimize(  # noqa: PLR0917
    p: UR5Params,
    start: FourierTrajectory,
    t: F64,
    bounds: tuple[F64, F64, F64, F64],
    max_iterations: int,
    say: Callable[[float], None],
    environment: Environment | None,
) -> scipy.optimize.OptimizeResult:
    """SLSQP on the smooth log condition number under the sampled linear limits."""
    G, g, E = _linear_constraints(t, start.harmonics, start.period, bounds)
    step = itertools.count(1)
    return scipy.optimize.minimize(
        LogCondition(p, t, start.harmonics, start.period),
        start.to_vector(),
        jac=True,
        method="SLSQP",
        constraints=[
            {"type": "ineq", "fun": lambda x: g - G @ x, "jac": lambda x: -G},
            {"type": "eq", "fun": lambda x: E @ x, "jac": lambda x: E},
            *_floor_constraints(p, t, start.harmonics, start.period, environment),
        ],
        options={"maxiter": max_iterations, "ftol": 1e-6},
        callback=lambda _x: say(0.1 + 0.9 * min(1.0, next(step) / max(1, max_iterations))),
    )


def excitation(  # noqa: PLR0913
    params: UR5Params | None = None,
    *,
    harmonics: int = 6,
    period: float = 20.0,
    n_samples: int = 60,
    q_center: ArrayLike | None = None,
    q_range: ArrayLike | float = _Q_HALF_RANGE,
    dq_max: ArrayLike | None = None,
    ddq_max: ArrayLike | float = DDQ_MAX,
    max_iterations: int = 60,
    n_random: int = 5,
    seed: int = 1,
    quality: str = "fast",
    environment: Environment | None = None,
    progress: Callable[[float], None] | None = None,
) -> Excitation:
    """Design an exciting trajectory (module docstring).

    Args:
        params: the arm (geometry and limits); default ``UR5Params()``.
        harmonics: Fourier harmonics per joint, at least 2 (at rest at t = 0 forces a single
            harmonic's coefficients to 0: no motion); period: base period [s].
        n_samples: samples per period at which the design's condition number and the
            optimizer's limits are evaluated (the limits are then checked, and kept by
            shrinking, on 1000 points per period; the reported condition numbers are on
            :data:`DENSE_SAMPLES`).
        q_center, q_range: the position window ``q_center +- q_range`` [rad] (default the
            UR's home posture ``[0, -pi/2, 0, -pi/2, 0, 0]`` +- pi/2), clipped to the limits.
        dq_max: (6,) speed bounds [rad/s], default the joint limits (3.15).
        ddq_max: acceleration bound(s) [rad/s^2], default :data:`DDQ_MAX`.
        max_iterations: SLSQP iterations; n_random: random draws for the comparison.
        seed: seeds the starting point (the best of ``n_random`` random draws) and the
            comparison draws, so the design is reproducible.
        quality: ``"fast"`` (the arguments as given, for tests and interactive use) or
            ``"full"`` (200 samples, 300 iterations, 20 random draws: minutes).
        environment: the floor and boxes the trajectory keeps clear of (None: the floor at
            the mounting plane), with the arm's self pairs (:mod:`.safety`).
        progress: called with the fraction done in [0, 1] (the random draws, then each
            SLSQP iteration against ``max_iterations``), e.g. a background job's report.
    """
    p = UR5Params() if params is None else params
    if not isinstance(p, UR5Params):
        raise InvalidParameterError(f"params must be a UR5Params, got {type(p).__name__}")
    if quality not in ("fast", "full"):
        raise InvalidParameterError(f"quality must be 'fast' or 'full', got {quality!r}")
    if quality == "full":
        n_samples, max_iterations, n_random = max(n_samples, 200), max(max_iterations, 300), 20
    checks = (("harmonics", harmonics, 2), ("n_samples", n_samples, 10),
              ("max_iterations", max_iterations, 0), ("n_random", n_random, 1))  # fmt: skip
    for name, v, lo in checks:
        if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < lo:
            raise InvalidParameterError(f"{name} must be an integer >= {lo}, got {v!r}")
    period = positive(period, "period", hi=3600.0)
    bounds = _resolve_bounds(p, q_center, q_range, dq_max, ddq_max)
    t = np.linspace(0.0, period, n_samples, endpoint=False)
    rng = np.random.default_rng(seed)
    say = progress or (lambda _f: None)

    draw = _ClearDraws(p, rng, harmonics, period, bounds, environment=environment)

    def drawn(k: int) -> FourierTrajectory:
        say(0.1 * k / (2 * n_random))  # the draws (and their collision checks) take ~10 %
        return draw()

    randoms = [drawn(k) for k in range(n_random)]
    conds = [_condition(p, r, t) for r in randoms]
    start = randoms[int(np.argmin(conds))]
    # The comparison: fresh draws (not the optimizer's start), on the dense grid.
    dense = np.linspace(0.0, period, DENSE_SAMPLES, endpoint=False)
    compare = [_condition(p, drawn(n_random + k), dense) for k in range(n_random)]
    say(0.1)

    res = _optimize(p, start, t, bounds, max_iterations, say, environment)
    best = shrink_until_clear(p, _fit_bounds(FourierTrajectory.from_vector(res.x, period),
                                             bounds), environment)  # fmt: skip
    if best is None or _condition(p, best, t) > min(conds):
        best = start  # the optimizer wandered off (or into a collision): keep the start
    cond = _condition(p, best, dense)
    c_start = _condition(p, start, dense)
    if not np.isfinite(cond):
        raise InvalidParameterError(
            f"the design's condition number is {cond}: the trajectory does not excite every "
            "base parameter (widen q_range, dq_max or ddq_max, or use more harmonics)"
        )
    return Excitation(
        trajectory=best,
        condition=cond,
        condition_random=float(np.median(compare)),
        condition_start=c_start,
        min_clearance=clearance(p, best, environment).min_distance,
        n_samples=n_samples,
        iterations=int(res.nit),
        success=bool(res.success),
        message=str(res.message),
        q_min=bounds[0],
        q_max=bounds[1],
        dq_max=bounds[2],
        ddq_max=bounds[3],
        params=p,
    )
