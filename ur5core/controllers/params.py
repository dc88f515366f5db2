"""Declared, validated controller parameters.

A controller's parameters are a frozen dataclass deriving from :class:`ControllerParams` whose
fields are made with :func:`param`: each field carries its declaration (kind, bounds, unit,
description) in its metadata, so one class gives the defaults, the validation on
construction, the catalog entry (:class:`ParamInfo`) and the JSON Schema the API serves.

>>> from dataclasses import dataclass
>>> @dataclass(frozen=True)
... class Gains(ControllerParams):
...     kd: float = param(20.0, "float", 0.0, 1e4, "N m s/rad", "damping Kd")
>>> Gains.create({"kd": 5}).kd
5.0
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from .._validation import as_array
from ..errors import InvalidParameterError, UR5Error

__all__ = ["ControllerParams", "ParamInfo", "ParamKind", "param"]

F64 = NDArray[np.float64]
#: The kinds of parameter values: scalars, or vectors of 6 (joint space), 3 (task space) or
#: 36 (one per base parameter of the UR5's geometry, e.g. the adaptive laws' Gamma).
ParamKind = Literal["float", "int", "bool", "vector6", "vector3", "vector36"]

_VECTOR_LEN = {"vector6": 6, "vector3": 3, "vector36": 36}


@dataclass(frozen=True)
class ParamInfo:
    """One controller parameter: name, kind, default, bounds (inclusive), unit, description.

    Vector kinds bound every entry by ``minimum`` and ``maximum``.
    """

    name: str
    kind: ParamKind
    default: Any
    minimum: float | None
    maximum: float | None
    unit: str
    description: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly view (tuples as lists)."""
        d = dataclasses.asdict(self)
        if isinstance(d["default"], tuple):
            d["default"] = list(d["default"])
        return d

    def json_schema(self) -> dict[str, Any]:
        """The JSON Schema of this parameter's value."""
        desc = f"{self.description} [{self.unit}]" if self.unit else self.description
        bounds = {
            k: v for k, v in (("minimum", self.minimum), ("maximum", self.maximum)) if v is not None
        }
        if self.kind in _VECTOR_LEN:
            n = _VECTOR_LEN[self.kind]
            return {
                "type": "array",
                "items": {"type": "number", **bounds},
                "minItems": n,
                "maxItems": n,
                "default": list(self.default),
                "description": desc,
                # 36 numbers are not typed into a form: set through the API
                **({"x-form": "hidden"} if n > 6 else {}),
            }
        schema: dict[str, Any] = {
            "type": {"float": "number", "int": "integer", "bool": "boolean"}[self.kind],
            "default": self.default,
            "description": desc,
        }
        if self.kind != "bool":
            schema.update(bounds)
        return schema

    def validate(self, value: Any) -> Any:
        """``value`` converted to this parameter's kind, or :class:`InvalidParameterError`."""
        name = self.name
        if self.kind == "bool":
            if isinstance(value, bool | np.bool_):
                return bool(value)
            raise InvalidParameterError(f"parameter {name!r} must be a boolean, got {value!r}")
        if self.kind in _VECTOR_LEN:
            n = _VECTOR_LEN[self.kind]
            try:
                arr = as_array(value, name, (n,))
            except UR5Error as exc:
                raise InvalidParameterError(f"parameter {name!r}: {exc}") from None
            if arr.shape != (n,):
                raise InvalidParameterError(
                    f"parameter {name!r} must be a list of {n} numbers, got shape {arr.shape}"
                )
            self._check_range(arr)
            return tuple(float(x) for x in arr)
        if isinstance(value, bool | np.bool_) or not isinstance(
            value, int | float | np.integer | np.floating
        ):
            raise InvalidParameterError(f"parameter {name!r} must be a number, got {value!r}")
        if self.kind == "int":
            if not math.isfinite(float(value)) or float(value) != int(value):
                raise InvalidParameterError(f"parameter {name!r} must be an integer, got {value}")
            v: Any = int(value)
        else:
            v = float(value)
            if not math.isfinite(v):
                raise InvalidParameterError(f"parameter {name!r} must be finite, got {value!r}")
        self._check_range(np.array([v], dtype=float))
        return v

    def _check_range(self, arr: F64) -> None:
        lo = -math.inf if self.minimum is None else self.minimum
        hi = math.inf if self.maximum is None else self.maximum
        if np.any(arr < lo) or np.any(arr > hi):
            shown = arr.tolist() if arr.size > 1 else float(arr[0])
            raise InvalidParameterError(
                f"parameter {self.name!r} must lie in [{lo}, {hi}] {self.unit}, got {shown}"
            )


def param(  # noqa: PLR0917
    default: Any,
    kind: ParamKind,
    minimum: float | None,
    maximum: float | None,
    unit: str,
    description: str,
) -> Any:
    """A dataclass field of a :class:`ControllerParams` with its declaration in metadata."""
    meta = {
        "kind": kind,
        "minimum": minimum,
        "maximum": maximum,
        "unit": unit,
        "description": description,
    }
    return dataclasses.field(default=default, metadata=meta)


@dataclass(frozen=True)
class ControllerParams:
    """Base of the frozen parameter dataclasses; validates every field on construction."""

    def __post_init__(self) -> None:
        for info in self.declarations():
            object.__setattr__(self, info.name, info.validate(getattr(self, info.name)))

    @classmethod
    def declarations(cls) -> tuple[ParamInfo, ...]:
        """The :class:`ParamInfo` of every field, in declaration order."""
        out = []
        for f in dataclasses.fields(cls):
            m = f.metadata
            out.append(
                ParamInfo(
                    f.name,
                    m["kind"],
                    f.default,
                    m["minimum"],
                    m["maximum"],
                    m["unit"],
                    m["description"],
                )
            )
        return tuple(out)

    @classmethod
    def create(cls, values: Mapping[str, Any]) -> ControllerParams:
        """Validated parameters from a mapping; unknown names raise, naming them."""
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(values) - set(names))
        if unknown:
            raise InvalidParameterError(f"unknown parameter(s) {unknown}. Available: {names}")
        return cls(**values)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly values (tuples as lists)."""
        return {
            k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(self).items()
        }
