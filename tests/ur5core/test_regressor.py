"""The regressor, base parameters and identification against independent references:
the parallel-axis theorem, the rank of stacked regressors (SVD), the RNEA torque and
simulated measurements."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import ur5core
from ur5core import regressor as reg
from ur5core.dynamics import RigidBodyModel

from .helpers import random_states

P = ur5core.UR5Params()
Z3, Z9 = np.zeros((3, 6)), np.zeros((9, 6))


def dh(a: float, d: float, alpha: float) -> np.ndarray:
    """Tz(d) Tx(a) Rx(alpha)."""
    ca, sa = np.cos(alpha), np.sin(alpha)
    T = np.eye(4)
    T[:3, :3] = [[1, 0, 0], [0, ca, -sa], [0, sa, ca]]
    T[:3, 3] = [a, 0, d]
    return T


def standard_parameters_reference(params: ur5core.UR5Params) -> np.ndarray:
    """Parallel-axis theorem, link frame i -> joint frame i (theta_offset = 0)."""
    out = []
    for i in range(6):
        X = dh(params.a[i], params.d[i], params.alpha[i])
        R, p = X[:3, :3], X[:3, 3]
        m = params.masses[i]
        c = R @ params.coms[i] + p
        Ic = R @ params.inertias[i] @ R.T
        Io = Ic + m * (c @ c * np.eye(3) - np.outer(c, c))
        out += [m, *(m * c), Io[0, 0], Io[0, 1], Io[1, 1], Io[0, 2], Io[1, 2], Io[2, 2]]
    return np.array(out)


@pytest.fixture(autouse=True, scope="module")
def _computed_here() -> None:
    """Empty the module's caches once, so that this file computes the base parameters
    itself: mutation testing forks each mutant from a process whose clean run filled them,
    and a cached result would hide a mutant of the computation (docs/testing.md)."""
    for cached in (reg._base_parameters, reg._sums, reg._cached_model):
        cached.cache_clear()


@pytest.fixture(scope="module")
def base() -> reg.BaseParameters:
    return reg.base_parameters(P)


def test_parameter_vector_is_parallel_axis_of_params():
    pi = reg.parameter_vector(P)
    assert pi.shape == (60,)
    assert reg.PARAMETER_NAMES[:10] == (
        "m1", "mx1", "my1", "mz1", "Ixx1", "Ixy1", "Iyy1", "Ixz1", "Iyz1", "Izz1"
    )  # fmt: skip
    np.testing.assert_allclose(pi, standard_parameters_reference(P), rtol=1e-12, atol=1e-15)


def test_regressor_reproduces_inverse_dynamics(rng):
    q, dq, ddq = random_states(rng, 50)
    Y = reg.regressor(P, q, dq, ddq)
    assert Y.shape == (50, 6, 60)
    tau = RigidBodyModel(P).inverse_dynamics(q, dq, ddq)
    np.testing.assert_allclose(Y @ reg.parameter_vector(P), tau, rtol=0, atol=1e-10)


def test_regressor_of_payload_and_scaled_variants(rng):
    """The same Y (geometry) with another parameter vector gives the variant's torque."""
    q, dq, ddq = random_states(rng, 20)
    Y = reg.regressor(P, q, dq, ddq)
    for variant in (P.with_payload(2.0, [0.0, 0.05, 0.08]), P.scaled(mass=1.2, com=0.9)):
        tau = RigidBodyModel(variant).inverse_dynamics(q, dq, ddq)
        np.testing.assert_allclose(Y @ reg.parameter_vector(variant), tau, atol=1e-10)


def test_regressor_broadcasts(rng):
    q = rng.uniform(-3, 3, (2, 3, 6))
    Y = reg.regressor(P, q, np.zeros(6), np.zeros((3, 6)))
    assert Y.shape == (2, 3, 6, 60)
    np.testing.assert_allclose(Y[1, 2], reg.regressor(P, q[1, 2], np.zeros(6), np.zeros(6)))


def test_number_of_base_parameters_is_rank_of_stacked_regressor(base, rng):
    q, dq, ddq = random_states(rng, 60)
    W = reg.regressor(P, q, dq, ddq).reshape(-1, 60)
    assert base.n == np.linalg.matrix_rank(W) == 36  # DESIGN: values (36,)
    assert base.values.shape == (36,)
    assert base.projection.shape == (36, 60)
    assert len(base.names) == len(base.numeric_names) == base.independent.size == 36
    assert base.singular_gap > 1e10
    # more than the report's 26, found under its two-group simplification
    assert base.n > 26


def test_base_regressor_times_base_values_reproduces_torque(base, rng):
    q, dq, ddq = random_states(rng, 50)
    Yb = base.regressor(q, dq, ddq)
    assert Yb.shape == (50, 6, 36)
    tau = RigidBodyModel(P).inverse_dynamics(q, dq, ddq)
    np.testing.assert_allclose(Yb @ base.values, tau, rtol=0, atol=1e-10)
    np.testing.assert_allclose(base.values, base.projection @ reg.parameter_vector(P))


def test_projection_is_exact_for_any_parameter_vector(base, rng):
    """Y pi' == Y_b K pi' for arbitrary pi' (not only the nominal one)."""
    q, dq, ddq = random_states(rng, 30)
    Y = reg.regressor(P, q, dq, ddq)
    for _ in range(3):
        pi = rng.normal(size=60)
        np.testing.assert_allclose(
            Y @ pi, base.regressor(q, dq, ddq) @ (base.projection @ pi), rtol=0, atol=1e-9
        )


def test_readable_names_evaluate_to_the_values(base):
    """Each name is a formula in the standard parameters and DH lengths; evaluate it."""
    pi = reg.parameter_vector(P)
    env = dict(zip(reg.PARAMETER_NAMES, pi, strict=True))
    env.update({f"a{i + 1}": P.a[i] for i in range(6)})
    env.update({f"d{i + 1}": P.d[i] for i in range(6)})
    for name, numeric, value in zip(base.names, base.numeric_names, base.values, strict=True):
        for text in (name, numeric):
            got = eval(text.replace("^", "**"), {"__builtins__": {}}, env)
            assert got == pytest.approx(value, rel=1e-5, abs=1e-9), text
    assert "Izz2 + a2^2*m3 + a2^2*m4 + a2^2*m5 + a2^2*m6" in base.names
    assert "Izz6" in base.names
    # every coefficient of the UR5 is a signed sum of DH-length monomials (no bare number),
    # and the classic regroupings (Gautier & Khalil) read as such, signs and brackets included
    assert not [n for n in base.names if any(ch in n for ch in ".e")], "numeric coefficient"
    assert "Ixx2 - Iyy2 - a2^2*m3 - a2^2*m4 - a2^2*m5 - a2^2*m6" in base.names
    assert "Izz4 + Iyy5 + d5^2*m6" in base.names
    (izz1,) = [n for n in base.names if n.startswith("Izz1 ")]
    assert izz1.startswith("Izz1 + Iyy2 + Iyy3 + Iyy4 + a2^2*m3 + (a2^2 + a3^2)*m4")
    assert izz1.endswith("(a2^2 + a3^2 + d4^2)*m6")


def test_link1_only_izz1_matters(base):
    """Link 1 turns about the fixed vertical axis: of its parameters only Izz1 acts."""
    K = base.projection
    assert np.all(K[:, 0:9] == 0)
    assert np.any(K[:, 9] != 0)
    assert set(range(9)) <= set(base.unidentifiable.tolist())


def test_base_parameters_cached_per_params(base):
    assert reg.base_parameters(ur5core.UR5Params()) is base
    with pytest.raises(dataclasses.FrozenInstanceError):
        base.n = 3  # type: ignore[misc]
    with pytest.raises(ValueError):
        base.values[0] = 1.0


def test_base_parameters_of_changed_geometry(rng):
    """A different arm: the count still equals the rank, and Y_b theta reproduces tau."""
    params = P.replace(d=[0.1, 0.0, 0.0, 0.12, 0.1, 0.09], a=[0.0, -0.5, -0.4, 0.0, 0.0, 0.0])
    b = reg.base_parameters(params)
    q, dq, ddq = random_states(rng, 60)
    W = reg.regressor(params, q, dq, ddq).reshape(-1, 60)
    assert b.n == np.linalg.matrix_rank(W)
    tau = RigidBodyModel(params).inverse_dynamics(q, dq, ddq)
    np.testing.assert_allclose(b.regressor(q, dq, ddq) @ b.values, tau, atol=1e-10)


# -- identification --------------------------------------------------------------------------


def test_identify_noise_free_is_exact(base, rng):
    q, dq, ddq = random_states(rng, 100)
    tau = RigidBodyModel(P).inverse_dynamics(q, dq, ddq)
    ident = reg.identify(P, q, dq, ddq, tau)
    np.testing.assert_allclose(ident.values, base.values, rtol=0, atol=1e-9)
    assert ident.residual_rms < 1e-10
    assert ident.n_samples == 100
    assert np.isfinite(ident.condition) and ident.condition > 1


def test_identify_with_noise_within_standard_errors(base):
    """Noise sigma = 0.05 N m on every torque: each estimate within 4.5 standard errors."""
    rng = np.random.default_rng(7)
    q, dq, ddq = random_states(rng, 400)
    sigma = 0.05
    tau = RigidBodyModel(P).inverse_dynamics(q, dq, ddq) + rng.normal(0, sigma, (400, 6))
    ident = reg.identify(P, q, dq, ddq, tau)
    err = np.abs(ident.values - base.values)
    assert np.all(err < 4.5 * ident.standard_errors)
    assert ident.residual_rms == pytest.approx(sigma, rel=0.1)
    # the well-excited large parameters are recovered to 2 %
    big = np.abs(base.values) > 0.1
    np.testing.assert_allclose(ident.values[big], base.values[big], rtol=0.02)
    # predicted torques on fresh samples within 3 sigma RMS
    q2, dq2, ddq2 = random_states(rng, 50)
    pred = base.regressor(q2, dq2, ddq2) @ ident.values
    true = RigidBodyModel(P).inverse_dynamics(q2, dq2, ddq2)
    assert np.sqrt(np.mean((pred - true) ** 2)) < 3 * sigma


def test_identify_payload_and_friction(rng):
    """Data of a loaded arm with friction, identified on the nominal geometry."""
    fv = np.array([0.8, 0.6, 0.5, 0.2, 0.2, 0.1])
    fc = np.array([3.0, 2.5, 2.0, 0.8, 0.8, 0.5])
    plant = P.with_payload(1.5, [0.0, 0.0, 0.05]).replace(friction_viscous=fv, friction_coulomb=fc)
    q, dq, ddq = random_states(rng, 200)
    tau = RigidBodyModel(plant).inverse_dynamics(q, dq, ddq)
    ident = reg.identify(P, q, dq, ddq, tau, friction=True)
    np.testing.assert_allclose(ident.friction_viscous, fv, atol=1e-8)
    np.testing.assert_allclose(ident.friction_coulomb, fc, atol=1e-8)
    np.testing.assert_allclose(ident.values, reg.base_parameters(plant).values, atol=1e-8)
    assert not np.allclose(ident.values, reg.base_parameters(P).values, atol=1e-3)
    without = reg.identify(P, q, dq, ddq, tau)
    assert without.friction_viscous is None and without.friction_coulomb is None
    assert without.residual_rms > 0.1  # unmodelled friction shows in the residual


@pytest.mark.parametrize(
    "call",
    [
        lambda: reg.regressor(P, np.zeros(5), np.zeros(6), np.zeros(6)),
        lambda: reg.regressor(P, np.zeros(6), [np.nan] * 6, np.zeros(6)),
        lambda: reg.regressor(P, np.zeros((2, 6)), np.zeros((3, 6)), np.zeros(6)),
        lambda: reg.identify(P, Z3, Z3, Z3, Z3),
        lambda: reg.identify(P, Z9, Z9, Z9, np.zeros((4, 6))),
        lambda: reg.identify(P, Z9, Z9, Z9, "tau"),
        lambda: reg.identify(P, Z9, Z9, Z9, Z9, friction="yes"),
        lambda: reg.regressor("ur5", Z3, Z3, Z3),
        lambda: reg.base_parameters("ur5"),
        lambda: reg.parameter_vector(None),
    ],
)  # fmt: skip
def test_bad_input_raises_ur5error(call):
    with pytest.raises(ur5core.UR5Error):
        call()


def test_robot_delegates(robot, rng):
    q, dq, ddq = random_states(rng, 4)
    tau = robot.inverse_dynamics(q, dq, ddq)
    np.testing.assert_allclose(
        robot.regressor(q, dq, ddq) @ robot.parameter_vector(), tau, atol=1e-10
    )
    assert robot.base_parameters().n == 36


def test_identify_statistics_follow_their_definitions(base):
    """Residual, RMS, standard errors and condition against the formulas of the docstring,
    computed here from the base regressor with numpy (noisy torques: nothing is zero)."""
    rng = np.random.default_rng(11)
    q, dq, ddq = random_states(rng, 30)
    tau = RigidBodyModel(P).inverse_dynamics(q, dq, ddq) + rng.normal(0, 0.1, (30, 6))
    ident = reg.identify(P, q, dq, ddq, tau)
    W = base.regressor(q, dq, ddq).reshape(-1, 36)
    theta = np.linalg.lstsq(W, tau.reshape(-1), rcond=None)[0]
    res = tau.reshape(-1) - W @ theta
    s2 = res @ res / (180 - 36)
    se = np.sqrt(np.diag(s2 * np.linalg.inv(W.T @ W)))
    np.testing.assert_allclose(ident.values, theta, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(ident.residual, res.reshape(30, 6), atol=1e-9)
    assert ident.residual_rms == pytest.approx(np.sqrt(np.mean(res**2)), rel=1e-9)
    np.testing.assert_allclose(ident.standard_errors, se, rtol=1e-6)
    assert ident.condition == pytest.approx(np.linalg.cond(W), rel=1e-9)
    np.testing.assert_allclose(ident.error, ident.values - base.values, rtol=0, atol=0)
    # with friction: 12 more unknowns, the same definitions
    fr = reg.identify(P, q, dq, ddq, tau, friction=True)
    Wf = np.concatenate(
        [
            base.regressor(q, dq, ddq),
            dq[:, :, None] * np.eye(6),
            np.tanh(dq / ur5core.dynamics.FRICTION_EPS)[:, :, None] * np.eye(6),
        ],
        axis=2,
    ).reshape(-1, 48)
    theta_f = np.linalg.lstsq(Wf, tau.reshape(-1), rcond=None)[0]
    np.testing.assert_allclose(fr.values, theta_f[:36], rtol=1e-7, atol=1e-7)
    np.testing.assert_allclose(fr.friction_viscous, theta_f[36:42], rtol=1e-7, atol=1e-7)
    np.testing.assert_allclose(fr.friction_coulomb, theta_f[42:], rtol=1e-7, atol=1e-7)
    res_f = tau.reshape(-1) - Wf @ theta_f
    se_f = np.sqrt(np.diag(res_f @ res_f / (180 - 48) * np.linalg.inv(Wf.T @ Wf)))
    np.testing.assert_allclose(fr.standard_errors, se_f[:36], rtol=1e-6)
    # a poorly exciting set (slow, smooth motion: small singular values) is a result
    weak = reg.identify(P, q, dq / 20, ddq / 20, tau)
    W_weak = base.regressor(q, dq / 20, ddq / 20).reshape(-1, 36)
    assert np.linalg.svd(W_weak, compute_uv=False)[-1] < 1.0
    assert weak.condition == pytest.approx(np.linalg.cond(W_weak), rel=1e-9)


def test_identify_on_data_without_information():
    """No gravity and an arm at rest: every regressor is exactly zero, so nothing is
    identifiable: an infinite condition number and infinite standard errors, no error."""
    p = P.replace(gravity=[0.0, 0.0, 0.0])
    z = np.zeros((10, 6))
    ident = reg.identify(p, z, z, z, z)
    assert ident.condition == np.inf
    assert ident.standard_errors.shape == (reg.base_parameters(p).n,)
    assert np.all(ident.standard_errors == np.inf)
    np.testing.assert_array_equal(ident.values, 0.0)


def test_identify_needs_enough_samples_and_says_how_many():
    """36 unknowns need 6 samples of 6 torques, 48 with friction need 8."""
    q, dq, ddq = random_states(np.random.default_rng(3), 7)
    tau = RigidBodyModel(P).inverse_dynamics(q, dq, ddq)
    reg.identify(P, q[:6], dq[:6], ddq[:6], tau[:6])  # exactly determined: accepted
    with pytest.raises(ur5core.UR5Error, match="at least 6 samples, got 5"):
        reg.identify(P, q[:5], dq[:5], ddq[:5], tau[:5])
    with pytest.raises(ur5core.UR5Error, match="at least 8 samples, got 7"):
        reg.identify(P, q, dq, ddq, tau, friction=True)
    with pytest.raises(
        ur5core.UR5Error, match=r"tau\(4, 6\) does not broadcast with the samples \(7, 6\)"
    ):
        reg.identify(P, q, dq, ddq, tau[:4])
    # a non-finite entry: the error names the argument
    for pos, name in enumerate(("q", "dq", "ddq", "tau")):
        args = [q, dq, ddq, tau]
        args[pos] = np.where(np.arange(6) == 2, np.nan, args[pos])
        with pytest.raises(ur5core.NonFiniteError, match=rf"^{name} must be finite"):
            reg.identify(P, *args)
        if name != "tau":
            with pytest.raises(ur5core.NonFiniteError, match=rf"^{name} must be finite"):
                reg.regressor(P, *args[:3])
    with pytest.raises(ur5core.UR5Error, match="friction must be a boolean, got 'yes'"):
        reg.identify(P, q, dq, ddq, tau, friction="yes")
    with pytest.raises(ur5core.UR5Error, match="params must be a UR5Params, got str"):
        reg.base_parameters("ur5")


# -- the names' text and the rank decision's samples ------------------------------------------

L_UR5 = reg._lengths(P)
NAME = reg.PARAMETER_NAMES.index


def test_symbolic_match_holds_to_1e9_relative_and_keeps_integer_factors():
    """The documented rule: a coefficient is a sum of DH-length monomials only when it matches
    to 1e-9 relative; a factor of 2 is written (d6 = 0.0823 m, numbers by hand)."""
    d6 = 0.0823
    assert reg._symbolic(d6**2 * (1 + 1e-11), 2, L_UR5)[0] == "d6^2"
    assert reg._symbolic(d6**2 * (1 + 1e-8), 2, L_UR5) is None  # 7e-11 off: 10x the tolerance
    text, value = reg._symbolic(2 * d6, 1, L_UR5)
    assert (text, value) == ("2*d6", 2 * d6)
    assert reg._symbolic(-2 * d6, 1, L_UR5)[0] == "-2*d6"


def test_name_writes_unrecognised_coefficients_as_signed_numbers():
    """A coefficient that no short sum of lengths matches stays a number (12 digits) with its
    sign, after the kept parameter."""
    assert reg._symbolic(0.3141592653, 2, L_UR5) is None
    assert reg._symbolic(-0.2718281828, 2, L_UR5) is None
    terms = [(NAME("m3"), 0.3141592653), (NAME("m4"), -0.2718281828)]
    assert reg._name(NAME("Izz2"), terms, L_UR5) == "Izz2 + 0.3141592653*m3 - 0.2718281828*m4"


def test_repr_shows_the_first_three_names():
    b = reg.base_parameters(P)
    assert repr(b) == f"BaseParameters(n={b.n}, names={b.names[:3]!r}...)"
    assert repr(b.names[3]) not in repr(b)


def test_the_rank_decision_is_reproducible():
    """The stacked samples come from a fixed seed: a second cold computation reports the same
    singular gap to the last bit (the dropped |R_ii| are rounding noise of the samples drawn)."""
    first = reg._base_parameters(P).singular_gap
    reg._base_parameters.cache_clear()
    assert reg._base_parameters(P).singular_gap == first
