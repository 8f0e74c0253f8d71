"""Boundary checks of the arrays a :class:`~graspopt.GraspBatch` and a native batch are built from.

Every entry is checked where it enters: a NaN, an infinity where none is allowed, a value
below its lower bound or a normal that is not a unit vector raise
:class:`~graspopt.ParameterError` naming the array and the first bad index;
:func:`finite_rows` tells which rows of the native backend's batch arrays are all finite (such
a row is not solved, the others are).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .contact import NORMAL_TOLERANCE, row_norms
from .errors import ParameterError, ShapeError

__all__ = ["checked_array", "finite_rows", "unit_rows"]


def checked_array(
    name: str, value: ArrayLike, shape: tuple[int, ...], low: float | None = None, inf_ok: bool = False
) -> NDArray[np.float64]:
    """Return ``value`` as a float array broadcast to ``shape``; every entry checked."""
    if value is None or isinstance(value, (str, bytes)):
        raise ParameterError(name, type(value).__name__, "a real array")
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise ParameterError(name, type(value).__name__, f"a real array broadcastable to {shape}") from None
    try:
        a = np.broadcast_to(a, shape)
    except ValueError:
        raise ShapeError(name, f"array of shape {a.shape}", f"shape {shape} (or broadcastable to it)") from None
    bad = np.isnan(a) | (np.isinf(a) & (not inf_ok or a < 0))
    if low is not None:
        bad |= a < low
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        allowed = ("a finite real" if not inf_ok else "a real or inf") + (f" >= {low}" if low is not None else "")
        raise ParameterError(f"{name}{list(idx)}", float(a[idx]), allowed)
    return a


def unit_rows(name: str, value: ArrayLike, shape: tuple[int, ...]) -> NDArray[np.float64]:
    """Return ``value`` (unit vectors along the last axis, shape ``shape``) checked and renormalised."""
    a = checked_array(name, value, shape)
    norm = row_norms(a)
    off = np.abs(norm - 1.0) > NORMAL_TOLERANCE
    if off.any():
        idx = tuple(int(i) for i in np.argwhere(off)[0])
        raise ParameterError(
            f"{name}{list(idx)}", a[idx].tolist(), f"a unit vector (|n| within {NORMAL_TOLERANCE} of 1)"
        )
    return a / norm[..., None]


def finite_rows(*arrays: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Whether every number of each row of the ``(B, k)`` arrays is finite, shape (B,).

    One sum first: it is finite only if every number is (a NaN or an infinity stays in any sum);
    only when it is not (a non-finite number, or finite ones overflowing) are the rows tested one
    by one. A 10 000-row batch: 1.4 -> 0.4 ms, twice a call.
    """
    B = arrays[0].shape[0]
    with np.errstate(over="ignore", invalid="ignore"):  # (overflow and inf - inf are expected here)
        total = sum(float(a.sum()) for a in arrays)
    if math.isfinite(total):
        return np.ones(B, np.bool_)
    good = np.ones(B, np.bool_)
    for a in arrays:
        good &= np.isfinite(a).all(1)
    return good
