"""Figures of merit of a run: errors, settling, overshoot, RMS, torque and effort.

Definitions (joint ``j``, output samples ``t_k``; ``q_f = qd(t_end)`` the final reference):

* ``final_error[j] = |qd_j - q_j|`` at the last sample [rad].
* ``settling_time[j]``: the first time after which ``|q_j - q_fj|`` stays within 2 % of the
  step ``|q_fj - q0_j|`` until the end [s]; None when the step is below 1e-9 rad or the
  joint is outside the band at the end.
* ``overshoot[j]``: the largest excursion beyond ``q_fj`` in the direction of the step, in
  percent of the step; None without a step.
* ``rms_error[j] = sqrt(mean_k e_j^2)`` [rad]; ``relative_rms_error``:
  ``sqrt(mean_k |e|^2) / sqrt(mean_k |qd - q0|^2)`` (the RMS error over the RMS of the
  reference's displacement from the start; dimensionless).
* ``peak_torque[j] = max_k |tau_j|`` [N m]; ``effort = int |tau|^2 dt`` (trapezoid) [N^2 m^2 s];
  ``saturated``: whether some ``|tau_j|`` reached ``tau_max_j``.
* Task space, for every run: ``task_final_error = |p_d - p|`` at the end [m],
  ``task_rms_error`` [m], ``task_settling_time``: when ``|p_d - p|`` last entered 2 % of its
  initial value (or 1 mm if that is larger) [s] (the 2 % band, e.g. 13.5 mm for 4.3.x);
  ``task_settling_time_1mm``: the first time after which ``|p_d - p|`` stays below 1 mm [s]
  (None if it is at or above 1 mm at the end).

* ``min_clearance``: the smallest signed distance [m] of the arm to itself, the floor and the
  boxes over the samples (:mod:`ur5core.simulation.contact`; negative: it passed through,
  there are no contact dynamics), to within 1 mm; set by the simulator, None elsewhere.

Joint-space figures are None for the Cartesian controllers (no joint reference). Every figure
is None when the run has no samples.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["Metrics", "compute_metrics", "settling_time"]

F64 = NDArray[np.float64]
SETTLING_BAND = 0.02
"""The settling band: 2 % of the initial error (joint step or task distance)."""

TASK_SETTLING_ABS = 1e-3
"""The absolute task-space settling bound [m]: the 2 % band's floor and the 1 mm metric."""


@dataclass(frozen=True)
class Metrics:
    """The figures of one run (see the module docstring for definitions and units)."""

    final_error: tuple[float, ...] | None
    max_final_error: float | None
    settling_time: tuple[float | None, ...] | None
    overshoot: tuple[float | None, ...] | None
    rms_error: tuple[float, ...] | None
    relative_rms_error: float | None
    peak_torque: tuple[float, ...] | None
    effort: float | None
    saturated: bool | None
    task_final_error: float | None
    task_rms_error: float | None
    task_settling_time: float | None
    task_settling_time_1mm: float | None
    min_clearance: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly view: lists of floats, None where undefined."""
        out: dict[str, Any] = {}
        for k, v in self.__dict__.items():
            out[k] = list(v) if isinstance(v, tuple) else v
        return out


def _f(x: Any) -> float | None:
    v = float(x)
    return v if math.isfinite(v) else None


def settling_time(t: F64, err: F64, band: float) -> float | None:
    """First time after which ``|err|`` stays ``<= band`` to the end, or None."""
    outside = np.abs(err) > band
    if outside[-1]:
        return None
    idx = np.nonzero(outside)[0]
    return float(t[0]) if idx.size == 0 else float(t[idx[-1] + 1])


def _settled_below(t: F64, err: F64, bound: float) -> float | None:
    """First time after which ``|err| < bound`` (strictly) to the end, or None."""
    return settling_time(t, err, np.nextafter(bound, 0.0))


def _row_squares(x: F64) -> F64:
    """(N,) the sum of squares of each row of ``x`` (N, k): the columns added left to right,
    the order of numpy's ``np.sum(x * x, axis=1)`` for these short rows, without its per-row
    reduction loop (about 3x faster on 10^4 rows)."""
    sq = x[:, 0] * x[:, 0]
    for j in range(1, x.shape[1]):
        sq += x[:, j] * x[:, j]
    return sq


def compute_metrics(
    arrays: Mapping[str, F64],
    *,
    family: str,
    q0: F64,
    tau_max: F64 | None = None,
) -> Metrics:
    """The :class:`Metrics` of a run's arrays (keys as ``Run.arrays()``)."""
    t = arrays["t"]
    if t.shape[0] == 0:
        return Metrics(*([None] * 13))
    q, qd, e, tau = arrays["q"], arrays["qd"], arrays["e"], arrays["tau"]
    e_p = arrays["p_d"] - arrays["p"]
    peak = np.max(np.abs(tau), axis=0)
    sq = _row_squares(tau)
    effort = float(np.trapezoid(sq, t)) if t.shape[0] > 1 else 0.0
    saturated = None if tau_max is None else bool(np.any(peak >= tau_max * (1 - 1e-12)))
    ep_norm = np.sqrt(_row_squares(e_p))
    band_p = max(SETTLING_BAND * float(ep_norm[0]), TASK_SETTLING_ABS)
    task = (
        _f(ep_norm[-1]),
        _f(np.sqrt(np.mean(ep_norm**2))),
        settling_time(t, ep_norm, band_p),
        _settled_below(t, ep_norm, TASK_SETTLING_ABS),
    )
    if family == "cartesian" or not np.all(np.isfinite(qd)):
        return Metrics(
            None,
            None,
            None,
            None,
            None,
            None,
            tuple(float(x) for x in peak),
            effort,
            saturated,
            *task,
        )
    final = np.abs(e[-1])
    q_f = qd[-1]
    step = q_f - q0
    settle: list[float | None] = []
    over: list[float | None] = []
    for j in range(6):
        s = float(step[j])
        if abs(s) < 1e-9:
            settle.append(None)
            over.append(None)
            continue
        settle.append(settling_time(t, q[:, j] - q_f[j], SETTLING_BAND * abs(s)))
        beyond = np.max(np.sign(s) * (q[:, j] - q_f[j]))
        over.append(max(0.0, float(beyond)) / abs(s) * 100.0)
    rms = np.sqrt(np.mean(e * e, axis=0))
    disp = np.sqrt(np.mean(_row_squares(qd - q0)))
    rel = float(np.sqrt(np.mean(_row_squares(e))) / disp) if disp > 0 else None
    return Metrics(
        final_error=tuple(float(x) for x in final),
        max_final_error=float(np.max(final)),
        settling_time=tuple(settle),
        overshoot=tuple(over),
        rms_error=tuple(float(x) for x in rms),
        relative_rms_error=rel,
        peak_torque=tuple(float(x) for x in peak),
        effort=effort,
        saturated=saturated,
        task_final_error=task[0],
        task_rms_error=task[1],
        task_settling_time=task[2],
        task_settling_time_1mm=task[3],
    )
