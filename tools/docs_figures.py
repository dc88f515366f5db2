"""The documentation's generated figures, computed by ur5core at every site build.

A MkDocs hook (``hooks:`` in mkdocs.yml): :func:`on_files` adds ``figures/ik-branches.svg``,
``figures/pole-map.svg`` and ``figures/study-heatmap.svg`` to the site as generated files, so
they are never committed and never out of date; ``mkdocs build --strict`` resolves the pages'
links to them like any file of docs/. ``python tools/docs_figures.py OUTDIR`` writes them to a
folder for a look.

Plain SVG written here, not matplotlib (not a dependency) nor a plotly export (needs kaleido
or a browser, which the Docker image's builder stage has not): a few lines and circles per
figure, deterministic text (coordinates rounded), readable without JavaScript.
"""

from __future__ import annotations

import functools
import math
import sys
from collections.abc import Callable, Sequence
from html import escape
from pathlib import Path
from typing import Any

import numpy as np

# Six joints' colours (colour-blind safe, Okabe-Ito) and the heatmap's ramp (viridis anchors).
JOINT_COLORS = ("#0072B2", "#E69F00", "#009E73", "#CC79A7", "#56B4E9", "#D55E00")
RAMP = ("#440154", "#3b528b", "#21918c", "#5ec962", "#fde725")
FONT = "font-family='sans-serif'"

#: The pose of the branch diagram: UR's usual working pose (branch 6), which all eight reach.
BRANCH_POSE_Q = (0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0)
#: The study of the heatmap: PD + gravity on the report's set-point over Kp x Kd.
STUDY_KP = (50.0, 100.0, 200.0, 300.0, 500.0)
STUDY_KD = (2.0, 5.0, 10.0, 20.0, 40.0)
STUDY_DURATION = 3.0
STUDY_METRIC = "max_final_error"


def _svg(width: int, height: int, body: Sequence[str], title: str) -> str:
    return (
        f"<svg xmlns='http://www.w3.org/2000/svg' width='{width}' height='{height}' "
        f"viewBox='0 0 {width} {height}' {FONT} font-size='12'>\n"
        f"<title>{escape(title)}</title>\n"
        f"<rect width='{width}' height='{height}' fill='white'/>\n" + "\n".join(body) + "\n</svg>\n"
    )


def _text(x: float, y: float, s: str, anchor: str = "middle", size: int = 12, **kw: str) -> str:
    extra = "".join(f" {k.replace('_', '-')}='{v}'" for k, v in kw.items())
    return (
        f"<text x='{x:.1f}' y='{y:.1f}' text-anchor='{anchor}' font-size='{size}'{extra}>"
        f"{escape(s)}</text>"
    )


def _line(x1: float, y1: float, x2: float, y2: float, color: str = "#888", *, w: float = 1) -> str:
    return (
        f"<line x1='{x1:.1f}' y1='{y1:.1f}' x2='{x2:.1f}' y2='{y2:.1f}' "
        f"stroke='{color}' stroke-width='{w}'/>"
    )


# -- the eight IK branches of one pose -------------------------------------------------------


def _project(p: np.ndarray, azimuth: float = math.radians(65), elevation: float = 0.3) -> Any:
    """Orthographic view from ``azimuth`` (about z0) and ``elevation`` [rad]: (..., 2) x right,
    y up, in metres."""
    ca, sa, ce, se = math.cos(azimuth), math.sin(azimuth), math.cos(elevation), math.sin(elevation)
    x = -sa * p[..., 0] + ca * p[..., 1]
    y = -se * (ca * p[..., 0] + sa * p[..., 1]) + ce * p[..., 2]
    return np.stack([x, y], axis=-1)


def branch_diagram() -> str:
    """The eight IK solutions of ``fk(BRANCH_POSE_Q)`` drawn side by side with their labels.

    Each panel draws the arm through its DH frame origins 0..6 (the base, the shoulder, elbow,
    wrist 1-3 and the flange; UR's DH places the shoulder offset d4 at the wrist) and the tool
    axis z6, seen from the same viewpoint; the flange pose is the same in all eight.
    """
    import ur5core
    from ur5core.branches import BRANCH_LABELS

    robot = ur5core.UR5()
    sol = robot.ik(robot.fk(BRANCH_POSE_Q))
    frames = robot.frames(np.nan_to_num(sol.q))  # (8, 7, 4, 4)
    origins = _project(frames[..., :3, 3])  # (8, 7, 2)
    tool = _project(frames[:, 6, :3, 3] + 0.12 * frames[:, 6, :3, 2])
    pw, ph = 250, 250
    # One scale for all eight panels, fitted to the union of the arms (floor at z = 0).
    pts_all = np.concatenate([origins.reshape(-1, 2), tool])[
        np.repeat(sol.valid, 7).tolist() + sol.valid.tolist()
    ]
    lo, hi = pts_all.min(axis=0), pts_all.max(axis=0)
    scale = min((pw - 50) / (hi[0] - lo[0]), (ph - 100) / max(hi[1], 1e-9))
    ox, oy = 25 - scale * lo[0], ph - 55
    body: list[str] = []
    for k in range(8):
        px, py = (k % 4) * pw, 30 + (k // 4) * (ph + 10)
        body.append(f"<g transform='translate({px},{py})'>")
        body.append(f"<rect x='4' y='0' width='{pw - 8}' height='{ph}' fill='#f7f7f7' rx='6'/>")
        body.append(_line(20, oy, pw - 20, oy, "#bbb", w=2))  # the floor
        body.append(f"<rect x='{ox - 12}' y='{oy - 10}' width='24' height='10' fill='#666'/>")
        if not sol.valid[k]:
            body.append(_text(ox, ph / 2, "unreachable", fill="#c00"))
        else:
            pts = [(ox + scale * u, oy - scale * v) for u, v in origins[k]]
            for j in range(6):
                (x1, y1), (x2, y2) = pts[j], pts[j + 1]
                body.append(_line(x1, y1, x2, y2, JOINT_COLORS[j], w=5))
            for j, (x, y) in enumerate(pts[1:]):
                body.append(
                    f"<circle cx='{x:.1f}' cy='{y:.1f}' r='4' fill='white' "
                    f"stroke='{JOINT_COLORS[j]}' stroke-width='2'/>"
                )
            tx, ty = ox + scale * tool[k][0], oy - scale * tool[k][1]
            body.append(_line(*pts[6], tx, ty, "#222", w=2))
            body.append(f"<circle cx='{tx:.1f}' cy='{ty:.1f}' r='3' fill='#222'/>")
        label = BRANCH_LABELS[k]
        body.append(_text(pw / 2, 18, f"branch {k}", size=13, font_weight="bold"))
        body.append(_text(pw / 2, ph - 30, f"shoulder {label.shoulder}"))
        body.append(_text(pw / 2, ph - 14, f"wrist {label.wrist}, elbow {label.elbow}"))
        body.append("</g>")
    title = "The eight IK branches of the flange pose of q = (0, -pi/2, pi/2, -pi/2, -pi/2, 0)"
    legend = [_text(10, 18, title, anchor="start", size=13)]
    for j, name in enumerate(("d1", "a2", "a3", "d4", "d5", "d6")):
        lx = 10 + j * 110
        legend.append(_line(lx, 2 * ph + 62, lx + 22, 2 * ph + 62, JOINT_COLORS[j], w=5))
        legend.append(_text(lx + 28, 2 * ph + 66, f"DH {name}", anchor="start"))
    legend.append(_line(670, 2 * ph + 62, 692, 2 * ph + 62, "#222", w=2))
    legend.append(_text(698, 2 * ph + 66, "tool axis z6 (0.12 m)", anchor="start"))
    return _svg(4 * pw, 2 * ph + 80, legend + body, title)


# -- the pole map ----------------------------------------------------------------------------


def symlog(x: float) -> float:
    """``sign(x) log10(1 + |x|)``: the pole map's axes (zero and both signs, six decades)."""
    return math.copysign(math.log10(1.0 + abs(x)), x)


def pole_map() -> str:
    """The continuous closed-loop poles of PD + gravity at the report's gains and set-point
    (``analysis.linearize``), on symmetric-logarithmic axes, coloured by dominant joint."""
    import ur5core
    from ur5core import analysis, controllers

    lin = analysis.linearize(ur5core.UR5(), controllers.make("pd_gravity"))
    w, h, left, top, pw, ph = 760, 430, 60, 40, 560, 340
    xs, ys = (-6.0, 1.0), (-3.0, 3.0)  # symlog ranges

    def px(v: float) -> float:
        return left + (symlog(v) - xs[0]) / (xs[1] - xs[0]) * pw

    def py(v: float) -> float:
        return top + (ys[1] - symlog(v)) / (ys[1] - ys[0]) * ph

    body = [f"<rect x='{left}' y='{top}' width='{pw}' height='{ph}' fill='#fafafa' stroke='#999'/>"]
    body.append(
        f"<rect x='{px(0):.1f}' y='{top}' width='{left + pw - px(0):.1f}' height='{ph}' "
        "fill='#fde0e0'/>"
    )
    for e in range(0, 6):
        for sign in (-1, 1) if e else (1,):
            v = sign * 10.0**e if e else 0.0
            if xs[0] <= symlog(v) <= xs[1]:
                body.append(_line(px(v), top, px(v), top + ph, "#ddd"))
                lab = "0" if v == 0 else f"{'-' if v < 0 else ''}1e{e}"
                body.append(_text(px(v), top + ph + 16, lab, size=11))
    for e in (1, 2, 3):
        for v in (10.0**e, -(10.0**e), 0.0):
            body.append(_line(left, py(v), left + pw, py(v), "#ddd"))
            lab = "0" if v == 0 else f"{'-' if v < 0 else ''}1e{e}"
            body.append(_text(left - 6, py(v) + 4, lab, anchor="end", size=11))
    body.append(_line(px(0), top, px(0), top + ph, "#c00", w=1.5))
    for p in lin.poles:
        x, y, c = px(p.value.real), py(p.value.imag), JOINT_COLORS[p.joint]
        body.append(
            f"<path d='M{x - 5:.1f},{y - 5:.1f}L{x + 5:.1f},{y + 5:.1f}"
            f"M{x - 5:.1f},{y + 5:.1f}L{x + 5:.1f},{y - 5:.1f}' stroke='{c}' stroke-width='2.5'>"
            f"<title>{p.value.real:.4g}{p.value.imag:+.4g}j 1/s, damping {p.damping:.2f}, "
            f"joint {p.joint + 1}</title></path>"
        )
    for j in range(6):
        ly = top + 20 + 20 * j
        body.append(_line(left + pw + 20, ly, left + pw + 34, ly, JOINT_COLORS[j], w=4))
        body.append(_text(left + pw + 40, top + 24 + 20 * j, f"joint {j + 1}", anchor="start"))
    body.append(_text(left + pw + 20, top + 8, "dominant joint", anchor="start", size=11))
    body.append(_text(left + pw + 20, top + 160, "unstable: pink", anchor="start", size=11))
    body.append(_text(left + pw / 2, h - 12, "Re(pole) [1/s], sign(x) log10(1 + |x|)"))
    body.append(
        _text(16, top + ph / 2, "Im(pole) [1/s]", transform=f"rotate(-90 16 {top + ph / 2})")
    )
    fastest, slowest = lin.poles[0].value, lin.poles[-1].value
    title = (
        f"PD + gravity (Kp = 300, Kd = 20) at the report's set-point: {len(lin.poles)} poles "
        f"from {fastest.real:.3g} to {slowest.real:.3g} 1/s (stiffness ratio "
        f"{lin.stiffness_ratio:.2g})"
    )
    body.insert(0, _text(10, 22, title, anchor="start", size=13))
    return _svg(w, h, body, title)


# -- a study heatmap -------------------------------------------------------------------------


def _ramp(t: float) -> str:
    """Colour at ``t`` in [0, 1] along :data:`RAMP`, linearly between its anchors."""
    t = min(max(t, 0.0), 1.0) * (len(RAMP) - 1)
    i = min(int(t), len(RAMP) - 2)
    a, b = RAMP[i], RAMP[i + 1]
    mix = [
        round(int(a[k : k + 2], 16) * (1 - (t - i)) + int(b[k : k + 2], 16) * (t - i))
        for k in (1, 3, 5)
    ]
    return "#" + "".join(f"{c:02x}" for c in mix)


def study_spec() -> dict[str, Any]:
    """The heatmap's study, as ``POST /api/studies`` takes it."""
    return {
        "label": "PD + gravity over Kp x Kd",
        "base": {"controller": "pd_gravity", "duration": STUDY_DURATION},
        "grid": {"params.kp": list(STUDY_KP), "params.kd": list(STUDY_KD)},
        "metrics": [STUDY_METRIC],
    }


def study_heatmap(map_: Callable[..., Any] = map) -> str:
    """A Kp x Kd study of PD + gravity (each member a run exactly as ``POST /api/runs`` makes
    it, :func:`app.studies.execute.execute_member`): the largest final joint error after
    ``STUDY_DURATION`` s per cell, coloured on a log scale."""
    from app.config import Settings
    from app.studies.execute import execute_member
    from ur5core import studies

    spec = studies.parse_spec(study_spec())
    execute = functools.partial(execute_member, settings=Settings())
    results, _ = studies.run_study(spec, execute, map=map_)
    grid = np.full((len(STUDY_KP), len(STUDY_KD)), np.nan)
    for r in results:
        value = r.metrics.get(STUDY_METRIC)
        if value is not None:
            grid[r.index // len(STUDY_KD), r.index % len(STUDY_KD)] = value
    logs = np.log10(np.where(grid > 0, grid, np.nan))
    lo, hi = float(np.nanmin(logs)), float(np.nanmax(logs))
    cw, ch, left, top = 90, 44, 90, 50
    body = []
    for i, kp in enumerate(STUDY_KP):
        y = top + (len(STUDY_KP) - 1 - i) * ch  # Kp grows upwards
        body.append(_text(left - 10, y + ch / 2 + 4, f"{kp:g}", anchor="end"))
        for j in range(len(STUDY_KD)):
            x, v = left + j * cw, grid[i, j]
            t = (logs[i, j] - lo) / (hi - lo) if hi > lo and math.isfinite(v) else 0.0
            fill = _ramp(t) if math.isfinite(v) else "#ccc"
            body.append(f"<rect x='{x}' y='{y}' width='{cw - 2}' height='{ch - 2}' fill='{fill}'/>")
            ink = "black" if t > 0.6 else "white"
            body.append(
                _text(x + cw / 2, y + ch / 2 + 4, f"{v:.2g}" if math.isfinite(v) else "-", fill=ink)
            )
    for j, kd in enumerate(STUDY_KD):
        body.append(_text(left + j * cw + cw / 2, top + len(STUDY_KP) * ch + 16, f"{kd:g}"))
    gx = left + len(STUDY_KD) * cw / 2
    body.append(_text(gx, top + len(STUDY_KP) * ch + 36, "Kd [N m s/rad]"))
    yc = top + len(STUDY_KP) * ch / 2
    body.append(_text(20, yc, "Kp [N m/rad]", transform=f"rotate(-90 20 {yc})"))
    title = (
        f"Study: PD + gravity over Kp x Kd, largest final joint error [rad] after "
        f"{STUDY_DURATION:g} s (log colour scale)"
    )
    body.insert(0, _text(10, 24, title, anchor="start", size=13))
    return _svg(left + len(STUDY_KD) * cw + 30, top + len(STUDY_KP) * ch + 50, body, title)


#: Site path -> the function that draws it.
FIGURES: dict[str, Callable[[], str]] = {
    "figures/ik-branches.svg": branch_diagram,
    "figures/pole-map.svg": pole_map,
    "figures/study-heatmap.svg": study_heatmap,
}


@functools.cache
def _drawn(path: str) -> str:
    """Each figure once per process (``mkdocs serve`` rebuilds reuse it)."""
    return FIGURES[path]()


def on_files(files: Any, config: Any) -> Any:
    """MkDocs hook: add the figures to the site's files (before links are validated)."""
    from mkdocs.structure.files import File

    for path in FIGURES:
        files.append(File.generated(config, path, content=_drawn(path)))
    return files


def main(argv: list[str]) -> int:
    """``python tools/docs_figures.py OUTDIR``: write the figures into OUTDIR/figures/."""
    if len(argv) != 1:
        print("usage: python tools/docs_figures.py OUTDIR", file=sys.stderr)
        return 2
    for path in FIGURES:
        out = Path(argv[0]) / path
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(_drawn(path), encoding="utf-8")
        print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
