"""DESIGN.md's ur5core contract, call by call, on one configuration and on a (2, 3) batch.

Every batched call must equal the same call made element by element (broadcasting over
leading axes is the contract; the values themselves are checked against Pinocchio, finite
differences and round trips in the per-module tests). Results are frozen; bad input raises a
``UR5Error``.
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

import ur5core

BATCH = (2, 3)


@pytest.fixture(scope="module")
def states() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(20261213)
    q = rng.uniform(-np.pi, np.pi, (*BATCH, 6))
    return q, rng.normal(size=q.shape), rng.normal(size=q.shape)


def _elementwise(fn, *batched: np.ndarray) -> np.ndarray:
    """``fn`` called on each element of the (2, 3) batch, stacked back to the batch shape."""
    rows = [fn(*(a[i, j] for a in batched)) for i, j in itertools.product(*map(range, BATCH))]
    return np.asarray(rows).reshape(*BATCH, *np.shape(rows[0]))


@pytest.mark.parametrize(
    ("method", "n_args", "tail"),
    [
        ("fk", 1, (4, 4)),
        ("frames", 1, (7, 4, 4)),
        ("jacobian", 1, (6, 6)),
        ("branch", 1, ()),
        ("mass_matrix", 1, (6, 6)),
        ("coriolis", 2, (6, 6)),
        ("gravity", 1, (6,)),
        ("inverse_dynamics", 3, (6,)),
        ("forward_dynamics", 3, (6,)),
        ("regressor", 3, (6, 60)),
    ],
)
def test_array_calls_broadcast_over_leading_axes(robot, states, method, n_args, tail) -> None:
    fn = getattr(robot, method)
    args = states[:n_args]
    batched = np.asarray(fn(*args))
    assert batched.shape == (*BATCH, *tail)
    np.testing.assert_allclose(batched, _elementwise(fn, *args), rtol=1e-12, atol=1e-12)
    assert np.asarray(fn(*(a[0, 0] for a in args))).shape == tail


def test_dynamics_broadcast_one_configuration_against_a_batch(robot, states) -> None:
    q, dq, ddq = states
    tau = robot.inverse_dynamics(q[0, 0], dq, ddq)
    assert tau.shape == (*BATCH, 6)
    np.testing.assert_allclose(
        tau, robot.inverse_dynamics(np.broadcast_to(q[0, 0], q.shape), dq, ddq)
    )


def test_ik_branches_and_nearest_broadcast(robot, states) -> None:
    q = states[0]
    T = robot.fk(q)
    sol = robot.ik(T, q6_ref=0.0)
    assert sol.q.shape == (*BATCH, 8, 6) and sol.valid.shape == (*BATCH, 8)
    assert sol.valid.dtype == bool
    np.testing.assert_array_equal(np.isnan(sol.q).any(axis=-1), ~sol.valid)
    one = [robot.ik(T[i, j], q6_ref=0.0) for i, j in itertools.product(*map(range, BATCH))]
    np.testing.assert_allclose(sol.q.reshape(-1, 8, 6), [s.q for s in one], atol=1e-12)
    # ik(T).q[..., k, :] is branch k, and reproduces T
    k = np.broadcast_to(np.arange(8), sol.valid.shape)
    np.testing.assert_array_equal(
        robot.branch(np.where(sol.valid[..., None], sol.q, 0.0))[sol.valid], k[sol.valid]
    )
    np.testing.assert_allclose(
        robot.fk(sol.q[sol.valid]), np.repeat(T[..., None, :, :], 8, -3)[sol.valid], atol=1e-9
    )
    near = robot.ik_nearest(T, q)
    assert near.shape == (*BATCH, 6)
    np.testing.assert_allclose(near, q, atol=1e-9)  # q itself is a solution within the limits


def test_singularity_fields_broadcast(robot, states) -> None:
    q = states[0]
    s = robot.singularity(q)
    for name in ("det", "shoulder", "elbow", "wrist", "manipulability", "condition", "near"):
        value = np.asarray(getattr(s, name))
        assert value.shape == BATCH, name
        single = [
            np.asarray(getattr(robot.singularity(q[i, j]), name))
            for i, j in itertools.product(*map(range, BATCH))
        ]
        np.testing.assert_allclose(
            value.reshape(-1), np.asarray(single, dtype=value.dtype), rtol=1e-12
        )
    np.testing.assert_allclose(s.det, np.linalg.det(robot.jacobian(q)), rtol=1e-9, atol=1e-12)


def test_parameters_and_base_parameters(robot, states) -> None:
    pi = robot.parameter_vector()
    assert pi.shape == (60,)
    q, dq, ddq = states
    np.testing.assert_allclose(
        robot.regressor(q, dq, ddq) @ pi, robot.inverse_dynamics(q, dq, ddq), atol=1e-9
    )
    base = robot.base_parameters()
    assert np.shape(base.values) == (36,) and len(base.names) == 36


def test_controllers_simulate_and_scenarios(robot) -> None:
    names = ur5core.controllers.names()
    assert len(names) == 15 and len(set(names)) == 15  # the report's 13 and two adaptive
    controller = ur5core.controllers.make("pd_gravity", kp=300.0, kd=20.0)
    run = ur5core.simulate(robot, controller, duration=10.0)
    assert run.status == "completed" and isinstance(run.status, str)
    assert isinstance(run.status, ur5core.RunStatus)
    assert {s.value for s in ur5core.RunStatus} >= {"completed", "diverged", "cancelled"}
    n = run.t.shape[0]
    assert run.t.shape == (n,) and run.q.shape == run.dq.shape == run.tau.shape == (n, 6)
    np.testing.assert_allclose(np.diff(run.t), run.t[1] - run.t[0], rtol=1e-9)  # uniform grid
    assert run.t[0] == 0.0 and run.t[-1] == pytest.approx(10.0)
    assert dataclasses.is_dataclass(run.metrics)
    # exact gravity compensation converges (the report's 4.1.2)
    assert run.metrics.max_final_error < 1e-4
    preset = ur5core.scenarios.run("4.1.2")
    assert preset.status == "completed" and preset.q.shape == (preset.t.shape[0], 6)


def test_results_are_frozen(robot, states) -> None:
    q = states[0]
    run = ur5core.scenarios.run("4.1.1")
    results = [
        robot.ik(robot.fk(q)),
        robot.singularity(q),
        robot.base_parameters(),
        run,
        run.metrics,
        ur5core.controllers.describe("pd"),
    ]
    for result in results:
        name = (
            dataclasses.fields(result)[0].name
            if dataclasses.is_dataclass(result)
            else result._fields[0]
        )
        with pytest.raises(AttributeError):  # FrozenInstanceError is an AttributeError
            setattr(result, name, None)


@pytest.mark.parametrize("params", ["ur5", 3.0, {"masses": [1.0] * 6}])
def test_ur5_rejects_what_is_not_a_description(params) -> None:
    with pytest.raises(ur5core.UR5Error, match="UR5Params"):
        ur5core.UR5(params)


def test_the_package_loads_its_submodules_lazily_and_refuses_other_names() -> None:
    """``ur5core.<submodule>`` is the submodule, loaded on first use (the package's module
    ``__getattr__``, called here directly: the submodules are already loaded); any other
    name is an AttributeError, as for any module, so ``getattr(..., default)`` works."""
    import importlib

    for name in ("metrics", "scenarios", "simulation", "controllers"):
        assert ur5core.__getattr__(name) is importlib.import_module(f"ur5core.{name}")
    with pytest.raises(AttributeError, match="module 'ur5core' has no attribute 'no_such_name'"):
        ur5core.__getattr__("no_such_name")
    assert getattr(ur5core, "no_such_name", None) is None
