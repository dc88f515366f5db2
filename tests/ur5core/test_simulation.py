"""The closed-loop simulator: streaming, accuracy, divergence, cancellation, digital control
(its arguments: test_simulation_options.py; the ODE: test_simulation_closed_loop.py)."""

from __future__ import annotations

import json
import threading

import numpy as np
import pytest

import ur5core
from ur5core import controllers as C
from ur5core import scenarios
from ur5core.params import UR5Params
from ur5core.simulation import ARRAY_KEYS, RunStatus, Simulation


@pytest.mark.parametrize("method", ["odeint", "LSODA"])
def test_chunks_equal_the_one_shot_run(method: str) -> None:
    # ILC: discrete updates restart the integration at 2.5 s and 5 s inside the run.
    one = scenarios.run("4.1.6", duration=6.0, method=method)
    sim = scenarios.build("4.1.6", duration=6.0, method=method)
    chunks = list(sim.chunks(chunk_duration=0.37))
    if method == "odeint":  # one odeint call per segment: the chunks end at the updates
        assert [c.t for c in chunks] == [2.5, 5.0, 6.0]
    else:  # stepped from Python: a chunk every 0.37 s or so
        assert len(chunks) > 10
    starts = [c.start_index for c in chunks]
    sizes = [c.arrays["t"].shape[0] for c in chunks]
    assert starts == list(np.cumsum([0, *sizes[:-1]]))
    progress = [c.progress for c in chunks]
    assert progress == sorted(progress) and progress[-1] == 1.0
    streamed = {k: np.concatenate([c.arrays[k] for c in chunks]) for k in chunks[0].arrays}
    for k, v in one.arrays().items():
        np.testing.assert_array_equal(streamed[k], v, err_msg=k)
    assert sim.result().status is RunStatus.COMPLETED
    np.testing.assert_array_equal(sim.result().q, one.q)
    assert [e.t for e in one.events if e.kind == "ilc_update"] == [2.5, 5.0]


def test_run_arrays_and_metadata(robot: ur5core.UR5) -> None:
    run = ur5core.simulate(robot, C.make("pd"), duration=0.5, output_rate=200.0)
    assert run.status == "completed" and run.reason is None and run.t_end == 0.5
    arrays = run.arrays()
    assert tuple(arrays)[: len(ARRAY_KEYS)] == ARRAY_KEYS
    n = 101
    np.testing.assert_allclose(run.t, np.arange(n) / 200.0)
    for k in ("q", "dq", "tau", "qd", "dqd", "e"):
        assert arrays[k].shape == (n, 6)
    assert run.p.shape == run.p_d.shape == (n, 3)
    np.testing.assert_allclose(run.e, run.qd - run.q)
    np.testing.assert_allclose(run.p, robot.fk(run.q)[:, :3, 3], atol=1e-12)
    # tau is the law applied to the output state.
    np.testing.assert_allclose(run.tau, 300.0 * (run.qd - run.q) - 20.0 * run.dq, atol=1e-9)
    meta = json.loads(json.dumps(run.to_dict()))
    assert meta["config"]["controller"] == "pd" and meta["status"] == "completed"
    assert meta["info"]["dynamics_evaluations"] > 0


@pytest.mark.parametrize("sid", ["4.1.6", "4.2.4", "4.3.3"])
def test_accuracy_against_tighter_tolerances(sid: str) -> None:
    """Every sample within 1e-6 rad of a run at tolerances 1e-4 times tighter."""
    sc = scenarios.get(sid)
    duration = min(sc.duration, 6.0)
    run = scenarios.run(sid, duration=duration)
    rtol, atol = run.config["rtol"], run.config["atol"]
    ref = scenarios.run(sid, duration=duration, rtol=rtol * 1e-4, atol=atol * 1e-4)
    assert np.max(np.abs(run.q - ref.q)) < 1e-6


def test_diverging_gains_end_as_diverged(robot: ur5core.UR5) -> None:
    # PID with Ki far above Kp Kd / M: the integral loop is unstable.
    run = ur5core.simulate(robot, C.make("pid", ki=1e5), duration=10.0)
    assert run.status is RunStatus.DIVERGED
    assert "t = " in run.reason and run.t_end < 10.0
    assert run.t.shape[0] == run.q.shape[0] >= 1
    assert np.all(np.isfinite(run.q)) and run.t[-1] <= run.t_end
    json.dumps(run.to_dict())


def test_sampled_controller_without_motor_inertia_diverges(robot: ur5core.UR5) -> None:
    # Kd T / I_wrist3 = 20 * 1e-3 / 1.3e-4 = 150 >> 2: the sampled damping loop is unstable.
    run = ur5core.simulate(robot, C.make("pd_gravity"), duration=2.0, control_rate=1000.0)
    assert run.status == "diverged" and "1000 Hz" in run.reason


def test_sampled_damping_grows_by_the_predicted_factor(robot: ur5core.UR5) -> None:
    """At rest on qd, a tiny speed grows per sample by |1 - Kd T lambda_max(M^-1)|."""
    qd = np.array(C.describe("pd").defaults()["qd"])
    dq0 = np.zeros(6)
    dq0[5] = 1e-6
    run = ur5core.simulate(
        robot, C.make("pd_gravity"), duration=0.05, q0=qd, dq0=dq0, control_rate=1000.0
    )
    assert run.status == "diverged" and run.t_end < 0.01
    growth = np.linalg.norm(run.dq[1:], axis=1) / np.linalg.norm(run.dq[:-1], axis=1)
    lam = np.max(np.linalg.eigvalsh(np.linalg.inv(robot.mass_matrix(qd))))
    predicted = abs(1.0 - 20.0 * 1e-3 * lam)
    assert predicted > 100
    np.testing.assert_allclose(growth[1:], predicted, rtol=0.02)


def test_sampled_controller_with_armature_is_stable() -> None:
    plant = UR5Params(armature=[0.4, 0.4, 0.4, 0.1, 0.1, 0.1])
    robot = ur5core.UR5(plant)
    ctrl = C.make("pd_gravity", model=plant)
    run = ur5core.simulate(robot, ctrl, duration=1.0, control_rate=1000.0)
    cont = ur5core.simulate(robot, C.make("pd_gravity", model=plant), duration=1.0)
    assert run.status == "completed"
    assert np.all(np.isfinite(run.tau))
    # With the reflected inertia the sampled loop stays close to the continuous one.
    assert np.max(np.abs(run.q - cont.q)) < 0.05
    assert np.max(np.abs(run.e[-1])) < np.max(np.abs(run.e[0]))


def test_zero_order_hold_holds_the_torque(robot: ur5core.UR5) -> None:
    plant = UR5Params(armature=[0.4, 0.4, 0.4, 0.1, 0.1, 0.1])
    run = ur5core.simulate(
        ur5core.UR5(plant), C.make("pd", kd=20.0), duration=0.1, control_rate=100.0
    )
    tau = run.tau  # output at 1 kHz, control at 100 Hz: ten equal samples per period
    assert np.all(tau[0:10] == tau[0]) and not np.allclose(tau[10], tau[0])


def test_torque_limits_clip(robot: ur5core.UR5) -> None:
    run = ur5core.simulate(robot, C.make("pd", kp=3000.0), duration=0.5, torque_limits=True)
    assert run.status == "completed"
    assert np.all(np.abs(run.tau) <= robot.params.tau_max + 1e-9)
    assert run.metrics.saturated


@pytest.mark.parametrize(("method", "duration"), [("odeint", 25.0), ("BDF", 10.0)])
def test_cancel_from_another_thread(robot: ur5core.UR5, method: str, duration: float) -> None:
    # odeint hands out a continuous run's samples every SPAN = 10 s (one call each)
    sim = Simulation(
        robot, C.make("pd_gravity"), duration=duration, method=method, output_rate=100.0
    )
    it = sim.chunks(chunk_duration=0.2)
    first = next(it)
    assert first.start_index == 0
    threading.Thread(target=sim.cancel).start()
    run = sim.result()
    assert run.status is RunStatus.CANCELLED and run.t_end < duration
    assert "cancelled" in run.reason
    assert run.t.shape[0] == run.tau.shape[0] > 0


def test_reference_override(robot: ur5core.UR5) -> None:
    qd = np.array([0.2, -0.5, 0.4, 0.0, 0.3, 0.1])
    run = ur5core.simulate(robot, C.make("pd_gravity"), duration=5.0, reference=qd)
    np.testing.assert_allclose(run.qd[-1], qd)
    assert np.max(np.abs(run.q[-1] - qd)) < 1e-4
    p_d = np.array([0.3, -0.2, 0.4])
    run = ur5core.simulate(robot, C.make("task_p_joint_d"), duration=3.0, reference=p_d)
    assert np.isnan(run.qd).all() and np.linalg.norm(run.p[-1] - p_d) < 1e-3
    traj = ur5core.trajectory.JointInterpolation(np.zeros(6), qd, 2.0, "cubic")
    run = ur5core.simulate(robot, C.make("fbl_pd"), duration=3.0, reference=traj)
    np.testing.assert_allclose(run.qd, traj.evaluate(run.t)[0], atol=1e-12)
    assert np.max(np.abs(run.e)) < 1e-6  # exact model: exact tracking


def test_stiffness_is_real(robot: ur5core.UR5) -> None:
    """The closed loop has a pole near -Kd / I_wrist3: explicit 1 ms steps cannot work."""
    ctrl = C.make("pd_gravity")
    ctrl.reset(np.zeros(6), np.zeros(6))
    q = np.zeros(6)

    def f(y: np.ndarray) -> np.ndarray:
        tau = ctrl.torque(0.0, y[:6], y[6:], np.zeros(0))
        return np.r_[y[6:], robot.forward_dynamics(y[:6], y[6:], tau)]

    y0 = np.r_[q, np.zeros(6)]
    h = 1e-7
    A = np.column_stack([(f(y0 + h * e) - f(y0 - h * e)) / (2 * h) for e in np.eye(12)])
    fastest = np.min(np.linalg.eigvals(A).real)
    assert -3e5 < fastest < -1e5


def test_step_budget_ends_as_diverged(robot: ur5core.UR5) -> None:
    run = ur5core.simulate(robot, C.make("pd"), duration=10.0, max_steps=50)
    assert run.status == "diverged" and "step budget" in run.reason
    assert 0.0 < run.t_end < 10.0 and run.t.shape[0] == run.q.shape[0]


def test_chunks_equal_the_one_shot_run_cartesian() -> None:
    # io_fbl's output torques are batched matrix algebra: equal to round-off.
    one = scenarios.run("4.3.3", duration=1.0)
    chunks = list(scenarios.build("4.3.3", duration=1.0).chunks(chunk_duration=0.13))
    for k, v in one.arrays().items():
        streamed = np.concatenate([c.arrays[k] for c in chunks])
        np.testing.assert_allclose(streamed, v, rtol=0, atol=1e-12, err_msg=k)


def test_metrics_of_a_known_step_response() -> None:
    """Second-order step: overshoot exp(-zeta pi / sqrt(1 - zeta^2)), 2 % settling band."""
    from ur5core.metrics import compute_metrics

    zeta, wn = 0.3, 5.0
    wd = wn * np.sqrt(1 - zeta**2)
    t = np.linspace(0.0, 10.0, 100001)
    s = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))
    step = np.array([0.0, 0.5, -0.25, 0.0, 1.0, 0.0])
    q = s[:, None] * step
    qd = np.tile(step, (t.size, 1))
    tau = np.ones((t.size, 6))
    arrays = {"t": t, "q": q, "qd": qd, "e": qd - q, "tau": tau,
              "p": np.zeros((t.size, 3)), "p_d": np.zeros((t.size, 3))}  # fmt: skip
    m = compute_metrics(arrays, family="regulation", q0=np.zeros(6), tau_max=np.full(6, 2.0))
    expected = 100 * np.exp(-zeta * np.pi / np.sqrt(1 - zeta**2))
    for j in (1, 2, 4):
        assert m.overshoot[j] == pytest.approx(expected, rel=1e-4)
    assert m.overshoot[0] is None and m.settling_time[3] is None
    # Settling: the last time the response is outside 1 +- 0.02.
    outside = np.nonzero(np.abs(s - 1) > 0.02)[0]
    assert m.settling_time[1] == pytest.approx(t[outside[-1] + 1])
    assert m.effort == pytest.approx(60.0, rel=1e-9) and m.peak_torque == (1.0,) * 6
    assert m.saturated is False
    assert m.final_error[1] == pytest.approx(abs(0.5 * (1 - s[-1])))


def test_ilc_run_against_an_independent_integration() -> None:
    """ILC restarts and resampling against scipy's DOP853 (non-stiff with motor inertia),
    integrated piecewise with the update u_hat_i = gamma Kp (qd - q_i) + u_hat_{i-1} by hand."""
    from scipy.integrate import solve_ivp

    plant = UR5Params(armature=[0.4, 0.4, 0.4, 0.1, 0.1, 0.1])
    arm = ur5core.UR5(plant)
    period = 0.5
    run = ur5core.simulate(
        arm, C.make("ilc_gravity", period=period), duration=1.5, output_rate=200.0
    )
    updates = [e for e in run.events if e.kind == "ilc_update"]
    assert [e.t for e in updates] == [0.5, 1.0]
    qd = np.array(C.describe("ilc_gravity").defaults()["qd"])
    u_hat, y, parts, taus, learnt = np.zeros(6), np.zeros(12), [], [], []
    for k in range(3):
        a, b = k * period, (k + 1) * period

        def f(_t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
            q, dq = x[:6], x[6:]
            return np.r_[dq, arm.forward_dynamics(q, dq, 900.0 * (qd - q) - 20.0 * dq + u)]

        sol = solve_ivp(
            f, (a, b), y, "DOP853", args=(u_hat,), rtol=1e-12, atol=1e-12, dense_output=True
        )
        sel = (run.t >= a - 1e-12) & ((run.t < b - 1e-12) | (k == 2))
        Y = sol.sol(run.t[sel]).T
        parts.append(Y[:, :6])
        taus.append(900.0 * (qd - Y[:, :6]) - 20.0 * Y[:, 6:] + u_hat)
        y = sol.y[:, -1]
        u_hat = u_hat + 900.0 * (qd - y[:6])
        learnt.append(u_hat)
    np.testing.assert_allclose(run.q, np.vstack(parts), rtol=0, atol=1e-6)
    # tau is right-continuous: at t = 0.5 s it already holds the learnt feedforward.
    np.testing.assert_allclose(run.tau, np.vstack(taus), rtol=0, atol=1e-3)
    for event, expected in zip(updates, learnt[:2], strict=True):
        np.testing.assert_allclose(event.data["u_hat"], expected, rtol=0, atol=1e-3)


@pytest.mark.parametrize("cid", ["ffw_pd", "ffw_variable_pd", "fbl_pd", "fbl_pid"])
def test_tracking_with_an_exact_model_is_exact(robot: ur5core.UR5, cid: str) -> None:
    """q(0) = qd(0) and M_hat = M, n_hat = n: every tracking law gives q(t) = qd(t)."""
    run = ur5core.simulate(robot, C.make(cid, move_duration=1.0), duration=1.5, output_rate=100.0)
    assert run.status == "completed"
    assert np.max(np.abs(run.qd[-1] - run.qd[0])) > 0.5  # it really moves
    assert np.max(np.abs(run.e)) < 1e-6


class _ScalarOnlyReference:
    """A user reference whose evaluate() takes one float at a time."""

    def evaluate(self, t):  # noqa: ANN001, ANN202
        s, c = np.sin(float(t)), np.cos(float(t))
        return np.full(6, 0.1 * s), np.full(6, 0.1 * c), np.full(6, -0.1 * s)


def test_scalar_only_reference_is_sampled_point_by_point(robot: ur5core.UR5) -> None:
    run = ur5core.simulate(
        robot, C.make("fbl_pd"), duration=1.0, output_rate=100.0, reference=_ScalarOnlyReference()
    )
    assert run.status == "completed"
    np.testing.assert_allclose(run.qd, 0.1 * np.sin(run.t)[:, None] * np.ones(6), atol=1e-15)
    np.testing.assert_allclose(run.dqd, 0.1 * np.cos(run.t)[:, None] * np.ones(6), atol=1e-15)
    # computed torque: e'' + Kd e' + Kp e = 0 from e(0) = 0, e'(0) = 0.1 decays
    assert np.max(np.abs(run.e[-10:])) < 1e-3


def _narrow_joint1(limit: float) -> UR5Params:
    """The default plant with joint 1's range narrowed to [-limit, limit] [rad]."""
    p = UR5Params()
    q_max, q_min = list(p.q_max), list(p.q_min)
    q_max[0], q_min[0] = limit, -limit
    return p.replace(q_max=q_max, q_min=q_min)


def test_joint_limit_event_at_the_crossing(robot: ur5core.UR5) -> None:
    """PD to q1 = 1 rad through a limit at 0.5 rad: one event, at the time the trajectory
    crosses 0.5 rad, found independently on a 10 kHz grid of a separate run."""
    plant = _narrow_joint1(0.5)
    qd = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    run = ur5core.simulate(robot, C.make("pd"), duration=1.0, reference=qd, plant=plant)
    limits = [e for e in run.events if e.kind == "joint_limit"]
    assert len(limits) == 1, run.events
    (event,) = limits
    assert event.data["joint"] == 1 and event.data["limit"] == "q_max"
    assert event.data["value"] == 0.5 and event.data["end_stop"] is False
    fine = ur5core.simulate(
        robot, C.make("pd"), duration=1.0, reference=qd, plant=plant, output_rate=10000.0
    )
    t_fine = fine.t[np.argmax(fine.q[:, 0] > 0.5)]
    assert abs(event.t - t_fine) < 1e-4
    assert run.q[-1, 0] > 0.9  # without the end stop the joint goes on through its limit
    kinds = [e["kind"] for e in json.loads(json.dumps(run.to_dict()["events"]))]
    assert kinds.count("joint_limit") == 1


def test_end_stop_holds_the_joint_near_its_limit(robot: ur5core.UR5) -> None:
    """With joint_limits the stiff, damped stop holds q1 near 0.5 rad. Energy bounds the
    penetration d: the stop's spring stores K d^2 / 2 <= KE at the contact + F d (F the PD's
    pull Kp (1 - 0.5), the damper only dissipates), and at rest K d = Kp (0.5 - d)."""
    from ur5core.simulation.closed_loop import END_STOP_STIFFNESS as K

    plant = _narrow_joint1(0.5)
    qd = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    pd = C.make("pd")
    run = ur5core.simulate(robot, pd, duration=1.5, reference=qd, plant=plant, joint_limits=True)
    assert run.status == "completed" and run.config["joint_limits"] is True
    (event,) = [e for e in run.events if e.kind == "joint_limit"]
    assert event.data["end_stop"] is True
    k = int(np.argmax(run.q[:, 0] > 0.5))
    ke = float(ur5core.dynamics.RigidBodyModel(plant).kinetic_energy(run.q[k], run.dq[k]))
    kp = float(pd.params.kp)
    F = kp * 0.5
    d_max = (F + np.sqrt(F**2 + 2 * K * ke)) / K
    assert 0.0 < run.q[:, 0].max() - 0.5 <= d_max * 1.01
    assert run.q[:, 0].max() - 0.5 < 0.02  # small, where the free joint reached 1 rad
    d_rest = kp * 0.5 / (K + kp)
    assert run.q[-1, 0] - 0.5 == pytest.approx(d_rest, rel=0.05)


class _KeepingReference:
    """A user reference that keeps (and may later change) the arrays it returns."""

    def __init__(self) -> None:
        self.kept: list[np.ndarray] = []

    def evaluate(self, t):  # noqa: ANN001, ANN202
        t = np.asarray(t, dtype=float)
        q = 0.1 * np.sin(t)[..., None] * np.ones(6)
        out = (q, np.zeros_like(q), np.zeros_like(q))
        self.kept.extend(out)
        return out


def test_the_run_does_not_share_the_references_arrays(robot: ur5core.UR5) -> None:
    ref = _KeepingReference()
    run = ur5core.simulate(robot, C.make("fbl_pd"), duration=0.5, output_rate=100.0, reference=ref)
    assert not any(np.shares_memory(run.qd, a) or np.shares_memory(run.dqd, a) for a in ref.kept)
    for a in ref.kept:
        a[...] = 7.0  # the user's arrays change afterwards; the run keeps what was sampled
    np.testing.assert_allclose(run.qd, 0.1 * np.sin(run.t)[:, None] * np.ones(6), atol=1e-15)
