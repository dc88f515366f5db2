"""Clearance along a path: the first colliding sample and the smallest distance.

A path is a sequence of configurations ``q`` (N, 6) (a sampled :class:`JointInterpolation`,
the ``q`` of a :func:`~ur5core.trajectory.cartesian_dls` result, a run's ``q``), each checked
by :func:`ur5core.collision.collision`. Checking every sample of a 10 s run at 1 kHz would
cost 10^4 full checks; instead samples are skipped only where a bound *certifies* them.

**The bound.** Joint j turns the links j..6 about the axis z_{j-1} through the origin of DH
frame j-1; a point of link k >= j lies within ``R_j = max_k (sum_{m=j..k} l_m + rho_k)`` of it
(``l_m = sqrt(a_m^2 + d_m^2)`` the fixed distance between the origins of DH frames m-1 and m,
``rho_k`` the largest vertex norm of hull k in its frame). Between two samples moving along
the straight joint-space segment ``dq``, no point of the arm moves farther than
``sum_j R_j |dq_j|``, so no pair distance changes by more than ``L(dq) = 2 sum_j R_j |dq_j|``
(both bodies of a self pair move). Along the path the cumulative ``C_k = sum L`` bounds
``|d_k - d_i| <= C_k - C_i``.

**The walk.** From a checked sample i with distance ``d_i`` (to ``margin``: ``g_i = d_i -
margin``), every sample k with ``C_k - C_i < |g_i| / 2`` is on the same side of the margin,
so the next checked sample is the first one beyond. The first checked sample with ``g < 0`` is
therefore the path's first colliding sample, exactly. Then the intervals between checked
samples whose certified lower bound ``(d_i + d_j - (C_j - C_i)) / 2`` is more than ``tol``
below the smallest checked distance are bisected until none is: ``min_distance`` is the
path's smallest sample distance to within ``tol``, and ``lower_bound`` is certified.

Motion *between* samples is not checked beyond the bound: what happens between two samples
of a run is as coarse as its output grid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validation import as_joints
from .collision import Environment, collision, link_hulls
from .errors import InvalidParameterError, ShapeError
from .params import UR5Params, cached_per_params

__all__ = ["PathClearance", "lever_arms", "path_clearance"]

F64 = NDArray[np.float64]
MIN_TOL = 1e-6
_GRID = 33  # the first, uniform batch of samples checked


@dataclass(frozen=True)
class PathClearance:
    """The collision summary of a path of N configurations.

    Attributes:
        first_contact: index of the first sample closer than ``margin`` (None: none is).
        t_contact: its time [s] when the path has times, else None.
        contact_pairs: the colliding pairs at ``first_contact``, deepest first (empty if none).
        contact_distance: ``min_distance`` at ``first_contact`` [m] (None if none).
        min_distance: smallest signed distance over the samples [m], to within ``tol``.
        argmin: index of the checked sample achieving it; ``t_min`` its time (or None).
        min_pair: the pair achieving it (two body names).
        lower_bound: every sample's distance is at least this [m] (certified by the bound).
        checked: how many of the N samples were checked.
        n_samples: N.
        margin, tol: the margin and tolerance used [m].
    """

    first_contact: int | None
    t_contact: float | None
    contact_pairs: tuple[tuple[str, str], ...]
    contact_distance: float | None
    min_distance: float
    argmin: int
    t_min: float | None
    min_pair: tuple[str, str]
    lower_bound: float
    checked: int
    n_samples: int
    margin: float
    tol: float

    @property
    def colliding(self) -> bool:
        """Whether some sample is closer than ``margin``."""
        return self.first_contact is not None


@cached_per_params
def _lever_arms(params: UR5Params) -> tuple[float, ...]:
    ell = [math.hypot(float(a), float(d)) for a, d in zip(params.a, params.d, strict=True)]
    rho = [float(np.max(np.linalg.norm(h, axis=1))) for h in link_hulls()]
    out = []
    for j in range(1, 7):
        out.append(max(sum(ell[j - 1 : k]) + rho[k] for k in range(j, 7)))
    return tuple(out)


def lever_arms(params: UR5Params) -> F64:
    """(6,) ``R_j`` [m]: no point of the links j..6 is farther than it from joint j's axis."""
    return np.array(_lever_arms(params))


class _Walk:
    """The checked samples of one path (distances cached by index)."""

    def __init__(
        self, params: UR5Params, Q: F64, environment: Environment | None, margin: float
    ) -> None:
        self.params, self.Q, self.environment, self.margin = params, Q, environment, margin
        step = 2.0 * np.abs(np.diff(Q, axis=0)) @ lever_arms(params)
        self.C = np.concatenate([[0.0], np.cumsum(step)])
        self.d: dict[int, float] = {}
        self._bounds: dict[tuple[int, int], float] = {}  # _interval's, as d never changes
        self._where: dict[int, tuple[Any, int]] = {}  # index -> (Collision, row)

    def check(self, idx: list[int]) -> None:
        """Check the samples ``idx`` not checked yet (one batched call)."""
        new = [i for i in idx if i not in self.d]
        if not new:
            return
        c = collision(self.params, self.Q[new], self.environment, margin=self.margin)
        for row, i in enumerate(new):
            self.d[i] = float(c.min_distance[row])
            self._where[i] = (c, row)

    def pairs(self, i: int) -> tuple[tuple[str, str], ...]:
        """The colliding pairs of checked sample i, deepest first (or its closest pair)."""
        c, row = self._where[i]
        return c.pairs_of(row)

    def _interval(self, i: int, j: int) -> float:
        """Certified lower bound of the distances of the samples strictly between i and j
        (each interval computed once: the walk revisits every unsplit one)."""
        lb = self._bounds.get((i, j))
        if lb is None:
            C = self.C
            Ck = C[i + 1 : j]
            lb = float(np.min(np.maximum(self.d[i] - (Ck - C[i]), self.d[j] - (C[j] - Ck))))
            self._bounds[(i, j)] = lb
        return lb

    def walk(self, tol: float, max_checks: int | None) -> tuple[int | None, float]:
        """Bisect until the first colliding sample is pinned and the minimum is within ``tol``
        (or ``max_checks`` samples are checked: then only the first contact is pinned).

        Returns the first colliding sample (None: none) and the certified lower bound.
        """
        n = self.Q.shape[0]
        self.check(sorted(set(np.linspace(0, n - 1, min(n, _GRID)).astype(int).tolist())))
        while True:
            idx = sorted(self.d)
            hits = [i for i in idx if self.d[i] < self.margin]
            first = hits[0] if hits else n
            best = min(self.d.values())
            todo, bound = [], best
            refine = max_checks is None or len(self.d) < max_checks
            for i, j in zip(idx[:-1], idx[1:], strict=True):
                if j - i < 2:
                    continue
                lb = self._interval(i, j)
                if (j <= first and lb < self.margin) or (refine and lb < best - tol):
                    todo.append((i + j) // 2)
                else:
                    bound = min(bound, lb)
            if not todo:
                return (first if hits else None), bound
            self.check(todo)


def _path(path: Any, t: ArrayLike | None) -> tuple[F64, F64 | None]:
    if hasattr(path, "q") and not isinstance(path, np.ndarray):
        Q, times = path.q, getattr(path, "t", None) if t is None else t
    else:
        Q, times = path, t
    Q = as_joints(Q, "q")
    if Q.ndim != 2 or Q.shape[0] < 1:
        raise ShapeError(f"a path must be (N, 6) configurations with N >= 1, got {Q.shape}")
    if times is None:
        return Q, None
    times = np.asarray(times, dtype=np.float64)
    if times.shape != (Q.shape[0],):
        raise ShapeError(f"t must have shape ({Q.shape[0]},) like the path, got {times.shape}")
    return Q, times


def path_clearance(
    params: UR5Params,
    path: Any,
    environment: Environment | None = None,
    *,
    t: ArrayLike | None = None,
    margin: float = 0.0,
    tol: float = 1e-3,
    max_checks: int | None = None,
) -> PathClearance:
    """The first colliding sample and the smallest distance along a path (see the module).

    Args:
        params: the arm.
        path: (N, 6) joint angles [rad], or anything with ``q`` (N, 6) and optionally ``t``
            (N,): a :class:`~ur5core.trajectory.JointTrajectory`, a
            :class:`~ur5core.trajectory.CartesianDLSResult`, a run.
        environment: floor and boxes (None: :class:`Environment` ``()``).
        t: (N,) sample times [s] (default the path's ``t``, if any).
        margin: clearance below which a sample counts as colliding [m].
        tol: how far above the true smallest sample distance ``min_distance`` may be [m].
        max_checks: stop refining the minimum after about this many checks (None: never);
            the first contact is pinned regardless and ``lower_bound`` stays certified.

    Returns:
        :class:`PathClearance`.
    """
    Q, times = _path(path, t)
    try:
        margin, tol = float(margin), float(tol)
    except (TypeError, ValueError):
        raise InvalidParameterError("margin and tol must be numbers [m]") from None
    if not math.isfinite(margin) or not (math.isfinite(tol) and tol >= MIN_TOL):
        raise InvalidParameterError(
            f"margin must be finite and tol >= {MIN_TOL:g} m, got {margin!r}, {tol!r}"
        )
    walk = _Walk(params, Q, environment, margin)
    first, lower = walk.walk(tol, max_checks)
    k = min(walk.d, key=lambda i: walk.d[i])

    def at(i: int | None) -> float | None:
        return None if times is None or i is None else float(times[i])

    return PathClearance(
        first_contact=first,
        t_contact=at(first),
        contact_pairs=walk.pairs(first) if first is not None else (),
        contact_distance=walk.d[first] if first is not None else None,
        min_distance=walk.d[k],
        argmin=k,
        t_min=at(k),
        min_pair=walk.pairs(k)[0],
        lower_bound=lower,
        checked=len(walk.d),
        n_samples=int(Q.shape[0]),
        margin=margin,
        tol=tol,
    )
