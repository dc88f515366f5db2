"""POST /api/identification over HTTP: the estimates against the plant's base parameters
(computed here from the plant the request describes), the noise model's statistics, the
validation against the noise floor, and 422s naming the field."""

from __future__ import annotations

import numpy as np
import pytest

from ur5core import UR5Params
from ur5core.regressor import base_parameters

FAST = {"harmonics": 3, "period": 6.0, "n_samples": 40, "max_iterations": 5, "n_random": 3}
PAYLOAD = {"payload": {"mass": 2.0, "com": [0.0, 0.0, 0.05]}}
FRICTION = {"viscous": [2.0, 2.0, 1.5, 0.5, 0.5, 0.5], "coulomb": [3.0, 3.0, 2.0, 1.0, 1.0, 1.0]}


def _true(plant: UR5Params) -> np.ndarray:
    return np.concatenate([base_parameters(plant).values, plant.friction_viscous,
                           plant.friction_coulomb])  # fmt: skip


def test_noise_free_experiment_recovers_the_payload_plant(client):
    body = {"plant": PAYLOAD, "friction": FRICTION, "excitation": FAST, "measurement": None,
            "validate_on": "none"}  # fmt: skip
    r = client.post("/api/identification", json=body)
    assert r.status_code == 200, r.text
    out = r.json()
    plant = (
        UR5Params()
        .with_payload(2.0, np.array([0.0, 0.0, 0.05]))
        .replace(
            friction_viscous=np.array(FRICTION["viscous"]),
            friction_coulomb=np.array(FRICTION["coulomb"]),
        )
    )
    true = _true(plant)
    assert len(out["parameters"]) == 36 + 12
    np.testing.assert_allclose([p["true"] for p in out["parameters"]], true, rtol=1e-12)
    values = np.array([p["value"] for p in out["parameters"]])
    np.testing.assert_allclose(values, true, rtol=1e-6, atol=1e-9)
    # the payload is not the nominal arm: the estimate tells them apart
    assert np.max(np.abs(values[:36] - base_parameters(UR5Params()).values)) > 0.1
    assert out["condition"] < out["condition_random"] and out["improvement"] > 1.0
    assert out["positive_definite"] is True
    assert out["validation_rms"] is None


def test_noisy_experiment_estimates_within_their_sigma_and_validates_at_the_noise_floor(client):
    r = client.post("/api/identification", json={"plant": PAYLOAD, "excitation": FAST})
    assert r.status_code == 200, r.text
    out = r.json()
    p = out["parameters"]
    err = np.array([x["error"] for x in p])
    std = np.array([x["std"] for x in p])
    assert np.all(std > 0)
    # Gaussian noise: about 99.7 % of the estimates within 3 sigma; at least 90 % here
    assert np.mean(np.abs(err) <= 3 * std) >= 0.9, np.abs(err) / std
    # the default noise model (0.3 / 0.05 N m) is what WLS finds in the residuals
    np.testing.assert_allclose(out["sigma"], [0.3, 0.3, 0.3, 0.05, 0.05, 0.05], rtol=0.25)
    ratio = np.array(out["validation_ratio_to_floor"])
    assert np.all(ratio > 0.8) and np.all(ratio < 1.3), ratio
    assert out["positive_definite"] is True


@pytest.mark.parametrize(
    ("body", "loc"),
    [
        ({"excitation": {"harmonics": 0}}, ["body", "excitation", "harmonics"]),
        # at rest at t = 0 leaves one harmonic no motion: a constant "excitation"
        ({"excitation": {"harmonics": 1}}, ["body", "excitation", "harmonics"]),
        ({"excitation": {"period": -1.0}}, ["body", "excitation", "period"]),
        ({"method": "lsq"}, ["body", "method"]),
        ({"friction": {"viscous": [1.0, 2.0]}}, ["body", "friction", "viscous"]),
        ({"measurement": {"sample_rate": 1e6}}, ["body", "measurement", "sample_rate"]),
        ({"plant": {"payload": {"mass": -2.0}}}, ["body", "plant", "payload", "mass"]),
        ({"noise": 0.1}, ["body", "noise"]),
        # no armature columns in the identified model: its errors would be wrong, not refused
        ({"plant": {"armature": [0.2] * 6}}, ["body", "plant", "armature"]),
        # the design's cost is bounded: (5 + 20) x 200 x 8 = 40,000 regressor units
        (
            {"excitation": {"max_iterations": 5, "n_random": 20, "n_samples": 200, "harmonics": 8}},
            ["body", "excitation"],
        ),
        # the defaults (6 harmonics, 60 samples, 5 draws) with one iteration more than the
        # default 21: (22 + 5) x 60 x 6 + 2 x 5 x 30 = 10,020 units, over the 10,000
        ({"excitation": {"max_iterations": 22}}, ["body", "excitation"]),
        # (5 + 20) x 200 x 2 = 10,000 regressor units, plus the 40 draws' collision checks
        (
            {"excitation": {"max_iterations": 5, "n_random": 20, "n_samples": 200, "harmonics": 2}},
            ["body", "excitation"],
        ),
    ],
)
def test_bad_fields_are_422_naming_them(client, body, loc):
    r = client.post("/api/identification", json=body)
    assert r.status_code == 422, r.text
    assert any(d["loc"][: len(loc)] == loc for d in r.json()["detail"]), r.json()


def test_an_adaptive_run_serves_its_estimate(client):
    """adaptive_slotine_li through the run service: theta_hat (N, 36) is a signal of the run
    (JSON and CSV), starting at the controller model's base parameters."""
    from .conftest import wait_status

    scale = {"mass": 0.9, "inertia": 0.9}
    body = {"controller": "adaptive_slotine_li", "duration": 0.5, "output_rate": 100.0,
            "model": {"scale": scale}}  # fmt: skip
    r = client.post("/api/runs", json=body)
    assert r.status_code == 202, r.text
    run_id = r.json()["id"]
    assert wait_status(client, run_id)["status"] == "completed"
    data = client.get(f"/api/runs/{run_id}/data").json()
    theta = np.array(data["theta_hat"])
    assert theta.shape == (len(data["t"]), 36)
    model = UR5Params().scaled(mass=0.9, inertia=0.9)
    np.testing.assert_allclose(theta[0], base_parameters(model).values, rtol=1e-12)
    assert np.max(np.abs(theta[-1] - theta[0])) > 0  # it adapts
    header = client.get(f"/api/runs/{run_id}/data.csv").text.splitlines()[0].split(",")
    assert "theta_hat1" in header and "theta_hat36" in header


def test_the_run_forms_joint_limits_option_is_accepted(client):
    """The run form sends ``plant.joint_limits``; the excitation stays inside the joint range,
    so it is dropped, as ``/api/analysis`` does, not refused as an unknown option."""
    body = {"plant": {"joint_limits": False}, "measurement": None, "validate_on": "none",
            "excitation": {"max_iterations": 0, "n_random": 1}}  # fmt: skip
    r = client.post("/api/identification", json=body)
    assert r.status_code == 200, r.text


def test_the_validation_trajectory_is_one_random_draw(monkeypatch):
    """The second trajectory is used alone: one draw, not n_random draws and a comparison."""
    from app.api import identification as api
    from app.schemas.identification import IdentificationRequest
    from ur5core import identification as idn

    calls, real = [], idn.excitation

    def spy(*args, **kwargs):
        calls.append((kwargs["n_random"], kwargs["max_iterations"]))
        return real(*args, **kwargs)

    monkeypatch.setattr(idn, "excitation", spy)
    body = IdentificationRequest(excitation=FAST, measurement=None)
    api._identify(body)
    assert calls == [(FAST["n_random"], FAST["max_iterations"]), (1, 0)]
