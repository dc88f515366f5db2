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


@pytest.fixture(scope="session")
def browser():
    """One headless Chromium for the whole session (tests/e2e and tests/docs): Playwright's sync
    API cannot be entered twice in one thread, so there must be a single session fixture."""
    import shutil

    from tests.e2e.conftest import CHROMIUM, CHROMIUM_ARGS

    if not shutil.which(CHROMIUM) and not Path(CHROMIUM).exists():
        pytest.fail(f"Chromium not found at {CHROMIUM}: apt-get install -y chromium")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        try:
            yield b
        finally:
            b.close()
