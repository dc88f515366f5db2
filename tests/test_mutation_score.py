"""tools/mutation_score.py: the score `make mutation` prints, on hand-counted mutmut results."""

from __future__ import annotations

import json
import math
from collections import Counter
from pathlib import Path

import pytest

from tests.tool_loader import load_tool, run_tool

mutation_score = load_tool("mutation_score")

RESULTS = """\
    ur5core.metrics.x_rms__mutmut_1: killed
    ur5core.metrics.x_rms__mutmut_2: timeout
    ur5core.metrics.x_rms__mutmut_3: survived
    ur5core.metrics.x_rms__mutmut_4: no tests
    ur5core.simulation.integrator.x_step__mutmut_1: killed
    ur5core.simulation.integrator.x\u01c1Stepper\u01c1run__mutmut_1: not checked
    ur5core.collision.x_distance__mutmut_1: survived
"""


def test_module_of_reads_functions_and_methods() -> None:
    assert mutation_score.module_of("ur5core.metrics.x_rms__mutmut_3") == "ur5core.metrics"
    method = "ur5core.simulation.integrator.x\u01c1Stepper\u01c1run__mutmut_1"
    assert mutation_score.module_of(method) == "ur5core.simulation.integrator"
    with pytest.raises(ValueError, match="not a mutmut mutant name"):
        mutation_score.module_of("ur5core.metrics")


def test_timeouts_count_as_killed_and_no_tests_as_survived() -> None:
    counts = Counter({"killed": 3, "timeout": 1, "survived": 2, "no tests": 2, "not checked": 5})
    assert mutation_score.score(counts) == (4, 4, 0.5)
    assert math.isnan(mutation_score.score(Counter({"not checked": 1}))[2])


def test_the_script_keeps_the_scope_and_lists_the_survivors(tmp_path: Path) -> None:
    meta = tmp_path / "mutants" / "ur5core" / "metrics.py.meta"
    meta.parent.mkdir(parents=True)
    times = {"ur5core.metrics.x_rms__mutmut_1": 1.25, "ur5core.metrics.x_rms__mutmut_3": 2.5}
    meta.write_text(json.dumps({"durations_by_key": times}))
    run = run_tool(
        "mutation_score", "ur5core/metrics.py", "ur5core/simulation/", cwd=tmp_path, stdin=RESULTS
    )
    rows = {line.split()[0]: line.split()[1:] for line in run.stdout.splitlines() if line}
    # metrics: killed 1 + timeout 1 = 2, survived 1 + no tests 1 = 2 -> 50 %.
    assert rows["ur5core.metrics"] == ["2", "2", "0", "50.0%", "4s"]  # 3.75 s
    assert rows["ur5core.simulation.integrator"] == ["1", "0", "1", "100.0%", "0s"]
    assert rows["total"] == ["3", "2", "1", "60.0%", "4s"]
    assert "ur5core.metrics.x_rms__mutmut_3: survived" in run.stdout
    assert "ur5core.metrics.x_rms__mutmut_4: no tests" in run.stdout
    assert "collision" not in run.stdout  # outside the scope given


def test_no_mutant_in_scope_is_an_error(tmp_path: Path) -> None:
    run = run_tool("mutation_score", "ur5core/ik.py", cwd=tmp_path, stdin=RESULTS, check=False)
    assert run.returncode == 1 and "no mutants in scope" in run.stderr
