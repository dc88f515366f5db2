"""The report's experiments (section 4): each controller on its scenario behaves as theory says.

Every scenario runs once per module. Predictions are computed independently of the
simulator, from the dynamics alone (equilibria solved with scipy's fsolve).
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from scipy.optimize import fsolve

import ur5core
from ur5core import controllers as C
from ur5core import scenarios
from ur5core.params import UR5Params

QD = np.array(C.describe("pd").defaults()["qd"])
KP = 300.0


@pytest.fixture(scope="module")
def runs() -> dict[str, ur5core.Run]:
    return {sid: scenarios.run(sid) for sid in scenarios.names()}


def _equilibrium(residual, q_start: np.ndarray) -> np.ndarray:
    q, info, ok, msg = fsolve(residual, q_start, full_output=True, xtol=1e-13)
    assert ok == 1, msg
    return q


def test_catalog() -> None:
    ids = scenarios.names()
    assert ids[0] == "4.1.1" and ids[-1] == "4.3.3" and "4.1.6b" in ids and len(ids) == 14
    for sid in ids:
        sc = scenarios.get(sid)
        assert sc.controller in C.names() and sc.report_says
        json.dumps(sc.to_dict())
    assert scenarios.get("4.1.6b").params["kp"] == 250.0
    with pytest.raises(ur5core.UnknownNameError):
        scenarios.get("4.9")
    with pytest.raises(ur5core.UR5Error):
        scenarios.run("4.1.1", params={"kp": -3.0})


def test_every_scenario_completes(runs: dict) -> None:
    for sid, run in runs.items():
        assert run.status == "completed", (sid, run.reason)
        assert run.t_end == scenarios.get(sid).duration
        assert np.all(np.isfinite(run.q)) and run.config["scenario"] == sid


def test_pd_leaves_the_gravity_offset(runs: dict, robot: ur5core.UR5) -> None:
    """4.1.1: at rest Kp (qd - q) = g(q); to first order qd - q = Kp^-1 g(qd)."""
    q_eq = _equilibrium(lambda q: KP * (QD - q) - robot.gravity(q), QD)
    run = runs["4.1.1"]
    np.testing.assert_allclose(run.q[-1], q_eq, atol=1e-6)
    assert np.max(np.abs(run.e[-1])) > 0.01
    # "Close to Kp^-1 g(qd)": within the size of the gradient correction alpha / Kp ~ 20 %;
    # linearized about qd (dg/dq by finite differences), (Kp I + dg/dq)^-1 g(qd) to 1 %.
    g = robot.gravity(QD)
    h = 1e-6
    G = np.column_stack(
        [(robot.gravity(QD + h * d) - robot.gravity(QD - h * d)) / (2 * h) for d in np.eye(6)]
    )
    scale = np.max(np.abs(g)) / KP
    np.testing.assert_allclose(run.e[-1], g / KP, atol=0.25 * scale)
    np.testing.assert_allclose(run.e[-1], np.linalg.solve(KP * np.eye(6) + G, g), atol=0.01 * scale)


@pytest.mark.parametrize("sid", ["4.1.2", "4.1.4"])
def test_gravity_compensation_converges(runs: dict, sid: str) -> None:
    assert runs[sid].metrics.max_final_error < 1e-4


def test_inexact_gravity_leaves_the_predicted_offset(runs: dict, robot: ur5core.UR5) -> None:
    """4.1.3: Kp (qd - q) = (1 - s) g(q) with s = 0.9."""
    q_eq = _equilibrium(lambda q: KP * (QD - q) - 0.1 * robot.gravity(q), QD)
    run = runs["4.1.3"]
    np.testing.assert_allclose(run.q[-1], q_eq, atol=1e-6)
    offset = np.max(np.abs(run.e[-1]))
    assert 1e-4 < offset < np.max(np.abs(runs["4.1.1"].e[-1]))


def test_pid_removes_the_offset_over_time(runs: dict) -> None:
    run = runs["4.1.5"]
    err = np.max(np.abs(run.e), axis=1)
    k = [int(t * 1000) for t in (2.5, 5.0, 7.5, 10.0)]
    assert err[k[0]] > err[k[1]] > err[k[2]] > err[k[3]]
    assert err[-1] < 0.2 * runs["4.1.1"].metrics.max_final_error
    longer = scenarios.run("4.1.5", duration=40.0, output_rate=50.0)
    assert longer.metrics.max_final_error < 1e-4


@pytest.mark.parametrize("sid", ["4.1.6", "4.1.6b"])
def test_ilc_converges(runs: dict, sid: str) -> None:
    """De Luca-Panzieri: the iteration errors shrink to zero; Kp = 250 also meets the bound."""
    run = runs[sid]
    kp = scenarios.get(sid).params["kp"]
    bound = run.info["ilc_bound"]
    assert bound["satisfied"] and bound["kp_min"] < 250.0 < kp + 1  # the report said ~280
    updates = [e for e in run.events if e.kind == "ilc_update"]
    errors = [e.data["error_norm"] for e in updates]
    assert len(errors) == 7 and [e.t for e in updates] == [2.5 * i for i in range(1, 8)]
    assert all(b < a for a, b in zip(errors[:4], errors[1:5], strict=True))
    # From the second iteration on (each starting near a steady state) the proof's
    # contraction ratio alpha / (gamma Kp - alpha) bounds the measured one.
    ratios = [b / a for a, b in zip(errors[1:4], errors[2:5], strict=True)]
    assert max(ratios) <= bound["contraction"] * 1.05
    assert run.metrics.max_final_error < 1e-6


def test_fbl_keeps_an_offset_that_pid_removes(runs: dict, robot: ur5core.UR5) -> None:
    """4.2.3: with g_hat != g the rest point solves Kp e = M_hat(q)^-1 (g(q) - g_hat(q))."""
    model = ur5core.UR5(UR5Params().scaled(mass=0.9, inertia=0.9))

    def residual(q: np.ndarray) -> np.ndarray:
        return KP * (QD - q) - np.linalg.solve(
            model.mass_matrix(q), robot.gravity(q) - model.gravity(q)
        )

    q_eq = _equilibrium(residual, QD)
    pd, pid = runs["4.2.3"], runs["4.2.4"]
    np.testing.assert_allclose(pd.q[-1], q_eq, atol=1e-5)
    assert pd.metrics.max_final_error > 1e-3
    assert pid.metrics.max_final_error < 1e-6


def test_tracking_ranking(runs: dict) -> None:
    rel = {
        sid: runs[sid].metrics.relative_rms_error for sid in ("4.2.1", "4.2.2", "4.2.3", "4.2.4")
    }
    # "Follows the trajectory almost instantly": about 0.5 % relative RMS error.
    assert rel["4.2.1"] < 0.01
    # The integral removes the offset of the model error: the best of the four.
    assert rel["4.2.4"] == min(rel.values())
    assert rel["4.2.4"] < rel["4.2.3"]
    # With the report's numbers the variable PD (1/s^2 gains times M_hat(qd)) is softer than
    # the torque-unit PD on the light wrist, so it does NOT beat 4.2.1 ...
    assert rel["4.2.2"] > rel["4.2.1"]
    # ... but with the same bandwidth on every joint (Kp = 2500, Kd = 100) it does, as the
    # report says ("even better in transitions").
    stiff = scenarios.run("4.2.2", params={"kp": 2500.0, "kd": 100.0})
    assert stiff.metrics.relative_rms_error < rel["4.2.1"]


@pytest.mark.parametrize("sid", ["4.3.1", "4.3.2", "4.3.3"])
def test_cartesian_reach_the_target(runs: dict, sid: str) -> None:
    run = runs[sid]
    np.testing.assert_allclose(run.p_d[-1], [0.1, 0.2, 0.3])
    assert run.metrics.task_final_error < 1e-3
    assert np.isnan(run.e).all()


def test_io_fbl_runs_its_whole_duration(runs: dict, robot: ur5core.UR5) -> None:
    run = runs["4.3.3"]
    assert run.status == "completed" and run.t[-1] == pytest.approx(5.0)
    assert run.t.shape[0] == 5001
    # Orientation held at the start's.
    R0, R = robot.fk(run.q[0])[:3, :3], robot.fk(run.q[-1])[:3, :3]
    np.testing.assert_allclose(R, R0, atol=1e-6)


def test_io_fbl_follows_the_linear_pose_dynamics(runs: dict) -> None:
    """Exact model: x'' + Kd x' + Kp x = 0, critically damped (w = 10 1/s) from rest."""
    run = runs["4.3.3"]
    e_p, t = run.extras["e_p"], run.t
    w = 10.0
    predicted = e_p[0][None, :] * ((1 + w * t) * np.exp(-w * t))[:, None]
    np.testing.assert_allclose(e_p, predicted, atol=1e-6)


def test_pd_gravity_dissipates_its_lyapunov_energy(runs: dict, robot: ur5core.UR5) -> None:
    """V = dq'M dq / 2 + Kp |qd - q|^2 / 2 decreases at the rate Kd |dq|^2 (Takegaki-Arimoto)."""
    run = runs["4.1.2"]
    # From 0.1 s on (the wrist's 7 us transient at t = 0 is far below the 1 ms output grid).
    sl = slice(100, 3001)
    q, dq, t = run.q[sl], run.dq[sl], run.t[sl]
    kin = robot.kinetic_energy(q, dq)
    V = kin + 0.5 * KP * np.sum((QD - q) ** 2, axis=1)
    assert np.all(np.diff(V) <= 1e-9 * V[0])
    dissipated = np.trapezoid(20.0 * np.sum(dq * dq, axis=1), t)
    assert V[0] - V[-1] == pytest.approx(dissipated, rel=2e-3)


@pytest.mark.parametrize(
    "spec",
    [
        "heavy",
        {"scaled": 3},
        {"scaled": {"mass": "a"}},
        {"scaled": {"foo": 1.0}},
        {"payload": 2.0},
        {"payload": {}},
        {"payload": {"mass": 1.0, "x": 2.0}},
        {"armature": "a"},
        {"armature": [1.0, 2.0]},
        {"gravity": 0.0},
    ],
)
def test_bad_params_spec_raises(spec) -> None:  # noqa: ANN001
    with pytest.raises(ur5core.UR5Error):
        scenarios.apply_params_spec(UR5Params(), spec)


def test_params_spec_applies_in_order() -> None:
    spec = {"scaled": {"mass": 0.9}, "payload": {"mass": 1.0}, "armature": 0.2}
    p = scenarios.apply_params_spec(UR5Params(), spec)
    nominal = UR5Params()
    np.testing.assert_allclose(p.masses[:5], 0.9 * nominal.masses[:5])
    assert p.masses[5] == pytest.approx(0.9 * nominal.masses[5] + 1.0)
    np.testing.assert_allclose(p.armature, 0.2)


@pytest.mark.parametrize(
    "overrides", [{"max_sped": 1.0}, {"robot": "ur5"}, {"params": 3}, {"label": {}}]
)
def test_bad_scenario_overrides_raise(overrides: dict) -> None:
    with pytest.raises(ur5core.UR5Error):
        scenarios.build("4.1.1", **overrides)


def test_a_scenario_plant_spec_changes_the_robot_given(monkeypatch: pytest.MonkeyPatch) -> None:
    """A scenario's ``plant`` spec is how the simulated arm differs from the robot it runs on
    (``build``): applied to that robot's parameters, here a 2 kg payload, not to the nominal."""
    sc = dataclasses.replace(scenarios.get("4.1.1"), plant={"armature": 0.25})
    monkeypatch.setitem(scenarios._SCENARIOS, "4.1.1", sc)
    loaded = UR5Params().with_payload(2.0)
    sim = scenarios.build("4.1.1", robot=ur5core.UR5(loaded))
    np.testing.assert_array_equal(sim.plant.armature, np.full(6, 0.25))
    np.testing.assert_array_equal(sim.plant.masses, loaded.masses)
    assert sim.plant.masses[5] == UR5Params().masses[5] + 2.0
