"""``GET /api/scenarios`` and ``/api/scenarios/{id}``: the report's experiments as presets."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Path

from .._json import plain
from ..errors import NotFoundError

router = APIRouter(prefix="/api/scenarios", tags=["scenarios"])


def _get(scenario_id: str) -> dict[str, Any]:
    from ur5core import scenarios

    if scenario_id not in scenarios.names():
        raise NotFoundError(f"no scenario {scenario_id!r}. Available: {list(scenarios.names())}")
    return plain(scenarios.get(scenario_id).to_dict())  # type: ignore[no-any-return]


@router.get("")
def list_scenarios() -> list[dict[str, Any]]:
    """Every experiment of the report: id (its section), controller, gains, duration, ..."""
    from ur5core import scenarios

    return [_get(name) for name in scenarios.names()]


@router.get("/{scenario_id}")
def get_scenario(
    scenario_id: str = Path(max_length=32, description="e.g. '4.1.2'"),
) -> dict[str, Any]:
    """One experiment (404 for an unknown id); launch it with ``POST /api/runs``."""
    return _get(scenario_id)
