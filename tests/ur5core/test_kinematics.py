"""Jacobian and FK checks against finite differences, Pinocchio and the report (2.1, 2.3)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ur5core
from ur5core import kinematics

from .helpers import RZ_PI


def _skew_to_vec(W: np.ndarray) -> np.ndarray:
    return np.stack([W[..., 2, 1], W[..., 0, 2], W[..., 1, 0]], axis=-1)


def test_jacobian_matches_finite_differences_of_fk(robot, rng) -> None:
    """Linear part from positions, angular part from dR/dq R^T (central differences)."""
    qs = rng.uniform(-np.pi, np.pi, size=(40, 6))
    J = robot.jacobian(qs)
    h = 1e-6
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = h
        Tp, Tm = robot.fk(qs + dq), robot.fk(qs - dq)
        v = (Tp[..., :3, 3] - Tm[..., :3, 3]) / (2 * h)
        dR = (Tp[..., :3, :3] - Tm[..., :3, :3]) / (2 * h)
        W = dR @ np.swapaxes(robot.fk(qs)[..., :3, :3], -1, -2)
        np.testing.assert_allclose(J[:, :3, i], v, atol=1e-8)
        np.testing.assert_allclose(J[:, 3:, i], _skew_to_vec(W), atol=1e-8)
        # W is skew-symmetric: a rotation derivative.
        np.testing.assert_allclose(W, -np.swapaxes(W, -1, -2), atol=1e-8)


def test_jacobian_matches_pinocchio(robot, urdf_model, rng) -> None:
    model, data, tool0 = urdf_model
    R = RZ_PI[:3, :3]
    for q in rng.uniform(-np.pi, np.pi, size=(30, 6)):
        J_ref = pin.computeFrameJacobian(model, data, q, tool0, pin.LOCAL_WORLD_ALIGNED)
        J = robot.jacobian(q)
        # base_link = Rz(pi) * base, so base-frame vectors are Rz(pi)^T times base_link's.
        np.testing.assert_allclose(J[:3], R.T @ J_ref[:3], atol=1e-12)
        np.testing.assert_allclose(J[3:], R.T @ J_ref[3:], atol=1e-12)


def _report_jacobian(p: ur5core.UR5Params, q: np.ndarray, T: np.ndarray) -> np.ndarray:
    """The analytic Jacobian of section 2.3 (with the duplicated row of J_L4 dropped)."""
    a3 = p.a[2]
    d1, d5, d6 = p.d[0], p.d[4], p.d[5]
    q1, q2, q3, q4, q5, _ = q
    c1, s1 = np.cos(q1), np.sin(q1)
    s5, c5 = np.sin(q5), np.cos(q5)
    s23, c23 = np.sin(q2 + q3), np.cos(q2 + q3)
    s234, c234 = np.sin(q2 + q3 + q4), np.cos(q2 + q3 + q4)
    px, py, pz = T[:3, 3]
    k4 = s234 * s5 * d6 + c234 * d5
    k3 = k4 - s23 * a3
    JL = np.column_stack(
        [
            [-py, px, 0.0],
            [-c1 * (pz - d1), -s1 * (pz - d1), s1 * py + c1 * px],
            [c1 * k3, s1 * k3, -c234 * s5 * d6 + s234 * d5 + c23 * a3],
            [c1 * k4, s1 * k4, -c234 * s5 * d6 + s234 * d5],
            [-d6 * (s1 * s5 + c1 * c234 * c5), d6 * (c1 * s5 - c234 * c5 * s1), -c5 * s234 * d6],
            [0.0, 0.0, 0.0],
        ]
    )
    JA = np.column_stack(
        [
            [0.0, 0.0, 1.0],
            [s1, -c1, 0.0],
            [s1, -c1, 0.0],
            [s1, -c1, 0.0],
            [c1 * s234, s1 * s234, -c234],
            T[:3, 2],
        ]
    )
    return np.vstack([JL, JA])


def test_jacobian_matches_report_closed_form(robot, rng) -> None:
    for q in rng.uniform(-np.pi, np.pi, size=(30, 6)):
        np.testing.assert_allclose(
            robot.jacobian(q), _report_jacobian(robot.params, q, robot.fk(q)), atol=1e-12
        )


def _elementary_frames(p: ur5core.UR5Params, q: np.ndarray) -> np.ndarray:
    """``T_base_i``, (7, 4, 4), as products of the elementary motions of the DH convention
    ``Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`` (not ur5core's fused link transform)."""

    def rot(axis: int, angle: float) -> np.ndarray:
        i, j = [k for k in range(3) if k != axis]
        c, s = np.cos(angle), np.sin(angle)
        R = np.eye(4)
        R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
        return R

    def trans(axis: int, dist: float) -> np.ndarray:
        T = np.eye(4)
        T[axis, 3] = dist
        return T

    out = [np.eye(4)]
    for i in range(6):
        link = rot(2, q[i] + p.theta_offset[i]) @ trans(2, p.d[i])
        out.append(out[-1] @ link @ trans(0, p.a[i]) @ rot(0, p.alpha[i]))
    return np.array(out)


def test_generic_dh_fallback_matches_closed_form(rng) -> None:
    """A table without the UR layout takes the DH-product path; on the UR table both agree."""
    p = ur5core.UR5Params()
    qs = rng.uniform(-2 * np.pi, 2 * np.pi, size=(50, 6))
    A = kinematics.dh_transforms(p, qs)
    T = A[:, 0]
    for i in range(1, 6):
        T = T @ A[:, i]
    np.testing.assert_allclose(kinematics.fk(p, qs), T, atol=1e-14)
    # With offsets and a non-UR alpha the fallback is used and matches the elementary product.
    p2 = p.replace(
        alpha=[np.pi / 2, 0.1, 0.0, np.pi / 2, -np.pi / 2, 0.0],
        theta_offset=[0.3, -0.2, 0.1, 0.5, -0.4, 0.7],
    )
    T = np.array([_elementary_frames(p2, q)[6] for q in qs])
    np.testing.assert_allclose(kinematics.fk(p2, qs), T, atol=1e-14)
    np.testing.assert_allclose(kinematics.frames(p2, qs)[:, 6], T, atol=1e-14)


def test_theta_offset_is_added_to_q(rng) -> None:
    off = np.array([0.3, -0.2, 0.1, 0.5, -0.4, 0.7])
    p = ur5core.UR5Params(theta_offset=off)
    qs = rng.uniform(-np.pi, np.pi, size=(20, 6))
    np.testing.assert_allclose(
        kinematics.fk(p, qs), kinematics.fk(ur5core.UR5Params(), qs + off), atol=1e-14
    )
    for q in qs[:3]:  # the single-configuration path too
        np.testing.assert_allclose(
            kinematics.fk(p, q), kinematics.fk(ur5core.UR5Params(), q + off), atol=1e-14
        )


def test_frames_chain_the_dh_transforms(robot, rng) -> None:
    qs = rng.uniform(-np.pi, np.pi, size=(7, 6))
    F = robot.frames(qs)
    ref = np.array([_elementary_frames(robot.params, q) for q in qs])
    np.testing.assert_allclose(F[:, 0], np.broadcast_to(np.eye(4), (7, 4, 4)))
    for i in range(6):
        np.testing.assert_allclose(F[:, i + 1], ref[:, i + 1], atol=1e-14)


def test_large_batch_is_consistent(robot, rng) -> None:
    """A batch of several chunks gives the same numbers as small batches, C-contiguous."""
    qs = rng.uniform(-np.pi, np.pi, size=(5000, 6))
    T = robot.fk(qs)
    np.testing.assert_allclose(T[::500], robot.fk(qs[::500]), atol=1e-15)
    np.testing.assert_allclose(T[:, 3], np.broadcast_to([0, 0, 0, 1.0], (5000, 4)))
    assert T.flags["C_CONTIGUOUS"]


@settings(max_examples=25, deadline=None)
@given(shape=st.lists(st.integers(0, 3), min_size=0, max_size=3))
def test_batch_shapes(shape) -> None:
    robot = ur5core.UR5()
    q = np.random.default_rng(len(shape)).uniform(-3, 3, size=(*shape, 6))
    assert robot.fk(q).shape == (*shape, 4, 4)
    assert robot.frames(q).shape == (*shape, 7, 4, 4)
    J = robot.jacobian(q)
    assert J.shape == (*shape, 6, 6)
    flat = q.reshape(-1, 6)
    for i in range(min(flat.shape[0], 3)):
        idx = np.unravel_index(i, tuple(shape)) if shape else ()
        np.testing.assert_allclose(robot.fk(q)[idx], robot.fk(flat[i]), atol=1e-15)
        np.testing.assert_allclose(J[idx], robot.jacobian(flat[i]), atol=1e-15)


@pytest.mark.parametrize("fn", ["fk", "frames", "jacobian"])
def test_bad_input_raises(robot, fn) -> None:
    f = getattr(robot, fn)
    with pytest.raises(ur5core.ShapeError, match=r"\(\.\.\., 6\)"):
        f(np.zeros((3, 5)))
    with pytest.raises(ur5core.NonFiniteError):
        f([0, 0, 0, np.inf, 0, 0])
    with pytest.raises(ur5core.ShapeError):
        f("not a number")
