"""Joint interpolation and the Cartesian DLS task (report section 2.5)."""

from __future__ import annotations

import numpy as np
import pytest

import ur5core
from ur5core.trajectory import JointInterpolation, joint_trajectory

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
