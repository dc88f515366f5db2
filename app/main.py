"""App factory: routers, static dashboard, and the lifespan that owns the scene and workers."""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles

from .api import assets, health, scene
from .config import Settings, get_settings

log = logging.getLogger("ur5studio")

STATIC_DIR = Path(__file__).resolve().parent.parent / "static"


def create_app(settings: Settings | None = None) -> FastAPI:
    """A new UR5 Studio application for ``settings`` (the environment's by default)."""
    settings = settings or get_settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        app.state.scene = None
        if settings.scene_enabled:
            from .scene.server import SceneServer

            app.state.scene = SceneServer(host=settings.host, port=settings.scene_port)
            app.state.scene.start()
        try:
            yield
        finally:
            if app.state.scene is not None:
                app.state.scene.stop()

    app = FastAPI(
        title="UR5 Studio",
        version="0.1.0",
        description="Kinematics, dynamics and control of the Universal Robots UR5.",
        lifespan=lifespan,
    )
    app.state.settings = settings
    app.include_router(health.router)
    app.include_router(assets.router)
    app.include_router(scene.router)
    app.mount("/", StaticFiles(directory=STATIC_DIR, html=True), name="static")
    return app
