"""Front-end libraries served from installed wheels (nothing loads from the internet)."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from fastapi import APIRouter, HTTPException
from fastapi.responses import FileResponse

router = APIRouter(prefix="/vendor", tags=["assets"], include_in_schema=False)


@lru_cache
def _plotly_js() -> Path:
    import plotly

    return Path(plotly.__file__).resolve().parent / "package_data" / "plotly.min.js"


@router.get("/plotly.min.js")
def plotly_js() -> FileResponse:
    """plotly.js from the ``plotly`` wheel."""
    path = _plotly_js()
    if not path.is_file():
        raise HTTPException(404, "plotly.min.js is not in the installed plotly package")
    return FileResponse(path, media_type="text/javascript")
