"""MkDocs hooks of the documentation site (``hooks:`` in mkdocs.yml), besides the figures.

- :func:`on_config`: the nav's ``Tutorials`` section lists every ``docs/tutorials/*.ipynb``
  (sorted by file name, so a numeric prefix orders them; titles are the notebooks' first
  heading), so a new notebook needs no edit of mkdocs.yml; with none the section is dropped.
- :func:`on_post_page`: the notebook pages' ``<script src="http...">`` tags are removed.
  nbconvert's template (and plotly's figure outputs) load MathJax and Mermaid from a CDN; the
  site is served offline at ``/guide/`` and must load nothing from the internet (tests/docs
  check every built page). Notebook math then shows as its TeX source.
- :func:`on_page_content`: the docstrings' Sphinx roles (``:func:`x```, which Markdown shows
  as ":func:" before the code) become cross-references where the name is a full
  ``ur5core.``/``app.`` path (mkdocs-autorefs links them; ``optional``: a name the reference
  does not document stays code, without a warning) and plain code otherwise.
- Plotly figures: the notebooks' kernels run with ``PLOTLY_RENDERER=notebook`` (unless set),
  so a figure's output carries HTML, not only plotly's JSON mimetype that nbconvert cannot
  render. That renderer inlines plotly.js (about 5 MB) in each notebook's first figure; the
  pages get one shared copy instead, ``assets/javascripts/plotly.min.js``, written from the
  installed plotly package (the same file the renderer inlines).
"""

from __future__ import annotations

import os
import posixpath
import re
from pathlib import Path
from typing import Any

TUTORIALS_TITLE = "Tutorials"
_EXTERNAL_SCRIPT = re.compile(r"<script\b[^>]*\bsrc=[\"']https?://[^>]*>\s*</script>", re.I)
# The renderer's inlined bundle: a script that starts with plotly.js's licence header.
_INLINE_PLOTLY = re.compile(r"<script[^>]*>\s*/\*\*\s*\*\s*plotly\.js v[^\n]*\n.*?</script>", re.S)
PLOTLY_ASSET = "assets/javascripts/plotly.min.js"
_ROLE = re.compile(r":(?:mod|func|class|meth|data|attr|exc|obj):<code>(~?)([\w.]+)(\(\))?</code>")


def tutorial_pages(docs_dir: Path) -> list[str]:
    """The notebooks of ``docs_dir/tutorials`` as nav paths, sorted by name."""
    return sorted(p.relative_to(docs_dir).as_posix() for p in docs_dir.glob("tutorials/*.ipynb"))


def on_config(config: Any) -> Any:
    """Fill (or drop) the nav's ``Tutorials`` section."""
    pages = tutorial_pages(Path(config["docs_dir"]))
    nav = []
    for entry in config["nav"] or []:
        if isinstance(entry, dict) and TUTORIALS_TITLE in entry:
            if pages:
                nav.append({TUTORIALS_TITLE: pages})
        else:
            nav.append(entry)
    config["nav"] = nav
    os.environ.setdefault("PLOTLY_RENDERER", "notebook")  # inherited by the notebooks' kernels
    return config


def strip_external_scripts(html: str) -> str:
    """``html`` without the script tags that load from ``http(s)://``."""
    return _EXTERNAL_SCRIPT.sub("", html)


def _role(m: re.Match[str]) -> str:
    short, name, call = m[1], m[2], m[3] or ""
    shown = f"<code>{name.rsplit('.', 1)[-1] if short else name}{call}</code>"
    if name.startswith(("ur5core.", "app.")):
        return f'<autoref identifier="{name}" optional>{shown}</autoref>'
    return shown


def resolve_roles(html: str) -> str:
    """``html`` with the Sphinx roles of docstrings replaced (see the module docstring)."""
    return _ROLE.sub(_role, html)


def on_page_content(html: str, page: Any, config: Any, files: Any) -> str:
    """The reference pages' Sphinx roles as cross-references or code."""
    if page.file.src_uri.startswith("reference/"):
        return resolve_roles(html)
    return html


def share_plotly(html: str, page_url: str) -> tuple[str, bool]:
    """``html`` with an inlined plotly.js replaced by the site's copy (relative to the page at
    ``page_url``), and whether there was one."""
    src = posixpath.relpath(PLOTLY_ASSET, posixpath.dirname(page_url) or ".")
    out, n = _INLINE_PLOTLY.subn(lambda _: f'<script src="{src}"></script>', html, count=1)
    return out, n > 0


def on_post_page(output: str, page: Any, config: Any) -> str:
    """Notebook pages without their CDN scripts, with the shared plotly.js."""
    if not page.file.src_uri.endswith(".ipynb"):
        return output
    output, used = share_plotly(strip_external_scripts(output), page.url)
    if used:
        _write_plotly(Path(config["site_dir"]))
    return output


def _write_plotly(site_dir: Path) -> None:
    """The installed plotly's bundle as :data:`PLOTLY_ASSET` (once per build)."""
    target = site_dir / PLOTLY_ASSET
    if not target.exists():
        from plotly.offline import get_plotlyjs

        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(get_plotlyjs(), encoding="utf-8")
