"""FK against Pinocchio's model of the official UR5 URDF (independent reference)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import ur5core

from .helpers import RZ_PI


def test_fk_matches_official_urdf(robot, urdf_model, rng) -> None:
    model, data, tool0 = urdf_model
    qs = rng.uniform(-np.pi, np.pi, size=(200, 6))
    ours = robot.fk(qs)
    for q, T in zip(qs, ours, strict=True):
        pin.framesForwardKinematics(model, data, q)
        ref = data.oMf[tool0].homogeneous
        np.testing.assert_allclose(RZ_PI @ T, ref, atol=1e-12)


def test_single_configuration_fk_matches_official_urdf(robot, urdf_model, rng) -> None:
    """The one-configuration fast path, separately from the batched closed form."""
    model, data, tool0 = urdf_model
    for q in rng.uniform(-2 * np.pi, 2 * np.pi, size=(100, 6)):
        pin.framesForwardKinematics(model, data, q)
        np.testing.assert_allclose(RZ_PI @ robot.fk(q), data.oMf[tool0].homogeneous, atol=1e-12)


def test_large_batch_fk_matches_official_urdf(robot, urdf_model, rng) -> None:
    """Batches of several chunks (4096 configurations each) of the closed form."""
    model, data, tool0 = urdf_model
    qs = rng.uniform(-np.pi, np.pi, size=(5000, 6))
    ours = robot.fk(qs)
    for i in range(0, 5000, 250):
        pin.framesForwardKinematics(model, data, qs[i])
        np.testing.assert_allclose(RZ_PI @ ours[i], data.oMf[tool0].homogeneous, atol=1e-12)


def test_frames_end_at_fk(robot, rng) -> None:
    qs = rng.uniform(-np.pi, np.pi, size=(5, 3, 6))
    np.testing.assert_allclose(robot.frames(qs)[..., 6, :, :], robot.fk(qs), atol=1e-14)


def test_bad_q_raises_ur5error(robot) -> None:
    with pytest.raises(ur5core.ShapeError, match=r"\(\.\.\., 6\)"):
        robot.fk([0.0] * 5)
    with pytest.raises(ur5core.NonFiniteError, match="finite"):
        robot.fk([0, 0, np.nan, 0, 0, 0])
