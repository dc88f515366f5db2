"""The one exception tree of ur5core.

Every error raised on bad input is a :class:`UR5Error`. The subclasses also derive from the
matching builtin (``ValueError``, ``KeyError``) so that generic handlers keep working.
A pose out of reach, a run that diverges or an ill-conditioned identification are *results*,
never exceptions.
"""

from __future__ import annotations

__all__ = [
    "InvalidParameterError",
    "NonFiniteError",
    "ShapeError",
    "UR5Error",
    "UnknownNameError",
]


class UR5Error(Exception):
    """Root of every error raised by ur5core."""


class ShapeError(UR5Error, ValueError):
    """An array has the wrong shape; the message names the expected one."""


class NonFiniteError(UR5Error, ValueError):
    """An array holds NaN or inf where finite numbers are required."""


class InvalidParameterError(UR5Error, ValueError):
    """A parameter is outside its valid range or of the wrong kind."""


class UnknownNameError(UR5Error, KeyError):
    """A controller, scenario or other id does not exist; the message lists the valid ones."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""
