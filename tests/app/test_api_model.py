"""The model endpoints: each against ur5core for the same input, IK round-trips through FK."""

from __future__ import annotations

import numpy as np
import pytest

import ur5core


def rotation_from_wxyz(w: float, x: float, y: float, z: float) -> np.ndarray:
    """Textbook unit quaternion -> rotation matrix (independent of the API's conversion)."""
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def random_q(rng, n=None):
    shape = (6,) if n is None else (n, 6)
    return rng.uniform(-np.pi, np.pi, size=shape)


def test_robot_parameters_are_the_library_defaults(client, robot) -> None:
    r = client.get("/api/robot")
    assert r.status_code == 200
    params = r.json()["params"]
    for name, value in robot.params.to_dict().items():
        np.testing.assert_allclose(params[name], value, err_msg=name)


def test_fk_matches_ur5core_and_quaternion_is_the_rotation(client, robot, rng) -> None:
    for _ in range(5):
        q = random_q(rng)
        r = client.post("/api/fk", json={"q": q.tolist()})
        assert r.status_code == 200
        body = r.json()
        T = robot.fk(q)
        np.testing.assert_allclose(body["T"], T, atol=1e-12)
        np.testing.assert_allclose(body["position"], T[:3, 3], atol=1e-12)
        np.testing.assert_allclose(body["frames"], robot.frames(q), atol=1e-12)
        quat = np.array(body["quaternion_wxyz"])
        assert abs(np.linalg.norm(quat) - 1) < 1e-12 and quat[0] >= 0
        np.testing.assert_allclose(rotation_from_wxyz(*quat), T[:3, :3], atol=1e-12)


def test_fk_batch_matches_ur5core(client, robot, rng) -> None:
    q = random_q(rng, 20)
    r = client.post("/api/fk/batch", json={"q": q.tolist(), "frames": True})
    assert r.status_code == 200
    body = r.json()
    np.testing.assert_allclose(body["T"], robot.fk(q), atol=1e-12)
    np.testing.assert_allclose(body["frames"], robot.frames(q), atol=1e-12)
    assert len(body["quaternion_wxyz"]) == 20


def test_ik_over_http_round_trips_through_fk_over_http(client, robot, rng) -> None:
    for _ in range(10):
        q = random_q(rng)
        T = robot.fk(q)
        r = client.post("/api/ik", json={"T": T.tolist(), "q_ref": q.tolist()})
        assert r.status_code == 200
        body = r.json()
        assert [s["index"] for s in body["solutions"]] == list(range(8))
        valid = [s for s in body["solutions"] if s["valid"]]
        assert valid, "a reachable pose has valid solutions"
        for s in body["solutions"]:
            assert (s["q"] is None) == (not s["valid"])
            assert {"shoulder", "wrist", "elbow", "text"} <= set(s["labels"])
        for s in valid:
            fk = client.post("/api/fk", json={"q": s["q"]}).json()
            np.testing.assert_allclose(fk["T"], T, atol=1e-9)
            # slot k is branch k (DESIGN.md)
            assert int(robot.branch(np.array(s["q"]))) == s["index"]
        # The nearest solution to the configuration we started from is that configuration.
        d = np.angle(np.exp(1j * (np.array(body["nearest"]) - q)))
        np.testing.assert_allclose(d, 0.0, atol=1e-7)
        assert body["n_valid"] == len(valid)


def test_ik_from_position_and_quaternion_equals_ik_from_T(client, robot, rng) -> None:
    q = random_q(rng)
    fk = client.post("/api/fk", json={"q": q.tolist()}).json()
    a = client.post("/api/ik", json={"T": fk["T"]}).json()
    b = client.post(
        "/api/ik", json={"position": fk["position"], "quaternion_wxyz": fk["quaternion_wxyz"]}
    ).json()
    for sa, sb in zip(a["solutions"], b["solutions"], strict=True):
        assert sa["valid"] == sb["valid"]
        if sa["valid"]:
            np.testing.assert_allclose(sa["q"], sb["q"], atol=1e-8)


def test_ik_out_of_reach_is_a_result_not_an_error(client) -> None:
    T = np.eye(4)
    T[:3, 3] = [3.0, 0.0, 0.0]
    r = client.post("/api/ik", json={"T": T.tolist(), "q_ref": [0.0] * 6})
    assert r.status_code == 200
    body = r.json()
    assert body["n_valid"] == 0 and body["nearest"] is None
    assert all(s["q"] is None for s in body["solutions"])


def test_ik_batch_matches_ur5core(client, robot, rng) -> None:
    q = random_q(rng, 8)
    T = robot.fk(q)
    r = client.post("/api/ik/batch", json={"T": T.tolist()})
    assert r.status_code == 200
    body = r.json()
    sol = robot.ik(T)
    assert np.array_equal(body["valid"], sol.valid)
    got = np.array([[np.nan if v is None else v for v in row] for s in body["q"] for row in s])
    np.testing.assert_allclose(got, sol.q.reshape(-1, 6), atol=1e-12, equal_nan=True)


def test_jacobian_matches_ur5core_and_finite_differences(client, robot, rng) -> None:
    q = random_q(rng)
    J = np.array(client.post("/api/jacobian", json={"q": q.tolist()}).json()["J"])
    np.testing.assert_allclose(J, robot.jacobian(q), atol=1e-12)
    # independent: the linear rows are d p / d q (central differences through FK over HTTP)
    h = 1e-6
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = h
        pp = client.post("/api/fk", json={"q": (q + dq).tolist()}).json()["position"]
        pm = client.post("/api/fk", json={"q": (q - dq).tolist()}).json()["position"]
        np.testing.assert_allclose((np.array(pp) - pm) / (2 * h), J[:3, i], atol=1e-6)
    batch = client.post("/api/jacobian/batch", json={"q": [q.tolist()] * 3}).json()["J"]
    np.testing.assert_allclose(batch, [robot.jacobian(q)] * 3, atol=1e-12)


def test_singularity_matches_ur5core(client, robot, rng) -> None:
    q = random_q(rng)
    body = client.post("/api/singularity", json={"q": q.tolist()}).json()
    ref = robot.singularity(q).to_dict()
    for key, value in ref.items():
        if isinstance(value, float | int) and not isinstance(value, bool):
            assert body[key] == pytest.approx(value, rel=1e-12, abs=1e-15), key
    # independent: det J from the Jacobian itself
    assert body["det"] == pytest.approx(np.linalg.det(robot.jacobian(q)), rel=1e-9, abs=1e-12)
    batch = client.post("/api/singularity/batch", json={"q": [q.tolist(), [0.0] * 6]}).json()
    assert batch["det"][0] == pytest.approx(body["det"], rel=1e-12)


def test_dynamics_matches_ur5core_and_the_equation_of_motion(client, robot, rng) -> None:
    q, dq, ddq = random_q(rng), rng.normal(size=6), rng.normal(size=6)
    r = client.post("/api/dynamics", json={"q": q.tolist(), "dq": dq.tolist(), "ddq": ddq.tolist()})
    assert r.status_code == 200
    body = {k: np.array(v) for k, v in r.json().items()}
    np.testing.assert_allclose(body["M"], robot.mass_matrix(q), atol=1e-12)
    np.testing.assert_allclose(body["g"], robot.gravity(q), atol=1e-12)
    # independent: tau = M ddq + C dq + g from the returned pieces
    np.testing.assert_allclose(body["tau"], body["M"] @ ddq + body["C"] @ dq + body["g"], atol=1e-9)
    batch = client.post("/api/dynamics/batch", json={"q": [q.tolist()] * 2}).json()
    np.testing.assert_allclose(batch["tau"][1], robot.gravity(q), atol=1e-12)


def test_robot_is_the_default_model(client, robot) -> None:
    # the service's model and this file's reference are both the nominal UR5
    assert client.app.state.robot.params == ur5core.UR5Params()
    assert robot.params == ur5core.UR5Params()
