"""A seeded, stratified random sample of the mutants of ``ur5core/``, and its score estimate.

A full mutmut run of the package takes many hours here; a sample of a few hundred mutants,
drawn per area (kinematics, dynamics, controllers, ...) in proportion to the area's size but
at least ``--minimum`` each, estimates the whole package's score with a confidence interval.

    python tools/mutation_sample.py generate            # mutmut's mutants, without a run
    python tools/mutation_sample.py draw --sample 300 --seed 1 > sample.txt
    mutmut run $(cat sample.txt)
    mutmut results --all true | python tools/mutation_sample.py report sample.txt
    mutmut results --all true | python tools/mutation_sample.py rejudge sample.txt \\
        | python tools/mutation_sample.py report --own-tests sample.txt

``draw`` reads every mutant name from mutmut's ``mutants/**/*.meta`` files. ``report`` prints
per area and overall the killed and survived mutants of the sample, the score, its 95 %
Wilson interval, the overall score weighted by each area's mutant count, and the survivors.
Statuses count as in ``tools/mutation_score.py`` (a timeout is killed, "no tests" survived).

The judges are ``[tool.mutmut]``'s fast tests, which leave out the closed-loop test files;
the areas whose own tests are those files (``OWN_TESTS``) would then "survive" by default.
``rejudge`` runs each of their surviving mutants of the sample again under those files, a
fresh ``pytest`` process per mutant with ``MUTANT_UNDER_TEST`` set, as mutmut's runner does.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import subprocess
import sys
from collections import defaultdict
from pathlib import Path
from typing import NamedTuple

sys.path.insert(0, str(Path(__file__).resolve().parent))
from mutation_score import KILLED, SURVIVED, module_of, parse  # noqa: E402

__all__ = [
    "AREAS",
    "AreaEstimate",
    "allocate",
    "area_of",
    "draw",
    "estimate",
    "main",
    "stratified_interval",
    "wilson",
]

# Area -> the modules (dotted prefixes) it holds; the first match wins, the last is the rest.
AREAS: dict[str, tuple[str, ...]] = {
    "kinematics/IK": (
        "ur5core.kinematics",
        "ur5core.transforms",
        "ur5core.ik",
        "ur5core.ik_kernels",
        "ur5core.branches",
        "ur5core.singularity",
    ),
    "dynamics/params/regressor": (
        "ur5core.dynamics",
        "ur5core.params",
        "ur5core.regressor",
        "ur5core.batch_rnea",
    ),
    "controllers": ("ur5core.controllers",),
    "simulation": ("ur5core.simulation", "ur5core.trajectory"),
    "collision/clearance": (
        "ur5core.collision",
        "ur5core.clearance",
        "ur5core._collision_bounds",
        "ur5core._collision_check",
    ),
    "analysis": ("ur5core.analysis",),
    "identification": ("ur5core.identification",),
    "studies": ("ur5core.studies",),
    "reproduce": ("ur5core.reproduce",),
    "other": ("ur5core",),
}
# Areas whose own tests are only the closed-loop files that [tool.mutmut] leaves out
# (docs/testing.md): their score is reported, but kept out of the judged estimate.
NOT_JUDGED = frozenset({"studies", "reproduce"})
# Area -> its own tests among the files [tool.mutmut] leaves out; `rejudge` runs them on the
# area's survivors.
OWN_TESTS: dict[str, tuple[str, ...]] = {
    "simulation": ("tests/ur5core/test_simulation.py", "tests/ur5core/test_trajectory.py"),
    "analysis": ("tests/ur5core/test_analysis.py",),
    "identification": ("tests/ur5core/test_identification.py",),
    "studies": ("tests/ur5core/test_studies.py",),
    "reproduce": (
        "tests/ur5core/test_reproduce.py",
        "tests/ur5core/test_reproduce_sections.py",
    ),
}
Z95 = 1.959963984540054  # the standard normal's 97.5 % quantile


class AreaEstimate(NamedTuple):
    """One area's sample: ``population`` mutants in all, ``killed`` + ``survived`` judged,
    ``no_tests`` of the survivors reached by no judging test."""

    area: str
    population: int
    killed: int
    survived: int
    no_tests: int = 0


def area_of(module: str) -> str:
    """The area of a dotted module name (``ur5core.controllers.base`` -> ``controllers``)."""
    for area, prefixes in AREAS.items():
        if any(module == p or module.startswith(p + ".") for p in prefixes):
            return area
    raise ValueError(f"{module!r} is not a module of ur5core; areas: {list(AREAS)}")


def allocate(sizes: dict[str, int], sample: int, minimum: int) -> dict[str, int]:
    """Per-area sample sizes: ``sample`` split in proportion to ``sizes``, at least ``minimum``
    (or the whole area when smaller); the total can exceed ``sample`` by the floors."""
    if sample < 1 or minimum < 0:
        raise ValueError(f"sample must be >= 1 and minimum >= 0, got {sample} and {minimum}")
    total = sum(sizes.values())
    if total == 0:
        raise ValueError("no mutants to sample: generate them first (`generate`)")
    return {a: min(n, max(minimum, round(sample * n / total))) for a, n in sizes.items()}


def draw(names: list[str], sample: int, seed: int, minimum: int = 20) -> list[str]:
    """A seeded stratified sample of mutant names, sorted; the same names and arguments give
    the same sample whatever the order of ``names``."""
    by_area: dict[str, list[str]] = defaultdict(list)
    for name in sorted(set(names)):
        by_area[area_of(module_of(name))].append(name)
    counts = allocate({a: len(v) for a, v in by_area.items()}, sample, minimum)
    rng = random.Random(seed)
    chosen: list[str] = []
    for area in sorted(by_area):  # a fixed order, so that the generator's draws are reproducible
        chosen += rng.sample(by_area[area], counts[area])
    return sorted(chosen)


def wilson(killed: float, n: float, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a proportion ``killed / n`` (``n`` may be an effective,
    non-integer size); (nan, nan) without a sample."""
    if n <= 0:
        return math.nan, math.nan
    p = killed / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def stratified_interval(areas: list[AreaEstimate], z: float = Z95) -> tuple[float, float, float]:
    """(estimate, low, high) of the whole population's score from a stratified sample.

    The estimate weights each area's score by its share of the mutants; the interval is
    Wilson's with the effective sample size ``p (1 - p) / var`` of that estimate (its
    variance with the finite-population correction of each area), the usual way to carry
    Wilson's interval to a stratified sample. With no variance (every area at 0 or 1) the
    effective size is the number judged, unless every mutant was judged.
    """
    judged = [a for a in areas if a.killed + a.survived > 0]
    if not judged:
        return math.nan, math.nan, math.nan
    total = sum(a.population for a in judged)
    p = 0.0
    var = 0.0
    for a in judged:
        n = a.killed + a.survived
        weight = a.population / total
        pa = a.killed / n
        p += weight * pa
        fpc = (a.population - n) / (a.population - 1) if a.population > 1 else 0.0
        var += weight**2 * pa * (1 - pa) / n * fpc
    n_judged = sum(a.killed + a.survived for a in judged)
    if var == 0 and all(a.killed + a.survived == a.population for a in judged):
        return p, p, p  # every mutant judged: the score is known
    n_eff = p * (1 - p) / var if var > 0 else n_judged
    low, high = wilson(p * n_eff, n_eff, z)
    return p, low, high


def estimate(
    results: dict[str, str], sample: list[str], population: dict[str, int]
) -> list[AreaEstimate]:
    """Per area, the sample's killed and survived counts from mutmut's statuses."""
    killed: dict[str, int] = defaultdict(int)
    survived: dict[str, int] = defaultdict(int)
    no_tests: dict[str, int] = defaultdict(int)
    for name in sample:
        status = results.get(name)
        area = area_of(module_of(name))
        if status in KILLED:
            killed[area] += 1
        elif status in SURVIVED:
            survived[area] += 1
            no_tests[area] += status == "no tests"
    return [
        AreaEstimate(a, population[a], killed[a], survived[a], no_tests[a])
        for a in AREAS
        if a in population
    ]


def all_mutants(mutants_dir: Path) -> list[str]:
    """Every mutant name that mutmut generated, from its ``*.meta`` files."""
    names: list[str] = []
    for meta in sorted(mutants_dir.rglob("*.meta")):
        names += json.loads(meta.read_text()).get("exit_code_by_key", {})
    return names


def population_by_area(names: list[str]) -> dict[str, int]:
    sizes: dict[str, int] = defaultdict(int)
    for name in names:
        sizes[area_of(module_of(name))] += 1
    return dict(sizes)


def generate(children: int) -> None:
    """Generate mutmut's mutants of the configured sources, without running any: the first
    step of ``mutmut run`` (mutmut 3 has no command for it), as ``mutmut.__main__._run`` of
    mutmut 3.10 begins (its private modules: the ``mutation`` extra pins 3.10). Files already
    mutated are kept."""
    from mutmut.__main__ import create_mutants, store_lines_covered_by_tests
    from mutmut.configuration import config, get_mutants_dir
    from mutmut.mutation.trampoline import set_mutant_under_test
    from mutmut.utils.file_utils import copy_also_copy_files, copy_src_dir, setup_source_paths

    set_mutant_under_test("mutant_generation")
    config()
    os.makedirs(get_mutants_dir(), exist_ok=True)
    copy_src_dir()
    copy_also_copy_files()
    setup_source_paths()
    store_lines_covered_by_tests()
    stats = create_mutants(children)
    sys.stderr.write(f"{stats.mutated} files mutated, {stats.unmodified} unchanged\n")


def _pytest(files: tuple[str, ...], mutant: str, mutants_dir: Path) -> int:
    """The exit code of the fast tests of ``files`` run on ``mutant`` ("": none), in a fresh
    process in mutmut's folder, where ``ur5core`` is the mutated copy."""
    command = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider"]
    command += ["-m", "not slow and not e2e", *files]
    env = {**os.environ, "MUTANT_UNDER_TEST": mutant}
    return subprocess.run(
        command, cwd=mutants_dir, env=env, capture_output=True, check=False
    ).returncode


def rejudge(results: dict[str, str], sample: list[str], mutants_dir: Path) -> dict[str, str]:
    """The results with each survivor of the sample in an area of ``OWN_TESTS`` judged again
    by those tests: killed when they fail (as mutmut counts a non-zero exit), else kept."""
    updated = dict(results)
    for area, files in OWN_TESTS.items():
        missing = [f for f in files if not (mutants_dir / f).exists()]
        if missing:
            raise FileNotFoundError(f"{missing} not in {mutants_dir}/: run `mutmut run` first")
        todo = [n for n in sample if results.get(n) in SURVIVED and area_of(module_of(n)) == area]
        if not todo:
            continue
        if _pytest(files, "", mutants_dir) != 0:
            raise RuntimeError(f"the clean run of {' '.join(files)} fails: cannot judge {area}")
        for name in todo:
            if _pytest(files, name, mutants_dir) != 0:
                updated[name] = "killed"
    return updated


def _report(rows: list[AreaEstimate], survivors: list[str], own_tests: bool) -> list[str]:
    judges = (
        "the fast tests and each area's own tests (`rejudge`)" if own_tests else "the fast tests"
    )
    # after `rejudge` every area is judged by its own tests (test_reproduce_sections.py checks
    # the report's sections)
    not_judged: frozenset[str] = frozenset() if own_tests else NOT_JUDGED
    out = [f"judged by {judges}"]
    head = f"{'area':28} {'mutants':>8} {'sample':>7} {'killed':>7} {'survived':>9} {'no tests':>9}"
    out.append(f"{head} {'score':>7}  95 % Wilson")
    for r in rows:
        n = r.killed + r.survived
        ratio = r.killed / n if n else math.nan
        low, high = wilson(r.killed, n)
        mark = "  (not judged by its tests)" if r.area in not_judged else ""
        line = f"{r.area:28} {r.population:8d} {n:7d} {r.killed:7d} {r.survived:9d} {r.no_tests:9d}"
        out.append(f"{line} {ratio:7.1%}  {low:.1%} - {high:.1%}{mark}")
    judged = [r for r in rows if r.area not in not_judged]
    for label, kept in (("overall, judged areas", judged), ("overall, every area", rows)):
        p, low, high = stratified_interval(kept)
        n_kept = sum(r.killed + r.survived for r in kept)
        mutants = sum(r.population for r in kept)
        line = f"{label:28} {mutants:8d} {n_kept:7d} {'':7} {'':9} {'':9} {p:7.1%}"
        out.append(f"{line}  {low:.1%} - {high:.1%} (weighted)")
    out.append(
        f"\nsurviving mutants of the sample ({len(survivors)}; `mutmut show NAME` prints the diff):"
    )
    out.append("\n".join(f"  {s}" for s in survivors) if survivors else "  none")
    return out


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mutants", type=Path, default=Path("mutants"), help="mutmut's folder")
    commands = parser.add_subparsers(dest="command", required=True)
    gen = commands.add_parser("generate", help="generate the mutants without running them")
    gen.add_argument("--children", type=int, default=1)
    pick = commands.add_parser("draw", help="print a seeded stratified sample of mutant names")
    pick.add_argument("--sample", type=int, default=300)
    pick.add_argument("--seed", type=int, default=1)
    pick.add_argument("--minimum", type=int, default=20, help="at least this many per area")
    again = commands.add_parser("rejudge", help="judge survivors again by their area's own tests")
    again.add_argument("sample_file", type=Path)
    rep = commands.add_parser(
        "report", help="score a sample (`mutmut results --all true` on stdin)"
    )
    rep.add_argument("sample_file", type=Path)
    rep.add_argument("--own-tests", action="store_true", help="the results come from `rejudge`")
    return parser


def main(argv: list[str]) -> int:
    args = _parser().parse_args(argv)
    if args.command == "generate":
        generate(args.children)
        return 0
    names = all_mutants(args.mutants)
    if not names:
        print(f"no mutants in {args.mutants}/: run `generate` first", file=sys.stderr)
        return 1
    if args.command == "draw":
        print("\n".join(draw(names, args.sample, args.seed, args.minimum)))
        return 0
    sample = args.sample_file.read_text().split()
    results = parse(sys.stdin.read().splitlines())
    if args.command == "rejudge":
        updated = rejudge(results, sample, args.mutants)
        print("\n".join(f"    {n}: {s}" for n, s in sorted(updated.items())))
        return 0
    rows = estimate(results, sample, population_by_area(names))
    survivors = sorted(f"{n}: {results[n]}" for n in sample if results.get(n) in SURVIVED)
    unchecked = sum(1 for n in sample if results.get(n) not in KILLED | SURVIVED)
    out = _report(rows, survivors, args.own_tests)
    if unchecked:
        out.append(f"\n{unchecked} mutants of the sample not checked (left out of the scores)")
    print("\n".join(out))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
