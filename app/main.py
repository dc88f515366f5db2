"""App factory: routers, static dashboard, and the lifespan that owns the scene and workers."""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

import fastapi_offline
from fastapi import FastAPI, Request
from fastapi.middleware.cors import CORSMiddleware
from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html
from fastapi.responses import HTMLResponse
from fastapi.staticfiles import StaticFiles
from starlette.middleware.trustedhost import TrustedHostMiddleware

import ur5core

from .api import (
    analysis,
    analysis_map,
    analysis_run,
    assets,
    collision,
    controllers,
    dynamics,
    health,
    identification,
    kinematics,
    robot,
    runs,
    scenarios,
    scene,
    studies,
)
from .config import Settings, get_settings
from .errors import BodyLimitMiddleware, install_exception_handlers
from .guide import DEFAULT_GUIDE_DIR, GUIDE_URL, GuideFiles
from .hardening import AllowHeaderMiddleware, HeadMiddleware, SecurityHeadersMiddleware
from .jobs import JobTable
from .logging import AccessLogMiddleware
from .runs.service import RunService
from .schemas import MAX_BATCH
from .studies.service import StudyService

log = logging.getLogger("ur5studio")

STATIC_DIR = Path(__file__).resolve().parent.parent / "static"
# Swagger UI and ReDoc from an installed wheel: /docs loads nothing from the internet.
DOCS_ASSETS_DIR = Path(fastapi_offline.__file__).resolve().parent / "static"
DOCS_ASSETS_URL = "/docs-assets"


def create_app(settings: Settings | None = None) -> FastAPI:
    """A new UR5 Studio application for ``settings`` (the environment's by default)."""
    settings = settings or get_settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        app.state.scene = None
        # The run service first: the scene launches its runs through it.
        app.state.runs = RunService(settings)
        app.state.runs.start()
        app.state.studies = StudyService(settings)  # Dask starts on the first study
        app.state.studies.start()
        app.state.identification_jobs = JobTable(settings.queue_size)
        try:  # build the Pinocchio model before the first request
            app.state.robot.mass_matrix([0.0] * 6)
        except Exception:  # noqa: BLE001 (a warm-up; the endpoints report real errors)
            log.exception("could not build the dynamic model at start-up")
        try:
            if settings.scene_enabled:
                from .scene.gate import SceneAccess
                from .scene.server import SceneServer

                access = SceneAccess(
                    token=settings.api_token,
                    origins=tuple(settings.cors_origins),
                    api_port=settings.port,
                    allowed_hosts=tuple(settings.allowed_hosts),
                    header_timeout=settings.header_timeout,
                    max_connections=settings.max_connections,
                )
                app.state.scene = SceneServer(
                    host=settings.host, port=settings.scene_port, runs=app.state.runs, access=access
                )
                app.state.scene.start()
            yield
        finally:
            if app.state.scene is not None:
                app.state.scene.stop()
            app.state.studies.stop()
            app.state.identification_jobs.shutdown()
            app.state.runs.stop()

    app = FastAPI(
        title="UR5 Studio",
        version=ur5core.__version__,
        description="Kinematics, dynamics and control of the Universal Robots UR5.",
        lifespan=lifespan,
        docs_url=None,  # served below from local files
        redoc_url=None,
    )
    app.state.settings = settings
    app.state.robot = ur5core.UR5()
    app.state.runs = None
    app.state.studies = None
    install_exception_handlers(app)
    if settings.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origins,
            allow_methods=["GET", "POST", "DELETE"],
            allow_headers=["Authorization", "Content-Type", "Last-Event-ID"],
        )
    for module in (
        robot,
        kinematics,
        collision,
        dynamics,
        controllers,
        scenarios,
        runs,
        studies,
        analysis,
        identification,
        analysis_map,
        analysis_run,
    ):
        app.include_router(module.router)
    build_openapi = app.openapi

    def openapi() -> dict[str, object]:
        if app.openapi_schema is None:
            schema = runs.openapi_3_1(build_openapi())
            app.openapi_schema = document_limits(document_not_found(schema), settings)
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
    app.include_router(health.router)
    app.include_router(assets.router)
    app.include_router(scene.router)
    _install_docs(app)
    # The documentation site (app/guide.py); /docs stays the OpenAPI reference.
    app.mount(GUIDE_URL, GuideFiles(settings.guide_dir or DEFAULT_GUIDE_DIR), name="guide")
    app.add_middleware(BodyLimitMiddleware, max_bytes=settings.max_body_bytes)  # JSON 413
    app.add_middleware(AllowHeaderMiddleware, router=app.router)
    app.add_middleware(HeadMiddleware)
    app.add_middleware(SecurityHeadersMiddleware)
    if settings.allowed_hosts:  # a rebound DNS name reaches the server with a foreign Host
        app.add_middleware(TrustedHostMiddleware, allowed_hosts=settings.allowed_hosts)
    app.add_middleware(AccessLogMiddleware)  # outermost: sees every request's final status
    static_dir = settings.static_dir or STATIC_DIR
    # The dashboard's files answer what no route matches at all. Not a mount at "/": a mount
    # matches every path fully, so it answered GET /api/fk (a POST route) with its own 404,
    # where the router answers a path that matches with another method 405 and its Allow.
    app.router.default = StaticFiles(directory=static_dir, html=True)
    return app


def document_not_found(schema: dict[str, Any]) -> dict[str, Any]:
    """Every operation with a path parameter (a run's id, an asset) may answer 404."""
    for path, item in schema.get("paths", {}).items():
        for op in item.values():
            if isinstance(op, dict) and "{" in path:
                op.setdefault("responses", {}).setdefault(
                    "404", {"description": "no such resource (detail says which)"}
                )
    scene_playback = schema.get("paths", {}).get("/api/scene/playback", {}).get("post")
    if scene_playback is not None:
        scene_playback["responses"].setdefault("404", {"description": "no such run"})
    return schema


def document_limits(schema: dict[str, Any], settings: Settings) -> dict[str, Any]:
    """The schema's batch bounds are the enforced ones: ``UR5_MAX_BATCH`` (the models carry
    the hard bound :data:`app.schemas.MAX_BATCH`, checked against the setting per request)."""
    enforced = min(settings.max_batch, MAX_BATCH)

    def walk(node: Any) -> None:
        if isinstance(node, dict):
            if node.get("maxItems") == MAX_BATCH:
                node["maxItems"] = enforced
            for value in node.values():
                walk(value)
        elif isinstance(node, list):
            for value in node:
                walk(value)

    walk(schema)
    return schema


def _install_docs(app: FastAPI) -> None:
    """``/docs`` (Swagger UI) and ``/redoc`` with their scripts served by the app itself."""
    app.mount(DOCS_ASSETS_URL, StaticFiles(directory=DOCS_ASSETS_DIR), name="docs-assets")

    @app.get("/docs", include_in_schema=False)
    async def swagger_ui(request: Request) -> HTMLResponse:
        root = request.scope.get("root_path", "")
        return get_swagger_ui_html(
            openapi_url=f"{root}{app.openapi_url}",
            title=f"{app.title} - API docs",
            swagger_js_url=f"{root}{DOCS_ASSETS_URL}/swagger-ui-bundle.js",
            swagger_css_url=f"{root}{DOCS_ASSETS_URL}/swagger-ui.css",
            swagger_favicon_url=f"{root}{DOCS_ASSETS_URL}/favicon.png",
        )

    @app.get("/redoc", include_in_schema=False)
    async def redoc(request: Request) -> HTMLResponse:
        root = request.scope.get("root_path", "")
        return get_redoc_html(
            openapi_url=f"{root}{app.openapi_url}",
            title=f"{app.title} - API reference",
            redoc_js_url=f"{root}{DOCS_ASSETS_URL}/redoc.standalone.js",
            redoc_favicon_url=f"{root}{DOCS_ASSETS_URL}/favicon.png",
            with_google_fonts=False,
        )
