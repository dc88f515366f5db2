"""Shared fixtures: the default robot, seeded random configurations, the official URDF."""

from __future__ import annotations

import sysconfig
from pathlib import Path

import numpy as np
import pytest

import ur5core


def ur_description_dir() -> Path:
    """The ``ur_description`` folder shipped by the example-robot-data wheel."""
    for key in ("purelib", "platlib", "data"):
        base = Path(sysconfig.get_paths()[key])
        for cand in (
            base / "cmeel.prefix/share/example-robot-data/robots/ur_description",
            base / "share/example-robot-data/robots/ur_description",
        ):
            if cand.is_dir():
                return cand
    raise RuntimeError("example-robot-data's ur_description folder was not found")


@pytest.fixture(scope="session")
def robot() -> ur5core.UR5:
    return ur5core.UR5()


@pytest.fixture(scope="session")
def urdf_path() -> Path:
    return ur_description_dir() / "urdf" / "ur5_robot.urdf"


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261212)
