"""Fixtures of the ur5core tests: Pinocchio's model of the official URDF."""

from __future__ import annotations

import pinocchio as pin
import pytest


@pytest.fixture(scope="session")
def urdf_model(urdf_path):
    """(model, data, id of the ``tool0`` frame) of the official UR5 URDF."""
    model = pin.buildModelFromUrdf(str(urdf_path))
    return model, model.createData(), model.getFrameId("tool0")
