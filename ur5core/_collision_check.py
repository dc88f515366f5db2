"""The distance engine behind :func:`ur5core.collision.collision`: exact where it matters.

Checking all 34 pairs of a configuration by GJK/EPA costs most of a check, and most pairs are
far apart. So each link also has a **bounding capsule** (a segment and a radius that contain
every hull vertex, hence the hull: a capsule is convex), and a configuration is checked in two
steps:

1. the cheap values: capsule/capsule for each link pair, capsule/box for each box pair (their
   *bounds*), and hull/floor (the lowest vertex: exact). Up to ``FEW`` configurations get
   them from one ``pin.computeDistances`` call each (it places everything by our kinematics,
   in C++; capsule/box by GJK, or sphere/box in closed form for the short links); a larger
   batch from numpy, all configurations at once
   (:mod:`ur5core._collision_bounds`: closed-form capsule/box bounds, the floor as one matrix
   product), because reading 34 results back from C++ costs more per configuration than the
   numpy operations do over a batch;
2. the link and box pairs are then taken in increasing order of their bound and each
   computed exactly on the hulls by coal (``pin.computeDistance``), until the next bound is
   at least ``max(best, margin)``.

**Why a capsule distance bounds the hulls' signed distance**, penetrating or not: the signed
distance is minus the penetration depth, which is at most the overlap of the two shapes'
projections on any axis, and a subset penetrates no deeper than its superset. Along the
direction of the segments' closest points (or, if they meet, a direction normal to both),
the capsules overlap by at most ``r1 + r2 - s`` (``s`` the segments' distance); apart, the
capsules' distance ``s - r1 - r2`` is at most the hulls'. Capsule/capsule is closed form (in
coal and in numpy, the same to 1e-15); coal's capsule/box is GJK to its tolerance (1e-6), so
every bound is lowered by ``_SLACK`` before it is compared.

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

from ._collision_bounds import (
    capsule_box_bounds,
    floor_distances,
    lowest_vertices,
    segment_distances,
)
from .kinematics import frames_unchecked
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
    """The geometry of one (params, environment): its Pinocchio workspace and numpy bounds.

    One ``GeometryModel`` holds the hulls (objects 0..6), the floor, the boxes and the
    capsules. Its active collision pairs are the bound and floor pairs (one
    ``pin.computeDistances``: the path of a few configurations), its inactive ones the exact
    pairs (one ``pin.computeDistance`` each). A batch takes its bounds from numpy instead
    (:meth:`bounds`). Everything writes into one ``GeometryData``: a lock serialises callers.
    """

    def __init__(self, params: UR5Params, environment: Any, link_pairs: list[tuple[int, int]]):
        import coal
        import pinocchio as pin

        from .collision import FLOOR, LINK_NAMES, _convex, floor_hull_vertices, link_hulls
        from .dynamics import build_model

        self.params = params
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
        floor_pairs: list[tuple[int, int]] = []
        self.floor_z = environment.floor_z
        if environment.floor_z is not None:
            plane = coal.Halfspace(np.array([0.0, 0.0, 1.0]), environment.floor_z)
            floor = gm.addGeometryObject(pin.GeometryObject(FLOOR, 0, pin.SE3.Identity(), plane))
            names.append(FLOOR)
            floor_pairs = [(i, floor) for i in range(1, 7)]
        for box in environment.boxes:
            pose = pin.SE3(box.rotation(), np.array(box.center))
            k = gm.addGeometryObject(pin.GeometryObject(box.name, 0, pose, coal.Box(*box.size)))
            names.append(box.name)
            exact += [(i, k) for i in range(7)]
        capsule, against_box = [], []
        for i, ((joint, placement), (a, b), r) in enumerate(zip(frames, ends, radii, strict=True)):
            local = pin.SE3(_frame_along(b - a), 0.5 * (a + b))
            length = float(np.linalg.norm(b - a))
            obj = pin.GeometryObject(
                f"capsule{i}", joint, placement * local, coal.Capsule(float(r), length)
            )
            capsule.append(gm.addGeometryObject(obj))
            # Against a box, a short capsule's bounding sphere: coal's sphere/box is closed
            # form, its capsule/box a GJK (timed: 14 pairs 0.3 us against 10.6 us)
            if length < SPHERE_BELOW:
                ball = coal.Sphere(float(r) + 0.5 * length)
                obj = pin.GeometryObject(f"sphere{i}", joint, placement * local, ball)
                against_box.append(gm.addGeometryObject(obj))
            else:
                against_box.append(capsule[-1])
        bound = [(capsule[i], capsule[j]) if j < 7 else (against_box[i], j) for i, j in exact]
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
        pairs = exact[:L] + floor_pairs + exact[L:]
        self.pair_names = tuple((names[i], names[j]) for i, j in pairs)
        self.n_self, self.n_floor, self.n_box = L, len(floor_pairs), len(exact) - L
        self.bound_idx = [m for m in range(len(pairs)) if not L <= m < L + self.n_floor]
        self.nowhere = (np.full(3, math.nan), np.full(3, math.nan))  # _few's witness of no pair
        self.results = list(gd.distanceResults)[:n]  # of the checked pairs
        # their distances are read by the property's getter: map(getter, results) takes 0.85
        # the time of [r.min_distance for r in results] (34 pairs, timed)
        self.read = type(self.results[0]).min_distance.fget
        # the numpy side (batches): capsule end points (homogeneous columns), the hulls of
        # links 1..6 (against the floor), boxes
        self.ends = np.concatenate([ends, np.ones((7, 2, 1))], axis=2).transpose(0, 2, 1)
        self.radii = radii
        self.pair_i = np.array([i for i, _ in link_pairs], dtype=np.intp)
        self.pair_j = np.array([j for _, j in link_pairs], dtype=np.intp)
        self.r_pair = radii[self.pair_i] + radii[self.pair_j]
        self.base_cols = np.flatnonzero(self.pair_i == 0)
        self.base_top = float(link_hulls()[0][:, 2].max())
        # for _few: base pair column, floor column of its other link (its lowest z is that
        # floor distance + floor_z)
        self.lift = [(c, L + int(self.pair_j[c]) - 1) for c in self.base_cols.tolist()]
        self.lift_z = (self.floor_z or 0.0) - self.base_top
        self.hulls = link_hulls()[1:]  # the floor's links
        self.vertices = floor_hull_vertices()
        boxes = environment.boxes
        self.box_R = np.array([b.rotation() for b in boxes]).reshape(-1, 3, 3)
        self.box_c = np.array([b.center for b in boxes], dtype=np.float64).reshape(-1, 1, 3)
        self.box_half = 0.5 * np.array([b.size for b in boxes], dtype=np.float64).reshape(-1, 1, 3)
        self.pin = pin
        self.lock = threading.Lock()

    def bounds(self, Q: F64) -> tuple[F64, F64]:
        """Of trusted ``Q`` (N, 6): per pair (N, P), the capsule bound of a link or box pair
        (not yet lowered by the slack) and the exact distance of a floor pair; and the link
        frames (N, 7, 4, 4)."""
        N, L, nf = len(Q), self.n_self, self.n_floor
        F = frames_unchecked(self.params, Q)
        W = F @ self.ends  # (N, 7, 4, 2): the capsules' end points, homogeneous columns
        a, b = W[:, :, :3, 0], W[:, :, :3, 1]
        values = np.empty((N, len(self.pair_names)))
        i, j = self.pair_i, self.pair_j
        values[:, :L] = segment_distances(a[:, i], b[:, i], a[:, j], b[:, j]) - self.r_pair
        lowest = floor_distances(F, self.vertices)  # (N, 6) lowest z of links 1..6
        if nf:
            values[:, L : L + nf] = lowest - self.floor_z
        # The base lies below z = base_top: a link whose lowest point is above is at least
        # that far from it (a superset, the half-space, is no farther and penetrates no
        # less). Much tighter than the base's capsule (a thin disc in a ball) when the cut is
        # 0, as in a configuration that hits the floor.
        on = self.base_cols
        values[:, on] = np.maximum(values[:, on], lowest[:, j[on] - 1] - self.base_top)
        if self.n_box:
            R, c = self.box_R, self.box_c  # in box frames: (x - c) @ R = R^T (x - c)
            pa, pb = (a[:, None] - c) @ R, (b[:, None] - c) @ R  # (N, B, 7, 3)
            v = capsule_box_bounds(pa, pb, self.radii, self.box_half)
            values[:, L + nf :] = v.reshape(N, -1)
        return values, F

    def run(self, Q: F64, margin: float) -> tuple[F64, Any, Any, Any, F64]:
        """Of trusted ``Q`` (N, 6): pair values (N, P) (exact for the floor pairs and the
        pairs computed, a lower bound of at least ``max(min_distance, margin)`` elsewhere),
        the flat indices ``n * P + m`` of the link and box pairs computed, closest pair (N,)
        and min distance (N,) (arrays, or lists from :meth:`_few`), witness points (N, 2, 3).

        Up to ``FEW`` configurations take the bounds from one ``pin.computeDistances`` each
        (C++, but a Python read per pair), more from numpy over the whole batch (a fixed cost
        of some 60 numpy operations, whatever N): the same bounds but for the capsule/box
        ones, which are closed form in numpy and by GJK in coal, and the base's pairs without a
        floor, which only numpy also bounds by the base's half-space (the lowest vertex is
        computed there either way): tighter, and as certain. The exact values are the same.
        """
        if len(Q) <= FEW:
            return self._few(Q, margin)
        N, L, nf = len(Q), self.n_self, self.n_floor
        values, F = np.empty((N, len(self.pair_names))), np.empty((N, 7, 4, 4))
        for n0 in range(0, N, _BOUNDS_CHUNK):
            values[n0 : n0 + _BOUNDS_CHUNK], F[n0 : n0 + _BOUNDS_CHUNK] = self.bounds(
                Q[n0 : n0 + _BOUNDS_CHUNK]
            )
        exact = np.zeros(values.shape, dtype=bool)
        exact[:, L : L + nf] = True
        rows = np.arange(N)
        if nf:
            closest = L + values[:, L : L + nf].argmin(axis=1)
            dmin = values[rows, closest]
        else:
            closest, dmin = np.full(N, -1, dtype=np.intp), np.full(N, math.inf)
        bounded = values.copy()
        bounded[:, L : L + nf] = math.inf
        need = np.flatnonzero(bounded.min(axis=1) < np.maximum(dmin, margin) + _SLACK)
        witness = np.full((N, 2, 3), math.nan)
        hits: list[int] = []
        if need.size:
            hits, hit_d, found = self._exact(Q, bounded, need, dmin[need].tolist(), margin)
            if hits:
                values.reshape(-1)[hits] = hit_d
                exact.reshape(-1)[hits] = True
            if found:
                n_, k_, d_, w_ = zip(*found, strict=True)
                closest[list(n_)], dmin[list(n_)], witness[list(n_)] = k_, d_, w_
        if nf:  # the floor witnesses: the lowest vertex and its projection on the plane
            on = np.flatnonzero((closest >= L) & (closest < L + nf))
            p = lowest_vertices(F[on], self.hulls, closest[on] - L + 1)
            witness[on, 0] = witness[on, 1] = p
            witness[on, 1, 2] = self.floor_z
        values[~exact] -= _SLACK
        # an array: a result holds it (8 bytes an index, a list of ints some 36)
        return values, np.array(hits, dtype=np.intp), closest, dmin, witness

    def _exact(
        self, Q: F64, bounded: F64, need: NDArray[np.intp], best: list[float], margin: float
    ) -> tuple[list[int], list[float], list[tuple[int, int, float, Any]]]:
        """The exact pass over the configurations ``need`` (their floor distances ``best``):
        the flat indices ``config * P + pair`` of the pairs computed and their distances, and
        (config, pair, distance, witness) where a computed pair is closer than the floor."""
        # the candidates (bound below the floor's cut), grouped by configuration and sorted
        # by bound: a few per row, instead of sorting and listing all P
        rows = bounded[need]
        cut = np.maximum(np.asarray(best), margin) + _SLACK
        r_, c_ = np.nonzero(rows < cut[:, None])
        v_ = rows[r_, c_]
        o = np.lexsort((v_, r_))
        cols, vals = c_[o].tolist(), v_[o].tolist()
        ends = np.searchsorted(r_[o], np.arange(1, len(need) + 1)).tolist()
        place, model, data = self.pin.updateGeometryPlacements, self.model, self.data
        gm, gd, P = self.geometry, self.geometry_data, len(self.pair_names)
        hits: list[int] = []
        hit_d: list[float] = []
        found: list[tuple[int, int, float, Any]] = []
        with self.lock:
            start = 0
            for n, end, floor in zip(need.tolist(), ends, best, strict=True):
                place(model, data, gm, gd, Q[n])
                b, k, result = self._nearest(
                    cols[start:end], vals[start:end], floor, margin, n * P, hits, hit_d
                )
                if result is not None:
                    found.append((n, k, b, (result.getNearestPoint1(), result.getNearestPoint2())))
                start = end
        return hits, hit_d, found

    def _nearest(  # noqa: PLR0917 - the hot loop's state, passed without a container
        self,
        pairs: list[int],
        bounds: list[float],
        best: float,
        margin: float,
        base: int,
        hits: list[int],
        hit_d: list[float],
    ) -> tuple[float, int, Any]:
        """The exact pass of one placed configuration: the candidate ``pairs`` in increasing
        order of their ``bounds``, each computed on the hulls by coal until the next bound is at
        least ``max(best, margin)`` (plus the slack), ``best`` the closest so far (the floor's).
        Appends each computed pair's flat index ``base + m`` to ``hits`` and its distance to
        ``hit_d``; returns ``(best, its pair, its coal result)``, ``(best, -1, None)`` when no
        computed pair is closer. Caller holds the lock."""
        distance, gm, gd, exact_k = (
            self.pin.computeDistance,
            self.geometry,
            self.geometry_data,
            self.exact_k,
        )
        k, result = -1, None
        stop = (best if best > margin else margin) + _SLACK
        for m, bound in zip(pairs, bounds, strict=True):
            if bound >= stop:
                break
            r = distance(gm, gd, exact_k[m])
            d = r.min_distance
            hits.append(base + m)
            hit_d.append(d)
            if d < best:
                best, k, result = d, m, r
                stop = (best if best > margin else margin) + _SLACK
        return best, k, result

    def _few(self, Q: F64, margin: float) -> tuple[F64, list[int], Any, Any, F64]:
        """:meth:`run` one configuration at a time: bounds and floor by ``computeDistances``,
        then the exact pass of :meth:`_exact` (:meth:`_nearest`).

        Python floats and lists per configuration (a numpy call on a row of 34 costs more
        than a loop over it), and as few numpy calls as can be once per call (they are most
        of its Python time): the rows by ``fromiter`` (half the time of ``np.array`` on a
        list), lowered by the slack, the exact values put back (one row in Python first).
        """
        N, L, P = len(Q), self.n_self, len(self.pair_names)
        F = L + self.n_floor  # the floor pairs are the columns L..F-1
        values: list[float] = []  # N rows of P: the bounds (raw) and the floor distances
        computed: list[int] = []  # flat indices n * P + m of the link and box pairs computed
        computed_d: list[float] = []  # and their distances
        closest: list[int] = []
        dmin: list[float] = []
        points: list[Any] = []  # 2 N witness points (3,)
        model, data, gm, gd = self.model, self.data, self.geometry, self.geometry_data
        distances = self.pin.computeDistances
        results, bound_idx, slack = self.results, self.bound_idx, _SLACK
        lift, lift_z, nowhere, read = self.lift, self.lift_z, self.nowhere, self.read
        with self.lock:
            for n in range(N):
                distances(model, data, gm, gd, Q[n])
                row = list(map(read, results))
                best, k, result = math.inf, -1, None
                if F > L:
                    floor = row[L:F]
                    best = min(floor)
                    k = L + floor.index(best)
                    result = results[k]
                    for c, f in lift:  # the base's half-space bound, as in :meth:`bounds`
                        h = row[f] + lift_z
                        row[c] = max(row[c], h)
                stop = (best if best > margin else margin) + slack
                candidates = [m for m in bound_idx if row[m] < stop]
                if candidates:
                    if len(candidates) > 1:
                        candidates.sort(key=row.__getitem__)
                    b, m, r = self._nearest(
                        candidates,
                        [row[m] for m in candidates],
                        best,
                        margin,
                        n * P,
                        computed,
                        computed_d,
                    )
                    if r is not None:
                        best, k, result = b, m, r
                values += row
                closest.append(k)
                dmin.append(best)
                if result is None:  # nothing to check (no floor, no pair): NaN
                    points += nowhere
                else:
                    points += (result.getNearestPoint1(), result.getNearestPoint2())
        if N == 1:  # one row: lowered in Python (timed: 2.6 us against 5.9 for the numpy below)
            low = [v - slack for v in values]
            low[L:F] = values[L:F]
            for m, d in zip(computed, computed_d, strict=True):
                low[m] = d
            out = np.fromiter(low, np.float64, P).reshape(1, P)
        else:
            raw = np.fromiter(values, np.float64, N * P).reshape(N, P)
            out = raw - slack
            if F > L:
                out[:, L:F] = raw[:, L:F]
            if computed:
                out.reshape(-1)[computed] = computed_d
        return out, computed, closest, dmin, np.array(points).reshape(N, 2, 3)

    def complete(self, Q: F64, values: F64, computed: Any) -> F64:
        """``values`` (N, P) of :meth:`run` with the pairs not yet computed (not a floor pair,
        not in ``computed``) computed exactly."""
        exact = np.zeros(values.shape, dtype=bool)
        exact[:, self.n_self : self.n_self + self.n_floor] = True
        exact.reshape(-1)[computed] = True
        out = values.copy()
        pin, gm, gd, exact_k = self.pin, self.geometry, self.geometry_data, self.exact_k
        with self.lock:
            for n in np.flatnonzero(~exact.all(axis=1)).tolist():
                pin.updateGeometryPlacements(self.model, self.data, gm, gd, Q[n])
                for m in np.flatnonzero(~exact[n]).tolist():
                    out[n, m] = pin.computeDistance(gm, gd, exact_k[m]).min_distance
        return out


#: A capsule shorter than this [m] is bounded by a sphere against the boxes (the C++ path):
#: the UR5's base, shoulder and wrists (their capsules are 0-32 mm long), not its arms.
SPHERE_BELOW = 0.05

#: Batches up to this size take :meth:`Checker._few` (timed: per configuration the two are
#: about as fast at 48-96 configurations; at 16, _few took 0.7 the time of numpy's).
FEW = 48

#: Configurations per :meth:`Checker.bounds` call of a batch: the numpy temporaries stay in
#: cache (timed over 10^4: 4096 and 1024 about as fast as 2048, all 1.15x the whole batch).
_BOUNDS_CHUNK = 2048

#: GJK and EPA tolerance of the exact distances (see the module docstring).
GJK_TOLERANCE = 1e-10

#: A bound is lowered by this much before it is compared or reported, so that coal's GJK on a
#: capsule/box pair (it stops within its 1e-6 tolerance) or rounding cannot put it above the
#: exact value [m].
_SLACK = 1e-4


def _frame_along(axis: F64) -> F64:
    """A rotation whose z column is the unit vector of ``axis`` (coal's capsules lie on z)."""
    length = np.linalg.norm(axis)
    if length == 0.0:
        return np.eye(3)
    z = axis / length
    x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])
