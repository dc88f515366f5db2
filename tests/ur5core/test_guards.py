"""Behaviours that single-line bugs used to get past (issue: test strength).

Each test checks one documented property against an independent expectation: a formula
written out here, the sample instant of a zero-order hold, a physical scaling law.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

import ur5core
from ur5core import UR5Params
from ur5core import controllers as C

from .helpers import io_fbl_reference


def _scaled_lengths(factor: float) -> UR5Params:
    """The UR5 with every length multiplied by ``factor`` (DH lengths and COMs)."""
    p = UR5Params()
    return p.replace(a=p.a * factor, d=p.d * factor, coms=p.coms * factor)


@pytest.mark.parametrize("factor", [1e-3, 1e3])
def test_base_parameter_rank_does_not_depend_on_the_unit_of_length(factor: float) -> None:
    """Changing metres to millimetres changes no dependency between the standard parameters:
    the rank decision must be relative to the problem's scale, so the count stays 36 and the
    base parameters still reproduce every torque."""
    params = _scaled_lengths(factor)
    base = ur5core.regressor.base_parameters(params)
    assert base.n == ur5core.UR5().base_parameters().n == 36
    rng = np.random.default_rng(7)
    q, dq, ddq = (rng.uniform(-2, 2, (20, 6)) for _ in range(3))
    pi = ur5core.regressor.parameter_vector(params)
    full = ur5core.regressor.regressor(params, q, dq, ddq) @ pi
    np.testing.assert_allclose(
        base.regressor(q, dq, ddq) @ base.values, full, rtol=1e-8, atol=1e-9 * np.max(np.abs(full))
    )


def test_io_fbl_damped_inverse_near_a_singularity(robot: ur5core.UR5) -> None:
    """Near the wrist singularity (s5 ~ 1e-3) the damping is active; the single-configuration
    path and the batched path both equal the damped-inverse formula."""
    q = np.array([0.3, -1.0, 1.2, -0.5, 1e-3, 0.4])
    dq = np.array([0.1, -0.2, 0.15, 0.05, -0.1, 0.2])
    q_start = np.array([0.2, -1.1, 1.3, -0.4, 0.6, 0.3])
    mu_max, eps = 0.3, 0.05
    ctrl = C.make("io_fbl", damping=mu_max, singular_threshold=eps)
    ctrl.reset(q_start, np.zeros(6))
    assert np.linalg.svd(robot.jacobian(q), compute_uv=False)[-1] < eps  # damping is on
    p_d = np.asarray(ctrl.params.p_d, dtype=float)
    R_d = robot.fk(q_start)[:3, :3]  # orientation held at the start's
    expected = io_fbl_reference(robot, q, dq, p_d, R_d, ctrl.params.kp, ctrl.params.kd, mu_max, eps)
    single = ctrl.torque(0.0, q, dq, np.zeros(0))
    batch = ctrl.torque(np.zeros(2), np.stack([q, q]), np.stack([dq, dq]), np.zeros((2, 0)))
    scale = np.max(np.abs(expected))
    np.testing.assert_allclose(single, expected, rtol=0, atol=1e-6 * scale)
    np.testing.assert_allclose(batch[0], expected, rtol=0, atol=1e-6 * scale)
    np.testing.assert_allclose(batch[1], single, rtol=0, atol=1e-9 * scale)


def test_io_fbl_undamped_away_from_singularities(robot: ur5core.UR5) -> None:
    """Away from singularities (s_min well above the threshold, so mu = 0) both paths equal
    the formula with J's plain inverse; and just below the threshold the single path's
    damping is back (the same formula with mu > 0)."""
    q_start = np.array([0.2, -1.1, 1.3, -0.4, 0.6, 0.3])
    rng = np.random.default_rng(11)
    for threshold in (0.02, None):
        q = q_start + rng.uniform(-0.2, 0.2, 6)
        dq = rng.uniform(-0.5, 0.5, 6)
        s_min = np.linalg.svd(robot.jacobian(q), compute_uv=False)[-1]
        # None: a threshold just above s_min, where 1 / |J^-1|_F < eps (damping on)
        eps = 1.01 * s_min if threshold is None else threshold
        ctrl = C.make("io_fbl", damping=0.3, singular_threshold=eps)
        ctrl.reset(q_start, np.zeros(6))
        p_d = np.asarray(ctrl.params.p_d, dtype=float)
        R_d = robot.fk(q_start)[:3, :3]
        expected = io_fbl_reference(robot, q, dq, p_d, R_d, ctrl.params.kp, ctrl.params.kd,
                                     0.3, eps)  # fmt: skip
        single = ctrl.torque(0.0, q, dq, np.zeros(0))
        batch = ctrl.torque(np.zeros(1), q[None], dq[None], np.zeros((1, 0)))[0]
        scale = np.max(np.abs(expected))
        np.testing.assert_allclose(single, expected, rtol=0, atol=1e-6 * scale)
        np.testing.assert_allclose(batch, single, rtol=0, atol=1e-9 * scale)


def test_zero_order_hold_applies_the_law_of_the_sample_instant(robot: ur5core.UR5) -> None:
    """With ``control_rate`` the torque is the law evaluated at the last sample instant
    ``t_k = floor(t f_c) / f_c`` on the state at ``t_k``, held until the next sample."""
    control_rate, per_sample = 100.0, 4
    run = ur5core.simulate(
        robot,
        C.make("ffw_pd"),
        duration=0.3,
        control_rate=control_rate,
        output_rate=control_rate * per_sample,
        plant=UR5Params(armature=[0.4, 0.4, 0.4, 0.1, 0.1, 0.1]),
    )
    assert run.status == "completed"
    law = C.make("ffw_pd")
    law.reset(run.q[0], run.dq[0])
    for j in range(run.t.shape[0] - 1):
        k = (j // per_sample) * per_sample  # output row of the last sample instant
        t_k = run.t[k]
        assert t_k == pytest.approx((j // per_sample) / control_rate, abs=1e-12)
        expected = law.torque(float(t_k), run.q[k], run.dq[k], np.zeros(0))
        np.testing.assert_allclose(
            run.tau[j],
            expected,
            rtol=1e-9,
            atol=1e-9,
            err_msg=f"output row {j} at t = {run.t[j]:.4f} s",
        )


def test_max_speed_ends_the_run_as_diverged_when_the_arm_first_exceeds_it(
    robot: ur5core.UR5,
) -> None:
    """4.2.1 tracks a quintic whose peak joint speed is 15/8 |qf - q0| / T: a limit
    below that must end the same run as ``diverged`` where |dq| first crosses it, with the
    reason, and nothing stored beyond the limit."""
    defaults = C.describe("ffw_pd").defaults()
    qf, move = np.asarray(defaults["qf"], dtype=float), defaults["move_duration"]
    peak = 15 / 8 * np.max(np.abs(qf)) / move  # from q0 = 0
    free = ur5core.simulate(robot, C.make("ffw_pd"), duration=5.0)
    speed = np.max(np.abs(free.dq), axis=1)
    assert free.status == "completed"
    assert speed.max() == pytest.approx(peak, rel=0.02)  # it tracks the quintic
    limit = 0.5 * peak
    t_cross = free.t[np.argmax(speed > limit)]
    run = ur5core.simulate(robot, C.make("ffw_pd"), duration=5.0, max_speed=limit)
    assert run.status == "diverged"
    assert "rad/s" in run.reason and f"{limit:g}" in run.reason
    # The check runs on the solver's (adaptive) steps: the stored run ends at the last step
    # within the limit and the reason names the first step beyond it, which bracket the
    # crossing seen on the free run's 1 ms grid.
    t_beyond = float(re.search(r"at t = ([0-9.e+-]+) s", run.reason).group(1))
    assert run.t_end - 1e-3 <= t_cross <= t_beyond + 1e-3
    assert np.max(np.abs(run.dq)) <= limit * 1.01
