"""Jacobian and FK checks against finite differences, Pinocchio and the report (2.1, 2.3)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ur5core
from ur5core import kinematics

from .helpers import RZ_PI, elementary_frames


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
    T = np.array([elementary_frames(p2, q)[6] for q in qs])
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
    ref = np.array([elementary_frames(robot.params, q) for q in qs])
    np.testing.assert_allclose(F[:, 0], np.broadcast_to(np.eye(4), (7, 4, 4)))
    for i in range(6):
        np.testing.assert_allclose(F[:, i + 1], ref[:, i + 1], atol=1e-14)


@pytest.mark.parametrize("table", ["ur5", "generic"])
def test_frame_axes_are_the_elementary_dh_frames(rng, table: str) -> None:
    """The (3, N) axes of the batched laws: the elementary DH product's columns, on the UR5
    table and on one with every a, d and alpha nonzero (no term left out)."""
    p = ur5core.UR5Params()
    if table == "generic":
        p = p.replace(
            a=[0.05, -0.4, -0.3, 0.02, -0.03, 0.04],
            d=[0.1, 0.02, -0.03, 0.1, 0.09, 0.08],
            alpha=[1.2, 0.3, -0.7, np.pi / 2, -2.0, 0.5],
            theta_offset=[0.3, -0.2, 0.1, 0.5, -0.4, 0.7],
        )
    qs = rng.uniform(-np.pi, np.pi, size=(30, 6))
    x_e, y_e, z, o = kinematics.frame_axes_unchecked(p, qs)
    ref = np.array([elementary_frames(p, q) for q in qs])  # (N, 7, 4, 4)
    assert z.shape == o.shape == (7, 3, 30) and x_e.shape == y_e.shape == (3, 30)
    np.testing.assert_allclose(z, ref[:, :, :3, 2].transpose(1, 2, 0), atol=1e-14)
    np.testing.assert_allclose(o, ref[:, :, :3, 3].transpose(1, 2, 0), atol=1e-14)
    np.testing.assert_allclose(x_e, ref[:, 6, :3, 0].T, atol=1e-14)
    np.testing.assert_allclose(y_e, ref[:, 6, :3, 1].T, atol=1e-14)


@pytest.mark.parametrize("table", ["ur5", "generic"])
def test_flange_positions_are_the_elementary_dh_origins(rng, table: str) -> None:
    """The output grid's flange positions: the elementary DH product's translation, on the
    UR5 table with joint offsets (the closed form) and on a non-UR table (the fallback),
    over more rows than one chunk of the closed form."""
    p = ur5core.UR5Params().replace(theta_offset=[0.3, -0.2, 0.1, 0.5, -0.4, 0.7])
    if table == "generic":
        p = p.replace(a=[0.05, -0.4, -0.3, 0.02, -0.03, 0.04], alpha=[1.2, 0.3, -0.7, 1, -2, 0.5])
    qs = rng.uniform(-2 * np.pi, 2 * np.pi, size=(kinematics.FK_CHUNK + 3, 6))
    pos = kinematics.flange_positions_unchecked(p, qs)
    assert pos.shape == (qs.shape[0], 3)
    rows = np.arange(0, qs.shape[0], 97)
    ref = np.array([elementary_frames(p, q)[6, :3, 3] for q in qs[rows]])
    np.testing.assert_allclose(pos[rows], ref, rtol=0, atol=1e-14)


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


def _fd_jacobian(T_of_q, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """The geometric Jacobian [v; w] of a pose function by central differences."""
    J = np.empty((6, 6))
    R = T_of_q(q)[:3, :3]
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = h
        Tp, Tm = T_of_q(q + dq), T_of_q(q - dq)
        J[:3, i] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        J[3:, i] = _skew_to_vec((Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ R.T)
    return J


_UR = ur5core.UR5Params()


def _with(name: str, index: int, value: float) -> ur5core.UR5Params:
    values = getattr(_UR, name).copy()
    values[index] = value
    return _UR.replace(**{name: values})


# Each table breaks one condition of the UR layout (alpha, a1 = a4 = a5 = a6 = 0, d2 = d3 = 0).
OFF_LAYOUT = {
    "alpha1": _with("alpha", 0, np.pi / 2 + 0.3),
    "alpha2": _with("alpha", 1, 0.2),
    "alpha4": _with("alpha", 3, np.pi / 2 - 0.25),
    "alpha5": _with("alpha", 4, -np.pi / 2 + 0.2),
    "alpha6": _with("alpha", 5, 0.3),
    "a1": _with("a", 0, 0.05),
    "a4": _with("a", 3, 0.04),
    "a5": _with("a", 4, -0.03),
    "a6": _with("a", 5, 0.02),
    "d2": _with("d", 1, 0.06),
    "d3": _with("d", 2, -0.05),
}


@pytest.mark.parametrize("name", sorted(OFF_LAYOUT))
def test_tables_off_the_ur_layout_take_the_dh_product(name, rng) -> None:
    """FK (batched and single), the Jacobian and the position-Jacobian pair of a table that
    breaks one condition of the closed forms: the elementary DH product and its finite
    differences (a closed form used on such a table would be off by centimetres)."""
    p = OFF_LAYOUT[name]
    assert not kinematics.has_ur_layout(p)
    qs = rng.uniform(-np.pi, np.pi, size=(4, 6))
    ref = np.array([elementary_frames(p, q)[6] for q in qs])
    np.testing.assert_allclose(kinematics.fk(p, qs), ref, atol=1e-13)
    for q, T in zip(qs, ref, strict=True):
        np.testing.assert_allclose(kinematics.fk(p, q), T, atol=1e-13)
        J_ref = _fd_jacobian(lambda x: elementary_frames(p, x)[6], q)
        np.testing.assert_allclose(kinematics.jacobian(p, q), J_ref, atol=1e-8)
        pos, J = kinematics.position_jacobian_unchecked(p, q)
        np.testing.assert_allclose(pos, T[:3, 3], atol=1e-13)
        np.testing.assert_allclose(J, J_ref, atol=1e-8)


# The UR layout with other lengths and joint offsets than the UR5's.
UR_OTHER_LENGTHS = _UR.replace(
    d=[0.2, 0.0, 0.0, -0.1, 0.15, 0.05],
    a=[0.0, -0.6, -0.5, 0.0, 0.0, 0.0],
    theta_offset=[0.1, -0.2, 0.3, 0.4, -0.5, 0.6],
)


def test_ur_layout_with_other_lengths_and_offsets(rng) -> None:
    """The closed forms hold for any lengths d1, d4..d6, a2, a3 and joint offsets: such a
    table keeps the UR layout, and its FK and Jacobians (one configuration, the batch, the
    position-Jacobian pair) are the elementary DH product and its finite differences."""
    p = UR_OTHER_LENGTHS
    assert kinematics.has_ur_layout(p) and kinematics.has_ur_layout(_UR)
    assert not kinematics.has_ur_layout(_with("alpha", 0, np.pi / 2 + 1e-9))
    qs = rng.uniform(-np.pi, np.pi, size=(4, 6))
    J_batch = kinematics.jacobian(p, qs)
    for q, J_b in zip(qs, J_batch, strict=True):
        T = elementary_frames(p, q)[6]
        J_ref = _fd_jacobian(lambda x: elementary_frames(p, x)[6], q)
        np.testing.assert_allclose(kinematics.fk(p, q), T, atol=1e-13)
        np.testing.assert_allclose(kinematics.jacobian(p, q), J_ref, atol=1e-8)
        np.testing.assert_allclose(J_b, J_ref, atol=1e-8)
        pos, J = kinematics.position_jacobian_unchecked(p, q)
        np.testing.assert_allclose(pos, T[:3, 3], atol=1e-13)
        np.testing.assert_allclose(J, J_ref, atol=1e-8)


def test_position_jacobian_of_the_ur_layout_matches_pinocchio(robot, urdf_model, rng) -> None:
    """The integrators' one-pass (position, Jacobian) against the official URDF."""
    model, data, tool0 = urdf_model
    R = RZ_PI[:3, :3]
    for q in rng.uniform(-2 * np.pi, 2 * np.pi, size=(20, 6)):
        pin.framesForwardKinematics(model, data, q)
        J_ref = pin.computeFrameJacobian(model, data, q, tool0, pin.LOCAL_WORLD_ALIGNED)
        pos, J = kinematics.position_jacobian_unchecked(robot.params, q)
        np.testing.assert_allclose(pos, R.T @ data.oMf[tool0].translation, atol=1e-12)
        np.testing.assert_allclose(J[:3], R.T @ J_ref[:3], atol=1e-12)
        np.testing.assert_allclose(J[3:], R.T @ J_ref[3:], atol=1e-12)


@pytest.mark.parametrize("table", ["ur5", "other lengths"])
def test_ur_jacobian_inverse_is_lapacks_inverse(table: str, rng) -> None:
    """The closed-form J^-1 of the UR layout against LAPACK's inverse of the elementary
    Jacobian (finite differences of the DH product) and as a right inverse, to within the
    condition number's share of rounding, on random configurations (any lengths, offsets)."""
    p = UR_OTHER_LENGTHS if table == "other lengths" else _UR
    qs = rng.uniform(-np.pi, np.pi, size=(400, 6))
    _, _, z, o = kinematics.frame_axes_unchecked(p, qs)
    inv = kinematics.ur_jacobian_inverse_unchecked(z, o).transpose(2, 0, 1)
    J = kinematics.jacobian(p, qs)
    cond = np.linalg.cond(J)
    scale = np.abs(np.linalg.inv(J)).max(axis=(1, 2))
    err = np.abs(inv - np.linalg.inv(J)).max(axis=(1, 2)) / scale
    assert np.all(err <= 1e-14 * cond), (err / cond).max()
    resid = np.abs(J @ inv - np.eye(6)).max(axis=(1, 2))
    assert np.all(resid <= 1e-14 * cond), (resid / cond).max()
    for k in range(3):  # the batch Jacobian itself, against the elementary DH product
        J_ref = _fd_jacobian(lambda x: elementary_frames(p, x)[6], qs[k])
        np.testing.assert_allclose(J[k], J_ref, atol=1e-8)
