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

__all__ = [
    "Batch", "Output", "Packed", "Structure", "Work", "new_output", "new_output_one", "new_work_one", "pack",
    "structure_of", "work_sizes",
]  # fmt: skip

F64 = NDArray[np.float64]
I = NDArray[np.int64]  # noqa: E741
U = NDArray[np.uint64]


class Structure(NamedTuple):
    """Per-structure arrays (see :class:`~graspopt.ipm.symbolic.KKTPattern` for each).

    The arrays used only as indices are unsigned (``uint64``): numba then emits no wrap-around
    test for negative indices on each access (the LDL' and the solves are index-bound). Never
    mix them with signed integers in arithmetic (numba would make the sum a float).
    """

    dims: I  #: (n, m, nz, nn)
    soc_start: I
    soc_dim: I
    a_rows: U  #: COO rows of A
    a_cols: U  #: COO columns of A
    q: F64  #: (n,) linear cost
    Kp: U
    Ki: U
    perm: U
    sign: F64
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

    The entry unboxes each array it is given (a Python attribute lookup and a memory-info
    record each), on every one-problem call; packed, the kernel cuts them out again as views
    (:func:`graspopt.ipm.kernel.unpack`: no copies). ``cut[2 k], cut[2 k + 1]`` are the bounds
    of field ``k`` (in :class:`Structure` order) in the array of its dtype.
    """

    cut: I  #: (38,) start and stop of each field in its array
    ints: I  #: the int64 fields, end to end
    uints: U  #: the uint64 fields
    floats: F64  #: the float64 fields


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

    A_vals: F64
    B_vals: F64
    P_vals: F64
    warm: NDArray[np.bool_]  #: (B,) start from X0, S0, Z0
    X0: F64  #: (B, n)
    S0: F64  #: (B, m)
    Z0: F64  #: (B, m)


class Output(NamedTuple):
    """What the engines write for each problem (unscaled homogeneous-embedding iterates)."""

    X: F64  #: (B, n)
    S: F64  #: (B, m)
    Z: F64  #: (B, m)
    TAU: F64  #: (B,)
    KAPPA: F64  #: (B,)
    STATUS: I  #: (B,) codes of :data:`~graspopt.ipm.settings.STATUS_NAMES`
    ITERS: I  #: (B,)
    INFO: F64  #: (B, 5) primal cost, dual cost, gap, primal residual (rows relative to max(1, |b_i|)), dual residual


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


def new_output_one(n: int, m: int) -> tuple[Output, F64]:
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


#: rows of the kernel's per-lane scalars (one number per lane each: tau, kappa, step sizes, norms, ...)
N_SCALARS = 29


def work_sizes(n: int, m: int, n_ki: int, n_li: int, n_a: int, n_soc: int) -> tuple[int, ...]:
    """Rows of the kernel's 34 work arrays, in the kernel's order, then of its per-lane scalars.

    ``n`` unknowns, ``m`` rows, ``n_ki`` entries of the KKT pattern, ``n_li`` of L, ``n_a`` of A,
    ``n_soc`` second-order cones. Plain arithmetic: the compiled kernel runs this same function
    (so the one-lane workspace a caller allocates from it is the one the kernel cuts up).
    """
    nk = n + m
    return (
        n_ki, max(n_li, 1), nk, nk, nk, nk, nk, nk, nk, nk, nk, nk, m, n, n, m, m, n, m, n, n, m,
        max(n_soc, 1), m, n, m, m, m, m, m, m, m, 4, n, N_SCALARS,
    )  # fmt: skip


class Work(NamedTuple):
    """Workspace of the one-lane kernel, allocated by its caller and kept (:func:`new_work_one`).

    The one-lane entry point allocates nothing and runs without numba's reference counting;
    it zeroes the workspace at every call (a solve starts from nothing it kept).
    """

    cut: I  #: (36,) bounds of each work array's rows in ``floats`` (:func:`work_sizes` order)
    floats: F64  #: (rows, 1) the work arrays and the scalars' rows, end to end
    flags: NDArray[np.bool_]  #: (3, 1)
    ints: I  #: (3, 1)


def new_work_one(pk: Packed) -> Work:
    """Return a zeroed one-lane :class:`Work` for the structure packed in ``pk``."""
    c = pk.cut
    size = [int(c[2 * k + 1] - c[2 * k]) for k in range(len(Structure._fields))]
    field = Structure._fields.index
    n, m = (int(v) for v in pk.ints[c[0] : c[0] + 2])  # dims = (n, m, nz, nn), the first int field
    rows = work_sizes(n, m, size[field("Ki")], size[field("Li")], size[field("a_rows")], size[field("soc_start")])
    cut = np.concatenate([[0], np.cumsum(rows)]).astype(np.int64)
    return Work(cut, np.zeros((int(cut[-1]), 1)), np.zeros((3, 1), np.bool_), np.zeros((3, 1), np.int64))
