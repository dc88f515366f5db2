"""ur5core.transforms against independent references: Rodrigues' formula, scipy's Rotation,
the Hamilton product, round trips, and hypothesis over batch shapes."""

from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from ur5core.errors import InvalidParameterError, NonFiniteError, ShapeError, UR5Error
from ur5core.transforms import (
    COS_SIN_MIN,
    cos_sin,
    cross_columns,
    pose_from_position_quaternion,
    quaternion_wxyz,
    rotation_log_unchecked,
    rotation_matrix,
)


def rodrigues(axis: np.ndarray, angle: float) -> np.ndarray:
    """R = I + sin(a) K + (1 - cos(a)) K^2 for a unit axis (K its cross-product matrix)."""
    x, y, z = axis
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * K @ K


def hamilton(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The quaternion product p q (w, x, y, z)."""
    pw, pv, qw, qv = p[0], p[1:], q[0], q[1:]
    return np.concatenate([[pw * qw - pv @ qv], pw * qv + qw * pv + np.cross(pv, qv)])


def same_rotation(a: np.ndarray, b: np.ndarray, atol: float = 1e-12) -> bool:
    """Unit quaternions (..., 4) of the same rotations, pairwise (q and -q are)."""
    a, b = np.asarray(a), np.asarray(b)
    err = np.minimum(np.abs(a - b).max(axis=-1), np.abs(a + b).max(axis=-1))
    return bool(np.all(err <= atol))


HALF_TURNS = np.array(  # w = 0: the sign convention's edge (e.g. a flange pointing down)
    [
        [[1, 0, 0], [0, -1, 0], [0, 0, -1]],
        [[0, -1, 0], [-1, 0, 0], [0, 0, -1]],
        [[0, 0, -1], [0, -1, 0], [-1, 0, 0]],
    ],
    dtype=float,
)


def test_axis_angle_gives_half_angle_quaternion(rng) -> None:
    axes = rng.normal(size=(100, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = rng.uniform(0.0, np.pi, size=100)  # [0, pi]: cos(a/2) >= 0, so w >= 0 expected
    R = np.stack([rodrigues(u, a) for u, a in zip(axes, angles, strict=True)])
    expected = np.concatenate([np.cos(angles / 2)[:, None], np.sin(angles / 2)[:, None] * axes], 1)
    np.testing.assert_allclose(quaternion_wxyz(R), expected, atol=1e-12)
    for Ri, qi in zip(R[:10], expected[:10], strict=True):  # one at a time (another code path)
        np.testing.assert_allclose(quaternion_wxyz(Ri), qi, atol=1e-12)


def test_rotation_matrix_matches_scipy_and_normalizes(rng) -> None:
    quat = rng.normal(size=(200, 4)) * rng.uniform(0.1, 10.0, size=(200, 1))  # not unit
    ref = Rotation.from_quat(quat, scalar_first=True).as_matrix()
    np.testing.assert_allclose(rotation_matrix(quat), ref, atol=1e-12)
    # And scipy's own reading of a matrix agrees with ours on the quaternion.
    R = Rotation.random(200, random_state=3)
    ours = quaternion_wxyz(R.as_matrix())
    theirs = R.as_quat(scalar_first=True)
    assert same_rotation(ours, theirs)


def test_round_trips_and_canonical_sign() -> None:
    R = np.concatenate([Rotation.random(300, random_state=1).as_matrix(), HALF_TURNS])
    quat = quaternion_wxyz(R)
    np.testing.assert_allclose(np.linalg.norm(quat, axis=-1), 1.0, atol=1e-12)
    assert np.all(quat[:, 0] >= 0.0)
    np.testing.assert_allclose(rotation_matrix(quat), R, atol=1e-12)
    for Ri in HALF_TURNS:
        np.testing.assert_allclose(rotation_matrix(quaternion_wxyz(Ri)), Ri, atol=1e-12)
    # Quaternion -> matrix -> quaternion: the same unit quaternion, up to sign.
    q = Rotation.random(50, random_state=2).as_quat(scalar_first=True)
    assert same_rotation(quaternion_wxyz(rotation_matrix(q)), q)


def test_pose_composition_is_the_hamilton_product(rng) -> None:
    """T_a_c = T_a_b T_b_c: its quaternion is q_a_b q_b_c; its origin R_a_b p_b_c + p_a_b."""
    for _ in range(20):
        q_ab, q_bc = (Rotation.random(random_state=rng).as_quat(scalar_first=True) for _ in "ab")
        p_ab, p_bc = rng.normal(size=3), rng.normal(size=3)
        T_ab = pose_from_position_quaternion(p_ab, q_ab)
        T_bc = pose_from_position_quaternion(p_bc, q_bc)
        T_ac = T_ab @ T_bc
        assert same_rotation(quaternion_wxyz(T_ac), hamilton(q_ab, q_bc), atol=1e-12)
        ref = Rotation.from_quat(q_ab, scalar_first=True).apply(p_bc) + p_ab
        np.testing.assert_allclose(T_ac[:3, 3], ref, atol=1e-12)
        np.testing.assert_allclose(T_ab[3], [0.0, 0.0, 0.0, 1.0])


def test_pose_quaternion_round_trip_on_poses(rng) -> None:
    p = rng.normal(size=(7, 5, 3))
    q = Rotation.random(35, random_state=4).as_quat(scalar_first=True).reshape(7, 5, 4)
    T = pose_from_position_quaternion(p, q)
    assert T.shape == (7, 5, 4, 4)
    np.testing.assert_allclose(T[..., :3, 3], p)
    back = quaternion_wxyz(T)
    assert same_rotation(back, q)
    # Broadcasting: one orientation for many positions.
    T1 = pose_from_position_quaternion(p, q[0, 0])
    np.testing.assert_allclose(T1[..., :3, :3], np.broadcast_to(T[0, 0, :3, :3], (7, 5, 3, 3)))


@settings(max_examples=25, deadline=None)
@given(shape=st.lists(st.integers(0, 3), min_size=0, max_size=3))
def test_batched_over_any_leading_shape(shape) -> None:
    n = int(np.prod(shape)) if shape else 1
    flat_q = Rotation.random(max(n, 1), random_state=n).as_quat(scalar_first=True)[:n]
    quat = flat_q.reshape(*shape, 4)
    R = rotation_matrix(quat)
    assert R.shape == (*shape, 3, 3)
    T = pose_from_position_quaternion(np.zeros((*shape, 3)), quat)
    for M, tail in ((R, (4,)), (T, (4,))):
        out = quaternion_wxyz(M)
        assert out.shape == (*shape, *tail)
        # Element by element (the single-rotation code path) gives the same numbers.
        for idx in np.ndindex(*shape):
            np.testing.assert_allclose(out[idx], quaternion_wxyz(M[idx]), atol=1e-12)
            np.testing.assert_allclose(R[idx], rotation_matrix(quat[idx]), atol=1e-15)


@pytest.mark.parametrize(
    ("call", "error"),
    [
        (lambda: quaternion_wxyz(np.eye(2)), ShapeError),
        (lambda: quaternion_wxyz([[1.0, 0.0], [0.0, 1.0, 0.0]]), ShapeError),
        (lambda: quaternion_wxyz(np.full((3, 3), np.nan)), NonFiniteError),
        (lambda: quaternion_wxyz(2.0 * np.eye(3)), InvalidParameterError),  # not orthonormal
        (lambda: quaternion_wxyz(np.diag([1.0, 1.0, -1.0])), InvalidParameterError),  # mirror
        (lambda: quaternion_wxyz(np.stack([np.eye(4), 1.1 * np.eye(4)])), InvalidParameterError),
        (lambda: rotation_matrix([0.0, 0.0, 0.0, 0.0]), InvalidParameterError),
        (lambda: rotation_matrix([1.0, 0.0, 0.0]), ShapeError),
        (lambda: rotation_matrix([1.0, np.inf, 0.0, 0.0]), NonFiniteError),
        (lambda: pose_from_position_quaternion([0.0, 0.0], [1.0, 0, 0, 0]), ShapeError),
        (lambda: pose_from_position_quaternion(np.zeros((2, 3)), np.ones((3, 4))), ShapeError),
    ],
)
def test_bad_input_is_a_ur5_error(call, error) -> None:
    with pytest.raises(error) as info:
        call()
    assert isinstance(info.value, UR5Error) and str(info.value)


def test_half_turns_one_at_a_time_and_batched_agree() -> None:
    """w = 0 (a half turn about a unit axis u: q = (0, +-u)): the single-rotation path and
    the batched path choose the same of the two signs."""
    axes = np.array([[1.0, 0.0, 0.0], [1.0, -1.0, 0.0], [1.0, 0.0, -1.0]])
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    batched = quaternion_wxyz(HALF_TURNS)
    for Ri, u, qb in zip(HALF_TURNS, axes, batched, strict=True):
        single = quaternion_wxyz(Ri)
        np.testing.assert_allclose(single, qb, atol=1e-12)
        assert single[0] == 0.0 and same_rotation(single, np.concatenate([[0.0], u]))


@pytest.mark.parametrize(
    ("call", "words"),
    [
        (lambda: quaternion_wxyz(np.full((3, 3), np.nan)), [r"^R/T must", "finite"]),
        (lambda: quaternion_wxyz(np.eye(2)), [r"^R/T must", r"\(\.\.\., 3, 3\)", r"\(2, 2\)"]),
        (
            lambda: quaternion_wxyz([[1.0, 0.0], [0.0, 1.0, 0.0]]),
            [r"^R/T must", r"ragged sequence$"],
        ),
        (lambda: quaternion_wxyz(2.0 * np.eye(3)), [r"^R/T: 1 of 1 matrices are not rotations"]),
        (lambda: rotation_matrix([np.nan, 0.0, 0.0, 1.0]), [r"^quaternion_wxyz must be finite"]),
        (lambda: rotation_matrix(np.zeros(4)), [r"^quaternion_wxyz must not be zero"]),
        (lambda: pose_from_position_quaternion([0.0, 0.0], [1.0, 0, 0, 0]), [r"^position must"]),
        (
            lambda: pose_from_position_quaternion(np.zeros((2, 3)), np.ones((3, 4))),
            [r"\bposition\(2, 3\), quaternion_wxyz\(3,\)$"],
        ),
    ],
)
def test_error_messages_name_what_is_wrong(call, words) -> None:
    with pytest.raises(UR5Error) as info:
        call()
    for word in words:
        assert re.search(word, str(info.value)), (word, str(info.value))


@pytest.mark.parametrize(
    "angle",
    [0.0, 1e-12, 1e-7, 6e-6, 1e-5, 1e-3, 0.5, 2.0, 3.0]
    + [np.pi - 1e-2, np.pi - 5e-3, np.pi - 3.5e-3, np.pi - 1e-3, np.pi - 1e-7, np.pi],
)
def test_batched_rotation_log_is_pinocchios_log3(rng, angle: float) -> None:
    """Per row Pinocchio's log3 (the reference, one call each) to rounding, on both sides of
    its switches near 0 and pi; the rotation vector of Rodrigues' rotation (away from pi,
    where the axis' sign is ambiguous); a (2, n) batch keeps its shape."""
    import pinocchio as pin

    axes = rng.normal(size=(50, 3))
    axes /= np.linalg.norm(axes, axis=1)[:, None]
    R = np.array([rodrigues(a, angle) for a in axes])
    got = rotation_log_unchecked(R)
    expected = np.array([pin.log3(r) for r in R])
    # Short of pi, until log3 switches to its singular form (sin^2 theta ~ 2 prec), both
    # evaluate theta / sin(theta) * a from acos((tr - 1) / 2): rounding there grows like
    # eps / sin^2 theta (to ~3e-11 from each other, ~8e-11 from the exact vector at pi - 3.5e-3)
    eps, prec = np.finfo(float).eps, np.finfo(float).eps ** (1 / 3)
    tol = 1e-12 + 8 * eps / max(np.sin(angle) ** 2, 2 * prec)
    np.testing.assert_allclose(got, expected, rtol=0, atol=tol)
    if angle < 3.0:
        np.testing.assert_allclose(got, angle * axes, rtol=0, atol=1e-9)
    assert rotation_log_unchecked(R.reshape(2, 25, 3, 3)).shape == (2, 25, 3)


def test_cross_columns_is_numpys_cross_over_the_component_axis(rng) -> None:
    a, b = rng.normal(size=(4, 3, 9)), rng.normal(size=(4, 3, 9))
    np.testing.assert_allclose(cross_columns(a, b), np.cross(a, b, axis=-2), atol=1e-15)
    c = rng.normal(size=(3, 1))  # a constant column broadcasts over the rows
    np.testing.assert_allclose(cross_columns(c, b), np.cross(c, b, axis=-2), atol=1e-15)


def test_cos_sin_is_numpys_cos_and_sin(rng) -> None:
    """The half-angle form against ``np.cos`` and ``np.sin`` (libm) on joint angles, wide
    angles, the quadrant points and multiples of pi, in a batch and below the batch size."""
    x = np.concatenate([
        rng.uniform(-2 * np.pi, 2 * np.pi, 20_000), rng.uniform(-1e3, 1e3, 2_000),
        np.arange(-8, 9) * (np.pi / 2), [0.0, -0.0, 1e-300, -5e-324, 1e-8, np.pi - 1e-12],
    ])  # fmt: skip
    c, s = cos_sin(x)
    assert np.abs(c - np.cos(x)).max() <= 2.3e-16 and np.abs(s - np.sin(x)).max() <= 2.3e-16
    assert np.abs(c * c + s * s - 1.0).max() <= 1e-15
    c0, s0 = cos_sin(np.zeros(COS_SIN_MIN))
    assert np.all(c0 == 1.0) and np.all(s0 == 0.0)  # exactly: q = 0 stays a singular pose
    _, s_pi = cos_sin(np.full(COS_SIN_MIN, np.pi))
    assert np.all(s_pi == np.sin(np.pi))
    few = x[: COS_SIN_MIN - 1]  # a few values: numpy's own functions
    c_few, s_few = cos_sin(few)
    assert np.array_equal(c_few, np.cos(few)) and np.array_equal(s_few, np.sin(few))
    grid = rng.uniform(-np.pi, np.pi, (6, 50))  # any shape
    want = np.stack([np.cos(grid), np.sin(grid)])
    np.testing.assert_allclose(np.stack(cos_sin(grid)), want, rtol=0, atol=2.3e-16)
    with np.errstate(invalid="ignore"):  # as np.cos(inf), which warns too
        bad = cos_sin(np.array([np.nan, np.inf, -np.inf] * COS_SIN_MIN))
    assert np.all(np.isnan(bad[0])) and np.all(np.isnan(bad[1]))
