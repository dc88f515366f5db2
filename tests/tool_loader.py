"""Load a script of tools/ (not a package) as a module, or run it, for its tests."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path
from types import ModuleType

TOOLS = Path(__file__).resolve().parents[1] / "tools"


def load_tool(name: str) -> ModuleType:
    """``tools/<name>.py`` imported under ``name``."""
    spec = importlib.util.spec_from_file_location(name, TOOLS / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def run_tool(
    name: str, *args: str, cwd: Path, stdin: str | None = None, check: bool = True
) -> subprocess.CompletedProcess[str]:
    """``python tools/<name>.py ARGS`` in ``cwd`` with ``stdin``, its output captured as text."""
    return subprocess.run(
        [sys.executable, str(TOOLS / f"{name}.py"), *args],
        input=stdin,
        capture_output=True,
        text=True,
        check=check,
        cwd=cwd,
    )
