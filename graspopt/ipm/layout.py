"""Named argument groups of the interior-point engines (plain NamedTuples; no numba here).

The compiled kernel (:mod:`.kernel`) and the numpy engine (:mod:`.numpy_engine`) take the same
three groups, built by the native adapter:

* :class:`Structure` -- the per-structure arrays of :class:`~graspopt.ipm.symbolic.KKTPattern`
  (shape and cone layout, KKT pattern, elimination order, LDL' pattern, where numbers go); the
  compiled kernel takes them packed into four arrays (:class:`Packed`, :func:`pack`) and
  unpacks them into a :class:`Structure` of views;
* :class:`Batch` -- the numbers of ``B`` problems and their optional warm starts;
* :class:`Output` -- the arrays the engines fill: iterates, status, iterations, info.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from .symbolic import KKTPattern

__all__ = ["Batch", "Output", "Packed", "Structure", "new_output", "new_output_one", "pack", "structure_of"]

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


class Packed(NamedTuple):
    """The 19 arrays of a :class:`Structure` in four, as the compiled kernel's entry point takes them.

    The entry unboxes each array it is given (about 65 ns apiece: a Python attribute lookup and
    a memory-info record each), so 19 arrays cost about 1 us of every one-problem call; packed,
    the kernel cuts them out again as views (:func:`graspopt.ipm.kernel.unpack`: no copies).
    ``cut[2 k], cut[2 k + 1]`` are the bounds of field ``k`` (in :class:`Structure` order) in the
    array of its dtype.
    """

    cut: I  #: (38,) start and stop of each field in its array
    ints: I  #: the int64 fields, end to end
    uints: U  #: the uint64 fields
    floats: F  #: the float64 fields


def pack(st: Structure) -> Packed:
    """Return ``st`` packed (:class:`Packed`): each field copied into the array of its dtype."""
    parts: dict[str, list[NDArray[np.generic]]] = {"i": [], "u": [], "f": []}
    size = {"i": 0, "u": 0, "f": 0}
    cut = []
    for a in st:
        kind = a.dtype.kind
        if a.dtype not in (np.int64, np.uint64, np.float64) or a.ndim != 1:
            raise TypeError(f"Structure field of dtype {a.dtype}, {a.ndim}-d: pack() takes 1-d int64/uint64/float64")
        cut += [size[kind], size[kind] + a.size]
        size[kind] += a.size
        parts[kind].append(a)

    def join(kind: str, dtype: type) -> NDArray[Any]:  # (every part has the dtype already: checked above)
        return np.concatenate(parts[kind]) if parts[kind] else np.zeros(0, dtype)

    return Packed(np.array(cut, np.int64), join("i", np.int64), join("u", np.uint64), join("f", np.float64))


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


def new_output_one(n: int, m: int) -> tuple[Output, F]:
    """:func:`new_output` of one problem in two allocations (not eight; the one-problem path).

    Returns the outputs and the view of ``[x | s | z]`` (adjacent in one buffer). Every view is
    C-contiguous, so the kernel sees the types :func:`new_output` gives.
    """
    f = np.zeros(n + 2 * m + 7)
    i = np.zeros(2, np.int64)
    a, b, c = n + m, n + 2 * m, n + 2 * m + 1
    out = Output(
        f[:n].reshape(1, n), f[n:a].reshape(1, m), f[a:b].reshape(1, m), f[b:c], f[c : c + 1],
        i[:1], i[1:], f[c + 1 :].reshape(1, 5),
    )  # fmt: skip
    return out, f[:b]
