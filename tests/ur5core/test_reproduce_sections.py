"""The reproduction report's sections against independent expectations: each row's figures
against the runs' own arrays, the verdicts by their rules, the helpers by hand examples, the
equilibria by a fixed-point iteration (no fsolve), the claims' text, the document's parts.

The scenario runs are made once per module (each takes milliseconds); the slow parts (the
adaptive and identification sections, about 20 s) once each.
"""

from __future__ import annotations

import math
import re
from types import SimpleNamespace
from typing import Any, SupportsFloat

import numpy as np
import pytest

from ur5core import controllers, scenarios
from ur5core.metrics import SETTLING_BAND, TASK_SETTLING_ABS
from ur5core.params import UR5Params
from ur5core.regressor import base_parameters
from ur5core.reproduce import (
    ILC_RESOLVED,
    STUDIES_BEGIN,
    STUDIES_END,
    set_studies_block,
    studies_block,
    vec,
)
from ur5core.reproduce import adaptive as adaptive_mod
from ur5core.reproduce import identification as identification_mod
from ur5core.reproduce.cartesian import _opt_s
from ur5core.reproduce.common import Context, equilibrium, error_at, resolved_clause
from ur5core.reproduce.document import _SECTIONS, _numerics, _summary
from ur5core.reproduce.tracking import _tracking_rows
from ur5core.robot import UR5
from ur5core.simulation import simulate

FLOAT = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?"


def _floats(text: str) -> list[float]:
    return [float(x) for x in re.findall(FLOAT, text)]


def _after(text: str, label: str) -> list[float]:
    """The numbers of the bracketed list right after ``label`` in ``text``."""
    i = text.index(label) + len(label)
    j = text.index("]", i)
    return _floats(text[text.index("[", i) : j])


def _number_after(text: str, label: str) -> float:
    m = re.search(re.escape(label) + r"\s*(" + FLOAT + ")", text)
    assert m is not None, (label, text)
    return float(m.group(1))


def _close(printed: float, value: SupportsFloat | None, digits: int = 2) -> bool:
    """``printed`` is ``value`` rounded to ``digits`` significant digits."""
    assert value is not None
    return math.isclose(printed, float(value), rel_tol=0.6 * 10.0 ** (1 - digits))


def _fixed_point(s: float, kp: float, qd: np.ndarray, robot: UR5) -> np.ndarray:
    """The root of Kp (qd - q) = s g(q) by the iteration q <- qd - s g(q) / Kp (a contraction
    when s ||dg/dq|| < Kp, which the ILC bound's alpha < 300 gives)."""
    q = qd.copy()
    for _ in range(500):
        q = qd - s * robot.gravity(q) / kp
    return q


@pytest.fixture(scope="module")
def ctx() -> Context:
    robot = UR5()
    qd = np.array(controllers.describe("pd").defaults()["qd"])
    runs = {sid: scenarios.run(sid) for sid in scenarios.names()}
    bound = controllers.ilc_bound(UR5Params(), gamma=3.0)
    return Context(robot, qd, 300.0, robot.gravity(qd), bound, runs, {s: 1e-9 for s in runs})


@pytest.fixture(scope="module")
def sections(ctx: Context) -> dict[str, tuple[list, str]]:
    return {f.__name__: f(ctx) for f in _SECTIONS}


def _row(sections: dict, sid: str) -> tuple[str, str, str, str]:
    (row,) = [r for rows, _ in sections.values() for r in rows if r[0] == sid]
    return row


# -- the helpers, by hand ------------------------------------------------------------------


def test_vec_formats_by_hand_and_zeroes_round_off_only_below_its_threshold() -> None:
    assert vec([1.23456, -2.0, 0.0]) == "[1.23, -2, 0]"
    assert vec(np.array([5e-10, 1e-9, -3e-10])) == "[0, 1e-09, 0]"  # strict `< zero`
    assert vec([0.5, 2.5e-3], "{:.1e}") == "[5.0e-01, 2.5e-03]"
    assert vec([5e-10], "{:.1e}", None) == "[5.0e-10]"
    assert vec([]) == "[]"


def test_resolved_clause_names_the_first_unresolved_iterate() -> None:
    assert resolved_clause([]) == ""
    assert resolved_clause([1e-3, 2e-7, ILC_RESOLVED]) == ""  # the limit itself is resolved
    clause = resolved_clause([1e-3, 2e-6, 9e-8, 1e-9])
    assert clause == (
        " (iterates from the 3th on are below 1e-07 rad, the solver noise of the run's "
        "tolerances, not resolved values)"
    )
    assert "from the 1th on" in resolved_clause([1e-8])


def test_error_at_is_the_largest_joint_error_at_the_nearest_sample() -> None:
    e = np.zeros((3, 6))
    e[0, 2], e[1, 4], e[1, 0], e[2, 5] = 9.0, -0.7, 0.5, 0.1
    run: Any = SimpleNamespace(t=np.array([0.0, 1.0, 2.0]), e=e)
    assert error_at(run, 1.4) == 0.7  # |-0.7| > 0.5, sample 1 is nearest
    assert error_at(run, 1.6) == pytest.approx(0.1)
    assert error_at(run, -5.0) == 9.0


def test_equilibrium_finds_known_roots() -> None:
    A = np.diag([2.0, 3.0, 4.0, 5.0, 6.0, 7.0]) + 0.1
    b = np.arange(1.0, 7.0)
    np.testing.assert_allclose(equilibrium(lambda q: A @ q - b, np.zeros(6)),
                               np.linalg.solve(A, b), atol=1e-12)  # fmt: skip
    dottie = 0.7390851332151607  # the root of cos(x) = x
    np.testing.assert_allclose(equilibrium(lambda q: np.cos(q) - q, np.ones(6)), dottie, atol=1e-12)


def test_studies_block_is_found_between_its_markers_in_that_order() -> None:
    body = f"{STUDIES_BEGIN}\nold\n{STUDIES_END}"
    text = f"intro {STUDIES_END} stray\n{body}\nend\n"  # an end marker before the block
    assert studies_block(text) == body
    assert studies_block("no block") is None
    assert studies_block(f"{STUDIES_BEGIN} unterminated") is None
    new = set_studies_block(text, "  new  ")
    assert new == text.replace(body, f"{STUDIES_BEGIN}\nnew\n{STUDIES_END}")
    assert set_studies_block("doc\n\n", "x") == f"doc\n\n{STUDIES_BEGIN}\nx\n{STUDIES_END}\n"


# -- the document's structure ----------------------------------------------------------


def test_one_summary_row_per_scenario_in_the_scenarios_order(sections: dict) -> None:
    rows = [r for rows, _ in sections.values() for r in rows]
    assert sorted(r[0] for r in rows) == sorted(scenarios.names())
    lines = _summary(rows[::-1])
    assert [ln.split(" | ")[0] for ln in lines] == [f"| {s}" for s in scenarios.names()]
    for line, sid in zip(lines, scenarios.names(), strict=True):
        assert line.split(" | ")[1] == f"`{scenarios.get(sid).controller}`"
        assert line.endswith(" |") and line.count(" | ") == 4
    (piped,) = _summary([("4.2.1", "a | b", "c|d", "yes")])
    assert piped == f"| 4.2.1 | `{scenarios.get('4.2.1').controller}` | a \\| b | c\\|d | yes |"


def test_every_details_section_has_its_heading(sections: dict) -> None:
    headings = [d.splitlines()[0] for _, d in sections.values()]
    assert headings == [
        "### 4.1.1 PD without gravity compensation",
        "### 4.1.2-4.1.4 PD with exact, inexact and set-point gravity",
        "### 4.1.5 PID without gravity compensation",
        "### 4.1.x The set-point qd is below the floor",
        "### 4.1.6 ILC of gravity (Kp = 300 and 250, gamma = 3, updates every 2.5 s)",
        "### 4.2 Trajectory tracking (5 s quintic move, 8 s run)",
        "### 4.3 Cartesian regulation to p_d = [0.1, 0.2, 0.3] m",
    ]


# -- regulation ------------------------------------------------------------------------


def test_pd_offset_and_its_equilibrium(ctx: Context, sections: dict) -> None:
    _, says, measured, agree = _row(sections, "4.1.1")
    r = ctx.runs["4.1.1"]
    q_eq = _fixed_point(1.0, 300.0, ctx.qd, ctx.robot)
    np.testing.assert_allclose(_after(measured, "offset"), r.e[-1], rtol=6e-3, atol=1e-9)
    np.testing.assert_allclose(_after(measured, "Kp(qd-q)=g(q):"), ctx.qd - q_eq,
                               rtol=6e-3, atol=1e-9)  # fmt: skip
    np.testing.assert_allclose(_after(measured, "Kp^-1 g(qd) ="), ctx.robot.gravity(ctx.qd) / 300,
                               rtol=6e-3, atol=1e-9)  # fmt: skip
    assert (says, agree) == ("a steady-state error on some joints", "yes")
    detail = sections["pd_section"][1]
    assert _close(_number_after(detail, "difference"), np.max(np.abs(r.q[-1] - q_eq)), 2)


def test_pd_gravity_rows_and_the_inexact_gravity_equilibrium(ctx: Context, sections: dict) -> None:
    for sid in ("4.1.2", "4.1.4"):
        _, says, measured, agree = _row(sections, sid)
        r = ctx.runs[sid]
        assert _close(_number_after(measured, "max final error"), np.max(np.abs(r.e[-1])))
        assert (says, agree) == ("all joints reach qd", "yes")
    _, says, measured, _ = _row(sections, "4.1.3")
    q_eq = _fixed_point(0.1, 300.0, ctx.qd, ctx.robot)
    np.testing.assert_allclose(_after(measured, "predicted"), ctx.qd - q_eq, rtol=6e-3, atol=1e-9)
    assert says == "a small offset remains"
    detail = sections["pd_gravity_section"][1]
    ratio = np.max(np.abs(ctx.qd - _fixed_point(0.9, 300.0, ctx.qd, ctx.robot)))
    ratio /= np.max(np.abs(ctx.qd - q_eq))
    assert _close(_number_after(detail, "the offset would be"), ratio, 2)


def test_pid_errors_at_their_times(ctx: Context, sections: dict) -> None:
    _, _, measured, agree = _row(sections, "4.1.5")
    r = ctx.runs["4.1.5"]
    k = int(np.argmin(np.abs(r.t - 10.0)))
    assert _close(_number_after(measured, "error"), error_at(r, 2.5))
    assert _close(_floats(measured.split("(2.5 s),")[1])[0], float(np.max(np.abs(r.e[k]))))
    assert agree == "partly"


def test_ilc_rows_bound_and_contraction(ctx: Context, sections: dict) -> None:
    b = ctx.bound
    for sid, converges in (("4.1.6", True), ("4.1.6b", False)):
        _, _, measured, agree = _row(sections, sid)
        r = ctx.runs[sid]
        errs = [e.data["error_norm"] for e in r.events if e.kind == "ilc_update"]
        printed = _after(measured, "|qd - q_i| =")
        assert len(printed) == min(5, len(errs))
        for p, e in zip(printed, errs, strict=False):
            assert _close(p, e)
        done = float(np.max(np.abs(r.e[-1]))) < 1e-6
        assert agree == ("yes" if done == converges else "no")
        assert _close(_number_after(measured, "kp_min ="), b.kp_min, 3)
    detail = sections["ilc_section"][1]
    rho = [b.alpha / (3.0 * kp - b.alpha) for kp in (300.0, 250.0)]
    assert _close(_number_after(detail, "The contraction:"), rho[0], 3)
    assert _close(_number_after(detail, "for Kp = 300 and"), rho[1], 3)
    e6b = [e.data["error_norm"] for e in ctx.runs["4.1.6b"].events if e.kind == "ilc_update"]
    for p, e in zip(_after(detail, "Kp = 250: "), e6b, strict=True):
        assert _close(p, e, 3)
    assert "The bound (De Luca and Panzieri, 'A simple iterative scheme for learning gravity " \
        "compensation in robot arms')" in detail  # fmt: skip
    assert "The report's divergence with Kp = 250 is not reproduced, and the theory does not " \
        "predict it" in detail  # fmt: skip


# -- tracking ------------------------------------------------------------------------------


def test_tracking_rows_against_the_runs(ctx: Context, sections: dict) -> None:
    for sid in ("4.2.1", "4.2.2", "4.2.3", "4.2.4"):
        _, _, measured, _ = _row(sections, sid)
        r = ctx.runs[sid]
        sq = [float(np.sum(r.e[k] ** 2)) for k in range(len(r.t)) if 4.0 < r.t[k] <= 5.0]
        assert _close(_number_after(measured, "RMS |e| over 4-5 s"), math.sqrt(sum(sq) / len(sq)))
        assert _close(_number_after(measured, "final"), np.max(np.abs(r.e[-1])))
    detail = sections["tracking_section"][1]
    offset = _number_after(detail, "4.2.3 keeps the offset Kp^-1 M_hat^-1 (g - g_hat) (")
    assert _close(offset, np.max(np.abs(ctx.runs["4.2.3"].e[-1])), 3)


def _fake_tracking(rel_1: float, rel_2: float) -> Context:
    def run(rel: float) -> SimpleNamespace:
        m = SimpleNamespace(relative_rms_error=rel, max_final_error=0.0)
        return SimpleNamespace(t=np.linspace(0.0, 8.0, 9), e=np.zeros((9, 6)), metrics=m)

    runs = {"4.2.1": run(rel_1), "4.2.2": run(rel_2), "4.2.3": run(0.1), "4.2.4": run(0.1)}
    return SimpleNamespace(runs=runs)  # type: ignore[return-value]


@pytest.mark.parametrize(
    ("rel_1", "rel_2", "verdict"),
    [(0.02, 0.01, "yes"), (0.01, 0.02, "no (with these gains)"),
     (0.02, 0.02, "no (with these gains)"), (0.02, 0.0, "yes"),
     (0.0, 0.01, "no (with these gains)")],
)  # fmt: skip
def test_the_4_2_2_verdict_is_better_than_4_2_1(rel_1: float, rel_2: float, verdict: str) -> None:
    rows = {r[0]: r for r in _tracking_rows(_fake_tracking(rel_1, rel_2))}
    assert rows["4.2.2"][3] == verdict
    assert [rows[s][3] for s in ("4.2.1", "4.2.3", "4.2.4")] == ["yes", "yes", "partly"]


# -- Cartesian -----------------------------------------------------------------------------


def test_cartesian_rows_and_bands(ctx: Context, sections: dict) -> None:
    for sid in ("4.3.1", "4.3.2", "4.3.3"):
        _, _, measured, agree = _row(sections, sid)
        r = ctx.runs[sid]
        ep = r.extras["e_p"]
        assert _close(_number_after(measured, "final |p_d - p| ="), np.linalg.norm(ep[-1]))
        band = 1e3 * max(SETTLING_BAND * np.linalg.norm(ep[0]), TASK_SETTLING_ABS)
        assert abs(_number_after(measured, "(|e| <") - band) <= 0.05 + 1e-9  # printed in mm, .1f
        if sid == "4.3.3":
            assert agree == ("runs the whole 5 s" if r.t[-1] == 5.0 else "no")
    t1, t2 = (ctx.runs[s].metrics.task_settling_time for s in ("4.3.1", "4.3.2"))
    assert t1 is not None and t2 is not None
    assert _row(sections, "4.3.2")[3] == ("yes" if t2 < t1 else "no (slower)")


def test_cartesian_detail_against_its_runs_and_its_claims(ctx: Context, sections: dict) -> None:
    detail = sections["cartesian_section"][1]
    m1 = ctx.runs["4.3.1"].metrics
    assert _close(_number_after(detail, "stays within 1 mm from"), m1.task_settling_time_1mm, 3)
    undamped = scenarios.run("4.3.2", params={"kd": 20.0, "kd_joint": 0.0}, duration=10.0)
    off = float(np.linalg.norm(undamped.extras["e_p"][-1]))
    assert _close(_number_after(detail, "no joint damping the flange is still"), off)
    assert ("orientation held at the start's, damped inverse near singularities) runs its "
            "whole 5 s") in detail  # fmt: skip
    assert _opt_s(None) == "never"
    assert _opt_s(1.23456) == "1.235 s"


# -- numerics ------------------------------------------------------------------------------

WARNING = "**Warning:** some scenario misses the 1e-6 rad accuracy requirement.\n"


def test_numerics_accuracy_and_its_warning(ctx: Context) -> None:
    ids = scenarios.names()
    acc = {sid: 1e-8 * (i + 1) for i, sid in enumerate(ids)}
    c = Context(ctx.robot, ctx.qd, ctx.kp, ctx.g, ctx.bound, ctx.runs, acc)
    text = "\n".join(_numerics(c, lambda s: None))
    assert WARNING not in text
    printed = _floats(text.split("tighter tolerances: ")[1].split(" rad")[0])
    expected = [x for i, sid in enumerate(ids) for x in (*_floats(sid), acc[sid])]
    np.testing.assert_allclose(printed, expected, rtol=0.05)
    for bad in (1e-6, math.nan):
        worse = {**acc, ids[3]: bad}
        c = Context(ctx.robot, ctx.qd, ctx.kp, ctx.g, ctx.bound, ctx.runs, worse)
        assert _numerics(c, lambda s: None)[-1] == WARNING


def test_numerics_digital_control_study(ctx: Context) -> None:
    text = "\n".join(_numerics(ctx, lambda s: None))
    arm = UR5Params(armature=np.array([0.4, 0.4, 0.4, 0.1, 0.1, 0.1]))  # as the text says
    lam1 = 1.0 / np.min(np.linalg.eigvalsh(UR5(arm).mass_matrix(ctx.qd)))
    assert _close(_number_after(text, "every sample (the tests measure it), against"),
                  abs(1 - 20.0 * 1e-3 * lam1), 3)  # fmt: skip
    withm = simulate(UR5(arm), controllers.make("pd_gravity", model=arm), duration=2.0,
                     control_rate=1000.0)  # fmt: skip
    final = np.max(np.abs(withm.e[-1]))  # sampled at 1 kHz: 1 % off the continuous run's
    assert f"0.1 on 4-6) it ends `{withm.status}` with final error {final:.1e} rad" in text


# -- adaptive control ------------------------------------------------------------------


@pytest.fixture(scope="module")
def adaptive_text(ctx: Context) -> str:
    return adaptive_mod.section(ctx.runs["4.2.3"])


def test_lyapunov_function_by_its_definition_and_its_balance() -> None:
    robot = UR5()
    ctrl = controllers.make("adaptive_slotine_li", model=adaptive_mod.WRONG)
    run = simulate(robot, ctrl, duration=1.0)
    check = adaptive_mod.lyapunov(run, ctrl, robot.params)
    p = ctrl.params
    theta = base_parameters(robot.params).values
    gamma = p.gamma * np.asarray(p.gamma_weights)
    V, diss = [], []
    for k in range(len(run.t)):
        s = run.dqd[k] + p.lam * (run.qd[k] - run.q[k]) - run.dq[k]  # dq_r - dq
        tilde = run.extras["theta_hat"][k] - theta
        V.append(0.5 * s @ robot.mass_matrix(run.q[k]) @ s + 0.5 * np.sum(tilde**2 / gamma))
        diss.append(p.kd * s @ s)
    np.testing.assert_allclose(check.V, V, rtol=1e-10)
    assert check.max_rise == pytest.approx(max(np.diff(V)) / V[0], rel=1e-9)
    dissipated = [0.0]
    for k in range(1, len(V)):
        dissipated.append(
            dissipated[-1] + 0.5 * (diss[k] + diss[k - 1]) * (run.t[k] - run.t[k - 1])
        )
    balance = max(abs(V[0] - v - d) for v, d in zip(V, dissipated, strict=True)) / (V[0] - V[-1])
    assert check.balance_error == pytest.approx(balance, rel=1e-9)
    assert check.max_rise < 0 and check.balance_error < 0.05  # dV/dt = -s^T K_D s < 0


def test_adaptive_section_against_its_runs(ctx: Context, adaptive_text: str) -> None:
    robot = UR5()
    ada = simulate(robot, controllers.make("adaptive_slotine_li", model=adaptive_mod.WRONG),
                   duration=8.0)  # fmt: skip
    assert _close(_number_after(adaptive_text, "* final error"), np.max(np.abs(ada.e[-1])))
    theta = base_parameters(UR5Params()).values
    rel = np.linalg.norm(ada.extras["theta_hat"][-1] - theta) / np.linalg.norm(theta)
    assert _close(_number_after(adaptive_text, "relative parameter error"), rel)
    assert "at 8 s, from 1.0e-01" in adaptive_text
    fbl_p = scenarios.run("4.2.3", plant=adaptive_mod.PAYLOAD)
    assert _close(_number_after(adaptive_text, "(4.2.3 on the same plant:"),
                  np.max(np.abs(fbl_p.e[-1])), 3)  # fmt: skip


def test_adaptive_convergence_along_the_excitation(adaptive_text: str) -> None:
    """The figures along the excitation, without running them again: at 0 s the estimate is
    the model's, whose masses and inertias are 0.9 of the plant's, so every base parameter
    (linear in them) is 0.9 of the plant's, and both relative errors (of the parameters, and
    of the torque they predict, ``|0.1 W theta| / |W theta|``) are 0.1 exactly; then they
    fall, as the adaptation moves the estimate towards the plant along a rich reference."""
    assert adaptive_mod.WRONG == UR5Params().scaled(mass=0.9, inertia=0.9)
    m = re.search(r"give a Gamma per parameter, not used in this figure\): relative parameter "
                  r"error at "
                  r"0, 10, 20, 30 s ([^;]+); relative error of the torque it predicts along the "
                  r"excitation ([^;]+);", adaptive_text)  # fmt: skip
    assert m is not None
    for printed in (m.group(1), m.group(2)):
        values = [float(x) for x in printed.split(", ")]
        assert len(values) == 4 and printed.split(", ")[0] == f"{0.1:.1e}"
        assert all(a > b > 0 for a, b in zip(values, values[1:], strict=False)), printed


def test_identification_section_states_its_plant() -> None:
    text = identification_mod.section(lambda s: None)
    assert (
        "The plant: a 2 kg payload 5 cm beyond the flange, viscous and Coulomb friction on "
        "every joint; identified are the 36 base parameters and 12 friction terms."
    ) in text
