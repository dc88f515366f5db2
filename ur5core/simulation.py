"""The closed-loop simulator: ``simulate(robot, controller, ...) -> Run`` and its streaming form.

**The loop is stiff.** With the UR5's wrist-3 inertia (about 1.3e-4 kg m^2) and
``Kd = 20 N m s/rad`` the closed loop has a pole near ``-Kd / I = -1.5e5 1/s``: explicit
fixed-step integration at 1 ms diverges at the first step. The controllers are
continuous-time, as in the report, so the closed loop

    y = (q, dq, z),   dy/dt = (dq, ABA_plant(q, dq, tau(t, q, dq, z)), dz/dt(t, q, dq, z))

(``z``: the controller's continuous states, e.g. the PID integral) is integrated with an
implicit, error-controlled scipy solver (``method="auto"``: LSODA, or BDF for the tracking
laws, on which LSODA stalls at order 1) and an analytic closed-loop Jacobian: Pinocchio's
ABA derivatives of the plant chained with the controller's ``d tau / d(q, dq, z)``. The
integration restarts at the controller's discrete update instants (the ILC updates every
2.5 s), never at the output or chunk boundaries, and the result is resampled on the uniform
output grid ``t_k = k / output_rate`` by the solver's dense output. So the streamed chunks
and the one-shot run are the same computation.

**Digital control.** ``control_rate`` (Hz) samples the controller: ``tau`` (and ``dz/dt``)
are evaluated at ``t_k = k / control_rate`` and held (zero-order hold) while the plant is
integrated in between. With the report's gains and no motor inertia this is unstable
(``Kd T / I = 20 * 1e-3 / 1.3e-4 = 150``, far above the stability limit 2 of the sampled
damping loop); with a reflected motor inertia (``UR5Params.armature``) it is stable.

**Divergence** (a non-finite state, ``|dq|`` above ``max_speed``, ``|tau|`` above
``max_torque``, the solver failing or the step budget running out) stops the run cleanly with
``status == "diverged"`` and a ``reason`` that gives the time. ``cancel()`` (thread-safe)
stops it between solver steps with ``status == "cancelled"``.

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

import math
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import BDF, LSODA, Radau

from . import kinematics
from ._validation import as_vector, positive
from .controllers.base import CartesianTarget, Controller, JointTarget
from .dynamics import RigidBodyModel
from .errors import InvalidParameterError
from .metrics import Metrics, compute_metrics
from .params import UR5Params
from .robot import UR5

__all__ = [
    "ARRAY_KEYS",
    "Run",
    "RunChunk",
    "RunEvent",
    "RunStatus",
    "Simulation",
    "simulate",
]

F64 = NDArray[np.float64]

#: The arrays of every run, in order (the API stores and serves these).
ARRAY_KEYS = ("t", "q", "dq", "tau", "qd", "dqd", "e", "p", "p_d")
#: Extra arrays: the reference acceleration and the task-space error ``p_d - p``.
EXTRA_KEYS = ("ddqd", "e_p")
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

MAX_DURATION = 3600.0
MAX_OUTPUT_RATE = 10000.0
MAX_SAMPLES = 2_000_000
MAX_CONTROL_RATE = 100000.0
MAX_CONTROL_SAMPLES = 1_000_000
#: The velocities' absolute tolerance is this times ``atol`` (which applies to q and to the
#: controller states): velocity errors in the stiff modes decay within microseconds, and the
#: position accuracy is unchanged (every scenario stays within 5e-7 rad of a 1e-4 tighter
#: run) with 1.5 to 3 times fewer steps.
_ATOL_VEL = 100.0
_SOLVERS: dict[str, Any] = {"LSODA": LSODA, "BDF": BDF, "Radau": Radau}
#: The keyword options of :func:`simulate` beyond its named arguments.
_OPTIONS = frozenset({"max_speed", "max_torque", "max_steps", "method", "label"})


class RunStatus(StrEnum):
    """How a run ended."""

    COMPLETED = "completed"
    DIVERGED = "diverged"
    CANCELLED = "cancelled"


@dataclass(frozen=True)
class RunEvent:
    """A discrete event of a run (``kind`` ``"ilc_update"``: an ILC iteration ended)."""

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
        extras: further arrays (``ddqd`` (N, 6), ``e_p`` (N, 3)).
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


def _vec(x: ArrayLike | None, name: str, default: F64) -> F64:
    if x is None:
        return default.copy()
    return as_vector(x, name, 6).copy()


def _params_json(p: UR5Params, default: UR5Params) -> Any:
    return "default" if p == default else p.to_dict()


class Simulation:
    """One closed-loop run, computed incrementally.

    ``chunks()`` yields :class:`RunChunk` as the integration advances; ``result()`` finishes
    the run (consuming what is left) and returns the :class:`Run`. ``cancel()`` may be called
    from another thread. Arguments as :func:`simulate`.
    """

    def __init__(
        self,
        robot: UR5,
        controller: Controller,
        *,
        duration: float = 10.0,
        q0: ArrayLike | None = None,
        dq0: ArrayLike | None = None,
        reference: Any = None,
        plant: UR5Params | None = None,
        output_rate: float = 1000.0,
        control_rate: float | None = None,
        torque_limits: bool = False,
        rtol: float = 5e-8,
        atol: float = 1e-9,
        max_speed: float = 100.0,
        max_torque: float = 1e5,
        max_steps: int | None = None,
        method: str = "auto",
        label: dict[str, Any] | None = None,
    ) -> None:
        if not isinstance(robot, UR5):
            raise InvalidParameterError(f"robot must be a ur5core.UR5, got {type(robot).__name__}")
        if not isinstance(controller, Controller):
            raise InvalidParameterError(
                f"controller must come from ur5core.controllers.make, got {controller!r}"
            )
        if plant is not None and not isinstance(plant, UR5Params):
            raise InvalidParameterError(f"plant must be a UR5Params, got {type(plant).__name__}")
        self.robot = robot
        self.controller = controller
        self.plant = robot.params if plant is None else plant
        self.duration = positive(duration, "duration", hi=MAX_DURATION)
        self.output_rate = positive(output_rate, "output_rate", hi=MAX_OUTPUT_RATE)
        self.control_rate = (
            None
            if control_rate is None
            else positive(control_rate, "control_rate", hi=MAX_CONTROL_RATE)
        )
        if not isinstance(torque_limits, bool | np.bool_):
            raise InvalidParameterError(
                f"torque_limits must be a boolean, got {type(torque_limits).__name__}"
            )
        self.torque_limits = bool(torque_limits)
        if self.control_rate is not None:
            n_ctrl = math.floor(self.duration * self.control_rate + 1e-9)
            if n_ctrl > MAX_CONTROL_SAMPLES:
                # every controller sample restarts the solver (about 0.1 ms each)
                raise InvalidParameterError(
                    f"control_rate {self.control_rate:g} Hz over {self.duration:g} s gives "
                    f"{n_ctrl} controller samples, more than {MAX_CONTROL_SAMPLES}; lower "
                    "control_rate or shorten the run"
                )
        self.rtol = positive(rtol, "rtol", hi=1.0)
        self.atol = positive(atol, "atol", hi=1.0)
        self.max_speed = positive(max_speed, "max_speed", hi=1e6)
        self.max_torque = positive(max_torque, "max_torque", hi=1e12)
        if max_steps is None:
            # Far above what any stable run needs (about 200 steps per simulated second, 20
            # per sample when digital), so that only a runaway run exhausts it.
            per_s = 5000.0 + (20.0 * self.control_rate if self.control_rate else 0.0)
            max_steps = int(50_000 + per_s * self.duration)
        self.max_steps = int(positive(max_steps, "max_steps", hi=1e10))
        if not isinstance(method, str) or (method != "auto" and method not in _SOLVERS):
            raise InvalidParameterError(
                f"method must be 'auto' or one of {list(_SOLVERS)}, got {method!r}"
            )
        if method == "auto":
            # LSODA is about twice as fast per simulated second on the regulation loops, but
            # its BDF mode stalls at order 1 (steps of 1e-6 s) on a stiff loop driven by a
            # moving reference (ffw_pd: 10^4 steps against BDF's 10^2); scipy's BDF does not.
            method = "BDF" if controller.info.family == "tracking" else "LSODA"
        self.method = method
        self.q0 = _vec(q0, "q0", controller.default_q0())
        self.dq0 = _vec(dq0, "dq0", np.zeros(6))
        lo, hi = np.asarray(self.plant.q_min), np.asarray(self.plant.q_max)
        if np.any(self.q0 < lo) or np.any(self.q0 > hi):
            raise InvalidParameterError(
                f"q0 must lie within the plant's joint limits [{lo.min():g}, {hi.max():g}] "
                f"rad, got {self.q0.tolist()}"
            )
        if np.max(np.abs(self.dq0)) > self.max_speed:
            raise InvalidParameterError(
                f"|dq0| must not exceed max_speed = {self.max_speed:g} rad/s, got "
                f"{self.dq0.tolist()}"
            )
        n = int(math.floor(self.duration * self.output_rate + 1e-9)) + 1
        if n > MAX_SAMPLES:
            raise InvalidParameterError(
                f"duration * output_rate gives {n} samples, more than {MAX_SAMPLES}"
            )
        self._grid = np.arange(n) / self.output_rate
        controller.reset(self.q0, self.dq0, reference)
        self._target = controller.target
        if label is not None and not isinstance(label, dict):
            raise InvalidParameterError(f"label must be a dict, got {type(label).__name__}")
        self._label = label or {}
        self._cancel = threading.Event()
        self._lock = threading.Lock()
        self._gen: Iterator[RunChunk] | None = None
        self._run: Run | None = None
        self._parts: list[dict[str, F64]] = []
        self._events: list[RunEvent] = []
        self._status = RunStatus.COMPLETED
        self._reason: str | None = None
        self._t_reached = 0.0
        self._nfev = 0
        self._njev = 0
        self._nsteps = 0
        self._wall = 0.0

    # -- public --------------------------------------------------------------------------

    def cancel(self) -> None:
        """Ask the run to stop at the next solver step (thread-safe)."""
        self._cancel.set()

    def chunks(self, chunk_duration: float = 0.5) -> Iterator[RunChunk]:
        """Yield the run's samples in chunks of about ``chunk_duration`` simulated seconds."""
        cd = positive(chunk_duration, "chunk_duration", hi=MAX_DURATION)
        with self._lock:
            if self._gen is not None:
                raise InvalidParameterError("chunks() may be called once per Simulation")
            self._gen = self._generate(cd)
        yield from self._gen

    def result(self) -> Run:
        """The finished :class:`Run` (runs what is left of the simulation)."""
        if self._run is None:
            if self._gen is None:
                for _ in self.chunks(self.duration):
                    pass
            else:
                for _ in self._gen:
                    pass
            self._run = self._build()
        return self._run

    # -- the integration -----------------------------------------------------------------

    def _generate(self, chunk_duration: float) -> Iterator[RunChunk]:
        # Floating-point warnings of a diverging run are expected (the run reports it), but
        # the errstate must not leak into the consumer's code between yields.
        inner = self._integrate(chunk_duration)
        while True:
            with np.errstate(all="ignore"):
                try:
                    item = next(inner)
                except StopIteration:
                    return
            yield item

    def _integrate(self, chunk_duration: float) -> Iterator[RunChunk]:
        t_start = time.perf_counter()
        ctrl = self.controller
        plant = RigidBodyModel(self.plant)
        pmodel, pdata = plant.model, plant.model.createData()
        aba = plant.aba_unchecked
        has_friction = plant._has_friction
        lim = np.array(self.plant.tau_max) if self.torque_limits else None
        nz = ctrl.n_states
        n = 12 + nz
        atol_vec = np.full(n, self.atol)
        atol_vec[6:12] *= _ATOL_VEL
        eye6 = np.eye(6)
        digital = self.control_rate is not None
        held: dict[str, F64] = {}

        def tau_of(t: Any, q: F64, dq: F64, z: F64) -> F64:
            tau = ctrl.torque(t, q, dq, z)
            if lim is not None:
                tau = np.clip(tau, -lim, lim)
            return tau

        def f(t: float, y: F64) -> F64:
            self._nfev += 1
            q, dq, z = y[:6], y[6:12], y[12:]
            out = np.empty(n)
            out[:6] = dq
            if digital:
                out[6:12] = aba(q, dq, held["tau"])
                out[12:] = held["dz"]
            else:
                out[6:12] = aba(q, dq, tau_of(t, q, dq, z))
                if nz:
                    out[12:] = ctrl.state_derivative(t, q, dq, z)
            return out

        def jac(t: float, y: F64) -> F64:
            self._njev += 1
            q, dq, z = y[:6], y[6:12], y[12:]
            J = np.zeros((n, n))
            J[:6, 6:12] = eye6
            tau = held["tau"] if digital else tau_of(t, q, dq, z)
            tau_a = tau
            if has_friction:
                tau_a = tau - plant._friction(dq)
            ddq_dq, ddq_dv, minv = pin.computeABADerivatives(pmodel, pdata, q, dq, tau_a)
            if has_friction:
                ddq_dv = ddq_dv - minv * plant._friction_slope(dq)[None, :]
            if digital:
                J[6:12, :6] = ddq_dq
                J[6:12, 6:12] = ddq_dv
                return J
            tq, tdq, tz = ctrl.jacobian(t, q, dq, z)
            if lim is not None:
                free = (np.abs(tau) < lim).astype(float)[:, None]
                tq, tdq, tz = tq * free, tdq * free, tz * free
            J[6:12, :6] = ddq_dq + minv @ tq
            J[6:12, 6:12] = ddq_dv + minv @ tdq
            if nz:
                J[6:12, 12:] = minv @ tz
                zq, zdq, zz = ctrl.state_jacobian(t, q, dq, z)
                J[12:, :6], J[12:, 6:12], J[12:, 12:] = zq, zdq, zz
            return J

        # Breakpoints: the controller's update instants and, if digital, the sample instants.
        T = self.duration
        updates = {round(u, 12) for u in ctrl.update_times(T)}
        bps = set(updates)
        samples: set[float] = set()
        if digital:
            assert self.control_rate is not None
            k_max = int(math.floor(T * self.control_rate + 1e-9))
            samples = {round(k / self.control_rate, 12) for k in range(k_max + 1)}
            bps |= samples
        edges = sorted({0.0, T} | {b for b in bps if 0.0 < b < T})

        grid = self._grid
        ng = grid.shape[0]
        k_out = 0  # next grid index to produce
        raw_t: list[F64] = []
        raw_y: list[F64] = []
        raw_tau: list[F64 | None] = []
        emitted = 0
        emitted_samples = 0
        next_emit = chunk_duration
        eps = 1e-9
        y = np.concatenate([self.q0, self.dq0, ctrl.initial_state(self.q0, self.dq0)])

        def finalize() -> None:
            if not raw_t:
                return
            ts = np.concatenate(raw_t)
            ys = np.vstack(raw_y)
            if digital:
                # Zero-order hold: each entry carries the torque held over its samples.
                taus = [
                    np.tile(np.asarray(tu), (tt.shape[0], 1))
                    for tt, tu in zip(raw_t, raw_tau, strict=True)
                ]
            else:
                # One segment (constant discrete memory): one batched evaluation of the law.
                q, dq, z = ys[:, :6], ys[:, 6:12], ys[:, 12:]
                if ts.shape[0] > 1:
                    taus = [tau_of(ts, q, dq, z)]
                else:
                    taus = [tau_of(float(ts[0]), q[0], dq[0], z[0])[None, :]]
            raw_t.clear()
            raw_y.clear()
            raw_tau.clear()
            tau = np.vstack(taus)
            bad = ~np.all(np.isfinite(tau), axis=1) | (
                np.max(np.abs(tau), axis=1) > self.max_torque
            )
            if np.any(bad) and self._status is RunStatus.COMPLETED:
                i = int(np.argmax(bad))
                self._diverge(f"|tau| exceeded {self.max_torque:g} N m at t = {ts[i]:.6g} s")
                ts, ys, tau = ts[:i], ys[:i], tau[:i]
            self._parts.append(self._assemble(ts, ys, tau))

        def chunk() -> Iterator[RunChunk]:
            nonlocal emitted, emitted_samples, next_emit
            finalize()
            new = self._parts[emitted:]
            emitted = len(self._parts)
            t_now = self._t_reached
            next_emit = (math.floor(t_now / chunk_duration + 1e-9) + 1) * chunk_duration
            if not new:
                return
            arrays = {k: np.concatenate([p[k] for p in new]) for k in new[0]}
            m = int(arrays["t"].shape[0])
            if m == 0:
                return
            yield RunChunk(emitted_samples, arrays, min(1.0, t_now / T), t_now)
            emitted_samples += m

        for i_seg in range(len(edges) - 1):
            ta, tb = edges[i_seg], edges[i_seg + 1]
            last = i_seg == len(edges) - 2
            key = round(ta, 12)
            if key in updates:
                q, dq, z = y[:6], y[6:12], y[12:]
                data = ctrl.update(ta, q, dq, z)
                if data is not None:
                    self._events.append(RunEvent(ta, "ilc_update", data))
            tau_hold: F64 | None = None
            if digital and key in samples:
                q, dq, z = y[:6], y[6:12], y[12:]
                held["tau"] = tau_of(ta, q, dq, z)
                held["dz"] = ctrl.state_derivative(ta, q, dq, z) if nz else np.zeros(0)
            if digital:
                tau_hold = held["tau"].copy()
            # A grid sample at ta belongs to this segment (right-continuous outputs).
            if k_out < ng and grid[k_out] <= ta + eps:
                raw_t.append(grid[k_out : k_out + 1].copy())
                raw_y.append(y[None, :].copy())
                raw_tau.append(tau_hold)
                k_out += 1
            upper = tb + eps if last else tb - eps
            solver = _SOLVERS[self.method](f, ta, y, tb, rtol=self.rtol, atol=atol_vec, jac=jac)
            while solver.status == "running":
                if self._status is not RunStatus.COMPLETED:
                    break
                if self._cancel.is_set():
                    self._status = RunStatus.CANCELLED
                    self._reason = f"cancelled at t = {solver.t:.6g} s"
                    break
                if self._nsteps >= self.max_steps:
                    self._diverge(
                        f"step budget of {self.max_steps} solver steps exhausted at "
                        f"t = {solver.t:.6g} s"
                    )
                    break
                try:
                    msg = solver.step()
                except (ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
                    self._diverge(f"the dynamics failed at t = {solver.t:.6g} s: {exc}")
                    break
                self._nsteps += 1
                if solver.status == "failed":
                    self._diverge(f"the solver failed at t = {solver.t:.6g} s: {msg}")
                    break
                yn = solver.y
                if not np.all(np.isfinite(yn)):
                    self._diverge(f"the state became non-finite at t = {solver.t:.6g} s")
                    break
                speed = float(np.max(np.abs(yn[6:12])))
                if speed > self.max_speed:
                    self._diverge(
                        f"|dq| reached {speed:.3g} rad/s (> {self.max_speed:g}) at "
                        f"t = {solver.t:.6g} s"
                    )
                    break
                t_new = solver.t
                self._t_reached = t_new
                t_lim = upper if solver.status == "finished" else min(t_new, upper)
                k_hi = int(np.searchsorted(grid, t_lim, side="right"))
                if k_hi > k_out:
                    ts = grid[k_out:k_hi]
                    ys = np.asarray(solver.dense_output()(ts)).T.reshape(-1, n)
                    raw_t.append(ts.copy())
                    raw_y.append(ys)
                    raw_tau.append(tau_hold)
                    k_out = k_hi
                if t_new >= next_emit - eps:
                    yield from chunk()
            if self._status is not RunStatus.COMPLETED:
                break
            y = solver.y.copy()
            self._t_reached = tb
            finalize()
            if self._status is not RunStatus.COMPLETED:
                break
        yield from chunk()
        self._wall = time.perf_counter() - t_start

    def _diverge(self, reason: str) -> None:
        if self.control_rate is not None:
            reason += (
                f" (controller sampled at {self.control_rate:g} Hz with zero-order hold: a "
                "sampled loop is unstable when Kd T exceeds about twice the smallest joint "
                "inertia; add plant armature or raise control_rate)"
            )
        if self._status is RunStatus.COMPLETED:
            self._status = RunStatus.DIVERGED
            self._reason = reason

    def _assemble(self, ts: F64, ys: F64, tau: F64) -> dict[str, F64]:
        m = ts.shape[0]
        q, dq = ys[:, :6], ys[:, 6:12]
        tgt = self._target
        p = kinematics.fk(self.plant, q)[:, :3, 3] if m else np.zeros((0, 3))
        if isinstance(tgt, JointTarget):
            qd, dqd, ddqd = tgt.sample(ts)
            p_d = kinematics.fk(self.plant, qd)[:, :3, 3] if m else np.zeros((0, 3))
            e = qd - q
        else:
            assert isinstance(tgt, CartesianTarget)
            qd = np.full((m, 6), np.nan)
            dqd, ddqd, e = qd.copy(), qd.copy(), qd.copy()
            p_d = np.tile(tgt.p_d, (m, 1))
        return {
            "t": ts,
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
        }

    def _build(self) -> Run:
        if self._parts:
            arrays = {k: np.concatenate([p[k] for p in self._parts]) for k in self._parts[0]}
        else:
            arrays = {k: np.zeros((0, _WIDTH[k])) if _WIDTH[k] else np.zeros(0) for k in _WIDTH}
        ctrl = self.controller
        info: dict[str, Any] = {
            "solver": self.method,
            "steps": self._nsteps,
            "dynamics_evaluations": self._nfev,
            "jacobian_evaluations": self._njev,
            "wall_time": self._wall,
            "real_time_factor": (self._t_reached / self._wall) if self._wall > 0 else None,
            "samples": int(arrays["t"].shape[0]),
        }
        info.update(ctrl.run_info(self.plant))
        default = UR5Params()
        config: dict[str, Any] = {
            "controller": ctrl.info.id,
            "params": ctrl.params.to_dict(),
            "duration": self.duration,
            "q0": self.q0.tolist(),
            "dq0": self.dq0.tolist(),
            "reference": self._target.to_dict() if self._target is not None else None,
            "model": _params_json(ctrl.model, default),
            "plant": _params_json(self.plant, default),
            "output_rate": self.output_rate,
            "control_rate": self.control_rate,
            "torque_limits": self.torque_limits,
            "rtol": self.rtol,
            "atol": self.atol,
        }
        config.update(self._label)
        with np.errstate(all="ignore"):  # a diverged run may hold huge values
            metrics = compute_metrics(
                arrays,
                family=ctrl.info.family,
                q0=self.q0,
                tau_max=np.array(self.plant.tau_max),
            )
        extras = {k: arrays[k] for k in EXTRA_KEYS}
        return Run(
            status=self._status,
            reason=self._reason,
            t_end=self._t_reached if self._status is not RunStatus.COMPLETED else self.duration,
            t=arrays["t"],
            q=arrays["q"],
            dq=arrays["dq"],
            tau=arrays["tau"],
            qd=arrays["qd"],
            dqd=arrays["dqd"],
            e=arrays["e"],
            p=arrays["p"],
            p_d=arrays["p_d"],
            events=tuple(self._events),
            metrics=metrics,
            info=info,
            config=config,
            extras=extras,
        )


def simulate(
    robot: UR5,
    controller: Controller,
    *,
    duration: float = 10.0,
    q0: ArrayLike | None = None,
    dq0: ArrayLike | None = None,
    reference: Any = None,
    plant: UR5Params | None = None,
    output_rate: float = 1000.0,
    control_rate: float | None = None,
    torque_limits: bool = False,
    rtol: float = 5e-8,
    atol: float = 1e-9,
    **options: Any,
) -> Run:
    """Simulate ``controller`` on ``robot`` (or on ``plant``) and return the :class:`Run`.

    Args:
        robot: the arm (its params are the plant unless ``plant`` is given).
        controller: from :func:`ur5core.controllers.make` (its ``model`` are the hats).
        duration: simulated time [s], at most 3600.
        q0, dq0: (6,) initial state [rad, rad/s]; default zeros (Cartesian controllers:
            :data:`ur5core.controllers.Q0_CARTESIAN`, a regular posture).
        reference: overrides the controller's target: ``qd`` (6,) for regulation; a
            ``JointInterpolation`` (or anything with ``evaluate(t)``) or ``qf`` (6,) for
            tracking; ``p_d`` (3,) or a pose ``T_d`` (4, 4) for Cartesian control.
        plant: the simulated arm's :class:`UR5Params` (payload, armature, friction, ...).
        output_rate: output grid rate [Hz].
        control_rate: None for the continuous-time controller of the report; a rate [Hz]
            for a sampled controller with zero-order hold.
        torque_limits: clip tau to ``plant.tau_max``.
        rtol, atol: the solver's tolerances; ``atol`` [rad] applies to q and the controller
            states, 100 ``atol`` to the velocities. The defaults keep every scenario within
            1e-6 rad of a run at 1e-4 times tighter tolerances.
        **options: ``max_speed`` [rad/s], ``max_torque`` [N m], ``max_steps``, ``method``
            (``"auto"``, ``"LSODA"``, ``"BDF"``, ``"Radau"``).
    """
    unknown = sorted(set(options) - _OPTIONS)
    if unknown:
        raise InvalidParameterError(
            f"unknown simulate option(s) {unknown}. Available: {sorted(_OPTIONS)}"
        )
    sim = Simulation(
        robot,
        controller,
        duration=duration,
        q0=q0,
        dq0=dq0,
        reference=reference,
        plant=plant,
        output_rate=output_rate,
        control_rate=control_rate,
        torque_limits=torque_limits,
        rtol=rtol,
        atol=atol,
        **options,
    )
    return sim.result()
