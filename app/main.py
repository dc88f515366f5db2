"""App factory: routers, static dashboard, and the lifespan that owns the scene and workers."""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware
from fastapi.staticfiles import StaticFiles

import ur5core

from .api import assets, controllers, dynamics, health, kinematics, robot, runs, scenarios, scene
from .config import Settings, get_settings
from .errors import install_exception_handlers
from .runs.service import RunService

log = logging.getLogger("ur5studio")

STATIC_DIR = Path(__file__).resolve().parent.parent / "static"


def create_app(settings: Settings | None = None) -> FastAPI:
    """A new UR5 Studio application for ``settings`` (the environment's by default)."""
    settings = settings or get_settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        app.state.scene = None
        # The run service first: the scene launches its runs through it.
        app.state.runs = RunService(settings)
        app.state.runs.start()
        try:  # build the Pinocchio model before the first request
            app.state.robot.mass_matrix([0.0] * 6)
        except Exception:  # noqa: BLE001 (a warm-up; the endpoints report real errors)
            log.exception("could not build the dynamic model at start-up")
        try:
            if settings.scene_enabled:
                from .scene.server import SceneServer

                app.state.scene = SceneServer(
                    host=settings.host, port=settings.scene_port, runs=app.state.runs
                )
                app.state.scene.start()
            yield
        finally:
            if app.state.scene is not None:
                app.state.scene.stop()
            app.state.runs.stop()

    app = FastAPI(
        title="UR5 Studio",
        version="0.1.0",
        description="Kinematics, dynamics and control of the Universal Robots UR5.",
        lifespan=lifespan,
        max_body_size=settings.max_body_bytes,
    )
    app.state.settings = settings
    app.state.robot = ur5core.UR5()
    app.state.runs = None
    install_exception_handlers(app)
    if settings.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origins,
            allow_methods=["GET", "POST", "DELETE"],
            allow_headers=["Authorization", "Content-Type", "Last-Event-ID"],
        )
    for module in (robot, kinematics, dynamics, controllers, scenarios, runs):
        app.include_router(module.router)
    build_openapi = app.openapi

    def openapi() -> dict[str, object]:
        if app.openapi_schema is None:
            app.openapi_schema = runs.openapi_3_1(build_openapi())
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
    app.include_router(health.router)
    app.include_router(assets.router)
    app.include_router(scene.router)
    static_dir = settings.static_dir or STATIC_DIR
    app.mount("/", StaticFiles(directory=static_dir, html=True), name="static")
    return app
