"""The pruned check (capsule bounds, exact hull distances only where they matter) against
checking every pair with coal directly.

The reference here takes coal shapes of the shipped hulls, places them by
``ur5core.kinematics.frames`` (not Pinocchio's placements) and calls ``coal.distance`` on all
pairs, the floor as a coal half-space: nothing of ur5core's pruning, ordering or
bookkeeping.
"""

from __future__ import annotations

import pickle

import coal
import numpy as np
import pytest

import ur5core
from ur5core import collision as col
from ur5core import ik, kinematics
from ur5core._collision_bounds import capsule_box_bounds, segment_distances
from ur5core._collision_check import GJK_TOLERANCE, link_capsules
from ur5core.collision import FLOOR, LINK_NAMES, Box, Environment

PI = np.pi
TABLE = Box((0.8, 0.6, 0.05), (0.5, 0.0, 0.3), name="table")
WALL = Box((0.05, 1.0, 1.0), (-0.6, 0.0, 0.5), name="wall")
TILTED = Box((0.3, 0.2, 0.4), (0.2, -0.4, 0.25), (0.9, 0.3, -0.2, 0.1), name="crate")
ENVIRONMENTS = {
    "default": Environment(),
    "no floor": Environment(floor_z=None),
    "table and wall": Environment(boxes=(TABLE, WALL)),
    "lowered floor, tilted crate": Environment(floor_z=-0.1, boxes=(TILTED,)),
}


def all_pairs(params, Q, env) -> tuple[list[tuple[str, str]], np.ndarray]:
    """Every pair the check names, each by coal.distance: (names, (N, P) distances)."""
    shapes = {n: col._convex(V) for n, V in zip(LINK_NAMES, col.link_hulls(), strict=True)}
    fixed = {}
    if env.floor_z is not None:
        shapes[FLOOR] = coal.Halfspace(np.array([0.0, 0.0, 1.0]), env.floor_z)
        fixed[FLOOR] = coal.Transform3s()
    for b in env.boxes:
        shapes[b.name] = coal.Box(*b.size)
        fixed[b.name] = coal.Transform3s(b.rotation(), np.array(b.center))
    names = col.collision(params, np.zeros(6), env).pair_names
    request = coal.DistanceRequest()
    request.gjk_tolerance = request.epa_tolerance = GJK_TOLERANCE
    out = np.empty((len(Q), len(names)))
    for n, F in enumerate(kinematics.frames(params, Q)):
        T = {k: coal.Transform3s(F[i, :3, :3], F[i, :3, 3]) for i, k in enumerate(LINK_NAMES)}
        T.update(fixed)
        for m, (a, b) in enumerate(names):
            out[n, m] = coal.distance(
                shapes[a], T[a], shapes[b], T[b], request, coal.DistanceResult()
            )
    return list(names), out


@pytest.fixture(scope="module")
def params() -> ur5core.UR5Params:
    return ur5core.UR5Params()


@pytest.fixture(scope="module")
def configurations() -> np.ndarray:
    """Uniform configurations and the IK branches of poses above the floor (more contacts
    between near links: what a gizmo drag checks)."""
    params = ur5core.UR5Params()
    rng = np.random.default_rng(20261223)
    T = kinematics.fk(params, rng.uniform(-PI, PI, (300, 6)))
    sol = ik.ik(params, T[T[:, 2, 3] > 0.2])
    return np.concatenate([rng.uniform(-PI, PI, (400, 6)), sol.q[sol.valid][:400]])


@pytest.mark.parametrize("margin", [0.0, 0.005])
@pytest.mark.parametrize("name", list(ENVIRONMENTS))
def test_pruned_check_equals_every_pair_by_coal(params, configurations, name, margin) -> None:
    env, Q = ENVIRONMENTS[name], configurations
    names, D = all_pairs(params, Q, env)
    c = col.collision(params, Q, env, margin=margin)
    np.testing.assert_allclose(c.min_distance, D.min(axis=1), rtol=0, atol=1e-9)
    np.testing.assert_array_equal(c.colliding, D.min(axis=1) < margin)
    assert c.colliding.any() and not c.colliding.all(), "both kinds are tested"
    # the closest pair is one achieving the minimum, and its witness points are that far apart
    np.testing.assert_allclose(D[np.arange(len(Q)), c.closest], D.min(axis=1), atol=1e-9)
    free = c.min_distance > 0
    gap = np.linalg.norm(c.witness[:, 0] - c.witness[:, 1], axis=-1)
    np.testing.assert_allclose(gap[free], c.min_distance[free], atol=1e-8)
    for n in range(len(Q)):
        hit = [m for m in np.argsort(D[n], kind="stable") if D[n, m] < margin]
        assert c.pairs_of(n) == tuple(names[m] for m in hit or [int(np.argmin(D[n]))])
    # bounds: exact where computed, never above the distance elsewhere; distances: every pair
    assert (c.bounds <= D + 1e-9).all()
    np.testing.assert_allclose(c.distances, D, rtol=0, atol=1e-9)


def test_pruning_skips_most_pairs(params, configurations) -> None:
    """The point of the bounds: most pairs are never computed on the hulls."""
    env = ENVIRONMENTS["table and wall"]
    c = col.collision(params, configurations, env)
    computed = np.isclose(c.bounds, c.distances, rtol=0, atol=1e-12)
    links_and_boxes = [m for m, (_, b) in enumerate(c.pair_names) if b != FLOOR]
    assert computed[:, links_and_boxes].sum(axis=1).mean() < 0.3 * len(links_and_boxes)


def test_distances_are_of_the_configurations_checked_even_if_the_caller_reuses_its_array(
    params, configurations
) -> None:
    """``distances`` is computed on first access, from the configurations of the call."""
    env = ENVIRONMENTS["lowered floor, tilted crate"]
    Q = configurations[:50].copy()
    names, D = all_pairs(params, Q, env)
    c = col.collision(params, Q, env)
    Q += 0.7  # the caller moves on to other configurations before reading distances
    np.testing.assert_allclose(c.distances, D, rtol=0, atol=1e-9)


def test_a_result_pickles_and_equals_an_identical_check(params, configurations) -> None:
    env = ENVIRONMENTS["lowered floor, tilted crate"]
    Q = configurations[:50]
    names, D = all_pairs(params, Q, env)
    c = col.collision(params, Q, env, margin=0.005)
    # the same check, by another parameter object and another array: equal
    same = col.collision(ur5core.UR5Params(), Q.copy(), env, margin=0.005)
    assert c == same and not c != same
    np.testing.assert_allclose(same.min_distance, c.min_distance, rtol=0, atol=1e-11)
    assert c != col.collision(params, Q[::-1], env, margin=0.005)
    assert c != col.collision(params, Q, env, margin=0.01)
    assert c != col.collision(params, Q, ENVIRONMENTS["default"], margin=0.005)
    assert c != col.collision(params, Q.reshape(5, 10, 6), env, margin=0.005)
    assert c != col.collision(params.replace(a=params.a * 1.1), Q, env, margin=0.005)
    copy = pickle.loads(pickle.dumps(c))  # before distances are computed: still lazy
    assert copy == c and list(copy.pair_names) == names
    np.testing.assert_array_equal(copy.min_distance, c.min_distance)
    np.testing.assert_allclose(copy.distances, D, rtol=0, atol=1e-9)
    assert copy.pairs == c.pairs


def test_capsules_contain_every_hull_vertex() -> None:
    ends, radii = link_capsules()
    for V, (a, b), r in zip(col.link_hulls(), ends, radii, strict=True):
        d = b - a
        t = np.clip((V - a) @ d / max(d @ d, 1e-300), 0.0, 1.0)
        assert np.linalg.norm(V - (a + t[:, None] * d), axis=1).max() <= r
        assert r < 0.6 * np.linalg.norm(V.max(axis=0) - V.min(axis=0))  # not a loose sphere


@pytest.mark.parametrize("name", list(ENVIRONMENTS))
def test_one_configuration_per_call_equals_every_pair_by_coal(params, configurations, name) -> None:
    """A few configurations take coal's bounds (one computeDistances each), a batch numpy's:
    both agree with coal on every pair, closest pair and witness points included."""
    env, Q = ENVIRONMENTS[name], configurations[::10]
    names, D = all_pairs(params, Q, env)
    batch = col.collision(params, Q, env, margin=0.005)
    for n, q in enumerate(Q):
        one = col.collision(params, q, env, margin=0.005)
        assert float(one.min_distance) == pytest.approx(D[n].min(), abs=1e-9)
        assert D[n, int(one.closest)] == pytest.approx(D[n].min(), abs=1e-9)
        hit = [m for m in np.argsort(D[n], kind="stable") if D[n, m] < 0.005]
        assert one.pairs == tuple(names[m] for m in hit or [int(np.argmin(D[n]))])
        assert (one.bounds <= D[n] + 1e-9).all()
        if int(one.closest) == int(batch.closest[n]):  # a tie may pick either pair
            np.testing.assert_allclose(one.witness, batch.witness[n], atol=1e-6)


def _capsule_transform(p: np.ndarray, q: np.ndarray) -> tuple[coal.Transform3s, float]:
    """The pose of coal's capsule (along its z) between p and q, and its length."""
    axis = q - p
    length = float(np.linalg.norm(axis))
    z = axis / length
    x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    return coal.Transform3s(np.column_stack([x, np.cross(z, x), z]), 0.5 * (p + q)), length


def test_closed_form_bounds_against_coal_capsules_and_boxes() -> None:
    """The numpy bounds: capsule/capsule equals coal's capsule distance, capsule/box never
    exceeds coal's (GJK/EPA to 1e-10), apart and penetrating."""
    rng = np.random.default_rng(7)
    n = 600
    p1, q1, p2, q2 = (rng.normal(size=(n, 3)) * 0.2 for _ in range(4))
    q2[:100] = p2[:100] + (q1[:100] - p1[:100]) * 0.7  # parallel segments
    r1, r2 = rng.uniform(0.01, 0.1, n), rng.uniform(0.01, 0.1, n)
    half = rng.uniform(0.01, 0.3, (n, 3))
    seg = segment_distances(p1, q1, p2, q2)
    box = capsule_box_bounds(p1, q1, r1, half)
    request = coal.DistanceRequest()
    request.gjk_tolerance = request.epa_tolerance = GJK_TOLERANCE
    caps, boxes = np.empty(n), np.empty(n)
    for k in range(n):
        T1, l1 = _capsule_transform(p1[k], q1[k])
        T2, l2 = _capsule_transform(p2[k], q2[k])
        c1 = coal.Capsule(r1[k], l1)
        caps[k] = coal.distance(c1, T1, coal.Capsule(r2[k], l2), T2, request, coal.DistanceResult())
        boxes[k] = coal.distance(
            c1, T1, coal.Box(*(2 * half[k])), coal.Transform3s(), request, coal.DistanceResult()
        )
    np.testing.assert_allclose(seg - r1 - r2, caps, rtol=0, atol=1e-12)
    assert (caps < 0).sum() > 50 and (boxes < 0).sum() > 50, "penetrating cases are tested"
    assert (box <= boxes + 1e-9).all()
    assert np.median(boxes - box) < 0.05  # and not uselessly loose
