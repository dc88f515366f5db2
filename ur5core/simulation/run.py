"""What a simulation returns: :class:`Run`, its streamed :class:`RunChunk` and events, and the
derived signals (reference, errors, flange positions) computed from the integrated states.

Output conventions:

* ``tau`` is the torque applied at each output time (after clipping when
  ``torque_limits``); it is right-continuous: at an ILC update instant it already uses the
  new feedforward, and with ``control_rate`` it is the held sample.
* ``qd``, ``dqd`` (and the extra ``ddqd``) are the joint reference; ``e = qd - q``. For the
  Cartesian controllers there is no joint reference: ``qd``, ``dqd``, ``ddqd``, ``e`` are NaN.
* ``p`` is the flange position (plant kinematics); ``p_d`` its reference: the Cartesian
  set-point, or for joint-space controllers the flange position of ``qd(t)``; ``e_p = p_d - p``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import kinematics
from ..controllers.base import CartesianTarget, JointTarget
from ..metrics import Metrics
from ..params import UR5Params

__all__ = [
    "ARRAY_KEYS",
    "EXTRA_KEYS",
    "Run",
    "RunChunk",
    "RunEvent",
    "RunStatus",
    "derived_signals",
    "join_samples",
]

F64 = NDArray[np.float64]

#: The arrays of every run, in order (the API stores and serves these).
ARRAY_KEYS = ("t", "q", "dq", "tau", "qd", "dqd", "e", "p", "p_d")
#: Extra arrays: the reference acceleration and the task-space error ``p_d - p``.
EXTRA_KEYS = ("ddqd", "e_p")
#: Columns of each array (0: one value per sample).
_WIDTH = {
    "t": 0,
    "q": 6,
    "dq": 6,
    "tau": 6,
    "qd": 6,
    "dqd": 6,
    "e": 6,
    "p": 3,
    "p_d": 3,
    "ddqd": 6,
    "e_p": 3,
}


class RunStatus(StrEnum):
    """How a run ended."""

    COMPLETED = "completed"
    DIVERGED = "diverged"
    CANCELLED = "cancelled"


@dataclass(frozen=True)
class RunEvent:
    """A discrete event of a run, at time ``t`` [s].

    ``kind`` ``"ilc_update"``: an ILC iteration ended; ``"joint_limit"``: a joint left
    ``[q_min, q_max]`` (``data``: ``joint`` 1-6, ``value`` the limit crossed [rad], ``limit``
    ``"q_min"``/``"q_max"``, the range, and whether the ``end_stop`` was on).
    """

    t: float
    kind: str
    data: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly view."""
        return {"t": self.t, "kind": self.kind, "data": self.data}


@dataclass(frozen=True)
class RunChunk:
    """Consecutive output samples of a streamed run.

    Attributes:
        start_index: index of the first sample in the whole run.
        arrays: the run's arrays (``ARRAY_KEYS`` and ``EXTRA_KEYS``) for these samples.
        progress: simulated fraction of the duration, 0..1.
        t: simulated time reached [s].
    """

    start_index: int
    arrays: dict[str, F64]
    progress: float
    t: float


@dataclass(frozen=True)
class Run:
    """The result of one simulation (arrays on the uniform output grid, N samples).

    Attributes:
        status: completed, diverged or cancelled.
        reason: why it diverged or was cancelled (with the time), else None.
        t_end: simulated time reached [s].
        t: (N,) [s]. q, dq, tau: (N, 6) [rad, rad/s, N m].
        qd, dqd: (N, 6) joint reference (NaN for Cartesian controllers). e: (N, 6) qd - q.
        p, p_d: (N, 3) flange position and its reference [m].
        events: ILC updates and other discrete events.
        metrics: the figures of :mod:`ur5core.metrics`.
        info: JSON-friendly facts (solver counts, wall time, the ILC bound, ...).
        config: JSON-friendly description of the run (controller, params, options).
        extras: further arrays (``ddqd`` (N, 6), ``e_p`` (N, 3), and the controller's
            states under its ``state_signal``, e.g. ``theta_hat`` (N, 36)).
    """

    status: RunStatus
    reason: str | None
    t_end: float
    t: F64
    q: F64
    dq: F64
    tau: F64
    qd: F64
    dqd: F64
    e: F64
    p: F64
    p_d: F64
    events: tuple[RunEvent, ...]
    metrics: Metrics
    info: dict[str, Any]
    config: dict[str, Any]
    extras: dict[str, F64] = field(default_factory=dict)

    def arrays(self) -> dict[str, F64]:
        """Every array by name: ``ARRAY_KEYS`` then the extras."""
        out = {k: getattr(self, k) for k in ARRAY_KEYS}
        out.update(self.extras)
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly metadata (no arrays)."""
        return {
            "status": self.status.value,
            "reason": self.reason,
            "t_end": self.t_end,
            "samples": int(self.t.shape[0]),
            "events": [e.to_dict() for e in self.events],
            "metrics": self.metrics.to_dict(),
            "info": self.info,
            "config": self.config,
        }


def derived_signals(  # noqa: PLR0917 - the integrator's one call
    t: F64,
    y: F64,
    tau: F64,
    target: JointTarget | CartesianTarget,
    plant: UR5Params,
    state_signal: str | None = None,
) -> dict[str, F64]:
    """Every run array for ``m`` output samples.

    Args:
        t: (m,) output times [s].
        y: (m, 12 + n_z) closed-loop states ``(q, dq, z)``.
        tau: (m, 6) applied torques [N m].
        target: the controller's reference.
        plant: the simulated arm (its kinematics give ``p``).
        state_signal: the name of the controller states' array ``z`` (m, n_z), if stored.
    """
    m = t.shape[0]
    q, dq = y[:, :6], y[:, 6:12]
    p = kinematics.flange_positions_unchecked(plant, q) if m else np.zeros((0, 3))
    if isinstance(target, JointTarget):
        qd, dqd, ddqd = target.sample(t)
        if not m:
            p_d = np.zeros((0, 3))
        elif target.qd_const is not None:  # a set-point: its flange position once
            p_d = np.tile(kinematics.flange_positions_unchecked(plant, qd[:1]), (m, 1))
        else:
            p_d = kinematics.flange_positions_unchecked(plant, qd)
        e = qd - q
    else:
        assert isinstance(target, CartesianTarget)
        qd = np.full((m, 6), np.nan)
        dqd, ddqd, e = qd.copy(), qd.copy(), qd.copy()
        p_d = np.tile(target.p_d, (m, 1))
    return {
        "t": t,
        "q": q.copy(),
        "dq": dq.copy(),
        "tau": tau,
        "qd": qd,
        "dqd": dqd,
        "e": e,
        "p": p,
        "p_d": p_d,
        "ddqd": ddqd,
        "e_p": p_d - p,
        **({state_signal: y[:, 12:].copy()} if state_signal else {}),
    }


def join_samples(parts: Sequence[dict[str, F64]]) -> dict[str, F64]:
    """The arrays of consecutive parts, concatenated (empty arrays when there are none)."""
    if parts:
        return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    return {k: np.zeros((0, w)) if w else np.zeros(0) for k, w in _WIDTH.items()}
