"""A stored run as something to replay: times, actual and desired joints, flange trail.

Pure (no viser): :func:`clip_from_run` turns a run record and its arrays (from the run
service) into a :class:`Clip`; :meth:`Clip.sample` interpolates it at any time.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

import ur5core

__all__ = ["Clip", "PlaybackError", "clip_from_run"]

# The desired joints and the Cartesian target: ur5core.simulation's arrays "qd" and "p_d";
# for a run without them, the controller parameters of the same names (or "qf").
_DESIRED_KEYS = ("qd",)
_TARGET_KEYS = ("p_d",)


class PlaybackError(ur5core.UR5Error):
    """A run that cannot be replayed (unknown, not finished, or without joint data)."""


@dataclass(frozen=True)
class Clip:
    """``t`` (N,) [s], ``q`` (N, 6) [rad], optional ``q_desired`` (N, 6), ``trail`` (N, 3) [m]
    flange positions (base frame), optional Cartesian ``target`` (N, 3) [m]."""

    run_id: str
    title: str
    t: NDArray[np.float64]
    q: NDArray[np.float64]
    q_desired: NDArray[np.float64] | None
    trail: NDArray[np.float64]
    target: NDArray[np.float64] | None

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def index(self, time: float) -> int:
        """Index of the last sample at or before ``time``."""
        return int(np.clip(np.searchsorted(self.t, time, side="right") - 1, 0, len(self.t) - 1))

    def sample(self, time: float) -> tuple[NDArray, NDArray | None, NDArray | None]:
        """(q, q_desired or None, target point or None) linearly interpolated at ``time``."""
        time = float(np.clip(time, self.t[0], self.t[-1]))
        i = min(self.index(time), len(self.t) - 2) if len(self.t) > 1 else 0
        if len(self.t) == 1:
            w = 0.0
        else:
            dt = self.t[i + 1] - self.t[i]
            w = 0.0 if dt <= 0 else (time - self.t[i]) / dt
        j = min(i + 1, len(self.t) - 1)

        def lerp(a: NDArray | None) -> NDArray | None:
            return None if a is None else (1 - w) * a[i] + w * a[j]

        return lerp(self.q), lerp(self.q_desired), lerp(self.target)  # type: ignore[return-value]


def _series(data: dict[str, Any], keys: tuple[str, ...], n: int, width: int) -> NDArray | None:
    for k in keys:
        if k in data and data[k] is not None:
            a = np.asarray(data[k], dtype=float)
            if a.shape == (width,):
                return np.tile(a, (n, 1))
            if a.shape == (n, width) and np.isfinite(a).all():
                return a
    return None


def clip_from_run(
    run_id: str,
    record: dict[str, Any] | None,
    data: dict[str, Any] | None,
    robot: ur5core.UR5 | None = None,
) -> Clip:
    """A :class:`Clip` of stored run ``run_id`` (its record and its arrays)."""
    if record is None:
        raise PlaybackError(f"no run with id {run_id!r}")
    if data is None or "t" not in data or "q" not in data:
        status = record.get("status", "unknown")
        raise PlaybackError(f"run {run_id!r} has no data to replay yet (status {status})")
    robot = robot or ur5core.UR5()
    t = np.asarray(data["t"], dtype=float).reshape(-1)
    q = np.asarray(data["q"], dtype=float)
    if len(t) == 0 or q.shape != (len(t), 6):
        raise PlaybackError(f"run {run_id!r}: q must be (N, 6) with N = len(t), got {q.shape}")
    config = record.get("config") or {}
    params = config.get("params") or {}
    target = _series(data, _TARGET_KEYS, len(t), 3)
    if target is None:
        target = _series(params, _TARGET_KEYS, len(t), 3)
    q_desired = _series(data, _DESIRED_KEYS, len(t), 6)
    if q_desired is None:
        q_desired = _series(params, (*_DESIRED_KEYS, "qf"), len(t), 6)
    trail = robot.fk(q)[:, :3, 3]
    name = config.get("scenario") or config.get("controller") or "run"
    return Clip(str(run_id), str(name), t, q, q_desired, trail, target)
