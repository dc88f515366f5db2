"""The README's two commands from a user's point of view, on a copy of the Makefile.

The tools the Makefile calls (.venv/bin/python, ur5, ruff, mypy, hadolint, and ``id``) are
stand-ins that log their arguments, so the Makefile's own logic is what is tested: when it
installs, what it runs, what it exits with, and what it says when something is missing.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

LOGGING_TOOL = """#!/bin/sh
echo "$(basename "$0") $*" >> "{log}"
case "$*" in *pytest*) exit "${{FAKE_PYTEST_RC:-0}}";; esac
exit 0
"""
# mkdocs writes site/index.html, or fails with FAKE_MKDOCS_RC.
MKDOCS_TOOL = """#!/bin/sh
echo "$(basename "$0") $*" >> "{log}"
[ "${{FAKE_MKDOCS_RC:-0}}" = 0 ] || exit "$FAKE_MKDOCS_RC"
mkdir -p site && echo built > site/index.html
"""


@pytest.fixture
def project(tmp_path: Path) -> Path:
    """A project directory with the Makefile, pyproject.toml and a stand-in .venv."""
    for name in ("Makefile", "pyproject.toml"):
        shutil.copy(ROOT / name, tmp_path / name)
    (tmp_path / "Dockerfile").write_text("FROM scratch\n")
    bin_dir = tmp_path / ".venv" / "bin"
    bin_dir.mkdir(parents=True)
    for tool in ("python", "ur5", "ruff", "mypy", "hadolint", "node", "mutmut"):
        path = bin_dir / tool
        path.write_text(LOGGING_TOOL.format(log=tmp_path / "calls.log"))
        path.chmod(0o755)
    (bin_dir / "mkdocs").write_text(MKDOCS_TOOL.format(log=tmp_path / "calls.log"))
    (bin_dir / "mkdocs").chmod(0o755)
    # A non-root user whatever runs the tests (the root branch would call apt-get).
    fake = tmp_path / "fakebin"
    fake.mkdir()
    (fake / "id").write_text("#!/bin/sh\necho 1000\n")
    (fake / "id").chmod(0o755)
    return tmp_path


def make(project: Path, *args: str, **env: str) -> subprocess.CompletedProcess[str]:
    environ = {
        **os.environ,
        "PATH": f"{project / 'fakebin'}:{os.environ['PATH']}",
        "CHROMIUM": "/bin/sh",  # present: the tests below say when they want it missing
        "NGINX": "/bin/sh",
        "NODE": str(project / ".venv" / "bin" / "node"),
        **env,
    }
    environ.pop("MAKEFLAGS", None)
    return subprocess.run(
        ["make", "--no-print-directory", *args],
        cwd=project,
        env=environ,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )


def calls(project: Path) -> list[str]:
    log = project / "calls.log"
    lines = log.read_text().splitlines() if log.exists() else []
    log.unlink(missing_ok=True)
    return lines


def installs(lines: list[str]) -> list[str]:
    return [line for line in lines if "pip install" in line]


def test_run_installs_once_and_again_after_pyproject_changes(project: Path) -> None:
    (project / "site").mkdir()
    (project / "site" / "index.html").write_text("built")  # the guide is there: not rebuilt
    assert make(project, "run").returncode == 0
    first = calls(project)
    assert installs(first) == ["python -m pip install --quiet -e ."] and "ur5 serve" in first
    assert make(project, "run").returncode == 0
    second = calls(project)
    assert installs(second) == [] and second == ["ur5 serve"]
    time.sleep(1.1)  # mtime resolution of some file systems
    (project / "pyproject.toml").touch()
    assert make(project, "run").returncode == 0
    assert installs(calls(project)) == ["python -m pip install --quiet -e ."]


def test_run_builds_the_missing_guide_once_and_serves_when_it_cannot(project: Path) -> None:
    assert make(project, "run").returncode == 0
    lines = calls(project)
    assert installs(lines) == [
        "python -m pip install --quiet -e .",
        "python -m pip install --quiet -e .[docs]",
    ]
    assert lines[-2:] == ["mkdocs build --strict", "ur5 serve"]
    assert make(project, "run").returncode == 0
    assert calls(project) == ["ur5 serve"]  # built: not again
    (project / "site" / "index.html").unlink()
    result = make(project, "run", FAKE_MKDOCS_RC="1")
    assert result.returncode == 0, result.stdout + result.stderr
    assert calls(project) == ["mkdocs build --strict", "ur5 serve"]
    assert "/guide/ says how to build it" in result.stdout


def test_docs_builds_strict_and_installs_its_extra_once(project: Path) -> None:
    assert make(project, "docs").returncode == 0
    assert calls(project) == [
        "python -m pip install --quiet -e .[docs]",
        "mkdocs build --strict",
    ]
    failing = make(project, "docs", FAKE_MKDOCS_RC="1")
    assert failing.returncode != 0
    assert calls(project) == ["mkdocs build --strict"]


def test_test_runs_lint_then_pytest_and_fails_with_a_failing_test(project: Path) -> None:
    passing = make(project, "test")
    assert passing.returncode == 0, passing.stderr
    lines = calls(project)
    assert installs(lines) == ["python -m pip install --quiet -e .[test,docs]"]
    assert lines[1:] == [
        "ruff check .",
        "ruff format --check .",
        "mypy ",
        "hadolint Dockerfile",
        "node --test tests/js/*.test.mjs",
        "python -m pytest",
    ]
    failing = make(project, "test", FAKE_PYTEST_RC="1")
    assert failing.returncode != 0
    assert installs(calls(project)) == []  # the test extras were already installed


@pytest.mark.parametrize(
    ("variable", "words"),
    [
        ("CHROMIUM", ["chromium", "apt-get install"]),
        ("NGINX", ["nginx", "apt-get install"]),
        ("NODE", ["nodejs", "apt-get install"]),
    ],
)
def test_missing_browser_proxy_or_node_without_root_says_how_to_get_it(
    project: Path, variable: str, words: list[str]
) -> None:
    result = make(project, "test", **{variable: str(project / "missing")})
    assert result.returncode != 0
    assert all(w in result.stdout for w in words), result.stdout
    assert "python -m pytest" not in calls(project)


def test_a_failed_venv_is_removed_so_the_next_run_shows_the_cause(project: Path) -> None:
    shutil.rmtree(project / ".venv")
    # Like Debian's python3 without python3-venv: it creates the interpreter, then fails.
    broken = project / "fakebin" / "python3-broken"
    broken.write_text(
        "#!/bin/sh\nmkdir -p .venv/bin && cp /bin/true .venv/bin/python\n"
        "echo 'ensurepip is not available' >&2\nexit 1\n"
    )
    broken.chmod(0o755)
    for _ in range(2):
        result = make(project, "run", PYTHON=str(broken))
        assert result.returncode != 0 and "ensurepip is not available" in result.stderr
        assert not (project / ".venv").exists()


def test_test_fast_lints_and_skips_browser_deploy_and_slow_tests(project: Path) -> None:
    # The quick loop needs neither chromium nor nginx.
    missing = str(project / "missing")
    result = make(project, "test-fast", CHROMIUM=missing, NGINX=missing)
    assert result.returncode == 0, result.stdout + result.stderr
    lines = calls(project)
    assert lines[1:6] == [
        "ruff check .",
        "ruff format --check .",
        "mypy ",
        "hadolint Dockerfile",
        "node --test tests/js/*.test.mjs",
    ]
    (pytest_call,) = [line for line in lines if "pytest" in line]
    for excluded in ("--ignore=tests/e2e", "--ignore=tests/deploy", "not e2e and not slow"):
        assert excluded in pytest_call


def test_mutation_installs_its_extra_and_runs_mutmut_on_the_chosen_modules(project: Path) -> None:
    result = make(project, "mutation", MUTATE="ur5core/metrics.py ur5core/simulation/")
    assert result.returncode == 0, result.stdout + result.stderr
    lines = calls(project)
    assert installs(lines) == ["python -m pip install --quiet -e .[test,docs,mutation]"]
    assert lines[1] == "mutmut run --max-children 1 ur5core.metrics.* ur5core.simulation.*"
    # The two ends of a pipe: they log in either order.
    assert sorted(lines[2:]) == [
        "mutmut results --all true",
        "python tools/mutation_score.py ur5core/metrics.py ur5core/simulation/",
    ]
    # Not part of `make test`, and the extra is installed once.
    assert make(project, "mutation", MUTATE="ur5core/ik.py").returncode == 0
    assert installs(calls(project)) == []
    assert make(project, "test").returncode == 0
    assert not any("mutmut" in line for line in calls(project))


def test_mutation_sample_runs_mutmut_on_exactly_the_drawn_names(project: Path) -> None:
    # A python stand-in whose `draw` prints two names, as the tool does one per line.
    python = project / ".venv" / "bin" / "python"
    names = "ur5core.ik.x_a__mutmut_1\\nur5core.ik.x_b__mutmut_2\\n"
    drawing = f'case "$*" in *" draw "*) printf "{names}";; esac\n'
    python.write_text(python.read_text().replace("exit 0\n", drawing + "exit 0\n"))
    result = make(project, "mutation-sample", SAMPLE="40", SEED="7")
    assert result.returncode == 0, result.stdout + result.stderr
    lines = calls(project)
    assert installs(lines) == ["python -m pip install --quiet -e .[test,docs,mutation]"]
    assert lines[1:4] == [
        "python tools/mutation_sample.py generate --children 1",
        "python tools/mutation_sample.py draw --sample 40 --seed 7",
        "mutmut run --max-children 1 ur5core.ik.x_a__mutmut_1 ur5core.ik.x_b__mutmut_2",
    ]
    # The ends of the two pipes: they log in either order within each.
    assert sorted(lines[4:6]) == [
        "mutmut results --all true",
        "python tools/mutation_sample.py report mutants/sample.txt",
    ]
    assert sorted(lines[6:]) == [
        "mutmut results --all true",
        "python tools/mutation_sample.py rejudge mutants/sample.txt",
        "python tools/mutation_sample.py report --own-tests mutants/sample.txt",
    ]


def test_mutation_sample_stops_before_mutmut_when_nothing_is_drawn(project: Path) -> None:
    result = make(project, "mutation-sample")  # the plain stand-in draws nothing
    assert result.returncode != 0
    assert not any(line.startswith("mutmut") for line in calls(project))
