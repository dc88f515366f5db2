"""Cost of a run's contact check on every scenario of the report, against checking every
output sample, in the same run.

For each scenario (the run's own output samples, environment and plant, captured from
``scenarios.run``): the CPU time of :func:`ur5core.simulation.contact.contact_check` (best of
``REPEATS``), the samples it checked in full out of all (and those of which it computed the
floor distances alone), and the reference: ``ur5core.collision`` on
every sample in one batched call (timed once per repeat too, best kept), with their ratio.
The reference also checks the results: the first contact must be the first colliding sample
exactly, and ``min_clearance`` within the walk's tolerance (1 mm) above the smallest sample
distance (and no more than GJK's 1e-10 below it). Exits non-zero if one is not.

Run: ``.venv/bin/python benchmarks/contact.py``
"""

from __future__ import annotations

import statistics
import sys
import time
from typing import Any

import numpy as np

from ur5core import scenarios
from ur5core.clearance import path_clearance
from ur5core.collision import collision
from ur5core.simulation import contact

REPEATS = 5  # best of: the machine may be shared
TOL = 1e-3  # path_clearance's default, the contact check's


def captured() -> dict[str, tuple[Any, dict[str, np.ndarray], Any]]:
    """Each scenario's (plant, output arrays, environment), the ones its run checked."""
    out: dict[str, tuple[Any, dict[str, np.ndarray], Any]] = {}
    for sid in scenarios.names():
        sim = scenarios.build(sid)
        run = sim.result()
        out[sid] = (sim.plant, {"t": run.t, "q": run.q, "qd": run.qd}, sim.options.environment)
    return out


def main() -> int:
    runs = captured()
    header = (
        f"{'scenario':8s} {'samples':>7s} {'checked':>7s} {'floor':>7s} {'check [ms]':>10s} "
        f"{'every sample [ms]':>17s} {'ratio':>6s}  first contact, min clearance"
    )
    print(header)
    print("-" * len(header))
    ratios, bad = [], 0
    for sid, (plant, arrays, env) in runs.items():
        walk = dense = float("inf")
        for _ in range(REPEATS):
            c0 = time.thread_time()
            events, clearance = contact.contact_check(plant, arrays, env)
            c1 = time.thread_time()
            d = collision(plant, arrays["q"], env).min_distance
            c2 = time.thread_time()
            walk, dense = min(walk, c1 - c0), min(dense, c2 - c1)
        hits = np.flatnonzero(d < 0.0)
        want_t = float(arrays["t"][hits[0]]) if hits.size else None
        got_t = events[0].t if events else None
        ok = got_t == want_t and clearance is not None
        ok = ok and d.min() - 1e-10 <= clearance <= d.min() + TOL  # type: ignore[operator]
        bad += not ok
        walked = path_clearance(
            plant, arrays["q"], env, t=arrays["t"], max_checks=contact.MAX_CHECKS
        )
        n_checked, n_floor = walked.checked, walked.floor_checked
        ratios.append(dense / walk)
        print(
            f"{sid:8s} {len(d):7d} {n_checked:7d} {n_floor:7d} {walk * 1e3:10.1f} "
            f"{dense * 1e3:17.0f} {dense / walk:6.0f}  {'ok' if ok else 'WRONG'} (t = {got_t}, "
            f"{clearance:+.6f} m vs {d.min():+.6f} m)"
        )
    print("-" * len(header))
    print(f"every sample / contact check: median {statistics.median(ratios):.0f}x")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
