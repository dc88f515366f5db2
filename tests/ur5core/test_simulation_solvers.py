"""The trimmed solvers and the batched inverse dynamics of the simulator's fast path, against
their references: scipy's public solver path (bitwise) and Pinocchio's RNEA (to rounding)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import BDF, LSODA

from ur5core import scenarios
from ur5core.batch_rnea import BatchRNEA
from ur5core.dynamics import RigidBodyModel
from ur5core.errors import InvalidParameterError
from ur5core.params import UR5Params
from ur5core.simulation.closed_loop import ClosedLoop
from ur5core.simulation.solvers import dense_states, make_solver


def _loop(scenario: str) -> tuple[ClosedLoop, np.ndarray]:
    sim = scenarios.build(scenario)
    loop = ClosedLoop(sim.plant, sim.controller, torque_limits=False, sampled=False)
    return loop, loop.initial_state(sim.q0, sim.dq0)


@pytest.mark.parametrize(("scenario", "cls"), [("4.2.3", BDF), ("4.1.5", LSODA), ("4.2.4", BDF)])
def test_trimmed_solver_steps_as_scipy_does(scenario: str, cls: type) -> None:
    """Same steps, same states and the same dense output, bit for bit, as scipy's own path."""
    loop, y0 = _loop(scenario)
    atol = np.full(loop.size, 1e-9)
    atol[6:12] *= 100
    ours = make_solver(cls, loop.derivative, 0.0, y0, 1.0, 5e-8, atol, loop.jacobian)
    ref = cls(loop.derivative, 0.0, y0, 1.0, rtol=5e-8, atol=atol, jac=loop.jacobian)
    steps = 0
    while ref.status == "running":
        assert ref.step() is None and ours.step() is None
        steps += 1
        assert ours.t == ref.t
        np.testing.assert_array_equal(ours.y, ref.y)
        t = np.linspace(ref.t_old, ref.t, 4)
        np.testing.assert_array_equal(dense_states(ours, t), np.asarray(ref.dense_output()(t)).T)
    assert ours.status == "finished" and steps > 20


def _outcome(solver: object) -> tuple[str, ...]:
    """How stepping ends: the exception, or the final status, message and state."""
    try:
        while solver.status == "running":  # type: ignore[attr-defined]
            message = solver.step()  # type: ignore[attr-defined]
    except ValueError as exc:
        return ("ValueError", str(exc))
    return (solver.status, str(message), repr(solver.y.tolist()))  # type: ignore[attr-defined]


def test_trimmed_bdf_fails_as_scipy_on_a_non_finite_rhs() -> None:
    """A right-hand side that turns NaN ends the integration exactly as in scipy's path."""
    loop, y0 = _loop("4.2.3")

    def bad(t: float, y: np.ndarray) -> np.ndarray:
        out = loop.derivative(t, y)
        if t > 0.01:
            out[7] = np.nan
        return out

    ours = _outcome(make_solver(BDF, bad, 0.0, y0, 1.0, 5e-8, np.full(12, 1e-9), loop.jacobian))
    ref = _outcome(BDF(bad, 0.0, y0, 1.0, rtol=5e-8, atol=1e-9, jac=loop.jacobian))
    assert ours == ref
    assert ref[0] != "finished"


@pytest.mark.parametrize(
    "params",
    [
        UR5Params(),
        UR5Params().with_payload(2.5).replace(armature=np.linspace(0.1, 0.6, 6)),
        UR5Params().scaled(mass=1.3, inertia=0.7),
    ],
)
def test_batch_rnea_matches_pinocchio(rng, params: UR5Params) -> None:
    """tau (N, 6) and g(q) of the numpy recursion against Pinocchio's, row by row."""
    dyn = RigidBodyModel(params)
    batch = BatchRNEA(dyn.model)
    q, dq, ddq = (rng.uniform(-4.0, 4.0, (50, 6)) for _ in range(3))
    ref = np.array([pin.rnea(dyn.model, dyn.data, *row) for row in zip(q, dq, ddq, strict=True)])
    np.testing.assert_allclose(batch.rnea(q, dq, ddq), ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    g = np.array([pin.computeGeneralizedGravity(dyn.model, dyn.data, row) for row in q])
    np.testing.assert_allclose(batch.rnea(q), g, rtol=0, atol=1e-12 * np.abs(g).max())
    # views of a wider state array (the simulator's grid) give the same
    y = np.hstack([q, dq, ddq])
    np.testing.assert_array_equal(
        batch.rnea(y[:, :6], y[:, 6:12], y[:, 12:]), batch.rnea(q, dq, ddq)
    )


def test_batch_rnea_refuses_other_joints() -> None:
    model = pin.buildSampleModelHumanoidRandom()
    with pytest.raises(InvalidParameterError, match="revolute-z"):
        BatchRNEA(model)


@pytest.mark.parametrize("scenario", ["4.1.2", "4.2.1", "4.2.2", "4.2.3", "4.3.1", "4.3.3"])
def test_grid_torque_is_the_law_sample_by_sample(scenario: str) -> None:
    """The batched law on the output grid (the run's tau) equals its per-sample evaluation."""
    sim = scenarios.build(scenario, duration=1.0)
    run = sim.result()
    ctrl = sim.controller
    z = np.zeros((run.t.size, 0))
    rows = range(0, run.t.size, 37)
    single = np.array([ctrl.torque(float(run.t[k]), run.q[k], run.dq[k], z[k]) for k in rows])
    np.testing.assert_allclose(run.tau[::37], single, rtol=0, atol=1e-11 * np.abs(single).max())
