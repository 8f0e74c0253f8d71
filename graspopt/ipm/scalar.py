"""Maximum and minimum of two floats in the compiled kernel: numba's own ``max`` / ``min``, always inlined.

numba computes ``max(a, b)`` as ``b if b > a else a`` (and ``min`` with ``<``), through an
overload resolved at every call site (each a search of the templates registered for ``max``)
and compiled as a function of its own, which LLVM did not always inline into the lane loops.
These compute the same selects (a NaN in ``b`` is passed over, one in ``a`` kept: the same
bits), compiled once and inlined everywhere (:func:`~.jit.hot`).
"""

from __future__ import annotations

from .jit import hot

__all__ = ["fmax", "fmin"]


@hot
def fmax(a, b):
    """``max(a, b)`` of two floats, as numba computes it."""
    return b if b > a else a


@hot
def fmin(a, b):
    """``min(a, b)`` of two floats, as numba computes it."""
    return b if b < a else a
