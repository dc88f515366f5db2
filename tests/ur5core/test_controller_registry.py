"""A new controller is one class and one registry line.

The test writes a fourteenth controller the way the package's own are written (a family base
class, ``Params`` declared once, ``about``), registers it, and checks what the registry
derives from that one class: its id in ``names()``, ``make()`` validating its parameters
against their declared bounds, and its JSON Schema, which an independent validator
(jsonschema, installed with openapi-spec-validator) must apply the same way. It then runs in
the simulator, where exact gravity compensation from rest must hold the arm where it is.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, fields
from typing import Any

import jsonschema
import numpy as np
import pytest

import ur5core
from ur5core import controllers as C
from ur5core.controllers.params import ControllerParams, param
from ur5core.controllers.regulation import Regulation


@dataclass(frozen=True)
class HoldParams(ControllerParams):
    """Joint damping and the set-point it reports (the law does not use it)."""

    kd: float = param(15.0, "float", 0.0, 500.0, "N m s/rad", "joint damping Kd")
    qd: tuple[float, ...] = param((0.0,) * 6, "vector6", -3.0, 3.0, "rad", "set-point qd")


class Hold(Regulation):
    """Gravity compensation plus joint damping: ``u = g_hat(q) - Kd dq``."""

    Params = HoldParams
    about = C.About(
        "hold_for_test",
        "0.0",
        "Hold (test)",
        r"u = \hat g(q) - K_D \dot q",
        "Damped gravity compensation: every configuration at rest is an equilibrium.",
    )

    def torque(self, t: Any, q: Any, dq: Any, z: Any) -> Any:
        return self._gravity(q) - self.params.kd * dq

    def jacobian(self, t: float, q: Any, dq: Any, z: Any) -> tuple[Any, Any, Any]:
        return self._gravity_gradient(q), -self.params.kd * np.eye(6), np.zeros((6, 0))


@pytest.fixture
def hold() -> Iterator[type[Hold]]:
    C.register(Hold)  # the one registry line
    try:
        yield Hold
    finally:
        C.unregister(Hold.info.id)


def test_a_registered_controller_is_listed_and_described(hold: type[Hold]) -> None:
    assert C.names()[-1] == "hold_for_test" and len(C.names()) == 16  # 13 + 2 adaptive + 1
    info = C.describe("hold_for_test")
    assert info in C.catalog()
    assert (info.family, info.reference, info.section) == ("regulation", "joint_setpoint", "0.0")
    # The parameter declarations are the dataclass fields, in order, with their defaults.
    assert [p.name for p in info.params] == [f.name for f in fields(HoldParams)]
    assert info.defaults() == {"kd": 15.0, "qd": [0.0] * 6}
    assert info.params[0].unit == "N m s/rad" and info.params[0].maximum == 500.0


def test_make_builds_it_with_validated_params(hold: type[Hold]) -> None:
    ctrl = C.make("hold_for_test", kd=7)
    assert type(ctrl) is Hold and ctrl.params.kd == 7.0 and isinstance(ctrl.params.kd, float)
    assert C.make("hold_for_test").params == HoldParams()
    for bad in ({"kd": -1.0}, {"kd": 501.0}, {"kd": "x"}, {"qd": [0.0] * 5}, {"gain": 1.0}):
        with pytest.raises(ur5core.InvalidParameterError):
            C.make("hold_for_test", **bad)


def test_its_json_schema_is_derived_and_agrees_with_make(hold: type[Hold]) -> None:
    schema = C.describe("hold_for_test").json_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    validator = jsonschema.Draft202012Validator(schema)
    assert set(schema["properties"]) == {"kd", "qd"}
    assert schema["properties"]["kd"]["default"] == 15.0
    cases = [
        {}, {"kd": 0.0}, {"kd": 500.0}, {"kd": 500.5}, {"kd": -0.1}, {"kd": True},
        {"qd": [3.0] * 6}, {"qd": [3.1] + [0.0] * 5}, {"qd": [0.0] * 7}, {"other": 1},
    ]  # fmt: skip
    for values in cases:
        schema_ok = validator.is_valid(values)
        try:
            C.make("hold_for_test", **values)
            made = True
        except ur5core.InvalidParameterError:
            made = False
        assert schema_ok == made, values


def test_it_runs_in_the_simulator(hold: type[Hold]) -> None:
    q0 = np.array([0.3, -1.0, 1.2, -0.5, 0.8, 0.1])
    robot = ur5core.UR5()
    run = ur5core.simulate(robot, C.make("hold_for_test"), duration=0.5, q0=q0)
    assert run.status == "completed" and run.config["controller"] == "hold_for_test"
    # g_hat = g exactly and dq(0) = 0: the arm is at an equilibrium and stays there.
    np.testing.assert_allclose(run.q, np.broadcast_to(q0, run.q.shape), atol=1e-8)
    # (the output grid's torque is a batched recursion: rounding, relative to the largest)
    g = robot.gravity(q0)
    np.testing.assert_allclose(run.tau[0], g, rtol=1e-12, atol=1e-12 * np.abs(g).max())


def test_registration_mistakes_are_clear(hold: type[Hold]) -> None:
    with pytest.raises(ur5core.InvalidParameterError, match="taken"):
        C.register(Hold)
    with pytest.raises(ur5core.InvalidParameterError):
        C.register(Regulation)  # a family base class, no about of its own
    with pytest.raises(ur5core.UnknownNameError):
        C.unregister("no_such_controller")
    with pytest.raises(TypeError, match="about"):

        class _NoAbout(Regulation):  # new parameters but no description
            Params = HoldParams
