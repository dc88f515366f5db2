"""REST API speed against a real ``ur5 serve`` (uvicorn) on a free loopback port.

Measured in one run, with bounded request counts (the script stops by itself):

- latency p50 / p99 of ``POST /api/fk``, ``/api/ik``, ``/api/dynamics`` over one keep-alive
  connection, each against ``GET /api/health`` (the framework's floor, same run) and the
  library call alone (in this process);
- requests/s of ``POST /api/fk`` with two client processes on two keep-alive connections
  (the server is one uvicorn process; server and clients share the machine's 2 cores);
- time from ``POST /api/runs`` to the first ``samples`` server-sent event, against the time
  the same simulation takes to produce its first chunk in-process.

Targets: FK and IK p50 < 2 ms, FK > 1,000 requests/s, first sample < 100 ms.
Prints a table; never asserts.

Run: ``.venv/bin/python benchmarks/api.py``
"""

from __future__ import annotations

import http.client
import json
import multiprocessing as mp
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
N_LATENCY = 2000
N_THROUGHPUT = 3000  # per client process
N_RUNS = 15
Q = [0.3, -1.2, 1.4, -0.6, 1.1, 0.4]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start(data_dir: str) -> tuple[subprocess.Popen, int]:
    port = free_port()
    env = {
        **os.environ,
        "UR5_HOST": "127.0.0.1",
        "UR5_PORT": str(port),
        "UR5_SCENE_ENABLED": "false",
        "UR5_DATA_DIR": data_dir,
        "UR5_WORKERS": "1",
        "UR5_LOG_LEVEL": "warning",
    }
    proc = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "serve"],
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            c = http.client.HTTPConnection("127.0.0.1", port, timeout=2)
            c.request("GET", "/api/health")
            r = c.getresponse()
            workers = json.loads(r.read()).get("workers") if r.status == 200 else None
            if workers and workers["ready"] == workers["total"]:
                return proc, port
            time.sleep(0.2)
        except OSError:
            time.sleep(0.2)
    proc.kill()
    raise RuntimeError("the server did not start")


def call(conn: http.client.HTTPConnection, method: str, path: str, body: bytes | None) -> bytes:
    headers = {"Content-Type": "application/json"} if body is not None else {}
    conn.request(method, path, body=body, headers=headers)
    r = conn.getresponse()
    data = r.read()
    if r.status >= 300:
        raise RuntimeError(f"{method} {path}: {r.status} {data[:200]!r}")
    return data


def latencies(port: int, method: str, path: str, body: bytes | None, n: int) -> np.ndarray:
    conn = http.client.HTTPConnection("127.0.0.1", port)
    for _ in range(50):  # warm-up
        call(conn, method, path, body)
    out = np.empty(n)
    for i in range(n):
        t0 = time.perf_counter()
        call(conn, method, path, body)
        out[i] = time.perf_counter() - t0
    conn.close()
    return out


def _hammer(port: int, body: bytes, n: int, start_at: float, out: mp.Queue) -> None:
    conn = http.client.HTTPConnection("127.0.0.1", port)
    call(conn, "POST", "/api/fk", body)
    while time.time() < start_at:
        time.sleep(0.001)
    t0 = time.perf_counter()
    for _ in range(n):
        call(conn, "POST", "/api/fk", body)
    out.put((n, t0, time.perf_counter()))


def throughput(port: int, body: bytes, clients: int = 2) -> float:
    ctx = mp.get_context("spawn")
    q: mp.Queue = ctx.Queue()
    start_at = time.time() + 2.0
    procs = [
        ctx.Process(target=_hammer, args=(port, body, N_THROUGHPUT, start_at, q))
        for _ in range(clients)
    ]
    for p in procs:
        p.start()
    results = [q.get(timeout=300) for _ in procs]
    for p in procs:
        p.join()
    total = sum(r[0] for r in results)
    # perf_counter is system-wide monotonic on Linux: spans compare across processes
    span = max(r[2] for r in results) - min(r[1] for r in results)
    return total / span


def first_sample(port: int, run: dict) -> tuple[float, float]:
    """Seconds from POST /api/runs to the first ``samples`` event, and to the ``done``."""
    conn = http.client.HTTPConnection("127.0.0.1", port)
    t0 = time.perf_counter()
    view = json.loads(call(conn, "POST", "/api/runs", json.dumps(run).encode()))
    sse = http.client.HTTPConnection("127.0.0.1", port)
    sse.request("GET", view["urls"]["events"])
    r = sse.getresponse()
    t_first = None
    while True:
        line = r.readline()
        if not line:
            break
        if line.startswith(b"event: samples") and t_first is None:
            t_first = time.perf_counter() - t0
        if line.startswith(b"event: done") or line.startswith(b"event: error"):
            break
    t_done = time.perf_counter() - t0
    sse.close()
    conn.close()
    assert t_first is not None
    return t_first, t_done


def library_references() -> dict[str, float]:
    """Median in-process time of the library call each endpoint makes [s]."""
    import timeit

    import ur5core
    from app.config import Settings
    from ur5core import controllers
    from ur5core.simulation import Simulation

    robot = ur5core.UR5()
    T = robot.fk(Q)
    robot.mass_matrix(Q)
    ref = {}
    for name, fn in (
        ("fk", lambda: robot.frames(Q)),
        ("ik", lambda: (robot.ik(T), robot.ik_nearest(T, Q))),
        (
            "dynamics",
            lambda: (
                robot.mass_matrix(Q),
                robot.coriolis(Q, Q),
                robot.gravity(Q),
                robot.inverse_dynamics(Q, Q, Q),
            ),
        ),
    ):
        ref[name] = float(np.median(timeit.repeat(fn, number=200, repeat=7)) / 200)
    firsts = []
    for _ in range(5):
        t0 = time.perf_counter()
        sim = Simulation(robot, controllers.make("pd_gravity"), duration=10.0, output_rate=200.0)
        next(iter(sim.chunks(Settings().run_chunk_duration)))
        firsts.append(time.perf_counter() - t0)
    ref["first_chunk"] = float(np.median(firsts))
    return ref


def main() -> None:
    ref = library_references()
    with tempfile.TemporaryDirectory() as data_dir:
        proc, port = start(data_dir)
        try:
            T = json.loads(
                call(
                    http.client.HTTPConnection("127.0.0.1", port),
                    "POST",
                    "/api/fk",
                    json.dumps({"q": Q}).encode(),
                )
            )["T"]
            bodies = {
                "health": ("GET", "/api/health", None),
                "fk": ("POST", "/api/fk", json.dumps({"q": Q}).encode()),
                "ik": ("POST", "/api/ik", json.dumps({"T": T, "q_ref": Q}).encode()),
                "dynamics": (
                    "POST",
                    "/api/dynamics",
                    json.dumps({"q": Q, "dq": Q, "ddq": Q}).encode(),
                ),
            }
            lat = {k: latencies(port, *v, N_LATENCY) for k, v in bodies.items()}
            rps = throughput(port, bodies["fk"][2])
            run = {"controller": "pd_gravity", "duration": 10.0, "output_rate": 200.0}
            first_sample(port, run)  # warm
            runs = [first_sample(port, run) for _ in range(N_RUNS)]
        finally:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()

    ms = 1e3
    floor = np.median(lat["health"])
    print(
        f"REST API on uvicorn, loopback, {os.cpu_count()} cores "
        f"({N_LATENCY} sequential requests per endpoint, keep-alive)"
    )
    print(
        f"{'endpoint':<22}{'p50 ms':>9}{'p99 ms':>9}{'target':>9}{'p50/target':>12}"
        f"{'p50/health':>12}{'library ms':>12}"
    )
    targets = {"fk": 2.0, "ik": 2.0}
    for name in ("health", "fk", "ik", "dynamics"):
        a = lat[name]
        p50, p99 = np.percentile(a, 50) * ms, np.percentile(a, 99) * ms
        tgt = targets.get(name)
        lib = ref.get(name)
        print(
            f"{bodies[name][0] + ' /api/' + name:<22}{p50:9.3f}{p99:9.3f}"
            f"{(f'{tgt:.1f}' if tgt else '-'):>9}"
            f"{(f'{p50 / tgt:.2f}' if tgt else '-'):>12}"
            f"{np.median(a) / floor:12.2f}"
            f"{(f'{lib * ms:.3f}' if lib else '-'):>12}"
        )
    print(
        f"POST /api/fk throughput, 2 client processes: {rps:,.0f} requests/s "
        f"(target 1,000: ratio {rps / 1000:.2f})"
    )
    firsts = np.array([r[0] for r in runs]) * ms
    dones = np.array([r[1] for r in runs]) * ms
    print(
        f"POST /api/runs -> first SSE sample ({N_RUNS} runs, pd_gravity 10 s at 200 Hz): "
        f"p50 {np.median(firsts):.1f} ms, max {firsts.max():.1f} ms "
        f"(target 100 ms: ratio {np.median(firsts) / 100:.2f}); "
        f"in-process first chunk {ref['first_chunk'] * ms:.1f} ms "
        f"(ratio {np.median(firsts) / (ref['first_chunk'] * ms):.1f}); "
        f"whole run streamed in {np.median(dones):.0f} ms"
    )


if __name__ == "__main__":
    main()
