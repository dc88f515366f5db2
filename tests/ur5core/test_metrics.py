"""ur5core.metrics on hand-made runs whose figures follow from the definitions by hand."""

from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
import pytest

from ur5core.metrics import Metrics, _row_squares, compute_metrics, settling_time

V = np.array([3.0, 0.0, 0.0, 0.0, 4.0, 0.0])  # |V| = 5


def _arrays(t, q, qd, tau, p=None, p_d=None):
    n = len(t)
    p = np.zeros((n, 3)) if p is None else p
    p_d = np.zeros((n, 3)) if p_d is None else p_d
    return {"t": np.asarray(t, float), "q": q, "qd": qd, "e": qd - q, "tau": tau,
            "p": p, "p_d": p_d}  # fmt: skip


def _two_samples(tau_max=None, family="regulation", tau=None):
    """q jumps from 0 to V at t = 0.5 s while qd = V: e = (V, 0)."""
    q = np.array([np.zeros(6), V])
    qd = np.array([V, V])
    tau = np.array([[1.0, -2.0, 0, 0, 0, 0], [3.0, 0, 0, 0, 0, -4.0]]) if tau is None else tau
    return compute_metrics(_arrays([0.0, 0.5], q, qd, tau), family=family, q0=np.zeros(6),
                           tau_max=tau_max)  # fmt: skip


def test_rms_relative_rms_effort_and_peak_by_hand() -> None:
    m = _two_samples()
    # sum_j e_j^2 = (25, 0): sqrt(12.5) over the reference's RMS displacement |V| = 5.
    assert m.relative_rms_error == pytest.approx(1 / math.sqrt(2), rel=1e-12)
    assert m.rms_error == pytest.approx(tuple(abs(V) / math.sqrt(2)), rel=1e-12)
    # |tau|^2 = (5, 25) over half a second, trapezoid: 7.5.
    assert m.effort == pytest.approx(7.5, rel=1e-12)
    assert m.peak_torque == (3.0, 2.0, 0.0, 0.0, 0.0, 4.0)
    assert m.final_error == (0.0,) * 6 and m.max_final_error == 0.0
    # Outside the band at t = 0 only: settled at the next sample; no excursion beyond.
    assert m.settling_time == (0.5, None, None, None, 0.5, None)
    assert m.overshoot == (0.0, None, None, None, 0.0, None)
    assert m.saturated is None


def test_saturated_when_a_peak_reaches_its_limit() -> None:
    limit = np.array([3.0, 9.0, 9.0, 9.0, 9.0, 9.0])
    assert _two_samples(tau_max=limit).saturated is True
    assert _two_samples(tau_max=limit * (1 + 1e-9)).saturated is False


def test_the_largest_final_error_and_the_overshoot_in_percent_of_the_step() -> None:
    q = np.array([np.zeros(6), 1.5 * V, 0.9 * V])  # 50 % beyond, then 10 % short
    qd = np.array([V, V, V])
    m = compute_metrics(_arrays([0.0, 1.0, 2.0], q, qd, np.zeros((3, 6))),
                        family="tracking", q0=np.zeros(6))  # fmt: skip
    assert m.overshoot[0] == pytest.approx(50.0) and m.overshoot[4] == pytest.approx(50.0)
    assert m.final_error[4] == pytest.approx(0.4) and m.max_final_error == pytest.approx(0.4)
    assert m.settling_time[0] is None  # 10 % off at the end: outside the 2 % band


def test_cartesian_runs_have_no_joint_figures() -> None:
    m = _two_samples(family="cartesian", tau_max=np.full(6, 4.0))
    assert m.final_error is m.settling_time is m.rms_error is m.relative_rms_error is None
    assert m.max_final_error is None and m.overshoot is None
    assert m.effort == pytest.approx(7.5) and m.peak_torque[5] == 4.0
    assert m.saturated is True  # |tau_6| reached 4 N m
    # A joint reference that is not finite (no joint target) is treated the same.
    q, qd = np.zeros((2, 6)), np.full((2, 6), np.nan)
    m = compute_metrics(_arrays([0.0, 1.0], q, qd, np.zeros((2, 6))), family="tracking",
                        q0=np.zeros(6))  # fmt: skip
    assert m.final_error is None and m.relative_rms_error is None


def test_task_figures_of_an_exponential_approach() -> None:
    """|p_d - p| = d0 exp(-t/T): RMS from the integral, settling from the logarithm."""
    d0, tc, t_end = 0.5, 0.2, 4.0
    t = np.linspace(0.0, t_end, 400001)
    dist = d0 * np.exp(-t / tc)
    p_d = np.tile([0.4, -0.1, 0.3], (t.size, 1))  # the target
    p = p_d - dist[:, None] * np.array([0.6, 0.8, 0.0])  # approaching along a unit direction
    z = np.zeros((t.size, 6))
    m = compute_metrics(_arrays(t, z, z, z, p=p, p_d=p_d), family="cartesian", q0=np.zeros(6))
    assert m.task_final_error == pytest.approx(d0 * math.exp(-t_end / tc), rel=1e-9)
    mean_sq = d0**2 * tc / (2 * t_end) * (1 - math.exp(-2 * t_end / tc))
    assert m.task_rms_error == pytest.approx(math.sqrt(mean_sq), rel=1e-4)
    # Band 2 % of 0.5 m = 10 mm (above the 1 mm floor); then the 1 mm figure.
    assert m.task_settling_time == pytest.approx(tc * math.log(d0 / 0.01), abs=2e-5)
    assert m.task_settling_time_1mm == pytest.approx(tc * math.log(d0 / 1e-3), abs=2e-5)


def test_task_band_floor_and_the_strict_1mm_bound() -> None:
    """A distance of exactly 1 mm throughout: within the 1 mm floor of the 2 % band (its
    2 % would be 0.02 mm), never strictly below 1 mm."""
    t = np.linspace(0.0, 1.0, 11)
    p_d = np.zeros((11, 3))
    p_d[:, 2] = 1e-3
    z = np.zeros((11, 6))
    m = compute_metrics(_arrays(t, z, z, z, p_d=p_d), family="cartesian", q0=np.zeros(6))
    assert m.task_settling_time == 0.0
    assert m.task_settling_time_1mm is None


def test_a_diverged_end_gives_none_not_nan() -> None:
    t = np.array([0.0, 1.0])
    p = np.array([[0.0, 0.0, 0.0], [np.nan, 0.0, 0.0]])
    z = np.zeros((2, 6))
    m = compute_metrics(_arrays(t, z, z, z, p=p), family="cartesian", q0=np.zeros(6))
    assert m.task_final_error is None and m.task_rms_error is None


def test_an_empty_run_and_the_json_view() -> None:
    empty = {k: np.zeros((0, 6)) for k in ("q", "qd", "e", "tau")}
    m = compute_metrics({"t": np.zeros(0), **empty, "p": np.zeros((0, 3)),
                         "p_d": np.zeros((0, 3))}, family="regulation", q0=np.zeros(6))  # fmt: skip
    assert all(v is None for v in m.to_dict().values())
    assert list(m.to_dict()) == [f.name for f in fields(Metrics)]
    d = _two_samples().to_dict()
    assert d["peak_torque"] == [3.0, 2.0, 0.0, 0.0, 0.0, 4.0] and d["effort"] == 7.5
    assert d["settling_time"] == [0.5, None, None, None, 0.5, None]


def test_settling_time_definition() -> None:
    t = np.array([0.0, 1.0, 2.0, 3.0])
    assert settling_time(t, np.array([0.1, 0.1, 0.1, 0.1]), 0.1) == 0.0  # never outside
    assert settling_time(t, np.array([0.5, 0.0, 0.3, 0.0]), 0.1) == 3.0  # last exit + 1
    assert settling_time(t, np.array([0.0, 0.0, 0.0, 0.2]), 0.1) is None  # outside at the end


def test_a_single_sample_has_no_effort() -> None:
    """The integral of |tau|^2 over a zero-length run is 0, whatever the torque."""
    one = np.zeros((1, 6))
    m = compute_metrics(_arrays([0.0], one, one, np.full((1, 6), 3.0)), family="regulation",
                        q0=np.zeros(6))  # fmt: skip
    assert m.effort == 0.0 and m.peak_torque == (3.0,) * 6


def test_the_step_is_to_the_final_reference() -> None:
    """From q0 along a ramped reference to q0 + V: the step is qd(t_end) - q0, the overshoot
    10 % of it, and the run is settled once back on the final reference."""
    q0 = np.full(6, 0.2)
    qd = q0 + np.array([np.zeros(6), 0.5 * V, V, V])
    q = q0 + np.array([np.zeros(6), 0.5 * V, 1.1 * V, V])
    m = compute_metrics(_arrays([0.0, 1.0, 2.0, 3.0], q, qd, np.zeros((4, 6))),
                        family="tracking", q0=q0)  # fmt: skip
    assert m.settling_time == (3.0, None, None, None, 3.0, None)
    assert m.overshoot[0] == pytest.approx(10.0) and m.overshoot[4] == pytest.approx(10.0)
    # |e|^2 = (0, 0, 0.25, 0), |qd - q0|^2 = (0, 6.25, 25, 25): sqrt(0.0625 / 14.0625) = 1/15.
    assert m.relative_rms_error == pytest.approx(1 / 15, rel=1e-12)


def test_the_task_band_is_two_percent_of_the_initial_distance() -> None:
    """|p_d - p| = 1, 0.1, 0.015, 0.005 m: the band is 20 mm (2 % of 1 m), entered at t = 2."""
    t = np.array([0.0, 1.0, 2.0, 3.0])
    p = np.zeros((4, 3))
    p[:, 1] = [1.0, 0.1, 0.015, 0.005]
    z = np.zeros((4, 6))
    m = compute_metrics(_arrays(t, z, z, z, p=p), family="cartesian", q0=np.zeros(6))
    assert m.task_settling_time == 2.0
    assert m.task_settling_time_1mm is None  # still 5 mm away at the end


def test_small_steps_bands_and_the_task_figures_of_a_joint_run() -> None:
    """Joint 1 steps 0.5 rad (band: 2 % of it, 10 mrad), joint 2 exactly 1e-9 rad (the
    smallest step with figures); the task figures are reported for joint runs too."""
    step = np.array([0.5, 1e-9, 0.0, 0.0, 0.0, 0.0])
    qd = np.tile(step, (3, 1))
    q = np.array([np.zeros(6), [0.47, 1e-9, 0, 0, 0, 0], [0.495, 1e-9, 0, 0, 0, 0]])
    p = np.zeros((3, 3))
    p[:, 0] = [0.3, 0.2, 0.1]
    m = compute_metrics(_arrays([0.0, 1.0, 2.0], q, qd, np.zeros((3, 6)), p=p),
                        family="regulation", q0=np.zeros(6))  # fmt: skip
    # Joint 1 is 30 mrad off at t = 1 (outside 10 mrad), 5 mrad at t = 2.
    assert m.settling_time[:2] == (2.0, 1.0)
    assert m.overshoot[:2] == (0.0, 0.0) and m.settling_time[2] is None
    # |e|^2 = (0.25, 0.0009, 0.000025) (+1e-18), |qd - q0|^2 = 0.25 (+1e-18).
    assert m.relative_rms_error == pytest.approx(math.sqrt(0.250925 / 3 / 0.25), rel=1e-9)
    assert m.task_final_error == pytest.approx(0.1)
    assert m.task_rms_error == pytest.approx(math.sqrt(0.14 / 3))


def test_no_reference_displacement_has_no_relative_rms() -> None:
    """qd = q0 throughout: the relative RMS error divides by zero, so it is None."""
    z = np.zeros((2, 6))
    q = np.full((2, 6), 0.01)
    m = compute_metrics(_arrays([0.0, 1.0], q, z, z), family="regulation", q0=np.zeros(6))
    assert m.relative_rms_error is None
    assert m.rms_error == pytest.approx((0.01,) * 6)


def test_a_joint_run_reports_the_task_settling_times() -> None:
    """|p_d - p| = 300, 3, 0.5 mm: inside the 6 mm band (2 % of 300 mm) from t = 1, strictly
    below 1 mm from t = 2."""
    p = np.zeros((3, 3))
    p[:, 2] = [0.3, 0.003, 0.0005]
    z = np.zeros((3, 6))
    m = compute_metrics(_arrays([0.0, 1.0, 2.0], z, z, z, p=p), family="regulation",
                        q0=np.zeros(6))  # fmt: skip
    assert m.task_settling_time == 1.0 and m.task_settling_time_1mm == 2.0


@pytest.mark.parametrize("k", [3, 6])
def test_row_squares_are_numpys_row_sums(k: int) -> None:
    """The metrics' per-row sums of squares: numpy's own reduction and norm, bitwise (the
    metrics of a run must not move with the faster form)."""
    x = np.random.default_rng(k).normal(scale=50.0, size=(4097, k))
    assert np.array_equal(_row_squares(x), np.sum(x * x, axis=1))
    assert np.array_equal(np.sqrt(_row_squares(x)), np.linalg.norm(x, axis=1))
