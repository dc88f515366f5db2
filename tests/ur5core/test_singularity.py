"""det J closed form (section 2.4) against numpy, factors against the geometry of the arm."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ur5core
from ur5core.singularity import det_closed_form

from .helpers import shoulder_singular_q


def test_det_closed_form_matches_numpy(robot, rng) -> None:
    q = rng.uniform(-np.pi, np.pi, size=(500, 6))
    ref = np.linalg.det(robot.jacobian(q))
    np.testing.assert_allclose(det_closed_form(robot.params, q), ref, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(robot.singularity(q).det, ref, rtol=1e-9, atol=1e-15)


def test_manipulability_and_condition(robot, rng) -> None:
    q = rng.uniform(-np.pi, np.pi, size=(100, 6))
    J = robot.jacobian(q)
    s = robot.singularity(q)
    yoshikawa = np.sqrt(np.linalg.det(J @ np.swapaxes(J, -1, -2)))
    np.testing.assert_allclose(s.manipulability, yoshikawa, rtol=1e-8)
    np.testing.assert_allclose(s.condition, np.linalg.cond(J), rtol=1e-8)


def test_factors_are_the_distances_they_claim(robot, rng) -> None:
    q = rng.uniform(-np.pi, np.pi, size=(300, 6))
    F = robot.frames(q)
    s = robot.singularity(q)
    o1, o2, o3, o5 = (F[:, i, :3, 3] for i in (1, 2, 3, 5))
    # Shoulder: signed distance of the wrist centre from the vertical plane through the
    # joint-1 axis that contains the joint-2 axis direction (normal: x1, horizontal).
    z0, z1 = F[:, 0, :3, 2], F[:, 1, :3, 2]
    normal = np.cross(z0, z1)  # x1, pointing to the side where the factor is positive
    np.testing.assert_allclose(np.abs(normal[:, 2]), 0.0, atol=1e-15)
    np.testing.assert_allclose(s.shoulder, np.einsum("ij,ij->i", o5, normal), atol=1e-12)
    # Elbow: distance of the joint-3 axis from the line joining the joint-2 and joint-4 axes.
    w = o3 - o1
    dist = np.linalg.norm(np.cross(w, o2 - o1), axis=1) / np.linalg.norm(w, axis=1)
    np.testing.assert_allclose(np.abs(s.elbow), dist, atol=1e-12)
    assert np.all(np.sign(s.elbow) == np.sign(np.sin(q[:, 2])))
    # Wrist: angle between the joint-6 axis and the joint-4 axis line.
    z3, z5 = F[:, 3, :3, 2], F[:, 5, :3, 2]
    angle = np.arccos(np.clip(np.abs(np.einsum("ij,ij->i", z3, z5)), 0, 1))
    np.testing.assert_allclose(np.abs(s.wrist), angle, atol=1e-7)
    assert np.all(np.sign(s.wrist) == np.sign(np.sin(q[:, 4])))


def test_flags_at_each_singularity(robot) -> None:
    regular = np.array([0.3, -1.0, 1.2, -0.5, 1.1, 0.2])
    s = robot.singularity(regular)
    assert not s.near and s.condition < 100
    elbow = regular.copy()
    elbow[2] = 0.0
    s = robot.singularity(elbow)
    assert s.near_elbow and s.near and not s.near_wrist and not s.near_shoulder
    assert s.det == 0.0 and s.manipulability < 1e-12 and s.condition > 1e10
    wrist = regular.copy()
    wrist[4] = np.pi
    s = robot.singularity(wrist)
    assert s.near_wrist and not s.near_elbow and abs(s.det) < 1e-15
    # Shoulder: a configuration whose wrist centre lies in the singular plane.
    shoulder = shoulder_singular_q()
    s = robot.singularity(shoulder)
    assert s.near_shoulder and not s.near_elbow and not s.near_wrist
    assert abs(s.det) < 1e-15 and s.condition > 1e10
    # Thresholds are parameters: a generous one flags the regular pose too.
    assert robot.singularity(regular, elbow_threshold=1.0).near_elbow


def test_shoulder_singularity_loses_the_motion_the_report_describes(robot) -> None:
    """At the shoulder singularity J loses rank: a Cartesian direction the joints can't give."""
    J = robot.jacobian(shoulder_singular_q())
    sv = np.linalg.svd(J, compute_uv=False)
    assert sv[-1] < 1e-12 * sv[0] and sv[-2] > 1e-3


def test_to_dict_is_json_ready(robot) -> None:
    d = robot.singularity([0.3, -1.0, 1.2, -0.5, 1.1, 0.2]).to_dict()
    assert set(d) == {
        "det",
        "shoulder",
        "elbow",
        "wrist",
        "manipulability",
        "condition",
        "near_shoulder",
        "near_elbow",
        "near_wrist",
        "near",
    }
    assert isinstance(d["near"], bool) and isinstance(d["det"], float)
    json.dumps(d)
    with pytest.raises(ur5core.ShapeError):
        robot.singularity(np.zeros((2, 6))).to_dict()


@settings(max_examples=20, deadline=None)
@given(shape=st.lists(st.integers(0, 3), min_size=0, max_size=3))
def test_batch_shapes(shape) -> None:
    robot = ur5core.UR5()
    q = np.random.default_rng(len(shape)).uniform(-3, 3, size=(*shape, 6))
    s = robot.singularity(q)
    for name in s.__dataclass_fields__:
        assert np.shape(getattr(s, name)) == tuple(shape), name
    assert det_closed_form(robot.params, q).shape == tuple(shape)


def test_bad_input(robot) -> None:
    with pytest.raises(ur5core.ShapeError):
        robot.singularity(np.zeros(4))
    with pytest.raises(ur5core.NonFiniteError):
        robot.singularity([np.nan] * 6)
    with pytest.raises(ur5core.InvalidParameterError):
        robot.singularity(np.zeros(6), wrist_threshold=-1.0)


def test_branch_index_is_designs_sign_code(robot, rng) -> None:
    """branch(q) = 4 [shoulder < 0] + 2 [s5 < 0] + [s3 < 0], the factors written out from
    DESIGN.md's det J with its DH numbers (a2, a3, d5 typed in, not read from the code)."""
    a2, a3, d5 = -0.425, -0.39225, 0.09465
    q = rng.uniform(-2 * np.pi, 2 * np.pi, size=(20_000, 6))
    q2, q3, q4, q5 = q[:, 1], q[:, 2], q[:, 3], q[:, 4]
    shoulder = a2 * np.cos(q2) + a3 * np.cos(q2 + q3) + d5 * np.sin(q2 + q3 + q4)
    expected = 4 * (shoulder < 0) + 2 * (np.sin(q5) < 0) + (np.sin(q3) < 0)
    np.testing.assert_array_equal(robot.branch(q), expected)
    np.testing.assert_allclose(robot.singularity(q).shoulder, shoulder, atol=1e-12)
    # And det J is the product of the factors (section 2.4), against numpy.
    det = np.sin(q3) * np.sin(q5) * a2 * a3 * shoulder
    np.testing.assert_allclose(np.linalg.det(robot.jacobian(q[:500])), det[:500], atol=1e-14)


def test_velocity_ellipsoid_is_the_svd_of_the_linear_jacobian(robot, rng) -> None:
    from ur5core.singularity import velocity_ellipsoid

    q = rng.uniform(-np.pi, np.pi, size=(4, 50, 6))
    ell = velocity_ellipsoid(robot.params, q)
    assert ell.semi_axes.shape == (4, 50, 3) and ell.axes.shape == (4, 50, 3, 3)
    Jv = robot.jacobian(q)[..., :3, :]
    U, sv, _ = np.linalg.svd(Jv)
    np.testing.assert_allclose(ell.semi_axes, sv[..., ::-1], rtol=1e-7, atol=1e-12)
    R = ell.axes
    np.testing.assert_allclose(
        R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    # each axis is a left singular vector of J_v: J_v J_v^T r_k = s_k^2 r_k
    JJt = Jv @ np.swapaxes(Jv, -1, -2)
    np.testing.assert_allclose(JJt @ R, R * ell.semi_axes[..., None, :] ** 2, atol=1e-10)
    with pytest.raises(ur5core.ShapeError):
        velocity_ellipsoid(robot.params, np.zeros(5))


@pytest.mark.parametrize("name", ["shoulder_threshold", "elbow_threshold", "wrist_threshold"])
def test_a_bad_threshold_is_named(robot, name) -> None:
    with pytest.raises(ur5core.InvalidParameterError, match=rf"^{name} must"):
        robot.singularity(np.zeros(6), **{name: 0.0})


def test_near_means_strictly_below_the_threshold(robot) -> None:
    """At q5 = pi/2 the wrist angle is pi/2 to the last bit (|cos q5| = 6e-17 is below half an
    ulp of pi/2): a threshold of exactly pi/2 is not "below", the next float up is."""
    q = np.array([0.3, -1.0, 1.2, -0.5, np.pi / 2, 0.2])
    assert not robot.singularity(q, wrist_threshold=np.pi / 2).near_wrist
    assert robot.singularity(q, wrist_threshold=np.nextafter(np.pi / 2, 4.0)).near_wrist


def test_folded_arm_of_equal_links_has_elbow_zero_without_warnings(robot) -> None:
    """a2 = a3 and q3 = pi: the wrist centre folds onto the shoulder (|o1 o3| = 0), the elbow
    distance is 0 (the documented "folded" zero), flagged near, and no 0/0 warning escapes."""
    params = robot.params.replace(a=[0.0, -0.4, -0.4, 0.0, 0.0, 0.0])
    q = np.array([0.0, -0.3, np.pi, 0.2, 1.0, 0.0])
    F = ur5core.kinematics.frames(params, q)
    assert np.linalg.norm(F[3, :3, 3] - F[1, :3, 3]) < 1e-15  # shoulder and wrist meet
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s = ur5core.singularity.singularity(params, q)
    assert s.elbow == 0.0 and s.near_elbow and s.near


def test_to_dict_keeps_the_values_and_flags(robot) -> None:
    """At the elbow singularity (q3 = 0) the dict says near_elbow, and holds the numbers."""
    q = np.array([0.3, -1.0, 0.0, -0.5, 1.1, 0.2])
    d = robot.singularity(q).to_dict()
    assert d["near_elbow"] is True and d["near"] is True and d["near_wrist"] is False
    assert d["elbow"] == 0.0
    np.testing.assert_allclose(d["det"], np.linalg.det(robot.jacobian(q)), atol=1e-15)
    with pytest.raises(ur5core.ShapeError, match=r"batch \(2, 3\)"):
        robot.singularity(np.zeros((2, 3, 6))).to_dict()


@pytest.mark.parametrize("shape", [(), (7,)])
def test_velocity_ellipsoid_of_one_configuration_and_a_flat_batch(robot, rng, shape) -> None:
    from ur5core.singularity import velocity_ellipsoid

    q = rng.uniform(-np.pi, np.pi, size=(*shape, 6))
    ell = velocity_ellipsoid(robot.params, q)
    sv = np.linalg.svd(robot.jacobian(q)[..., :3, :], compute_uv=False)
    np.testing.assert_allclose(ell.semi_axes, sv[..., ::-1], rtol=1e-7, atol=1e-12)
    assert ell.axes.shape == (*shape, 3, 3)
