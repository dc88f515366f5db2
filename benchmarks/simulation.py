"""Speed of the closed-loop simulator on every scenario of the report.

For each scenario: wall time (best of ``REPEATS``, as is the reference loop), real-time
factor (simulated / wall seconds), solver steps, plant dynamics evaluations (ABA calls in
the right-hand side), Jacobian evaluations, and the ratio of the wall time to a bare loop
of the same number of Pinocchio ``aba`` calls measured in the same run (what the simulator
costs beyond the dynamics it must evaluate; ``integ/loop``: the same for the integration
alone, the run's ``info["wall_time"]``, without the metrics and the contact check;
``cpu/loop``: the run's CPU time against the loop's, steadier than wall times on a loaded
machine), with the median and the largest ratio over the scenarios. Each repeat times the
run and then the loop, and each keeps its best. Targets: every 10 s scenario at least
50x faster than real time; wall/loop at most 20 on every scenario, at most 10 median.

``--method NAME`` runs every scenario with that solver (default: the simulator's default,
``"auto"``); ``--method stepped`` with the previous default (solve_ivp's LSODA, its BDF for
the tracking laws), to compare the two in one session.

Run: ``.venv/bin/python benchmarks/simulation.py [--method NAME]``
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import pinocchio as pin

import ur5core
from ur5core import scenarios

REPEATS = 5  # best of: the machine may be shared


def bare_aba_loop(n: int, robot: ur5core.UR5) -> tuple[float, float]:
    """Wall and CPU time of ``n`` pin.aba calls on the plant model (random states)."""
    model = robot.dynamics.model
    data = model.createData()
    rng = np.random.default_rng(0)
    q, dq, tau = (rng.uniform(-1, 1, (64, 6)) for _ in range(3))
    aba = pin.aba
    t0, c0 = time.perf_counter(), time.thread_time()
    for k in range(n):
        j = k & 63
        aba(model, data, q[j], dq[j], tau[j])
    return time.perf_counter() - t0, time.thread_time() - c0


def method_for(sid: str, method: str) -> str:
    """The solver of scenario ``sid`` under ``--method``."""
    if method != "stepped":
        return method
    family = ur5core.controllers.describe(scenarios.get(sid).controller).family
    return "BDF" if family == "tracking" else "LSODA"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--method", default="auto", help="a SimOptions method, or 'stepped'")
    method = parser.parse_args().method
    robot = ur5core.UR5()
    scenarios.run("4.1.2", duration=0.5)  # warm-up (imports, model build, ILC bound cache)
    scenarios.run("4.1.6", duration=0.5)
    header = (
        f"{'scenario':8s} {'ctrl':18s} {'sim [s]':>7s} {'wall [s]':>8s} {'RTF':>6s} "
        f"{'steps':>6s} {'ABA':>6s} {'jac':>5s} {'aba loop [s]':>12s} {'wall/loop':>9s} "
        f"{'integ/loop':>10s} {'cpu/loop':>8s}"
    )
    print(f"method: {method}")
    print(header)
    print("-" * len(header))
    total = 0.0
    worst_10s = float("inf")
    ratios: dict[str, float] = {}
    cpu_ratios: dict[str, float] = {}
    for sid in scenarios.names():
        sc = scenarios.get(sid)
        best = integ = cpu = loop = loop_cpu = float("inf")
        run = None
        for _ in range(REPEATS):
            t0, c0 = time.perf_counter(), time.thread_time()
            run = scenarios.run(sid, method=method_for(sid, method))
            best = min(best, time.perf_counter() - t0)
            cpu = min(cpu, time.thread_time() - c0)
            integ = min(integ, float(run.info["wall_time"]))
            lw, lc = bare_aba_loop(int(run.info["dynamics_evaluations"]), robot)
            loop, loop_cpu = min(loop, lw), min(loop_cpu, lc)
        assert run is not None and run.status == "completed", (sid, run and run.reason)
        n_aba = int(run.info["dynamics_evaluations"])
        rtf = sc.duration / best
        total += best
        if sc.duration >= 10.0:
            worst_10s = min(worst_10s, rtf)
        print(
            f"{sid:8s} {sc.controller:18s} {sc.duration:7.1f} {best:8.3f} {rtf:6.0f} "
            f"{run.info['steps']:6d} {n_aba:6d} {run.info['jacobian_evaluations']:5d} "
            f"{loop:12.4f} {best / loop:9.0f} {integ / loop:10.0f} {cpu / loop_cpu:8.0f}"
        )
        ratios[sid], cpu_ratios[sid] = best / loop, cpu / loop_cpu
    print("-" * len(header))
    print(f"all {len(scenarios.names())} scenarios: {total:.2f} s wall")
    for name, r in (("wall/loop", ratios), ("cpu/loop", cpu_ratios)):
        worst = max(r, key=lambda k: r[k])
        print(
            f"{name}: median {statistics.median(r.values()):.1f} (target <= 10), max "
            f"{r[worst]:.1f} ({worst}; target <= 20)"
        )
    print(f"slowest 10 s (or longer) scenario: {worst_10s:.0f}x faster than real time "
          f"(target >= 50x: {'met' if worst_10s >= 50 else 'NOT met'})")  # fmt: skip


if __name__ == "__main__":
    main()
