"""``method="odeint"`` (the default): one ODEPACK call per span, against the solvers stepped
from Python (scipy's BDF: other code, another method) and against what the run must report
(events, divergence, cancel, the step budget)."""

from __future__ import annotations

import re

import numpy as np
import pytest

import ur5core
from ur5core import controllers as C
from ur5core import scenarios
from ur5core.collision import Environment
from ur5core.simulation import RunStatus, Simulation, span
from ur5core.simulation.integrator import SPAN


@pytest.mark.parametrize("sid", ["4.1.3", "4.1.5", "4.2.1", "4.2.4", "4.3.1", "4.3.3"])
def test_odeint_states_agree_with_bdf(sid: str) -> None:
    """Both within their tolerances of the true solution: within 1e-6 rad of each other."""
    duration = min(scenarios.get(sid).duration, 4.0)
    run = scenarios.run(sid, duration=duration)
    ref = scenarios.run(sid, duration=duration, method="BDF")
    assert run.info["solver"] == "odeint" and ref.info["solver"] == "BDF"
    assert run.status == ref.status == "completed"
    np.testing.assert_array_equal(run.t, ref.t)
    assert np.max(np.abs(run.q - ref.q)) < 1e-6
    assert np.max(np.abs(run.dq - ref.dq)) < 1e-4


def test_the_public_odeint_path_gives_the_same_states(monkeypatch) -> None:
    """Without scipy's private routine the public ``odeint`` (the same ODEPACK) is used."""
    fast = scenarios.run("4.1.2", duration=1.0)
    monkeypatch.setattr(span, "_odeint_c", None)
    public = scenarios.run("4.1.2", duration=1.0)
    np.testing.assert_array_equal(public.q, fast.q)
    assert public.info["steps"] == fast.info["steps"]


def test_a_long_run_streams_every_span_and_equals_the_one_shot_run(robot) -> None:
    opts = {"duration": 2.5 * SPAN, "output_rate": 20.0}
    sim = Simulation(robot, C.make("pd_gravity"), **opts)
    chunks = list(sim.chunks(chunk_duration=0.5))
    assert [c.t for c in chunks] == [SPAN, 2 * SPAN, 2.5 * SPAN]
    one = ur5core.simulate(robot, C.make("pd_gravity"), **opts)
    np.testing.assert_array_equal(np.concatenate([c.arrays["q"] for c in chunks]), one.q)
    np.testing.assert_array_equal(one.t, np.arange(501) / 20.0)
    # the restarts at 10 s and 20 s: still the BDF run's states
    ref = ur5core.simulate(robot, C.make("pd_gravity"), method="BDF", **opts)
    assert np.max(np.abs(one.q - ref.q)) < 1e-6


def test_cancel_inside_a_span_stops_the_solver_at_once(robot) -> None:
    """A cancel request set while odeint runs stops it at its next right-hand side."""
    sim = Simulation(robot, C.make("pd_gravity"), duration=5.0)
    law = sim.controller
    torque, calls = law.torque, {"after": 0}

    def cancelling(t, q, dq, z):
        if sim._cancel.is_set():
            calls["after"] += 1
        elif t > 1.0:
            sim.cancel()
        return torque(t, q, dq, z)

    law.torque = cancelling  # type: ignore[method-assign]
    run = sim.result()
    assert run.status is RunStatus.CANCELLED and "cancelled at t = 0 s" in run.reason
    assert calls["after"] == 1  # the call that set it: no dynamics evaluated after
    assert run.t.shape[0] == run.tau.shape[0] == 1  # the span's samples are dropped


@pytest.mark.parametrize("method", ["odeint", "BDF"])
def test_max_speed_gives_the_same_divergence_with_either_solver(robot, method: str) -> None:
    """ffw_pd's quintic peaks at 15/8 |qf| / T: a limit at half of it is crossed on the way
    up. The run stops there with its reason, whichever solver; odeint checks the 1 ms
    samples too, so its run ends at the last sample before the crossing."""
    free = ur5core.simulate(robot, C.make("ffw_pd"), duration=5.0, method="BDF")
    speed = np.max(np.abs(free.dq), axis=1)
    limit = 0.5 * speed.max()
    t_cross = float(free.t[np.argmax(speed > limit)])
    run = ur5core.simulate(robot, C.make("ffw_pd"), duration=5.0, max_speed=limit, method=method)
    assert run.status is RunStatus.DIVERGED and f"(> {limit:g})" in run.reason
    t_beyond = float(re.search(r"at t = ([0-9.e+-]+) s", run.reason).group(1))
    assert run.t_end < t_cross <= t_beyond + 1e-3
    if method == "odeint":
        assert run.t_end >= t_cross - 1e-3 and t_beyond <= t_cross + 0.1
    assert np.max(np.abs(run.dq)) <= limit
    n = run.t.shape[0]
    assert np.max(np.abs(run.q - free.q[:n])) < 1e-6  # the same states up to there


def test_a_runaway_is_stopped_inside_the_span(robot) -> None:
    """The unstable PID (Ki far above Kp Kd / M) blows up within the span: the right-hand
    side's check stops the call, and the samples before it are kept and within the limit."""
    run = ur5core.simulate(robot, C.make("pid", ki=1e5), duration=10.0)
    ref = ur5core.simulate(robot, C.make("pid", ki=1e5), duration=10.0, method="BDF")
    assert run.status is RunStatus.DIVERGED and "rad/s (> 100)" in run.reason
    assert run.info["steps"] < 5000
    assert np.all(np.isfinite(run.q)) and np.max(np.abs(run.dq)) <= 100.0
    assert abs(run.t_end - ref.t_end) < 2e-3
    n = min(run.t.shape[0], ref.t.shape[0])
    assert n > 10 and np.max(np.abs(run.q[:n] - ref.q[:n])) < 1e-5


def test_the_step_budget_ends_the_run_where_it_runs_out(robot) -> None:
    full = ur5core.simulate(robot, C.make("pd"), duration=1.0)
    budget = full.info["steps"] // 2
    run = ur5core.simulate(robot, C.make("pd"), duration=1.0, max_steps=budget)
    assert run.status is RunStatus.DIVERGED
    assert f"step budget of {budget} solver steps exhausted at t = " in run.reason
    assert budget <= run.info["steps"] <= budget + 500  # at most one output interval's more
    n = run.t.shape[0]
    assert 0 < run.t_end < 1.0 and n > 1
    np.testing.assert_array_equal(run.q, full.q[:n])  # the same steps up to there


def test_events_of_an_odeint_run_equal_the_bdf_run() -> None:
    """The contact, joint-limit and ILC events come from the samples: same times."""
    env = Environment(floor_z=-0.3)
    kinds = ("contact", "joint_limit", "ilc_update")
    runs = [
        scenarios.run("4.1.6", duration=6.0, output_rate=200.0, environment=env, method=m)
        for m in ("odeint", "BDF")
    ]
    events = [[(e.kind, e.t) for e in r.events if e.kind in kinds] for r in runs]
    assert ("contact" in {k for k, _ in events[0]}) and len(events[0]) >= 3
    assert [k for k, _ in events[0]] == [k for k, _ in events[1]]
    np.testing.assert_allclose([t for _, t in events[0]], [t for _, t in events[1]], atol=1e-9)


def test_a_joint_limit_event_with_odeint(robot) -> None:
    """A set-point beyond joint 1's range: the event at the crossing, as with BDF."""
    plant = ur5core.UR5Params(q_min=[-1.0] * 6, q_max=[1.0] * 6)
    qd = np.array([1.5, 0.0, 0.0, 0.0, 0.0, 0.0])
    kw = {"duration": 1.0, "reference": qd, "plant": plant}
    runs = [
        ur5core.simulate(robot, C.make("pd_gravity"), method=m, **kw) for m in ("odeint", "BDF")
    ]
    hits = [[e for e in r.events if e.kind == "joint_limit"] for r in runs]
    assert len(hits[0]) == len(hits[1]) == 1
    assert hits[0][0].data["joint"] == 1 and hits[0][0].data["limit"] == "q_max"
    assert hits[0][0].t == pytest.approx(hits[1][0].t, abs=1e-6)
