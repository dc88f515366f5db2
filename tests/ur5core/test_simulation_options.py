"""The simulator's arguments: SimOptions, keyword and options forms, bad input."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import ur5core
from ur5core import controllers as C
from ur5core.simulation import SimOptions, Simulation


@pytest.mark.parametrize(
    "kwargs",
    [
        {"duration": -1.0},
        {"duration": 1e6},
        {"q0": [0.0] * 5},
        {"q0": [np.nan] * 6},
        {"output_rate": 0.0},
        {"control_rate": -5.0},
        {"plant": "heavy"},
        {"method": "RK4"},
        {"reference": [0.1, 0.2]},
    ],
)
def test_bad_arguments_raise(robot: ur5core.UR5, kwargs: dict) -> None:
    with pytest.raises(ur5core.UR5Error):
        ur5core.simulate(robot, C.make("pd"), **kwargs)


BAD_SIM_ARGS = [
    {"method": ["BDF"]},
    {"torque_limits": np.zeros((4, 4))},
    {"torque_limits": "yes"},
    {"max_sped": 10.0},
    {"q0": [7.0, 0, 0, 0, 0, 0]},
    {"q0": [1e300] * 6},
    {"dq0": [1e3] * 6},
    {"label": "x"},
    {"duration": 10**400},  # an int too large for a float
    {"duration": 3600.0, "control_rate": 1e5},  # 3.6e8 solver restarts: refused up front
]


@pytest.mark.parametrize("kwargs", BAD_SIM_ARGS)
def test_more_bad_arguments_raise(robot: ur5core.UR5, kwargs: dict) -> None:
    with pytest.raises(ur5core.UR5Error):
        ur5core.simulate(robot, C.make("pd"), **{"duration": 0.01, **kwargs})


class _BadTrajectory:
    def evaluate(self, t):  # noqa: ANN001, ANN202
        return np.zeros(3), np.zeros(3), np.zeros(3)


@pytest.mark.parametrize(
    ("cid", "reference"),
    [
        ("pd", [1e300] * 6),
        ("pd", [0.0, 0.0, 0.0, 0.0, 0.0, 10.0]),
        ("ffw_pd", [0.0, 0.0, 0.0, 0.0, 0.0, 10.0]),
        ("ffw_pd", _BadTrajectory()),
        ("io_fbl", [1e300] * 3),
        ("io_fbl", np.diag([2.0, 2.0, 2.0, 1.0])),  # not a rotation
        ("io_fbl", C.CartesianTarget(np.array([0.1, 0.2]))),
        ("io_fbl", C.CartesianTarget(np.array([0.1, 0.2, 0.3]), np.zeros((2, 2)))),
    ],
)
def test_bad_references_raise(robot: ur5core.UR5, cid: str, reference) -> None:  # noqa: ANN001
    with pytest.raises(ur5core.UR5Error):
        ur5core.simulate(robot, C.make(cid), duration=0.01, reference=reference)


def test_options_and_keywords_are_one_interface(robot: ur5core.UR5) -> None:
    """simulate(..., SimOptions(...)), keywords, and options changed by keywords agree."""
    opts = SimOptions(duration=0.3, output_rate=200.0, q0=[0.1] * 6)
    by_keywords = ur5core.simulate(
        robot, C.make("pd_gravity"), duration=0.3, output_rate=200.0, q0=[0.1] * 6
    )
    by_options = ur5core.simulate(robot, C.make("pd_gravity"), opts)
    for k, v in by_keywords.arrays().items():
        np.testing.assert_array_equal(by_options.arrays()[k], v, err_msg=k)
    changed = ur5core.simulate(robot, C.make("pd_gravity"), opts, duration=0.1)
    assert changed.t_end == 0.1 and changed.t.shape == (21,)
    np.testing.assert_allclose(changed.q, by_options.q[:21], rtol=0, atol=1e-6)  # solver noise
    assert opts.duration == 0.3  # the options value itself is unchanged
    sim = Simulation(robot, C.make("pd"), options=opts, label={"tag": 1})
    assert sim.duration == 0.3 and sim.output_rate == 200.0
    assert sim.result().config["tag"] == 1


def test_options_are_frozen_and_normalised() -> None:
    q0 = np.array([0.1, 0.2, 0.3, 0.0, 0.0, 0.0])
    opts = SimOptions(q0=q0, duration=1, torque_limits=np.bool_(True))
    q0[0] = 9.0  # the caller's array is not the options' state
    assert opts.q0 == (0.1, 0.2, 0.3, 0.0, 0.0, 0.0)
    assert opts.duration == 1.0 and opts.torque_limits is True
    with pytest.raises(dataclasses.FrozenInstanceError):
        opts.duration = 2.0  # type: ignore[misc]


def test_step_budget_grows_with_the_run() -> None:
    assert SimOptions(duration=10.0).step_budget() == 50_000 + 5000 * 10
    assert SimOptions(duration=1.0, control_rate=1000.0).step_budget() == 50_000 + 25_000
    assert SimOptions(max_steps=7).step_budget() == 7


@pytest.mark.parametrize(
    ("bad", "message"),
    [
        ({"plant": "heavy"}, "plant must be a UR5Params, got str"),
        ({"duration": -1.0}, r"duration must lie in \(0, "),
        ({"output_rate": 0.0}, r"output_rate must lie in \(0, "),
        ({"torque_limits": 1}, "torque_limits must be a boolean, got int"),
        ({"joint_limits": "yes"}, "joint_limits must be a boolean, got str"),
        ({"rtol": 2.0}, r"rtol must lie in \(0, 1\], got 2.0"),
        ({"atol": 0.0}, r"atol must lie in \(0, 1\], got 0.0"),
        ({"max_speed": -1.0}, r"max_speed must lie in \(0, 1e\+06\]"),
        ({"max_torque": np.inf}, r"max_torque must lie in \(0, 1e\+12\]"),
        ({"max_steps": 0}, r"max_steps must lie in \(0, 1e\+10\]"),
        ({"method": "RK4"}, "method must be 'auto' or one of"),
        ({"label": "x"}, "label must be a dict, got str"),
        (
            {"environment": "floor"},
            r"environment must be an ur5core\.collision\.Environment or None, got str",
        ),
    ],
)
def test_each_bad_option_names_itself(bad: dict, message: str) -> None:
    with pytest.raises(ur5core.InvalidParameterError, match=message):
        SimOptions(**bad)


def test_unknown_option_lists_the_available_ones(robot: ur5core.UR5) -> None:
    with pytest.raises(ur5core.InvalidParameterError, match=r"\['max_sped'\].*'max_speed'"):
        ur5core.simulate(robot, C.make("pd"), max_sped=10.0)
    with pytest.raises(ur5core.InvalidParameterError, match="unknown simulate option"):
        Simulation(robot, C.make("pd"), durration=1.0)
    with pytest.raises(ur5core.InvalidParameterError, match="options must be a SimOptions"):
        ur5core.simulate(robot, C.make("pd"), {"duration": 1.0})  # type: ignore[arg-type]


def test_a_simulation_reads_its_options(robot: ur5core.UR5) -> None:
    """The attributes the service reads before a run starts (app/runs/spec.py)."""
    sim = Simulation(robot, C.make("ffw_pd"), duration=2.0, control_rate=500.0, q0=[0.1] * 6)
    assert (sim.duration, sim.output_rate, sim.control_rate) == (2.0, 1000.0, 500.0)
    assert sim.torque_limits is False and (sim.rtol, sim.atol) == (5e-8, 1e-9)
    assert (sim.max_speed, sim.max_torque) == (100.0, 1e5)
    assert sim.max_steps == 50_000 + (5000 + 20 * 500) * 2 and sim.method == "odeint"
    np.testing.assert_array_equal(sim.q0, np.full(6, 0.1))
    np.testing.assert_array_equal(sim.dq0, np.zeros(6))
    with pytest.raises(AttributeError):
        sim.duration = 3.0  # type: ignore[misc]


def test_a_run_records_the_reference_it_followed(robot: ur5core.UR5) -> None:
    """The run's config names the reference: the set-point given, else the controller's
    default ``qd`` (docs/controllers.md), so that a stored run can be replayed."""
    given = ur5core.simulate(robot, C.make("pd"), duration=0.01, reference=[0.1] * 6)
    assert given.config["reference"] == {"kind": "joint_setpoint", "qd": [0.1] * 6}
    default = ur5core.simulate(robot, C.make("pd"), duration=0.01)
    assert default.config["reference"]["qd"] == C.describe("pd").defaults()["qd"]
