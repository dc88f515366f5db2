"""Joint interpolation and the Cartesian DLS task (report section 2.5)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ur5core
from ur5core.trajectory import JointInterpolation, cartesian_dls, joint_trajectory

Q0 = np.zeros(6)
QF = np.array([np.pi / 4, np.pi / 2, np.pi / 8, np.pi / 3, np.pi / 4, np.pi / 5])


@pytest.mark.parametrize("kind", ["quintic", "cubic"])
def test_joint_interpolation_boundary_conditions(kind) -> None:
    move = JointInterpolation(Q0, QF, 5.0, kind)
    q, dq, ddq = move.evaluate(0.0)
    assert q.shape == dq.shape == ddq.shape == (6,)
    np.testing.assert_allclose(q, Q0, atol=1e-15)
    np.testing.assert_allclose(dq, 0.0, atol=1e-15)
    q, dq, ddq = move.evaluate(5.0)
    np.testing.assert_allclose(q, QF, atol=1e-15)
    np.testing.assert_allclose(dq, 0.0, atol=1e-15)
    if kind == "quintic":
        np.testing.assert_allclose(move.evaluate(0.0)[2], 0.0, atol=1e-15)
        np.testing.assert_allclose(ddq, 0.0, atol=1e-12)
    # Halfway: both profiles are symmetric, so q is the midpoint.
    np.testing.assert_allclose(move.evaluate(2.5)[0], (Q0 + QF) / 2, atol=1e-15)


@pytest.mark.parametrize("kind", ["quintic", "cubic"])
def test_derivatives_match_finite_differences(kind) -> None:
    move = JointInterpolation(Q0, QF, 5.0, kind)
    t = np.linspace(0.05, 4.95, 99)
    h = 1e-6
    q, dq, ddq = move.evaluate(t)
    assert q.shape == (99, 6)
    qp, dqp, _ = move.evaluate(t + h)
    qm, dqm, _ = move.evaluate(t - h)
    np.testing.assert_allclose(dq, (qp - qm) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(ddq, (dqp - dqm) / (2 * h), atol=1e-7)


def test_holds_outside_the_move() -> None:
    move = JointInterpolation(Q0, QF, 2.0)
    q, dq, ddq = move.evaluate(np.array([-1.0, 3.0, 100.0]))
    np.testing.assert_allclose(q, [Q0, QF, QF])
    assert np.all(dq == 0) and np.all(ddq == 0)


def test_joint_trajectory_samples() -> None:
    t = np.linspace(0.0, 5.0, 501)
    traj = joint_trajectory(Q0, QF, 5.0, t, kind="cubic")
    assert traj.q.shape == traj.dq.shape == traj.ddq.shape == (501, 6)
    # Integral of the velocity is the displacement (trapezoid rule).
    np.testing.assert_allclose(np.trapezoid(traj.dq, t, axis=0), QF - Q0, atol=1e-5)
    # The cubic's peak velocity is 1.5 * delta / T at the middle.
    np.testing.assert_allclose(np.abs(traj.dq).max(axis=0), 1.5 * (QF - Q0) / 5.0, rtol=1e-9)


@settings(max_examples=30, deadline=None)
@given(
    shape=st.lists(st.integers(0, 4), min_size=0, max_size=3),
    kind=st.sampled_from(["quintic", "cubic"]),
    duration=st.floats(0.01, 100.0),
)
def test_evaluate_over_time_shapes(shape, kind, duration) -> None:
    move = JointInterpolation(Q0, QF, duration, kind)
    t = np.random.default_rng(len(shape)).uniform(-0.5, 1.5, size=shape) * duration
    q, dq, ddq = move.evaluate(t)
    assert q.shape == dq.shape == ddq.shape == (*shape, 6)
    # Every sample stays between q0 and qf (both profiles are monotonic).
    lo, hi = np.minimum(Q0, QF), np.maximum(Q0, QF)
    assert np.all((q >= lo - 1e-12) & (q <= hi + 1e-12))
    assert np.all(dq * np.sign(QF - Q0) >= -1e-12)


def test_reversing_the_tool_axis(robot) -> None:
    """Goal axis opposite to the start's: a half turn about a perpendicular axis."""
    T0 = robot.fk(Q_START)
    res = cartesian_dls(
        robot.params, Q_START, T0[:3, 3], axis_goal=-T0[:3, 2], duration=3.0, hold=1.0, dt=2e-3
    )
    np.testing.assert_allclose(np.linalg.norm(res.axis_desired, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(res.axis_desired[-1], -T0[:3, 2], atol=1e-12)
    assert np.all(np.isfinite(res.q)) and res.final_error < 1e-4


def test_bad_input() -> None:
    with pytest.raises(ur5core.ShapeError):
        JointInterpolation(np.zeros(5), QF, 1.0)
    with pytest.raises(ur5core.NonFiniteError):
        JointInterpolation(Q0, [np.nan] * 6, 1.0)
    with pytest.raises(ur5core.InvalidParameterError):
        JointInterpolation(Q0, QF, 0.0)
    with pytest.raises(ur5core.InvalidParameterError):
        JointInterpolation(Q0, QF, 1.0, "linear")  # type: ignore[arg-type]
    with pytest.raises(ur5core.NonFiniteError):
        JointInterpolation(Q0, QF, 1.0).evaluate(np.nan)


# -- Cartesian 5-DoF DLS (section 2.5) -----------------------------------------------------

Q_START = np.array([0.3, -1.2, 1.4, -0.5, 0.6, 0.0])  # regular: s3, s5 and shoulder far from 0


def test_cartesian_dls_reaches_its_target(robot) -> None:
    T0 = robot.fk(Q_START)
    goal = T0[:3, 3] + [0.1, -0.1, 0.05]
    res = cartesian_dls(robot.params, Q_START, goal, axis_goal=[0, 0, -1], duration=2.0, hold=0.5)
    assert res.final_error < 1e-4
    # Check the end with FK, independently of the recorded errors.
    T_end = robot.fk(res.q[-1])
    np.testing.assert_allclose(T_end[:3, 3], goal, atol=1e-4)
    np.testing.assert_allclose(T_end[:3, 2], [0, 0, -1], atol=1e-4)
    # It follows the cubic path closely all the way, without damping (no singularity near).
    assert res.task_error.max() < 1e-3
    assert np.all(res.damping == 0.0)
    np.testing.assert_allclose(res.position_desired[0], T0[:3, 3], atol=1e-15)
    np.testing.assert_allclose(res.position_desired[-1], goal, atol=1e-15)
    # Straight line: every desired position lies on the segment start-goal.
    d = res.position_desired - T0[:3, 3]
    seg = (goal - T0[:3, 3]) / np.linalg.norm(goal - T0[:3, 3])
    np.testing.assert_allclose(np.linalg.norm(np.cross(d, seg), axis=1), 0.0, atol=1e-12)
    # ...timed by the cubic s = 3 tau^2 - 2 tau^3 over the 2 s, then held at the goal.
    tau = np.clip(res.t / 2.0, 0.0, 1.0)
    expected = T0[:3, 3] + np.outer(3 * tau**2 - 2 * tau**3, goal - T0[:3, 3])
    np.testing.assert_allclose(res.position_desired, expected, atol=1e-12)
    # The recorded position and error are those of FK of the recorded q.
    np.testing.assert_allclose(res.position, robot.fk(res.q)[:, :3, 3], atol=1e-12)
    np.testing.assert_allclose(
        res.position_error, np.linalg.norm(expected - res.position, axis=1), atol=1e-12
    )
    # The commanded velocities integrate to the joint motion.
    np.testing.assert_allclose(
        np.diff(res.q, axis=0), res.dq[:-1] * np.diff(res.t)[:, None], atol=1e-15
    )


def test_closed_loop_correction_removes_the_drift(robot) -> None:
    goal = robot.fk(Q_START)[:3, 3] + [0.0, 0.15, -0.1]
    kw = dict(duration=1.0, hold=0.3, dt=2e-3)
    open_loop = cartesian_dls(robot.params, Q_START, goal, gain=0.0, **kw)
    closed = cartesian_dls(robot.params, Q_START, goal, gain=20.0, **kw)
    assert closed.final_error < 1e-6
    assert open_loop.final_error > 100 * closed.final_error


def _wrist_flip_goal(robot):
    """The goal of a path whose tool axis turns through the joint-2 axis: s5 crosses 0."""
    q1 = Q_START.copy()
    q1[4] = -Q_START[4]
    return robot.fk(q1)


def test_cartesian_dls_passes_through_a_wrist_singularity(robot) -> None:
    T1 = _wrist_flip_goal(robot)
    kw = dict(duration=2.0, hold=1.0, dt=2e-3)
    res = cartesian_dls(robot.params, Q_START, T1[:3, 3], axis_goal=T1[:3, 2], **kw)
    assert np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.dq))
    wrist = robot.singularity(res.q).wrist
    assert np.abs(wrist).min() < 1e-2  # it really goes (close to) through s5 = 0
    assert res.sigma_min.min() < 1e-2
    # Damping only near the singularity: zero at the start and at the end.
    assert res.damping.max() > 0.0 and res.damping[0] == 0.0 and res.damping[-1] == 0.0
    assert np.all(res.damping[res.sigma_min >= 0.05] == 0.0)
    assert np.abs(res.dq).max() < 5.0  # rad/s: bounded joint rates
    assert res.final_error < 1e-4
    # Without damping the same path needs far larger joint rates.
    bare = cartesian_dls(
        robot.params, Q_START, T1[:3, 3], axis_goal=T1[:3, 2], damping_max=0.0, **kw
    )
    assert np.abs(bare.dq).max() > 5 * np.abs(res.dq).max()


def test_cartesian_dls_towards_an_unreachable_goal_stays_bounded(robot) -> None:
    """Beyond reach the arm stretches into the elbow singularity and stops there."""
    p0 = robot.fk(Q_START)[:3, 3]
    goal = 1.3 * p0 / np.linalg.norm(p0)  # 1.3 m from the base; the arm reaches about 0.95 m
    res = cartesian_dls(robot.params, Q_START, goal, duration=1.5, hold=0.5, dt=2e-3)
    assert np.all(np.isfinite(res.q))
    assert np.abs(res.dq).max() < 10.0
    assert res.final_error > 0.1  # it cannot get there...
    assert robot.singularity(res.q[-1]).near_elbow  # ...and ends stretched
    assert res.damping[-1] > 0.0


def test_cartesian_dls_bad_input(robot) -> None:
    p = robot.params
    with pytest.raises(ur5core.ShapeError):
        cartesian_dls(p, np.zeros(5), [0.3, 0.1, 0.2])
    with pytest.raises(ur5core.ShapeError):
        cartesian_dls(p, Q_START, [0.3, 0.1])
    with pytest.raises(ur5core.NonFiniteError):
        cartesian_dls(p, Q_START, [0.3, np.nan, 0.2])
    with pytest.raises(ur5core.InvalidParameterError):
        cartesian_dls(p, Q_START, [0.3, 0.1, 0.2], axis_goal=[0, 0, 0])
    with pytest.raises(ur5core.InvalidParameterError):
        cartesian_dls(p, Q_START, [0.3, 0.1, 0.2], dt=-1.0)
    with pytest.raises(ur5core.InvalidParameterError):
        cartesian_dls(p, Q_START, [0.3, 0.1, 0.2], duration=1e3, dt=1e-4)
    with pytest.raises(ur5core.InvalidParameterError, match="gain"):
        cartesian_dls(p, Q_START, [0.3, 0.1, 0.2], gain=2000.0, dt=1e-3)
