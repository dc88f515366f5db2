"""The default excitation design against random trajectories of the same bounds.

The reference is independent of the design's own draws: collision-free random Fourier
trajectories of the same family (harmonics, period) and bounds, nine seeds, the median; every
condition number here is recomputed from singular values (not the design's eigenvalue path)
on a grid of 1000 samples per period. The limits are checked on that grid, collision with
ur5core.collision on every sample of it (not the clearance walk the design uses).
"""

from __future__ import annotations

import numpy as np
import pytest

import ur5core
from ur5core import identification as idn
from ur5core.collision import collision
from ur5core.reproduce.identification import random_conditions

NOMINAL = ur5core.UR5Params()


@pytest.fixture(scope="module")
def default_design() -> idn.Excitation:
    return idn.excitation()


def _svd_condition(traj: idn.FourierTrajectory) -> float:
    t = np.linspace(0.0, traj.period, 1000, endpoint=False)
    sv = np.linalg.svd(idn.stacked_regressor(NOMINAL, *traj.evaluate(t)), compute_uv=False)
    return float(sv[0] / sv[-1])


def test_default_design_keeps_the_ur5_limits_and_is_collision_free(default_design):
    d = default_design
    t = np.linspace(0.0, d.trajectory.period, 1000, endpoint=False)
    q, dq, ddq = d.trajectory.evaluate(t)
    np.testing.assert_allclose(d.dq_max, 3.15)  # the UR5's joint speed limit
    assert np.all(q >= d.q_min - 1e-12) and np.all(q <= d.q_max + 1e-12)
    assert np.all(q >= NOMINAL.q_min) and np.all(q <= NOMINAL.q_max)
    assert np.all(np.abs(dq) <= d.dq_max + 1e-12)
    assert np.all(np.abs(ddq) <= d.ddq_max + 1e-12)
    hits = collision(NOMINAL, q)
    assert not hits.colliding.any(), hits.pairs_of(int(np.argmax(hits.colliding)))
    assert hits.min_distance.min() > 0 and d.min_clearance > 0


def test_default_design_beats_the_median_random_trajectory_tenfold(default_design):
    """The issue's goal, >= 10x (measured: 28x, 1106 / 39, see docs/reproduction.md). The
    reference is the median of nine collision-free random draws of the design's family
    (6 harmonics, 20 s) and bounds, not the design's own comparison draws."""
    d = default_design
    assert (d.trajectory.harmonics, d.trajectory.period) == (6, 20.0)
    cond = _svd_condition(d.trajectory)
    np.testing.assert_allclose(cond, d.condition, rtol=1e-6)  # the eigenvalue path agrees
    median = float(np.median(random_conditions(d)))
    assert median / cond >= 10.0, (cond, median)


@pytest.mark.parametrize("floor_z", [0.0, -0.3, 0.2])
def test_floor_constraint_keeps_the_heights_above_the_environments_floor(floor_z):
    """At the home posture (upper arm and forearm straight up) the elbow is at
    d1 + a2 = 0.089159 + 0.425 m and wrist 1 at d1 + a2 + a3 (+ 0.39225 m), UR's DH values:
    the constraint is their height above floor_z less the margins."""
    from ur5core.identification.fourier import FourierTrajectory
    from ur5core.identification.safety import FLOOR_HEIGHTS, FloorConstraint

    home = np.array([0.0, -np.pi / 2, 0.0, -np.pi / 2, 0.0, 0.0])
    still = FourierTrajectory(home, np.zeros((6, 3)), np.zeros((6, 3)), 10.0)
    t = np.linspace(0.0, 10.0, 4, endpoint=False)
    fun = FloorConstraint(ur5core.UR5Params(), t, 3, 10.0, floor_z).fun(still.to_vector())
    values = fun.reshape(4, len(FLOOR_HEIGHTS))
    elbow, wrist1 = 0.089159 + 0.425, 0.089159 + 0.425 + 0.39225
    np.testing.assert_allclose(values[:, 0], elbow - floor_z - FLOOR_HEIGHTS[3], atol=1e-9)
    np.testing.assert_allclose(values[:, 1], wrist1 - floor_z - FLOOR_HEIGHTS[4], atol=1e-9)


def test_no_floor_means_no_floor_constraint():
    from ur5core.collision import Environment
    from ur5core.identification.excitation import _floor_constraints

    t = np.linspace(0.0, 10.0, 8, endpoint=False)
    p = ur5core.UR5Params()
    assert _floor_constraints(p, t, 3, 10.0, Environment(floor_z=None)) == []
    lowered = _floor_constraints(p, t, 3, 10.0, Environment(floor_z=-0.5))
    default = _floor_constraints(p, t, 3, 10.0, None)
    x = np.zeros(6 * 7)
    x[:6] = [0.0, -np.pi / 2, 0.0, -np.pi / 2, 0.0, 0.0]  # q0 first (FourierTrajectory.to_vector)
    np.testing.assert_allclose(lowered[0]["fun"](x) - default[0]["fun"](x), 0.5, atol=1e-12)


def test_default_design_beats_random_trajectories_of_the_shorter_family_too(default_design):
    """The 6-harmonic, 20 s family also makes its own random draws worse (a slow harmonic
    scaled down by the position window moves less), so the design is compared with random
    draws of the 3-harmonic, 10 s family of the same bounds as well: still >= 10x (measured
    462 / 39, 12x). The optimized design is better, not only its comparison."""
    import dataclasses

    from ur5core.identification.fourier import FourierTrajectory

    d = default_design
    other = FourierTrajectory(d.trajectory.q0, np.zeros((6, 3)), np.zeros((6, 3)), 10.0)
    median = float(np.median(random_conditions(dataclasses.replace(d, trajectory=other))))
    assert median / _svd_condition(d.trajectory) >= 10.0, median


def test_a_colliding_trajectory_is_shrunk_to_within_a_bisection_step_of_the_floor():
    """The shoulder swinging +-2 rad from the upright arm hits the floor; ``shrink_until_clear``
    scales its oscillation down by bisection (8 halvings): the result is clear and 1/256 more
    collides, both checked with ur5core.collision on 4000 samples of the period."""
    from ur5core.identification.safety import shrink_until_clear

    q0 = np.array([0.0, -np.pi / 2, 0.0, -np.pi / 2, 0.0, 0.0])
    a, b = np.zeros((6, 2)), np.zeros((6, 2))
    a[1, 0] = 2.0 * (2 * np.pi / 10.0)  # velocity amplitude: a position amplitude of 2 rad
    t = np.linspace(0.0, 10.0, 4000, endpoint=False)

    def colliding(s: float) -> bool:
        q = idn.FourierTrajectory(q0, a * s, b * s, 10.0).evaluate(t)[0]
        return bool(collision(NOMINAL, q).colliding.any())

    assert colliding(1.0)
    shrunk = shrink_until_clear(NOMINAL, idn.FourierTrajectory(q0, a, b, 10.0))
    assert shrunk is not None
    s = shrunk.a[1, 0] / a[1, 0]
    assert np.count_nonzero(shrunk.a) == 1 and not shrunk.b.any()
    assert not colliding(s) and colliding(s + 1 / 256)
    inside = q0.copy()
    inside[1] = 0.5  # the upper arm below the mounting plane: no scale can help
    assert shrink_until_clear(NOMINAL, idn.FourierTrajectory(inside, a, b, 10.0)) is None
