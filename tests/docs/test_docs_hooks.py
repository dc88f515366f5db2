"""The site's hooks (tools/docs_hooks.py) and generated figures (tools/docs_figures.py).

The figures are checked against what they draw, read back from the SVG: the eight IK
panels end at one flange point (they are solutions of one pose), the pole map's crosses sit
at the symlog of the poles they name and those sum to the trace of A, the heatmap's cells
are the study's members.
"""

from __future__ import annotations

import math
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))

import docs_figures  # noqa: E402
import docs_hooks  # noqa: E402

from ur5core.branches import BRANCH_LABELS  # noqa: E402

SVG = "{http://www.w3.org/2000/svg}"


def test_tutorials_fill_the_nav_in_name_order_and_the_section_goes_without_them(
    tmp_path: Path,
) -> None:
    (tmp_path / "tutorials").mkdir()
    for name in ("b-second.ipynb", "a-first.ipynb", "notes.md"):
        (tmp_path / "tutorials" / name).write_text("{}")
    nav = [{"Home": "index.md"}, {"Tutorials": []}, {"API reference": ["reference/index.md"]}]
    config = docs_hooks.on_config({"docs_dir": str(tmp_path), "nav": list(nav)})
    assert config["nav"][1] == {
        "Tutorials": ["tutorials/a-first.ipynb", "tutorials/b-second.ipynb"]
    }
    assert config["nav"][2] == nav[2]
    empty = tmp_path / "empty"
    empty.mkdir()
    config = docs_hooks.on_config({"docs_dir": str(empty), "nav": list(nav)})
    assert config["nav"] == [nav[0], nav[2]]


def test_external_scripts_go_and_local_ones_stay() -> None:
    html = (
        '<script src="https://cdn.example/mathjax.js"></script><p>x</p>'
        "<script src='http://cdn.example/m.js' async></script>"
        '<script src="../assets/local.js"></script>'
    )
    assert docs_hooks.strip_external_scripts(html) == (
        '<p>x</p><script src="../assets/local.js"></script>'
    )


def test_an_inlined_plotly_becomes_the_shared_copy_relative_to_the_page() -> None:
    bundle = "<script>/**\n* plotly.js v4.1.1\n* Copyright\n*/ var x = 1;</script>"
    html = f"<div>{bundle}</div><script>Plotly.newPlot('a')</script>"
    out, used = docs_hooks.share_plotly(html, "tutorials/one.html")
    assert used
    assert out == (
        '<div><script src="../assets/javascripts/plotly.min.js"></script></div>'
        "<script>Plotly.newPlot('a')</script>"
    )
    assert docs_hooks.share_plotly("<p>no figure</p>", "x.html") == ("<p>no figure</p>", False)


def test_sphinx_roles_become_links_or_code() -> None:
    html = (
        ":func:<code>ur5core.ik.ik</code>, :class:<code>~ur5core.robot.UR5</code>, "
        ":meth:<code>.closed_loop.ClosedLoop.jacobian</code>, :func:<code>branch()</code>"
    )
    assert docs_hooks.resolve_roles(html) == (
        '<autoref identifier="ur5core.ik.ik" optional><code>ur5core.ik.ik</code></autoref>, '
        '<autoref identifier="ur5core.robot.UR5" optional><code>UR5</code></autoref>, '
        "<code>.closed_loop.ClosedLoop.jacobian</code>, <code>branch()</code>"
    )


def test_symlog() -> None:
    assert docs_figures.symlog(0.0) == 0.0
    assert docs_figures.symlog(9.0) == pytest.approx(1.0)
    assert docs_figures.symlog(-99.0) == pytest.approx(-2.0)


def test_the_eight_branch_panels_end_at_one_flange_point() -> None:
    root = ET.fromstring(docs_figures.branch_diagram())
    panels = [g for g in root.iter(f"{SVG}g") if g.get("transform", "").startswith("translate")]
    assert len(panels) == 8
    ends = []
    for k, g in enumerate(panels):
        texts = [t.text for t in g.iter(f"{SVG}text")]
        assert texts[0] == f"branch {k}" and ", ".join(texts[1:]) == BRANCH_LABELS[k].text
        links = [ln for ln in g.iter(f"{SVG}line") if ln.get("stroke-width") == "5"]
        assert len(links) == 6  # d1, a2, a3, d4, d5, d6
        ends.append((float(links[-1].get("x2")), float(links[-1].get("y2"))))
    # Panels are translated copies: the flange is at the same place within each.
    assert np.ptp(np.array(ends), axis=0) == pytest.approx([0.0, 0.0], abs=0.15)
    # And branches differ: the elbows are not all in one place.
    elbows = {
        (round(float(ln.get("x2"))), round(float(ln.get("y2"))))
        for g in panels
        for ln in list(g.iter(f"{SVG}line"))[1:3]
    }
    assert len(elbows) > 4


def test_the_pole_map_puts_each_pole_where_it_says_and_they_sum_to_the_trace() -> None:
    import ur5core
    from ur5core import analysis, controllers

    lin = analysis.linearize(ur5core.UR5(), controllers.make("pd_gravity"))
    root = ET.fromstring(docs_figures.pole_map())
    crosses = [p for p in root.iter(f"{SVG}path") if p.find(f"{SVG}title") is not None]
    assert len(crosses) == lin.A.shape[0]
    values = []
    frame = next(r for r in root.iter(f"{SVG}rect") if r.get("stroke") == "#999")
    left, width = float(frame.get("x")), float(frame.get("width"))
    for cross in crosses:
        value = complex(cross.find(f"{SVG}title").text.split(" ")[0])
        values.append(value)
        re_ = value.real
        x_centre = float(re.match(r"M([-\d.]+),", cross.get("d")).group(1)) + 5
        expected = left + (docs_figures.symlog(re_) + 6.0) / 7.0 * width
        assert x_centre == pytest.approx(expected, abs=0.2)
    # Eigenvalues sum to the trace (the titles round to 4 digits).
    assert sum(v.real for v in values) == pytest.approx(np.trace(lin.A), rel=1e-3)
    assert sum(v.imag for v in values) == pytest.approx(0.0, abs=1e-3 * abs(np.trace(lin.A)))


@pytest.mark.slow
def test_the_heatmap_cells_are_the_study_members() -> None:
    seen = []

    def fake_map(execute, requests):
        seen.extend(requests)
        # The final error of member (kp, kd): known values, one undefined.
        return [
            (
                "completed",
                {"max_final_error": 1.0 / (r["params"]["kp"] * r["params"]["kd"] ** 2)},
                None,
            )
            if r["params"]["kd"] != 5.0
            else ("failed", None, "x")
            for r in requests
        ]

    root = ET.fromstring(docs_figures.study_heatmap(map_=fake_map))
    assert len(seen) == len(docs_figures.STUDY_KP) * len(docs_figures.STUDY_KD)
    texts = [(t.text, float(t.get("x")), float(t.get("y"))) for t in root.iter(f"{SVG}text")]
    kp_labels = {
        s: y for s, x, y in texts if x < 85 and s in {f"{v:g}" for v in docs_figures.STUDY_KP}
    }
    kd_names = {f"{v:g}" for v in docs_figures.STUDY_KD}
    bottom = max(y for s, _, y in texts if s in kd_names)
    kd_labels = {s: x for s, x, y in texts if y == bottom}
    for kp in docs_figures.STUDY_KP:
        for kd in docs_figures.STUDY_KD:
            shown = "-" if kd == 5.0 else f"{1.0 / (kp * kd**2):.2g}"
            # The cell's text is in the row of its Kp and the column of its Kd.
            x, y = kd_labels[f"{kd:g}"], kp_labels[f"{kp:g}"]
            (cell,) = [s for s, tx, ty in texts if abs(tx - x) < 1 and abs(ty - y) < 1]
            assert cell == shown, (kp, kd)
    assert math.isclose(len(list(root.iter(f"{SVG}rect"))) - 1, len(seen))
