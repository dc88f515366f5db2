"""Clearance along a path: the first colliding sample and the smallest distance.

A path is a sequence of configurations ``q`` (N, 6) (a sampled :class:`JointInterpolation`,
the ``q`` of a :func:`~ur5core.trajectory.cartesian_dls` result, a run's ``q``), each checked
by :func:`ur5core.collision.collision`. Checking every sample of a 10 s run at 1 kHz would
cost 10^4 full checks; instead samples are skipped only where a bound *certifies* them.

**The bounds**, one per pair. A pair's distance depends only on the joints that move one of
its bodies relative to the other, ``J``: for links a < b the joints a+1..b (the distance of
link b seen from link a; a distance is unchanged by a motion of both bodies together), for
link b and a box the joints 1..b, for link b and the floor the joints 2..b (a turn about the
vertical axis of joint 1 keeps every height). Along the straight joint-space segment ``dq``
between two samples, a point at distance ``rho`` from joint j's axis moves by at most ``rho
|dq_j|`` per joint, and the signed distance of convex bodies changes by no more than the
largest displacement, penetrating or not. Two bounds on that displacement:

* *reach*: no point of link b is farther than ``R_jb = |a_j| + sum_{m=j+1..b} l_m + rho_b``
  from joint j's axis (``|a_j|`` the distance of the origin of DH frame j from that axis, as
  ``d_j`` runs along it; ``l_m = sqrt(a_m^2 + d_m^2)`` the fixed distance between the origins
  of DH frames m-1 and m, ``rho_b`` the largest vertex norm of hull b in its frame), so the
  distance changes by at most ``sum_{j in J} R_jb |dq_j|``;
* *local*: what moves the distance is the motion near the other body. Seen from one body
  (the reference: link b with ``c`` the origin of DH frame b-1, on joint b's axis; or, for
  links a < b, link a with ``c`` on joint a+1's axis), the reference lies within ``s`` of a
  point ``c`` fixed to it and every axis of ``J`` passes within ``e`` of ``c`` (chain lengths
  again). A point of the other body at ``u = |x - c|`` moves at most ``(u + e) dTheta``
  (``Theta = sum_{j in J} |dq_j|`` along the path), so by Gronwall at most ``(u_0 + e)
  (exp(Theta) - 1)``; and it is at least ``max(d_0, u_0 - s)`` from the reference. The
  smallest of ``max(d_0, u_0 - s) - (u_0 + e)(exp(Theta) - 1)`` over ``u_0`` is at ``u_0 = s +
  d_0``: the distance is at least ``d_0 - (w + d_0)(exp(Theta) - 1)``, ``w = s + e``, as long
  as that is positive (the argument is on unsigned distances). Base / upper arm: ``w`` is
  0.14 m (the base around the shoulder's centre) against a reach of 0.94 m per joint.

So from a checked sample i with pair distance (or lower bound) ``b_i``, the pair's distance at
a later sample k is at least ``b_i - (C_k - C_i)`` with ``C`` the cumulative reach bound, and
at least ``b_i - lam_i (Theta_k - Theta_i)`` with ``lam_i = (w + b_i^+) exp(Theta_j -
Theta_i)`` when that is positive (``exp(x) - 1 <= x exp(x)``); likewise from the next checked
sample j backwards.

**The walk.** A uniform grid of samples is checked first. Between two consecutive checked
samples i < j, each pair's distance at every sample between is at least the larger of its two
lines from i and from j, whose smallest value over the interval is where they cross (or at an
end): :func:`_two_sided`; the interval's certified lower bound is the smallest over the pairs
of the larger of the local and reach values (the local one where positive). Each round
refines the intervals whose bound is below ``margin`` and that lie before the first sample
known to be closer than ``margin`` (so that sample is the path's first colliding one,
exactly), and those whose bound is more than ``tol`` below the smallest known distance, until
none is left: ``min_distance`` is then the path's smallest sample distance to within ``tol``,
and ``lower_bound`` is certified.

The floor pairs walk on their own samples: a floor distance is exact and cheap without a full
check (the lowest hull vertex, numpy over a batch: about 3 us a sample against 45 us), so a
floor interval is refined at its quarters by floor distances alone, the other pairs' intervals
(between fully checked samples) at their midpoints by a full check. A sample whose floor
distance is below ``margin`` collides, and one below every distance known is the closest so
far: whichever is the first contact or the minimum at the end is then checked in full (its
pairs, and a self or box pair that may be closer still). On the report's regulation runs the
arm is 0.78 m deep in the floor: the walk checks about 35 samples in full and 120 - 200 by
their floor distances.

Motion *between* samples is not checked beyond the bound: what happens between two samples
of a run is as coarse as its output grid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._collision_bounds import floor_distances
from ._validation import as_joints
from .collision import (
    FLOOR,
    LINK_NAMES,
    Environment,
    _geometry,
    collision,
    floor_hull_vertices,
    link_hulls,
)
from .errors import InvalidParameterError, ShapeError
from .kinematics import dh_transforms, frames_unchecked
from .params import UR5Params

__all__ = ["PairMotion", "PathClearance", "lever_arms", "pair_motion", "path_clearance"]

F64 = NDArray[np.float64]
MIN_TOL = 1e-6
_GRID = 33  # the first, uniform batch of samples checked
_ROUND = 1e-9  # joint motions are inflated by this fraction: rounding never loosens a bound
_SPLIT = 4  # a floor interval is refined at its quarters (a floor check costs little)
_THETA = 1.0  # [rad] the local bound only between samples less than this apart in its joints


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
        checked: how many of the N samples were checked (by a full collision check).
        floor_checked: how many others had their floor distances alone computed.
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
    floor_checked: int
    n_samples: int
    margin: float
    tol: float

    @property
    def colliding(self) -> bool:
        """Whether some sample is closer than ``margin``."""
        return self.first_contact is not None


class PairMotion(NamedTuple):
    """How fast each of P pairs' distance can change (see the module).

    Attributes:
        reach: (P, 6) ``R_jb`` [m] for the joints j that move the pair, 0 for the others: the
            distance changes by at most ``reach @ |dq|``.
        joints: (P, 6) 1.0 for the joints that move the pair, else 0.0 (``Theta = joints @
            |dq|``).
        local: (P,) ``w = s + e`` [m] of the local bound.
    """

    reach: F64
    joints: F64
    local: F64


# By kinematic geometry: each run's plant is a new parameter object (a payload, a model
# error), and the tables cost about 0.8 ms.
_MOTION: dict[tuple[float, ...], tuple[F64, F64, F64]] = {}


def _link_motion(params: UR5Params) -> tuple[F64, F64, F64]:
    """:func:`_link_tables` of the geometry of ``params``, computed once."""
    key = _geometry(params)
    tables = _MOTION.get(key)
    if tables is None:
        if len(_MOTION) >= 16:
            _MOTION.clear()
        tables = _MOTION[key] = _link_tables(params)
    return tables


def _link_tables(params: UR5Params) -> tuple[F64, F64, F64]:
    """Per link, the tables of :func:`pair_motion`: ``R`` (7, 6), ``R[b, j - 1] = R_jb`` (j <=
    b, else 0); ``w_b`` (8, 7), ``w_b[j0, b]`` the local constant seen from link b for the
    joints j0..b; ``w_a`` (7, 7), ``w_a[a, b]`` seen from link a for the joints a+1..b."""
    a = np.abs(np.asarray(params.a, dtype=np.float64))
    ell = [math.hypot(float(x), float(y)) for x, y in zip(params.a, params.d, strict=True)]
    hulls = link_hulls()
    rho = [float(np.max(np.linalg.norm(h, axis=1))) for h in hulls]
    A0 = dh_transforms(params, np.zeros(6))  # frame j-1's origin in frame j does not turn with q_j

    def chain(lo: int, hi: int) -> float:  # sum of l_m, m = lo..hi
        return sum(ell[lo - 1 : hi])

    R = np.zeros((7, 6))
    w_b = np.full((8, 7), math.inf)
    w_b[:, 0] = rho[0]  # the base against a box: no joint moves it (any positive w will do)
    w_a = np.full((7, 7), math.inf)
    for b in range(1, 7):
        for j in range(1, b + 1):
            R[b, j - 1] = a[j - 1] + chain(j + 1, b) + rho[b]
        # seen from link b: c = the origin of frame b-1, on joint b's axis; the axis of joint
        # j < b passes within |a_j| + sum_{m=j+1..b-1} l_m of it
        c = np.linalg.inv(A0[b - 1])[:3, 3]
        s = float(np.max(np.linalg.norm(hulls[b] - c, axis=1)))
        for j0 in range(1, b + 2):
            e = max([a[j - 1] + chain(j + 1, b - 1) for j in range(j0, b)], default=0.0)
            w_b[j0, b] = s + e
    for lo in range(6):
        # seen from link lo: c = (0, 0, d_{lo+1}) in frame lo, on joint lo+1's axis; the axis
        # of joint j > lo+1 passes through the origin of frame j-1, within |a_{lo+1}| +
        # sum_{m=lo+2..j-1} l_m of c
        c = np.array([0.0, 0.0, float(params.d[lo])])
        s = float(np.max(np.linalg.norm(hulls[lo] - c, axis=1)))
        for b in range(lo + 2, 7):
            e = max(a[lo] + chain(lo + 2, j - 1) for j in range(lo + 2, b + 1))
            w_a[lo, b] = s + e
    return R, w_b, w_a


def lever_arms(params: UR5Params) -> F64:
    """(7, 6) ``R_jb`` [m] at ``[b, j - 1]``: no point of link b (0 = base .. 6) is farther
    than it from joint j's axis (0 for the joints j > b, which do not move it)."""
    return _link_motion(params)[0].copy()


def pair_motion(params: UR5Params, pair_names: tuple[tuple[str, str], ...]) -> PairMotion:
    """The bounds of the pairs ``pair_names`` (a :class:`~ur5core.collision.Collision`'s:
    (link, link) base-first, (link, "floor"), (link, box name)), see the module. A pair whose
    first name is not a link, or a link pair in the other order (which would bound it by the
    joints of neither), is an :class:`InvalidParameterError`."""
    R, w_b, w_a = _link_motion(params)
    link = {name: i for i, name in enumerate(LINK_NAMES)}
    P = len(pair_names)
    reach, joints, local = np.zeros((P, 6)), np.zeros((P, 6)), np.empty(P)
    for m, (first, second) in enumerate(pair_names):
        if first not in link or (second in link and link[second] <= link[first]):
            raise InvalidParameterError(
                f"pair_names[{m}] = ({first!r}, {second!r}): a pair is (link, link) in the "
                f"order of {list(LINK_NAMES)}, or (link, 'floor' or a box name)"
            )
        b = link[first] if second not in link else link[second]
        lo = link[first] if second in link else 1 if second == FLOOR else 0  # joints lo+1..b
        joints[m, lo:b] = 1.0
        reach[m, lo:b] = R[b, lo:b]
        local[m] = min(w_b[lo + 1, b], w_a[lo, b] if second in link else math.inf)
    return PairMotion(reach, joints, local)


def _two_sided(bi: F64, bj: F64, si: Any, sj: Any, x: F64) -> F64:
    """``min over 0 <= y <= x of max(bi - si y, bj - sj (x - y))``, elementwise (slopes
    ``si + sj > 0``): where the two lines cross, or at an end of the interval."""
    cross = (sj * bi + si * bj - si * sj * x) / (si + sj)
    return np.maximum(np.maximum(bi - si * x, bj - sj * x), cross)


def _interval_bounds(Bi: F64, Bj: F64, dA: F64, motion: PairMotion) -> F64:
    """Certified lower bounds (M,) of P pairs' distances at every sample between two samples
    of pair distances (or lower bounds) ``Bi``, ``Bj`` (M, P), the joints having moved by
    ``dA`` (M, 6) (``sum |dq_j|`` from one to the other): per pair the larger of the reach and
    the local bound (where positive), each the smallest over the interval of the larger of its
    lines from either end (:func:`_two_sided`); the smallest over the pairs."""
    # the reach lines have slope 1: _two_sided's crossing is (bi + bj - x) / 2 (the same values)
    x = dA @ motion.reach.T
    reach = np.maximum(np.maximum(Bi, Bj) - x, (Bi + Bj - x) * 0.5)
    theta = dA @ motion.joints.T
    grow = np.exp(np.minimum(theta, _THETA))  # exp(x) - 1 <= x exp(theta) for x <= theta
    li, lj = (
        (motion.local + np.maximum(Bi, 0.0)) * grow,
        (motion.local + np.maximum(Bj, 0.0)) * grow,
    )
    local = _two_sided(Bi, Bj, li, lj, theta)
    valid = (local > 0.0) & (theta < _THETA)  # beyond, the local bound says nothing
    return np.where(valid, np.maximum(local, reach), reach).min(axis=1, initial=math.inf)


def _intervals(idx: NDArray[np.intp]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """The consecutive ``i < j`` of ascending ``idx`` with samples between them."""
    i, j = idx[:-1], idx[1:]
    wide = j - i >= 2
    return i[wide], j[wide]


class _Walk:
    """The checked samples of one path (``done``: by :func:`ur5core.collision.collision`),
    their distances ``D`` and pair bounds ``B``; and the samples whose floor distances
    ``F`` alone are known (``floor_known``, a superset: far cheaper, numpy for a batch)."""

    def __init__(
        self, params: UR5Params, Q: F64, environment: Environment | None, margin: float
    ) -> None:
        self.params, self.Q, self.environment, self.margin = params, Q, environment, margin
        self.floor_z = (environment or Environment()).floor_z
        n = Q.shape[0]
        self.A = np.zeros((n, 6))  # cumulative |dq_j| along the path
        np.cumsum(np.abs(np.diff(Q, axis=0)), axis=0, out=self.A[1:])
        self.A *= 1.0 + _ROUND
        self.D = np.full(n, np.inf)
        # pair bounds (exact or lower) of the checked samples, (checked, P), sample i's at row
        # brow[i]; floor distances (6 or 0 columns) of the samples known by them, at frow[i]
        self.B, self.brow = np.empty((0, 0)), np.full(n, -1, dtype=np.intp)
        self.F, self.frow = np.empty((0, 0)), np.full(n, -1, dtype=np.intp)
        self.done = np.zeros(n, dtype=bool)
        self.floor_known = np.zeros(n, dtype=bool)
        self._mark = np.zeros(n, dtype=bool)  # scratch: the walk's samples of a round
        self._order = np.full(n, np.inf)  # when each sample was checked
        self._where: dict[int, tuple[Any, int]] = {}  # index -> (Collision, row)

    @property
    def checked(self) -> NDArray[np.intp]:
        """The checked sample indices, ascending."""
        return np.flatnonzero(self.done)

    def _first(self, names: tuple[tuple[str, str], ...]) -> None:
        floor = [m for m, (_, other) in enumerate(names) if other == FLOOR]
        self.floor_cols = np.array(floor, dtype=np.intp)  # links 1..6, in order
        self.other_cols = np.array([m for m in range(len(names)) if m not in floor], np.intp)
        motion = pair_motion(self.params, names)
        self.floor_motion = PairMotion(*(x[self.floor_cols] for x in motion))
        self.other_motion = PairMotion(*(x[self.other_cols] for x in motion))
        self.B = np.empty((0, len(names)))
        self.F = np.empty((0, len(floor)))

    def check(self, idx: NDArray[np.intp]) -> None:
        """Check the samples ``idx`` (ascending, none checked yet) in one batched call."""
        c = collision(self.params, self.Q[idx], self.environment, margin=self.margin)
        if not self._where:
            self._first(c.pair_names)
        self.brow[idx] = len(self.B) + np.arange(idx.size)
        self.B = np.concatenate([self.B, c.bounds])
        self._floor(idx, c.bounds[:, self.floor_cols])  # exact: the lowest hull vertices
        self.D[idx], self.done[idx], self.floor_known[idx] = c.min_distance, True, True
        self._order[idx] = len(self._where) + np.arange(idx.size)
        for row, i in enumerate(idx.tolist()):
            self._where[i] = (c, row)

    def check_floor(self, idx: NDArray[np.intp]) -> None:
        """The floor distances of the samples ``idx`` alone, exactly as ``collision`` has them
        (the lowest vertex of each hull)."""
        floor_z = self.floor_z
        assert floor_z is not None
        frames = frames_unchecked(self.params, self.Q[idx])
        self._floor(idx, floor_distances(frames, floor_hull_vertices()) - floor_z)

    def _floor(self, idx: NDArray[np.intp], values: F64) -> None:
        self.frow[idx] = len(self.F) + np.arange(idx.size)
        self.F = np.concatenate([self.F, values])
        self.floor_known[idx] = True

    def argmin(self) -> int:
        """The checked sample of smallest distance (of equal ones, the first checked)."""
        idx = self.checked
        d = self.D[idx]
        return int(idx[np.argmin(np.where(d == d.min(), self._order[idx], np.inf))])

    def pairs(self, i: int) -> tuple[tuple[str, str], ...]:
        """The colliding pairs of checked sample i, deepest first (or its closest pair)."""
        c, row = self._where[i]
        return c.pairs_of(row)

    def _known(self) -> tuple[int, float, list[int]]:
        """The first sample known to collide (N: none), the smallest known distance, and the
        samples known only by their floor distances to be either (to be checked in full)."""
        n, margin = self.Q.shape[0], self.margin
        idx = self.checked
        d = self.D[idx]
        hits = idx[d < margin]
        first = int(hits[0]) if hits.size else n
        best, pin = float(d.min()), []
        if self.floor_cols.size:  # the checked samples' floor distances are among these
            fdx = np.flatnonzero(self.floor_known)
            low = self.F[self.frow[fdx]].min(axis=1)
            floor_hits = fdx[low < margin]
            if floor_hits.size and floor_hits[0] < first:
                first = int(floor_hits[0])
                pin.append(first)
            k = int(np.argmin(low))
            if low[k] < best:
                best = float(low[k])
                pin.append(int(fdx[k]))
        return first, best, pin

    def _bounds(self, floor: bool) -> tuple[NDArray[np.intp], NDArray[np.intp], F64]:
        """The intervals ``i < j`` between consecutive samples of known floor distances
        (``floor``) or checked ones, and their lower bounds on the floor pairs or the others."""
        if floor:
            i, j = _intervals(np.flatnonzero(self.floor_known))
            Bi, Bj, motion = self.F[self.frow[i]], self.F[self.frow[j]], self.floor_motion
        else:
            i, j = _intervals(self.checked)
            oc = self.other_cols
            Bi, Bj = self.B[self.brow[i]][:, oc], self.B[self.brow[j]][:, oc]
            motion = self.other_motion
        return i, j, _interval_bounds(Bi, Bj, self.A[j] - self.A[i], motion)

    def walk(self, tol: float, max_checks: int | None) -> tuple[int | None, float]:
        """Refine until the first colliding sample is pinned and the minimum is within ``tol``
        (or ``max_checks`` samples are checked: then only the first contact is pinned).

        Each round bounds every interval at once (:func:`_interval_bounds`): for the floor
        pairs between consecutive samples of known floor distances, for the other pairs
        between consecutive checked samples; and refines those that could hide a colliding
        sample before the first known one, or a distance more than ``tol`` below the smallest
        known one: a checked interval at its midpoint, a floor interval at its quarters by
        their floor distances alone. When none is left, a sample known by its floor distances
        alone to be the first colliding one or the closest is checked in full.

        Returns the first colliding sample (None: none) and the certified lower bound.
        """
        n, margin = self.Q.shape[0], self.margin
        self.check(np.unique(np.linspace(0, n - 1, min(n, _GRID)).astype(np.intp)))
        quarters = np.arange(1, _SPLIT)
        while True:
            first, best, pin = self._known()
            refine = max_checks is None or self.checked.size < max_checks
            i, j, lb = self._bounds(floor=False)
            fi, fj, lb_floor = self._bounds(floor=True)
            todo = ((j <= first) & (lb < margin)) | (refine & (lb < best - tol))
            ftodo = ((fj <= first) & (lb_floor < margin)) | (refine & (lb_floor < best - tol))
            full = (i[todo] + j[todo]) // 2
            fi, fj = fi[ftodo], fj[ftodo]
            floor_only = np.unique(fi[:, None] + (fj - fi)[:, None] * quarters // _SPLIT)
            floor_only = floor_only[~self.floor_known[floor_only]]
            if full.size and floor_only.size:  # not those checked in full (setdiff1d sorts)
                self._mark[full] = True
                floor_only = floor_only[~self._mark[floor_only]]
                self._mark[full] = False
            if not full.size and not floor_only.size:
                full = np.unique(np.array(pin, dtype=np.intp))
                if not full.size:
                    lower = min(
                        best, float(lb.min(initial=best)), float(lb_floor.min(initial=best))
                    )
                    return (first if first < n else None), lower
            if full.size:
                self.check(full)
            if floor_only.size:
                self.check_floor(floor_only)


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
    k = walk.argmin()

    def at(i: int | None) -> float | None:
        return None if times is None or i is None else float(times[i])

    return PathClearance(
        first_contact=first,
        t_contact=at(first),
        contact_pairs=walk.pairs(first) if first is not None else (),
        contact_distance=float(walk.D[first]) if first is not None else None,
        min_distance=float(walk.D[k]),
        argmin=k,
        t_min=at(k),
        min_pair=walk.pairs(k)[0],
        lower_bound=lower,
        checked=int(walk.checked.size),
        floor_checked=int(np.count_nonzero(walk.floor_known & ~walk.done)),
        n_samples=int(Q.shape[0]),
        margin=margin,
        tol=tol,
    )
