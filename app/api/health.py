"""``GET /api/health``: liveness and what the service is running."""

from __future__ import annotations

from fastapi import APIRouter, Request

import ur5core

router = APIRouter(prefix="/api", tags=["health"])


@router.get("/health")
async def health(request: Request) -> dict[str, object]:
    """Whether the service is up, its version, the scene's port and the run workers."""
    scene = getattr(request.app.state, "scene", None)
    runs = getattr(request.app.state, "runs", None)
    return {
        "status": "ok",
        "version": ur5core.__version__,
        "scene_port": getattr(scene, "port", None),
        "workers": None if runs is None else runs.workers_status(),
    }
