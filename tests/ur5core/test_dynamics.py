"""Dynamics against independent references: the report's formulas built from our own DH
frames, finite differences, physical laws and Pinocchio's model of the official URDF."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp

import ur5core
from ur5core import dynamics, kinematics
from ur5core.dynamics import FRICTION_EPS, RigidBodyModel, build_model

from .helpers import RZ_PI, elementary_frames, random_states

P = ur5core.UR5Params()


# -- independent references built from ur5core.kinematics.frames -------------------------


def com_jacobians(params: ur5core.UR5Params, q: np.ndarray):
    """COM positions p_ci (6, 3), rotations R_i (6, 3, 3) and Jacobians J_Li, J_Ai (6, 3, 6)."""
    F = kinematics.frames(params, q)
    z = F[:6, :3, 2]
    o = F[:6, :3, 3]
    R = F[1:, :3, :3]
    p_c = F[1:, :3, 3] + np.einsum("kij,kj->ki", R, params.coms)
    J_L = np.zeros((6, 3, 6))
    J_A = np.zeros((6, 3, 6))
    for i in range(6):
        for j in range(i + 1):
            J_L[i, :, j] = np.cross(z[j], p_c[i] - o[j])
            J_A[i, :, j] = z[j]
    return p_c, R, J_L, J_A


def mass_matrix_reference(params: ur5core.UR5Params, q: np.ndarray) -> np.ndarray:
    """Section 3.1: sum_i m_i J_Li^T J_Li + J_Ai^T R_i I_i R_i^T J_Ai, plus the armature."""
    _, R, J_L, J_A = com_jacobians(params, q)
    M = np.diag(params.armature).astype(float)
    for i in range(6):
        I_world = R[i] @ params.inertias[i] @ R[i].T
        M += params.masses[i] * J_L[i].T @ J_L[i] + J_A[i].T @ I_world @ J_A[i]
    return M


def potential_reference(params: ur5core.UR5Params, q: np.ndarray) -> float:
    p_c, *_ = com_jacobians(params, q)
    return float(-np.sum(params.masses * (p_c @ params.gravity)))


def kinetic_reference(params: ur5core.UR5Params, q: np.ndarray, dq: np.ndarray) -> float:
    _, R, J_L, J_A = com_jacobians(params, q)
    T = 0.5 * float(params.armature @ dq**2)
    for i in range(6):
        v, w = J_L[i] @ dq, J_A[i] @ dq
        T += 0.5 * params.masses[i] * v @ v + 0.5 * w @ (R[i] @ params.inertias[i] @ R[i].T) @ w
    return T


@pytest.fixture(scope="module")
def dyn() -> RigidBodyModel:
    return RigidBodyModel(P)


# -- M, g, V, T -------------------------------------------------------------------------------


def test_mass_matrix_equals_report_formula(dyn, rng):
    q, _, _ = random_states(rng, 20)
    M = dyn.mass_matrix(q)
    for k in range(len(q)):
        np.testing.assert_allclose(M[k], mass_matrix_reference(P, q[k]), rtol=0, atol=1e-12)


def test_mass_matrix_with_armature_and_offsets(rng):
    params = P.replace(armature=[0.1, 0.2, 0.3, 0.04, 0.05, 0.06], theta_offset=rng.normal(0, 1, 6))
    model = RigidBodyModel(params)
    q, _, _ = random_states(rng, 5)
    for k in range(len(q)):
        np.testing.assert_allclose(
            model.mass_matrix(q[k]), mass_matrix_reference(params, q[k]), rtol=0, atol=1e-12
        )
        np.testing.assert_allclose(
            model.flange_pose(q[k]), kinematics.fk(params, q[k]), rtol=0, atol=1e-12
        )


def test_armature_adds_its_reflected_inertia_torque(rng):
    """A motor inertia I_a on each joint adds I_a ddq to the torque and nothing else."""
    armature = np.array([0.4, 0.4, 0.4, 0.1, 0.1, 0.1])
    geared = RigidBodyModel(P.replace(armature=armature))
    plain = RigidBodyModel(P)
    q, dq, ddq = random_states(rng, 20)
    tau = geared.inverse_dynamics(q, dq, ddq)
    np.testing.assert_allclose(
        tau - plain.inverse_dynamics(q, dq, ddq), armature * ddq, rtol=0, atol=1e-10
    )
    np.testing.assert_allclose(geared.forward_dynamics(q, dq, tau), ddq, rtol=0, atol=1e-9)
    np.testing.assert_allclose(
        geared.nonlinear_effects(q, dq), plain.nonlinear_effects(q, dq), rtol=0, atol=1e-10
    )
    for k in range(3):
        np.testing.assert_allclose(geared.aba_unchecked(q[k], dq[k], tau[k]), ddq[k], atol=1e-9)


def test_mass_matrix_symmetric_positive_definite(dyn, rng):
    q, _, _ = random_states(rng, 200)
    M = dyn.mass_matrix(q)
    np.testing.assert_array_equal(M, np.swapaxes(M, -1, -2))
    assert np.linalg.eigvalsh(M).min() > 1e-6


def test_potential_energy_equals_sum_of_link_heights(dyn, rng):
    q, _, _ = random_states(rng, 20)
    V = dyn.potential_energy(q)
    np.testing.assert_allclose(V, [potential_reference(P, x) for x in q], rtol=0, atol=1e-12)


def test_gravity_is_gradient_of_potential(dyn, rng):
    """Section 3.3: g = dV/dq, central differences of the independent V."""
    h = 1e-6
    for q in random_states(rng, 10)[0]:
        grad = np.array(
            [
                (potential_reference(P, q + h * e) - potential_reference(P, q - h * e)) / (2 * h)
                for e in np.eye(6)
            ]
        )
        np.testing.assert_allclose(dyn.gravity(q), grad, rtol=0, atol=1e-7)


def test_gravity_is_static_inverse_dynamics_torque(dyn, rng):
    q, _, _ = random_states(rng, 10)
    np.testing.assert_allclose(
        dyn.inverse_dynamics(q, np.zeros(6), np.zeros(6)), dyn.gravity(q), rtol=0, atol=1e-12
    )


def test_kinetic_energy_matches_link_sum(rng):
    params = P.replace(armature=[0.01] * 6)
    model = RigidBodyModel(params)
    q, dq, _ = random_states(rng, 10)
    np.testing.assert_allclose(
        model.kinetic_energy(q, dq),
        [kinetic_reference(params, a, b) for a, b in zip(q, dq, strict=True)],
        rtol=1e-12,
        atol=1e-12,
    )


# -- C --------------------------------------------------------------------------------------


def test_mdot_minus_2c_is_skew(dyn, rng):
    h = 1e-6
    q, dq, _ = random_states(rng, 20)
    for a, b in zip(q, dq, strict=True):
        Mdot = (mass_matrix_reference(P, a + h * b) - mass_matrix_reference(P, a - h * b)) / (2 * h)
        S = Mdot - 2 * dyn.coriolis(a, b)
        np.testing.assert_allclose(S, -S.T, rtol=0, atol=1e-7)


def test_coriolis_is_christoffel_matrix(dyn, rng):
    """Section 3.2: C_kj = sum_i (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k) dq_i / 2."""
    h = 1e-6
    q, dq, _ = random_states(rng, 5)
    for a, b in zip(q, dq, strict=True):
        dM = np.array(
            [
                (mass_matrix_reference(P, a + h * e) - mass_matrix_reference(P, a - h * e))
                / (2 * h)
                for e in np.eye(6)
            ]
        )  # dM[i] = dM/dq_i
        c = 0.5 * (
            np.einsum("ikj->kji", dM) + np.einsum("jki->kji", dM) - np.einsum("kij->kji", dM)
        )  # c[k, j, i]
        C_ref = np.einsum("kji,i->kj", c, b)
        np.testing.assert_allclose(dyn.coriolis(a, b), C_ref, rtol=0, atol=1e-7)


def test_equation_of_motion(dyn, rng):
    """tau = M ddq + C dq + g, each term from its own algorithm."""
    q, dq, ddq = random_states(rng, 50)
    lhs = (
        np.einsum("nij,nj->ni", dyn.mass_matrix(q), ddq)
        + np.einsum("nij,nj->ni", dyn.coriolis(q, dq), dq)
        + dyn.gravity(q)
    )
    np.testing.assert_allclose(dyn.inverse_dynamics(q, dq, ddq), lhs, rtol=0, atol=1e-10)
    np.testing.assert_allclose(
        dyn.nonlinear_effects(q, dq),
        lhs - np.einsum("nij,nj->ni", dyn.mass_matrix(q), ddq),
        rtol=0,
        atol=1e-10,
    )


# -- ID / FD, friction ----------------------------------------------------------------------


def test_inverse_and_forward_dynamics_are_inverses(dyn, rng):
    q, dq, ddq = random_states(rng, 100)
    tau = dyn.inverse_dynamics(q, dq, ddq)
    np.testing.assert_allclose(dyn.forward_dynamics(q, dq, tau), ddq, rtol=0, atol=1e-9)


def test_friction_enters_inverse_and_forward_dynamics(rng):
    fv = np.array([0.5, 0.4, 0.3, 0.2, 0.1, 0.05])
    fc = np.array([2.0, 2.0, 1.5, 0.5, 0.5, 0.3])
    model = RigidBodyModel(P.replace(friction_viscous=fv, friction_coulomb=fc))
    plain = RigidBodyModel(P)
    q, dq, ddq = random_states(rng, 30)
    tau_f = fv * dq + fc * np.tanh(dq / FRICTION_EPS)
    np.testing.assert_allclose(
        model.inverse_dynamics(q, dq, ddq) - plain.inverse_dynamics(q, dq, ddq),
        tau_f,
        rtol=0,
        atol=1e-10,
    )
    tau = model.inverse_dynamics(q, dq, ddq)
    np.testing.assert_allclose(model.forward_dynamics(q, dq, tau), ddq, rtol=0, atol=1e-9)
    np.testing.assert_allclose(
        model.nonlinear_effects(q, dq) - plain.nonlinear_effects(q, dq), tau_f, atol=1e-10
    )
    # the single-configuration paths add the same friction
    for k in range(3):
        np.testing.assert_allclose(model.rnea_unchecked(q[k], dq[k], ddq[k]), tau[k], atol=1e-10)
        np.testing.assert_allclose(model.aba_unchecked(q[k], dq[k], tau[k]), ddq[k], atol=1e-9)
        np.testing.assert_allclose(model.inverse_dynamics(q[k], dq[k], ddq[k]), tau[k], atol=1e-10)
        np.testing.assert_allclose(model.forward_dynamics(q[k], dq[k], tau[k]), ddq[k], atol=1e-9)
        np.testing.assert_allclose(
            model.nle_unchecked(q[k], dq[k]) - plain.nle_unchecked(q[k], dq[k]),
            tau_f[k],
            atol=1e-10,
        )
        np.testing.assert_allclose(
            model.nonlinear_effects(q[k], dq[k]), plain.nonlinear_effects(q[k], dq[k]) + tau_f[k]
        )
    # friction is dissipative
    assert np.all(np.einsum("ni,ni->n", tau_f, dq) >= 0)


def test_friction_follows_the_documented_law(rng):
    """tau_f = fv dq + fc tanh(dq / eps), written out joint by joint with math.tanh; the
    documented shape of the smooth Coulomb term (76 % at eps, 99.9 % at 4 eps)."""
    fv = np.array([0.5, 0.4, 0.3, 0.2, 0.1, 0.05])
    fc = np.array([2.0, 2.0, 1.5, 0.5, 0.5, 0.3])
    model = RigidBodyModel(P.replace(friction_viscous=fv, friction_coulomb=fc))
    assert model.has_friction and not RigidBodyModel(P).has_friction
    dq = rng.uniform(-0.1, 0.1, (4, 5, 6))
    expected = np.empty_like(dq)
    for idx in np.ndindex(dq.shape[:-1]):
        for j in range(6):
            v = float(dq[idx][j])
            expected[idx][j] = fv[j] * v + fc[j] * math.tanh(v / 1e-2)
    np.testing.assert_allclose(model.friction(dq), expected, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(model.friction(dq[0, 0]), expected[0, 0], rtol=1e-14, atol=1e-15)
    np.testing.assert_array_equal(model.friction_unchecked(dq), model.friction(dq))
    coulomb_only = RigidBodyModel(P.replace(friction_coulomb=np.ones(6)))
    share = coulomb_only.friction(np.array([1e-2, 4e-2, -1e-2, 0.0, 1.0, -1.0]))
    np.testing.assert_allclose(share[:3], [0.7616, 0.9993, -0.7616], atol=1e-4)
    np.testing.assert_array_equal(share[3:], [0.0, 1.0, -1.0])
    np.testing.assert_array_equal(RigidBodyModel(P).friction(dq), np.zeros_like(dq))


def test_one_kind_of_friction_alone_enters_the_dynamics(rng):
    """Viscous friction alone, then Coulomb friction alone: each model has friction, and its
    inverse dynamics is the rigid one plus ``fv dq`` or ``fc tanh(dq / 0.01)`` (the module's
    law written out), on the batch and the single-configuration paths."""
    q, dq, ddq = random_states(rng, 5)
    rigid = RigidBodyModel(P).inverse_dynamics(q, dq, ddq)
    fv = np.array([0.5, 0.4, 0.3, 0.2, 0.1, 0.05])
    fc = np.array([2.0, 2.0, 1.5, 0.5, 0.5, 0.3])
    cases = (("friction_viscous", fv, fv * dq), ("friction_coulomb", fc, fc * np.tanh(dq / 1e-2)))
    for kind, coefficients, law in cases:
        model = RigidBodyModel(P.replace(**{kind: coefficients}))
        assert model.has_friction, kind
        np.testing.assert_allclose(model.inverse_dynamics(q, dq, ddq) - rigid, law, atol=1e-10)
        single = model.inverse_dynamics(q[0], dq[0], ddq[0])
        np.testing.assert_allclose(single - rigid[0], law[0], atol=1e-10)


def test_friction_slope_against_finite_differences(rng):
    fv = np.array([0.5, 0.4, 0.3, 0.2, 0.1, 0.05])
    fc = np.array([2.0, 2.0, 1.5, 0.5, 0.5, 0.3])
    model = RigidBodyModel(P.replace(friction_viscous=fv, friction_coulomb=fc))
    dq = np.concatenate([rng.uniform(-0.05, 0.05, (20, 6)), rng.uniform(-2.0, 2.0, (20, 6))])
    h = 1e-7
    numeric = np.empty_like(dq)
    for j in range(6):
        step = np.zeros(6)
        step[j] = h
        numeric[:, j] = (model.friction(dq + step)[:, j] - model.friction(dq - step)[:, j]) / (
            2 * h
        )
        # friction acts joint by joint: the other joints' torques do not move
        others = np.arange(6) != j
        np.testing.assert_array_equal(
            model.friction(dq + step)[:, others], model.friction(dq)[:, others]
        )
    slope = model.friction_slope(dq)
    assert slope.shape == (40, 6)
    np.testing.assert_allclose(slope, numeric, rtol=1e-6, atol=1e-6)
    np.testing.assert_array_equal(model.friction_slope_unchecked(dq), slope)
    np.testing.assert_allclose(model.friction_slope(np.zeros(6)), fv + fc / FRICTION_EPS)


def test_unchecked_paths_agree_with_formulas(dyn, rng):
    q, dq, ddq = random_states(rng, 5)
    for a, b, c in zip(q, dq, ddq, strict=True):
        M = mass_matrix_reference(P, a)
        np.testing.assert_allclose(dyn.crba_unchecked(a), M, atol=1e-12)
        np.testing.assert_allclose(dyn.gravity_unchecked(a), dyn.gravity(a[None])[0], atol=1e-12)
        n = dyn.nle_unchecked(a, b)
        np.testing.assert_allclose(dyn.coriolis_unchecked(a, b) @ b + dyn.gravity(a), n, atol=1e-10)
        tau = dyn.rnea_unchecked(a, b, c)
        np.testing.assert_allclose(tau, M @ c + n, atol=1e-10)
        np.testing.assert_allclose(dyn.aba_unchecked(a, b, tau), c, atol=1e-9)


def test_returned_arrays_are_not_views_of_the_workspace(dyn, rng):
    q, dq, _ = random_states(rng, 2)
    M0 = dyn.mass_matrix(q[0])
    g0 = dyn.gravity(q[0])
    M0_copy, g0_copy = M0.copy(), g0.copy()
    dyn.mass_matrix(q[1])
    dyn.gravity(q[1])
    np.testing.assert_array_equal(M0, M0_copy)
    np.testing.assert_array_equal(g0, g0_copy)


def test_energy_conserved_in_free_motion(dyn):
    """tau = 0, no friction: kinetic + potential energy constant to 1e-8 over 2 s."""
    q0 = np.array([0.3, -1.2, 1.4, -0.5, 1.1, 0.2])
    dq0 = np.array([0.5, -0.3, 0.4, 0.8, -0.6, 1.0])
    zero = np.zeros(6)

    def rhs(_t, x):
        return np.concatenate([x[6:], dyn.aba_unchecked(x[:6], x[6:], zero)])

    sol = solve_ivp(
        rhs,
        (0.0, 2.0),
        np.concatenate([q0, dq0]),
        method="DOP853",
        rtol=1e-12,
        atol=1e-12,
        t_eval=np.linspace(0, 2, 41),
    )
    assert sol.success
    q, dq = sol.y[:6].T, sol.y[6:].T
    T = dyn.kinetic_energy(q, dq)
    E = T + dyn.potential_energy(q)
    assert np.ptp(q[:, 1]) > 0.5  # the arm really moves (falls)
    # relative to the energy exchanged between kinetic and potential (V has an arbitrary zero)
    assert T.max() > 10.0
    assert np.max(np.abs(E - E[0])) / T.max() < 1e-8


# -- kinematics agreement -------------------------------------------------------------------


def test_flange_pose_agrees_with_fk_and_official_urdf(dyn, rng, urdf_model):
    urdf, data, tool0 = urdf_model
    q, _, _ = random_states(rng, 50)
    T = dyn.flange_pose(q)
    np.testing.assert_allclose(T, kinematics.fk(P, q), rtol=0, atol=1e-12)
    for k in range(len(q)):
        pin.framesForwardKinematics(urdf, data, q[k])
        np.testing.assert_allclose(RZ_PI @ T[k], data.oMf[tool0].homogeneous, rtol=0, atol=1e-9)


def test_model_joint_axes_match_urdf_chain(dyn, rng, urdf_model):
    """The flange Jacobians (joint axes and lever arms) of both models agree, up to Rz(pi)."""
    urdf, data, tool0 = urdf_model
    flange = dyn.model.getFrameId("flange")
    R = np.kron(np.eye(2), RZ_PI[:3, :3])
    for q in random_states(rng, 10)[0]:
        J_urdf = pin.computeFrameJacobian(urdf, data, q, tool0, pin.LOCAL_WORLD_ALIGNED)
        J_ours = pin.computeFrameJacobian(dyn.model, dyn.data, q, flange, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(R @ J_ours, J_urdf, rtol=0, atol=1e-9)


def test_model_frames_are_the_dh_frames_and_limits_the_params(rng):
    """``build_model``: joints ``joint1..6``, frames ``link1..6`` and ``flange`` at DH frames
    1..6 (the collision check reads ``link{i}``), joint offsets included; the model carries
    the description's limits and armature."""
    p = P.replace(
        theta_offset=[0.1, -0.2, 0.3, 0.4, -0.5, 0.6],
        armature=[0.3, 0.2, 0.1, 0.05, 0.04, 0.03],
        q_min=[-3.0, -2.0, -1.0, -4.0, -5.0, -6.0],
        q_max=[3.0, 2.5, 1.5, 4.0, 5.0, 6.0],
        dq_max=[1.0, 1.1, 1.2, 1.3, 1.4, 1.5],
        tau_max=[100.0, 90.0, 80.0, 20.0, 15.0, 10.0],
    )
    model = build_model(p)
    data = model.createData()
    assert [model.names[j] for j in range(1, 7)] == [f"joint{i}" for i in range(1, 7)]
    for q in rng.uniform(-np.pi, np.pi, (4, 6)):
        F = elementary_frames(p, q)
        pin.framesForwardKinematics(model, data, q)
        for i in range(1, 7):
            T = data.oMf[model.getFrameId(f"link{i}")].homogeneous
            np.testing.assert_allclose(T, F[i], atol=1e-12, err_msg=f"link{i}")
        np.testing.assert_allclose(
            data.oMf[model.getFrameId("flange")].homogeneous, F[6], atol=1e-12
        )
    np.testing.assert_array_equal(model.armature, p.armature)
    np.testing.assert_array_equal(model.lowerPositionLimit, p.q_min)
    np.testing.assert_array_equal(model.upperPositionLimit, p.q_max)
    np.testing.assert_array_equal(model.velocityLimit, p.dq_max)
    np.testing.assert_array_equal(model.effortLimit, p.tau_max)
    np.testing.assert_array_equal(model.gravity.linear, p.gravity)
    np.testing.assert_array_equal(model.gravity.angular, 0.0)


def test_fresh_array_probe_and_copying_wrapper(dyn, rng):
    """The import-time probe says what this Pinocchio does, checked here directly on the
    UR5 model: a result kept from one call is unchanged by the next; the copying wrapper
    (used when it is not) returns an equal, separate array."""
    model, data = dyn.model, dyn.model.createData()
    (q1, q2), (v1, v2), (a1, a2) = random_states(rng, 2)
    calls = [
        lambda q, v, a: pin.crba(model, data, q),
        lambda q, v, a: pin.rnea(model, data, q, v, a),
        lambda q, v, a: pin.aba(model, data, q, v, a),
        lambda q, v, a: pin.computeGeneralizedGravity(model, data, q),
        lambda q, v, a: pin.nonLinearEffects(model, data, q, v),
        lambda q, v, a: pin.computeCoriolisMatrix(model, data, q, v),
    ]
    fresh = True
    for call in calls:
        first = call(q1, v1, a1)
        kept = np.array(first, copy=True)
        call(q2, v2, a2)
        fresh = fresh and bool(np.array_equal(first, kept))
    assert dynamics._returns_fresh_arrays() is fresh
    x = np.arange(6.0)
    out = dynamics._copying(lambda y: y)(x)
    assert out is not x and not np.shares_memory(out, x)
    np.testing.assert_array_equal(out, x)


# -- model variants ----------------------------------------------------------------------------


def test_payload_adds_its_weight_through_the_lever_arm(rng):
    mass, com = 2.5, np.array([0.02, -0.01, 0.1])
    loaded = RigidBodyModel(P.with_payload(mass, com))
    plain = RigidBodyModel(P)
    for q in random_states(rng, 10)[0]:
        F = kinematics.frames(P, q)
        p = F[6, :3, :3] @ com + F[6, :3, 3]
        # torque about joint axis j of the payload weight w = m g at p: -(z_j x (p - o_j)) . w
        w = mass * P.gravity
        expected = np.array([-np.cross(F[j, :3, 2], p - F[j, :3, 3]) @ w for j in range(6)])
        np.testing.assert_allclose(
            loaded.gravity(q) - plain.gravity(q), expected, rtol=0, atol=1e-10
        )


def test_payload_horizontal_lever_arm_on_shoulder():
    """Stretched arm (q = 0): the shoulder holds m g times the horizontal distance."""
    mass = 3.0
    loaded = RigidBodyModel(P.with_payload(mass))
    plain = RigidBodyModel(P)
    q = np.zeros(6)
    lever = P.a[1] + P.a[2]  # flange x in frame 1 along the horizontal link, negative
    dg = loaded.gravity(q) - plain.gravity(q)
    assert dg[1] == pytest.approx(mass * 9.81 * lever, rel=1e-12)


def test_scaled_masses_and_inertias_scale_dynamics(rng):
    f = 1.1
    plain = RigidBodyModel(P)
    q, dq, ddq = random_states(rng, 10)
    heavy = RigidBodyModel(P.scaled(mass=f))
    np.testing.assert_allclose(heavy.gravity(q), f * plain.gravity(q), rtol=1e-12, atol=1e-12)
    both = RigidBodyModel(P.scaled(mass=f, inertia=f))
    np.testing.assert_allclose(
        both.inverse_dynamics(q, dq, ddq),
        f * plain.inverse_dynamics(q, dq, ddq),
        rtol=1e-12,
        atol=1e-10,
    )
    moved = RigidBodyModel(P.scaled(com=1.2))
    for k in range(3):
        np.testing.assert_allclose(
            moved.mass_matrix(q[k]), mass_matrix_reference(P.scaled(com=1.2), q[k]), atol=1e-12
        )


# -- batching and validation -----------------------------------------------------------------


def test_batches_broadcast_over_leading_axes(dyn, rng):
    q = rng.uniform(-3, 3, (2, 3, 6))
    dq = rng.uniform(-1, 1, 6)
    ddq = rng.uniform(-1, 1, (3, 6))
    tau = dyn.inverse_dynamics(q, dq, ddq)
    assert tau.shape == (2, 3, 6)
    assert dyn.mass_matrix(q).shape == (2, 3, 6, 6)
    assert dyn.coriolis(q, dq).shape == (2, 3, 6, 6)
    assert dyn.kinetic_energy(q, dq).shape == (2, 3)
    assert dyn.potential_energy(q).shape == (2, 3)
    assert dyn.flange_pose(q).shape == (2, 3, 4, 4)
    for i in range(2):
        for j in range(3):
            np.testing.assert_allclose(tau[i, j], dyn.inverse_dynamics(q[i, j], dq, ddq[j]))
    # lists and float32 go through the checked slow path and agree
    q0 = q[0, 0]
    np.testing.assert_allclose(dyn.gravity(q0.tolist()), dyn.gravity(q0))
    np.testing.assert_allclose(dyn.gravity(q0.astype(np.float32)), dyn.gravity(q0), atol=1e-5)


#: The checked methods and the names of their arguments (the errors name them).
SIGNATURES = {
    "mass_matrix": ("q",), "gravity": ("q",), "potential_energy": ("q",),
    "flange_pose": ("q",), "friction": ("dq",), "friction_slope": ("dq",),
    "coriolis": ("q", "dq"), "nonlinear_effects": ("q", "dq"),
    "kinetic_energy": ("q", "dq"), "inverse_dynamics": ("q", "dq", "ddq"),
    "forward_dynamics": ("q", "dq", "tau"),
}  # fmt: skip


@pytest.mark.parametrize(
    "bad",
    [np.zeros(5), np.zeros((2, 7)), [0, 0, 0, np.nan, 0, 0], np.full(6, np.inf), "q", [[1, 2]]],
)
def test_bad_input_raises_ur5error(dyn, bad):
    for name, names in SIGNATURES.items():
        for pos in range(len(names)):
            args = [np.zeros(6)] * len(names)
            args[pos] = bad
            with pytest.raises(ur5core.UR5Error):
                getattr(dyn, name)(*args)


def test_bad_input_errors_name_the_argument(dyn):
    """Each method's error names the argument that is wrong (q, dq, ddq or tau)."""
    for method, names in SIGNATURES.items():
        for pos, name in enumerate(names):
            args = [np.zeros(6)] * len(names)
            # a list takes the checked path, a (6,) float64 array the fast one
            for bad in ([0.0, np.nan, 0.0, 0.0, 0.0, 0.0], np.array([0.0, 0.0, 0.0, np.inf, 0, 0])):
                args[pos] = bad
                with pytest.raises(ur5core.NonFiniteError, match=rf"^{name} must be finite"):
                    getattr(dyn, method)(*args)
    assert dyn.params is P


def test_huge_but_finite_input_is_accepted(dyn):
    """The fast finiteness test (a sum) overflows here; the exact fallback accepts it."""
    q = np.full(6, 1e308)
    assert np.all(np.isfinite(dyn.gravity(q)))


def test_mismatched_batches_raise(dyn):
    with pytest.raises(ur5core.ShapeError):
        dyn.inverse_dynamics(np.zeros((2, 6)), np.zeros((3, 6)), np.zeros(6))


def test_robot_delegates(robot, rng):
    q, dq, ddq = random_states(rng, 3)
    np.testing.assert_allclose(robot.mass_matrix(q[0]), mass_matrix_reference(P, q[0]), atol=1e-12)
    np.testing.assert_allclose(
        robot.forward_dynamics(q, dq, robot.inverse_dynamics(q, dq, ddq)), ddq, atol=1e-9
    )


@pytest.mark.parametrize(
    "method, args",
    [
        ("inverse_dynamics", ("q", "big", "zero")),
        ("nonlinear_effects", ("q", "big")),
        ("forward_dynamics", ("q", "big", "zero")),
        ("kinetic_energy", ("q", "big")),
    ],
)
def test_overflowing_velocity_is_a_clear_error(method: str, args: tuple[str, ...]) -> None:
    """dq = 1e200 squares past float64's 1.8e308: a UR5Error naming dq, not an all-NaN array."""
    from ur5core import UR5Error, UR5Params

    values = {"q": np.full(6, 0.3), "big": np.full(6, 1e200), "zero": np.zeros(6)}
    model = RigidBodyModel(UR5Params())
    with pytest.raises(UR5Error, match=r"overflowed.*dq of magnitude 1e\+200"):
        getattr(model, method)(*(values[a] for a in args))
    # batched input takes the other path and must say the same
    with pytest.raises(UR5Error, match="overflowed"):
        getattr(model, method)(*(np.stack([values[a]] * 2) for a in args))
    # a large but representable velocity still gives a finite answer
    ok = getattr(model, method)(*(values[a] if a != "big" else np.full(6, 1e50) for a in args))
    assert np.isfinite(ok).all()


def test_models_of_one_parameter_object_share_pinocchio_model_not_workspace(rng) -> None:
    """Two RigidBodyModels of one UR5Params share the Pinocchio model (built once) and keep
    workspaces of their own; the shared model gives the answers of a model built anew."""
    p = ur5core.UR5Params().with_payload(1.5)
    a, b = RigidBodyModel(p), RigidBodyModel(p)
    assert a.model is b.model and a.data is not b.data
    fresh = build_model(p)
    fresh_data = fresh.createData()
    q1, q2, dq = rng.uniform(-2, 2, (3, 6))
    Ma = a.mass_matrix(q1)
    tb = b.inverse_dynamics(q2, dq, dq)
    upper = np.triu(pin.crba(fresh, fresh_data, q1))  # Pinocchio fills the upper triangle
    np.testing.assert_allclose(Ma, upper + np.triu(upper, 1).T, atol=1e-12)
    np.testing.assert_allclose(tb, pin.rnea(fresh, fresh_data, q2, dq, dq), atol=1e-12)
