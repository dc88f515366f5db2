"""Package hygiene (STYLE.md): every package states its public names, ur5core ships py.typed."""

from __future__ import annotations

import importlib
import pkgutil
import tomllib
from pathlib import Path

import pytest

import app
import ur5core

ROOT = Path(__file__).resolve().parents[1]


def _packages() -> list[str]:
    found = []
    for root in (ur5core, app):
        found.append(root.__name__)
        prefix = root.__name__ + "."
        found += [m.name for m in pkgutil.walk_packages(root.__path__, prefix) if m.ispkg]
    return found


@pytest.mark.parametrize("name", _packages())
def test_every_package_declares_all_and_each_name_exists(name: str) -> None:
    package = importlib.import_module(name)
    assert isinstance(getattr(package, "__all__", None), list), f"{name} has no __all__"
    assert len(set(package.__all__)) == len(package.__all__)
    for attr in package.__all__:
        assert getattr(package, attr, None) is not None, f"{name}.__all__ names {attr!r}"


def test_ur5core_is_typed() -> None:
    assert ROOT.joinpath("ur5core", "py.typed").is_file()
    config = tomllib.loads(ROOT.joinpath("pyproject.toml").read_text(encoding="utf-8"))
    assert "py.typed" in config["tool"]["setuptools"]["package-data"]["ur5core"]
