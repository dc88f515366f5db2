"""The closed-loop simulator: ``simulate(robot, controller, ...) -> Run`` and its streaming form.

**The loop is stiff.** With the UR5's wrist-3 inertia (about 1.3e-4 kg m^2) and
``Kd = 20 N m s/rad`` the closed loop has a pole near ``-Kd / I = -1.5e5 1/s``: explicit
fixed-step integration at 1 ms diverges at the first step. The controllers are
continuous-time, as in the report, so the closed loop (:mod:`.closed_loop`)

    y = (q, dq, z),   dy/dt = (dq, ABA_plant(q, dq, tau(t, q, dq, z)), dz/dt(t, q, dq, z))

(``z``: the controller's continuous states, e.g. the PID integral) is integrated with an
implicit, error-controlled solver (``method="auto"``: ODEPACK's LSODA over each span in one
``scipy.integrate.odeint`` call, :mod:`.span`; or solve_ivp's LSODA, BDF, Radau stepped
from Python) and an analytic closed-loop Jacobian: Pinocchio's ABA derivatives of the plant
chained with the controller's ``d tau / d(q, dq, z)``. The integration restarts at the
controller's discrete update instants (the ILC updates every 2.5 s; :mod:`.schedule`) and,
with odeint, every 10 s of simulated time, never at the output or chunk boundaries, and
gives the states on the uniform output grid ``t_k = k / output_rate`` (:mod:`.integrator`).
So the streamed chunks and the one-shot run are the same computation.

**Digital control.** ``control_rate`` (Hz) samples the controller: ``tau`` (and ``dz/dt``)
are evaluated at ``t_k = k / control_rate`` and held (zero-order hold) while the plant is
integrated in between. With the report's gains and no motor inertia this is unstable
(``Kd T / I = 20 * 1e-3 / 1.3e-4 = 150``, far above the stability limit 2 of the sampled
damping loop); with a reflected motor inertia (``UR5Params.armature``) it is stable.

**Divergence** (a non-finite state, ``|dq|`` above ``max_speed``, ``|tau|`` above
``max_torque``, the solver failing or the step budget running out) stops the run cleanly with
``status == "diverged"`` and a ``reason`` that gives the time. ``cancel()`` (thread-safe)
stops it between solver steps with ``status == "cancelled"``.

The output conventions (right-continuous ``tau``, NaN joint references of the Cartesian
controllers, ``p_d``) are those of :mod:`.run`; the options those of :class:`SimOptions`.

Modules: :mod:`.run` (results), :mod:`.options` (:class:`SimOptions`), :mod:`.schedule`
(breakpoints, zero-order hold), :mod:`.closed_loop` (ODE and Jacobian), :mod:`.integrator`
(stepping, divergence, cancel, resampling), :mod:`.simulator` (:class:`Simulation`,
:func:`simulate`).
"""

from __future__ import annotations

from .options import (
    MAX_CONTROL_RATE,
    MAX_CONTROL_SAMPLES,
    MAX_DURATION,
    MAX_OUTPUT_RATE,
    MAX_SAMPLES,
    SimOptions,
)
from .run import ARRAY_KEYS, EXTRA_KEYS, Run, RunChunk, RunEvent, RunStatus
from .simulator import Simulation, simulate

__all__ = [
    "ARRAY_KEYS",
    "EXTRA_KEYS",
    "MAX_CONTROL_RATE",
    "MAX_CONTROL_SAMPLES",
    "MAX_DURATION",
    "MAX_OUTPUT_RATE",
    "MAX_SAMPLES",
    "Run",
    "RunChunk",
    "RunEvent",
    "RunStatus",
    "SimOptions",
    "Simulation",
    "simulate",
]
