"""Dynamics speed: ur5core's checked methods against bare Pinocchio calls, in one run.

For one configuration, each of M, C, g, ID and FD (and nle) is timed as
``RigidBodyModel.<method>(x)`` (validation, friction, a fresh output array) against the bare
``pin.<algorithm>(model, data, x)`` on the same model (which returns a view of its
workspace). Target: ratio <= 2. For a batch of 10^4 configurations the batched method is
timed against a plain Python loop of the same Pinocchio call storing into a preallocated
array. Prints a table; never asserts.

Run: ``.venv/bin/python benchmarks/dynamics.py``
"""

from __future__ import annotations

import timeit

import numpy as np
import pinocchio as pin

import ur5core
from ur5core.dynamics import RigidBodyModel

N_BATCH = 10_000


def best_pair(a, b, number: int, repeat: int = 9) -> tuple[float, float]:
    """Best per-call times [s] of ``a`` and ``b``, measured in alternating rounds of
    ``number`` calls so that load changes on a shared machine hit both alike."""
    ta, tb = [], []
    for _ in range(repeat):
        ta.append(timeit.timeit(a, number=number))
        tb.append(timeit.timeit(b, number=number))
    return min(ta) / number, min(tb) / number


def main() -> None:
    dyn = RigidBodyModel(ur5core.UR5Params())
    model, data = dyn.model, dyn.data
    rng = np.random.default_rng(0)
    q, dq, ddq = (rng.uniform(-2, 2, 6) for _ in range(3))
    tau = dyn.inverse_dynamics(q, dq, ddq)
    Q, DQ, DDQ = (rng.uniform(-2, 2, (N_BATCH, 6)) for _ in range(3))
    TAU = dyn.inverse_dynamics(Q, DQ, DDQ)

    cases = [
        ("M  mass_matrix", lambda: dyn.mass_matrix(q), lambda: pin.crba(model, data, q),
         lambda: dyn.mass_matrix(Q), (Q,), pin.crba, (6, 6)),
        ("C  coriolis", lambda: dyn.coriolis(q, dq),
         lambda: pin.computeCoriolisMatrix(model, data, q, dq),
         lambda: dyn.coriolis(Q, DQ), (Q, DQ), pin.computeCoriolisMatrix, (6, 6)),
        ("g  gravity", lambda: dyn.gravity(q),
         lambda: pin.computeGeneralizedGravity(model, data, q),
         lambda: dyn.gravity(Q), (Q,), pin.computeGeneralizedGravity, (6,)),
        ("ID inverse_dynamics", lambda: dyn.inverse_dynamics(q, dq, ddq),
         lambda: pin.rnea(model, data, q, dq, ddq),
         lambda: dyn.inverse_dynamics(Q, DQ, DDQ), (Q, DQ, DDQ), pin.rnea, (6,)),
        ("FD forward_dynamics", lambda: dyn.forward_dynamics(q, dq, tau),
         lambda: pin.aba(model, data, q, dq, tau),
         lambda: dyn.forward_dynamics(Q, DQ, TAU), (Q, DQ, TAU), pin.aba, (6,)),
        ("n  nonlinear_effects", lambda: dyn.nonlinear_effects(q, dq),
         lambda: pin.nonLinearEffects(model, data, q, dq),
         lambda: dyn.nonlinear_effects(Q, DQ), (Q, DQ), pin.nonLinearEffects, (6,)),
    ]  # fmt: skip

    print(f"pinocchio {pin.__version__}, numpy {np.__version__}; best of alternating rounds")
    print()
    head = (
        f"{'quantity':22} {'ours 1x':>9} {'pin 1x':>9} {'ratio':>6}   "
        f"{'ours 1e4':>9} {'pin loop':>9} {'ratio':>6}"
    )
    print(head)
    print(f"{'':22} {'[us]':>9} {'[us]':>9} {'':>6}   {'[ms]':>9} {'[ms]':>9}")
    print("-" * len(head))
    for name, ours, bare, ours_batch, arrays, fn, tail in cases:
        t_ours, t_bare = best_pair(ours, bare, 20_000)

        def loop(arrays=arrays, fn=fn, tail=tail):
            out = np.empty((N_BATCH, *tail))
            if len(arrays) == 1:
                (a,) = arrays
                for k in range(N_BATCH):
                    out[k] = fn(model, data, a[k])
            elif len(arrays) == 2:
                a, b = arrays
                for k in range(N_BATCH):
                    out[k] = fn(model, data, a[k], b[k])
            else:
                a, b, c = arrays
                for k in range(N_BATCH):
                    out[k] = fn(model, data, a[k], b[k], c[k])
            return out

        tb_ours, tb_loop = best_pair(ours_batch, loop, 1, 7)
        print(
            f"{name:22} {t_ours * 1e6:9.2f} {t_bare * 1e6:9.2f} {t_ours / t_bare:6.2f}   "
            f"{tb_ours * 1e3:9.1f} {tb_loop * 1e3:9.1f} {tb_ours / tb_loop:6.2f}"
        )
    print()
    print("hot path (no validation, used by the simulator) vs the bare call, 1 configuration:")
    for name, ours, bare in [
        ("crba_unchecked", lambda: dyn.crba_unchecked(q), lambda: pin.crba(model, data, q)),
        ("aba_unchecked", lambda: dyn.aba_unchecked(q, dq, tau),
         lambda: pin.aba(model, data, q, dq, tau)),
        ("rnea_unchecked", lambda: dyn.rnea_unchecked(q, dq, ddq),
         lambda: pin.rnea(model, data, q, dq, ddq)),
    ]:  # fmt: skip
        t_ours, t_bare = best_pair(ours, bare, 20_000)
        ratio = t_ours / t_bare
        print(f"  {name:20} {t_ours * 1e6:7.2f} us  vs {t_bare * 1e6:7.2f} us  ratio {ratio:5.2f}")


if __name__ == "__main__":
    main()
