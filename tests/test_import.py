"""ur5core is pure numerics: importing it must not pull in the web or 3D stack."""

from __future__ import annotations

import subprocess
import sys
import textwrap


def test_import_ur5core_pulls_in_no_web_or_3d_stack() -> None:
    code = textwrap.dedent(
        """
        import sys
        import ur5core
        robot = ur5core.UR5()
        robot.fk([0.0] * 6)
        robot.jacobian([0.1] * 6)
        web = {"fastapi", "viser", "pydantic", "starlette", "uvicorn"}
        bad = sorted(m for m in sys.modules if m.split(".")[0] in web)
        assert not bad, bad
        """
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_ur5core_works_with_web_stack_uninstalled() -> None:
    # Simulate an environment without fastapi/viser/pydantic: any import of them fails.
    code = textwrap.dedent(
        """
        import sys
        class Block:
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in {"fastapi", "viser", "pydantic", "pydantic_settings"}:
                    raise ImportError("blocked: " + name)
                return None
        sys.meta_path.insert(0, Block())
        import ur5core
        ur5core.UR5().fk([[0.0] * 6] * 3)
        """
    )
    subprocess.run([sys.executable, "-c", code], check=True)
