"""tools/mutation_sample.py: the seeded stratified sample and its estimate, against scipy's
Wilson interval and hand-worked examples."""

from __future__ import annotations

import json
import math
import random
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from tests.tool_loader import load_tool, run_tool

mutation_sample = load_tool("mutation_sample")
Area = mutation_sample.AreaEstimate


def _names(module: str, count: int) -> list[str]:
    return [f"{module}.x_f__mutmut_{i}" for i in range(1, count + 1)]


# 1000 kinematics, 100 controllers, 10 studies mutants.
NAMES = _names("ur5core.ik", 600) + _names("ur5core.kinematics", 400)
NAMES += _names("ur5core.controllers.base", 100) + _names("ur5core.studies.spec", 10)


@pytest.mark.parametrize(
    ("module", "area"),
    [
        ("ur5core.ik_kernels", "kinematics/IK"),
        ("ur5core.controllers.base", "controllers"),
        ("ur5core.controllers", "controllers"),
        ("ur5core._collision_check", "collision/clearance"),
        ("ur5core.clearance", "collision/clearance"),
        ("ur5core.trajectory.joint", "simulation"),
        ("ur5core.identification.estimate", "identification"),
        ("ur5core.metrics", "other"),
        ("ur5core.iks", "other"),  # a prefix of a name is not its module
    ],
)
def test_each_module_has_its_area(module: str, area: str) -> None:
    assert mutation_sample.area_of(module) == area


def test_a_module_outside_the_package_is_refused() -> None:
    with pytest.raises(ValueError, match="not a module of ur5core"):
        mutation_sample.area_of("app.main")


def test_the_sample_is_proportional_with_a_floor_per_area() -> None:
    # 100 drawn of 1110: kinematics 100 * 1000 / 1110 = 90.09 -> 90; controllers 9.0 -> the
    # floor 20; studies has only 10.
    sample = mutation_sample.draw(NAMES, sample=100, seed=3, minimum=20)
    by_area = Counter(mutation_sample.area_of(mutation_sample.module_of(n)) for n in sample)
    assert by_area == {"kinematics/IK": 90, "controllers": 20, "studies": 10}
    assert len(set(sample)) == len(sample) and set(sample) <= set(NAMES)


def test_the_sample_is_reproducible_from_its_seed() -> None:
    first = mutation_sample.draw(NAMES, sample=100, seed=3)
    shuffled = NAMES[:]
    random.Random(0).shuffle(shuffled)
    assert mutation_sample.draw(shuffled, sample=100, seed=3) == first
    assert mutation_sample.draw(NAMES, sample=100, seed=4) != first


def test_bad_sample_sizes_are_refused() -> None:
    with pytest.raises(ValueError, match="sample must be >= 1"):
        mutation_sample.allocate({"other": 5}, sample=0, minimum=1)
    with pytest.raises(ValueError, match="no mutants to sample"):
        mutation_sample.allocate({}, sample=10, minimum=1)


@pytest.mark.parametrize(("killed", "n"), [(45, 50), (0, 20), (20, 20), (7, 31), (280, 316)])
def test_the_wilson_interval_is_scipys(killed: int, n: int) -> None:
    expected = stats.binomtest(killed, n).proportion_ci(0.95, method="wilson")
    low, high = mutation_sample.wilson(killed, n)
    assert (low, high) == pytest.approx((expected.low, expected.high), abs=1e-12)


def test_one_large_area_gives_the_plain_wilson_interval() -> None:
    # A population much larger than the sample: no finite-population correction to speak of.
    p, low, high = mutation_sample.stratified_interval([Area("other", 10**12, 45, 5)])
    expected = stats.binomtest(45, 50).proportion_ci(0.95, method="wilson")
    assert p == 0.9
    assert (low, high) == pytest.approx((expected.low, expected.high), abs=1e-9)


def test_the_estimate_weights_each_area_by_its_mutant_count() -> None:
    # By hand: weights 0.9 and 0.1, scores 0.9 and 0.5: 0.81 + 0.05 = 0.86.
    areas = [Area("kinematics/IK", 900, 45, 5), Area("controllers", 100, 10, 10)]
    p, low, high = mutation_sample.stratified_interval(areas)
    assert p == pytest.approx(0.86, abs=1e-15)
    # The variance of a stratified mean with each stratum's finite-population correction
    # (Cochran, Sampling Techniques, 5.6), then Wilson at the effective size p (1 - p) / var.
    var = 0.9**2 * 0.09 / 50 * (850 / 899) + 0.1**2 * 0.25 / 20 * (80 / 99)
    n_eff = 0.86 * 0.14 / var
    # Wilson's bounds are the roots pi of (0.86 - pi)^2 = z^2 pi (1 - pi) / n_eff.
    z2 = stats.norm.ppf(0.975) ** 2 / n_eff
    roots = np.sort(np.roots([1 + z2, -(2 * 0.86 + z2), 0.86**2]))
    assert (low, high) == pytest.approx(tuple(roots), abs=1e-12)
    assert low < 0.86 < high


def test_a_fully_enumerated_population_is_known_exactly() -> None:
    assert mutation_sample.stratified_interval([Area("other", 20, 15, 5)]) == (0.75, 0.75, 0.75)


def test_an_area_without_judged_mutants_is_left_out() -> None:
    areas = [Area("other", 100, 8, 2), Area("studies", 1000, 0, 0)]
    assert mutation_sample.stratified_interval(areas)[0] == pytest.approx(0.8)
    assert all(math.isnan(x) for x in mutation_sample.stratified_interval([Area("other", 5, 0, 0)]))


def test_the_report_counts_the_sample_per_area(tmp_path: Path) -> None:
    names = _names("ur5core.ik", 8) + _names("ur5core.studies.spec", 2)
    names += _names("ur5core.reproduce.document", 2)
    meta = tmp_path / "mutants" / "ur5core" / "ik.py.meta"
    meta.parent.mkdir(parents=True)
    meta.write_text(json.dumps({"exit_code_by_key": dict.fromkeys(names)}))
    sample = tmp_path / "sample.txt"
    sample.write_text("\n".join(names[:4] + names[8:]))
    statuses = ["killed", "timeout", "survived", "not checked", "no tests", "killed"]
    statuses += ["no tests", "killed"]
    results = "".join(
        f"    {n}: {s}\n" for n, s in zip(names[:4] + names[8:], statuses, strict=True)
    )
    run = run_tool("mutation_sample", "report", str(sample), cwd=tmp_path, stdin=results)
    rows = {line[:28].strip(): line[28:].split() for line in run.stdout.splitlines() if line}
    # ik: 8 mutants, 3 judged (killed + timeout, survived); the unchecked one left out.
    assert rows["kinematics/IK"][:6] == ["8", "3", "2", "1", "0", "66.7%"]
    assert rows["studies"][:6] == ["2", "2", "1", "1", "1", "50.0%"]
    assert rows["reproduce"][:6] == ["2", "2", "1", "1", "1", "50.0%"]
    assert "(not judged by its tests)" in run.stdout and "judged by the fast tests" in run.stdout
    assert rows["overall, judged areas"][:3] == ["8", "3", "66.7%"]
    assert "ur5core.ik.x_f__mutmut_3: survived" in run.stdout
    assert "1 mutants of the sample not checked" in run.stdout
    own = run_tool(
        "mutation_sample", "report", "--own-tests", str(sample), cwd=tmp_path, stdin=results
    )
    # After `rejudge` the studies and reproduce/ are judged by their own tests: in the judged
    # estimate.
    assert "not judged" not in own.stdout and "each area's own tests" in own.stdout
    own_rows = {line[:28].strip(): line[28:].split() for line in own.stdout.splitlines() if line}
    # judged: 3 of ik, 2 of studies, 2 of reproduce
    assert own_rows["overall, judged areas"][:2] == ["12", "7"]


def test_draw_without_mutants_is_an_error(tmp_path: Path) -> None:
    run = run_tool("mutation_sample", "draw", cwd=tmp_path, check=False)
    assert run.returncode == 1 and "run `generate` first" in run.stderr


KILLER = """\
import os


def test_the_spec():
    assert os.environ["MUTANT_UNDER_TEST"] != "ur5core.studies.spec.x_f__mutmut_1"
"""


def test_rejudge_runs_the_areas_own_tests_on_their_survivors(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "test_own.py").write_text(KILLER)
    monkeypatch.setattr(mutation_sample, "OWN_TESTS", {"studies": ("test_own.py",)})
    studies = _names("ur5core.studies.spec", 3)
    results = {studies[0]: "no tests", studies[1]: "survived", studies[2]: "killed"}
    results["ur5core.ik.x_f__mutmut_1"] = "survived"  # not an area of OWN_TESTS: kept
    updated = mutation_sample.rejudge(results, [*studies, "ur5core.ik.x_f__mutmut_1"], tmp_path)
    assert updated == {**results, studies[0]: "killed"}


def test_rejudge_refuses_when_the_clean_run_fails(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "test_own.py").write_text("def test_broken():\n    assert False\n")
    monkeypatch.setattr(mutation_sample, "OWN_TESTS", {"studies": ("test_own.py",)})
    name = "ur5core.studies.spec.x_f__mutmut_1"
    with pytest.raises(RuntimeError, match="clean run of test_own.py fails"):
        mutation_sample.rejudge({name: "survived"}, [name], tmp_path)
    monkeypatch.setattr(mutation_sample, "OWN_TESTS", {"studies": ("test_gone.py",)})
    with pytest.raises(FileNotFoundError, match="test_gone.py"):
        mutation_sample.rejudge({name: "survived"}, [name], tmp_path)


def test_own_tests_are_the_files_the_fast_judges_leave_out() -> None:
    """`rejudge` runs OWN_TESTS on the survivors of their areas: they must be exactly the files
    that [tool.mutmut] leaves out of the fast judges (pyproject.toml), or an area's mutants
    would stay "survived" unjudged, or be judged twice."""
    import tomllib

    root = Path(__file__).resolve().parents[1]
    args = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["mutmut"]
    ignored = {a.split("=", 1)[1] for a in args["pytest_add_cli_args"] if a.startswith("--ignore=")}
    own = {f for files in mutation_sample.OWN_TESTS.values() for f in files}
    assert own == ignored
