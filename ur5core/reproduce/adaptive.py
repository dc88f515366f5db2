"""The reproduction report's section beyond the report: adaptive control against 4.2.3.

:func:`section` measures ``adaptive_slotine_li`` on 4.2.3's move, model and plant (and with
an unknown 2 kg payload on the plant), the Lyapunov function along the run, and
``adaptive_gravity`` against 4.1.3's offset; :mod:`.document` appends the text.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .. import controllers, scenarios
from ..dynamics import RigidBodyModel
from ..params import UR5Params
from ..regressor import base_parameters
from ..robot import UR5
from ..simulation import Run, simulate

__all__ = ["LyapunovCheck", "lyapunov", "section"]

F64 = NDArray[np.float64]

#: 4.2.3's controller model: masses and inertias 10 % low.
WRONG = UR5Params().scaled(mass=0.9, inertia=0.9)
#: The unknown payload of the second comparison: 2 kg, 5 cm beyond the flange.
PAYLOAD = UR5Params().with_payload(2.0, np.array([0.0, 0.0, 0.05]))


@dataclass(frozen=True)
class LyapunovCheck:
    """``V = 1/2 s^T M s + 1/2 theta~^T Gamma^-1 theta~`` along a Slotine-Li run.

    Attributes:
        V: (N,) on the output grid (M and theta the plant's).
        max_rise: largest increase between output samples, relative to V(0).
        balance_error: max |V(0) - V(t) - int_0^t s^T K_D s| relative to V(0) - V(T)
            (trapezoidal integral on the grid): dV/dt = -s^T K_D s measured.
    """

    V: F64
    max_rise: float
    balance_error: float


def lyapunov(run: Run, ctrl: controllers.Controller, plant: UR5Params) -> LyapunovCheck:
    """The Lyapunov function of an ``adaptive_slotine_li`` run on ``plant``."""
    p = ctrl.params
    s = run.dqd + p.lam * run.e - run.dq
    M = RigidBodyModel(plant).mass_matrix(run.q)
    tilde = run.extras["theta_hat"] - base_parameters(plant).values
    gamma = p.gamma * np.asarray(p.gamma_weights)  # the diagonal of Gamma
    V = 0.5 * np.einsum("ni,nij,nj->n", s, M, s) + 0.5 * np.sum(tilde**2 / gamma, axis=1)
    dissipation = p.kd * np.sum(s**2, axis=1)
    dissipated = np.concatenate(
        [[0.0], np.cumsum(0.5 * (dissipation[1:] + dissipation[:-1]) * np.diff(run.t))]
    )
    drop = max(float(V[0] - V[-1]), 1e-300)
    return LyapunovCheck(
        V=V,
        max_rise=float(np.max(np.diff(V)) / V[0]),
        balance_error=float(np.max(np.abs(V[0] - V - dissipated)) / drop),
    )


def _convergence(say: Callable[[str], None]) -> str:
    """Slotine-Li along an optimized excitation (persistently exciting): the estimate's
    relative error at 0, 10, 20, 30 s, in parameters and in the torque it predicts."""
    from .. import identification as idn

    say("adaptive control along an excitation")
    ex = idn.excitation(harmonics=3, period=6.0, n_samples=40, max_iterations=10, n_random=3)
    traj = ex.trajectory
    q0, dq0, _ = (np.asarray(x) for x in traj.evaluate(0.0))
    ctrl = controllers.make("adaptive_slotine_li", model=WRONG)
    run = simulate(UR5(), ctrl, duration=30.0, q0=q0, dq0=dq0, reference=traj, output_rate=50.0)
    theta = base_parameters(UR5Params()).values
    W = idn.stacked_regressor(
        UR5Params(), *traj.evaluate(np.linspace(0.0, 6.0, 200, endpoint=False)), friction=False
    )
    at = [int(np.searchsorted(run.t, t - 1e-9)) for t in (0.0, 10.0, 20.0, 30.0)]
    tilde = run.extras["theta_hat"][at] - theta
    rel = np.linalg.norm(tilde, axis=1) / np.linalg.norm(theta)
    rel_tau = np.linalg.norm(tilde @ W.T, axis=1) / np.linalg.norm(W @ theta)
    fmt = ", ".join
    return (
        "* Along a persistently exciting reference (an optimized 3-harmonic Fourier "
        f"excitation of period 6 s, condition number {ex.condition:.0f}) the estimate "
        "moves towards the plant's base parameters, slowly with Gamma = gamma I (the 36 "
        "parameters span three orders of magnitude; the laws' gamma_weights give a Gamma "
        "per parameter, not used in this figure): relative parameter error at 0, 10, 20, 30 s "
        f"{fmt(f'{x:.1e}' for x in rel)}; relative error of the torque it predicts along "
        f"the excitation {fmt(f'{x:.1e}' for x in rel_tau)}; tracking error after 30 s "
        f"{_final(run):.1e} rad.\n"
    )


def _final(run: Run) -> float:
    return float(np.max(np.abs(run.e[-1])))


def _rel_error(run: Run) -> float:
    theta = base_parameters(UR5Params()).values
    return float(np.linalg.norm(run.extras["theta_hat"][-1] - theta) / np.linalg.norm(theta))


def section(fbl: Run, say: Callable[[str], None] = lambda s: None) -> str:
    """The Markdown section; ``fbl`` is scenario 4.2.3's run."""
    say("adaptive control")
    robot = UR5()
    ctrl = controllers.make("adaptive_slotine_li", model=WRONG)
    ada = simulate(robot, ctrl, duration=8.0)
    check = lyapunov(ada, ctrl, robot.params)
    fbl_p = scenarios.run("4.2.3", plant=PAYLOAD)
    ctrl_p = controllers.make("adaptive_slotine_li", model=WRONG)
    ada_p = simulate(robot, ctrl_p, duration=8.0, plant=PAYLOAD)
    check_p = lyapunov(ada_p, ctrl_p, PAYLOAD)
    grav = simulate(robot, controllers.make("adaptive_gravity", model=WRONG), duration=10.0)
    inexact = scenarios.run("4.1.3")
    p = ctrl.params
    move = ada.t <= 5.0
    return (
        "### Beyond the report: adaptive control\n\n"
        "`adaptive_slotine_li` (Slotine and Li 1987) holds the 36 base parameters as "
        "controller states, integrated with (q, dq) by the stiff solver, starting from the "
        "same wrong model as 4.2.3 (masses and inertias 10 % low): tau = Y(q, dq, dq_r, "
        "ddq_r) theta_hat + K_D s, d theta_hat/dt = Gamma Y^T s, s = dq_r - dq, dq_r = dqd + "
        f"Lambda e, with Lambda = {p.lam:g} 1/s, K_D = {p.kd:g} N m s/rad, Gamma = "
        f"{p.gamma:g} I. On 4.2.3's move, model and plant:\n\n"
        f"* final error {_final(ada):.1e} rad (4.2.3: {_final(fbl):.2e} rad); largest error "
        f"during the move {np.max(np.abs(ada.e[move])):.1e} rad (4.2.3: "
        f"{np.max(np.abs(fbl.e[move])):.1e}).\n"
        f"* with an unknown 2 kg payload on the plant as well: final error {_final(ada_p):.1e}"
        f" rad (4.2.3 on the same plant: {_final(fbl_p):.2e} rad).\n"
        "* the Lyapunov function V = 1/2 s^T M s + 1/2 theta~^T Gamma^-1 theta~ (the plant's "
        "M and base parameters) never increases along the runs: its largest rise between "
        f"output samples is {check.max_rise:.1e} V(0) ({check_p.max_rise:.1e} with the "
        "payload; negative: it falls at every sample), and V(0) - V(t) equals the "
        "dissipated int s^T K_D s dt within "
        f"{check.balance_error:.1e} ({check_p.balance_error:.1e}) of its total drop.\n"
        "* `adaptive_gravity` (PD + Y_g(q) theta_hat, d theta_hat/dt = Gamma Y_g^T (eps e - "
        f"dq)) with the same wrong model ends 10 s at {_final(grav):.1e} rad, where "
        f"PD + 0.9 g (4.1.3) keeps {_final(inexact):.1e} rad.\n"
        "* On the rest-to-rest move the estimate only needs to fit the move, not the plant "
        f"(relative parameter error {_rel_error(ada):.1e} at 8 s, from 1.0e-01).\n"
        + _convergence(say)
    )
