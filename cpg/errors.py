"""Exceptions raised by the :mod:`cpg` package.

Every error the package raises on bad input derives from :class:`CPGError`, so a caller can
catch the whole family with one ``except`` clause. Errors about a parameter carry the field name
and the allowed range as attributes as well as in the message.
"""

from __future__ import annotations

from typing import Any

__all__ = ["CPGError", "MissingExtraError", "NumericalError", "ParameterError", "ShapeError", "StepTooLargeError"]


class CPGError(Exception):
    """Base class of every error raised by :mod:`cpg`."""


def _short(value: Any, limit: int = 80) -> str:
    """Return ``repr(value)``, cut to ``limit`` characters (a 5000-digit number stays readable)."""
    try:
        text = repr(value)
    except ValueError:  # an int beyond Python's digit limit for str()
        text = f"<{type(value).__name__} too large to print>"
    return text if len(text) <= limit else text[: limit - 5] + "...>"


class ParameterError(CPGError, ValueError):
    """A parameter is outside its allowed range.

    Parameters
    ----------
    field : str
        Name of the offending field, e.g. ``"tau"`` or ``"weights[0, 1]"``.
    value : Any
        The rejected value.
    allowed : str
        Human-readable description of the allowed range, e.g. ``"> 0 and finite"``.
    """

    def __init__(self, field: str, value: Any, allowed: str) -> None:
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field} = {_short(value)} is invalid: allowed {allowed}")


class ShapeError(ParameterError):
    """An array argument has the wrong shape."""


class StepTooLargeError(ParameterError):
    """The integration step is beyond the method's stability limit for the network's time constants."""


class NumericalError(CPGError, ArithmeticError):
    """An integration produced non-finite numbers (reported, never returned as a result)."""


class MissingExtraError(CPGError, ImportError):
    """An optional dependency is not installed.

    The message names the pip extra that installs it.
    """

    def __init__(self, module: str, extra: str, purpose: str) -> None:
        self.module = module
        self.extra = extra
        super().__init__(
            f"{purpose} needs the optional package '{module}'; install it with: pip install 'graspopt[{extra}]'"
        )
