"""Dependencies of the routes, as ``Annotated[..., Depends()]`` aliases."""

from __future__ import annotations

import secrets
from typing import Annotated, Any

from fastapi import Depends, HTTPException, Request
from fastapi.responses import JSONResponse
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

import ur5core

from .config import Settings
from .errors import FieldError
from .runs.service import RunService

__all__ = [
    "RequireToken",
    "RobotDep",
    "RunsDep",
    "SettingsDep",
    "accepted",
    "app_service",
    "check_batch",
]


async def get_settings(request: Request) -> Settings:
    return request.app.state.settings  # type: ignore[no-any-return]


async def get_robot(request: Request) -> ur5core.UR5:
    return request.app.state.robot  # type: ignore[no-any-return]


def app_service(request: Request, attr: str, what: str) -> Any:
    """``request.app.state.<attr>``, made in the lifespan: a 503 "``what`` is not running"
    only outside it (an app that was never started)."""
    service = getattr(request.app.state, attr, None)
    if service is None:
        raise HTTPException(503, f"{what} is not running")
    return service


def accepted(view: dict[str, Any]) -> JSONResponse:
    """The 202 of a route that queued work: its view, ``Location`` its ``urls.self``."""
    return JSONResponse(view, status_code=202, headers={"Location": view["urls"]["self"]})


async def get_runs(request: Request) -> RunService:
    runs: RunService = app_service(request, "runs", "the run service")
    return runs


_bearer = HTTPBearer(auto_error=False, description="Needed only when UR5_API_TOKEN is set.")


async def require_token(
    request: Request,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
) -> None:
    """Endpoints that create or delete: ``Authorization: Bearer <UR5_API_TOKEN>`` if set."""
    token = request.app.state.settings.api_token
    if not token:
        return
    if credentials is None or credentials.scheme.lower() != "bearer":
        raise HTTPException(
            401,
            "this endpoint needs 'Authorization: Bearer <token>'",
            headers={"WWW-Authenticate": "Bearer"},
        )
    if not secrets.compare_digest(credentials.credentials.encode(), token.encode()):
        raise HTTPException(403, "invalid token")


def check_batch(n: int, settings: Settings, field: str = "q") -> None:
    """A 422 naming ``body.<field>`` when a batch has more than ``settings.max_batch`` items."""
    if n > settings.max_batch:
        raise FieldError(["body", field], f"at most {settings.max_batch} items per batch, got {n}")


SettingsDep = Annotated[Settings, Depends(get_settings)]
RobotDep = Annotated[ur5core.UR5, Depends(get_robot)]
RunsDep = Annotated[RunService, Depends(get_runs)]
RequireToken = Depends(require_token)
