"""The scene's state logic without a browser: target -> IK -> which robots are shown.

References: FK of every shown configuration reproduces the target; the branch index of a
shown configuration, recomputed from its joint angles by the DESIGN's sign rule
(4*[shoulder < 0] + 2*[s5 < 0] + [s3 < 0]), is the slot it is shown as; nearest means
smallest 2 pi-aware joint distance among the valid solutions (brute force here).
"""

from __future__ import annotations

import numpy as np
import pytest

import ur5core
from app.scene.state import (
    AFFECTED_FRAMES,
    HOME,
    Level,
    SceneState,
    level_of,
)


def sign_rule_branch(robot: ur5core.UR5, q: np.ndarray) -> int:
    """The DESIGN's branch index, computed here from the DH table (independent of ur5core.ik)."""
    a2, a3, d5 = robot.params.a[1], robot.params.a[2], robot.params.d[4]
    shoulder = a2 * np.cos(q[1]) + a3 * np.cos(q[1] + q[2]) + d5 * np.sin(q[1] + q[2] + q[3])
    return 4 * int(shoulder < 0) + 2 * int(np.sin(q[4]) < 0) + int(np.sin(q[2]) < 0)


def wrapped_distance(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm((a - b + np.pi) % (2 * np.pi) - np.pi))


def regular_configs(robot, rng, n):
    """Random configurations away from every singularity (generic poses)."""
    out = []
    while len(out) < n:
        q = rng.uniform(-np.pi, np.pi, 6)
        if abs(np.sin(q[2])) > 0.2 and abs(np.sin(q[4])) > 0.2:
            out.append(q)
    return out


@pytest.fixture
def state(robot):
    return SceneState(robot)


def test_home_is_shown_as_is(robot, state) -> None:
    v = state.view
    np.testing.assert_allclose(v.q, HOME)
    np.testing.assert_allclose(v.target, robot.fk(HOME), atol=1e-12)
    assert v.reachable and v.branch == sign_rule_branch(robot, HOME)


def test_target_solid_and_ghosts_reach_it(robot, state, rng) -> None:
    for q in regular_configs(robot, rng, 40):
        T = robot.fk(q)
        v = state.set_target(T)
        assert v.reachable
        np.testing.assert_allclose(robot.fk(v.q), T, atol=1e-9)
        assert sign_rule_branch(robot, v.q) == v.branch
        assert np.all(np.abs(v.q) <= 2 * np.pi + 1e-12)
        assert v.branch not in v.ghosts
        assert set(v.ghosts) | {v.branch} == set(np.flatnonzero(v.valid).tolist())
        for k in v.ghosts:
            np.testing.assert_allclose(robot.fk(v.solutions[k]), T, atol=1e-9)
            assert sign_rule_branch(robot, v.solutions[k]) == k
        # The solid robot's frames are what the renderer poses.
        np.testing.assert_allclose(v.frames[6], T, atol=1e-9)


def test_robot_stays_on_its_branch_while_the_target_moves(robot, state, rng) -> None:
    q = regular_configs(robot, rng, 1)[0]
    state.set_joints(q)
    b = state.view.branch
    for k in range(20):
        q_step = q + 0.01 * (k + 1) * np.array([1, -1, 0.5, 1, 0.5, -1])
        v = state.set_target(robot.fk(q_step))
        assert v.reachable and v.branch == b and v.fallback_from is None
        # Small target steps give small joint steps (continuity, no 2 pi jumps).
        assert wrapped_distance(v.q, q_step) < 1e-6
        assert np.max(np.abs(v.q - q_step)) < 1e-6


def test_unreachable_target_keeps_last_valid_pose(robot, state) -> None:
    before = state.view
    T = before.target.copy()
    T[:3, 3] = [1.5, 0.0, 0.3]  # beyond the UR5's reach (about 0.95 m)
    v = state.set_target(T)
    assert not v.reachable and not v.valid.any() and v.ghosts == ()
    np.testing.assert_allclose(v.q, before.q)
    assert v.branch == before.branch
    np.testing.assert_allclose(v.target, T)  # the gizmo stays where the user put it
    assert state.set_branch((v.branch + 1) % 8) is False
    back = state.set_target(before.target)
    assert back.reachable and back.branch == before.branch
    np.testing.assert_allclose(back.q, before.q, atol=1e-9)


def test_branch_switching_selects_each_valid_branch(robot, state, rng) -> None:
    q = regular_configs(robot, rng, 1)[0]
    T = robot.fk(q)
    state.set_target(T)
    for k in np.flatnonzero(state.view.valid):
        assert state.set_branch(int(k)) is True
        v = state.view
        assert v.branch == k and sign_rule_branch(robot, v.q) == k
        np.testing.assert_allclose(robot.fk(v.q), T, atol=1e-9)
        assert k not in v.ghosts


def _partial_pose(robot, rng):
    """A pose that some but not all branches reach, with a start on a branch that doesn't."""
    for _ in range(20000):
        q = rng.uniform(-np.pi, np.pi, 6)
        if abs(np.sin(q[2])) < 0.2 or abs(np.sin(q[4])) < 0.2:
            continue
        T = robot.fk(q)
        T1 = T.copy()
        r = T1[:2, 3]
        T1[:2, 3] = r * (1 + 0.12 / max(np.linalg.norm(r), 1e-3))  # 12 cm outwards
        sol = robot.ik(T1, q6_ref=q[5])
        b = sign_rule_branch(robot, q)
        if sol.valid.any() and not sol.valid[b]:
            return q, T1, sol
    raise AssertionError("no partially reachable pose found")


def test_fallback_to_nearest_branch_when_the_branch_stops_reaching(robot, state, rng) -> None:
    for _ in range(5):
        q, T1, sol = _partial_pose(robot, rng)
        state.set_joints(q)
        b = state.view.branch
        v = state.set_target(T1)
        assert v.reachable and v.fallback_from == b and v.branch != b
        assert v.valid[v.branch]
        np.testing.assert_allclose(robot.fk(v.q), T1, atol=1e-8)
        assert sign_rule_branch(robot, v.q) == v.branch
        best = min(wrapped_distance(sol.q[k], q) for k in np.flatnonzero(np.asarray(sol.valid)))
        assert wrapped_distance(v.q, q) <= best + 1e-6


def test_invalid_branch_cannot_be_selected(robot, state, rng) -> None:
    _, T1, sol = _partial_pose(robot, rng)
    state.set_target(T1)
    before = state.view
    bad = int(np.flatnonzero(~np.asarray(sol.valid))[0])
    assert state.set_branch(bad) is False
    assert state.view is before
    with pytest.raises(ur5core.UR5Error):
        state.set_branch(8)


def test_joints_drive_the_robot_and_the_target_follows(robot, state, rng) -> None:
    q = regular_configs(robot, rng, 1)[0]
    v = state.set_joints(q)
    np.testing.assert_allclose(v.q, q)
    np.testing.assert_allclose(v.target, robot.fk(q), atol=1e-12)
    assert v.branch == sign_rule_branch(robot, q)
    for k in v.ghosts:
        np.testing.assert_allclose(robot.fk(v.solutions[k]), v.target, atol=1e-9)
    with pytest.raises(ur5core.UR5Error):
        state.set_joints([0.0, np.nan, 0, 0, 0, 0])


def test_level_of_thresholds() -> None:
    assert level_of(0.5, 0.05, 0.2) is Level.OK
    assert level_of(-0.1, 0.05, 0.2) is Level.CAUTION
    assert level_of(0.01, 0.05, 0.2) is Level.DANGER
    assert level_of(-0.2, 0.05, 0.2) is Level.OK  # the boundary belongs to the safe side


def geometric_distances(robot, q) -> dict[str, float]:
    """|shoulder|, |elbow| [m] and |wrist| [rad] from the arm's geometry (DH frame origins
    and axes by FK), not from ur5core.singularity's formulas."""
    F = robot.frames(q)
    o1, o2, o3, o5 = F[1, :3, 3], F[2, :3, 3], F[3, :3, 3], F[5, :3, 3]
    d4 = robot.params.d[3]
    # Shoulder: the wrist centre is d4 off the arm plane; its in-plane offset from joint 1.
    r2 = o5[0] ** 2 + o5[1] ** 2
    shoulder = np.sqrt(max(r2 - d4**2, 0.0))
    # Elbow: height of the shoulder-elbow-wrist triangle over the shoulder-wrist side.
    u = (o3 - o1) / np.linalg.norm(o3 - o1)
    elbow = np.linalg.norm((o2 - o1) - np.dot(o2 - o1, u) * u)
    # Wrist: angle between the joint-4 axis (z3) and the joint-6 axis (z5), folded.
    wrist = np.arccos(min(1.0, abs(float(np.dot(F[3, :3, 2], F[5, :3, 2])))))
    return {"shoulder": shoulder, "elbow": elbow, "wrist": wrist}


def near_singular_configs(robot, rng, n):
    """Configurations with one factor swept through zero (and random ones)."""
    out = []
    for _ in range(n):
        q = rng.uniform(-np.pi, np.pi, 6)
        kind = rng.integers(0, 4)
        if kind == 1:
            q[4] = rng.normal(0.0, 0.2)  # wrist
        elif kind == 2:
            q[2] = rng.normal(0.0, 0.3)  # elbow
        elif kind == 3:  # shoulder: put q2 where the wrist centre meets the d4 cylinder
            grid = np.linspace(-np.pi, np.pi, 721)
            qs = np.repeat(q[None], len(grid), axis=0)
            qs[:, 1] = grid
            o5 = robot.frames(qs)[:, 5, :3, 3]
            radial = np.hypot(o5[:, 0], o5[:, 1])  # the d4 cylinder is its minimum
            q[1] = grid[int(np.argmin(radial))] + rng.normal(0.0, 0.05)
        out.append(q)
    return out


def test_warning_levels_follow_the_geometry(robot, rng) -> None:
    state = SceneState(robot)
    t = state.thresholds
    seen = {name: set() for name in AFFECTED_FRAMES}
    for q in near_singular_configs(robot, rng, 160):
        v = state.set_joints(q)
        geo = geometric_distances(robot, q)
        for name, lvl in v.levels.items():
            danger, caution = getattr(t, name)
            d = geo[name]
            if min(abs(d - danger), abs(d - caution)) < 1e-6:
                continue  # on a boundary: either side is right
            assert lvl is level_of(d, danger, caution), (name, q, d)
            seen[name].add(lvl)
        # Each link is tinted with the worst level of the factors that affect it.
        frame_levels = v.levels.frame_levels()
        for name, lvl in v.levels.items():
            for i in AFFECTED_FRAMES[name]:
                assert frame_levels[i] >= lvl
    for name, levels in seen.items():  # the sample reached every level of every factor
        assert levels == {Level.OK, Level.CAUTION, Level.DANGER}, (name, levels)


def test_shoulder_singular_where_the_wrist_centre_is_d4_from_joint_1(robot) -> None:
    """The overlay's cylinder: shoulder-singular iff the wrist centre (DH origin 5) is d4
    from joint 1's axis."""
    d4 = robot.params.d[3]
    q = np.array([0.2, -1.0, 1.0, -0.9, 1.2, 0.0])
    grid = np.linspace(-np.pi, 0.0, 2001)
    qs = np.repeat(q[None], len(grid), axis=0)
    qs[:, 1] = grid
    sing = robot.singularity(qs)
    k = int(np.argmin(np.abs(sing.shoulder)))
    p = robot.frames(qs[k])[5, :3, 3]
    assert abs(np.hypot(p[0], p[1]) - d4) < 1e-4
    v = SceneState(robot).set_joints(qs[k])
    assert v.levels.shoulder is Level.DANGER
    assert v.levels.frame_levels()[1] is Level.DANGER
