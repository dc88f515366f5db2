"""``mkdocs build --strict`` passes (broken links, missing references, a notebook cell that
raises: all fail it), the built site loads nothing from the internet, and ``ur5 serve``
serves it at ``/guide/`` over HTTP with a search that works offline.

One build per module (about a minute, more with the tutorials executed): marked slow, so
``make test`` runs it and ``make test-fast`` does not.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from playwright.sync_api import TimeoutError as PlaywrightTimeoutError

from tests.e2e.conftest import console_errors, screenshot
from tests.serving import Served, serve

ROOT = Path(__file__).resolve().parents[2]
MKDOCS = Path(sys.executable).parent / "mkdocs"
SVG = "{http://www.w3.org/2000/svg}"
# What a page would load from elsewhere: scripts, stylesheets, images, frames, fonts.
EXTERNAL_LOAD = re.compile(
    r"<(?:script|img|iframe|source)\b[^>]*\bsrc=[\"']?(?:https?:)?//"
    r"|<link\b[^>]*\bhref=[\"']?(?:https?:)?//"
    r"|url\([\"']?(?:https?:)?//|@import\s+[\"']?(?:https?:)?//",
    re.I,
)

pytestmark = pytest.mark.slow


def mkdocs_build(
    cwd: Path, env: dict[str, str], timeout: float, *args: str
) -> subprocess.CompletedProcess[str]:
    """``mkdocs build --strict *args`` in ``cwd``, its output captured; the exit status is
    the caller's to check (a test expects it to fail)."""
    return subprocess.run(
        [str(MKDOCS), "build", "--strict", *args],
        cwd=cwd,
        env={**env, "NO_MKDOCS_2_WARNING": "1"},
        capture_output=True,
        text=True,
        check=False,
        timeout=timeout,
    )


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("site") / "site"
    done = mkdocs_build(ROOT, dict(os.environ), 1500, "--site-dir", str(out))
    assert done.returncode == 0, f"mkdocs build --strict failed:\n{done.stdout}\n{done.stderr}"
    return out


@pytest.fixture(scope="module")
def served(site: Path, tmp_path_factory) -> Iterator[Served]:
    env = {"UR5_GUIDE_DIR": str(site), "UR5_SCENE_ENABLED": "false", "UR5_WORKERS": "1"}
    server = serve(tmp_path_factory.mktemp("guide-data"), env=env)
    try:
        yield server
    finally:
        server.stop(signal.SIGINT)


def test_every_page_of_the_nav_is_built(site: Path) -> None:
    nav = (ROOT / "mkdocs.yml").read_text(encoding="utf-8")
    pages = re.findall(r"^\s*- (?:[^:\n]+: )?([\w/.-]+\.md)\s*$", nav, re.M)
    assert "reference/robot.md" in pages and "kinematics.md" in pages
    for page in pages:
        assert (site / page).with_suffix(".html").is_file(), page
    for notebook in (ROOT / "docs" / "tutorials").glob("*.ipynb"):
        assert (site / "tutorials" / notebook.with_suffix(".html").name).is_file(), notebook


def test_the_reference_documents_the_public_api(site: Path) -> None:
    robot = (site / "reference" / "robot.html").read_text(encoding="utf-8")
    for name in ("ur5core.robot.UR5", "ik_nearest", "inverse_dynamics", "UR5Params"):
        assert name in robot, name
    settings = (site / "reference" / "settings.html").read_text(encoding="utf-8")
    assert "guide_dir" in settings and "scene_port" in settings


def test_no_page_loads_anything_from_the_internet(site: Path) -> None:
    checked = 0
    for path in site.rglob("*"):
        if path.suffix in (".html", ".css", ".js") and ".min.js" not in path.name:
            text = path.read_text(encoding="utf-8", errors="replace")
            found = EXTERNAL_LOAD.search(text)
            assert found is None, (
                f"{path.relative_to(site)}: {text[found.start() : found.end() + 60]}"
            )
            checked += 1
    assert checked > 20
    assert (site / "search" / "search_index.js").is_file()  # the offline plugin's index


def test_notebook_pages_have_their_outputs_and_share_one_plotly(site: Path) -> None:
    pages = sorted((site / "tutorials").glob("*.html"))
    assert len(pages) == len(list((ROOT / "docs" / "tutorials").glob("*.ipynb")))
    for page in pages:
        html = page.read_text(encoding="utf-8")
        assert "jp-OutputArea-output" in html, f"{page.name}: no outputs (not executed?)"
        assert "* plotly.js v" not in html, f"{page.name}: plotly.js inlined"
        if "plotly-graph-div" in html:
            assert '<script src="../assets/javascripts/plotly.min.js"></script>' in html
            assert (site / "assets" / "javascripts" / "plotly.min.js").stat().st_size > 1e6


def test_the_generated_figures_are_svg(site: Path) -> None:
    for name in ("ik-branches.svg", "pole-map.svg", "study-heatmap.svg"):
        root = ET.parse(site / "figures" / name).getroot()
        assert root.tag == f"{SVG}svg", name
        assert root.find(f"{SVG}title") is not None


def test_the_guide_is_served_over_http(served: Served, site: Path) -> None:
    home = httpx.get(served.url + "/guide/", timeout=10)
    assert home.status_code == 200 and home.headers["content-type"].startswith("text/html")
    assert home.text == (site / "index.html").read_text(encoding="utf-8")
    ref = httpx.get(served.url + "/guide/reference/kinematics.html", timeout=10)
    assert ref.status_code == 200 and "ur5core.ik" in ref.text
    svg = httpx.get(served.url + "/guide/figures/ik-branches.svg", timeout=10)
    assert svg.status_code == 200 and svg.headers["content-type"].startswith("image/svg+xml")
    assert httpx.get(served.url + "/docs", timeout=10).status_code == 200  # still Swagger UI


@pytest.mark.e2e
def test_search_and_figures_work_with_no_internet(served: Served, site: Path, browser) -> None:
    """Chromium with every request off the loopback refused: the guide renders, its search
    (the worker and the index, all local) finds pages, a tutorial's plotly figures draw."""
    context = browser.new_context(viewport={"width": 1280, "height": 900})
    page = context.new_page()
    outside: list[str] = []

    def only_loopback(route) -> None:
        if route.request.url.startswith(served.url):
            route.continue_()
        else:
            outside.append(route.request.url)
            route.abort()

    errors = console_errors(page)
    page.route("**/*", only_loopback)
    try:
        page.goto(served.url + "/guide/", wait_until="networkidle")
        page.locator("label.md-search__icon, .md-search__input").first.click()
        # Typed as a user types it. A query typed before the worker has loaded the index is
        # not searched again once it has (Material's behaviour): type it again until then.
        box = page.locator("input.md-search__input")
        for _ in range(10):
            box.fill("")
            box.press_sequentially("branches", delay=30)
            try:
                page.wait_for_function(
                    "document.querySelectorAll('.md-search-result__item').length > 0",
                    timeout=3_000,
                )
                break
            except PlaywrightTimeoutError:
                continue
        else:
            raise AssertionError("the guide's search found nothing for 'branches' in 30 s")
        meta = page.locator(".md-search-result__meta").inner_text()
        assert re.fullmatch(r"\d+ matching documents?", meta.strip()), meta
        screenshot(page, "guide-search")
        # A tutorial's plotly figures draw from the site's own plotly.js.
        with_plots = [
            p.name
            for p in sorted((site / "tutorials").glob("*.html"))
            if "plotly-graph-div" in p.read_text(encoding="utf-8")
        ]
        if with_plots:
            page.goto(f"{served.url}/guide/tutorials/{with_plots[0]}", wait_until="networkidle")
            page.wait_for_function(
                "document.querySelectorAll('.js-plotly-plot .main-svg').length > 0", timeout=30_000
            )
    finally:
        context.close()
    assert outside == []
    assert errors == []


def test_a_notebook_cell_that_raises_fails_the_build(tmp_path: Path) -> None:
    """mkdocs.yml's notebook settings (execute, allow_errors: false) on a notebook whose cell
    raises: the build stops with the cell's traceback, it does not render the error."""
    import json

    import yaml
    from mkdocs.utils.yaml import yaml_load

    env = {k: v for k, v in os.environ.items() if k != "UR5_DOCS_EXECUTE"}
    with (ROOT / "mkdocs.yml").open(encoding="utf-8") as f:
        plugins = yaml_load(f)["plugins"]
    (jupyter,) = [
        p["mkdocs-jupyter"] for p in plugins if isinstance(p, dict) and "mkdocs-jupyter" in p
    ]
    assert jupyter["execute"] is True and jupyter["allow_errors"] is False
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "index.md").write_text("# t\n", encoding="utf-8")
    cells = [
        {"cell_type": "markdown", "metadata": {}, "source": "# Broken"},
        {
            "cell_type": "code",
            "metadata": {},
            "execution_count": None,
            "outputs": [],
            "source": "1 / 0",
        },
    ]
    notebook = {
        "cells": cells,
        "metadata": {
            "kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"}
        },
        "nbformat": 4,
        "nbformat_minor": 5,
    }
    (tmp_path / "docs" / "broken.ipynb").write_text(json.dumps(notebook), encoding="utf-8")
    config = {"site_name": "t", "plugins": [{"mkdocs-jupyter": jupyter}]}
    (tmp_path / "mkdocs.yml").write_text(yaml.safe_dump(config), encoding="utf-8")
    done = mkdocs_build(tmp_path, env, 600)
    assert done.returncode != 0
    assert "ZeroDivisionError" in done.stdout + done.stderr
