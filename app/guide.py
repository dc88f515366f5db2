"""``/guide/``: the documentation site (built by ``make docs`` into ``site/``), served offline.

Where the built site is: ``UR5_GUIDE_DIR``, by default the checkout's ``site/`` (the image sets
``/app/site``, built in its builder stage). The folder is looked up on every request, so a site
built while the service runs appears without a restart. While it holds no ``index.html``,
every ``/guide/`` path answers 404 with a page that says how to build it (``make docs``), not a
500 and not a bare "Not Found". The page does not show the folder (a server's paths are not a
client's business): the server's log names it, once per process until the site appears.
"""

from __future__ import annotations

import logging
from html import escape
from pathlib import Path
from typing import Any

from starlette.responses import HTMLResponse
from starlette.staticfiles import StaticFiles

__all__ = ["DEFAULT_GUIDE_DIR", "GUIDE_URL", "GuideFiles", "not_built_page"]

GUIDE_URL = "/guide"
#: The checkout's ``site/`` (mkdocs.yml's ``site_dir``), beside ``app/``.
DEFAULT_GUIDE_DIR = Path(__file__).resolve().parent.parent / "site"

log = logging.getLogger("ur5studio.guide")


def not_built_page(root_path: str = "") -> str:
    """The page ``/guide/`` answers while no built site is found (``root_path``: the prefix of
    a proxy, for the link to ``/docs``)."""
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>UR5 Studio - guide not built</title></head>
<body style="font-family: sans-serif; max-width: 44em; margin: 3em auto; line-height: 1.5">
<h1>The guide is not built</h1>
<p>The documentation site is served here once it is built, and no built site was found in
the folder the server looks in (the setting <code>UR5_GUIDE_DIR</code>; the server's log
names it).</p>
<p>Build it from the checkout with</p>
<pre>make docs</pre>
<p>(or <code>pip install -e ".[docs]"</code> and <code>mkdocs build</code>), which writes
<code>site/</code>; <code>make run</code> builds it when it is missing. Then reload this page.
The API's own reference does not need it: <a href="{escape(root_path)}/docs">/docs</a>.</p>
</body></html>
"""


class GuideFiles:
    """ASGI app of the mount: the built site's files, or :func:`not_built_page` (404)."""

    def __init__(self, directory: Path) -> None:
        self.directory = Path(directory)
        self._files: StaticFiles | None = None
        self._logged = False  # whether the log has said where no site was found

    def built(self) -> bool:
        """Whether the folder holds a built site (its ``index.html``)."""
        return (self.directory / "index.html").is_file()

    async def __call__(self, scope: dict[str, Any], receive: Any, send: Any) -> None:
        if scope["type"] == "http" and not self.built():
            if not self._logged:
                self._logged = True
                log.warning("/guide/: no built site in %s (make docs builds it)", self.directory)
            response = HTMLResponse(
                not_built_page(scope.get("root_path", "")),
                status_code=404,
                headers={"Cache-Control": "no-store"},
            )
            await response(scope, receive, send)
            return
        if self._files is None:
            self._files = StaticFiles(directory=self.directory, html=True)
        await self._files(scope, receive, send)
