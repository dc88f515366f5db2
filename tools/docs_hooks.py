"""MkDocs hooks of the documentation site (``hooks:`` in mkdocs.yml), besides the figures.

- :func:`on_config`: the nav's ``Tutorials`` section lists every ``docs/tutorials/*.ipynb``
  (sorted by file name, so a numeric prefix orders them; titles are the notebooks' first
  heading), so a new notebook needs no edit of mkdocs.yml; with none the section is dropped.
- :func:`on_post_page`: the notebook pages' ``<script src="http...">`` tags are removed.
  nbconvert's template loads MathJax and Mermaid from a CDN; the site is served offline at
  ``/guide/`` and must load nothing from the internet (tests/docs check every built page).
  Notebook math then shows as its TeX source.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

TUTORIALS_TITLE = "Tutorials"
_EXTERNAL_SCRIPT = re.compile(r"<script\b[^>]*\bsrc=[\"']https?://[^>]*>\s*</script>", re.I)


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
    return config


def strip_external_scripts(html: str) -> str:
    """``html`` without the script tags that load from ``http(s)://``."""
    return _EXTERNAL_SCRIPT.sub("", html)


def on_post_page(output: str, page: Any, config: Any) -> str:
    """Notebook pages without their CDN scripts (see the module docstring)."""
    if page.file.src_uri.endswith(".ipynb"):
        return strip_external_scripts(output)
    return output
