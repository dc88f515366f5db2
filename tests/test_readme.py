"""The README's library example runs as written (it must stay true as the product grows).

The README is the front door: one short example that touches kinematics and a simulation.
The other examples live in the pages of docs/, whose blocks are executed by their own test.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)


def test_readme_has_a_library_example() -> None:
    assert len(BLOCKS) >= 1
    assert any("ur5core.UR5()" in b for b in BLOCKS)
    assert any("ur5core.simulate(" in b for b in BLOCKS)


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_python_block_runs(index: int) -> None:
    exec(compile(BLOCKS[index], f"README.md python block {index}", "exec"), {})
