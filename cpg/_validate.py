"""Small validation helpers shared inside :mod:`cpg` (not public API)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import ParameterError, ShapeError


def positive(field: str, value: Any) -> float:
    """Return ``value`` as a float, raising unless it is finite and > 0."""
    x = finite(field, value, "> 0 and finite")
    if not x > 0.0:
        raise ParameterError(field, value, "> 0 and finite")
    return x


def nonnegative(field: str, value: Any) -> float:
    """Return ``value`` as a float, raising unless it is finite and >= 0."""
    x = finite(field, value, ">= 0 and finite")
    if not x >= 0.0:
        raise ParameterError(field, value, ">= 0 and finite")
    return x


def finite(field: str, value: Any, allowed: str = "a finite real number") -> float:
    """Return ``value`` as a float, raising unless it is a finite real number."""
    if isinstance(value, bool):
        raise ParameterError(field, value, allowed)
    try:
        x = float(value)
    except (TypeError, ValueError, OverflowError):
        raise ParameterError(field, value, allowed) from None
    if not math.isfinite(x):
        raise ParameterError(field, value, allowed)
    return x


def finite_array(field: str, value: ArrayLike, shape: tuple[int | None, ...]) -> NDArray[np.float64]:
    """Return ``value`` as a float64 array of ``shape`` (``None`` = any size), all finite."""
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise ParameterError(field, value, "a real array") from None
    if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
        want = "(" + ", ".join("any" if s is None else str(s) for s in shape) + ")"
        raise ShapeError(field, f"array of shape {arr.shape}", f"shape {want}")
    if not np.all(np.isfinite(arr)):
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise ParameterError(f"{field}{list(bad)}", arr[bad], "a finite real number")
    return arr
