"""ur5core.studies: expansion against numpy's own product/sampling, aggregation against numpy
on the member table, and bad specs naming the field."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy import stats

from ur5core import studies
from ur5core.studies import StudySpecError

BASE = {"controller": "pd_gravity", "duration": 0.5, "q0": [0.0] * 6}


def _grid(**extra):
    return studies.parse_spec(
        {"base": BASE, "grid": {"params.kp": [100.0, 200.0, 300.0], "q0.1": [0.0, 0.5]}, **extra}
    )


def test_grid_is_the_product_in_meshgrid_ij_order() -> None:
    spec = _grid()
    members = list(studies.expand(spec))
    assert spec.n == len(members) == 6 and spec.shape == (3, 2)
    kp, q1 = np.meshgrid([100.0, 200.0, 300.0], [0.0, 0.5], indexing="ij")
    assert [m.values["params.kp"] for m in members] == list(kp.ravel())
    assert [m.values["q0.1"] for m in members] == list(q1.ravel())
    # Each member is the base with exactly its values set, the base untouched.
    for m in members:
        assert m.request["params"] == {"kp": m.values["params.kp"]}
        assert m.request["q0"] == [0.0, m.values["q0.1"], 0.0, 0.0, 0.0, 0.0]
        assert m.request["duration"] == 0.5
    assert BASE["q0"] == [0.0] * 6 and "params" not in spec.base


def test_nested_paths_create_the_request_structure() -> None:
    spec = studies.parse_spec(
        {"base": {"scenario": "4.2.3"}, "grid": {"plant.payload.mass": [0.0, 2.0]}}
    )
    assert [m.request["plant"] for m in studies.expand(spec)] == [
        {"payload": {"mass": 0.0}},
        {"payload": {"mass": 2.0}},
    ]


def _samples(n: int, seed: int = 7) -> studies.StudySpec:
    return studies.parse_spec(
        {
            "base": BASE,
            "samples": {
                "n": n,
                "seed": seed,
                "params.kp": {"uniform": [100.0, 400.0]},
                "plant.payload.mass": {"normal": [2.0, 0.5]},
                "params.kd": {"choice": [10.0, 20.0, 40.0]},
            },
        }
    )


def test_samples_are_reproducible_prefix_stable_and_seeded() -> None:
    a = [m.values for m in studies.expand(_samples(400))]
    assert a == [m.values for m in studies.expand(_samples(400))]
    assert a[:25] == [m.values for m in studies.expand(_samples(25))]
    b = [m.values for m in studies.expand(_samples(400, seed=8))]
    assert a[0] != b[0]


def test_samples_follow_their_distributions() -> None:
    vals = [m.values for m in studies.expand(_samples(2000))]
    kp = np.array([v["params.kp"] for v in vals])
    mass = np.array([v["plant.payload.mass"] for v in vals])
    kd = np.array([v["params.kd"] for v in vals])
    # Kolmogorov-Smirnov against the declared laws (alpha 1e-3: a seeded test, no flakiness).
    assert stats.kstest(kp, stats.uniform(100.0, 300.0).cdf).pvalue > 1e-3
    assert stats.kstest(mass, stats.norm(2.0, 0.5).cdf).pvalue > 1e-3
    counts = np.array([(kd == c).sum() for c in (10.0, 20.0, 40.0)])
    assert counts.sum() == 2000
    assert stats.chisquare(counts).pvalue > 1e-3


def _fake_results(spec: studies.StudySpec, seed: int = 3) -> list[studies.MemberResult]:
    rng = np.random.default_rng(seed)
    out = []
    for m in studies.expand(spec):
        status = str(rng.choice(["completed"] * 8 + ["diverged", "failed"]))
        mets = None
        if status != "failed":
            fe = rng.exponential(0.01, 6)
            mets = {
                "max_final_error": float(fe.max()),
                "final_error": list(fe),
                "relative_rms_error": float(rng.uniform()),
                "task_rms_error": None if rng.uniform() < 0.1 else float(rng.uniform()),
                "effort": float(rng.uniform(1e3, 1e4)),
                "settling_time": [float(x) for x in rng.uniform(0, 1, 6)],
            }
        out.append(studies.member_result(spec, m, status, mets, None))
    return out


def test_aggregation_matches_numpy_on_the_member_table() -> None:
    spec = _samples(300)
    results = _fake_results(spec)
    summary = studies.aggregate(spec, results)
    assert summary.total == summary.finished == 300
    assert sum(summary.counts.values()) == 300
    done = [r for r in results if r.status == "completed"]
    for name in spec.metrics:
        col = np.array([r.metrics[name] for r in done if r.metrics[name] is not None])
        s = summary.metrics[name]
        assert s.count == col.size
        assert s.min == col.min() and s.max == col.max()
        assert s.median == np.median(col) and s.mean == pytest.approx(col.mean())
        for q in studies.QUANTILES:
            assert s.quantiles[str(q)] == np.quantile(col, q)
    assert summary.success_rate == len(done) / 300


def test_marginals_group_by_value_and_by_bin() -> None:
    spec = _samples(300)
    results = _fake_results(spec)
    summary = studies.aggregate(spec, results)
    kp, mass, kd = summary.marginals
    # A choice axis groups by value.
    assert kd.values == (10.0, 20.0, 40.0) and sum(kd.count) == 300
    grp = [r for r in results if r.values["params.kd"] == 20.0]
    assert kd.count[1] == len(grp)
    assert kd.success_rate[1] == sum(r.success for r in grp) / len(grp)
    # A sampled number: numpy.histogram's bins and counts.
    xs = [r.values["params.kp"] for r in results]
    counts, edges = np.histogram(xs, bins=studies.MARGINAL_BINS)
    assert list(kp.count) == list(counts)
    np.testing.assert_allclose(kp.edges, edges)
    lo, hi = edges[0], edges[1]
    first = [
        v
        for r in results
        if lo <= r.values["params.kp"] < hi and r.status == "completed"
        if (v := r.metrics["effort"]) is not None
    ]
    assert kp.median["effort"][0] == np.median(first)


def test_grid_marginals_per_axis_value() -> None:
    spec = _grid()
    results = _fake_results(spec)
    m_kp = studies.aggregate(spec, results).marginals[0]
    assert m_kp.values == (100.0, 200.0, 300.0) and m_kp.count == (2, 2, 2)


def test_metric_reduction_and_success_bounds() -> None:
    mets = {
        "settling_time": [0.1, None, 0.3, 0.2, 0.1, 0.1],
        "rms_error": [0.1, 0.4, 0.3, 0.2, 0.1, 0.1],
        "effort": float("nan"),
    }
    assert studies.metric_value(mets, "max_settling_time") is None  # one joint never settles
    assert studies.metric_value(mets, "max_rms_error") == 0.4
    assert studies.metric_value(mets, "rms_error.2") == 0.3
    assert studies.metric_value(mets, "effort") is None
    spec = studies.parse_spec(
        {"base": BASE, "grid": {"params.kp": [1.0]}, "success": {"max_rms_error": 0.5}}
    )
    m = next(studies.expand(spec))
    assert studies.member_result(spec, m, "completed", mets, None).success
    assert not studies.member_result(spec, m, "diverged", mets, None).success
    tight = studies.parse_spec({**spec.to_dict(), "success": {"max_rms_error": 0.3}})
    assert not studies.member_result(tight, m, "completed", mets, None).success


def test_spec_round_trips_through_json() -> None:
    for spec in (_grid(label="x"), _samples(10)):
        again = studies.parse_spec(spec.to_dict())
        assert again == spec
        assert [m.request for m in studies.expand(again)] == [
            m.request for m in studies.expand(spec)
        ]


def test_batches_cover_every_item_once() -> None:
    got = list(studies.batches(range(23), 5))
    assert [len(b) for b in got] == [5, 5, 5, 5, 3]
    assert list(itertools.chain(*got)) == list(range(23))


@pytest.mark.parametrize(
    ("spec", "field", "words"),
    [
        ({"base": BASE, "grid": {"params.nope": [1.0]}}, ("grid", "params.nope"), "unknown"),
        ({"base": BASE, "grid": {"plant.mass": [1.0]}}, ("grid", "plant.mass"), "unknown"),
        ({"base": BASE, "grid": {"bogus": [1.0]}}, ("grid", "bogus"), "unknown path"),
        ({"base": BASE, "grid": {"params.kp": []}}, ("grid", "params.kp"), "non-empty"),
        ({"base": BASE, "grid": {}}, ("grid",), "at least one"),
        ({"base": BASE, "grid": {"q0.6": [1.0]}}, ("grid", "q0.6"), "out of range"),
        ({"base": {"controller": "pd"}, "grid": {"q0.1": [1.0]}}, ("grid", "q0.1"), "base.q0"),
        (
            {"base": BASE, "samples": {"n": 10_001, "params.kp": {"uniform": [1, 2]}}},
            ("samples", "n"),
            "10000",
        ),
        (
            {"base": BASE, "grid": {"params.kp": [1.0] * 101, "params.kd": [1.0] * 100}},
            ("grid",),
            "exceed",
        ),
        (
            {"base": BASE, "samples": {"n": 5, "params.kp": {"uniform": [2, 1]}}},
            ("samples", "params.kp", "uniform"),
            "lo <= hi",
        ),
        (
            {"base": BASE, "samples": {"n": 5, "params.kp": {"beta": [2, 1]}}},
            ("samples", "params.kp"),
            "uniform",
        ),
        (
            {"base": BASE, "samples": {"n": 5, "params.kp": {"uniform": []}}},
            ("samples", "params.kp", "uniform"),
            "must be a non-empty list",
        ),
        (
            {"base": BASE, "samples": {"n": 5, "params.kp": {"normal": [1.0]}}},
            ("samples", "params.kp", "normal"),
            "needs two numbers, got 1",
        ),
        ({"base": BASE, "grid": {"params.kp": [1.0]}, "metrics": ["x"]}, ("metrics", 0), "x"),
        ({"base": {"controller": "zz"}, "grid": {"duration": [1]}}, ("base", "controller"), "zz"),
        ({"grid": {"duration": [1]}}, ("base",), "required"),
        ({"base": BASE}, ("grid",), "exactly one"),
        ({"base": BASE, "grid": {"duration": [float("nan")]}}, ("grid", "duration", 0), "finite"),
    ],
)
def test_bad_specs_name_the_field(spec, field, words) -> None:
    with pytest.raises(StudySpecError) as exc:
        studies.parse_spec(spec)
    assert exc.value.field == field
    assert words in str(exc.value)


def test_run_study_with_the_builtin_map() -> None:
    spec = _grid()
    seen = []

    def execute(request):
        seen.append(request)
        kp = request["params"]["kp"]
        return ("completed", {"max_final_error": 1.0 / kp, "effort": kp}, None)

    results, summary = studies.run_study(spec, execute)
    assert [r.index for r in results] == list(range(6)) and len(seen) == 6
    assert summary.metrics["max_final_error"].min == pytest.approx(1.0 / 300.0)
    assert summary.metrics["effort"].median == 200.0


def test_a_failed_member_keeps_its_reason_in_its_json() -> None:
    def execute(request):
        return ("failed", {}, f"diverged at kp = {request['params']['kp']:g}")

    results, _ = studies.run_study(_grid(), execute)
    first = results[0].to_dict()
    assert first["status"] == "failed" and first["reason"].startswith("diverged at kp = ")
    assert set(first) == {"index", "values", "status", "reason", "success", "metrics"}


def test_a_distribution_without_arguments_says_so() -> None:
    spec = {"base": BASE, "samples": {"n": 5, "params.kp": {"uniform": []}}}
    with pytest.raises(StudySpecError) as exc:
        studies.parse_spec(spec)
    assert exc.value.message == "must be a non-empty list"
