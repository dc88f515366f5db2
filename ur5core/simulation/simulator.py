"""The public front of the simulator: :class:`Simulation` (one run, streamed or at once) and
:func:`simulate` (the one-shot form). Both take the options as keywords or a
:class:`SimOptions`."""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Iterator
from typing import Any

import numpy as np

from .._validation import positive
from ..collision import Environment
from ..controllers.base import Controller
from ..errors import InvalidParameterError
from ..metrics import compute_metrics
from ..params import UR5Params, default_params
from ..robot import UR5
from .contact import contact_check
from .integrator import Integrator
from .options import MAX_DURATION, SimOptions
from .run import EXTRA_KEYS, Run, RunChunk, RunStatus, join_samples

__all__ = ["Simulation", "simulate"]


def _params_json(p: UR5Params, default: UR5Params) -> Any:
    return "default" if p == default else p.to_dict()


def _option(name: str) -> Any:
    """A read-only attribute of a Simulation that is its options' field ``name``."""
    return property(lambda self: getattr(self.options, name), doc=f"``options.{name}``.")


class Simulation:
    """One closed-loop run, computed incrementally.

    ``chunks()`` yields :class:`RunChunk` as the integration advances; ``result()`` finishes
    the run (consuming what is left) and returns the :class:`Run`. ``cancel()`` may be called
    from another thread.

    Args:
        robot: the arm (its params are the plant unless ``plant`` is given).
        controller: from :func:`ur5core.controllers.make` (its ``model`` are the hats);
            reset here with the initial state and the reference.
        options: a :class:`SimOptions` (default: its defaults), changed by ``**changes``.
        **changes: any field of :class:`SimOptions` by name (``duration=2.0``, ...).

    Attributes:
        options: the options in effect; ``duration``, ``output_rate``, ``control_rate``,
            ``torque_limits``, ``joint_limits``, ``rtol``, ``atol``, ``max_speed``, ``max_torque``
            read them.
        plant: the simulated arm's :class:`UR5Params`.
        method: the solver (``"auto"`` resolved for this controller).
        max_steps: the solver's step budget (:meth:`SimOptions.step_budget`).
        q0, dq0: (6,) initial state [rad, rad/s].
    """

    duration = _option("duration")
    output_rate = _option("output_rate")
    control_rate = _option("control_rate")
    torque_limits = _option("torque_limits")
    joint_limits = _option("joint_limits")
    rtol = _option("rtol")
    atol = _option("atol")
    max_speed = _option("max_speed")
    max_torque = _option("max_torque")

    def __init__(
        self,
        robot: UR5,
        controller: Controller,
        options: SimOptions | None = None,
        **changes: Any,
    ) -> None:
        if not isinstance(robot, UR5):
            raise InvalidParameterError(f"robot must be a ur5core.UR5, got {type(robot).__name__}")
        if not isinstance(controller, Controller):
            raise InvalidParameterError(
                f"controller must come from ur5core.controllers.make, got {controller!r}"
            )
        self.options = opts = SimOptions.of(options, **changes)
        self.robot = robot
        self.controller = controller
        self.plant = robot.params if opts.plant is None else opts.plant
        self.method = opts.method
        if self.method == "auto":
            # odeint steps the whole span in compiled code: 1.5 to 3.5 times less integration
            # time than solve_ivp's LSODA or BDF stepped from Python (a whole run 1.3 - 2.3x),
            # every scenario within 5e-7 rad of them (benchmarks/simulation.py). solve_ivp's LSODA
            # stalls at order 1 on ffw_pd; odeint's LSODA does not (500 steps, BDF's 300).
            self.method = "odeint"
        self.max_steps = opts.step_budget()
        self.q0 = controller.default_q0().copy() if opts.q0 is None else np.array(opts.q0)
        self.dq0 = np.zeros(6) if opts.dq0 is None else np.array(opts.dq0)
        lo, hi = np.asarray(self.plant.q_min), np.asarray(self.plant.q_max)
        if np.any(self.q0 < lo) or np.any(self.q0 > hi):
            raise InvalidParameterError(
                f"q0 must lie within the plant's joint limits [{lo.min():g}, {hi.max():g}] "
                f"rad, got {self.q0.tolist()}"
            )
        controller.reset(self.q0, self.dq0, opts.reference)
        self._target = controller.target
        self._cancel = threading.Event()
        self._lock = threading.Lock()
        self._integrator = Integrator(
            controller, self.plant, opts, self.method, self.q0, self.dq0, self._cancel
        )
        self._gen: Iterator[RunChunk] | None = None
        self._run: Run | None = None

    def cancel(self) -> None:
        """Ask the run to stop at the next solver step (thread-safe)."""
        self._cancel.set()

    def chunks(self, chunk_duration: float = 0.5) -> Iterator[RunChunk]:
        """Yield the run's samples in chunks of about ``chunk_duration`` simulated seconds."""
        size = positive(chunk_duration, "chunk_duration", hi=MAX_DURATION)
        with self._lock:
            if self._gen is not None:
                raise InvalidParameterError("chunks() may be called once per Simulation")
            self._gen = self._generate(size)
        yield from self._gen

    def result(self) -> Run:
        """The finished :class:`Run` (runs what is left of the simulation)."""
        if self._run is None:
            with self._lock:
                if self._gen is None:  # nobody streams: no chunks to assemble
                    self._gen = self._generate(self.duration, chunks=False)
            for _ in self._gen:
                pass
            self._run = self._build()
        return self._run

    def _generate(self, chunk_duration: float, *, chunks: bool = True) -> Iterator[RunChunk]:
        # Floating-point warnings of a diverging run are expected (the run reports it), but
        # the errstate must not leak into the consumer's code between yields.
        inner = self._integrator.run(chunk_duration, chunks=chunks)
        while True:
            with np.errstate(all="ignore"):
                try:
                    item = next(inner)
                except StopIteration:
                    return
            yield item

    # -- the result ------------------------------------------------------------------------

    def _info(self, samples: int) -> dict[str, Any]:
        done = self._integrator
        wall = done.wall_time
        info: dict[str, Any] = {
            "solver": self.method,
            "steps": done.steps,
            "dynamics_evaluations": done.loop.evaluations if done.loop else 0,
            "jacobian_evaluations": done.loop.jacobian_evaluations if done.loop else 0,
            "wall_time": wall,
            "real_time_factor": (done.t_reached / wall) if wall > 0 else None,
            "samples": samples,
        }
        info.update(self.controller.run_info(self.plant))
        return info

    def _config(self) -> dict[str, Any]:
        ctrl, opts, default = self.controller, self.options, default_params()
        target = self._target
        config: dict[str, Any] = {
            "controller": ctrl.info.id,
            "params": ctrl.params.to_dict(),
            "duration": opts.duration,
            "q0": self.q0.tolist(),
            "dq0": self.dq0.tolist(),
            "reference": target.to_dict() if target is not None else None,
            "model": _params_json(ctrl.model, default),
            "plant": _params_json(self.plant, default),
            "output_rate": opts.output_rate,
            "control_rate": opts.control_rate,
            "torque_limits": opts.torque_limits,
            "joint_limits": opts.joint_limits,
            "rtol": opts.rtol,
            "atol": opts.atol,
            "environment": (opts.environment or Environment()).to_dict(),
        }
        config.update(opts.label or {})
        return config

    def _build(self) -> Run:
        done = self._integrator
        # One part (one segment, not streamed in pieces): its arrays are the run's, uncopied
        # (a streamed chunk holds a copy).
        arrays = dict(done.parts[0]) if len(done.parts) == 1 else join_samples(done.parts)
        with np.errstate(all="ignore"):  # a diverged run may hold huge values
            metrics = compute_metrics(
                arrays,
                family=self.controller.info.family,
                q0=self.q0,
                tau_max=np.array(self.plant.tau_max),
            )
        contacts, clearance = contact_check(self.plant, arrays, self.options.environment)
        metrics = dataclasses.replace(metrics, min_clearance=clearance)
        completed = done.status is RunStatus.COMPLETED
        return Run(
            status=done.status,
            reason=done.reason,
            t_end=self.duration if completed else done.t_reached,
            t=arrays["t"],
            q=arrays["q"],
            dq=arrays["dq"],
            tau=arrays["tau"],
            qd=arrays["qd"],
            dqd=arrays["dqd"],
            e=arrays["e"],
            p=arrays["p"],
            p_d=arrays["p_d"],
            events=tuple(sorted([*done.events, *contacts], key=lambda e: e.t)),
            metrics=metrics,
            info=self._info(int(arrays["t"].shape[0])),
            config=self._config(),
            extras={
                k: arrays[k] for k in (*EXTRA_KEYS, self.controller.state_signal) if k in arrays
            },
        )


def simulate(
    robot: UR5, controller: Controller, options: SimOptions | None = None, **changes: Any
) -> Run:
    """Simulate ``controller`` on ``robot`` (or on the options' ``plant``) and return the
    :class:`Run`.

    Args:
        robot: the arm (its params are the plant unless ``plant`` is given).
        controller: from :func:`ur5core.controllers.make` (its ``model`` are the hats).
        options: a :class:`SimOptions` (default: its defaults), changed by ``**changes``.
        **changes: any field of :class:`SimOptions` by name: ``duration`` [s], ``q0``,
            ``dq0``, ``reference``, ``plant``, ``output_rate`` [Hz], ``control_rate`` [Hz],
            ``torque_limits``, ``rtol``, ``atol``, ``max_speed``, ``max_torque``,
            ``max_steps``, ``method``, ``label``, ``environment`` (of the contact check).
    """
    return Simulation(robot, controller, options, **changes).result()
