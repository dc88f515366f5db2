"""Every code block of README.md and docs/**/*.md runs (or parses) as written.

Python blocks are executed, in order, one namespace per page: a page reads like a session,
so a later block may use what an earlier one defined (as the README's did one block at a
time). JSON blocks must parse; bash and sh blocks must pass ``bash -n`` (syntax only: they
start servers, containers and long runs). Other fences (text, http, console output, ini...)
are shown, not run. Blocks are found wherever the pages keep them, so moving an example
from the README into a page keeps it tested.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
# A fence at any indentation (inside a list too), its language, and the same fence closing it.
FENCE = re.compile(
    r"^(?P<indent>[ \t]*)```(?P<lang>[\w+-]*)[^\n]*\n(?P<body>.*?)^(?P=indent)```", re.M | re.S
)


def pages() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


def blocks(page: Path, langs: tuple[str, ...]) -> list[tuple[int, str]]:
    """``(line, code)`` of the blocks of ``page`` whose fence names one of ``langs``."""
    text = page.read_text(encoding="utf-8")
    found = []
    for m in FENCE.finditer(text):
        if m["lang"].lower() in langs:
            line = text.count("\n", 0, m.start()) + 2
            found.append((line, textwrap.dedent(m["body"])))
    return found


def _name(page: Path) -> str:
    return page.relative_to(ROOT).as_posix()


PY_PAGES = [p for p in pages() if blocks(p, ("python", "py"))]
JSON_BLOCKS = [(p, line, code) for p in pages() for line, code in blocks(p, ("json",))]
SH_BLOCKS = [(p, line, code) for p in pages() for line, code in blocks(p, ("bash", "sh", "shell"))]


def test_the_pages_have_library_examples() -> None:
    code = "".join(c for p in PY_PAGES for _, c in blocks(p, ("python", "py")))
    assert "ur5core.UR5()" in code
    assert "ur5core.simulate(" in code
    # The README is the front door: its one example touches kinematics and a simulation.
    readme = "".join(c for _, c in blocks(ROOT / "README.md", ("python",)))
    assert "ur5core.UR5()" in readme and "ur5core.simulate(" in readme


@pytest.mark.parametrize("page", PY_PAGES, ids=_name)
def test_python_blocks_run(page: Path) -> None:
    namespace: dict[str, object] = {"__name__": "__docs__"}
    for line, code in blocks(page, ("python", "py")):
        exec(compile(code, f"{_name(page)}:{line} (python block)", "exec"), namespace)


def test_json_blocks_parse() -> None:
    # One test over all of them (none today): a parametrized one would be a standing skip.
    for page, line, code in JSON_BLOCKS:
        try:
            json.loads(code)
        except json.JSONDecodeError as exc:
            pytest.fail(f"{_name(page)}:{line}: {exc}")


@pytest.mark.parametrize(
    ("page", "line", "code"), SH_BLOCKS, ids=[f"{_name(p)}:{n}" for p, n, _ in SH_BLOCKS]
)
def test_shell_blocks_parse(page: Path, line: int, code: str) -> None:
    bash = shutil.which("bash")
    assert bash is not None
    done = subprocess.run([bash, "-n"], input=code, text=True, capture_output=True, check=False)
    assert done.returncode == 0, f"{_name(page)}:{line}: {done.stderr}"


def test_the_fence_finder_sees_indented_and_titled_blocks(tmp_path: Path) -> None:
    page = tmp_path / "p.md"
    page.write_text(
        '# t\n\n```python\nx = 1\n```\n\n- item\n\n    ```python title="a"\n    y = x\n    ```\n'
        "\n```text\nnot code\n```\n",
        encoding="utf-8",
    )
    assert blocks(page, ("python",)) == [(4, "x = 1\n"), (10, "y = x\n")]
