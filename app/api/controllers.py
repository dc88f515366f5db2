"""``GET /api/controllers`` and ``/api/controllers/{id}``: the catalog, with parameter schemas."""

from __future__ import annotations

from functools import cache
from typing import Any

from fastapi import APIRouter, Path

from ..errors import NotFoundError

router = APIRouter(prefix="/api/controllers", tags=["controllers"])

Id = Path(max_length=64, description="stable controller id, e.g. 'pd_gravity'")


@cache
def _catalog() -> dict[str, dict[str, Any]]:
    """Every controller's description, built once: ur5core's registry is fixed."""
    from ur5core import controllers

    return {
        info.id: {**info.to_dict(), "schema": info.json_schema(), "defaults": info.defaults()}
        for info in controllers.catalog()
    }


@router.get("")
def list_controllers() -> list[dict[str, Any]]:
    """Every controller: id, family, report section, law (LaTeX), parameters with their JSON
    schema (defaults, minimum, maximum), whether it is model based, what it follows."""
    return list(_catalog().values())


@router.get("/{controller_id}")
def get_controller(controller_id: str = Id) -> dict[str, Any]:
    """One controller's description (404 for an unknown id)."""
    catalog = _catalog()
    if controller_id not in catalog:
        raise NotFoundError(f"no controller {controller_id!r}. Available: {list(catalog)}")
    return catalog[controller_id]
