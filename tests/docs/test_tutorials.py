"""The tutorials (docs/tutorials/*.ipynb) execute from top to bottom; their claims are asserts.

Each notebook runs in a fresh Jupyter kernel of this very interpreter (the project's venv):
the kernel spec is written here with ``sys.executable``, so that no ``python3`` kernel spec
of the user or of the system (another Python, without ``ur5core``) can be picked instead,
and a first cell added to the run checks that the kernel's ``sys.prefix`` is ours. The
kernel's runtime and IPython folders are temporary. A failing cell fails the test with
that cell's source and error. The notebooks are committed without outputs. nbclient,
nbformat and ipykernel come with the ``test`` extra (imported, not skipped: a missing one
is an error, never a silent skip).
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import nbclient
import nbformat
import pytest
from jupyter_client.kernelspec import KernelSpecManager
from jupyter_client.manager import AsyncKernelManager
from nbclient.exceptions import CellExecutionError

TUTORIALS = Path(__file__).resolve().parents[2] / "docs" / "tutorials"
# The site's navigation lists these names (mkdocs.yml).
EXPECTED = (
    "eight-ik-branches.ipynb",
    "pd-needs-gravity.ipynb",
    "tune-pd-gravity-with-a-study.ipynb",
    "identify-and-track.ipynb",
    "sampled-loop-stability.ipynb",
)
NOTEBOOKS = sorted(p.name for p in TUTORIALS.glob("*.ipynb"))
ANSI = re.compile(r"\x1b\[[0-9;]*m")


def test_the_five_tutorials_are_there() -> None:
    assert sorted(EXPECTED) == NOTEBOOKS


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_tutorial_is_committed_without_outputs(name: str) -> None:
    nb = nbformat.read(TUTORIALS / name, as_version=4)
    nbformat.validate(nb)
    assert nb.metadata.get("kernelspec", {}).get("name") == "python3"
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code, "a tutorial without code"
    for c in code:
        assert not c.get("outputs") and c.get("execution_count") is None, (
            f"{name}: clear the outputs before committing (cell {c.source[:40]!r})"
        )
    asserts = sum(len(re.findall(r"^\s*assert ", c.source, flags=re.M)) for c in code)
    assert asserts >= 3, f"{name} states its claims as asserts; found {asserts}"


def _kernel_manager(tmp: Path) -> AsyncKernelManager:
    """A manager whose ``python3`` kernel is ``sys.executable`` (see the module docstring)."""
    spec = tmp / "kernels" / "python3"
    spec.mkdir(parents=True)
    argv = [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"]
    (spec / "kernel.json").write_text(
        json.dumps({"argv": argv, "display_name": "Python 3 (ur5studio)", "language": "python"})
    )
    specs = KernelSpecManager(kernel_dirs=[str(tmp / "kernels")])
    km = AsyncKernelManager(kernel_name="python3", kernel_spec_manager=specs)
    assert km.kernel_spec is not None and km.kernel_spec.argv[0] == sys.executable
    return km


@pytest.mark.slow
@pytest.mark.parametrize("name", NOTEBOOKS)
def test_tutorial_executes(name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("JUPYTER_RUNTIME_DIR", str(tmp_path / "runtime"))
    monkeypatch.setenv("IPYTHONDIR", str(tmp_path / "ipython"))
    nb = nbformat.read(TUTORIALS / name, as_version=4)
    probe = nbformat.v4.new_code_cell(
        f"import sys\nassert sys.prefix == {sys.prefix!r}, ('not the project venv', sys.prefix)"
    )
    nb.cells.insert(0, probe)
    client = nbclient.NotebookClient(
        nb,
        km=_kernel_manager(tmp_path),
        timeout=300,
        resources={"metadata": {"path": str(TUTORIALS)}},
    )
    failure = None
    try:
        client.execute()
    except CellExecutionError as exc:
        failure = ANSI.sub("", str(exc))
    if failure is not None:  # outside the except: no chained traceback in the report
        pytest.fail(f"{name}: a cell failed\n{failure}", pytrace=False)
