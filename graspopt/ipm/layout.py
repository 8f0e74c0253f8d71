"""Named argument groups of the interior-point engines (plain NamedTuples; no numba here).

The compiled kernel (:mod:`.kernel`) and the numpy engine (:mod:`.numpy_engine`) take the same
three groups, built by the native adapter:

* :class:`Structure` -- the per-structure arrays of :class:`~graspopt.ipm.symbolic.KKTPattern`
  (shape and cone layout, KKT pattern, elimination order, LDL' pattern, where numbers go);
* :class:`Batch` -- the numbers of ``B`` problems and their optional warm starts;
* :class:`Output` -- the arrays the engines fill: iterates, status, iterations, info.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from .symbolic import KKTPattern

__all__ = ["Batch", "Output", "Structure", "new_output", "structure_of"]

F = NDArray[np.float64]
I = NDArray[np.int64]  # noqa: E741
U = NDArray[np.uint64]


class Structure(NamedTuple):
    """Per-structure arrays (see :class:`~graspopt.ipm.symbolic.KKTPattern` for each).

    The arrays used only as indices are unsigned (``uint64``): numba then emits no wrap-around
    test for negative indices on each access (the LDL' and the solves, 30-35 % faster). Never
    mix them with signed integers in arithmetic (numba would make the sum a float).
    """

    dims: I  #: (n, m, nz, nn)
    soc_start: I
    soc_dim: I
    a_rows: U  #: COO rows of A
    a_cols: U  #: COO columns of A
    q: F  #: (n,) linear cost
    Kp: U
    Ki: U
    perm: U
    sign: F
    pos_a: U
    pos_diag: U
    pos_soc: U
    pos_soc_ptr: I
    Lp: U
    Li: U
    rp_ptr: U
    rp_i: U
    rp_pos: U


class Batch(NamedTuple):
    """Numbers of ``B`` problems: A values (B, nnz), b (B, m), P diagonal (B, n), warm starts."""

    A_vals: F
    B_vals: F
    P_vals: F
    warm: NDArray[np.bool_]  #: (B,) start from X0, S0, Z0
    X0: F  #: (B, n)
    S0: F  #: (B, m)
    Z0: F  #: (B, m)


class Output(NamedTuple):
    """What the engines write for each problem (unscaled homogeneous-embedding iterates)."""

    X: F  #: (B, n)
    S: F  #: (B, m)
    Z: F  #: (B, m)
    TAU: F  #: (B,)
    KAPPA: F  #: (B,)
    STATUS: I  #: (B,) codes of :data:`~graspopt.ipm.settings.STATUS_NAMES`
    ITERS: I  #: (B,)
    INFO: F  #: (B, 5) primal cost, dual cost, gap, primal residual (rows relative to max(1, |b_i|)), dual residual


def structure_of(pat: KKTPattern) -> Structure:
    """Return the kernel's :class:`Structure` of a pattern (index arrays as ``uint64``)."""

    def u(a: NDArray[np.int64]) -> U:
        return np.ascontiguousarray(a, dtype=np.uint64)

    return Structure(
        pat.dims, pat.soc_start, pat.soc_dim, u(pat.prog.rows), u(pat.prog.cols), pat.prog.q, u(pat.Kp),
        u(pat.Ki), u(pat.perm), pat.sign, u(pat.pos_a), u(pat.pos_diag), u(pat.pos_soc), pat.pos_soc_ptr,
        u(pat.Lp), u(pat.Li), u(pat.rp_ptr), u(pat.rp_i), u(pat.rp_pos),
    )  # fmt: skip


def new_output(B: int, n: int, m: int) -> Output:
    """Zeroed outputs for ``B`` problems of ``n`` unknowns and ``m`` rows."""
    return Output(
        np.zeros((B, n)), np.zeros((B, m)), np.zeros((B, m)), np.zeros(B), np.zeros(B),
        np.zeros(B, np.int64), np.zeros(B, np.int64), np.zeros((B, 5)),
    )  # fmt: skip
