"""Studies on Dask: a 1,000-member Monte Carlo of 4.1.2 on the embedded cluster.

Prints, measured in this one run:

* the wall time of the study (target on a 2-core machine: <= 30 s),
* the dispatch overhead: study wall time against the sum of the members' own times divided
  by the workers (target <= 10 %),
* the speed-up of 2 workers over 1 on the same study (target >= 1.8x),
* the same study through an external ``dask scheduler`` with two ``dask worker`` processes on
  loopback: its wall time, and whether its results equal the embedded cluster's (bitwise).

The members' own times are measured inside the workers (``execute_member`` timed around
each call). The machine may be shared with other work: the figures then say so by their
spread; run it on a quiet machine for the targets.

Run: ``.venv/bin/python benchmarks/studies.py [--n 1000] [--clusters 2,1,external] [--timed K]``
"""

from __future__ import annotations

import argparse
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from app.config import Settings
from app.runs.spec import warm_up
from app.studies.engine import DaskEngine
from app.studies.execute import execute_member
from app.studies.runner import collect
from ur5core import studies


def timed_member(request: dict[str, Any], settings: Any) -> float:
    t0 = time.perf_counter()
    execute_member(request, settings)
    return time.perf_counter() - t0


def spec_of(n: int) -> studies.StudySpec:
    return studies.parse_spec(
        {
            "base": {"scenario": "4.1.2"},
            "samples": {"n": n, "seed": 1, "plant.payload.mass": {"uniform": [0.0, 2.0]}},
        }
    )


def run(
    workers: int,
    n: int,
    settings: Settings,
    scheduler: str | None = None,
    timed: int | None = None,
) -> tuple[float, float, list[studies.MemberResult]]:
    """(study wall time, sum of member times, results) on ``workers`` workers: an embedded
    cluster, or the one at ``scheduler``."""
    engine = DaskEngine(scheduler, workers)
    try:
        client = engine.client()
        client.wait_for_workers(workers)
        client.run(warm_up)  # the Pinocchio models built before the clock starts
        spec = spec_of(n)
        t0 = time.perf_counter()
        results = collect(client, spec, settings)
        wall = time.perf_counter() - t0
        assert len(results) == n and all(r.status == "completed" for r in results)
        # Every member timed again (timed=None), or `timed` of them spread evenly, scaled.
        members = [m.request for m in studies.expand(spec)]
        step = 1 if timed is None else max(1, n // timed)
        futs = client.map(timed_member, members[::step], settings=settings, pure=False)
        member_sum = sum(client.gather(futs)) * n / len(members[::step])
        return wall, member_sum, results
    finally:
        engine.close()


@contextmanager
def loopback_cluster(workers: int) -> Iterator[str]:
    """A ``dask scheduler`` and ``workers`` single-threaded ``dask worker`` processes on
    127.0.0.1; yields the scheduler's address."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    dask = Path(sys.executable).parent / "dask"
    addr = f"tcp://127.0.0.1:{port}"
    # The image's Dask configuration (docker/dask.yaml), as the compose workers have it.
    env = {**os.environ, "DASK_CONFIG": str(Path(__file__).resolve().parents[1] / "docker")}
    quiet: dict[str, Any] = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "env": env}
    common = ["--host", "127.0.0.1", "--no-dashboard"]
    procs = [subprocess.Popen([dask, "scheduler", "--port", str(port), *common], **quiet)]
    procs += [
        subprocess.Popen([dask, "worker", addr, "--nthreads", "1", *common], **quiet)
        for _ in range(workers)
    ]
    try:
        yield addr
    finally:
        for p in reversed(procs):
            p.send_signal(signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


def row(name: str, workers: int, wall: float, member_sum: float) -> None:
    overhead = 100 * (wall / (member_sum / workers) - 1)
    print(f"{name:>22} {wall:>9.1f} {member_sum:>12.1f} {overhead:>8.1f}%")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--n", type=int, default=1000)
    parser.add_argument(
        "--clusters", default="2,1,external", help="which of: 2, 1 (embedded workers), external"
    )
    parser.add_argument(
        "--timed", type=int, default=None, help="time this many members (default: all) again"
    )
    args = parser.parse_args()
    which = args.clusters.split(",")
    settings = Settings(scene_enabled=False)
    print(f"Monte Carlo of 4.1.2 (10 s simulated each), payload U(0, 2) kg, n = {args.n}")
    print(f"{'cluster':>22} {'wall [s]':>9} {'members [s]':>12} {'overhead':>9}")
    walls = {}
    results = {}
    for w in (2, 1):
        if str(w) in which:
            wall, member_sum, results[w] = run(w, args.n, settings, timed=args.timed)
            walls[w] = wall
            row(f"embedded, {w} worker(s)", w, wall, member_sum)
    if "external" in which:
        with loopback_cluster(2) as addr:
            wall, member_sum, external = run(2, args.n, settings, addr, args.timed)
        row("external, 2 workers", 2, wall, member_sum)
        if 2 in results:
            same = [r.to_dict() for r in external] == [r.to_dict() for r in results[2]]
            print(f"external scheduler's results equal the embedded cluster's (bitwise): {same}")
    if len(walls) == 2:
        print(f"2 workers vs 1 (embedded): {walls[1] / walls[2]:.2f}x")


if __name__ == "__main__":
    main()
