"""Facts of the Dockerfile that a deployment relies on (no Docker engine runs here)."""

from __future__ import annotations

import re
import shlex
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCKERFILE = ROOT / "Dockerfile"


def instructions() -> list[tuple[str, str]]:
    """(INSTRUCTION, arguments) pairs with line continuations joined, comments dropped."""
    text = re.sub(r"\\\n", " ", DOCKERFILE.read_text())
    out = []
    for raw in text.splitlines():
        line = raw.strip()
        if line and not line.startswith("#"):
            word, _, rest = line.partition(" ")
            out.append((word.upper(), rest.strip()))
    return out


def image_instructions() -> list[tuple[str, str]]:
    """:func:`instructions` of the stages the image is made of: without the guide's builder
    stage (``FROM ... AS guide`` up to the next ``FROM``), whose results it only copies."""
    out, building = [], False
    for word, rest in instructions():
        if word == "FROM":
            building = rest.endswith("AS guide")
        if not building:
            out.append((word, rest))
    return out


def args_of(name: str) -> list[str]:
    """The arguments of the image's ``name`` instructions (``FROM``: of every stage)."""
    steps = instructions() if name == "FROM" else image_instructions()
    return [rest for word, rest in steps if word == name]


def test_base_is_official_slim_python_unless_the_build_names_another() -> None:
    # ARG before FROM: `--build-arg BASE_IMAGE=...` substitutes it (tests/deploy/test_image.py
    # does where no registry serves the official image); the default is what users get.
    steps = instructions()
    assert steps[0][0] == "ARG", steps[0]
    name, _, default = steps[0][1].partition("=")
    assert name == "BASE_IMAGE"
    assert re.fullmatch(r"python:3\.1[1-9]-slim(-\w+)?", default), default
    # Stages: the runtime from the base, the guide's builder and the image from the runtime.
    froms = [f.split() for f in args_of("FROM")]
    assert froms[0][0] in ("${BASE_IMAGE}", "$BASE_IMAGE"), froms[0]
    named = {f[2] for f in froms if len(f) == 3 and f[1].upper() == "AS"}
    assert all(f[0] in named for f in froms[1:]), froms
    assert len(froms[-1]) == 1, "the image is the last, unnamed stage"


def test_openmp_runtime_is_installed_for_pinocchio() -> None:
    # Pinocchio's wheels link libgomp.so.1, which slim Debian images do not carry.
    apt = [r for r in args_of("RUN") if "apt-get install" in r]
    assert apt and "libgomp1" in apt[0] and "--no-install-recommends" in apt[0]
    assert "rm -rf /var/lib/apt/lists" in apt[0]


def test_runs_as_non_root_user() -> None:
    users = args_of("USER")
    assert users, "no USER instruction: the container would run as root"
    assert users[-1].split(":")[0] not in ("root", "0")


def test_data_volume_and_store_location() -> None:
    assert any("/data" in v for v in args_of("VOLUME"))
    env = " ".join(args_of("ENV"))
    assert "UR5_DATA_DIR=/data" in env


def test_both_ports_exposed_and_bound_to_all_interfaces() -> None:
    exposed = " ".join(args_of("EXPOSE")).split()
    assert "8000" in exposed and "8080" in exposed
    env = " ".join(args_of("ENV"))
    assert "UR5_HOST=0.0.0.0" in env
    assert "UR5_PORT=8000" in env and "UR5_SCENE_PORT=8080" in env


def test_healthcheck_hits_api_health() -> None:
    (hc,) = args_of("HEALTHCHECK")
    assert "/api/health" in hc


def test_command_is_ur5_serve() -> None:
    (cmd,) = args_of("CMD")
    assert cmd.replace('"', "").strip("[] ").replace(",", "").split() == ["ur5", "serve"]


def test_dependencies_are_installed_before_the_source_is_copied() -> None:
    steps = instructions()
    first_dep_install = next(
        i for i, (w, r) in enumerate(steps) if w == "RUN" and "requirements.txt" in r
    )
    first_source_copy = next(
        i for i, (w, r) in enumerate(steps) if w == "COPY" and ("ur5core" in r or "app " in r)
    )
    assert first_dep_install < first_source_copy


def test_pinned_requirements_cover_every_runtime_dependency() -> None:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    pinned = {}
    for line in (ROOT / "docker" / "requirements.txt").read_text().splitlines():
        if line and not line.startswith("#"):
            name, _, version = line.partition("==")
            pinned[re.sub(r"[-_.]+", "-", name.lower())] = version
    for dep in project["dependencies"]:
        name = re.sub(r"[-_.]+", "-", re.split(r"[\[<>=!~ ]", dep, maxsplit=1)[0].lower())
        assert name in pinned, f"{dep} is not pinned in docker/requirements.txt"


@pytest.mark.parametrize("entry", [".venv", "**/__pycache__", ".pytest_cache", "test-output"])
def test_dockerignore_keeps_local_state_out(entry: str) -> None:
    entries = (ROOT / ".dockerignore").read_text().split()
    assert entry in entries


def pip_install_steps(runs: list[str] | None = None) -> list[list[str]]:
    """The image's `python -m pip install ...` commands (of ``runs``), as argument lists."""
    steps = []
    for run in args_of("RUN") if runs is None else runs:
        for part in run.split("&&"):
            words = shlex.split(part)
            if words[:4] == ["python", "-m", "pip", "install"]:
                steps.append(words)
    return steps


def test_dockerfile_has_dependency_and_project_install_steps() -> None:
    steps = pip_install_steps()
    assert len(steps) == 2
    assert "-r" in steps[0] and "--no-deps" in steps[1]


def test_the_image_has_the_guide_built_in_its_own_stage() -> None:
    steps = instructions()
    guide = next(i for i, (w, r) in enumerate(steps) if w == "FROM" and r.endswith("AS guide"))
    last = max(i for i, (w, _) in enumerate(steps) if w == "FROM")
    stage = steps[guide:last]
    assert any(w == "RUN" and "mkdocs build --strict" in r for w, r in stage)
    # The docs extra, held to the image's pinned versions, in that stage only.
    (docs_install,) = pip_install_steps([r for w, r in stage if w == "RUN"])
    assert "-c" in docs_install and any(w.endswith("[docs]") for w in docs_install)
    assert any(w == "ENV" and "UR5_DOCS_EXECUTE=false" in r for w, r in stage)
    assert ("COPY", "--from=guide /src/site /app/site") in steps[last:]
    assert "UR5_GUIDE_DIR=/app/site" in " ".join(args_of("ENV"))
    assert "docs" not in (ROOT / ".dockerignore").read_text().split()
