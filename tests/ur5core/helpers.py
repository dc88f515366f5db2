"""Helpers shared by the ur5core tests."""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq
from scipy.spatial.transform import Rotation

import ur5core

#: ``T_baselink_base``: the official URDF's ``base_link`` is our DH base turned by pi about z.
RZ_PI = np.diag([-1.0, -1.0, 1.0, 1.0])


def random_states(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``n`` random (q, dq, ddq), each (n, 6): angles in [-pi, pi], speeds in [-2, 2],
    accelerations in [-5, 5]."""
    q = rng.uniform(-np.pi, np.pi, (n, 6))
    dq = rng.uniform(-2.0, 2.0, (n, 6))
    ddq = rng.uniform(-5.0, 5.0, (n, 6))
    return q, dq, ddq


def shoulder_singular_q(
    q1: float = 0.4, q3: float = 0.9, q4: float = -1.1, q5: float = 0.7, q6: float = 0.2
) -> np.ndarray:
    """A configuration with the shoulder factor exactly zero (q2 found by root finding)."""
    p = ur5core.UR5Params()
    a2, a3, d5 = p.a[1], p.a[2], p.d[4]

    def f(q2):
        return a2 * np.cos(q2) + a3 * np.cos(q2 + q3) + d5 * np.sin(q2 + q3 + q4)

    grid = np.linspace(-np.pi, np.pi, 721)
    vals = f(grid)
    i = np.nonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))[0][0]
    q2 = brentq(f, grid[i], grid[i + 1], xtol=1e-15)
    return np.array([q1, q2, q3, q4, q5, q6])


def elementary_frames(p: ur5core.UR5Params, q: np.ndarray) -> np.ndarray:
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


def io_fbl_reference(
    robot: ur5core.UR5,
    q: np.ndarray,
    dq: np.ndarray,
    p_d: np.ndarray,
    R_d: np.ndarray,
    kp: float,
    kd: float,
    mu_max: float,
    eps: float,
) -> np.ndarray:
    """Section 4.3.3 written out: damped least squares ``J^T (J J^T + mu^2 I)^-1`` (the same
    matrix as ``V diag(s / (s^2 + mu^2)) U^T``), ``dJ dq`` by central differences of the
    geometric Jacobian along ``dq``, the orientation error as a rotation vector: the torque
    (6,) of ``io_fbl`` at ``q``, ``dq`` for the pose target ``p_d``, ``R_d``."""
    J = robot.jacobian(q)
    h = 1e-6
    drift = (robot.jacobian(q + h * dq) - robot.jacobian(q - h * dq)) / (2 * h) @ dq
    T = robot.fk(q)
    e = np.concatenate([p_d - T[:3, 3], Rotation.from_matrix(R_d @ T[:3, :3].T).as_rotvec()])
    a = kp * e - kd * (J @ dq) - drift
    s_min = np.linalg.svd(J, compute_uv=False)[-1]
    mu2 = (1.0 - (s_min / eps) ** 2) * mu_max**2 if s_min < eps else 0.0
    ddq = J.T @ np.linalg.solve(J @ J.T + mu2 * np.eye(6), a)
    return robot.inverse_dynamics(q, dq, ddq)


def gravity_gradient_norm_fd(robot: ur5core.UR5, q: np.ndarray, h: float = 1e-6) -> float:
    """``||dg/dq||_2`` at ``q`` by central differences of ``robot.gravity``."""
    G = np.column_stack([(robot.gravity(q + h * e) - robot.gravity(q - h * e)) / (2 * h)
                         for e in np.eye(6)])  # fmt: skip
    return float(np.linalg.norm(G, 2))
