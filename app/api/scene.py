"""``/api/scene``: where the 3D scene is, and (later) commands to it from the dashboard."""

from __future__ import annotations

from fastapi import APIRouter, Request

router = APIRouter(prefix="/api/scene", tags=["scene"])


@router.get("")
def scene_info(request: Request) -> dict[str, object]:
    """The scene's port and the public URL browsers should use (null: same host, that port)."""
    scene = getattr(request.app.state, "scene", None)
    settings = request.app.state.settings
    return {
        "enabled": scene is not None,
        "port": getattr(scene, "port", None),
        "url": settings.scene_public_url,
    }
