"""Controllers: registry, parameter schemas and validation, and each law against theory.

The laws are checked against independent computations: finite differences (Jacobians,
dJ/dt), the forward dynamics (feedback linearization must give the commanded acceleration),
the batched numpy kinematics against the Pinocchio hot path, and the ILC bound against a
finite-difference gravity gradient.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import ur5core
from ur5core import controllers as C
from ur5core import kinematics
from ur5core.params import UR5Params
from ur5core.transforms import COS_SIN_MIN

from .helpers import gravity_gradient_norm_fd

IDS = (
    "pd",
    "pd_gravity",
    "pd_gravity_inexact",
    "pd_gravity_desired",
    "pid",
    "ilc_gravity",
    "ffw_pd",
    "ffw_variable_pd",
    "fbl_pd",
    "fbl_pid",
    "task_p_joint_d",
    "task_pd",
    "io_fbl",
)
ADAPTIVE = ("adaptive_gravity", "adaptive_slotine_li")  # beyond the report (test_adaptive.py)


def _state(rng: np.random.Generator, c: C.Controller) -> tuple:
    q0 = c.default_q0()
    q = q0 + rng.uniform(-0.4, 0.4, 6)
    dq = rng.uniform(-0.5, 0.5, 6)
    z = rng.uniform(-0.1, 0.1, c.n_states)
    return q0, q, dq, z


def test_names_and_catalog() -> None:
    assert C.names() == IDS + ADAPTIVE
    infos = C.catalog()
    assert tuple(i.id for i in infos) == IDS + ADAPTIVE
    sections = [i.section for i in infos]
    assert sections == [
        "4.1.1", "4.1.2", "4.1.3", "4.1.4", "4.1.5", "4.1.6",
        "4.2.1", "4.2.2", "4.2.3", "4.2.4", "4.3.1", "4.3.2", "4.3.3", "4.1.7", "4.2.5",
    ]  # fmt: skip
    fam = {i.id: i.family for i in infos}
    assert fam["pid"] == "regulation" and fam["fbl_pd"] == "tracking"
    assert fam["io_fbl"] == "cartesian"
    assert C.describe("pd_gravity").model_based and not C.describe("pid").model_based
    assert C.describe("ilc_gravity").reference == "joint_setpoint"
    assert C.describe("ffw_pd").reference == "joint_trajectory"
    assert C.describe("task_pd").reference == "cartesian_point"
    json.dumps([i.to_dict() for i in infos])  # JSON-friendly


def test_report_defaults() -> None:
    d = C.describe("pd").defaults()
    assert d["kp"] == 300.0 and d["kd"] == 20.0
    np.testing.assert_allclose(d["qd"], [math.pi / 4, math.pi / 2, math.pi / 8, math.pi / 3,
                                         math.pi / 4, math.pi / 5])  # fmt: skip
    assert C.describe("pid").defaults()["ki"] == 50.0
    ilc = C.describe("ilc_gravity").defaults()
    assert ilc["gamma"] == 3.0 and ilc["period"] == 2.5
    assert C.describe("fbl_pid").defaults()["ki"] == 1000.0
    assert C.describe("task_pd").defaults()["kp"] == 200.0
    assert C.describe("task_p_joint_d").defaults()["kp"] == 2000.0
    np.testing.assert_allclose(C.describe("io_fbl").defaults()["p_d"], [0.1, 0.2, 0.3])


@pytest.mark.parametrize("cid", IDS + ADAPTIVE)
def test_json_schema_is_consistent(cid: str) -> None:
    info = C.describe(cid)
    schema = info.json_schema()
    assert schema["type"] == "object" and schema["additionalProperties"] is False
    assert set(schema["properties"]) == {p.name for p in info.params}
    for p in info.params:
        prop = schema["properties"][p.name]
        assert prop["type"] in ("number", "integer", "boolean", "array")
        assert prop["description"]
        if prop["type"] == "array":
            # The length is the one the kind declares ("vector6", "vector3", "vector36"),
            # and the default has it too.
            assert p.kind.startswith("vector")
            n = int(p.kind.removeprefix("vector"))
            assert prop["minItems"] == prop["maxItems"] == n == len(p.default)
            lo, hi = prop["items"]["minimum"], prop["items"]["maximum"]
            assert all(lo <= x <= hi for x in prop["default"])
        elif prop["type"] == "number":
            assert math.isfinite(prop["minimum"]) and math.isfinite(prop["maximum"])
            assert prop["minimum"] <= prop["default"] <= prop["maximum"]
    # Every default round-trips through make().
    C.make(cid, **info.defaults())


@pytest.mark.parametrize(
    ("cid", "kwargs", "name"),
    [
        ("pd", {"kp": -1.0}, "kp"),
        ("pd", {"kp": 2e5}, "kp"),
        ("pd", {"kd": float("nan")}, "kd"),
        ("pd", {"kp": "300"}, "kp"),
        ("pd", {"kp": True}, "kp"),
        ("pd", {"qd": [0.0] * 5}, "qd"),
        ("pd", {"qd": [0.0, 0.0, 0.0, 0.0, 0.0, 100.0]}, "qd"),
        ("pd", {"kpp": 1.0}, "kpp"),
        ("ilc_gravity", {"period": 0.0}, "period"),
        ("task_pd", {"p_d": [0.1, 0.2]}, "p_d"),
        ("fbl_pid", {"ki": -5.0}, "ki"),
    ],
)
def test_bad_parameters_raise(cid: str, kwargs: dict, name: str) -> None:
    with pytest.raises(ur5core.InvalidParameterError) as err:
        C.make(cid, **kwargs)
    assert name in str(err.value)


def test_unknown_controller_lists_ids() -> None:
    with pytest.raises(ur5core.UnknownNameError) as err:
        C.make("lqr")
    assert "pd_gravity" in str(err.value)
    with pytest.raises(ur5core.UR5Error):
        C.describe("nope")
    with pytest.raises(ur5core.UR5Error):
        C.make("pd", model="heavy")


@pytest.mark.parametrize("cid", IDS + ADAPTIVE)
def test_batched_torque_equals_hot_path(cid: str, rng: np.random.Generator) -> None:
    c = C.make(cid)
    q0, *_ = _state(rng, c)
    c.reset(q0, np.zeros(6))
    # 12 rows: 72 angles, enough for the batch's half-angle cos_sin (COS_SIN_MIN)
    states = [_state(rng, c) for _ in range(12)]
    t = np.array([0.3, 1.1, 2.5, 4.9, 6.0, 0.0, 0.7, 1.9, 3.3, 4.1, 5.5, 7.2])
    Q = np.array([s[1] for s in states])
    assert Q.size >= COS_SIN_MIN
    dQ = np.array([s[2] for s in states])
    Z = np.array([s[3] for s in states]).reshape(12, c.n_states)
    batch = c.torque(t, Q, dQ, Z)
    single = np.array([c.torque(float(t[k]), Q[k], dQ[k], Z[k]) for k in range(12)])
    # The Cartesian batch uses ur5core's numpy kinematics, the hot path Pinocchio's frames.
    np.testing.assert_allclose(batch, single, rtol=1e-10, atol=1e-9)


# Laws whose jacobian() is exact (the others give the stiff solver an approximation).
EXACT_JACOBIAN = ("pd", "pd_gravity", "pd_gravity_inexact", "pd_gravity_desired", "pid",
                  "ilc_gravity", "ffw_pd", "ffw_variable_pd", "fbl_pd", "fbl_pid")  # fmt: skip


@pytest.mark.parametrize("cid", EXACT_JACOBIAN)
def test_jacobian_matches_finite_differences(cid: str, rng: np.random.Generator) -> None:
    c = C.make(cid)
    q0, q, dq, z = _state(rng, c)
    c.reset(q0, np.zeros(6))
    t = 2.0
    tq, tdq, tz = c.jacobian(t, q, dq, z)
    h = 1e-6
    for k in range(6):
        d = np.zeros(6)
        d[k] = h
        fq = (c.torque(t, q + d, dq, z) - c.torque(t, q - d, dq, z)) / (2 * h)
        fv = (c.torque(t, q, dq + d, z) - c.torque(t, q, dq - d, z)) / (2 * h)
        np.testing.assert_allclose(tq[:, k], fq, rtol=1e-6, atol=1e-4)
        np.testing.assert_allclose(tdq[:, k], fv, rtol=1e-6, atol=1e-4)
        if c.n_states:
            fz = (c.torque(t, q, dq, z + d) - c.torque(t, q, dq, z - d)) / (2 * h)
            np.testing.assert_allclose(tz[:, k], fz, rtol=1e-6, atol=1e-4)


def test_computed_torque_gives_the_commanded_acceleration(
    robot: ur5core.UR5, rng: np.random.Generator
) -> None:
    """fbl_pd with an exact model: ddq = ddqd + Kp e + Kd de (forward dynamics)."""
    c = C.make("fbl_pd")
    c.reset(np.zeros(6), np.zeros(6))
    q, dq = rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6)
    t = 2.2
    qd, dqd, ddqd = ur5core.trajectory.JointInterpolation(
        np.zeros(6), np.array(C.describe("fbl_pd").defaults()["qf"]), 5.0
    ).evaluate(t)
    ddq = robot.forward_dynamics(q, dq, c.torque(t, q, dq, np.zeros(0)))
    np.testing.assert_allclose(ddq, ddqd + 300.0 * (qd - q) + 20.0 * (dqd - dq), atol=1e-8)


def test_io_fbl_linearizes_the_pose(robot: ur5core.UR5, rng: np.random.Generator) -> None:
    """With an exact model the flange obeys xdd = Kp e - Kd xd (dJ/dt by finite differences)."""
    c = C.make("io_fbl", kp=100.0, kd=20.0)
    q0 = np.array(C.Q0_CARTESIAN)
    c.reset(q0, np.zeros(6))
    q, dq = q0 + rng.uniform(-0.2, 0.2, 6), rng.uniform(-0.5, 0.5, 6)
    ddq = robot.forward_dynamics(q, dq, c.torque(0.0, q, dq, np.zeros(0)))
    h = 1e-6
    Jdot = (robot.jacobian(q + h * dq) - robot.jacobian(q - h * dq)) / (2 * h)
    J = robot.jacobian(q)
    xdd = J @ ddq + Jdot @ dq
    T, T0 = robot.fk(q), robot.fk(q0)
    from scipy.spatial.transform import Rotation

    e_o = Rotation.from_matrix(T0[:3, :3] @ T[:3, :3].T).as_rotvec()
    e = np.r_[np.array([0.1, 0.2, 0.3]) - T[:3, 3], e_o]
    np.testing.assert_allclose(xdd, 100.0 * e - 20.0 * (J @ dq), atol=1e-6)


def test_pd_gravity_at_rest_on_target_is_gravity(robot: ur5core.UR5) -> None:
    c = C.make("pd_gravity_inexact", gravity_scale=0.9)
    c.reset(np.zeros(6), np.zeros(6))
    qd = np.array(C.describe("pd").defaults()["qd"])
    np.testing.assert_allclose(c.torque(0.0, qd, np.zeros(6), np.zeros(0)),
                               0.9 * robot.gravity(qd), atol=1e-12)  # fmt: skip


def test_model_error_enters_the_law(robot: ur5core.UR5) -> None:
    heavy = UR5Params().with_payload(2.0)
    c = C.make("pd_gravity", model=heavy)
    c.reset(np.zeros(6), np.zeros(6))
    q = np.array([0.1, -1.0, 1.2, 0.3, 0.5, 0.0])
    g_heavy = ur5core.UR5(heavy).gravity(q)
    u = c.torque(0.0, q, np.zeros(6), np.zeros(0))
    np.testing.assert_allclose(u - 300.0 * (c._qd - q), g_heavy, atol=1e-10)
    assert np.linalg.norm(g_heavy - robot.gravity(q)) > 1.0


def test_ilc_bound_against_finite_differences(robot: ur5core.UR5) -> None:
    b = C.ilc_bound(UR5Params(), gamma=3.0)
    assert b.kp_min == b.alpha and b.gamma_min == 2.0

    assert gravity_gradient_norm_fd(robot, np.array(b.q_argmax)) == pytest.approx(b.alpha, rel=1e-6)
    rng = np.random.default_rng(7)
    samples = [gravity_gradient_norm_fd(robot, q) for q in rng.uniform(-np.pi, np.pi, (200, 6))]
    assert max(samples) <= b.alpha * (1 + 1e-6)
    # The gravity gradient is bounded by sum_i m_i |g| * reach^2-type terms: a sanity range.
    assert 30.0 < b.alpha < 120.0
    # The report's "about 280": our bound is far lower, so Kp = 250 also satisfies it.
    assert b.satisfied(300.0) and b.satisfied(250.0)
    assert not C.ilc_bound(UR5Params(), gamma=1.5).satisfied(300.0)
    assert b.contraction(300.0) == pytest.approx(b.alpha / (900.0 - b.alpha))


def test_cartesian_hot_path_kinematics(robot: ur5core.UR5, rng: np.random.Generator) -> None:
    c = C.make("task_pd")
    q = rng.uniform(-2, 2, 6)
    p, R, J = c._pose_jacobian(q)
    np.testing.assert_allclose(p, kinematics.fk(robot.params, q)[:3, 3], atol=1e-12)
    np.testing.assert_allclose(J, kinematics.jacobian(robot.params, q), atol=1e-12)


# -- every law against DESIGN.md's formula, built from independent pieces ----------------------

# A controller model that differs from the nominal plant in M, C and g (the hats must be used).
HAT = UR5Params().scaled(mass=1.2, inertia=0.8).with_payload(1.0, [0.0, 0.01, 0.04])


def _expected_torque(cid: str, c: C.Controller, t: float, q, dq, z, q0) -> np.ndarray:
    """DESIGN.md's control law from M, C, g of the hat model (separate algorithms), the numpy
    kinematics and the trajectory module; never through the controller's own code path."""
    hat = ur5core.UR5(HAT)
    p = C.describe(cid).defaults()
    p.update(c.params.to_dict())
    kp, kd = p["kp"], p["kd"]
    if C.describe(cid).family == "regulation":
        qd = np.array(p["qd"])
        e = qd - q
        base = kp * e - kd * dq
        if cid == "pd":
            return base
        if cid == "pd_gravity":
            return base + hat.gravity(q)
        if cid == "pd_gravity_inexact":
            return base + p["gravity_scale"] * hat.gravity(q)
        if cid == "pd_gravity_desired":
            return base + hat.gravity(qd)
        if cid == "pid":
            return base + p["ki"] * z
        if cid == "ilc_gravity":  # before any update: u_hat_0 = 0
            return p["gamma"] * kp * e - kd * dq
    if C.describe(cid).family == "tracking":
        traj = ur5core.trajectory.JointInterpolation(q0, np.array(p["qf"]), 5.0, "quintic")
        qd, dqd, ddqd = (np.asarray(x) for x in traj.evaluate(t))
        e, de = qd - q, dqd - dq
        u_d = hat.mass_matrix(qd) @ ddqd + hat.coriolis(qd, dqd) @ dqd + hat.gravity(qd)
        n = hat.coriolis(q, dq) @ dq + hat.gravity(q)
        if cid == "ffw_pd":
            return u_d + kp * e + kd * de
        if cid == "ffw_variable_pd":
            return u_d + hat.mass_matrix(qd) @ (kp * e + kd * de)
        if cid == "fbl_pd":
            return hat.mass_matrix(q) @ (ddqd + kp * e + kd * de) + n
        if cid == "fbl_pid":
            return hat.mass_matrix(q) @ (ddqd + kp * e + kd * de + p["ki"] * z) + n
    p_d = np.array(p["p_d"])
    pos = kinematics.fk(HAT, q)[:3, 3]
    J = kinematics.jacobian(HAT, q)
    Jv = J[:3]
    if cid == "task_p_joint_d":
        return Jv.T @ (kp * (p_d - pos)) - kd * dq + hat.gravity(q)
    if cid == "task_pd":
        return Jv.T @ (kp * (p_d - pos) - kd * (Jv @ dq)) + hat.gravity(q) - p["kd_joint"] * dq
    assert cid == "io_fbl"
    from scipy.spatial.transform import Rotation

    h = 1e-6
    Jdot = (kinematics.jacobian(HAT, q + h * dq) - kinematics.jacobian(HAT, q - h * dq)) / (2 * h)
    R0, R = kinematics.fk(HAT, q0)[:3, :3], kinematics.fk(HAT, q)[:3, :3]
    x_err = np.r_[p_d - pos, Rotation.from_matrix(R0 @ R.T).as_rotvec()]
    a = kp * x_err - kd * (J @ dq)  # set-point: dx_d = ddx_d = 0
    n = hat.coriolis(q, dq) @ dq + hat.gravity(q)
    return hat.mass_matrix(q) @ np.linalg.solve(J, a - Jdot @ dq) + n


@pytest.mark.parametrize("cid", IDS)
def test_law_is_designs_formula_with_the_hat_model(cid: str, rng: np.random.Generator) -> None:
    extra = {"kd_joint": 0.7} if cid == "task_pd" else {}
    c = C.make(cid, model=HAT, **extra)
    q0 = c.default_q0()
    c.reset(q0, np.zeros(6))
    t = 2.2
    for _ in range(3):
        _, q, dq, z = _state(rng, c)
        got = c.torque(t, q, dq, z)
        want = _expected_torque(cid, c, t, q, dq, z, q0)
        np.testing.assert_allclose(got, want, rtol=1e-7, atol=1e-7)
    # The hat model matters: the nominal model gives another torque (except the model-free).
    if C.describe(cid).model_based:
        nominal = C.make(cid, **extra)
        nominal.reset(q0, np.zeros(6))
        assert np.max(np.abs(nominal.torque(t, q, dq, z) - got)) > 1e-3


def test_ilc_update_learns_the_feedforward(rng: np.random.Generator) -> None:
    """u_hat_i = gamma Kp (qd - q_i) + u_hat_{i-1}, u_hat_0 = 0, applied from the update on."""
    c = C.make("ilc_gravity", kp=300.0, gamma=3.0)
    c.reset(np.zeros(6), np.zeros(6))
    qd = np.array(C.describe("ilc_gravity").defaults()["qd"])
    q1, q2 = qd + rng.normal(0, 0.01, 6), qd + rng.normal(0, 0.01, 6)
    c.update(2.5, q1, np.zeros(6), np.zeros(0))
    c.update(5.0, q2, np.zeros(6), np.zeros(0))
    u_hat = 900.0 * (qd - q1) + 900.0 * (qd - q2)
    q, dq = rng.normal(0, 1, 6), rng.normal(0, 1, 6)
    np.testing.assert_allclose(
        c.torque(6.0, q, dq, np.zeros(0)), 900.0 * (qd - q) - 20.0 * dq + u_hat, atol=1e-10
    )
    assert c.update_times(10.0) == (2.5, 5.0, 7.5)
    c.reset(np.zeros(6), np.zeros(6))  # a new run forgets what the last one learnt
    np.testing.assert_allclose(c.torque(0.0, qd, np.zeros(6), np.zeros(0)), 0.0, atol=1e-12)


@pytest.mark.parametrize(
    "kwargs",
    [{"gamma": "x"}, {"gamma": -1.0}, {"samples": 0}, {"samples": float("inf")},
     {"seed": "x"}, {"seed": -1}, {"params": "ur5"}],
)  # fmt: skip
def test_ilc_bound_bad_arguments_raise(kwargs: dict) -> None:
    with pytest.raises(ur5core.UR5Error):
        C.ilc_bound(**kwargs)


def test_integer_parameter_kind_rejects_non_integers() -> None:
    from ur5core.controllers.params import ParamInfo

    info = ParamInfo("n", "int", 1, 0, 10, "", "a count")
    assert info.validate(3) == 3 and info.validate(4.0) == 4
    for bad in (float("inf"), float("nan"), 2.5, 11, "3", True):
        with pytest.raises(ur5core.InvalidParameterError):
            info.validate(bad)
