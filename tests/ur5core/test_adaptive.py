"""The adaptive laws: the mixed regressor against Pinocchio and finite differences of M, the
closed-loop Jacobian against finite differences, Lyapunov functions along simulated runs, and
the tracking goal against scenario 4.2.3 (the same wrong model, no adaptation)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from ur5core import UR5, controllers, scenarios, simulate
from ur5core.controllers.mixed_regressor import MixedRegressor
from ur5core.dynamics import RigidBodyModel
from ur5core.errors import InvalidParameterError
from ur5core.params import UR5Params
from ur5core.regressor import base_parameters
from ur5core.simulation.closed_loop import ClosedLoop

P = UR5Params()
WRONG = P.scaled(mass=0.9, inertia=0.9)  # scenario 4.2.3's controller model
PAYLOAD = P.with_payload(2.0, np.array([0.0, 0.0, 0.05]))


def _christoffel_coriolis(dyn: RigidBodyModel, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """C_ij = sum_k Gamma_ijk dq_k from central differences of Pinocchio's M(q)."""
    h = 1e-6
    dM = np.array([(dyn.crba_unchecked(q + h * e) - dyn.crba_unchecked(q - h * e)) / (2 * h)
                   for e in np.eye(6)])  # fmt: skip  # dM[k] = dM/dq_k
    # Gamma_ijk = 1/2 (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i)
    gamma = 0.5 * (dM.transpose(1, 2, 0) + dM.transpose(1, 0, 2) - dM)
    return np.einsum("ijk,k->ij", gamma, dq)


@pytest.mark.parametrize("plant", [P, PAYLOAD], ids=["nominal", "payload"])
def test_mixed_regressor_is_m_a_plus_c_v_plus_g(plant, rng):
    """Y(q, dq, v, a) theta = M(q) a + C(q, dq) v + g(q) for v != dq, with theta the base
    parameters of ``plant`` (a 2 kg payload changes them), against Pinocchio's CRBA,
    Coriolis matrix and gravity, and the Christoffel C from finite differences of M."""
    Y = MixedRegressor(P)  # the regressor depends on the geometry only
    theta = base_parameters(plant).values
    dyn = RigidBodyModel(plant)
    model, data = dyn.model, dyn.model.createData()
    for _ in range(5):
        q, dq, v, a = (rng.uniform(-2.0, 2.0, 6) for _ in range(4))
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        C = pin.computeCoriolisMatrix(model, data, q, dq).copy()
        g = pin.computeGeneralizedGravity(model, data, q).copy()
        tau = Y(q, dq, v, a) @ theta
        scale = np.abs(tau).max()
        np.testing.assert_allclose(tau, M @ a + C @ v + g, rtol=0, atol=1e-12 * scale)
        C_fd = _christoffel_coriolis(dyn, q, dq)
        np.testing.assert_allclose(tau, M @ a + C_fd @ v + g, rtol=0, atol=1e-7 * scale)
        # v = dq: the inverse dynamics; and Y_g theta = g
        np.testing.assert_allclose(Y(q, dq, dq, a) @ theta, dyn.rnea_unchecked(q, dq, a),
                                   rtol=0, atol=1e-12 * scale)  # fmt: skip
        np.testing.assert_allclose(Y.gravity(q) @ theta, g, rtol=0, atol=1e-12 * scale)
        # the property the Lyapunov proof needs: dM/dt - 2 C skew-symmetric
        h = 1e-6
        Mdot = (dyn.crba_unchecked(q + h * dq) - dyn.crba_unchecked(q - h * dq)) / (2 * h)
        C_y = np.column_stack([Y(q, dq, e, np.zeros(6)) @ theta - g for e in np.eye(6)])
        S = Mdot - 2 * C_y
        np.testing.assert_allclose(S, -S.T, rtol=0, atol=1e-6 * np.abs(Mdot).max())


def test_regressor_derivatives_match_finite_differences(rng):
    Y = MixedRegressor(P)
    theta = base_parameters(WRONG).values * rng.uniform(0.8, 1.2, 36)
    q, dq, v, a = (rng.uniform(-1.5, 1.5, 6) for _ in range(4))
    d = Y.derivatives(theta, q, dq, v, a)
    h = 1e-6
    args = [q, dq, v, a]
    for slot, exact in enumerate((d.dq, d.ddq, d.dv, d.da)):
        fd = np.empty((6, 6))
        for j in range(6):
            hi = [x.copy() for x in args]
            lo = [x.copy() for x in args]
            hi[slot][j] += h
            lo[slot][j] -= h
            fd[:, j] = (Y(*hi) @ theta - Y(*lo) @ theta) / (2 * h)
        np.testing.assert_allclose(exact, fd, rtol=0, atol=1e-6 * max(1.0, np.abs(fd).max()))


@pytest.mark.parametrize("cid", ["adaptive_slotine_li", "adaptive_gravity"])
def test_closed_loop_jacobian_matches_finite_differences(cid, rng):
    """The stiff solver's analytic Jacobian of dy/dt, y = (q, dq, theta_hat) (48 states),
    against central differences of the right-hand side, mid-move, off the reference."""
    ctrl = controllers.make(cid, model=WRONG, gamma_weights=np.geomspace(0.1, 10.0, 36))
    q0 = np.zeros(6)
    ctrl.reset(q0, np.zeros(6))
    loop = ClosedLoop(PAYLOAD, ctrl, torque_limits=False, sampled=False)
    assert loop.size == 12 + 36
    y = loop.initial_state(q0, np.zeros(6))
    y[:12] = rng.uniform(-0.5, 0.5, 12) + np.r_[np.array(ctrl.target.at(2.0)[0]), np.zeros(6)]
    y[12:] *= rng.uniform(0.9, 1.1, 36)
    t = 2.0
    J = loop.jacobian(t, y)
    fd = np.empty_like(J)
    for j in range(loop.size):
        step = 1e-6 * max(1.0, abs(y[j]))
        hi, lo = y.copy(), y.copy()
        hi[j] += step
        lo[j] -= step
        fd[:, j] = (loop.derivative(t, hi) - loop.derivative(t, lo)) / (2 * step)
    for rows in (slice(6, 12), slice(12, None)):  # accelerations, d theta_hat / dt
        scale = np.abs(fd[rows]).max()
        np.testing.assert_allclose(J[rows], fd[rows], rtol=0, atol=2e-6 * scale)
    np.testing.assert_array_equal(J[:6, 6:12], np.eye(6))


def _slotine_li_lyapunov(run, ctrl, plant):
    """V(t) = 1/2 s^T M s + 1/2 theta~^T Gamma^-1 theta~ and the dissipation s^T K_D s."""
    p = ctrl.params
    s = run.dqd + p.lam * run.e - run.dq
    M = RigidBodyModel(plant).mass_matrix(run.q)
    theta_tilde = run.extras["theta_hat"] - base_parameters(plant).values
    gamma = p.gamma * np.asarray(p.gamma_weights)  # the diagonal of Gamma, from the params
    V = 0.5 * np.einsum("ni,nij,nj->n", s, M, s) + 0.5 * np.sum(theta_tilde**2 / gamma, 1)
    return V, p.kd * np.sum(s**2, 1)


#: A diagonal Gamma spanning four decades (seeded): the Lyapunov identity holds only if the
#: law adapts each parameter with its own weight.
WEIGHTS = tuple(np.random.default_rng(11).uniform(-2.0, 2.0, 36).tolist())


@pytest.mark.parametrize(
    ("plant", "weights"),
    [(P, None), (PAYLOAD, None), (PAYLOAD, tuple(10.0**w for w in WEIGHTS))],
    ids=["scaled_model", "payload_and_scaled", "payload_diagonal_gamma"],
)
def test_slotine_li_lyapunov_function_never_increases(plant, weights):
    """Along the 4.2 move with 4.2.3's wrong model (and an unknown 2 kg payload) V is
    non-increasing up to the integration tolerance, and V(t) - V(0) = -int s^T K_D s dt;
    also with a per-parameter Gamma (V's Gamma^-1 from the weights, not from the law)."""
    extra = {} if weights is None else {"gamma_weights": weights}
    ctrl = controllers.make("adaptive_slotine_li", model=WRONG, **extra)
    run = simulate(UR5(), ctrl, duration=3.0, plant=plant)
    assert run.status.value == "completed"
    assert run.extras["theta_hat"].shape == (run.t.shape[0], 36)
    V, dissipation = _slotine_li_lyapunov(run, ctrl, plant)
    assert V[0] > 0 and V[-1] < V[0]
    rises = np.diff(V)
    assert rises.max() <= 1e-7 * V[0], rises.max() / V[0]
    dissipated = np.concatenate([[0.0], np.cumsum(0.5 * (dissipation[1:] + dissipation[:-1])
                                                  * np.diff(run.t))])  # fmt: skip
    np.testing.assert_allclose(V[0] - V, dissipated, rtol=0, atol=2e-3 * (V[0] - V[-1]))


def test_adaptive_gravity_lyapunov_without_cross_term_and_offset_removed_with_it():
    """eps = 0: V = 1/2 dq^T M dq + 1/2 e^T Kp e + 1/2 theta~^T Gamma^-1 theta~ is
    non-increasing (dV/dt = -dq^T Kd dq). eps > 0 removes the offset that a wrong gravity
    model leaves (pd_gravity_inexact, 4.1.3)."""
    ctrl = controllers.make("adaptive_gravity", model=WRONG, eps=0.0)
    run = simulate(UR5(), ctrl, duration=3.0)
    p = ctrl.params
    M = RigidBodyModel(P).mass_matrix(run.q)
    theta_tilde = run.extras["theta_hat"] - base_parameters(P).values
    kinetic = 0.5 * np.einsum("ni,nij,nj->n", run.dq, M, run.dq)
    V = kinetic + 0.5 * p.kp * np.sum(run.e**2, 1) + 0.5 * np.sum(theta_tilde**2, 1) / p.gamma
    assert np.diff(V).max() <= 1e-7 * V[0]
    adaptive = simulate(UR5(), controllers.make("adaptive_gravity", model=WRONG), duration=10.0)
    inexact = scenarios.run("4.1.3")
    e_adaptive = np.abs(adaptive.e[-1]).max()
    e_inexact = np.abs(inexact.e[-1]).max()
    assert e_inexact > 1e-3
    assert e_adaptive < 1e-2 * e_inexact, (e_adaptive, e_inexact)


@pytest.mark.parametrize("payload", [False, True], ids=["4.2.3", "4.2.3_with_payload"])
def test_slotine_li_final_error_where_fbl_pd_keeps_an_offset(payload):
    """The issue's goal: final tracking error <= 1e-4 rad after the 4.2 move with the
    scaled model, where 4.2.3 (computed torque, the same model) keeps ~1.6e-2 rad."""
    plant = PAYLOAD if payload else P
    fbl = scenarios.run("4.2.3", plant=plant)
    ada = simulate(UR5(), controllers.make("adaptive_slotine_li", model=WRONG), duration=8.0,
                   plant=plant)  # fmt: skip
    e_fbl = float(np.abs(fbl.e[-1]).max())
    e_ada = float(np.abs(ada.e[-1]).max())
    assert e_fbl > 1e-2
    assert e_ada <= 1e-4, e_ada


@pytest.mark.parametrize("cid", ["adaptive_slotine_li", "adaptive_gravity"])
def test_gamma_weights_must_be_36_positive_numbers(cid):
    for bad in ([1.0] * 35, [1.0] * 35 + [0.0], [1.0] * 35 + [-1.0], [1.0] * 35 + [np.nan]):
        with pytest.raises(InvalidParameterError, match="gamma_weights"):
            controllers.make(cid, gamma_weights=bad)
    w = np.linspace(0.5, 2.0, 36)
    ctrl = controllers.make(cid, gamma=3.0, gamma_weights=w)
    np.testing.assert_allclose(ctrl.gain, 3.0 * w)


def test_adaptive_laws_refuse_another_geometry():
    odd = P.replace(alpha=np.zeros(6))  # a planar arm: 14 base parameters
    with pytest.raises(InvalidParameterError, match="base parameters"):
        controllers.make("adaptive_slotine_li", model=odd)


def test_slotine_li_law_written_out(rng):
    """tau = Y(q, dq, dq_r, ddq_r) theta_hat + K_D s and d theta_hat/dt = Gamma Y^T s, with
    dq_r = dqd + Lambda e, ddq_r = ddqd + Lambda (dqd - dq): at theta_hat = the model's base
    parameters Y theta_hat is M a + C v + g of the model (Pinocchio's CRBA, Coriolis, gravity),
    and the state derivative is Gamma times the torque's theta_hat-gradient applied to s."""
    w = np.geomspace(0.1, 10.0, 36)
    ctrl = controllers.make("adaptive_slotine_li", model=WRONG, lam=4.0, kd=30.0, gamma=0.5,
                            gamma_weights=w, move_duration=3.0)  # fmt: skip
    q0 = np.full(6, 0.1)
    ctrl.reset(q0, np.zeros(6))
    theta = ctrl.initial_state(q0, np.zeros(6))
    np.testing.assert_array_equal(theta, base_parameters(WRONG).values)
    theta[0] += 1.0
    assert ctrl.initial_state(q0, np.zeros(6))[0] != theta[0]  # a copy each time
    dyn = RigidBodyModel(WRONG)
    model, data = dyn.model, dyn.model.createData()
    traj = ctrl.target.trajectory
    for t in (0.5, 1.7, 2.9):
        q, dq = rng.uniform(-1.0, 1.0, 6), rng.uniform(-1.0, 1.0, 6)
        qd, dqd, ddqd = (np.asarray(x) for x in traj.evaluate(t))
        v = dqd + 4.0 * (qd - q)
        a = ddqd + 4.0 * (dqd - dq)
        s = v - dq
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        Cm = pin.computeCoriolisMatrix(model, data, q, dq).copy()
        g = pin.computeGeneralizedGravity(model, data, q).copy()
        z = base_parameters(WRONG).values
        tau = ctrl.torque(t, q, dq, z)
        np.testing.assert_allclose(tau, M @ a + Cm @ v + g + 30.0 * s, rtol=1e-9, atol=1e-9)
        Y = MixedRegressor(WRONG)(q, dq, v, a)  # checked against Pinocchio above
        np.testing.assert_allclose(ctrl.state_derivative(t, q, dq, z), 0.5 * w * (Y.T @ s),
                                   rtol=1e-9, atol=1e-9 * np.abs(Y.T @ s).max())  # fmt: skip
        # the same state again (the kept evaluation) and a changed q, dq or t
        np.testing.assert_array_equal(ctrl.torque(t, q, dq, z), tau)
        for dt, dqq, ddq in ((0.1, 0, 0), (0, 0.1, 0), (0, 0, 0.1)):
            want = ctrl._evaluate(t + dt, q + dqq, dq + ddq)
            got = ctrl._signals(t + dt, q + dqq, dq + ddq)
            for x, y in zip(got, want, strict=True):
                np.testing.assert_array_equal(x, y)
    # A new reference: the evaluation kept from the last run does not hold.
    t, q, dq = 1.0, np.full(6, 0.2), np.zeros(6)
    z = base_parameters(WRONG).values
    before = ctrl.torque(t, q, dq, z)
    ctrl.reset(q0, np.zeros(6), reference=np.full(6, -0.5))
    after = ctrl.torque(t, q, dq, z)
    qd, dqd, ddqd = (np.asarray(x) for x in ctrl.target.trajectory.evaluate(t))
    v, a = dqd + 4.0 * (qd - q), ddqd + 4.0 * (dqd - dq)
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    g = pin.computeGeneralizedGravity(model, data, q).copy()
    want = M @ a + g + 30.0 * (v - dq)  # at rest: no Coriolis term
    np.testing.assert_allclose(after, want, rtol=1e-9, atol=1e-9)
    assert np.abs(after - before).max() > 1.0


def test_adaptive_gravity_law_written_out(rng):
    """tau = Kp e - Kd dq + Y_g(q) theta_hat, d theta_hat/dt = Gamma Y_g^T (eps e - dq): at
    the model's theta_hat Y_g theta_hat is the model's gravity; Y_g is the torque's
    theta_hat-gradient (affine); the batch is the rows one by one; the state Jacobian's
    velocity part is exact, -Gamma Y_g^T."""
    w = np.linspace(0.5, 2.0, 36)
    ctrl = controllers.make("adaptive_gravity", model=WRONG, kp=150.0, kd=9.0, gamma=3.0,
                            gamma_weights=w, eps=5.0)  # fmt: skip
    ctrl.reset(np.zeros(6), np.zeros(6))
    qd = np.array(ctrl.params.qd)
    z = base_parameters(WRONG).values
    g = RigidBodyModel(WRONG).gravity
    Q, dQ = rng.uniform(-1.0, 1.0, (3, 6)), rng.uniform(-1.0, 1.0, (3, 6))
    for q, dq in zip(Q, dQ, strict=True):
        tau = ctrl.torque(0.0, q, dq, z)
        np.testing.assert_allclose(tau, 150.0 * (qd - q) - 9.0 * dq + g(q), rtol=1e-10,
                                   atol=1e-10)  # fmt: skip
        Yg = MixedRegressor(WRONG).gravity(q)  # checked against Pinocchio above
        want = 3.0 * w * (Yg.T @ (5.0 * (qd - q) - dq))
        np.testing.assert_allclose(ctrl.state_derivative(0.0, q, dq, z), want, rtol=1e-9,
                                   atol=1e-9 * np.abs(want).max())  # fmt: skip
        zq, zdq, zz = ctrl.state_jacobian(0.0, q, dq, z)
        np.testing.assert_allclose(zdq, -3.0 * w[:, None] * Yg.T, rtol=1e-9, atol=1e-12)
        assert zq.shape == (36, 6) and zz.shape == (36, 36) and not zz.any()
        _, tdq, tz = ctrl.jacobian(0.0, q, dq, z)
        np.testing.assert_array_equal(tdq, -9.0 * np.eye(6))
        np.testing.assert_allclose(tz, Yg, rtol=1e-9, atol=1e-12)
    Z = np.stack([z, 1.1 * z, 0.9 * z])
    batch = ctrl.torque(np.zeros(3), Q, dQ, Z)
    for k in range(3):
        np.testing.assert_allclose(batch[k], ctrl.torque(0.0, Q[k], dQ[k], Z[k]), rtol=1e-14)


def test_adaptive_run_info_names_the_plant_parameters():
    ctrl = controllers.make("adaptive_gravity", model=WRONG)
    info = ctrl.run_info(PAYLOAD)["adaptive"]
    true = base_parameters(PAYLOAD)
    assert info["n_parameters"] == 36 and info["names"] == list(true.names)
    np.testing.assert_array_equal(info["theta_hat0"], base_parameters(WRONG).values)
    np.testing.assert_array_equal(info["theta_plant"], true.values)
    assert isinstance(info["theta_hat0"], list) and isinstance(info["theta_plant"], list)
    odd = P.replace(alpha=np.zeros(6))  # another geometry: other base columns
    assert ctrl.run_info(odd)["adaptive"]["theta_plant"] is None
