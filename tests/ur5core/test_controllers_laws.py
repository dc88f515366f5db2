"""The controllers' pieces one by one, each against an independent expectation: the
parameter declarations against their JSON Schema and the declared bounds, the targets
against the quintic polynomial written out, the reference checks against the errors they
document, the regulation and tracking laws' states and events against the documented laws,
and the ILC bound's conditions against their definitions (written for the mutation score of
``ur5core/controllers/``, docs/testing.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np
import pytest

import ur5core
from ur5core import controllers as C
from ur5core.controllers import bounds as B
from ur5core.controllers.base import About, Controller
from ur5core.controllers.params import ControllerParams, ParamInfo, param
from ur5core.controllers.regulation import Regulation
from ur5core.controllers.targets import (
    P_BOUND,
    CartesianTarget,
    JointTarget,
    cartesian_reference,
    check_cartesian_target,
    check_trajectory,
    joint_vector,
)
from ur5core.dynamics import FRICTION_EPS
from ur5core.errors import (
    InvalidParameterError,
    NonFiniteError,
    ShapeError,
    UnknownNameError,
)
from ur5core.params import UR5Params
from ur5core.trajectory import JointInterpolation
from ur5core.transforms import COS_SIN_MIN

from .helpers import gravity_gradient_norm_fd, io_fbl_reference

QD = np.array([math.pi / 4, math.pi / 2, math.pi / 8, math.pi / 3, math.pi / 4, math.pi / 5])
Z0 = np.zeros(0)


def _quintic(q0, qf, T, t):
    """The quintic rest-to-rest move written out: s = 10 u^3 - 15 u^4 + 6 u^5, u = t / T."""
    u = min(max(t / T, 0.0), 1.0)
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    ds = 30 * u**2 - 60 * u**3 + 30 * u**4
    dds = 60 * u - 180 * u**2 + 120 * u**3
    d = np.asarray(qf) - np.asarray(q0)
    return np.asarray(q0) + s * d, ds / T * d, dds / T**2 * d


# -- parameter declarations ---------------------------------------------------------------------


def test_param_info_views_follow_the_declaration() -> None:
    vec = ParamInfo("w", "vector36", (1.0,) * 36, 1e-9, 1e6, "", "weights")
    d = vec.to_dict()
    assert d["default"] == [1.0] * 36 and isinstance(d["default"], list)
    assert set(d) == {"name", "kind", "default", "minimum", "maximum", "unit", "description"}
    s = vec.json_schema()
    assert s["type"] == "array" and s["minItems"] == s["maxItems"] == 36
    assert s["items"] == {"type": "number", "minimum": 1e-9, "maximum": 1e6}
    assert s["default"] == [1.0] * 36 and s["description"] == "weights"  # no unit: no brackets
    assert s["x-form"] == "hidden"  # 36 numbers are set through the API, not a form
    six = ParamInfo("qd", "vector6", (0.0,) * 6, -1.0, None, "rad", "set-point")
    s6 = six.json_schema()
    assert "x-form" not in s6 and s6["items"] == {"type": "number", "minimum": -1.0}
    assert s6["description"] == "set-point [rad]"
    three = ParamInfo("p", "vector3", (0.0,) * 3, None, None, "m", "position").json_schema()
    assert three["minItems"] == three["maxItems"] == 3 and "x-form" not in three
    f = ParamInfo("kp", "float", 3.0, 0.0, 10.0, "N m/rad", "gain").json_schema()
    assert f == {"type": "number", "default": 3.0, "description": "gain [N m/rad]",
                 "minimum": 0.0, "maximum": 10.0}  # fmt: skip
    i = ParamInfo("n", "int", 2, None, 5, "", "count").json_schema()
    assert i == {"type": "integer", "default": 2, "description": "count", "maximum": 5}
    b = ParamInfo("on", "bool", True, 0.0, 1.0, "", "switch").json_schema()
    assert b == {"type": "boolean", "default": True, "description": "switch"}  # no bounds


def test_param_info_validates_each_kind() -> None:
    flag = ParamInfo("on", "bool", True, None, None, "", "switch")
    assert flag.validate(np.bool_(False)) is False and flag.validate(True) is True
    for bad in (1, 0.0, "yes", None):
        with pytest.raises(InvalidParameterError, match="'on' must be a boolean"):
            flag.validate(bad)
    vec = ParamInfo("qd", "vector6", (0.0,) * 6, -1.0, 1.0, "rad", "set-point")
    got = vec.validate(np.arange(6) / 10)
    assert isinstance(got, tuple) and all(type(x) is float for x in got)
    assert got == tuple(np.arange(6) / 10)
    with pytest.raises(
        InvalidParameterError, match=r"'qd' must be a list of 6 numbers, got shape \(2, 6\)"
    ):
        vec.validate(np.zeros((2, 6)))  # a batch of vectors is not one
    with pytest.raises(InvalidParameterError, match="parameter 'qd': "):
        vec.validate([0.0] * 5)
    with pytest.raises(InvalidParameterError, match="parameter 'qd': "):
        vec.validate([0.0] * 5 + [math.nan])
    with pytest.raises(InvalidParameterError, match=r"'qd' must lie in \[-1.0, 1.0\] rad, got \["):
        vec.validate([0.0] * 5 + [1.5])
    assert vec.validate([-1.0, 1.0, 0, 0, 0, 0])[:2] == (-1.0, 1.0)  # inclusive bounds
    num = ParamInfo("kp", "float", 1.0, 0.0, 10.0, "N", "gain")
    assert num.validate(np.float32(2.5)) == 2.5 and type(num.validate(np.int64(3))) is float
    assert num.validate(0.0) == 0.0 and num.validate(10.0) == 10.0
    with pytest.raises(InvalidParameterError, match=r"'kp' must lie in \[0.0, 10.0\] N, got 10.5$"):
        num.validate(10.5)
    with pytest.raises(InvalidParameterError, match="'kp' must be a number"):
        num.validate(np.bool_(True))
    with pytest.raises(InvalidParameterError, match="'kp' must be finite"):
        num.validate(math.inf)
    free = ParamInfo("x", "float", 0.0, None, None, "", "unbounded")
    assert free.validate(-1e300) == -1e300 and free.validate(1e300) == 1e300
    low = ParamInfo("x", "float", 0.0, None, 1.0, "", "upper bound only")
    with pytest.raises(InvalidParameterError, match=r"\[-inf, 1.0\]"):
        low.validate(2.0)
    high = ParamInfo("x", "float", 0.0, 1.0, None, "", "lower bound only")
    with pytest.raises(InvalidParameterError, match=r"\[1.0, inf\]"):
        high.validate(0.5)


@dataclass(frozen=True)
class _Gains(ControllerParams):
    kp: float = param(300.0, "float", 0.0, 1e5, "N m/rad", "stiffness")
    qd: tuple[float, ...] = param((0.0,) * 6, "vector6", -1.0, 1.0, "rad", "set-point")


def test_controller_params_declare_create_and_convert() -> None:
    decl = _Gains.declarations()
    assert decl == (
        ParamInfo("kp", "float", 300.0, 0.0, 1e5, "N m/rad", "stiffness"),
        ParamInfo("qd", "vector6", (0.0,) * 6, -1.0, 1.0, "rad", "set-point"),
    )
    g = _Gains.create({"kp": 5, "qd": np.full(6, 0.5)})
    assert g.kp == 5.0 and type(g.kp) is float and g.qd == (0.5,) * 6  # converted on creation
    assert g.to_dict() == {"kp": 5.0, "qd": [0.5] * 6}
    assert _Gains.create({}) == _Gains()
    with pytest.raises(InvalidParameterError) as err:
        _Gains.create({"kq": 1.0, "kp": 2.0, "ad": 0})
    assert str(err.value) == "unknown parameter(s) ['ad', 'kq']. Available: ['kp', 'qd']"
    with pytest.raises(InvalidParameterError, match="'kp' must lie"):
        _Gains(kp=-1.0)  # the constructor validates too


# -- the base class and the registry ------------------------------------------------------------


def test_controller_info_views() -> None:
    info = C.describe("pid")
    d = info.to_dict()
    assert d["id"] == "pid" and d["family"] == "regulation" and d["section"] == "4.1.5"
    assert d["title"] == info.title and d["law"] == info.law and d["model_based"] is False
    assert d["reference"] == "joint_setpoint" and d["description"] == info.description
    assert d["states"] == ["z: integral of qd - q [rad s] (continuous, 6)"]
    assert d["params"] == [p.to_dict() for p in info.params]
    assert d["schema"] == info.json_schema()
    assert d["schema"]["title"] == "pid parameters"
    assert d["schema"]["properties"]["ki"] == info.params[2].json_schema()
    defaults = info.defaults()
    assert defaults == {"kp": 300.0, "kd": 20.0, "ki": 50.0, "qd": list(QD)}
    assert isinstance(defaults["qd"], list)
    assert C.describe("ffw_pd").model_based is True and C.describe("ffw_pd").states == ()


def test_base_defaults_of_a_law_without_states() -> None:
    c = C.make("pd", kp=10.0)
    assert repr(c) == f"PD({c.params})" and "kp=10.0" in repr(c)
    np.testing.assert_array_equal(c.default_q0(), np.zeros(6))
    assert c.initial_state(np.ones(6), np.ones(6)).shape == (0,)
    assert c.state_derivative(0.0, np.ones(6), np.ones(6), Z0).shape == (0,)
    zq, zdq, zz = c.state_jacobian(0.0, np.ones(6), np.ones(6), Z0)
    assert zq.shape == (0, 6) and zdq.shape == (0, 6) and zz.shape == (0, 0)
    assert c.update_times(10.0) == () and c.update(1.0, np.ones(6), np.ones(6), Z0) is None
    assert c.run_info(UR5Params()) == {}
    pid = C.make("pid")
    np.testing.assert_array_equal(pid.initial_state(np.ones(6), np.ones(6)), np.zeros(6))


def test_controller_constructor_names_what_is_wrong() -> None:
    with pytest.raises(InvalidParameterError) as err:
        C.PD(C.describe("pid") and C.PID.Params())
    assert str(err.value) == "pd takes PDParams, got PIDParams"
    with pytest.raises(InvalidParameterError) as err:
        C.PD(C.PD.Params(), model="heavy")
    assert str(err.value) == "model must be a UR5Params or None, got str"
    heavy = UR5Params().with_payload(1.0)
    c = C.PD(C.PD.Params(), model=heavy)
    assert c.model is heavy and c.params == C.PD.Params() and c.target is None
    assert C.PD(C.PD.Params()).model == UR5Params()


def test_subclass_declarations_are_checked() -> None:
    with pytest.raises(TypeError, match="Half declares Params but no about"):

        class Half(Regulation):
            Params = C.PD.Params

    with pytest.raises(TypeError, match=r"NoParams.Params must be a ControllerParams dataclass"):

        class NoParams(Regulation):
            Params = dict  # type: ignore[assignment]
            about = About("x", "0", "x", "x", "x")

    with pytest.raises(TypeError, match="Orphan needs a family base class"):

        class Orphan(Controller):
            Params = C.PD.Params
            about = About("x", "0", "x", "x", "x")

    with pytest.raises(TypeError, match=r"Undeclared.Params must be a ControllerParams"):

        class Undeclared(Regulation):  # an about, but no Params anywhere in its bases
            about = About("x", "0", "x", "x", "x")

    for missing in ("family", "reference_kind"):
        bases = {"family": "regulation", "reference_kind": "joint_setpoint"}
        del bases[missing]
        body = {"Params": C.PD.Params, "about": About("x", "0", "x", "x", "x"), **bases}
        with pytest.raises(TypeError, match="needs a family base class"):
            type("HalfFamily", (Controller,), body)

    class Variant(C.PD):  # declares nothing new: keeps PD's info
        pass

    assert Variant.info is C.PD.info

    class Mine(Regulation):
        Params = C.PD.Params
        about = About("mine", "9.9", "T", "u", "D", ("s",), model_based=False)

        def torque(self, t: Any, q, dq, z):
            return np.zeros(6)

        def jacobian(self, t, q, dq, z):
            return np.zeros((6, 6)), np.zeros((6, 6)), np.zeros((6, 0))

    info = Mine.info
    assert (info.id, info.family, info.section, info.title, info.law) == (
        "mine", "regulation", "9.9", "T", "u")  # fmt: skip
    assert info.description == "D" and info.states == ("s",) and info.model_based is False
    assert info.reference == "joint_setpoint" and info.params == C.PD.Params.declarations()


def test_register_and_unregister() -> None:
    class Extra(Regulation):
        Params = C.PD.Params
        about = About("extra_pd", "9.1", "x", "x", "x")
        torque = C.PD.torque
        jacobian = C.PD.jacobian

    assert C.register(Extra) is Extra
    try:
        assert C.names()[-1] == "extra_pd" and C.catalog()[-1] is Extra.info
        assert isinstance(C.make("extra_pd", kp=1.0), Extra)
        with pytest.raises(InvalidParameterError) as err:
            C.register(Extra)
        assert str(err.value) == "controller id 'extra_pd' is taken by Extra"
    finally:
        C.unregister("extra_pd")
    assert "extra_pd" not in C.names()
    with pytest.raises(UnknownNameError, match="unknown controller 'extra_pd'. Available: "):
        C.unregister("extra_pd")

    class Bare(Extra):  # no about of its own
        pass

    for bad in (Bare, int, "pd", C.PD.Params):
        with pytest.raises(InvalidParameterError, match="register\\(\\) takes a Controller"):
            C.register(bad)  # type: ignore[arg-type]
    with pytest.raises(UnknownNameError, match=r"unknown controller \['pd'\]"):
        C.make(["pd"])  # type: ignore[arg-type]  # unhashable: a clear error, not a TypeError


def test_make_passes_the_model_and_the_parameters() -> None:
    heavy = UR5Params().with_payload(1.5)
    c = C.make("pd_gravity", model=heavy, kd=7.0)
    assert c.model is heavy and c.params.kd == 7.0 and c.params.kp == 300.0
    assert c.dyn.model.nq == 6


# -- targets ------------------------------------------------------------------------------------


@pytest.mark.parametrize("t", [-1.0, 0.0, 0.4, 1.3, 2.0, 2.5, 7.0])
def test_joint_target_of_a_move_is_the_quintic(t: float) -> None:
    q0, qf = np.linspace(-0.5, 0.5, 6), QD
    target = JointTarget(trajectory=JointInterpolation(q0, qf, 2.0, "quintic"))
    want = _quintic(q0, qf, 2.0, t)
    got = target.at(t)
    for g, w in zip(got, want, strict=True):
        np.testing.assert_allclose(g, w, rtol=1e-13, atol=1e-13)
    grid = target.sample(np.array([t, 1.0]))
    for g, w, w1 in zip(grid, want, _quintic(q0, qf, 2.0, 1.0), strict=True):
        np.testing.assert_allclose(g, [w, w1], rtol=1e-13, atol=1e-13)


def test_joint_target_keeps_only_the_last_time() -> None:
    q0 = np.zeros(6)
    target = JointTarget(trajectory=JointInterpolation(q0, QD, 5.0, "cubic"))
    for t in (1.0, 2.0, 1.0, 1.0, 3.0):
        u = t / 5.0
        np.testing.assert_allclose(target.at(t)[0], (3 * u**2 - 2 * u**3) * QD, rtol=1e-13)
        np.testing.assert_allclose(target.at(t)[1], (6 * u - 6 * u**2) / 5.0 * QD, rtol=1e-13)


class _ScalarOnly:
    """A user reference that takes scalar times only (arrays raise TypeError)."""

    def evaluate(self, t):
        if not isinstance(t, float):
            raise TypeError("scalar times only")
        return np.full(6, t), np.full(6, 2 * t), np.full(6, 3 * t)


class _Vectorised:
    """A user reference that takes a grid: q = sin(t) on every joint."""

    def evaluate(self, t):
        t = np.asarray(t, dtype=float)
        s = np.sin(t)[..., None] * np.ones(6)
        return s.tolist(), (np.cos(t)[..., None] * np.ones(6)).tolist(), (-s).tolist()


def test_joint_target_of_user_references() -> None:
    scalar = JointTarget(trajectory=_ScalarOnly())
    q, dq, ddq = scalar.at(0.5)
    assert q.dtype == np.float64
    np.testing.assert_array_equal([q, dq, ddq], [np.full(6, 0.5), np.full(6, 1.0), np.full(6, 1.5)])
    grid = scalar.sample(np.array([0.0, 1.0, 2.0]))
    for k, arr in enumerate(grid):
        assert arr.shape == (3, 6) and arr.dtype == np.float64
        np.testing.assert_array_equal(arr, (k + 1) * np.array([[0.0], [1.0], [2.0]]) * np.ones(6))
    vec = JointTarget(trajectory=_Vectorised())
    t = np.array([0.0, 0.3, 1.2])
    q, dq, ddq = vec.sample(t)
    assert q.shape == dq.shape == ddq.shape == (3, 6) and q.dtype == np.float64
    np.testing.assert_allclose(q[:, 2], np.sin(t), rtol=1e-15)
    np.testing.assert_allclose(dq[:, 5], np.cos(t), rtol=1e-15)
    np.testing.assert_allclose(ddq[:, 0], -np.sin(t), rtol=1e-15)
    q1, dq1, ddq1 = vec.at(0.3)
    assert q1.dtype == dq1.dtype == ddq1.dtype == np.float64
    np.testing.assert_allclose(q1, np.sin(0.3) * np.ones(6), rtol=1e-15)


def test_set_point_target() -> None:
    target = JointTarget(qd=[1, 2, 3, 4, 5, 6])
    q, dq, ddq = target.at(3.0)
    assert q.dtype == np.float64 and q.tolist() == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    assert not dq.any() and not ddq.any() and dq.shape == ddq.shape == (6,)
    Q, dQ, ddQ = target.sample(np.array([0.0, 1.0]))
    np.testing.assert_array_equal(Q, [[1, 2, 3, 4, 5, 6]] * 2)
    assert dQ.shape == ddQ.shape == (2, 6) and not dQ.any() and not ddQ.any()
    assert target.to_dict() == {"kind": "joint_setpoint", "qd": [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]}


def test_target_views() -> None:
    move = JointInterpolation(np.zeros(6), QD, 4.0, "cubic")
    d = JointTarget(trajectory=move).to_dict()
    assert set(d) == {"kind", "type", "q0", "qf", "duration"}  # "kind": the move's
    assert d["type"] == "JointInterpolation" and d["q0"] == [0.0] * 6 and d["qf"] == QD.tolist()
    assert d["duration"] == 4.0 and d["kind"] == "cubic" and isinstance(d["qf"], list)
    assert JointTarget(trajectory=_ScalarOnly()).to_dict() == {
        "kind": "joint_trajectory", "type": "_ScalarOnly"}  # fmt: skip
    p = CartesianTarget(p_d=np.array([0.1, 0.2, 0.3]))
    assert p.to_dict() == {"kind": "cartesian_point", "p_d": [0.1, 0.2, 0.3]}
    full = CartesianTarget(p_d=np.array([0.1, 0.2, 0.3]), R_d=np.eye(3))
    assert full.to_dict()["R_d"] == np.eye(3).tolist()


def test_joint_vector_checks() -> None:
    src = np.array([0.1] * 6)
    a = joint_vector(src, "qd", 1.0)
    a[0] = 5.0
    assert src[0] == 0.1  # a copy
    assert joint_vector([-1.0, 1.0, 0, 0, 0, 0], "qd", 1.0).tolist() == [-1, 1, 0, 0, 0, 0]
    assert joint_vector([100.0] * 6, "qd").tolist() == [100.0] * 6  # no bound
    with pytest.raises(InvalidParameterError) as err:
        joint_vector([0, 0, 0, 0, 0, -1.5], "reference (qd)", 1.0)
    assert str(err.value) == (
        "reference (qd) must lie in [-1, 1] on every joint, got [0.0, 0.0, 0.0, 0.0, 0.0, -1.5]"
    )
    with pytest.raises(ShapeError, match="qd"):
        joint_vector(np.zeros((1, 6)), "qd", 1.0)


class _Raises:
    def __init__(self, exc: Exception) -> None:
        self.exc = exc

    def evaluate(self, t):
        raise self.exc


class _Returns:
    def __init__(self, out: Any) -> None:
        self.out = out

    def evaluate(self, t):
        return self.out


class _NaNAtStart:
    def evaluate(self, t):
        v = np.full(6, math.nan if t == 0.0 else 1.0)
        return v, v, v


def test_check_trajectory_errors() -> None:
    check_trajectory(JointInterpolation(np.zeros(6), QD, 1.0))
    with pytest.raises(InvalidParameterError) as err:
        check_trajectory(_Raises(RuntimeError("boom")))
    assert str(err.value) == "reference.evaluate(t) must return (qd, dqd, ddqd), each (6,): boom"
    own = NonFiniteError("own message")
    with pytest.raises(NonFiniteError) as nf:
        check_trajectory(_Raises(own))
    assert nf.value is own  # a library error passes through as it is
    with pytest.raises(ShapeError, match=r"each of shape \(6,\), got \[\(6,\), \(6,\)\]"):
        check_trajectory(_Returns((np.zeros(6), np.zeros(6))))
    with pytest.raises(ShapeError, match=r"got \[\(6,\), \(5,\), \(6,\)\]"):
        check_trajectory(_Returns((np.zeros(6), np.zeros(5), np.zeros(6))))
    with pytest.raises(ShapeError, match=r"got \[\(6,\), \(6,\), \(6,\), \(6,\)\]"):
        check_trajectory(_Returns((np.zeros(6),) * 4))
    with pytest.raises(InvalidParameterError, match="must return"):
        check_trajectory(_Returns(None))
    for k in range(3):
        out = [np.zeros(6), np.zeros(6), np.zeros(6)]
        out[k] = np.r_[np.zeros(5), math.inf]
        with pytest.raises(NonFiniteError, match=r"^reference.evaluate\(0\) returned NaN or inf$"):
            check_trajectory(_Returns(tuple(out)))
    with pytest.raises(NonFiniteError):  # None entries are NaN as float64 numbers
        check_trajectory(_Returns(([None] * 6, np.zeros(6), np.zeros(6))))
    with pytest.raises(NonFiniteError):  # checked at t = 0, where this one is NaN
        check_trajectory(_NaNAtStart())


def test_cartesian_reference_forms() -> None:
    target = CartesianTarget(p_d=np.array([0.1, 0.2, 0.3]), R_d=np.eye(3))
    p, R = cartesian_reference(target)
    assert p is target.p_d and R is target.R_d
    src = [0.1, -0.2, 0.3]
    p, R = cartesian_reference(src)
    assert p.tolist() == src and R is None and p.dtype == np.float64
    T = np.eye(4)
    T[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    T[:3, 3] = [0.4, 0.5, 0.6]
    p, R = cartesian_reference(T)
    assert p.tolist() == [0.4, 0.5, 0.6] and R.tolist() == T[:3, :3].tolist()
    p[0] = 9.0
    R[0, 0] = 9.0
    assert T[0, 3] == 0.4 and T[0, 0] == 0.0  # copies
    with pytest.raises(ShapeError, match=r"p_d \(3,\) or T_d \(4, 4\), got 'up'"):
        cartesian_reference("up")
    with pytest.raises(ShapeError, match=r"got \[0.1, \[0.2\]\]"):
        cartesian_reference([0.1, [0.2]])
    with pytest.raises(NonFiniteError, match="^the Cartesian reference must be finite$"):
        cartesian_reference([0.1, math.nan, 0.3])
    with pytest.raises(ShapeError, match=r"got shape \(3, 3\)"):
        cartesian_reference(np.eye(3))
    with pytest.raises(ShapeError, match=r"got shape \(4,\)"):
        cartesian_reference([0.1, 0.2, 0.3, 1.0])


def test_check_cartesian_target() -> None:
    p, R = check_cartesian_target([P_BOUND, -P_BOUND, 0.0], None)
    assert p.tolist() == [2.0, -2.0, 0.0] and R is None and P_BOUND == 2.0
    Rz = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    p, R = check_cartesian_target((0.1, 0.2, 0.3), Rz.tolist())
    assert R.dtype == np.float64 and R.tolist() == Rz.tolist()
    with pytest.raises(InvalidParameterError) as err:
        check_cartesian_target([0.0, 2.0 + 1e-9, 0.0], None)
    assert str(err.value) == (
        "the Cartesian reference p_d must lie in [-2, 2] m, got [0.0, 2.000000001, 0.0]"
    )
    with pytest.raises(InvalidParameterError, match="must lie"):
        check_cartesian_target([-2.1, 0.0, 0.0], None)
    with pytest.raises(
        InvalidParameterError, match="^the reference orientation must be a rotation matrix$"
    ):
        check_cartesian_target([0.0, 0.0, 0.0], np.diag([1.0, 1.0, -1.0]))  # a reflection
    with pytest.raises(InvalidParameterError, match="must be a rotation matrix"):
        check_cartesian_target([0.0, 0.0, 0.0], np.eye(3) * (1 + 1e-6))  # not orthonormal
    check_cartesian_target([0.0, 0.0, 0.0], np.eye(3) * (1 + 1e-7))  # within 1e-6
    check_cartesian_target([0.0, 0.0, 0.0], np.eye(3) * (1 - 1e-7))  # det 1 - 3e-7 > 0
    with pytest.raises(NonFiniteError, match="^the Cartesian reference must be finite$"):
        check_cartesian_target([0.0, 0.0, 0.0], [[None] * 3] * 3)  # None: NaN as float64
    with pytest.raises(ShapeError, match=r"got \(2,\) and None"):
        check_cartesian_target([0.0, 0.0], None)
    with pytest.raises(ShapeError, match=r"got \(3,\) and \(2, 2\)"):
        check_cartesian_target([0.0, 0.0, 0.0], np.eye(2))
    with pytest.raises(
        ShapeError, match=r"^a Cartesian target is p_d \(3,\) \[m\] and R_d \(3, 3\) or None$"
    ):
        check_cartesian_target("abc", None)
    with pytest.raises(ShapeError):
        check_cartesian_target([0.0, 0.0, 0.0], "abc")
    with pytest.raises(NonFiniteError):
        check_cartesian_target([0.0, math.inf, 0.0], None)
    bad = np.eye(3)
    bad[1, 1] = math.nan
    with pytest.raises(NonFiniteError):
        check_cartesian_target([0.0, 0.0, 0.0], bad)


# -- regulation -----------------------------------------------------------------------------------


@pytest.mark.parametrize("cid", ["pd", "pd_gravity", "pd_gravity_desired", "pid", "ilc_gravity"])
def test_regulation_reference_overrides_the_set_point(cid: str) -> None:
    c = C.make(cid)
    qd = np.array([0.3, -0.2, 0.1, 0.5, -0.4, 0.2])
    target = c.reset(np.zeros(6), np.zeros(6), reference=qd.tolist())
    assert target is None and isinstance(c.target, JointTarget)
    np.testing.assert_array_equal(c.target.qd_const, qd)
    q = np.full(6, 0.1)
    u = c.torque(0.0, q, np.zeros(6), np.zeros(c.n_states))
    gain = 3.0 * 300.0 if cid == "ilc_gravity" else 300.0
    g = ur5core.UR5().gravity
    extra = {"pd_gravity": g(q), "pd_gravity_desired": g(qd)}.get(cid, 0.0)
    np.testing.assert_allclose(u, gain * (qd - q) + extra, rtol=1e-12, atol=1e-10)
    c.reset(np.zeros(6), np.zeros(6))  # None again: the parameters' qd
    np.testing.assert_array_equal(c.target.qd_const, QD)
    with pytest.raises(
        InvalidParameterError, match=r"reference \(qd\) must lie in \[-6.28319, 6.28319\]"
    ):
        c.reset(np.zeros(6), np.zeros(6), reference=[7.0, 0, 0, 0, 0, 0])
    c.reset(np.zeros(6), np.zeros(6), reference=[2 * math.pi, 0, 0, 0, 0, 0])  # the edge


def test_pid_integrates_the_error() -> None:
    c = C.make("pid", ki=7.0)
    c.reset(np.zeros(6), np.zeros(6))
    q = np.linspace(0.0, 1.0, 6)
    np.testing.assert_array_equal(c.state_derivative(1.0, q, np.ones(6), np.ones(6)), QD - q)
    zq, zdq, zz = c.state_jacobian(1.0, q, np.ones(6), np.ones(6))
    np.testing.assert_array_equal(zq, -np.eye(6))
    assert zdq.shape == zz.shape == (6, 6) and not zdq.any() and not zz.any()
    _, _, tz = c.jacobian(1.0, q, np.ones(6), np.ones(6))
    np.testing.assert_array_equal(tz, 7.0 * np.eye(6))


def _instants(duration: float, period: float) -> tuple[float, ...]:
    """k period in (0, duration), exactly (rational arithmetic), closer than 1e-12 s to the end
    left out."""
    out, k = [], 1
    while Fraction(k * period) < Fraction(duration) - Fraction(1e-12):
        out.append(k * period)
        k += 1
    return tuple(out)


@pytest.mark.parametrize(
    ("duration", "period"),
    [(10.0, 2.5), (10.0 + 1e-6, 2.5), (10.0 + 5e-10, 2.5), (9.99, 2.5), (2.5, 2.5),
     (1.0, 2.5), (0.3, 0.1), (0.7, 0.1), (1.0, 0.1), (3.0, 0.3), (6.0, 0.6), (0.9, 0.3)],
)  # fmt: skip
def test_ilc_update_instants(duration: float, period: float) -> None:
    c = C.make("ilc_gravity", period=period)
    assert c.update_times(duration) == pytest.approx(_instants(duration, period), abs=1e-12)


def test_ilc_update_event_and_run_info() -> None:
    c = C.make("ilc_gravity", kp=100.0, gamma=2.0, kd=5.0)
    c.reset(np.zeros(6), np.zeros(6))
    assert c.iteration == 0 and not c.u_hat.any()
    q, dq = QD - 0.01 * np.arange(6), np.array([0.0, 0.0, 0.3, 0.0, 0.4, 0.0])
    ev = c.update(2.5, q, dq, Z0)
    e = 0.01 * np.arange(6)
    assert ev["iteration"] == 1 and c.iteration == 1
    np.testing.assert_allclose(ev["error"], e, rtol=1e-12, atol=1e-15)
    assert ev["error_norm"] == pytest.approx(math.sqrt(sum(x * x for x in e)), rel=1e-12)
    assert ev["speed_norm"] == pytest.approx(0.5, rel=1e-12)
    np.testing.assert_allclose(ev["u_hat"], 200.0 * e, rtol=1e-12, atol=1e-14)
    assert isinstance(ev["error"], list) and isinstance(ev["u_hat"], list)
    ev2 = c.update(5.0, q, dq, Z0)
    assert ev2["iteration"] == 2
    np.testing.assert_allclose(ev2["u_hat"], 400.0 * e, rtol=1e-12, atol=1e-14)
    info = c.run_info(UR5Params())["ilc_bound"]
    b = C.ilc_bound(UR5Params(), gamma=2.0)
    assert info["kp"] == 100.0 and info["gamma"] == 2.0 and info["alpha"] == b.alpha
    assert info["satisfied"] is (100.0 > b.alpha) and info["contraction"] == b.contraction(100.0)
    heavy = UR5Params().with_payload(5.0)
    assert c.run_info(heavy)["ilc_bound"]["alpha"] == C.ilc_bound(heavy, gamma=2.0).alpha
    assert C.ilc_bound(heavy).alpha > b.alpha  # a payload steepens the gravity


def test_pd_gravity_desired_uses_the_model_at_the_set_point() -> None:
    heavy = UR5Params().with_payload(2.0)
    c = C.make("pd_gravity_desired", model=heavy)
    c.reset(np.zeros(6), np.zeros(6))
    q = np.full(6, 0.2)
    u = c.torque(0.0, q, np.zeros(6), Z0)
    np.testing.assert_allclose(u, 300.0 * (QD - q) + ur5core.UR5(heavy).gravity(QD), atol=1e-10)
    Q = np.stack([q, 2 * q])
    U = c.torque(np.zeros(2), Q, np.zeros((2, 6)), np.zeros((2, 0)))
    np.testing.assert_allclose(U[1], 300.0 * (QD - 2 * q) + ur5core.UR5(heavy).gravity(QD),
                               atol=1e-10)  # fmt: skip


# -- tracking -------------------------------------------------------------------------------------


@pytest.mark.parametrize("cid", ["ffw_pd", "fbl_pd", "fbl_pid"])
def test_tracking_reference_forms(cid: str) -> None:
    q0 = np.full(6, 0.1)
    qf = np.array([0.5, -0.3, 0.2, 0.1, 0.0, 1.0])
    c = C.make(cid, move_duration=2.0, qf=qf.tolist())
    n = np.zeros(c.n_states)
    q, dq = np.full(6, 0.2), np.full(6, -0.1)
    robot = ur5core.UR5()

    def want(qd, dqd, ddqd):
        e, de = qd - q, dqd - dq
        if cid == "ffw_pd":
            return robot.inverse_dynamics(qd, dqd, ddqd) + 300.0 * e + 20.0 * de
        return robot.inverse_dynamics(q, dq, ddqd + 300.0 * e + 20.0 * de)

    c.reset(q0, np.zeros(6))  # the parameters' move, from the run's start, in 2 s
    np.testing.assert_allclose(c.torque(0.7, q, dq, n), want(*_quintic(q0, qf, 2.0, 0.7)),
                               rtol=1e-9, atol=1e-9)  # fmt: skip
    other = np.array([0.0, 0.4, -0.2, 0.3, 0.2, 0.1])
    c.reset(q0, np.zeros(6), reference=other)  # a final configuration
    np.testing.assert_allclose(c.torque(1.5, q, dq, n), want(*_quintic(q0, other, 2.0, 1.5)),
                               rtol=1e-9, atol=1e-9)  # fmt: skip
    move = JointInterpolation(np.zeros(6), other, 4.0, "cubic")
    c.reset(q0, np.zeros(6), reference=move)  # a trajectory object, as it is
    assert c.target.trajectory is move
    np.testing.assert_allclose(c.torque(1.0, q, dq, n), want(*move.evaluate(1.0)),
                               rtol=1e-9, atol=1e-9)  # fmt: skip
    with pytest.raises(ShapeError):
        c.reset(q0, np.zeros(6), reference=_Returns((np.zeros(6), np.zeros(6))))
    with pytest.raises(InvalidParameterError, match=r"reference \(qf\) must lie"):
        c.reset(q0, np.zeros(6), reference=[0, 0, 0, 0, 0, 6.5])


def test_fbl_pid_integral_state() -> None:
    c = C.make("fbl_pid", ki=50.0)
    q0 = np.zeros(6)
    c.reset(q0, np.zeros(6))
    q = np.full(6, 0.05)
    np.testing.assert_allclose(c.state_derivative(2.0, q, np.ones(6), np.zeros(6)),
                               _quintic(q0, QD, 5.0, 2.0)[0] - q, rtol=1e-12)  # fmt: skip
    zq, zdq, zz = c.state_jacobian(2.0, q, np.ones(6), np.zeros(6))
    np.testing.assert_array_equal(zq, -np.eye(6))
    assert zdq.shape == zz.shape == (6, 6) and not zdq.any() and not zz.any()
    pd = C.make("fbl_pd")
    pd.reset(q0, np.zeros(6))
    assert pd.jacobian(2.0, q, np.ones(6), Z0)[2].shape == (6, 0)


def test_friction_of_the_model_enters_the_batched_laws() -> None:
    """The controller model's friction is part of n_hat on the hot path and on the grid."""
    viscous, coulomb = 2.0, 1.5  # [N m s/rad], [N m]
    rough = UR5Params(friction_viscous=np.full(6, viscous), friction_coulomb=np.full(6, coulomb))
    rigid = ur5core.UR5(UR5Params())  # no friction: it is written out below

    def robot_id(q, dq, a):  # the documented law: rigid body + fv dq + fc tanh(dq / eps)
        return (
            rigid.inverse_dynamics(q, dq, a) + viscous * dq + coulomb * np.tanh(dq / FRICTION_EPS)
        )

    for cid in ("fbl_pd", "ffw_pd"):
        c = C.make(cid, model=rough)
        c.reset(np.zeros(6), np.zeros(6))
        t = np.array([1.0, 2.0])
        Q = np.array([np.full(6, 0.1), np.full(6, 0.3)])
        dQ = np.array([np.full(6, 0.5), np.full(6, -0.4)])
        U = c.torque(t, Q, dQ, np.zeros((2, c.n_states)))
        for k in range(2):
            qd, dqd, ddqd = _quintic(np.zeros(6), QD, 5.0, float(t[k]))
            if cid == "fbl_pd":
                a = ddqd + 300.0 * (qd - Q[k]) + 20.0 * (dqd - dQ[k])
                want = robot_id(Q[k], dQ[k], a)
            else:
                want = robot_id(qd, dqd, ddqd) + 300.0 * (qd - Q[k]) + 20.0 * (
                    dqd - dQ[k])  # fmt: skip
            np.testing.assert_allclose(U[k], want, rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(c.torque(float(t[k]), Q[k], dQ[k], np.zeros(0)), want,
                                       rtol=1e-9, atol=1e-9)  # fmt: skip


# -- the ILC bound ---------------------------------------------------------------------------------


def _bound(alpha: float, gamma: float) -> B.ILCBound:
    return B.ILCBound(alpha=alpha, kp_min=alpha, gamma=gamma, gamma_min=2.0,
                      q_argmax=(0.0,) * 6, samples=10)  # fmt: skip


def test_ilc_bound_conditions_by_definition() -> None:
    b = _bound(50.0, 2.0)
    assert not b.satisfied(50.0) and b.satisfied(50.0 + 1e-9)  # lambda_min(Kp) > alpha
    assert not _bound(50.0, 2.0 - 1e-9).satisfied(300.0) and _bound(50.0, 2.0).satisfied(300.0)
    assert b.contraction(25.0) is None  # gamma kp = alpha: no contraction
    assert b.contraction(20.0) is None
    assert b.contraction(50.0) == pytest.approx(50.0 / (100.0 - 50.0))
    assert b.contraction(25.0 + 1e-6) == pytest.approx(50.0 / 2e-6, rel=1e-6)
    d = b.to_dict()
    assert d["alpha"] == 50.0 and d["kp_min"] == 50.0 and d["gamma"] == 2.0
    assert d["gamma_min"] == 2.0 and d["q_argmax"] == [0.0] * 6 and d["samples"] == 10
    assert "kp" not in d and "satisfied" not in d and "contraction" not in d
    # the theorem cited (ILCBound's docstring) and that it is sufficient only (docs/analysis.md)
    assert d["source"].startswith("De Luca and Panzieri (1993): lambda_min(Kp) > alpha")
    assert d["source"].endswith("gamma >= 2")
    assert d["note"].startswith("a sufficient condition, not a necessary one: a Kp below")
    assert d["note"].endswith("may still converge (the measured iterations tell)")
    d = b.to_dict(kp=60.0)
    assert d["kp"] == 60.0 and d["satisfied"] is True and d["contraction"] == 50.0 / 70.0


def test_ilc_bound_arguments() -> None:
    B._ilc_bound.cache_clear()  # the computation behind the cache is what is judged here
    b = C.ilc_bound(samples=1, seed=0, gamma=2)
    assert b.samples == 1 and b.gamma == 2.0 and b.gamma_min == 2.0 and b.kp_min == b.alpha
    assert all(-math.pi <= x < math.pi for x in b.q_argmax) and len(b.q_argmax) == 6
    assert C.ilc_bound(None, gamma=2.0, samples=1) == b  # None: the default UR5Params
    assert C.ilc_bound(gamma=0.5, samples=1).gamma == 0.5  # any positive gamma
    default = C.ilc_bound()  # docs: gamma 3 (the ILC's default), 2000 seeded configurations
    assert default.gamma == 3.0 and default.samples == 2000
    assert default == C.ilc_bound(UR5Params(), gamma=3.0, samples=2000, seed=0)
    for kwargs, msg in (
        ({"gamma": 0.0}, "gamma must be positive, got 0.0"),
        ({"gamma": math.nan}, "gamma must be positive"),
        ({"gamma": math.inf}, "gamma must be positive"),
        ({"samples": 0}, r"samples must lie in \[1, 1e6\], got 0"),
        ({"samples": 10**6 + 1}, r"samples must lie in \[1, 1e6\], got 1000001"),
        ({"seed": -1}, "seed must be a non-negative integer, got -1"),
        ({"seed": None}, "^gamma must be a number, samples and seed integers$"),
        ({"samples": None}, "gamma must be a number, samples and seed integers"),
        ({"params": 3}, "params must be a UR5Params, got int"),
    ):
        with pytest.raises(InvalidParameterError, match=msg):
            C.ilc_bound(**kwargs)


def test_ilc_bound_maximum_is_a_local_maximum_of_the_gradient_norm() -> None:
    """alpha = max ||dg/dq||_2 (finite differences of the robot's gravity): no sampled
    configuration and no small step from the argmax exceeds it, the argmax gives it, and a
    different seed finds the same maximum (the refinement, not the sample, sets it)."""
    B._ilc_bound.cache_clear()
    robot = ur5core.UR5()

    b = C.ilc_bound(samples=50, seed=3)
    qa = np.array(b.q_argmax)
    assert gravity_gradient_norm_fd(robot, qa) == pytest.approx(b.alpha, rel=1e-6)
    rng = np.random.default_rng(11)
    for _ in range(10):
        assert gravity_gradient_norm_fd(robot, qa + rng.normal(0, 1e-2, 6)) <= b.alpha * (1 + 1e-7)
    other = C.ilc_bound(samples=50, seed=4)
    assert other.alpha == pytest.approx(b.alpha, rel=1e-5)
    assert other.samples == 50 and b != other


# -- Cartesian ------------------------------------------------------------------------------------

Q_STAR = np.array([0.3, -1.2, 1.4, -0.9, -1.3, 0.4])  # regular: s3, s5 and the shoulder far from 0


def _fd_jacobian(c: C.Controller, t: float, q, dq) -> tuple[np.ndarray, np.ndarray]:
    h = 1e-6
    z = np.zeros(c.n_states)
    fq = np.column_stack([(c.torque(t, q + h * e, dq, z) - c.torque(t, q - h * e, dq, z)) / (2 * h)
                          for e in np.eye(6)])  # fmt: skip
    fv = np.column_stack([(c.torque(t, q, dq + h * e, z) - c.torque(t, q, dq - h * e, z)) / (2 * h)
                          for e in np.eye(6)])  # fmt: skip
    return fq, fv


@pytest.mark.parametrize("cid", ["task_p_joint_d", "task_pd", "io_fbl"])
def test_cartesian_jacobian_is_exact_on_target_at_rest(cid: str) -> None:
    """The Cartesian laws' Jacobians leave out the terms that multiply the pose error and the
    velocity, so they are exact on the target at rest: there they equal finite differences of
    the torque (the velocity partial of the task-space laws, linear in dq, everywhere)."""
    extra = {"kd_joint": 0.7} if cid == "task_pd" else {}
    c = C.make(cid, kp=150.0, kd=11.0, **extra)
    T = ur5core.UR5().fk(Q_STAR)
    c.reset(Q_STAR, np.zeros(6), reference=T if cid == "io_fbl" else T[:3, 3])
    tq, tdq, tz = c.jacobian(0.0, Q_STAR, np.zeros(6), Z0)
    fq, fv = _fd_jacobian(c, 0.0, Q_STAR, np.zeros(6))
    assert tz.shape == (6, 0)
    np.testing.assert_allclose(tq, fq, rtol=1e-6, atol=1e-5 * np.abs(fq).max())
    np.testing.assert_allclose(tdq, fv, rtol=1e-6, atol=1e-6 * np.abs(fv).max())
    if cid != "io_fbl":  # off the target, moving: the velocity partial still exact
        q, dq = Q_STAR + 0.1, np.full(6, 0.3)
        _, fv = _fd_jacobian(c, 0.0, q, dq)
        np.testing.assert_allclose(c.jacobian(0.0, q, dq, Z0)[1], fv, rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize("q5", [1e-3, 5e-3, 0.05, 0.0])
def test_io_fbl_near_a_wrist_singularity_uses_the_damped_inverse(q5: float) -> None:
    """At rest (dJ dq = 0, n = g) near and at a wrist singularity (s5 -> 0), u = M J#
    (Kp x_err) + g with J# the damped inverse, on the hot path and on the output grid."""
    robot = ur5core.UR5()
    c = C.make("io_fbl", kp=80.0, kd=10.0, damping=0.1, singular_threshold=0.05)
    q0 = np.array(C.Q0_CARTESIAN)
    c.reset(q0, np.zeros(6), reference=[0.1, 0.25, 0.3])
    R_d = robot.fk(q0)[:3, :3]
    rows = []
    for q in (np.array([0.2, -1.3, 1.5, -0.8, q5, 0.3]), Q_STAR):
        p_d = np.array([0.1, 0.25, 0.3])
        want = io_fbl_reference(robot, q, np.zeros(6), p_d, R_d, 80.0, 10.0, 0.1, 0.05)
        np.testing.assert_allclose(c.torque(0.0, q, np.zeros(6), Z0), want, rtol=1e-7, atol=1e-7)
        rows.append((q, want))
    Q = np.array([r[0] for r in rows])
    U = c.torque(np.zeros(2), Q, np.zeros((2, 6)), np.zeros((2, 0)))
    np.testing.assert_allclose(U, [r[1] for r in rows], rtol=1e-7, atol=1e-7)


def test_io_fbl_on_the_grid_with_an_exactly_singular_row() -> None:
    """q = 0 (s3 = s5 = 0) makes J exactly singular: the grid still gives each row the law's
    torque (the damped inverse of every row, written out in ``io_fbl_reference``)."""
    robot = ur5core.UR5()
    c = C.make("io_fbl")
    q0 = np.array(C.Q0_CARTESIAN)
    c.reset(q0, np.zeros(6))
    p_d, R_d = np.asarray(c.params.p_d, dtype=float), robot.fk(q0)[:3, :3]  # the start's
    Q = np.array([np.zeros(6), q0 + 0.1, Q_STAR])
    dQ = np.array([np.full(6, 0.2), np.full(6, -0.1), np.zeros(6)])
    U = c.torque(np.zeros(3), Q, dQ, np.zeros((3, 0)))
    for k in range(3):
        want = io_fbl_reference(robot, Q[k], dQ[k], p_d, R_d, c.params.kp, c.params.kd,
                                c.params.damping, c.params.singular_threshold)  # fmt: skip
        scale = np.max(np.abs(want))
        np.testing.assert_allclose(U[k], want, rtol=0, atol=1e-6 * scale)


@pytest.mark.parametrize("table", ["ur5", "off the UR layout"])
def test_io_fbl_grid_equals_its_reference(table: str) -> None:
    """The output grid's law (the closed-form J^-1 of the UR layout; LAPACK's inverse for a
    model whose DH table is not of that layout: joint 3's axis tilted by 0.2 rad) against the
    law written out with Pinocchio (``io_fbl_reference``) on moving, regular states."""
    model = UR5Params()
    if table != "ur5":
        model = model.replace(alpha=[math.pi / 2, 0.2, 0.0, math.pi / 2, -math.pi / 2, 0.0])
    robot = ur5core.UR5(model)
    c = C.make("io_fbl", model=model)
    assert ur5core.kinematics.has_ur_layout(model) == (table == "ur5")
    q0 = np.array(C.Q0_CARTESIAN)
    c.reset(q0, np.zeros(6))
    p_d, R_d = np.asarray(c.params.p_d, dtype=float), robot.fk(q0)[:3, :3]
    rng = np.random.default_rng(3)
    Q = q0 + rng.uniform(-0.3, 0.3, (16, 6))
    assert Q.size >= COS_SIN_MIN  # the grid's trig by the half-angle form, as on a real grid
    dQ = rng.uniform(-0.5, 0.5, (16, 6))
    U = c.torque(np.zeros(16), Q, dQ, np.zeros((16, 0)))
    for k in range(16):
        want = io_fbl_reference(robot, Q[k], dQ[k], p_d, R_d, c.params.kp, c.params.kd,
                                c.params.damping, c.params.singular_threshold)  # fmt: skip
        np.testing.assert_allclose(U[k], want, rtol=1e-9, atol=1e-9 * np.max(np.abs(want)))


def test_cartesian_targets_and_start() -> None:
    robot = ur5core.UR5()
    c = C.make("task_pd", p_d=[0.2, -0.1, 0.4])
    np.testing.assert_array_equal(c.default_q0(), C.Q0_CARTESIAN)
    c.reset(Q_STAR, np.zeros(6))
    assert c.target.p_d.tolist() == [0.2, -0.1, 0.4]
    np.testing.assert_allclose(c.target.R_d, robot.fk(Q_STAR)[:3, :3], atol=1e-12)  # the start's
    T = robot.fk(np.array(C.Q0_CARTESIAN))
    c.reset(Q_STAR, np.zeros(6), reference=T)
    np.testing.assert_allclose(c.target.R_d, T[:3, :3], atol=1e-15)
    np.testing.assert_allclose(c.target.p_d, T[:3, 3], atol=1e-15)
    with pytest.raises(InvalidParameterError, match="must lie"):
        c.reset(Q_STAR, np.zeros(6), reference=[0.0, 0.0, 3.0])


# -- the shared parameter builders (they run at import, so the tests call them) ------------------


def _declared(field: Any) -> tuple:
    m = field.metadata
    return field.default, m["kind"], m["minimum"], m["maximum"], m["unit"], m["description"]


def test_param_builds_a_field_with_its_declaration() -> None:
    f = param((1.0, 2.0, 3.0), "vector3", -1.5, 2.5, "m", "a position")
    assert f.default == (1.0, 2.0, 3.0)
    assert dict(f.metadata) == {"kind": "vector3", "minimum": -1.5, "maximum": 2.5,
                                "unit": "m", "description": "a position"}  # fmt: skip


def test_shared_builders_declare_the_documented_defaults_and_bounds() -> None:
    """docs/controllers.md: the report's defaults, their units and the shared bounds."""
    from ur5core.controllers import adaptive, cartesian, regulation, tracking

    two_pi = 2 * math.pi
    kp = _declared(regulation._kp())
    assert kp[:5] == (300.0, "float", 0.0, 1e5, "N m/rad") and kp[5].startswith(
        "proportional gain Kp"
    )
    kd = _declared(regulation._kd())
    assert kd[:5] == (20.0, "float", 0.0, 1e4, "N m s/rad") and kd[5].startswith(
        "derivative gain Kd"
    )
    qd = _declared(regulation._qd())
    assert qd[:5] == (tuple(QD), "vector6", -two_pi, two_pi, "rad")
    assert qd[5] == "joint set-point qd"
    qf = _declared(tracking._qf())
    assert qf[:5] == (tuple(QD), "vector6", -two_pi, two_pi, "rad")
    assert qf[5] == "final configuration qf"
    move = _declared(tracking._move())
    assert move[:5] == (5.0, "float", 0.01, 1000.0, "s") and move[5].startswith(
        "duration of the quintic move q0"
    )
    pd = _declared(cartesian._pd())
    assert pd[:5] == ((0.1, 0.2, 0.3), "vector3", -2.0, 2.0, "m") and pd[5].startswith(
        "flange position set-point p_d"
    )
    g = _declared(adaptive._gamma(7.0))
    assert g[:5] == (7.0, "float", 0.0, 1e4, "") and g[5].startswith("adaptation gain gamma (Gamma")
    w = _declared(adaptive._gamma_weights())
    assert w[:5] == ((1.0,) * 36, "vector36", 1e-9, 1e6, "") and w[5].startswith(
        "positive weights w of Gamma"
    )


@pytest.mark.parametrize("cid", C.names())
def test_jacobian_blocks_have_the_documented_shapes(cid: str) -> None:
    """d tau / d(q, dq, z): (6, 6), (6, 6), (6, n_states); the state partials (n, 6), (n, 6),
    (n, n) (Controller.jacobian, Controller.state_jacobian)."""
    c = C.make(cid)
    q0 = c.default_q0()
    c.reset(q0, np.zeros(6))
    n = c.n_states
    q, dq, z = q0 + 0.05, np.full(6, 0.1), c.initial_state(q0, np.zeros(6))
    assert z.shape == (n,)
    assert [b.shape for b in c.jacobian(1.0, q, dq, z)] == [(6, 6), (6, 6), (6, n)]
    assert [b.shape for b in c.state_jacobian(1.0, q, dq, z)] == [(n, 6), (n, 6), (n, n)]
    assert c.state_derivative(1.0, q, dq, z).shape == (n,)


def test_task_pd_joint_damping_on_the_grid() -> None:
    """u = Jv^T [Kp (p_d - p) - Kd Jv dq] + g(q) - kd_joint dq, row by row on the grid."""
    robot = ur5core.UR5()
    c = C.make("task_pd", kd_joint=3.0, kd=15.0, kp=120.0)
    c.reset(np.array(C.Q0_CARTESIAN), np.zeros(6))
    Q = np.array([Q_STAR, Q_STAR + 0.2])
    dQ = np.array([np.full(6, 0.4), np.full(6, -0.3)])
    U = c.torque(np.zeros(2), Q, dQ, np.zeros((2, 0)))
    for k in range(2):
        Jv = robot.jacobian(Q[k])[:3]
        f = 120.0 * (np.array([0.1, 0.2, 0.3]) - robot.fk(Q[k])[:3, 3]) - 15.0 * Jv @ dQ[k]
        want = Jv.T @ f + robot.gravity(Q[k]) - 3.0 * dQ[k]
        np.testing.assert_allclose(U[k], want, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("where", ["just_below_threshold", "between_bound_and_threshold"])
def test_io_fbl_grid_rows_at_the_damping_threshold(where: str) -> None:
    """The grid picks J^-1 for rows whose lower bound 1 / |J^-1|_F of s_min reaches eps and
    the damped inverse for the others; either way a row's torque is the law's: M J# (Kp e) + g
    at rest, with J# damped exactly when s_min < eps. Two thresholds probe the two sides:
    s_min just below eps (damped), and eps between the bound and s_min (not damped, although
    the bound cannot tell)."""
    robot = ur5core.UR5()
    q = np.array([0.2, -1.3, 1.5, -0.8, 0.03, 0.3])
    J = robot.jacobian(q)
    s_min = np.linalg.svd(J, compute_uv=False)[-1]
    bound = 1.0 / np.linalg.norm(np.linalg.inv(J))
    assert 0.99 * s_min < bound < s_min
    eps = s_min / 0.9 if where == "just_below_threshold" else 0.5 * (bound + s_min)
    c = C.make("io_fbl", kp=80.0, damping=0.05, singular_threshold=float(eps))
    q0 = np.array(C.Q0_CARTESIAN)
    c.reset(q0, np.zeros(6))
    R_d = robot.fk(q0)[:3, :3]
    p_d = np.asarray(c.params.p_d, dtype=float)
    want = io_fbl_reference(robot, q, np.zeros(6), p_d, R_d, 80.0, c.params.kd, 0.05, eps)
    rows = np.array([q, Q_STAR])
    U = c.torque(np.zeros(2), rows, np.zeros((2, 6)), np.zeros((2, 0)))
    np.testing.assert_allclose(U[0], want, rtol=1e-7, atol=1e-7)
    np.testing.assert_allclose(c.torque(0.0, q, np.zeros(6), Z0), want, rtol=1e-7, atol=1e-7)
