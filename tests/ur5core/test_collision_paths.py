"""Collision in IK, along paths and in runs, against independent computations.

References: UR's collision meshes placed by the *URDF's* kinematics (``collision_reference``:
the lowest mesh vertex is the floor distance), every sample of a path checked one by one, and
the geometry of the meshes (how far a vertex can be from a joint axis).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import ur5core
from ur5core import clearance
from ur5core.collision import FLOOR, Box, Environment
from ur5core.errors import InvalidParameterError, UR5Error
from ur5core.trajectory import cartesian_dls, joint_trajectory

from .collision_reference import lowest_moving_vertex, mesh_vertices, transform, urdf_mesh_poses

PI = np.pi
QD = np.array([PI / 4, PI / 2, PI / 8, PI / 3, PI / 4, PI / 5])  # the report's set-point
UPRIGHT = np.array([0.0, -PI / 2, 0.0, -PI / 2, 0.0, 0.0])
# Flange pointing down 10 cm above the floor: four branches put the upper arm through it.
T_LOW = np.array([[1.0, 0, 0, 0.45], [0, -1.0, 0, 0.1], [0, 0, -1.0, 0.1], [0, 0, 0, 1]])


@pytest.fixture(scope="module", autouse=True)
def _fresh_motion_tables() -> None:
    """Empty the per-geometry cache of the lever-arm tables once, so that this file computes
    them: a cached table would hide a mutant of the computation (docs/testing.md)."""
    clearance._MOTION.clear()


@pytest.fixture(scope="module")
def robot() -> ur5core.UR5:
    return ur5core.UR5()


@pytest.fixture(scope="module")
def meshes():
    return mesh_vertices()


def lowest(meshes, q) -> float:
    """The lowest z [m] of the moving links' collision-mesh vertices, by the URDF's FK."""
    return lowest_moving_vertex(q)


# -- IK ------------------------------------------------------------------------------------


def test_ik_branches_through_the_floor_are_the_colliding_ones(robot, meshes) -> None:
    sol = robot.ik(T_LOW)
    state = robot.ik_collision(sol)
    assert sol.valid.all()
    low = np.array([lowest(meshes, q) for q in sol.q])
    assert (low < 0).sum() == 4  # elbow below the arm: the upper arm goes through the floor
    np.testing.assert_array_equal(state.colliding, low < 0)
    for k in np.flatnonzero(low < 0):
        assert state.closest[k][1] == FLOOR
        assert state.min_distance[k] == pytest.approx(low[k], abs=1e-7)
    # the branch that reaches the pose from its own configuration is the nearest one
    q_ref = sol.q[0]
    assert robot.ik_nearest(T_LOW, q_ref) == pytest.approx(q_ref)


def test_ik_nearest_collision_free_skips_the_branches_in_the_floor(robot, meshes) -> None:
    sol = robot.ik(T_LOW)
    q_ref = sol.q[0]  # a branch with the upper arm in the floor
    free = robot.ik_nearest(T_LOW, q_ref, collision_free=True)
    np.testing.assert_allclose(robot.fk(free), T_LOW, atol=1e-9)
    assert lowest(meshes, free) > 0
    assert not bool(robot.collision(free).colliding)
    # every branch closer to q_ref than the answer goes through the floor (mesh reference)
    d_free = np.linalg.norm(free - q_ref)
    for q in sol.q:
        near = np.linalg.norm(np.angle(np.exp(1j * (q - q_ref))))
        if near < d_free - 1e-9:
            assert lowest(meshes, q) < 0
    # a floor above the target: no branch is free
    high = Environment(floor_z=0.3)
    assert np.isnan(robot.ik_nearest(T_LOW, q_ref, collision_free=True, environment=high)).all()


def test_ik_collision_leaves_invalid_slots_empty(robot) -> None:
    T = np.eye(4)
    T[:3, 3] = [2.0, 0.0, 0.0]  # out of reach
    batch = robot.ik(np.stack([T, T_LOW]))
    state = robot.ik_collision(batch)
    assert state.colliding.shape == (2, 8) and state.witness.shape == (2, 8, 2, 3)
    assert not state.colliding[0].any() and np.isnan(state.min_distance[0]).all()
    assert all(p is None for p in state.closest[0])
    one = robot.ik_collision(robot.ik(T_LOW))
    np.testing.assert_allclose(state.min_distance[1], one.min_distance, atol=1e-5)


def test_collision_free_must_be_a_boolean(robot) -> None:
    with pytest.raises(UR5Error, match="collision_free"):
        robot.ik_nearest(T_LOW, np.zeros(6), collision_free="yes")


# -- the bound and paths ------------------------------------------------------------------


def test_lever_arms_bound_every_mesh_vertex_around_its_joint_axis(meshes, rng) -> None:
    """R_jb: no vertex of link b is farther from the axis of a joint j <= b that moves it."""
    R = clearance.lever_arms(ur5core.UR5Params())
    links = list(meshes)  # base_link, shoulder_link, ... wrist_3_link
    assert R.shape == (7, 6) and np.all(R[0] == 0.0) and np.all(R >= 0.0)
    for q in rng.uniform(-PI, PI, (20, 6)):
        poses = urdf_mesh_poses(q)
        F = ur5core.UR5().frames(q)  # DH frames: joint j turns about z of frame j-1
        for j in range(1, 7):
            o, z = F[j - 1][:3, 3], F[j - 1][:3, 2]
            for b, link in enumerate(links):
                P = transform(poses[link], meshes[link]) - o
                radial = np.linalg.norm(P - np.outer(P @ z, z), axis=1)
                if b >= j:
                    assert radial.max() <= R[b, j - 1] + 1e-9, (j, link)
                else:
                    assert R[b, j - 1] == 0.0


@pytest.mark.parametrize("scale", [1.0, 1.3])
def test_lever_arms_follow_their_definition(scale: float) -> None:
    """R_jb = |a_j| + sum_{m=j+1..b} hypot(a_m, d_m) + rho_b (the module's docstring), rho_b
    the farthest hull vertex of link b from its frame's origin; on the UR5 and a longer arm."""
    p = ur5core.UR5Params()
    p = p.replace(a=np.asarray(p.a) * scale, d=np.asarray(p.d) * scale)
    clearance._MOTION.clear()
    R = clearance.lever_arms(p)
    hulls = clearance.link_hulls()
    for b in range(1, 7):
        rho = max(float(np.linalg.norm(v)) for v in hulls[b])
        for j in range(1, 7):
            links = sum(math.hypot(p.a[m - 1], p.d[m - 1]) for m in range(j + 1, b + 1))
            expected = abs(p.a[j - 1]) + links + rho if j <= b else 0.0
            assert R[b, j - 1] == pytest.approx(expected, abs=1e-12), (j, b)


BOX_ENV = Environment(boxes=(Box((0.4, 0.4, 0.1), (-0.5, -0.1, 0.2), name="table"),))


def random_paths(rng, n_paths, n_samples, span):
    """(n_paths, n_samples, 6) straight joint-space paths from uniform starts, each joint
    moving up to ``span`` [rad]."""
    a = rng.uniform(-PI, PI, (n_paths, 1, 6))
    step = rng.uniform(-span, span, (n_paths, 1, 6))
    return a + np.linspace(0.0, 1.0, n_samples)[:, None] * step


def test_each_pair_moves_no_faster_than_its_reach_bound(robot, rng) -> None:
    """Every pair's distance (self, floor, box) moves by at most ``sum_{j in J} R_jb |dq_j|``
    between samples, with J the joints between the pair's bodies (2..b for the floor)."""
    motion = None
    for Q in random_paths(rng, 3, 400, 2 * PI):
        c = robot.collision(Q, BOX_ENV)
        motion = motion or clearance.pair_motion(robot.params, c.pair_names)
        step = np.abs(np.diff(Q, axis=0)) @ motion.reach.T  # (n - 1, P)
        assert np.all(np.abs(np.diff(c.distances, axis=0)) <= step + 2e-5)  # GJK's tolerance
        assert np.all(np.abs(np.diff(c.min_distance)) <= step.max(axis=1) + 2e-5)
    # joint 1 alone: every floor distance stays, the box pairs do not
    Q = np.zeros((50, 6)) + rng.uniform(-PI, PI, 6)
    Q[:, 0] = np.linspace(0.0, 2.0, 50)
    c = robot.collision(Q, BOX_ENV)
    floor = [m for m, (_, other) in enumerate(c.pair_names) if other == FLOOR]
    box = [m for m, (_, other) in enumerate(c.pair_names) if other == "table"]
    D = c.distances
    np.testing.assert_allclose(D[:, floor], np.broadcast_to(D[:1, floor], (50, 6)), atol=1e-12)
    assert np.ptp(D[:, box], axis=0).max() > 0.1
    assert np.all(motion.reach[floor, 0] == 0.0) and np.all(motion.joints[floor, 0] == 0.0)


def test_the_local_bound_holds_and_is_tighter_near_contact(robot, rng) -> None:
    """From sample 0 of a path, every pair's distance at sample k is at least ``d_0 - (w +
    d_0)(exp(Theta) - 1)`` where that is positive (``Theta`` the pair's joint motion), on
    short random paths; and it is often tighter than the reach bound."""
    Q = random_paths(rng, 60, 30, 0.25).reshape(-1, 6)
    c = robot.collision(Q, BOX_ENV)
    motion = clearance.pair_motion(robot.params, c.pair_names)
    d = c.distances.reshape(60, 30, -1)
    dq = np.abs(Q.reshape(60, 30, 6) - Q.reshape(60, 30, 6)[:, :1])  # straight: |q_k - q_0|
    theta = dq @ motion.joints.T
    d0 = d[:, :1]
    local = d0 - (motion.local + np.maximum(d0, 0.0)) * np.expm1(theta)
    reach = d0 - dq @ motion.reach.T
    applies = (local > 0.0) & (theta < 1.0)
    assert np.all(d[applies] >= local[applies] - 2e-5)
    assert np.all(d >= reach - 2e-5)
    tighter = applies & (local > reach + 0.01)
    assert tighter.sum() > 0.1 * applies.sum() > 100  # not vacuous


def test_two_sided_is_the_smallest_of_the_larger_line_over_the_interval(rng) -> None:
    """``_two_sided`` against a fine scan of ``max(bi - si y, bj - sj (x - y))`` over y."""
    n = 500
    bi, bj = rng.normal(0.0, 0.1, n), rng.normal(0.0, 0.1, n)
    si, sj = rng.uniform(0.01, 2.0, n), rng.uniform(0.01, 2.0, n)
    x = rng.exponential(0.1, n) * (rng.uniform(size=n) < 0.9)  # some intervals at rest
    got = clearance._two_sided(bi, bj, si, sj, x)
    y = x[:, None] * np.linspace(0.0, 1.0, 20001)
    scan = np.maximum(bi[:, None] - si[:, None] * y, bj[:, None] - sj[:, None] * (x[:, None] - y))
    want = scan.min(axis=1)
    resolution = (si + sj) * x / 20000
    assert np.all(got <= want + 1e-12)
    assert np.all(got >= want - resolution - 1e-12)


def test_interval_bounds_are_the_documented_bound(robot, rng) -> None:
    """``_interval_bounds`` against the module's bound written out and scanned over the
    interval, pair by pair (each pair alone, so that every pair's own bound is seen): the reach
    lines ``b - y`` (``y`` up to ``R = reach . dA``) and, where ``Theta = joints . dA`` is below
    ``_THETA``, the local lines ``b - (w + b^+) exp(Theta) y`` (``y`` up to ``Theta``), each the
    smallest over the interval of the larger line from either end; the local one counts where
    positive, and the larger of the two is the pair's bound. Then the smallest over the pairs."""
    names = robot.collision(np.zeros(6), BOX_ENV).pair_names
    motion = clearance.pair_motion(robot.params, names)
    m, n_pairs = 40, len(names)
    Bi = rng.uniform(-0.02, 0.3, (m, n_pairs))
    Bj = rng.uniform(-0.02, 0.3, (m, n_pairs))
    dA = rng.uniform(0.0, 0.25, (m, 6)) * (rng.uniform(size=(m, 1)) < 0.9)
    grid = np.linspace(0.0, 1.0, 4001)

    def scan(bi: float, bj: float, si: float, sj: float, x: float) -> tuple[float, float]:
        y = x * grid
        value = np.maximum(bi - si * y, bj - sj * (x - y)).min()
        return float(value), (si + sj) * x / (len(grid) - 1)  # and the scan's resolution

    local_decides = 0
    want = np.empty((m, n_pairs))
    for p in range(n_pairs):
        alone = clearance.PairMotion(*(x[p : p + 1] for x in motion))
        got = clearance._interval_bounds(Bi[:, p : p + 1], Bj[:, p : p + 1], dA, alone)
        for k in range(m):
            bi, bj = Bi[k, p], Bj[k, p]
            value, res = scan(bi, bj, 1.0, 1.0, float(dA[k] @ motion.reach[p]))
            theta = float(dA[k] @ motion.joints[p])
            if theta < clearance._THETA:
                g, w = np.exp(theta), motion.local[p]
                local, res_l = scan(bi, bj, (w + max(bi, 0.0)) * g, (w + max(bj, 0.0)) * g, theta)
                if local > 0.0 and local > value:
                    value, res = local, res_l
                    local_decides += 1
            assert value - res - 1e-12 <= got[k] <= value + 1e-12, (names[p], k, got[k], value)
            want[k, p] = got[k]
    assert local_decides > 0.1 * m * n_pairs  # the local bound is exercised, not only the reach
    # all pairs at once: the smallest of the pairs' bounds (the products dA @ reach of a batch
    # may round in the last bit otherwise than one pair's; the motions are inflated by 1e-9)
    got_all = clearance._interval_bounds(Bi, Bj, dA, motion)
    np.testing.assert_allclose(got_all, want.min(axis=1), rtol=0, atol=1e-15)


def test_interval_bounds_certify_every_sample_between(robot, rng) -> None:
    """The walk's bound over an interval between two checked samples is at most the smallest
    distance of the samples between (checked here on every sample), on random paths with
    fast and slow stretches, near and far from contact, with a box."""
    for path in random_paths(rng, 4, 600, 1.5):
        Q = path[np.sort(rng.integers(0, 600, 600))]  # repeated samples: the arm at rest
        idx = np.unique(np.concatenate([[0, 599], rng.integers(0, 600, 40)]))
        i, j = idx[:-1], idx[1:]
        i, j = i[j - i >= 2], j[j - i >= 2]
        c = robot.collision(Q, BOX_ENV)
        motion = clearance.pair_motion(robot.params, c.pair_names)
        A = np.concatenate([np.zeros((1, 6)), np.cumsum(np.abs(np.diff(Q, axis=0)), axis=0)])
        lb = clearance._interval_bounds(c.bounds[i], c.bounds[j], A[j] - A[i], motion)
        d = c.min_distance
        truth = np.array([d[a + 1 : b].min() for a, b in zip(i, j, strict=True)])
        assert np.all(lb <= truth + 2e-5)
        assert np.any(lb > truth - 0.02)  # some are close


def dense(robot, Q, env=None):
    return robot.collision(Q, env).min_distance


@pytest.mark.parametrize(
    ("name", "qf", "env"),
    [
        ("into the floor", QD, None),
        (
            "into a table",
            [0.0, -0.6, 1.2, -1.5, -PI / 2, 0.0],
            Environment(
                floor_z=None, boxes=(Box((0.4, 0.4, 0.1), (-0.65, -0.1, 0.0), name="table"),)
            ),
        ),  # fmt: skip
        ("free", [0.5, -1.2, 0.6, -1.0, -PI / 2, 0.0], Environment(floor_z=-0.5)),
    ],
)
def test_path_clearance_matches_checking_every_sample(robot, name, qf, env) -> None:
    t = np.linspace(0.0, 4.0, 2001)
    path = joint_trajectory(UPRIGHT, qf, 4.0, t)
    got = robot.path_clearance(path, env)
    d = dense(robot, path.q, env)
    hits = np.flatnonzero(d < 0)
    if hits.size:
        assert got.first_contact == hits[0] and got.t_contact == pytest.approx(t[hits[0]])
        assert got.colliding and got.contact_distance == pytest.approx(d[hits[0]], abs=2e-5)
        pairs = robot.collision(path.q[hits[0]], env).pairs
        assert got.contact_pairs == pairs
    else:
        assert got.first_contact is None and not got.colliding and name == "free"
    assert d.min() - 2e-5 <= got.min_distance <= d.min() + got.tol
    assert got.lower_bound <= d.min() + 2e-5
    assert got.checked < got.n_samples == t.size  # the bound saved work


def _other_arm() -> ur5core.UR5:
    """Another DH table: longer upper arm and forearm, other offsets, a skewed wrist."""
    p = ur5core.UR5Params()
    a, d, alpha = p.a.copy(), p.d.copy(), p.alpha.copy()
    a[1:3] *= 1.15
    d[[0, 3, 4]] += [0.03, -0.02, 0.015]
    alpha[3] += 0.1
    return ur5core.UR5(p.replace(a=a, d=d, alpha=alpha))


@pytest.mark.parametrize("arm", ["default", "other DH table"])
@pytest.mark.parametrize("margin", [0.0, 0.005])
@pytest.mark.parametrize("env", [None, BOX_ENV, Environment(floor_z=-0.2)], ids=str)
def test_path_clearance_of_random_paths_matches_checking_every_sample(robot, rng, env, margin, arm):
    """Random smooth paths from near the upright pose (self, floor and box contacts in any
    order; some never collide): the first colliding sample, its pairs and the minimum as
    checking every sample says, on the UR5 and on an arm of another DH table (the walk's
    tables are built from it); some samples are walked on their floor distances alone."""
    robot = robot if arm == "default" else _other_arm()
    later = floor_only = 0
    for _ in range(12):
        a = UPRIGHT + rng.uniform(-0.5, 0.5, 6)  # free at the start: contacts come later
        b, c = rng.uniform(-PI, PI, (2, 6))
        s = np.linspace(0.0, 1.0, 500)[:, None]
        Q = (1 - s) ** 2 * a + 2 * s * (1 - s) * b + s**2 * c  # a quadratic Bezier curve
        got = robot.path_clearance(Q, env, margin=margin)
        full = robot.collision(Q, env, margin=margin)
        d = full.min_distance
        hits = np.flatnonzero(d < margin)
        assert got.first_contact == (hits[0] if hits.size else None)
        if hits.size:
            assert got.contact_pairs == full.pairs[hits[0]]
            assert got.contact_distance == pytest.approx(d[hits[0]], abs=2e-5)
            later += bool(hits[0] > 0)
        assert d.min() - 2e-5 <= got.min_distance <= d.min() + got.tol
        assert got.lower_bound <= d.min() + 2e-5
        floor_only += got.floor_checked
    assert later >= 6  # not vacuous: most paths meet something on the way
    assert floor_only > 0  # the floor pairs' own walk ran


def test_path_clearance_of_a_cartesian_move_to_the_floor(robot) -> None:
    q0 = np.array([0.0, -PI / 2, PI / 2, -PI / 2, -PI / 2, 0.0])
    res = cartesian_dls(robot.params, q0, [0.45, 0.11, -0.05], duration=2.0, hold=0.2, dt=2e-3)
    got = robot.path_clearance(res)
    d = dense(robot, res.q)
    first = int(np.argmax(d < 0))
    assert d[first] < 0 and got.first_contact == first
    assert FLOOR in got.contact_pairs[0]
    assert got.t_contact == pytest.approx(res.t[first])


def test_bad_paths_are_ur5errors(robot) -> None:
    with pytest.raises(UR5Error):
        robot.path_clearance(np.zeros((0, 6)))
    with pytest.raises(UR5Error):
        robot.path_clearance(np.zeros((3, 6)), t=[0.0, 1.0])
    with pytest.raises(UR5Error, match="tol"):
        robot.path_clearance(np.zeros((3, 6)), tol=0.0)


# -- runs ----------------------------------------------------------------------------------


def test_the_report_regulation_run_reports_its_contact_and_the_set_point(meshes) -> None:
    run = ur5core.scenarios.run("4.1.2", duration=2.0, output_rate=200.0)
    (hit,) = [e for e in run.events if e.kind == "contact"]
    # q0 = 0 hangs the wrist below the mounting plane: in contact from the first sample
    assert lowest(meshes, np.zeros(6)) < 0 and hit.t == 0.0
    assert hit.data["kind"] == "floor" and hit.data["passes_through"] is True
    assert "passes through" in hit.data["note"]
    target = hit.data["target"]
    assert target["distance"] == pytest.approx(lowest(meshes, QD), abs=1e-7)
    assert target["pair"][1] == FLOOR and "set-point qd" in target["text"]
    d = dense(ur5core.UR5(), run.q)
    assert d.min() - 2e-5 <= run.metrics.min_clearance <= d.min() + 1e-3
    assert run.metrics.min_clearance < lowest(meshes, QD) + 1e-3  # it went all the way down
    assert run.config["environment"] == {"floor_z": 0.0, "boxes": []}


def test_a_run_reports_its_first_contact_time_and_passes_through() -> None:
    env = Environment(floor_z=-0.3)  # qd is 0.76 m down: the arm meets this floor on the way
    run = ur5core.scenarios.run("4.1.2", duration=2.0, output_rate=200.0, environment=env)
    (hit,) = [e for e in run.events if e.kind == "contact"]
    d = dense(ur5core.UR5(), run.q, env)
    first = int(np.argmax(d < 0))
    assert 0 < first and hit.t == pytest.approx(run.t[first])
    assert run.metrics.max_final_error < 1e-3  # no contact dynamics: it reached qd anyway
    assert run.config["environment"]["floor_z"] == -0.3


def test_a_run_in_free_space_has_no_contact_event() -> None:
    run = ur5core.simulate(
        ur5core.UR5(),
        ur5core.controllers.make("pd_gravity"),
        q0=UPRIGHT,
        reference=np.array([0.5, -1.2, 0.6, -1.0, -PI / 2, 0.0]),
        duration=1.0,
        output_rate=100.0,
    )
    assert not [e for e in run.events if e.kind == "contact"]
    assert run.metrics.min_clearance > 0


def test_environment_option_is_checked() -> None:
    with pytest.raises(UR5Error, match="environment"):
        ur5core.scenarios.run("4.1.2", duration=0.1, environment={"floor_z": 0.0})


@pytest.mark.parametrize(
    "pair",
    [("wrist_3_link", "shoulder_link"), ("forearm_link", "forearm_link"), ("nope", "floor")],
)
def test_pair_motion_refuses_a_pair_it_would_bound_wrongly(robot, pair) -> None:
    """A reversed link pair would get no joints between its links (a distance that never
    changes: a contact skipped); an unknown first name has no joints at all."""
    with pytest.raises(InvalidParameterError, match=r"pair_names\[1\]"):
        clearance.pair_motion(robot.params, (("base_link", "floor"), pair))


def test_a_diverged_runs_contact_check_reads_its_samples_up_to_the_first_nan(robot) -> None:
    """``contact_check`` of a run whose state turns NaN: the smallest distance over the finite
    samples, each checked on its own by ``collision``; the first colliding one is the event."""
    from ur5core.simulation.contact import contact_check

    t = np.linspace(0.0, 1.0, 12)
    q = np.linspace(UPRIGHT, QD, 12)
    q[8:] = np.nan
    arrays = {"t": t, "q": q, "qd": np.tile(QD, (12, 1))}
    events, smallest = contact_check(robot.params, arrays, BOX_ENV)
    each = ur5core.collision.collision(robot.params, q[:8], BOX_ENV)
    assert smallest == pytest.approx(each.min_distance.min(), abs=1e-3)  # path_clearance's tol
    hits = np.flatnonzero(each.colliding)
    assert [e.t for e in events] == ([t[hits[0]]] if hits.size else [])
    # a run with no finite sample (NaN from the start) or none at all has nothing to check
    for rows in (q[8:], q[:0]):
        n = rows.shape[0]
        empty = {"t": t[:n], "q": rows, "qd": np.tile(QD, (n, 1))}
        assert contact_check(robot.params, empty, BOX_ENV) == ([], None)
