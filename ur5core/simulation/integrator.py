"""The stepping loop: integrate each segment of the schedule with a stiff scipy solver, check
every step for divergence or a cancel request, resample the solver's dense output on the
uniform output grid and hand out the samples in chunks.

**Divergence** (a non-finite state, ``|dq|`` above ``max_speed``, ``|tau|`` above
``max_torque``, the solver failing or the step budget running out) stops the run cleanly with
status ``diverged`` and a reason that gives the time. A cancel request (a
:class:`threading.Event`, set from any thread) stops it between solver steps with status
``cancelled``.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Generator, Iterator
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import BDF, LSODA, Radau

from .._validation import all_finite
from ..controllers.base import CartesianTarget, Controller, JointTarget
from ..params import UR5Params
from .closed_loop import ClosedLoop
from .options import SimOptions
from .run import RunChunk, RunEvent, RunStatus, derived_signals, join_samples
from .schedule import Schedule, Segment
from .solvers import dense_states, make_solver
from .span import divergence_reason, integrate_span

__all__ = ["Integrator"]

F64 = NDArray[np.float64]

#: The velocities' absolute tolerance is this times ``atol`` (which applies to q and to the
#: controller states): velocity errors in the stiff modes decay within microseconds, and the
#: position accuracy is unchanged (every scenario stays within 5e-7 rad of a 1e-4 tighter
#: run) with 1.5 to 3 times fewer steps.
_ATOL_VEL = 100.0
_SOLVERS: dict[str, Any] = {"odeint": None, "LSODA": LSODA, "BDF": BDF, "Radau": Radau}
#: [s] the longest span of one odeint call (spans end on its multiples, whatever the
#: chunks asked for, so that a streamed run equals the one-shot one): a continuous run hands
#: out its samples at least this often in simulated time. A restart costs LSODA about 60
#: steps, some 6 % of a 10 s regulation run's; every scenario of the report fits in one span.
SPAN = 10.0
_EPS = 1e-9  # [s] time comparisons of grid samples and segment bounds


class _OutputBuffer:
    """Closed-loop states on the output grid, awaiting their torque (see ``Integrator``).

    Each entry is a block of grid times, their states and, with a sampled controller, the
    torque held over them (None when the torque is the continuous law's).
    """

    def __init__(self, grid: F64, size: int) -> None:
        self.grid = grid
        self.next_index = 0  # the next grid sample to produce
        self._size = size
        self._t: list[F64] = []
        self._y: list[F64] = []
        self._held: list[F64 | None] = []

    def take_start(self, t_start: float, y: F64, held: F64 | None) -> None:
        """The grid sample at a segment's start, if there is one (outputs are right-continuous,
        so it belongs to the segment that starts there)."""
        k = self.next_index
        if k < self.grid.shape[0] and self.grid[k] <= t_start + _EPS:
            self._append(self.grid[k : k + 1].copy(), y[None, :].copy(), held)
            self.next_index = k + 1

    def take_dense(self, solver: Any, t_limit: float, held: F64 | None) -> None:
        """The grid samples up to ``t_limit`` [s] from the solver's last step."""
        k_hi = int(np.searchsorted(self.grid, t_limit, side="right"))
        if k_hi > self.next_index:
            t = self.grid[self.next_index : k_hi]
            y = dense_states(solver, t).reshape(-1, self._size)
            self._append(t.copy(), y, held)
            self.next_index = k_hi

    def take_rows(self, t: F64, y: F64, held: F64 | None) -> None:
        """States ``y`` (m, n) at the next ``m`` grid samples ``t`` (m,)."""
        if t.shape[0]:
            self._append(t.copy(), y, held)
            self.next_index += t.shape[0]

    def drain(self) -> tuple[list[F64], list[F64], list[F64 | None]]:
        """Every buffered block (times, states, held torques), emptying the buffer."""
        out = (self._t, self._y, self._held)
        self._t, self._y, self._held = [], [], []
        return out

    def _append(self, t: F64, y: F64, held: F64 | None) -> None:
        self._t.append(t)
        self._y.append(y)
        self._held.append(held)


class Integrator:
    """One run's integration, resampling and chunking; it keeps what the run's result needs.

    Attributes:
        status, reason: how the run ended so far (and why, with the time).
        t_reached: simulated time reached [s].
        steps: solver steps taken.
        events: the controller's discrete events.
        parts: the output samples' arrays, block by block (see :func:`derived_signals`).
        loop: the closed loop (built when :meth:`run` starts), for its evaluation counts.
        wall_time: wall-clock duration of :meth:`run` [s].
    """

    def __init__(  # noqa: PLR0917 - the resolved run, passed once by Simulation
        self,
        controller: Controller,
        plant: UR5Params,
        options: SimOptions,
        method: str,
        q0: F64,
        dq0: F64,
        cancel: threading.Event,
    ) -> None:
        self._controller = controller
        self._plant = plant
        self._options = options
        self._solver = _SOLVERS[method]
        self._max_steps = options.step_budget()
        self._q0, self._dq0 = q0, dq0
        self._cancel = cancel
        target = controller.target
        assert target is not None, "the controller is reset before the run"
        self._target: JointTarget | CartesianTarget = target
        self._grid = options.output_grid()
        self.status = RunStatus.COMPLETED
        self.reason: str | None = None
        self.t_reached = 0.0
        self.steps = 0
        self.events: list[RunEvent] = []
        self.parts: list[dict[str, F64]] = []
        self.loop: ClosedLoop | None = None
        self.wall_time = 0.0
        # the last output sample seen, for the joint-limit crossings between blocks
        self._last_q: tuple[float, F64] | None = None

    def run(self, chunk_duration: float, *, chunks: bool = True) -> Iterator[RunChunk]:
        """Integrate the whole run, yielding chunks of about ``chunk_duration`` [s] (none with
        ``chunks=False``: the samples then only go to :attr:`parts`)."""
        t_start = time.perf_counter()
        self._chunks = chunks
        opts = self._options
        self.loop = loop = ClosedLoop(
            self._plant,
            self._controller,
            torque_limits=opts.torque_limits,
            sampled=opts.control_rate is not None,
            joint_limits=opts.joint_limits,
        )
        self._atol = np.full(loop.size, opts.atol)
        self._atol[6:12] *= _ATOL_VEL
        self._buffer = _OutputBuffer(self._grid, loop.size)
        self._chunk_duration = chunk_duration
        self._emitted_parts = 0
        self._emitted_samples = 0
        self._next_emit = chunk_duration
        schedule = Schedule.build(
            opts.duration, self._controller.update_times(opts.duration), opts.control_rate
        )
        y = loop.initial_state(self._q0, self._dq0)
        for segment in schedule.segments():
            held = self._enter_segment(segment, y)
            integrate = self._span_segment if self._solver is None else self._integrate_segment
            end = yield from integrate(segment, y, held)
            if self.status is not RunStatus.COMPLETED or end is None:
                break
            y = end
            self.t_reached = segment.end
            self._resample()
            if self.status is not RunStatus.COMPLETED:
                break
        yield from self._emit()
        self.wall_time = time.perf_counter() - t_start

    # -- the steps -------------------------------------------------------------------------

    def _enter_segment(self, segment: Segment, y: F64) -> F64 | None:
        """The discrete events at the segment's start; returns the torque held over it."""
        assert self.loop is not None
        t, (q, dq, z) = segment.start, (y[:6], y[6:12], y[12:])
        if segment.update:
            data = self._controller.update(t, q, dq, z)
            if data is not None:
                self.events.append(RunEvent(t, "ilc_update", data))
        hold = self.loop.hold
        if hold is not None and segment.sample:
            self.loop.sample(t, y)
        held = hold.tau.copy() if hold is not None else None
        self._buffer.take_start(t, y, held)
        return held

    def _integrate_segment(
        self, segment: Segment, y: F64, held: F64 | None
    ) -> Generator[RunChunk, None, Any]:
        """Step the solver over the segment, resampling each step; yields the chunks due.

        Returns the state at the segment's end.
        """
        assert self.loop is not None
        loop, opts = self.loop, self._options
        # the end sample of the run belongs to the last segment, others' to the next one
        upper = segment.end + _EPS if segment.last else segment.end - _EPS
        solver = make_solver(
            self._solver,
            loop.derivative,
            segment.start,
            y,
            segment.end,
            opts.rtol,
            self._atol,
            loop.jacobian,
        )
        while solver.status == "running" and self._may_step(solver) and self._step(solver):
            t_limit = upper if solver.status == "finished" else min(solver.t, upper)
            self._buffer.take_dense(solver, t_limit, held)
            if solver.t >= self._next_emit - _EPS:
                yield from self._emit()
        return solver.y.copy()

    def _span_segment(
        self, segment: Segment, y: F64, held: F64 | None
    ) -> Generator[RunChunk, None, F64 | None]:
        """``method="odeint"``: the segment in spans of at most :data:`SPAN` (one odeint call
        each, ending on multiples of it); yields the chunks due after each.

        Returns the state at the segment's end, None when the run stopped in it.
        """
        assert self.loop is not None
        loop, opts, buffer = self.loop, self._options, self._buffer
        t0 = segment.start
        while t0 < segment.end:
            t1 = min(segment.end, (math.floor(t0 / SPAN + _EPS) + 1) * SPAN)
            if segment.end - t1 < _EPS:
                t1 = segment.end
            at_end = t1 == segment.end
            # the end sample of the run belongs to the last segment, others' to the next one
            upper = t1 - _EPS if at_end and not segment.last else t1 + _EPS
            k_hi = int(np.searchsorted(buffer.grid, upper, side="right"))
            out_t = buffer.grid[buffer.next_index : k_hi]
            left = self._max_steps - self.steps
            if left <= 0:
                self._diverge(self._budget_reason(t0))
                return None
            part = integrate_span(loop.derivative, loop.jacobian, y, t0, t1, out_t, opts.rtol,
                                  self._atol, left, opts.max_speed, self._cancel)  # fmt: skip
            self.steps += part.steps
            buffer.take_rows(part.rows, part.states, held)
            self.t_reached = part.t_reached
            if part.cancelled:
                self.status = RunStatus.CANCELLED
                self.reason = f"cancelled at t = {part.t_reached:.6g} s"
            elif part.out_of_steps:
                self._diverge(self._budget_reason(part.t_reached))
            elif part.reason is not None:
                self._diverge(part.reason)
            if part.end is None:
                return None
            y, t0 = part.end, t1
            if t1 >= self._next_emit - _EPS:
                yield from self._emit()
        return y

    def _budget_reason(self, t: float) -> str:
        return f"step budget of {self._max_steps} solver steps exhausted at t = {t:.6g} s"

    def _may_step(self, solver: Any) -> bool:
        """Whether to take another step: not diverged, not cancelled, within the budget."""
        if self.status is not RunStatus.COMPLETED:
            return False
        if self._cancel.is_set():
            self.status = RunStatus.CANCELLED
            self.reason = f"cancelled at t = {solver.t:.6g} s"
            return False
        if self.steps >= self._max_steps:
            self._diverge(self._budget_reason(solver.t))
            return False
        return True

    def _step(self, solver: Any) -> bool:
        """One solver step and the divergence checks of its state; False if it diverged."""
        try:
            message = solver.step()
        except (ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
            self._diverge(f"the dynamics failed at t = {solver.t:.6g} s: {exc}")
            return False
        self.steps += 1
        if solver.status == "failed":
            self._diverge(f"the solver failed at t = {solver.t:.6g} s: {message}")
            return False
        y = solver.y
        finite = all_finite(y)
        speed = float(np.abs(y[6:12]).max()) if finite else math.nan
        if not finite or speed > self._options.max_speed:
            self._diverge(
                f"{divergence_reason(speed, self._options.max_speed)} at t = {solver.t:.6g} s"
            )
            return False
        self.t_reached = solver.t
        return True

    def _resample(self) -> None:
        """The buffered grid states' torques, checked, and their derived signals as a part."""
        ts, ys, held = self._buffer.drain()
        if not ts:
            return
        t, y = np.concatenate(ts), np.vstack(ys)
        tau = self._torques(ts, t, y, held)
        limit = self._options.max_torque
        # the usual case in two whole-array reductions (a row-wise pass costs about ten times
        # more), the rows only when that finds something
        fine = all_finite(tau) and not np.abs(tau).max(initial=0.0) > limit
        bad = None if fine else ~np.all(np.isfinite(tau), axis=1) | (np.abs(tau).max(1) > limit)
        if bad is not None and bad.any() and self.status is RunStatus.COMPLETED:
            i = int(np.argmax(bad))
            self._diverge(f"|tau| exceeded {self._options.max_torque:g} N m at t = {t[i]:.6g} s")
            t, y, tau = t[:i], y[:i], tau[:i]
        self._limit_events(t, y[:, :6])
        self.parts.append(
            derived_signals(t, y, tau, self._target, self._plant, self._controller.state_signal)
        )

    def _limit_events(self, t: F64, q: F64) -> None:
        """A ``"joint_limit"`` event each time a joint leaves ``[q_min, q_max]`` between output
        samples ``t`` (m,), ``q`` (m, 6); its time is interpolated linearly to the crossing."""
        if t.shape[0] == 0:
            return
        lo, hi = np.asarray(self._plant.q_min), np.asarray(self._plant.q_max)
        if not ((q > hi) | (q < lo)).any():
            self._last_q = (float(t[-1]), q[-1].copy())  # no sample outside: no event
            return
        if self._last_q is not None:
            t = np.concatenate([[self._last_q[0]], t])
            q = np.vstack([self._last_q[1], q])
        else:
            # a joint that starts outside its range leaves it at t = 0
            for j in np.flatnonzero((q[0] > hi) | (q[0] < lo)):
                self._limit_event(float(t[0]), int(j), float(q[0, j]), lo, hi)
        self._last_q = (float(t[-1]), q[-1].copy())
        outside = (q > hi) | (q < lo)
        for k, j in zip(*np.nonzero(~outside[:-1] & outside[1:]), strict=True):
            bound = hi[j] if q[k + 1, j] > hi[j] else lo[j]
            frac = (bound - q[k, j]) / (q[k + 1, j] - q[k, j])
            t_cross = float(t[k] + frac * (t[k + 1] - t[k]))
            self._limit_event(t_cross, int(j), float(bound), lo, hi)

    def _limit_event(self, t: float, j: int, value: float, lo: F64, hi: F64) -> None:
        self.events.append(
            RunEvent(
                t,
                "joint_limit",
                {
                    "joint": j + 1,
                    "value": value,
                    "limit": "q_max" if value >= hi[j] else "q_min",
                    "q_min": float(lo[j]),
                    "q_max": float(hi[j]),
                    "end_stop": self._options.joint_limits,
                },
            )
        )

    def _torques(self, ts: list[F64], t: F64, y: F64, held: list[F64 | None]) -> F64:
        """(m, 6) the torque applied at each buffered sample (blocks ``ts``, all of ``t``)."""
        assert self.loop is not None
        if self.loop.hold is not None:
            # Zero-order hold: each block carries the torque held over its samples.
            return np.vstack(
                [np.tile(np.asarray(h), (tb.shape[0], 1)) for tb, h in zip(ts, held, strict=True)]
            )
        # One segment (constant discrete memory): one batched evaluation of the law.
        q, dq, z = y[:, :6], y[:, 6:12], y[:, 12:]
        if t.shape[0] > 1:
            return np.vstack([self.loop.torque(t, q, dq, z)])
        return np.vstack([self.loop.torque(float(t[0]), q[0], dq[0], z[0])[None, :]])

    def _emit(self) -> Iterator[RunChunk]:
        """Resample what is buffered and yield the samples not handed out yet as one chunk."""
        self._resample()
        new = self.parts[self._emitted_parts :]
        self._emitted_parts = len(self.parts)
        t_now, size = self.t_reached, self._chunk_duration
        self._next_emit = (math.floor(t_now / size + 1e-9) + 1) * size
        if not new or not self._chunks:
            return
        arrays = join_samples(new)
        m = int(arrays["t"].shape[0])
        if m == 0:
            return
        progress = min(1.0, t_now / self._options.duration)
        yield RunChunk(self._emitted_samples, arrays, progress, t_now)
        self._emitted_samples += m

    def _diverge(self, reason: str) -> None:
        rate = self._options.control_rate
        if rate is not None:
            reason += (
                f" (controller sampled at {rate:g} Hz with zero-order hold: a "
                "sampled loop is unstable when Kd T exceeds about twice the smallest joint "
                "inertia; add plant armature or raise control_rate)"
            )
        if self.status is RunStatus.COMPLETED:
            self.status = RunStatus.DIVERGED
            self.reason = reason
