"""Scene speed: the server-side work of one gizmo drag update, against a 5 ms target.

A drag is replayed as N target poses along a small circle (with a twist) around the home
flange pose. For each update we time, in the same run:

- ``ik``: ``robot.ik(T)`` alone (ur5core's closed form), and the C++ reference
  ``ur_analytic_ik.ur5.inverse_kinematics`` when installed (bench extra);
- ``state``: ``SceneState.set_target`` (IK, branch keeping, singularity report, frames);
- ``update``: ``SceneServer.set_target`` on a live viser server: the state, the eight
  robots' poses (solid + ghosts), tints, panels and the scene messages queued;
- ``encode``: serialising that update's messages as viser does for the wire
  (``as_serializable_dict`` + msgpack + zstd), which viser does on its own thread.

Prints medians and 95th percentiles [ms], ratios to the 5 ms target and the 16.7 ms frame
at 60 Hz, and the messages/bytes per update. Never asserts.

Run: ``.venv/bin/python benchmarks/scene.py``
"""

from __future__ import annotations

import time

import msgspec.msgpack
import numpy as np
import zstandard

import ur5core
from app.scene.server import SceneServer
from app.scene.state import HOME, SceneState

N = 400
TARGET_MS = 5.0
FRAME_MS = 1000.0 / 60.0


def drag_path(robot: ur5core.UR5, n: int) -> np.ndarray:
    """(n, 4, 4) targets: a 6 cm circle around the home flange, turning 0.3 rad about z."""
    T0 = robot.fk(HOME)
    out = np.repeat(T0[None], n, axis=0)
    s = np.linspace(0, 2 * np.pi, n)
    out[:, 0, 3] += 0.06 * np.cos(s)
    out[:, 1, 3] += 0.06 * np.sin(s)
    c, si = np.cos(0.3 * np.sin(s)), np.sin(0.3 * np.sin(s))
    Rz = np.zeros((n, 3, 3))
    Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1], Rz[:, 2, 2] = c, -si, si, c, 1
    out[:, :3, :3] = Rz @ T0[:3, :3]
    return out


def timed(fn, items) -> np.ndarray:
    times = np.empty(len(items))
    for i, x in enumerate(items):
        t0 = time.perf_counter()
        fn(x)
        times[i] = time.perf_counter() - t0
    return 1e3 * times


def row(name: str, ms: np.ndarray) -> None:
    med, p95 = np.median(ms), np.percentile(ms, 95)
    print(f"{name:<34} {med:8.3f} {p95:8.3f}   {med / TARGET_MS:6.2f}   {med / FRAME_MS:6.3f}")


def main() -> None:
    robot = ur5core.UR5()
    path = drag_path(robot, N)
    print(f"one drag update, {N} poses along a circle (median / p95 in ms)")
    print(f"{'':<34} {'median':>8} {'p95':>8}   {'/5 ms':>6}   {'/frame':>6}")

    row("ik (ur5core closed form)", timed(lambda T: robot.ik(T, q6_ref=0.0), path))
    try:
        import ur_analytic_ik

        row(
            "ik reference (ur_analytic_ik, C++)", timed(ur_analytic_ik.ur5.inverse_kinematics, path)
        )
    except ImportError:
        print("ik reference: ur_analytic_ik not installed (pip install -e '.[bench]')")

    state = SceneState(robot)
    row("state (IK + branch + singularity)", timed(state.set_target, path))

    scene = SceneServer(host="127.0.0.1", port=0)
    scene.start()
    try:
        sent: list = []
        iface = scene.server._websock_server  # noqa: SLF001 - count what the scene queues
        original = iface.queue_message

        def counting(message) -> None:
            sent.append(message)
            original(message)

        iface.queue_message = counting
        per_update: list[list] = []

        def update(T) -> None:
            sent.clear()
            scene.set_target(T)
            per_update.append(list(sent))

        upd = timed(update, path)
        row("update (state + 8 poses + messages)", upd)

        zc = zstandard.ZstdCompressor(level=3)

        def encode(messages) -> None:
            buffers: list = []
            inner = msgspec.msgpack.encode(
                {"messages": tuple(m.as_serializable_dict(buffers) for m in messages)}
            )
            zc.compress(inner)

        enc = timed(encode, per_update)
        row("encode (viser's thread)", enc)
        row("update + encode", upd + enc)
        counts = np.array([len(m) for m in per_update])
        sizes = []
        for messages in per_update[:50]:
            buffers: list = []
            inner = msgspec.msgpack.encode(
                {"messages": tuple(m.as_serializable_dict(buffers) for m in messages)}
            )
            sizes.append(len(inner) + sum(b.nbytes for b in buffers))
        print(
            f"messages per update: median {np.median(counts):.0f} (max {counts.max()}), "
            f"{np.median(sizes) / 1024:.1f} KiB before compression"
        )
        print(
            f"updates rendered: {scene.updates}, reachable at the end: {scene.state.view.reachable}"
        )
    finally:
        scene.stop()


if __name__ == "__main__":
    main()
