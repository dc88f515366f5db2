"""Collision speed against coal called directly, same shapes, same configurations, same run.

The reference ("coal direct") is what a Python user of coal would write: the same convex
hulls, floor half-space and boxes, placed by ``ur5core.kinematics.frames`` (computed once,
outside the timing), one ``coal.distance`` call per pair at coal's default tolerance
(1e-6). Ours is ``ur5core.collision`` (validation, forward kinematics, the capsule bounds of
every pair (one ``pin.computeDistances`` per configuration up to 48 at a time, numpy over
the batch beyond), the exact hull distances, to 1e-10, of the pairs a bound does not rule
out, the result object); the sanity check reads ``distances``, which computes every pair.

Prints per-configuration times and ratios for:
  * one full check (14 link pairs + 6 floor pairs + 2 boxes x 7 links = 34 pairs), target
    <= 50 us;
  * the eight IK branches of a pose, IK + collision of the valid ones, target <= 0.5 ms;
  * 1e4 configurations in one batch, target <= 0.5 s.
And a sanity check: both give the same distances.

Run: ``.venv/bin/python benchmarks/collision.py`` (or ``make bench``). Exits non-zero only if
the sanity check fails; the timing targets are reported, not asserted (shared machines vary).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

import coal
import numpy as np

import ur5core
from ur5core import collision as col
from ur5core import ik, kinematics

N_SINGLE = 2_000
N_POSES = 500
N_BATCH = 10_000

ENV = col.Environment(
    floor_z=0.0,
    boxes=(
        col.Box((0.8, 0.6, 0.05), (0.5, 0.0, 0.3), name="table"),
        col.Box((0.05, 1.0, 1.0), (-0.6, 0.0, 0.5), name="wall"),
    ),
)


def best_of(*fns: Callable[[], object], rounds: int = 3) -> list[tuple[float, float]]:
    """Best (wall, CPU) time [s] of each function over ``rounds`` alternating rounds.

    Alternating exposes both to the same background load; the CPU time of this process is
    the figure less disturbed by other processes on a shared machine.
    """
    best = [(float("inf"), float("inf"))] * len(fns)
    for _ in range(rounds):
        for i, fn in enumerate(fns):
            w0, c0 = time.perf_counter(), time.process_time()
            fn()
            w, c = time.perf_counter() - w0, time.process_time() - c0
            best[i] = (min(best[i][0], w), min(best[i][1], c))
    return best


class CoalDirect:
    """The same scene in plain coal: one ``coal.distance`` per pair."""

    def __init__(self, params: ur5core.UR5Params, env: col.Environment) -> None:
        self.params = params
        self.shapes = [col._convex(h) for h in col.link_hulls()]
        bodies: list[tuple[object, coal.Transform3s | None]] = [(s, None) for s in self.shapes]
        names = list(col.LINK_NAMES)
        if env.floor_z is not None:
            bodies.append((coal.Halfspace(np.array([0.0, 0.0, 1.0]), env.floor_z), None))
            names.append(col.FLOOR)
        for box in env.boxes:
            T = coal.Transform3s(box.rotation(), np.array(box.center))
            bodies.append((coal.Box(*box.size), T))
            names.append(box.name)
        self.bodies = bodies
        index = {n: i for i, n in enumerate(names)}
        reference = col.collision(params, np.zeros(6), env)
        self.pairs = [(index[a], index[b]) for a, b in reference.pair_names]
        self.request = coal.DistanceRequest()
        self.identity = coal.Transform3s()

    def transforms(self, q: np.ndarray) -> list[list[coal.Transform3s]]:
        F = kinematics.frames(self.params, q).reshape(-1, 7, 4, 4)
        out = []
        for Fn in F:
            Ts = [coal.Transform3s(Fn[i, :3, :3], Fn[i, :3, 3]) for i in range(7)]
            Ts += [T if T is not None else self.identity for _, T in self.bodies[7:]]
            out.append(Ts)
        return out

    def distances(self, Ts: list[coal.Transform3s]) -> list[float]:
        bodies, request, out = self.bodies, self.request, []
        for i, j in self.pairs:
            result = coal.DistanceResult()
            coal.distance(bodies[i][0], Ts[i], bodies[j][0], Ts[j], request, result)
            out.append(result.min_distance)
        return out


def row(
    label: str,
    t: tuple[float, float],
    n: int,
    ref: tuple[float, float] | None = None,
    note: str = "",
) -> float:
    """Print wall and CPU time per item [us] and the CPU ratio; return the CPU time per item."""
    wall, cpu = t[0] / n * 1e6, t[1] / n * 1e6
    ratio = "1.00" if ref is None else f"{ref[1] / t[1]:.2f}x"
    print(f"{label:56s} {wall:11.1f} {cpu:11.1f} {ratio:>7s}  {note}")
    return t[1] / n


def main() -> int:
    params = ur5core.UR5Params()
    rng = np.random.default_rng(20261216)
    direct = CoalDirect(params, ENV)
    ok = True

    # Configurations: the valid IK branches of reachable poses (what a gizmo drag checks).
    T = kinematics.fk(params, rng.uniform(-np.pi, np.pi, (4 * N_POSES, 6)))
    T = T[T[:, 2, 3] > 0.2][:N_POSES]  # flange above the floor, as a dragged target would be
    sol = ik.ik(params, T)
    q_branches = sol.q[sol.valid]
    q_single = q_branches[:N_SINGLE]
    Ts = direct.transforms(q_single)

    ours = col.collision(params, q_single, ENV).distances
    theirs = np.array([direct.distances(t) for t in Ts])
    diff = float(np.abs(ours - theirs).max())
    free = float(np.mean(ours.min(axis=-1) > 0))
    print(f"distances agree with coal direct over {len(q_single)} configurations: {diff:.1e} m")
    print(f"({free:.0%} of these IK branches are collision-free in this environment)")
    ok &= diff < 1e-5

    print()
    print(f"{'measurement (per item)':56s} {'wall [us]':>11s} {'CPU [us]':>11s} {'ratio':>7s}")
    qs = list(q_single)
    n = len(qs)
    t_ref, t_our = best_of(
        lambda: [direct.distances(t) for t in Ts],
        lambda: [col.collision(params, q, ENV) for q in qs],
    )
    row("coal direct, 34 pairs (transforms precomputed)", t_ref, n)
    single = row("ur5core.collision, one configuration per call", t_our, n, t_ref, "<= 50 us")

    Tp = list(T[:N_POSES])

    def ik_and_collision_ours() -> None:
        for Tk in Tp:
            s = ik.ik(params, Tk)
            col.collision(params, s.q[s.valid], ENV)

    def ik_and_collision_direct() -> None:
        for Tk in Tp:
            s = ik.ik(params, Tk)
            for t in direct.transforms(s.q[s.valid]):
                direct.distances(t)

    t_ref8, t_our8 = best_of(ik_and_collision_direct, ik_and_collision_ours)
    row("8 IK branches + coal direct on the valid ones", t_ref8, N_POSES)
    eight = row(
        "8 IK branches + ur5core.collision (one call)", t_our8, N_POSES, t_ref8, "<= 500 us"
    )

    # How loaded is this machine? The same single-pose IK that docs/performance.md quotes
    # (17.4 us on the shared 2-core machine at load average ~6).
    (t_ik,) = best_of(lambda: [ik.ik(params, Tk) for Tk in Tp], rounds=3)
    row("scale: ur5core.ik, one pose per call", t_ik, N_POSES, None, "docs/performance.md: 17.4 us")

    Q = rng.uniform(-np.pi, np.pi, (N_BATCH, 6))
    t_ref_b, t_our_b = best_of(
        lambda: [direct.distances(t) for t in direct.transforms(Q)],
        lambda: col.collision(params, Q, ENV),
        rounds=2,
    )
    row("coal direct, 1e4 random configurations (incl. transforms)", t_ref_b, 1)
    batch = row(
        "ur5core.collision, 1e4 configurations in one call", t_our_b, 1, t_ref_b, "<= 0.5 s"
    )

    print()
    print(
        "targets (CPU time): one check <= 50 us: "
        + ("met" if single <= 50e-6 else "MISSED")
        + "; 8 branches <= 0.5 ms: "
        + ("met" if eight <= 0.5e-3 else "MISSED")
        + "; 1e4 batch <= 0.5 s: "
        + ("met" if batch <= 0.5 else "MISSED")
    )
    if not ok:
        print("SANITY CHECK FAILED", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
