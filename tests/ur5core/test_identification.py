"""Identification against independent references: the true plant's base parameters (computed
by the library's QR from the plant's own standard parameters), the noise statistics the
measurement model injects, dense-grid checks of the excitation limits, finite differences,
file round trips and hand-written files.

Noise-free case: the torque is the plant's inverse dynamics (RNEA + friction) along the
analytically evaluated excitation (ideal tracking), or from a closed-loop run with the exact
states and the plant's forward-dynamics acceleration; regressor and RNEA/ABA are different
algorithms. Realistic noise: 18-bit encoders (2 pi / 2^18 rad quantization), torque noise
sigma 0.3 N m (joints 1-3) and 0.05 N m (joints 4-6), 500 Hz, 5 Hz zero-phase Butterworth on
q, decimation by 10.
"""

from __future__ import annotations

import numpy as np
import pytest

import ur5core
from ur5core import identification as idn
from ur5core.identification import files
from ur5core.identification.excitation import _resolve_bounds
from ur5core.identification.objective import LogCondition
from ur5core.regressor import base_parameters

NOMINAL = ur5core.UR5Params()
PLANT = NOMINAL.with_payload(2.0, [0.0, 0.0, 0.05]).replace(
    friction_viscous=[0.8, 0.9, 0.6, 0.2, 0.2, 0.1],
    friction_coulomb=[2.0, 2.5, 1.5, 0.5, 0.4, 0.3],
)


def truth(plant: ur5core.UR5Params) -> np.ndarray:
    return np.concatenate(
        [base_parameters(plant).values, plant.friction_viscous, plant.friction_coulomb]
    )


def relative_error(est: np.ndarray, true: np.ndarray) -> np.ndarray:
    """Per parameter, relative to |true| (to 1e-6 max|true| for the parameters that are 0)."""
    return np.abs(est - true) / np.maximum(np.abs(true), 1e-6 * np.abs(true).max())


@pytest.fixture(scope="module")
def design() -> idn.Excitation:
    return idn.excitation(
        harmonics=3, period=10.0, n_samples=30, max_iterations=20, n_random=3, seed=1
    )


@pytest.fixture(scope="module")
def noisy(design: idn.Excitation) -> idn.Experiment:
    return idn.experiment(design.trajectory, PLANT)


@pytest.fixture(scope="module")
def validation_data(design: idn.Excitation) -> idn.Measurements:
    bounds = _resolve_bounds(NOMINAL, None, np.pi / 2, None, idn.DDQ_MAX)
    other = idn.random_fourier(np.random.default_rng(5), 5, 10.0, bounds)
    return idn.experiment(other, PLANT, measurement=idn.MeasurementModel(seed=7)).data


# -- excitation --------------------------------------------------------------------------


def test_excitation_improves_on_its_start_and_random_and_keeps_the_limits(design):
    """A short design (20 iterations); the default design's figures against random
    trajectories are tests/ur5core/test_excitation.py's."""
    assert design.condition < design.condition_start
    # independent figures on a dense grid (SVD, 1000 samples per period)
    traj = design.trajectory
    t = np.linspace(0.0, traj.period, 1000, endpoint=False)
    q, dq, ddq = traj.evaluate(t)
    sv = np.linalg.svd(idn.stacked_regressor(NOMINAL, q, dq, ddq), compute_uv=False)
    np.testing.assert_allclose(sv[0] / sv[-1], design.condition, rtol=1e-6)
    assert sv[0] / sv[-1] < design.condition_random / 2
    assert np.all(q >= design.q_min - 1e-12) and np.all(q <= design.q_max + 1e-12)
    assert np.all(np.abs(dq) <= design.dq_max + 1e-12)
    assert np.all(np.abs(ddq) <= design.ddq_max + 1e-12)
    np.testing.assert_allclose(design.dq_max, NOMINAL.dq_max)  # the UR5's 3.15 rad/s
    # starts at rest: a real arm can run it from standstill
    _, dq0, ddq0 = traj.evaluate(0.0)
    np.testing.assert_allclose(dq0, 0.0, atol=1e-9)
    np.testing.assert_allclose(ddq0, 0.0, atol=1e-9)


def test_fourier_derivatives_match_finite_differences(design):
    traj, t, h = design.trajectory, np.linspace(0.1, 9.0, 7), 1e-5
    q, dq, ddq = traj.evaluate(t)
    np.testing.assert_allclose(dq, (traj.evaluate(t + h)[0] - traj.evaluate(t - h)[0]) / (2 * h),
                               atol=1e-7)  # fmt: skip
    np.testing.assert_allclose(ddq, (traj.evaluate(t + h)[1] - traj.evaluate(t - h)[1]) / (2 * h),
                               atol=1e-6)  # fmt: skip


def test_condition_gradient_matches_finite_differences(design):
    f = LogCondition(NOMINAL, np.linspace(0.0, 10.0, 15, endpoint=False), 3, 10.0)
    x = design.trajectory.to_vector()
    _, grad = f(x)
    rng = np.random.default_rng(3)
    for _ in range(3):
        d = rng.standard_normal(x.size)
        fd = (f(x + 1e-6 * d)[0] - f(x - 1e-6 * d)[0]) / 2e-6
        assert abs(fd - grad @ d) <= 1e-5 * max(1.0, abs(fd))


def test_excitation_rejects_bad_input():
    with pytest.raises(ur5core.UR5Error, match="harmonics"):
        idn.excitation(harmonics=0)
    with pytest.raises(ur5core.UR5Error, match="harmonics"):  # at rest at t = 0: no motion
        idn.excitation(harmonics=1, max_iterations=0, n_random=1)
    with pytest.raises(ur5core.UR5Error, match="dq_max"):
        idn.excitation(dq_max=[5.0] * 6)
    with pytest.raises(ur5core.UR5Error, match="quality"):
        idn.excitation(quality="best")


# -- identification ----------------------------------------------------------------------


def test_noise_free_ideal_tracking_recovers_the_true_parameters(design):
    exp = idn.experiment(design.trajectory, PLANT, measurement=None, processing=None)
    res = idn.identify(exp.data)
    assert relative_error(res.theta, truth(PLANT)).max() <= 1e-6
    assert res.consistency.positive_definite and res.consistency.friction_nonnegative
    # M(q) from the base parameters through the regressor equals the plant's CRBA
    q = exp.data.q[::97]
    np.testing.assert_allclose(res.mass_matrix(q), ur5core.UR5(PLANT).mass_matrix(q), atol=1e-8)


def test_noise_free_closed_loop_run_recovers_the_true_parameters(design):
    plant = NOMINAL.with_payload(1.0)  # no friction: the wrist loop stays fast to integrate
    ctrl = ur5core.controllers.make("fbl_pd")
    exp = idn.experiment(design.trajectory, plant, duration=2.0, controller=ctrl,
                         measurement=None, processing=None)  # fmt: skip
    assert exp.run is not None and str(exp.run.status) == "completed"
    res = idn.identify(exp.data)
    assert relative_error(res.values, base_parameters(plant).values).max() <= 1e-6


def test_noisy_identification_within_3_sigma_and_validation_at_the_noise_floor(
    noisy, validation_data
):
    res = idn.identify(noisy.data)  # WLS
    true = truth(PLANT)
    well = res.rel_std < 5.0  # well-excited: relative standard deviation below 5 %
    assert well.sum() >= 20
    z = np.abs(res.theta - true) / res.std
    assert np.all(z[well] <= 3.0), [
        (n, zz) for n, zz, w in zip(res.names, z, well, strict=True) if w and zz > 3
    ]
    # the per-joint noise WLS estimates is the injected one (sigma of the measurement model)
    np.testing.assert_allclose(res.sigma, idn.MeasurementModel().tau_noise, rtol=0.2)
    val = idn.validate(res, validation_data)
    assert val.ratio_to_floor is not None
    assert np.all(val.ratio_to_floor <= 1.05), val.ratio_to_floor
    assert np.all(val.relative < 0.2)


def test_wls_is_at_least_as_precise_as_ols(noisy):
    ols = idn.identify(noisy.data, method="ols")
    wls = idn.identify(noisy.data, method="wls")
    # wrist parameters carry the small torque noise: weighting shrinks their uncertainty
    assert np.median(wls.std / ols.std) < 1.0


# -- identified model for controllers ----------------------------------------------------


def test_consistent_params_reproduce_the_identified_base_parameters(design):
    exp = idn.experiment(design.trajectory, PLANT, measurement=None, processing=None)
    res = idn.identify(exp.data)
    fit = idn.consistent_fit(res)
    assert fit.feasible
    # independent route: the library's QR base parameters of the fitted description
    got = base_parameters(fit.params).values
    assert relative_error(got, res.values).max() <= 1e-6
    np.testing.assert_allclose(fit.params.friction_viscous, PLANT.friction_viscous, rtol=1e-6)


def test_identified_model_reduces_the_fbl_tracking_error(design):
    plant = NOMINAL.with_payload(2.0)
    exp = idn.experiment(design.trajectory, plant, measurement=idn.MeasurementModel(seed=2))
    # the MAP fit keeps wrist 3 (torques below the 0.05 N m noise) at its nominal values
    model = idn.consistent_params(idn.identify(exp.data), prior=0.3)
    robot = ur5core.UR5()
    errors = {}
    for name, m in (("nominal", NOMINAL), ("identified", model)):
        run = ur5core.simulate(robot, ur5core.controllers.make("fbl_pd", model=m),
                               duration=5.0, plant=plant, output_rate=100.0)  # fmt: skip
        errors[name] = np.abs(run.e).max(axis=0)
    assert np.all(errors["identified"] < errors["nominal"]), errors
    assert errors["identified"].max() < errors["nominal"].max() / 5, errors


# -- files -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def recording() -> idn.Recording:
    rng = np.random.default_rng(0)
    t = np.arange(50) * 0.002
    return idn.Recording(t=t, q=rng.uniform(-3, 3, (50, 6)), tau=rng.uniform(-50, 50, (50, 6)),
                         dq=rng.uniform(-3, 3, (50, 6)))  # fmt: skip


@pytest.mark.parametrize(
    ("write", "kwargs"),
    [
        (files.write_csv, {}),
        (files.write_rtde, {"delimiter": ","}),
        (files.write_rtde, {"delimiter": " "}),
        (files.write_rtde, {"delimiter": " ", "torque": "current", "torque_constants": [9.0] * 6}),
    ],
)
def test_files_round_trip(tmp_path, recording, write, kwargs):
    path = tmp_path / "rec.csv"
    write(path, recording, **kwargs)
    back = files.read_recording(path, torque_constants=kwargs.get("torque_constants"))
    np.testing.assert_array_equal(back.t, recording.t)
    np.testing.assert_array_equal(back.q, recording.q)
    np.testing.assert_allclose(back.tau, recording.tau, rtol=1e-15)
    np.testing.assert_array_equal(back.dq, recording.dq)


def test_hand_written_rtde_client_file(tmp_path):
    """UR's RTDE client writes space-separated columns; currents times torque constants."""
    head = " ".join(["timestamp", *(f"actual_q_{i}" for i in range(6)), "speed_scaling",
                     *(f"actual_current_{i}" for i in range(6))])  # fmt: skip
    rows = [" ".join(map(str, [10.0 + k * 0.008, *([0.1 * k] * 6), 1.0, *([2.0] * 6)]))
            for k in range(3)]  # fmt: skip
    path = tmp_path / "robot_data.csv"
    path.write_text("\n".join([head, *rows]) + "\n")
    rec = files.read_recording(path, torque_constants=[13.0, 13.0, 13.0, 9.0, 9.0, 9.0])
    np.testing.assert_allclose(rec.t, [10.0, 10.008, 10.016])
    np.testing.assert_allclose(rec.q[2], 0.2)
    np.testing.assert_allclose(rec.tau[0], [26.0, 26.0, 26.0, 18.0, 18.0, 18.0])
    assert rec.dq is None


CSV_HEAD = ",".join(["t", *(f"q{i}" for i in range(1, 7)), *(f"tau{i}" for i in range(1, 7))])
ZEROS = ",0" * 12


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (CSV_HEAD.removesuffix(",tau6") + "\n" + ("0" + ",0" * 11 + "\n") * 2, "'tau6'"),
        (f"{CSV_HEAD}\n0{ZEROS}\n0.1{',0' * 5},x{',0' * 6}\n", r"row 3, column 'q6': 'x'"),
        (f"{CSV_HEAD}\n0{ZEROS}\n0.1{ZEROS}\n0.1{ZEROS}\n", r"row 4, column 't'"),
        (
            ",".join(
                [
                    "timestamp",
                    *(f"actual_q_{i}" for i in range(6)),
                    *(f"actual_current_{i}" for i in range(6)),
                ]
            )  # fmt: skip
            + f"\n0{ZEROS}\n1{ZEROS}\n",
            "torque_constants",
        ),
        ("", "empty"),
        (f"{CSV_HEAD}\n0{ZEROS}\n1{ZEROS},7\n", "row 3: 14 fields"),
    ],
)
def test_bad_files_name_the_column_or_row(tmp_path, text, match):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ur5core.UR5Error, match=match):
        files.read_recording(path)


def test_imported_recording_identifies_like_the_simulated_one(tmp_path, noisy):
    path = tmp_path / "exp.csv"
    files.write_rtde(path, noisy.recording)
    back = idn.process(files.read_recording(path))
    direct = idn.identify(noisy.data)
    np.testing.assert_allclose(idn.identify(back).theta, direct.theta, rtol=1e-9, atol=1e-12)
