"""Collision checks against independent computations.

References (``collision_reference.py``): UR's collision meshes read by trimesh and placed by
the *URDF's* kinematics (Pinocchio's reading of the official URDF), and mesh-to-mesh
distances of coal triangle BVHs. ur5core uses neither: its hulls ship as data and are placed
by its own DH kinematics.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.spatial import ConvexHull, cKDTree

import ur5core
from ur5core import collision as col
from ur5core.collision import FLOOR, LINK_NAMES, Box, Environment

from .collision_reference import (
    hull_pair_distances,
    mesh_distances,
    mesh_vertices,
    mesh_vertices_in_dh,
    transform,
    urdf_mesh_poses,
)

PI = np.pi
QD = np.array([PI / 4, PI / 2, PI / 8, PI / 3, PI / 4, PI / 5])  # the report's set-point
NO_FLOOR = Environment(floor_z=None)
SELF_PAIRS = [
    (a, b)
    for i, a in enumerate(LINK_NAMES)
    for j, b in enumerate(LINK_NAMES)
    if j >= i + 2 and (i, j) != (4, 6)
]


@pytest.fixture(scope="module")
def params() -> ur5core.UR5Params:
    return ur5core.UR5Params()


@pytest.fixture(scope="module")
def meshes():
    return mesh_vertices()


def lowest_mesh_points(meshes, q) -> dict[str, float]:
    """Per link: the lowest z [m] of its collision-mesh vertices, placed by the URDF's FK."""
    poses = urdf_mesh_poses(q)
    return {link: float(transform(poses[link], V)[:, 2].min()) for link, V in meshes.items()}


def by_pair(result) -> dict[tuple[str, str], float]:
    return dict(zip(result.pair_names, np.asarray(result.distances).tolist(), strict=True))


# -- the geometry ------------------------------------------------------------------------


def test_shipped_hulls_are_the_convex_hulls_of_the_ur_collision_meshes() -> None:
    ref = mesh_vertices_in_dh()
    for link, H in zip(LINK_NAMES, col.link_hulls(), strict=True):
        M = ref[link]
        gap, _ = cKDTree(M).query(H)
        assert gap.max() < 1e-9, f"{link}: a hull vertex is not a mesh vertex"
        eq = ConvexHull(H).equations  # outward normals n, offsets c: n.x + c <= 0 inside
        assert (M @ eq[:, :3].T + eq[:, 3]).max() < 1e-9, f"{link}: a mesh vertex is outside"
        assert len(H) == len(ConvexHull(M).vertices)


def test_hulls_are_placed_by_our_dh_frames(params, rng) -> None:
    env = Environment()
    checker = col._checker(params, env)
    for q in rng.uniform(-PI, PI, (5, 6)):
        col.collision(params, q, env)
        F = ur5core.kinematics.frames(params, q)
        for i in range(7):
            np.testing.assert_allclose(checker.geometry_data.oMg[i].homogeneous, F[i], atol=1e-12)


def test_geometry_is_built_once_per_params_and_environment(params) -> None:
    env = Environment(boxes=(Box((1, 1, 1), (1, 0, 0), name="b"),))
    same = Environment(boxes=(Box([1.0, 1.0, 1.0], [1.0, 0.0, 0.0], name="b"),))
    assert col._checker(params, env) is col._checker(params, same)
    assert col._checker(params, env) is not col._checker(params, Environment())


# -- the floor: exact against the lowest mesh vertex -----------------------------------------


@pytest.mark.parametrize("floor_z", [0.0, 0.3, -0.2])
def test_floor_distance_is_the_lowest_mesh_vertex(params, meshes, rng, floor_z) -> None:
    env = Environment(floor_z=floor_z)
    for q in rng.uniform(-PI, PI, (25, 6)):
        d = by_pair(col.collision(params, q, env))
        low = lowest_mesh_points(meshes, q)
        for link in LINK_NAMES[1:]:
            assert d[(link, FLOOR)] == pytest.approx(low[link] - floor_z, abs=1e-7), link
    assert all(FLOOR not in p for p in col.collision(params, QD, NO_FLOOR).pair_names)


def test_floor_witness_points_lie_on_the_floor_and_under_the_link(params) -> None:
    env = Environment(floor_z=0.05)
    result = col.collision(params, np.zeros(6), env)
    a, b = result.pair_names[int(result.closest)]
    assert b == FLOOR
    w = result.witness
    assert w[1, 2] == pytest.approx(0.05, abs=1e-9)
    assert w[0, 2] - w[1, 2] == pytest.approx(float(result.min_distance), abs=1e-9)


def test_report_set_point_drives_the_arm_through_the_floor(params, meshes) -> None:
    result = col.collision(params, QD)
    assert bool(result.colliding)
    low = lowest_mesh_points(meshes, QD)
    deepest = min(low.values())
    assert deepest < -0.7  # the wrist ends about 0.76 m below the mounting plane
    assert float(result.min_distance) == pytest.approx(deepest, abs=1e-7)
    floor_pairs = {p for p in result.pairs if p[1] == FLOOR}
    assert floor_pairs == {(link, FLOOR) for link in LINK_NAMES[1:] if low[link] < 0}
    assert result.pairs[0] == (min(low, key=low.get), FLOOR)


def test_zero_pose_is_free_of_itself_but_hangs_the_wrist_below_the_mounting_plane(
    params, meshes
) -> None:
    q0 = np.zeros(6)
    assert not bool(col.collision(params, q0, NO_FLOOR).colliding)
    assert (mesh_distances(q0[None], SELF_PAIRS) > 0).all()
    low = lowest_mesh_points(meshes, q0)
    result = col.collision(params, q0)
    assert bool(result.colliding)
    assert {p for p in result.pairs} == {(k, FLOOR) for k in LINK_NAMES[1:] if low[k] < 0}
    # flange at z = d1 - d5 (DH table), just under the plane: the wrist hangs below it
    assert params.d[0] - params.d[4] < 0


# -- self-collision ------------------------------------------------------------------------


FOLDED = {
    "elbow at +pi": [0.0, -PI / 2, PI, 0.0, 0.0, 0.0],
    "elbow at -pi": [0.0, -PI / 2, -PI, 0.0, 0.0, 0.0],
    "wrist folded onto the upper arm": [0.0, -PI / 2, 2.6, 0.0, -PI / 2, 0.0],
}
FREE = {
    "zero pose": [0.0] * 6,
    "upright": [0.0, -PI / 2, 0.0, -PI / 2, 0.0, 0.0],
    "elbow folded, wrist straight": [0.0, -PI / 2, 2.6, 0.0, 0.0, 0.0],
    "typical pick pose": [0.0, -PI / 2, PI / 2, -PI / 2, -PI / 2, 0.0],
}


@pytest.mark.parametrize("name", FOLDED)
def test_folded_configurations_collide_with_themselves(params, name) -> None:
    q = np.array(FOLDED[name])
    result = col.collision(params, q, NO_FLOOR)
    assert bool(result.colliding) and float(result.min_distance) < 0
    mesh = mesh_distances(q[None], SELF_PAIRS)[0]
    touching = {p for p, m in zip(SELF_PAIRS, mesh, strict=True) if m <= 0}
    assert touching, "the meshes themselves touch"
    assert touching <= set(result.pairs)  # every pair the meshes find, we find


@pytest.mark.parametrize("name", FREE)
def test_free_configurations_are_free(params, name) -> None:
    q = np.array(FREE[name])
    assert (mesh_distances(q[None], SELF_PAIRS) > 0).all(), "the meshes are apart"
    result = col.collision(params, q, NO_FLOOR)
    assert not bool(result.colliding) and float(result.min_distance) > 0


def test_hull_distances_never_exceed_the_mesh_distances(params, rng) -> None:
    """Conservative: a hull contains its mesh, so no pair is reported farther than it is."""
    Q = rng.uniform(-PI, PI, (150, 6))
    ours = col.collision(params, Q, NO_FLOOR)
    index = [ours.pair_names.index(p) for p in SELF_PAIRS]
    mesh = mesh_distances(Q, SELF_PAIRS)
    hull = ours.distances[:, index]
    assert (hull <= mesh + 1e-6).all()
    assert ours.colliding[(mesh <= 0).any(axis=1)].all()


def test_wrist_1_and_wrist_3_can_never_touch(rng) -> None:
    """Why the pair is left out: only q5 moves them relative to each other."""
    Q = np.zeros((73, 6))
    Q[:, 4] = np.linspace(-PI, PI, 73)
    Q[:, 5] = rng.uniform(-PI, PI, 73)
    assert mesh_distances(Q, [("wrist_1_link", "wrist_3_link")]).min() > 0.01


# -- boxes ---------------------------------------------------------------------------------


def test_a_slab_under_the_arm_is_a_floor(params, meshes, rng) -> None:
    top = -0.25  # 4 m thick: leaving through the top is always the shortest way out
    slab = Box(size=(20, 20, 4), center=(0, 0, top - 2), name="table")
    env = Environment(floor_z=None, boxes=(slab,))
    for q in rng.uniform(-PI, PI, (10, 6)):
        d = by_pair(col.collision(params, q, env))
        low = lowest_mesh_points(meshes, q)
        for link in LINK_NAMES:
            assert d[(link, "table")] == pytest.approx(low[link] - top, abs=1e-5), link


def test_a_turned_slab_is_a_wall(params, meshes, rng) -> None:
    """A 4 m thick slab turned by +90 deg about y: its thickness lies along x, face x = -0.4."""
    s = np.sqrt(0.5)
    wall = Box(size=(20, 20, 4), center=(-2.4, 0, 0), quaternion_wxyz=(s, 0, s, 0), name="wall")
    env = Environment(floor_z=None, boxes=(wall,))
    for q in rng.uniform(-PI, PI, (10, 6)):
        d = by_pair(col.collision(params, q, env))
        poses = urdf_mesh_poses(q)
        for link, V in meshes.items():
            x_min = transform(poses[link], V)[:, 0].min()
            assert d[(link, "wall")] == pytest.approx(x_min - (-0.4), abs=1e-5), link


# -- paths, batches, results ---------------------------------------------------------------


def test_distance_is_continuous_along_a_path(params, rng) -> None:
    """Every pair's distance moves no faster than the fastest point of the arm.

    A point at most 1.2 m from every joint axis moves at most 1.2 |dq|_1 [m]; a pair's
    distance changes by at most the motion of both bodies.
    """
    env = Environment(boxes=(Box((0.6, 0.6, 0.6), (0.5, 0.3, 0.2), name="crate"),))
    a, b = rng.uniform(-PI, PI, (2, 6))
    s = np.linspace(0.0, 1.0, 1500)[:, None]
    Q = a + s * (b - a)
    D = col.collision(params, Q, env).distances
    step = 2 * 1.2 * np.abs(Q[1] - Q[0]).sum()
    assert np.abs(np.diff(D, axis=0)).max() <= step + 1e-6
    assert (D < 0).any() and (D > 0).any()  # the path crosses contacts


def test_batches_match_single_calls(params, rng) -> None:
    Q = rng.uniform(-PI, PI, (3, 4, 6))
    batch = col.collision(params, Q)
    assert batch.colliding.shape == batch.min_distance.shape == (3, 4)
    assert batch.witness.shape == (3, 4, 2, 3)
    assert batch.distances.shape == (3, 4, len(batch.pair_names))
    for idx in np.ndindex(3, 4):
        one = col.collision(params, Q[idx])
        assert one.colliding.shape == ()
        np.testing.assert_allclose(one.distances, batch.distances[idx], atol=1e-9)
        assert one.pairs == batch.pairs[idx[0]][idx[1]]
    assert col.collision(params, np.zeros((0, 6))).colliding.shape == (0,)


def test_result_fields_agree(params, rng) -> None:
    result = col.collision(params, rng.uniform(-PI, PI, (200, 6)), margin=0.01)
    np.testing.assert_array_equal(result.min_distance, result.distances.min(axis=-1))
    np.testing.assert_array_equal(result.colliding, result.min_distance < 0.01)
    gap = np.linalg.norm(result.witness[:, 0] - result.witness[:, 1], axis=-1)
    free = result.min_distance > 0
    np.testing.assert_allclose(gap[free], result.min_distance[free], atol=1e-6)


def test_a_result_is_the_dataclass_its_constructor_builds(params, rng) -> None:
    """collision() sets the fields directly (a frozen __init__ is slow): none may be missing."""
    for q in (rng.uniform(-PI, PI, 6), rng.uniform(-PI, PI, (2, 6))):
        result = col.collision(params, q, margin=0.01)
        fields = {f.name: getattr(result, f.name) for f in dataclasses.fields(col.Collision)}
        assert set(fields) <= set(vars(result))
        built = col.Collision(**fields)
        assert built == result and repr(built) == repr(result)
        # the built result completes its distances itself: every pair, against coal directly
        for k, qk in enumerate(np.reshape(q, (-1, 6))):
            want = hull_pair_distances(params, qk, built.pair_names)
            got = np.reshape(built.distances, (-1, len(built.pair_names)))[k]
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


def test_robot_method_is_the_module_function(params) -> None:
    robot = ur5core.UR5()
    env = Environment(floor_z=0.1)
    # GJK stops at coal's tolerance and warm-starts from the previous query: ~1e-6 m apart
    np.testing.assert_allclose(
        robot.collision(QD, env).distances, col.collision(params, QD, env).distances, atol=1e-5
    )


# -- bad input -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "call",
    [
        lambda p: col.collision(p, np.zeros(5)),
        lambda p: col.collision(p, [0, 0, 0, 0, 0, np.nan]),
        lambda p: col.collision(p, "q"),
        lambda p: col.collision(p, np.zeros(6), environment={"floor_z": 0}),
        lambda p: col.collision(p, np.zeros(6), margin=np.inf),
        lambda p: col.collision(p, np.zeros(6), margin="1 cm"),
        lambda p: Environment(floor_z=np.nan),
        lambda p: Environment(boxes=(Box((1, 1, 1)), Box((1, 1, 1)))),
        lambda p: Environment(boxes=(Box((1, 1, 1), name=FLOOR),)),
        lambda p: Environment(boxes=((1, 1, 1),)),
        lambda p: Box((1, -1, 1)),
        lambda p: Box((1, 1)),
        lambda p: Box((1, 1, 1), center=(0, 0, np.inf)),
        lambda p: Box((1, 1, 1), quaternion_wxyz=(0, 0, 0, 0)),
    ],
)
def test_bad_input_is_a_ur5error(params, call) -> None:
    with pytest.raises(ur5core.UR5Error):
        call(params)


@pytest.mark.parametrize("shape", [(0,), (2, 0)])
def test_an_empty_batch_has_empty_results_of_its_shape(params, shape) -> None:
    """Like numpy: no configurations, no pairs (nested empty lists of the batch shape)."""
    out = col.collision(params, np.zeros((*shape, 6)))
    assert out.colliding.shape == out.min_distance.shape == shape
    assert out.pairs == np.empty(shape).tolist()


def test_huge_finite_angles_are_checked_without_an_overflow_warning(params) -> None:
    """Joint angles of 1e308 rad are finite: a batch of them is checked like each one alone
    (the single configuration takes the checked path), with warnings as errors (the batch's
    finiteness test once summed them, which overflowed and warned); a NaN is still refused."""
    q = np.array([[1e308] * 6, [-1e308, 1e308, 0.5, -0.5, 1e307, 2.0]])
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        batch = col.collision(params, q)
        singles = [col.collision(params, row) for row in q]
    np.testing.assert_array_equal(batch.min_distance, [s.min_distance for s in singles])
    assert batch.colliding.tolist() == [bool(s.colliding) for s in singles]
    with pytest.raises(ur5core.NonFiniteError, match="finite"):
        col.collision(params, np.vstack([q, np.full(6, np.nan)]))
