"""Helpers shared by the ur5core tests."""

from __future__ import annotations

import numpy as np

#: ``T_baselink_base``: the official URDF's ``base_link`` is our DH base turned by pi about z.
RZ_PI = np.diag([-1.0, -1.0, 1.0, 1.0])


def random_states(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``n`` random (q, dq, ddq), each (n, 6): angles in [-pi, pi], speeds in [-2, 2],
    accelerations in [-5, 5]."""
    q = rng.uniform(-np.pi, np.pi, (n, 6))
    dq = rng.uniform(-2.0, 2.0, (n, 6))
    ddq = rng.uniform(-5.0, 5.0, (n, 6))
    return q, dq, ddq
