"""Closed-form IK edges that the round trips of test_ik.py do not reach: a joint offset at a
wrist singularity, an arm without shoulder offset (d4 = 0) whose wrist centre is on the
joint-1 axis, the folded elbow a hair inside its reach, rigidity checked term by term on the
single-pose path, several chunks of the batched path, and the messages naming the input.
Every solution is judged by forward kinematics or by the documented convention."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import ur5core
from ur5core import ik as IK
from ur5core import ik_kernels, kinematics

WORK_POSE = np.array([0.3, -1.0, 1.2, 0.4, 1.1, 0.8])


def _single_and_batched(params, T, **kw):
    """The lean (4, 4) path and the batched path, each as (q (8, 6), valid (8,))."""
    single = IK.ik(params, T, **kw)
    batch = IK.ik(params, T[None], **kw)
    return [(single.q, single.valid), (batch.q[0], batch.valid[0])]


def _fk_error(params, T, q, valid):
    Tq = kinematics.fk(params, np.where(valid[:, None], q, 0.0))
    return np.abs(Tq - T).max(axis=(-1, -2))[valid].max(initial=0.0)


def test_wrist_singularity_with_a_joint_6_offset_uses_q6_ref_as_the_joint_angle() -> None:
    """q6_ref is a joint angle (module docstring): with theta_offset[5] = 1 the singular slots
    hold q6 = q6_ref, not q6_ref plus or minus the offset."""
    params = ur5core.UR5Params(theta_offset=[0.3, -0.2, 0.1, 0.5, -0.4, 1.0])
    q = WORK_POSE.copy()
    q[4] = 0.4  # theta5 = q5 - 0.4 = 0: the wrist is singular
    T = kinematics.fk(params, q)
    for qs, valid in _single_and_batched(params, T, q6_ref=1.3):
        assert _fk_error(params, T, qs, valid) < 1e-9
        singular = valid & (np.abs(np.sin(qs[:, 4] - 0.4)) < 1e-9)
        assert singular.sum() >= 2
        np.testing.assert_allclose(qs[singular, 5], 1.3, atol=1e-12)


def test_no_shoulder_offset_and_the_wrist_centre_on_the_joint_1_axis() -> None:
    """d4 = 0 and the wrist centre exactly on the joint-1 axis (r = 0): q1 is free, the solver
    takes one value and every slot still reaches the pose, without a 0/0 warning."""
    params = ur5core.UR5Params().replace(d=[0.089159, 0.0, 0.0, 0.0, 0.09465, 0.0823])
    T = np.eye(4)
    T[:3, 3] = [0.0, 0.0, 0.5 + 0.0823]  # wrist centre (0, 0, 0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        paths = _single_and_batched(params, T)
    for qs, valid in paths:
        assert valid.all()
        assert _fk_error(params, T, qs, valid) < 1e-9


def test_folded_elbow_a_hair_inside_its_reach() -> None:
    """q3 = pi (folded), the wrist moved 1e-11 m towards the shoulder: cos q3 is below -1 by
    round-off and clipped, so both elbow slots hold the folded solution; 1 mm is out of reach."""
    robot = ur5core.UR5()
    q = np.array([0.3, -0.7, np.pi, 0.4, 1.1, 0.8])
    F = robot.frames(q)
    inward = (F[1, :3, 3] - F[3, :3, 3]) / np.linalg.norm(F[1, :3, 3] - F[3, :3, 3])
    k = robot.branch(q)
    for shift, reachable in ((1e-11, True), (1e-3, False)):
        T = robot.fk(q)
        T[:3, 3] += shift * inward
        for qs, valid in _single_and_batched(robot.params, T):
            assert valid[k] == valid[k ^ 1] == reachable
            assert _fk_error(robot.params, T, qs, valid) < 1e-9


def _perturbed(kind: str) -> np.ndarray:
    """A pose of WORK_POSE broken in one rigidity condition only (by 1e-3, or 1e-4 for the
    angle between x and y so that |y| stays 1 to 1e-8)."""
    T = kinematics.fk(ur5core.UR5Params(), WORK_POSE)
    x, y, z = T[:3, 0].copy(), T[:3, 1].copy(), T[:3, 2].copy()
    if kind == "|x|":  # x and z = x cross y scaled together: only |x| is wrong
        T[:3, 0], T[:3, 2] = 1.001 * x, 1.001 * z
    elif kind == "|y|":
        T[:3, 1], T[:3, 2] = 1.001 * y, 1.001 * z
    elif kind == "x.y":  # y + e x keeps x cross y = z
        T[:3, 1] = y + 1e-4 * x
    elif kind.startswith("z"):
        T[int(kind[1]), 2] += 1e-3
    else:  # "b0".."b3": the last row
        T[3, int(kind[1])] += 1e-3
    return T


@pytest.mark.parametrize("kind", ["|x|", "|y|", "x.y", "z0", "z1", "z2", "b0", "b1", "b2", "b3"])
def test_every_rigidity_condition_is_checked_on_both_paths(kind) -> None:
    T = _perturbed(kind)
    params = ur5core.UR5Params()
    with pytest.raises(
        ur5core.InvalidParameterError, match=r"rigid transform.*last row 0 0 0 1\)$"
    ):
        IK.ik(params, T)
    with pytest.raises(ur5core.InvalidParameterError, match=r"rigid transform.*1 of the 1 poses"):
        IK.ik(params, T[None])


def test_a_wrist_centre_on_the_joint_1_axis_is_out_of_reach_without_warnings() -> None:
    """With the shoulder offset d4 > 0 a wrist centre on the joint-1 axis (r = 0) is out of
    reach (module docstring); the batched path says so without a 0/0 or x/0 warning."""
    T = np.eye(4)
    T[:3, 3] = [0.0, 0.0, 0.4]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sol = IK.ik(ur5core.UR5Params(), T[None])
    assert not sol.valid.any() and np.isnan(sol.q).all()


def test_a_bad_pose_in_an_early_chunk_is_counted() -> None:
    """One non-rigid pose in the first of two chunks of the batched path: refused, counted."""
    params = ur5core.UR5Params()
    T = np.broadcast_to(kinematics.fk(params, WORK_POSE), (ik_kernels.CHUNK + 1, 4, 4)).copy()
    T[0, :3, :3] *= 1.1
    with pytest.raises(ur5core.InvalidParameterError, match=rf"but 1 of the {len(T)} poses"):
        IK.ik(params, T)


def test_messages_name_the_bad_argument() -> None:
    params = ur5core.UR5Params()
    T = kinematics.fk(params, WORK_POSE)
    with pytest.raises(ur5core.NonFiniteError, match=r"^q6_ref must be finite"):
        IK.ik(params, T, q6_ref=float("nan"))  # the single-pose path
    with pytest.raises(ur5core.NonFiniteError, match=r"^q6_ref must be finite"):
        IK.ik(params, T, q6_ref=np.array(np.nan))  # the general path
    with pytest.raises(ur5core.NonFiniteError, match=r"^q_ref must be finite"):
        IK.ik_nearest(params, T, [0, 0, np.nan, 0, 0, 0])
    with pytest.raises(
        ur5core.InvalidParameterError, match=r"^collision_free must be a boolean, got str$"
    ):
        IK.ik_nearest(params, T, WORK_POSE, collision_free="yes")
    with pytest.raises(ur5core.InvalidParameterError, match=r"^closed-form IK needs the UR layout"):
        IK.ik(params.replace(alpha=[0.0] * 6), T)
    with pytest.raises(
        ur5core.InvalidParameterError, match=r"a1 = a4 = a5 = a6 = 0 and d2 = d3 = 0$"
    ):
        IK.ik(params.replace(alpha=[0.0] * 6), T)


def test_ik_collision_of_invalid_slots_and_its_margin() -> None:
    """Invalid slots: not colliding, NaN distance and witness, no pair; valid slots: the
    collision query of their configurations with the same margin (its definition)."""
    from ur5core.collision import collision

    params = ur5core.UR5Params()
    sol = IK.ik(params, kinematics.fk(params, WORK_POSE))
    valid = sol.valid.copy()
    valid[5:] = False  # three slots marked invalid
    sol = IK.IKSolutions(np.where(valid[:, None], sol.q, np.nan), valid)
    for margin in (0.0, 0.5):
        bc = IK.ik_collision(params, sol, margin=margin)
        ref = collision(params, sol.q[valid], margin=margin)
        np.testing.assert_array_equal(bc.colliding[valid], ref.colliding)
        np.testing.assert_allclose(bc.min_distance[valid], ref.min_distance)
        assert not bc.colliding[~valid].any() and np.isnan(bc.min_distance[~valid]).all()
        assert bc.witness.dtype == np.float64 and np.isnan(bc.witness[~valid]).all()
        assert all(c is None for c in bc.closest[~valid])
    assert IK.ik_collision(params, sol, margin=0.5).colliding[valid].any()  # a wide margin


def test_collision_free_keeps_the_joint_limits() -> None:
    """collision_free narrows the candidates; limits that exclude every branch still give NaN."""
    params = ur5core.UR5Params()
    T = kinematics.fk(params, WORK_POSE)
    tight = params.replace(q_min=[-0.1] * 6, q_max=[0.1] * 6)
    assert np.isnan(IK.ik_nearest(tight, T, np.zeros(6), collision_free=True)).all()


def _nearest_by_enumeration(params, T, q_ref):
    """ik_nearest's definition written out: every valid branch, every joint shifted by
    2 pi k (k = -2..2) within the limits, the smallest Euclidean distance to q_ref."""
    sol = IK.ik(params, T)
    shifts = 2 * np.pi * np.arange(-2, 3)[:, None]
    best, best_d = np.full(6, np.nan), np.inf
    for qb, ok in zip(sol.q, sol.valid, strict=True):
        if not ok:
            continue
        cand = qb + shifts  # (5, 6)
        inside = (cand >= params.q_min) & (cand <= params.q_max)
        cost = np.where(inside, np.abs(cand - q_ref), np.inf)
        pick = cand[np.argmin(cost, axis=0), np.arange(6)]
        d = np.linalg.norm(pick - q_ref) if np.isfinite(cost.min(axis=0)).all() else np.inf
        if d < best_d:
            best, best_d = pick, d
    return best


@pytest.mark.parametrize("ref", [-5.0, -0.5, 0.5, 2.0, 5.0])
def test_ik_nearest_against_its_definition_for_far_references(ref) -> None:
    params = ur5core.UR5Params()
    T = kinematics.fk(params, WORK_POSE)
    q_ref = np.full(6, ref)
    np.testing.assert_allclose(
        IK.ik_nearest(params, T, q_ref), _nearest_by_enumeration(params, T, q_ref), atol=1e-9
    )


def test_ik_nearest_solves_a_singular_wrist_with_the_reference_q6() -> None:
    """Documented: at a wrist singularity q6 is solved with q6_ref = q_ref[..., 5]; and
    ik's own default q6_ref is 0."""
    params = ur5core.UR5Params()
    q = WORK_POSE.copy()
    q[4] = 0.0
    T = kinematics.fk(params, q)
    q_ref = q.copy()
    q_ref[5] = 1.0
    best = IK.ik_nearest(params, T, q_ref)
    assert best[5] == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(kinematics.fk(params, best), T, atol=1e-9)
    sol = IK.ik(params, T)
    singular = sol.valid & (np.abs(np.sin(sol.q[:, 4])) < 1e-9)
    assert singular.any() and np.all(sol.q[singular, 5] == 0.0)


def test_ik_nearest_ignores_collisions_by_default() -> None:
    """A configuration whose wrist is below the floor (z < 0 by forward kinematics): the
    default (collision_free=False) returns it; collision_free=True does not."""
    params = ur5core.UR5Params()
    q = np.array([0.3, 0.2, 1.5, 0.4, 1.1, 0.8])
    assert kinematics.frames(params, q)[4, 2, 3] < 0.0  # the wrist centre under the floor
    T = kinematics.fk(params, q)
    np.testing.assert_allclose(IK.ik_nearest(params, T, q), q, atol=1e-9)
    free = IK.ik_nearest(params, T, q, collision_free=True)
    assert not np.allclose(free, q, atol=1e-3, equal_nan=True)


def test_ik_nearest_shape_error_names_both_shapes() -> None:
    params = ur5core.UR5Params()
    T = kinematics.fk(params, np.zeros((3, 6)))
    with pytest.raises(ur5core.ShapeError, match=r"T\(3, 4, 4\), q_ref\(4, 6\)$"):
        IK.ik_nearest(params, T, np.zeros((4, 6)))
