"""analysis.sorted_poles, stable_step and margins against closed forms: the poles of
decoupled second-order joints, the stability regions of explicit Euler and RK4, and the
margins of a third-order lag."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ur5core import analysis

# Six decoupled joints q_j'' = -k_j q_j - d_j q_j': poles s^2 + d_j s + k_j = 0.
K = np.array([400.0, 900.0, 100.0, 2500.0, 1600.0, 25.0])
D = np.array([4.0, 12.0, 30.0, 10.0, 100.0, 2.0])


def _decoupled(k: np.ndarray, d: np.ndarray) -> np.ndarray:
    A = np.zeros((12, 12))
    A[:6, 6:] = np.eye(6)
    A[6:, :6] = -np.diag(k)
    A[6:, 6:] = -np.diag(d)
    return A


def test_poles_of_decoupled_joints_carry_their_joint_damping_and_frequency() -> None:
    poles = analysis.sorted_poles(_decoupled(K, D))
    assert len(poles) == 12
    reals = [p.value.real for p in poles]
    assert reals == sorted(reals)  # fastest (most negative) first
    for p in poles:
        j = p.joint
        roots = np.roots([1.0, D[j], K[j]])  # the joint's own characteristic polynomial
        assert np.min(np.abs(roots - p.value)) < 1e-9 * abs(p.value), (j, p)
        assert p.wn == pytest.approx(abs(p.value), rel=1e-12)
        assert p.damping == pytest.approx(-p.value.real / abs(p.value), rel=1e-12)
        if D[j] ** 2 < 4 * K[j]:  # underdamped: zeta = d / (2 sqrt(k)), wn = sqrt(k)
            assert p.damping == pytest.approx(D[j] / (2 * math.sqrt(K[j])), rel=1e-9)
            assert p.wn == pytest.approx(math.sqrt(K[j]), rel=1e-9)
    assert sorted(p.joint for p in poles) == [0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5]


@pytest.mark.parametrize("lam", [-10.0, -0.37, -2500.0])
def test_euler_is_stable_up_to_two_over_a_real_pole(lam: float) -> None:
    # |1 + h lam| <= 1 for h <= 2 / |lam|.
    assert analysis.stable_step([lam]) == pytest.approx(2.0 / abs(lam), rel=1e-9)


@pytest.mark.parametrize("lam", [complex(-3.0, 4.0), complex(-1.0, 50.0)])
def test_euler_on_a_complex_pole(lam: complex) -> None:
    # |1 + h lam|^2 = 1 + 2 h Re(lam) + h^2 |lam|^2 <= 1 for h <= -2 Re(lam) / |lam|^2.
    expected = -2.0 * lam.real / abs(lam) ** 2
    # rel 1e-8: the bisection accepts |R| <= 1 + 1e-12, which a grazing pole stretches.
    assert analysis.stable_step([lam, lam.conjugate()]) == pytest.approx(expected, rel=1e-8)


def test_rk4_on_the_real_axis_and_the_smallest_step_of_several_poles() -> None:
    # R(x) = 1 + x + x^2/2 + x^3/6 + x^4/24 = 1 at the real x_0 < 0 (about -2.785).
    roots = np.roots([1 / 24, 1 / 6, 1 / 2, 1.0, 0.0])
    x0 = min(r.real for r in roots if abs(r.imag) < 1e-12 and r.real < -1e-9)
    assert analysis.stable_step([-5.0], "rk4") == pytest.approx(-x0 / 5.0, rel=1e-9)
    several = analysis.stable_step([-1.0, -40.0, -3.0], "rk4")
    assert several == pytest.approx(-x0 / 40.0, rel=1e-9)


def test_undamped_and_zero_poles() -> None:
    assert analysis.stable_step([0.0]) == math.inf  # a pure integrator never grows
    assert analysis.stable_step([1.0]) == 0.0  # an unstable pole: no step is stable
    assert analysis.stable_step([]) == math.inf


def test_margins_of_a_third_order_lag() -> None:
    """L(s) = 2 / (s + 1)^3: the phase is -180 deg at w = sqrt(3), where |L| = 2 / 8, so the
    gain margin is 20 log10(4) dB; |L| = 1 at w_c = sqrt(2^(2/3) - 1), where the phase margin
    is 180 - 3 atan(w_c) deg."""
    w = np.logspace(-2, 2, 40001)
    L = 2.0 / (1j * w + 1.0) ** 3
    gm, pm, wc = analysis.margins(w, L)
    w_c = math.sqrt(2 ** (2 / 3) - 1)
    assert gm == pytest.approx(20 * math.log10(4.0), abs=1e-4)
    assert wc == pytest.approx(w_c, rel=1e-6)
    assert pm == pytest.approx(180.0 - 3 * math.degrees(math.atan(w_c)), abs=1e-4)
