"""``GET /api/controllers`` and ``/api/controllers/{id}``: the catalog, with parameter schemas."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Path

from ..errors import NotFoundError

router = APIRouter(prefix="/api/controllers", tags=["controllers"])

Id = Path(max_length=64, description="stable controller id, e.g. 'pd_gravity'")


def _describe(controller_id: str) -> dict[str, Any]:
    from ur5core import controllers

    if controller_id not in controllers.names():
        raise NotFoundError(
            f"no controller {controller_id!r}. Available: {list(controllers.names())}"
        )
    info = controllers.describe(controller_id)
    return {**info.to_dict(), "schema": info.json_schema(), "defaults": info.defaults()}


@router.get("")
def list_controllers() -> list[dict[str, Any]]:
    """Every controller: id, family, report section, law (LaTeX), parameters with their JSON
    schema (defaults, minimum, maximum), whether it is model based, what it follows."""
    from ur5core import controllers

    return [_describe(name) for name in controllers.names()]


@router.get("/{controller_id}")
def get_controller(controller_id: str = Id) -> dict[str, Any]:
    """One controller's description (404 for an unknown id)."""
    return _describe(controller_id)
