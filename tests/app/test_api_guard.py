"""Bad input never yields a 5xx; 422 names the field; limits; the token guard; OpenAPI."""

from __future__ import annotations

import json

import pytest
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from openapi_spec_validator import validate

from app.main import create_app

from .conftest import make_settings

Q = [0.1, -0.5, 0.4, 0.0, 1.0, 0.2]
T = [[0.0, -1.0, 0.0, 0.1], [-1.0, 0.0, 0.0, 0.4], [0.0, 0.0, -1.0, 0.3], [0, 0, 0, 1]]

VALID = {
    "/api/fk": {"q": Q},
    "/api/fk/batch": {"q": [Q, Q]},
    "/api/ik": {"T": T, "q_ref": Q},
    "/api/ik/batch": {"T": [T]},
    "/api/jacobian": {"q": Q},
    "/api/jacobian/batch": {"q": [Q]},
    "/api/singularity": {"q": Q},
    "/api/singularity/batch": {"q": [Q]},
    "/api/dynamics": {"q": Q, "dq": Q, "ddq": Q},
    "/api/dynamics/batch": {"q": [Q], "dq": [Q]},
}
KEYS = ["q", "dq", "ddq", "T", "position", "quaternion_wxyz", "q_ref", "q6_ref", "frames"]

scalars = (
    st.none()
    | st.booleans()
    | st.integers(min_value=-(10**30), max_value=10**30)
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=6)
)
json_values = st.recursive(
    scalars,
    lambda children: (
        st.lists(children, max_size=7)
        | st.dictionaries(st.sampled_from(KEYS) | st.text(max_size=4), children, max_size=4)
    ),
    max_leaves=40,
)


@st.composite
def mutated(draw, path: str) -> dict:
    """A valid body with one field replaced, dropped, or a key added."""
    body = json.loads(json.dumps(VALID[path]))
    action = draw(st.sampled_from(["replace", "drop", "add", "inner"]))
    key = draw(st.sampled_from(sorted(body)))
    if action == "replace":
        body[key] = draw(json_values)
    elif action == "drop":
        del body[key]
    elif action == "add":
        body[draw(st.sampled_from(KEYS))] = draw(json_values)
    elif isinstance(body[key], list) and body[key]:
        i = draw(st.integers(0, len(body[key]) - 1))
        body[key][i] = draw(json_values | st.floats(min_value=-1e300, max_value=1e300))
    return body


@pytest.fixture(scope="module")
def raw_client(tmp_path_factory):
    app = create_app(make_settings(tmp_path_factory.mktemp("guard"), max_batch=50))
    with TestClient(app, raise_server_exceptions=False) as c:
        yield c


@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))
@given(path=st.sampled_from(sorted(VALID)), data=st.data())
def test_mutated_bodies_never_get_a_5xx(raw_client, path, data) -> None:
    body = data.draw(mutated(path) | json_values)
    r = raw_client.post(path, json=body)
    assert r.status_code < 500, (path, body, r.text)
    if r.status_code == 422:
        detail = r.json()["detail"]
        assert detail and all("loc" in d and "msg" in d for d in detail)


@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
@given(
    path=st.sampled_from(sorted(VALID)),
    text=st.sampled_from(["NaN", "Infinity", "-Infinity", "1e999", '"x"', "[]", "{", "", "nul"]),
)
def test_non_finite_and_broken_json_get_422(raw_client, path, text) -> None:
    body = json.dumps(VALID[path]).replace("0.1", text, 1)
    r = raw_client.post(path, content=body, headers={"Content-Type": "application/json"})
    assert r.status_code == 422, (path, body, r.text)


def test_422_names_the_field(raw_client) -> None:
    r = raw_client.post("/api/fk", json={"q": [0.0] * 5})
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"] == ["body", "q"]
    r = raw_client.post(
        "/api/dynamics",
        content='{"q": [0,0,0,0,0,0], "dq": [0,0,NaN,0,0,0]}',
        headers={"Content-Type": "application/json"},
    )
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"] == ["body", "dq", 2]
    # JSON the decoder gives up on (nested too deep, not UTF-8): 422 naming the body too
    for body in (b'{"q": ' + b"[" * 100_000 + b"]" * 100_000 + b"}", b'{"q": "\xff\xfe"}'):
        r = raw_client.post("/api/fk", content=body, headers={"Content-Type": "application/json"})
        assert r.status_code == 422, r.text
        assert r.json()["detail"][0]["loc"][0] == "body"
    # wrong types are not coerced: a boolean or a numeric string is no joint angle
    for item in (True, "0.5"):
        r = raw_client.post("/api/fk", json={"q": [item] + [0.0] * 5})
        assert r.status_code == 422, r.text
        assert r.json()["detail"][0]["loc"] == ["body", "q", 0]
    r = raw_client.post("/api/ik", json={"T": [[True, 0, 0, 0], *T[1:]]})
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"] == ["body", "T", 0, 0]
    # a pose that is not rigid: ur5core's error, answered 422 naming T
    bad = [[2.0, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    r = raw_client.post("/api/ik", json={"T": bad})
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"] == ["body", "T"]
    assert raw_client.post("/api/ik/batch", json={"T": [bad]}).json()["detail"][0]["loc"] == [
        "body",
        "T",
    ]
    r = raw_client.post("/api/ik", json={"position": [0.1, 0.2, 0.3], "quaternion_wxyz": [0] * 4})
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"] == ["body", "quaternion_wxyz"]


def test_batches_and_bodies_are_bounded(raw_client) -> None:
    r = raw_client.post("/api/fk/batch", json={"q": [Q] * 51})
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"] == ["body", "q"]
    assert raw_client.post("/api/fk/batch", json={"q": [Q] * 50}).status_code == 200
    big = b'{"q": [' + b"0.0," * 400_000 + b"0.0]}"
    r = raw_client.post("/api/fk", content=big, headers={"Content-Type": "application/json"})
    assert r.status_code == 413
    assert r.json()["detail"][0]["loc"] == ["body"]  # JSON like every other error
    # A chunked body (no Content-Length) is counted while it is read.
    chunks = (b"0.0," * 100_000 for _ in range(4))
    r = raw_client.post(
        "/api/fk/batch", content=chunks, headers={"Content-Type": "application/json"}
    )
    assert r.status_code == 413
    assert r.json()["detail"][0]["loc"] == ["body"]


def test_unknown_ids_are_404(raw_client) -> None:
    for url in (
        "/api/runs/nope",
        "/api/runs/nope/data",
        "/api/runs/nope/data.csv",
        "/api/runs/nope/events",
        "/api/controllers/nope",
        "/api/scenarios/nope",
    ):
        assert raw_client.get(url).status_code == 404, url
    assert raw_client.delete("/api/runs/nope").status_code == 404


def test_openapi_validates_and_shows_examples(raw_client) -> None:
    spec = raw_client.get("/openapi.json").json()
    validate(spec)
    schemas = spec["components"]["schemas"]
    for name in ("FKRequest", "IKRequest", "DynamicsRequest", "RunRequest"):
        assert schemas[name].get("examples"), name
    for path in ("/api/fk", "/api/ik", "/api/dynamics", "/api/runs", "/api/runs/{run_id}/events"):
        assert path in spec["paths"], path
    assert raw_client.get("/docs").status_code == 200


def test_token_guard_on_create_and_delete_reads_stay_open(tmp_path) -> None:
    app = create_app(make_settings(tmp_path, api_token="s3cret-token", workers=1))
    with TestClient(app, raise_server_exceptions=False) as c:
        body = {"controller": "no-such-controller"}
        r = c.post("/api/runs", json=body)
        assert r.status_code == 401 and r.headers["WWW-Authenticate"] == "Bearer"
        r = c.post("/api/runs", json=body, headers={"Authorization": "Bearer wrong"})
        assert r.status_code == 403
        r = c.post("/api/runs", json=body, headers={"Authorization": "Bearer s3cret-token"})
        assert r.status_code == 422  # past the guard: the body is checked
        assert r.json()["detail"][0]["loc"] == ["body", "controller"]
        assert c.delete("/api/runs/x").status_code == 401
        assert (
            c.delete("/api/runs/x", headers={"Authorization": "Bearer s3cret-token"}).status_code
            == 404
        )
        assert c.get("/api/runs").status_code == 200
        assert c.post("/api/fk", json={"q": Q}).status_code == 200
        # An identification job is created work too: guarded like a run.
        bad = {"excitation": {"harmonics": 0}}
        r = c.post("/api/identification/jobs", json=bad)
        assert r.status_code == 401 and r.headers["WWW-Authenticate"] == "Bearer"
        r = c.post("/api/identification/jobs", json=bad,
                   headers={"Authorization": "Bearer s3cret-token"})  # fmt: skip
        assert r.status_code == 422 and r.json()["detail"][0]["loc"][-1] == "harmonics"
        # Cancelling one changes shared state: guarded too (past the guard: an unknown id).
        r = c.post("/api/identification/jobs/nope/cancel")
        assert r.status_code == 401 and r.headers["WWW-Authenticate"] == "Bearer"
        r = c.post("/api/identification/jobs/nope/cancel",
                   headers={"Authorization": "Bearer s3cret-token"})  # fmt: skip
        assert r.status_code == 404


RUN_KEYS = [
    "scenario",
    "controller",
    "params",
    "duration",
    "q0",
    "dq0",
    "target",
    "plant",
    "model",
    "output_rate",
    "control_rate",
    "torque_limits",
    "label",
]


@st.composite
def run_bodies(draw) -> dict:
    """Run requests near valid ones: a real controller, its real parameter names, odd values."""
    from ur5core import controllers, scenarios

    body: dict = {"duration": 0.2, "output_rate": 20.0}
    if draw(st.booleans()):
        body["controller"] = draw(st.sampled_from(controllers.names()))
        names = list(controllers.describe(body["controller"]).json_schema()["properties"])
    else:
        body["scenario"] = draw(st.sampled_from(scenarios.names()))
        names = []
    body["params"] = draw(st.dictionaries(st.sampled_from(names + ["kx"]), json_values, max_size=3))
    for key in draw(st.lists(st.sampled_from(RUN_KEYS), max_size=3)):
        body[key] = draw(json_values | st.floats(min_value=-1e300, max_value=1e300))
    return body


@settings(max_examples=80, deadline=None, suppress_health_check=list(HealthCheck))
@given(body=run_bodies())
def test_run_requests_never_get_a_5xx(raw_client, body) -> None:
    r = raw_client.post("/api/runs", json=body)
    assert r.status_code in (202, 422, 429), (body, r.text)
    if r.status_code == 202:
        raw_client.post(f"/api/runs/{r.json()['id']}/cancel")
    elif r.status_code == 422:
        assert all(d["loc"][0] == "body" for d in r.json()["detail"])


def test_settings_come_from_ur5_environment_variables(monkeypatch) -> None:
    from app.config import Settings

    monkeypatch.setenv("UR5_WORKERS", "3")
    monkeypatch.setenv("UR5_QUEUE_SIZE", "7")
    monkeypatch.setenv("UR5_API_TOKEN", "t")
    monkeypatch.setenv("UR5_CORS_ORIGINS", "http://a.example, http://b.example")
    s = Settings()
    assert (s.workers, s.queue_size, s.api_token) == (3, 7, "t")
    assert s.cors_origins == ["http://a.example", "http://b.example"]
    monkeypatch.setenv("UR5_WORKERS", "0")
    with pytest.raises(ValueError, match="workers"):
        Settings()


def test_cors_origins_are_honoured(tmp_path) -> None:
    app = create_app(make_settings(tmp_path, cors_origins=["http://dash.example"]))
    with TestClient(app) as c:
        r = c.options(
            "/api/fk",
            headers={"Origin": "http://dash.example", "Access-Control-Request-Method": "POST"},
        )
        assert r.headers["access-control-allow-origin"] == "http://dash.example"
        r = c.get("/api/robot", headers={"Origin": "http://evil.example"})
        assert "access-control-allow-origin" not in r.headers


def test_an_internal_error_is_a_clean_500_without_a_traceback(tmp_path, monkeypatch) -> None:
    app = create_app(make_settings(tmp_path))
    with TestClient(app, raise_server_exceptions=False) as c:

        def broken(q):
            raise RuntimeError("secret internal detail")

        monkeypatch.setattr(app.state.robot, "frames", broken)
        r = c.post("/api/fk", json={"q": Q})
    assert r.status_code == 500
    body = r.json()
    assert body["detail"] == "internal error" and len(body["error_id"]) == 12
    assert "secret" not in r.text and "Traceback" not in r.text
