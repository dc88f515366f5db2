"""The identification's bad-input messages name what is wrong, and its documented bounds."""

from __future__ import annotations

import numpy as np
import pytest

from ur5core import identification as idn
from ur5core.errors import InvalidParameterError, UR5Error
from ur5core.params import UR5Params


def test_processing_names_the_bad_field_and_accepts_its_bounds() -> None:
    with pytest.raises(InvalidParameterError, match="cutoff"):
        idn.Processing(cutoff=-1.0)
    for name in ("order", "decimate"):
        with pytest.raises(
            InvalidParameterError, match=rf"{name} must be an integer in \[1, 1000\]"
        ):
            idn.Processing(**{name: 0})
        # both ends of the documented range [1, 1000] are valid
        assert getattr(idn.Processing(**{name: 1}), name) == 1
        assert getattr(idn.Processing(**{name: 1000}), name) == 1000


def test_a_recording_names_the_bad_array() -> None:
    t = np.linspace(0.0, 1.0, 5)
    with pytest.raises(UR5Error, match=r"^q must have shape \(\.\.\., 6\), got \(5, 5\)"):
        idn.Recording(t, np.zeros((5, 5)), np.zeros((5, 6)))
    with pytest.raises(UR5Error, match="^tau must be finite, but 30 entries are NaN or inf"):
        idn.Recording(t, np.zeros((5, 6)), np.full((5, 6), np.nan))


def test_identify_names_what_it_needs() -> None:
    with pytest.raises(InvalidParameterError, match="data must be Measurements, got int"):
        idn.identify(3)  # type: ignore[arg-type]


def test_an_exact_ideal_experiment_is_the_inverse_dynamics_of_its_reference() -> None:
    """No controller, no measurement model, no processing: the samples are the reference at
    200 Hz and its inverse dynamics (Pinocchio's RNEA), with no run and no recording."""
    import pinocchio as pin

    from ur5core.dynamics import build_model

    a = np.zeros((6, 3))
    a[:, 0] = 0.3
    a[:, 2] = -0.3  # sum_l a_l = 0: at rest at t = 0
    traj = idn.FourierTrajectory(np.full(6, 0.2), a, np.zeros((6, 3)), 2.0)
    exp = idn.experiment(traj, duration=1.0, measurement=None, processing=None)
    assert exp.run is None and exp.recording is None
    assert exp.data.source == "simulation (exact)"
    np.testing.assert_allclose(exp.data.t, np.arange(200) / 200.0, rtol=0, atol=1e-15)
    q, dq, ddq = traj.evaluate(exp.data.t)
    model = build_model(UR5Params())
    data = model.createData()
    for k in (0, 57, 199):
        tau = pin.rnea(model, data, q[k], dq[k], ddq[k])
        np.testing.assert_allclose(exp.data.tau[k], tau, rtol=1e-12, atol=1e-9)
    result = idn.identify(exp.data)
    assert isinstance(result.condition, float)
    # noise-free torques lie in the regressor's span: the fit leaves only rounding
    assert np.all(np.asarray(result.residual_rms) < 1e-9), result.residual_rms
