"""The distance engine behind :func:`ur5core.collision.collision`: exact where it matters.

Checking all 34 pairs of a configuration by GJK/EPA costs most of a check, and most pairs are
far apart. So each link also has a **bounding capsule** (a segment and a radius that contain
every hull vertex, hence the hull: a capsule is convex), and a configuration is checked in two
steps:

1. one ``pin.computeDistances`` call places everything (our kinematics, in C++) and
   evaluates the cheap pairs: capsule/capsule for each link pair, capsule/box for each box
   pair (their *bounds*), and hull/floor (coal's half-space test: the lowest vertex, exact);
2. the link and box pairs are then taken in increasing order of their bound and each
   computed exactly on the hulls, until the next bound is at least ``max(best, margin)``.

**Why a capsule distance bounds the hulls' signed distance**, penetrating or not: the signed
distance is minus the penetration depth, which is at most the overlap of the two shapes'
projections on any axis, and a subset penetrates no deeper than its superset. Along the
direction of the segments' closest points (or, if they meet, a direction normal to both),
the capsules overlap by at most ``r1 + r2 - s`` (``s`` the segments' distance); apart, the
capsules' distance ``s - r1 - r2`` is at most the hulls'. coal computes capsule/capsule in
closed form; capsule/box by GJK to its tolerance (1e-6), so a bound is lowered by
``_GJK_SLACK`` before it is compared.

Hence ``min_distance``, the closest pair, its witness points, ``colliding`` and every pair
closer than ``margin`` (``pairs``) are exact; a pair left out holds its bound (at least
``margin`` and at least ``min_distance``), and :meth:`Checker.complete` computes those on
demand (``Collision.distances``).

**Exact distances** use GJK/EPA to 1e-10 (coal's default is 1e-6). Pinocchio's per-pair
solvers warm-start from the previous query, so at 1e-6 a value depends on the call history
by up to 1e-6 (and a 1e-16 change of a placement can stop GJK an iteration earlier); at 1e-10
the values of polytopes agree with a fresh ``coal.distance`` on the same placements to about
1e-11, whatever was computed before. That costs no measurable time (GJK on polytopes ends
in a few more iterations).
"""

from __future__ import annotations

import math
import threading
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .params import UR5Params

F64 = NDArray[np.float64]


@lru_cache(maxsize=1)
def link_capsules() -> tuple[F64, F64]:
    """Bounding capsules of the hulls: endpoints (7, 2, 3) in DH frame i [m], radii (7,).

    The axis is the hull's principal axis through its centroid; for each of a few radii from
    the smallest possible (the largest distance of a vertex from the axis) up, the segment is
    the shortest one that keeps every vertex within the radius, and the capsule of least
    volume is kept.
    """
    from .collision import link_hulls

    ends, radii = [], []
    for V in link_hulls():
        c = V.mean(axis=0)
        axis = np.linalg.svd(V - c, full_matrices=False)[2][0]
        t = (V - c) @ axis
        rho = np.linalg.norm((V - c) - t[:, None] * axis, axis=1)
        best = None
        for r in rho.max() * np.linspace(1.0, 2.0, 41):
            half = np.sqrt(np.maximum(r * r - rho * rho, 0.0))
            # vertex v is within r of [lo, hi] iff lo - half_v <= t_v <= hi + half_v
            lo, hi = (t + half).min(), (t - half).max()
            if hi < lo:  # one point of the axis is within r of every vertex
                lo = hi = 0.5 * (lo + hi)
            volume = np.pi * r * r * (hi - lo) + 4.0 / 3.0 * np.pi * r**3
            if best is None or volume < best[0]:
                best = (volume, lo, hi, r)
        assert best is not None
        _, lo, hi, r = best
        ends.append([c + lo * axis, c + hi * axis])
        radii.append(r * (1.0 + 1e-9) + 1e-12)  # rounding: the hull stays strictly inside
    return np.asarray(ends), np.asarray(radii)


class Checker:
    """The geometry of one (params, environment) and its Pinocchio workspace.

    One ``GeometryModel`` holds the hulls (objects 0..6), the floor, the boxes and the
    capsules. Its active collision pairs are the bound and floor pairs (one
    ``pin.computeDistances``), its inactive ones the exact pairs (one ``pin.computeDistance``
    each). Everything writes into one ``GeometryData``: a lock serialises callers.
    """

    def __init__(self, params: UR5Params, environment: Any, link_pairs: list[tuple[int, int]]):
        import coal
        import pinocchio as pin

        from .collision import FLOOR, LINK_NAMES, _convex, link_hulls
        from .dynamics import build_model

        self.model = build_model(params)
        self.data = self.model.createData()
        gm = pin.GeometryModel()
        ends, radii = link_capsules()
        frames = []
        for i, (name, hull) in enumerate(zip(LINK_NAMES, link_hulls(), strict=True)):
            if i == 0:
                joint, placement = 0, pin.SE3.Identity()
            else:  # the frame "link{i}" of build_model is DH frame i
                frame = self.model.frames[self.model.getFrameId(f"link{i}")]
                joint, placement = frame.parentJoint, frame.placement
            frames.append((joint, placement))
            gm.addGeometryObject(pin.GeometryObject(name, joint, placement, _convex(hull)))
        names = list(LINK_NAMES)
        exact = list(link_pairs)
        bound: list[tuple[int, int]] = []  # per exact pair, the geometry pair bounding it
        floor_pairs: list[tuple[int, int]] = []
        if environment.floor_z is not None:
            plane = coal.Halfspace(np.array([0.0, 0.0, 1.0]), environment.floor_z)
            floor = gm.addGeometryObject(pin.GeometryObject(FLOOR, 0, pin.SE3.Identity(), plane))
            names.append(FLOOR)
            floor_pairs = [(i, floor) for i in range(1, 7)]
        boxes = []
        for box in environment.boxes:
            pose = pin.SE3(box.rotation(), np.array(box.center))
            k = gm.addGeometryObject(pin.GeometryObject(box.name, 0, pose, coal.Box(*box.size)))
            names.append(box.name)
            boxes.append(k)
            exact += [(i, k) for i in range(7)]
        capsule = []
        for i, ((joint, placement), (a, b), r) in enumerate(zip(frames, ends, radii, strict=True)):
            local = pin.SE3(_frame_along(b - a), 0.5 * (a + b))
            shape = coal.Capsule(float(r), float(np.linalg.norm(b - a)))
            obj = pin.GeometryObject(f"capsule{i}", joint, placement * local, shape)
            capsule.append(gm.addGeometryObject(obj))
        bound = [(capsule[i], capsule[j] if j < 7 else j) for i, j in exact]
        L = len(link_pairs)
        # in the order of the results: self bounds, floor pairs, box bounds; then the exact
        # pairs, inactive: computeDistances skips them, computeDistance takes them one by one
        checked = bound[:L] + floor_pairs + bound[L:]
        for i, j in checked + exact[:L] + exact[L:]:
            gm.addCollisionPair(pin.CollisionPair(i, j))
        self.geometry = gm
        self.geometry_data = gd = pin.GeometryData(gm)
        n = len(checked)
        for k in range(n, n + len(exact)):
            gd.deactivateCollisionPair(k)
            gd.distanceRequests[k].gjk_tolerance = GJK_TOLERANCE
            gd.distanceRequests[k].epa_tolerance = GJK_TOLERANCE
        self.exact_k = [n + m for m in range(L)] + [-1] * len(floor_pairs)
        self.exact_k += [n + m for m in range(L, len(exact))]
        self.shapes = [g.geometry for g in gm.geometryObjects]
        self.pairs = exact[:L] + floor_pairs + exact[L:]
        self.pair_names = tuple((names[i], names[j]) for i, j in self.pairs)
        self.n_self, self.n_floor = L, len(floor_pairs)
        self.floor_mask = [L <= m < L + self.n_floor for m in range(len(self.pairs))]
        self.bound_idx = [m for m, f in enumerate(self.floor_mask) if not f]
        self.results = list(gd.distanceResults)[:n]  # of the checked pairs
        self.coal = coal
        self.pin = pin
        self.lock = threading.Lock()

    def _one(self, q: F64, margin: float) -> tuple[list[float], list[bool], int, Any]:
        """One configuration: pair values (bounds not yet lowered by the slack), computed
        mask, closest pair, and its coal result."""
        self.pin.computeDistances(self.model, self.data, self.geometry, self.geometry_data, q)
        results = self.results
        values = [r.min_distance for r in results]
        done = self.floor_mask.copy()
        L, nf = self.n_self, self.n_floor
        best, k_best = (min(values[L : L + nf]), 0) if nf else (math.inf, -1)
        if nf:
            k_best = values.index(best, L, L + nf)
        best_result = results[k_best] if nf else None
        # only a bound below the floor's distance can matter: sort those
        cut = max(best, margin) + _GJK_SLACK
        candidates = sorted([m for m in self.bound_idx if values[m] < cut], key=values.__getitem__)
        distance, gm, gd, exact_k = (
            self.pin.computeDistance,
            self.geometry,
            self.geometry_data,
            self.exact_k,
        )
        for m in candidates:
            if values[m] >= max(best, margin) + _GJK_SLACK:
                break
            result = distance(gm, gd, exact_k[m])
            d = values[m] = result.min_distance
            done[m] = True
            if d < best:
                best, k_best, best_result = d, m, result
        return values, done, k_best, best_result

    def run(self, Q: F64, margin: float) -> tuple[F64, NDArray[np.bool_], Any, Any, Any]:
        """Of trusted ``Q`` (N, 6): pair values (N, P) (exact where the mask (N, P) says, a
        lower bound of at least ``max(min_distance, margin)`` elsewhere), closest pair (N,),
        min distance (N,), witness points (N, 2, 3)."""
        rows: list[list[float]] = []
        masks: list[list[bool]] = []
        closest: list[int] = []
        witness: list[Any] = []
        with self.lock:
            for q in Q:
                row, done, k, result = self._one(q, margin)
                rows.append(row)
                masks.append(done)
                closest.append(k)
                if result is None:  # nothing to check: no floor, no box, no pair
                    witness.append(((math.nan,) * 3,) * 2)
                else:
                    witness.append((result.getNearestPoint1(), result.getNearestPoint2()))
        P = len(self.pairs)
        values = np.array(rows, dtype=np.float64).reshape(-1, P)
        exact = np.array(masks, dtype=bool).reshape(-1, P)
        k_ = np.array(closest, dtype=np.intp)
        dmin = values[np.arange(len(values)), k_] if P else np.full(len(values), math.inf)
        values[~exact] -= _GJK_SLACK
        return values, exact, k_, dmin, np.array(witness, dtype=np.float64).reshape(-1, 2, 3)

    def complete(self, Q: F64, values: F64, exact: NDArray[np.bool_]) -> F64:
        """``values`` with the pairs not yet computed computed exactly (N, P)."""
        out = values.copy()
        pin, gm, gd, exact_k = self.pin, self.geometry, self.geometry_data, self.exact_k
        with self.lock:
            for n in np.flatnonzero(~exact.all(axis=1)).tolist():
                pin.updateGeometryPlacements(self.model, self.data, gm, gd, Q[n])
                for m in np.flatnonzero(~exact[n]).tolist():
                    out[n, m] = pin.computeDistance(gm, gd, exact_k[m]).min_distance
        return out


#: GJK and EPA tolerance of the exact distances (see the module docstring).
GJK_TOLERANCE = 1e-10

#: coal's GJK on a capsule/box pair stops within its tolerance (1e-6) of the distance; a
#: bound is lowered by this much so that it stays below the exact value [m].
_GJK_SLACK = 1e-4


def _frame_along(axis: F64) -> F64:
    """A rotation whose z column is the unit vector of ``axis`` (coal's capsules lie on z)."""
    length = np.linalg.norm(axis)
    if length == 0.0:
        return np.eye(3)
    z = axis / length
    x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])
