"""JSON-safe copies of numpy values, shared by the routers and the run service.

JSON has no NaN or infinity: they become ``null``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["nested", "plain"]


def nested(a: NDArray[Any]) -> Any:
    """``a`` as nested lists; NaN becomes ``None`` (JSON null)."""
    if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
        obj = a.astype(object)
        obj[~np.isfinite(a)] = None
        return obj.tolist()
    return a.tolist()


def plain(value: Any) -> Any:
    """JSON-safe deep copy: numpy to Python, non-finite floats to None, objects with
    ``to_dict`` to dicts, enums to their string value."""
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return nested(value) if value.dtype.kind in "biuf" else plain(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if hasattr(value, "to_dict"):
        return plain(value.to_dict())
    if hasattr(value, "value") and isinstance(value.value, str):
        return value.value
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
