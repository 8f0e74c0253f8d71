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


class Structure(NamedTuple):
    """Per-structure arrays (see :class:`~graspopt.ipm.symbolic.KKTPattern` for each)."""

    dims: I  #: (n, m, nz, nn)
    soc_start: I
    soc_dim: I
    a_rows: I  #: COO rows of A
    a_cols: I  #: COO columns of A
    q: F  #: (n,) linear cost
    Kp: I
    Ki: I
    perm: I
    sign: F
    pos_a: I
    pos_diag: I
    pos_soc: I
    pos_soc_ptr: I
    Lp: I
    Li: I
    rp_ptr: I
    rp_i: I
    rp_pos: I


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
    INFO: F  #: (B, 5) primal cost, dual cost, gap, primal and dual residual


def structure_of(pat: KKTPattern) -> Structure:
    """Return the kernel's :class:`Structure` of a pattern."""
    return Structure(
        pat.dims, pat.soc_start, pat.soc_dim, pat.prog.rows, pat.prog.cols, pat.prog.q, pat.Kp, pat.Ki,
        pat.perm, pat.sign, pat.pos_a, pat.pos_diag, pat.pos_soc, pat.pos_soc_ptr, pat.Lp, pat.Li,
        pat.rp_ptr, pat.rp_i, pat.rp_pos,
    )  # fmt: skip


def new_output(B: int, n: int, m: int) -> Output:
    """Zeroed outputs for ``B`` problems of ``n`` unknowns and ``m`` rows."""
    return Output(
        np.zeros((B, n)), np.zeros((B, m)), np.zeros((B, m)), np.zeros(B), np.zeros(B),
        np.zeros(B, np.int64), np.zeros(B, np.int64), np.zeros((B, 5)),
    )  # fmt: skip
