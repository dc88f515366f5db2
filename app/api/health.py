"""``GET /api/health``: liveness and what the service is running."""

from __future__ import annotations

from fastapi import APIRouter, Request

import ur5core

router = APIRouter(prefix="/api", tags=["health"])


@router.get("/health")
def health(request: Request) -> dict[str, object]:
    """Whether the service is up, its version and the scene's port."""
    scene = getattr(request.app.state, "scene", None)
    return {
        "status": "ok",
        "version": ur5core.__version__,
        "scene_port": getattr(scene, "port", None),
    }
