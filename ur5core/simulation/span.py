"""One span of a run integrated by ODEPACK's LSODA in a single call (``method="odeint"``).

``scipy.integrate.odeint`` steps the whole span in compiled code and interpolates the
requested output times there: Python only runs the closed loop's right-hand side and
Jacobian. solve_ivp's solvers instead return to Python after every step (its ``step``
wrapper, the dense-output object, the checks), which costs several times the dynamics.

A span is stepped with ``tcrit`` at its end (the solver never evaluates the dynamics past a
breakpoint). The per-step work of the stepping solvers moves here:

* **cancel and runaway**: the right-hand side checks the cancel request, and the state it is
  asked about: a non-finite one or one with ``|dq|`` above ``max_speed`` stops the call (an
  exception through the solver). The span is then integrated again, without that check, up to
  the last output time before the stop (the same steps up to there: LSODA's steps do not
  depend on the output times), so the run keeps its samples up to the divergence;
* **divergence on the samples**: the output rows are checked for a non-finite state and for
  ``|dq|`` above ``max_speed`` (interpolated states between the solver's own);
* **step budget**: ``mxstep`` (per output interval) is what is left of the run's budget, and
  the cumulative count ``nst`` truncates the rows where the budget runs out.

Restarting LSODA costs about 60 steps (order 1 from a tiny first step) on these stiff loops,
so a span is as long as the schedule allows: see ``Integrator`` for how long.
"""

from __future__ import annotations

import math
import threading
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import ODEintWarning, odeint

from .._validation import all_finite

try:  # the compiled routine behind odeint, without its warning on a failed call
    from scipy.integrate._odepack import odeint as _odeint_c
except ImportError:  # pragma: no cover - a scipy without it takes the public path
    _odeint_c = None

__all__ = ["SpanResult", "integrate_span"]

F64 = NDArray[np.float64]
_EPS = 1e-9  # [s] an output time this close to the span's end is the end

#: LSODA's ``istate`` on failure (ODEPACK's documentation).
_FAILURES = {
    -1: "excess work done on this call",
    -2: "excess accuracy requested (tolerances too small)",
    -3: "illegal input detected",
    -4: "repeated error test failures",
    -5: "repeated convergence failures (perhaps bad Jacobian or tolerances)",
    -6: "error weight became zero during problem",
    -7: "internal workspace insufficient",
}


@dataclass(frozen=True)
class SpanResult:
    """What one span produced.

    Attributes:
        rows: (m,) the output times integrated (a prefix of the requested ones) [s].
        states: (m, n) the states at ``rows``.
        end: (n,) the state at the span's end, None when the span stopped early.
        steps: solver steps taken.
        t_reached: how far the solver validly got [s].
        reason: why the span stopped early (a divergence, with the time), else None.
        cancelled: the cancel request stopped it.
        out_of_steps: the step budget ran out (at ``t_reached``).
    """

    rows: F64
    states: F64
    end: F64 | None
    steps: int
    t_reached: float
    reason: str | None = None
    cancelled: bool = False
    out_of_steps: bool = False


class _Stopped(Exception):
    """Raised through the solver by the guarded right-hand side."""

    def __init__(self, t: float = math.nan, speed: float = math.nan) -> None:
        super().__init__()
        self.t, self.speed = t, speed


def _call(  # noqa: PLR0917 - odeint's own arguments
    fun: Callable[[float, F64], F64],
    jac: Callable[[float, F64], F64],
    y0: F64,
    times: F64,
    rtol: float,
    atol: F64,
    mxstep: int,
) -> tuple[F64, dict[str, Any], int]:
    """``odeint`` with ``tcrit`` at ``times[-1]``: (states, info, istate)."""
    tcrit = times[-1:].copy()
    if _odeint_c is not None:
        # odeint(func, y0, t, args, Dfun, col_deriv, ml, mu, full_output, rtol, atol, tcrit,
        #        h0, hmax, hmin, ixpr, mxstep, mxhnil, mxordn, mxords, tfirst)
        ys, info, istate = _odeint_c(
            fun, y0.copy(), times.copy(), (), jac, 0, -1, -1, 1, rtol, atol, tcrit,
            0.0, 0.0, 0.0, 0, mxstep, 0, 12, 5, 1,
        )  # fmt: skip
        return ys, info, int(istate)
    with warnings.catch_warnings():  # a failed call is reported by istate below
        warnings.simplefilter("ignore", ODEintWarning)
        ys, info = odeint(
            fun, y0, times, Dfun=jac, rtol=rtol, atol=atol, tcrit=tcrit, mxstep=mxstep,
            full_output=True, tfirst=True,
        )  # fmt: skip
    return ys, info, 2 if info["message"].startswith("Integration successful") else -1


def _guarded(
    fun: Callable[[float, F64], F64], cancel: threading.Event, max_speed: float
) -> Callable[[float, F64], F64]:
    limit2 = max_speed * max_speed

    def rhs(t: float, y: F64) -> F64:
        if cancel.is_set():
            raise _Stopped()
        dq = y[6:12]
        if not dq.dot(dq) <= limit2:  # |dq|_2 bounds every |dq_i|; a NaN fails too
            speed = float(np.abs(dq).max())
            if not speed <= max_speed:
                raise _Stopped(t, speed)
        return fun(t, y)

    return rhs


def integrate_span(  # noqa: PLR0913, PLR0917 - one span of the integrator's run
    fun: Callable[[float, F64], F64],
    jac: Callable[[float, F64], F64],
    y0: F64,
    t0: float,
    t1: float,
    out_t: F64,
    rtol: float,
    atol: F64,
    max_steps: int,
    max_speed: float,
    cancel: threading.Event,
) -> SpanResult:
    """Integrate ``dy/dt = fun(t, y)`` from ``y0`` at ``t0`` to ``t1`` [s].

    Args:
        fun, jac: the right-hand side and its Jacobian ``d fun / d y`` (rows: outputs).
        out_t: (m,) increasing output times in ``(t0, t1]`` [s] (one within 1e-9 s of ``t1``
            is taken at ``t1``).
        max_steps: the steps left in the run's budget (at least 1).
        max_speed: ``|dq|`` [rad/s] beyond which the run has diverged.
        cancel: set from any thread to stop.
    """
    at_end = out_t.size > 0 and out_t[-1] >= t1 - _EPS
    inner = out_t[:-1] if at_end else out_t
    times = np.concatenate(([t0], inner, [t1]))
    n_rows = out_t.size
    try:
        ys, info, istate = _call(
            _guarded(fun, cancel, max_speed), jac, y0, times, rtol, atol, max_steps
        )
    except _Stopped as stop:
        if math.isnan(stop.t):
            return SpanResult(out_t[:0], np.zeros((0, y0.size)), None, 0, t0, cancelled=True)

        # The same steps up to the last sample before the stop, without the speed check.
        def again(keep: F64) -> SpanResult:
            return integrate_span(fun, jac, y0, t0, float(keep[-1]), keep, rtol, atol,
                                  max_steps, math.inf, cancel)  # fmt: skip

        return _rerun_to(stop, again, y0.size, t0, out_t, max_speed=max_speed)
    steps = np.asarray(info["nst"][: times.size - 1], dtype=np.int64)
    done = times.size - 1  # rows integrated (of times[1:])
    reason, out_of_steps, t_reached = None, False, t1
    if istate < 0:
        # the first output time not reached (its row and the later ones are not written)
        tcur = np.asarray(info["tcur"][: times.size - 1])
        done = int(np.argmax(tcur < times[1:] - _EPS))
        t_reached = float(tcur[done])
        out_of_steps = istate == -1
        if not out_of_steps:
            what = _FAILURES.get(istate, f"istate {istate}")
            reason = f"the solver failed at t = {t_reached:.6g} s: {what}"
    elif steps[-1] > max_steps:
        done = int(np.argmax(steps > max_steps))
        out_of_steps, t_reached = True, float(times[done])
    if istate < 0:  # the failed interval's row holds the count so far
        used = int(steps[min(done, steps.size - 1)])
    else:
        used = int(steps[done - 1]) if done > 0 else 0
    m = min(done, n_rows)
    rows, states = out_t[:m], ys[1 : m + 1]
    bad, why = _first_bad_row(states, max_speed)
    if bad is not None:
        return SpanResult(rows[:bad], states[:bad], None, used, _last(rows, bad, t0),
                          f"{why} at t = {rows[bad]:.6g} s")  # fmt: skip
    if reason is not None or out_of_steps:
        return SpanResult(rows, states, None, used, t_reached, reason, out_of_steps=out_of_steps)
    return SpanResult(rows, states, ys[-1].copy(), used, t1)


def _last(rows: F64, m: int, t0: float) -> float:
    return float(rows[m - 1]) if m > 0 else t0


def _first_bad_row(states: F64, max_speed: float) -> tuple[int | None, str]:
    """The first row with a non-finite state or ``|dq|`` above ``max_speed``."""
    if states.shape[0] == 0:
        return None, ""
    # the usual case in two whole-array reductions (a row-wise pass costs about ten times more)
    if all_finite(states) and np.abs(states[:, 6:12]).max() <= max_speed:
        return None, ""
    finite = np.all(np.isfinite(states), axis=1)
    speed = np.max(np.abs(states[:, 6:12]), axis=1)
    bad = ~finite | (speed > max_speed)
    if not bad.any():
        return None, ""
    k = int(np.argmax(bad))
    return k, divergence_reason(speed[k] if finite[k] else math.nan, max_speed)


def divergence_reason(speed: float, max_speed: float) -> str:
    """Why a run diverged: ``speed`` [rad/s] beyond ``max_speed``, or NaN: non-finite."""
    if math.isfinite(speed):
        return f"|dq| reached {speed:.3g} rad/s (> {max_speed:g})"
    return "the state became non-finite"


def _rerun_to(
    stop: _Stopped,
    again: Callable[[F64], SpanResult],
    size: int,
    t0: float,
    out_t: F64,
    *,
    max_speed: float,
) -> SpanResult:
    """The span's rows before the right-hand side stopped at ``stop.t`` (``again(keep)``
    integrates up to the rows ``keep`` without the speed check), and the divergence."""
    reason = f"{divergence_reason(stop.speed, max_speed)} at t = {stop.t:.6g} s"
    keep = out_t[out_t < stop.t - _EPS]
    if keep.size == 0:
        return SpanResult(keep, np.zeros((0, size)), None, 0, t0, reason)
    part = again(keep)
    if part.cancelled:
        return part
    bad, row_why = _first_bad_row(part.states, max_speed)
    m = part.rows.size
    if bad is not None:  # a sample before the stop is beyond already: the first crossing
        m, reason = bad, f"{row_why} at t = {part.rows[bad]:.6g} s"
    return SpanResult(part.rows[:m], part.states[:m], None, part.steps,
                      _last(part.rows, m, t0), reason)  # fmt: skip
