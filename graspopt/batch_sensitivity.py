"""Gradients of the optimal values of a whole :class:`~graspopt.GraspBatch`, as arrays.

The same envelope-theorem gradients as :func:`graspopt.sensitivities` (see there), computed for
every row at once from the kernel's primal-dual answers: no further solve and no per-row Python.
The conic entries' gradients ``z_r x_c`` (for ``A``) and ``-z_r`` (for ``b``) are mapped to the
numbers they are made of by two small matrices fixed per structure, then onto positions,
normals, friction coefficients, bounds and loads with the contact frames' derivatives,
vectorised over the batch.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .problem import ObjectiveKind, Structure

if TYPE_CHECKING:
    from .batch import BatchResult

__all__ = ["BatchSensitivities", "batch_sensitivities", "frame_derivatives"]

F = NDArray[np.float64]


@dataclass(frozen=True)
class BatchSensitivities:
    """Per-row gradients of the optimal value (NaN rows where the row is not optimal).

    Attributes are those of :class:`graspopt.Sensitivities` with a leading batch axis ``B``:
    ``objective`` (B,), ``positions`` and ``normals`` (B, k, 3), ``mu``, ``mu_t``, ``f_min``,
    ``f_max`` (B, k), ``f_ext``, ``r_ext``, ``m_ext`` (B, 3), ``strict`` (B,) bool.
    """

    objective: F
    positions: F
    normals: F
    mu: F
    mu_t: F
    f_min: F
    f_max: F
    f_ext: F
    r_ext: F
    m_ext: F
    strict: NDArray[np.bool_]


_SKEW = np.array(
    [[[0.0, 0, 0], [0, 0, -1], [0, 1, 0]], [[0, 0, 1], [0, 0, 0], [-1, 0, 0]], [[0, -1, 0], [1, 0, 0], [0, 0, 0]]]
)


@lru_cache(maxsize=64)
def _maps(st: Structure) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], F, F]:
    """Return the sums that map conic entries to their sources, fixed per structure.

    ``(order, starts, targets)``: the A entries sorted by source, where each source's run starts
    and which source it is (``np.add.reduceat`` then adds them up); the b map ``Mb`` (m, nb) and
    the coefficients of the sorted A entries.
    """
    from .backends._conic import program

    prog = program(st)
    order = np.argsort(prog.a_src, kind="stable")
    src = prog.a_src[order]
    starts = np.flatnonzero(np.r_[True, src[1:] != src[:-1]])
    N = st.n_contacts
    nb = 6 + 2 * N + 2
    Mb = np.zeros((prog.m, nb))
    Mb[np.arange(prog.m), prog.b_src] = prog.b_coef
    return order, starts, src[starts], Mb, prog.a_coef[order]


def frame_derivatives(n: F) -> F:
    """``d R / d n_j`` of the frames ``R = [n, t1, t2]`` built by :func:`graspopt.tangent_basis`.

    For a batch of unit normals (M, 3): shape (M, 3 [j], 3, 3).
    """
    M = n.shape[0]
    a = np.zeros((M, 3))
    a[np.arange(M), np.argmin(np.abs(n), axis=1)] = 1.0  # the axis tangent_basis uses
    c = np.cross(n, a)
    cn = np.linalg.norm(c, axis=1)[:, None]
    t1 = c / cn
    out = np.empty((M, 3, 3, 3))
    for j in range(3):
        d = np.zeros((M, 3))
        d[:, j] = 1.0
        dc = np.cross(d, a)
        dt1 = (dc - t1 * np.einsum("mi,mi->m", t1, dc)[:, None]) / cn
        dt2 = np.cross(d, t1) + np.cross(n, dt1)
        out[:, j] = np.stack([d, dt1, dt2], axis=2)
    return out


def batch_sensitivities(result: BatchResult) -> BatchSensitivities:
    """Return the gradients of every row's optimal value (see :class:`BatchSensitivities`)."""
    from .backends._conic import program

    gb = result.batch
    st = gb.structure
    prog = program(st)
    nx, N = st.n_vars, st.n_contacts
    B = len(result.status)
    ok = result.ok
    x, z = result.conic
    A_vals, b = result.conic_data
    order, starts, targets, Mb, coef = _maps(st)
    sign = -1.0 if st.objective is ObjectiveKind.MAX_MARGIN else 1.0
    na = 6 * nx + 4 * N + 1
    g_src = np.zeros((B, na))
    # np.take gathers columns several times faster than fancy indexing
    terms = coef * np.take(z, prog.rows[order], axis=1) * np.take(x, prog.cols[order], axis=1)
    g_src[:, targets] = sign * np.add.reduceat(terms, starts, axis=1)
    g_b = sign * (-(z @ Mb))
    gG = g_src[:, : 6 * nx].reshape(B, 6, nx)
    o = 6 * nx
    mu_g, mut_g, imu_g, imut_g = (g_src[:, o + q * N : o + (q + 1) * N] for q in range(4))
    mu, mut = np.asarray(gb.mu), np.asarray(gb.mu_t)
    pos_in, nrm_in = np.asarray(gb.positions), np.asarray(gb.normals)
    R = result.frames  # (B, N, 3, 3)
    off = np.array(st.offsets)
    cols = off[:, None] + np.arange(3)[None, :]  # (N, 3) columns of each contact's force
    Gc = np.take(gG, cols.ravel(), axis=2).reshape(B, 6, N, 3).transpose(0, 2, 1, 3)  # (B, N, 6, 3)
    Gf, Gm = Gc[:, :, :3], Gc[:, :, 3:]  # rows a, columns c
    # d value / d r_i[j] = sum_ac Gm[a, c] (e_j x R[:, c])_a
    T = np.matmul(Gm, R.transpose(0, 1, 3, 2)).reshape(B * N, 9)  # sum_c Gm[a, c] R[b, c]
    pos = (T @ _SKEW.reshape(3, 9).T).reshape(B, N, 3)
    # d value / d n_i[j] = sum Gf . dR_j + sum_c Gm[:, c] . (r x dR_j[:, c]) (+ the torsion column)
    dR = frame_derivatives(nrm_in.reshape(B * N, 3)).reshape(B, N, 3, 3, 3)
    W = Gf + np.cross(Gm, pos_in[:, :, :, None], axisa=2, axisb=2, axisc=2)
    nrm = np.matmul(dR.reshape(B * N, 3, 9), W.reshape(B * N, 9, 1)).reshape(B, N, 3)
    tor = np.array([m.has_torsion for m in st.models])
    if tor.any():
        ti = np.flatnonzero(tor)
        nrm[:, ti] += gG[:, 3:, off[ti] + 3].transpose(0, 2, 1)
    nrm -= np.einsum("nkj,nkj->nk", nrm, nrm_in)[:, :, None] * nrm_in
    with np.errstate(divide="ignore", invalid="ignore"):
        dmu = mu_g - np.where(mu > 0, imu_g / np.where(mu > 0, mu, 1.0) ** 2, 0.0)
        dmut = mut_g - np.where(mut > 0, imut_g / np.where(mut > 0, mut, 1.0) ** 2, 0.0)
    lam_f, lam_m = g_b[:, :3], g_b[:, 3:6]
    f_ext, r_ext = np.asarray(gb.f_ext), np.asarray(gb.r_ext)
    d_fext = -lam_f - np.cross(lam_m, r_ext)
    d_rext = -np.cross(f_ext, lam_m)
    d_mext = -lam_m
    fmin = g_b[:, 6 : 6 + N]
    fmax = np.where(np.array(st.upper)[None, :], g_b[:, 6 + N : 6 + 2 * N], 0.0)
    # strict complementarity per row (as sensitivities checks it)
    s = b.copy()
    rows_order = np.argsort(prog.rows, kind="stable")
    rr = prog.rows[rows_order]
    rstarts = np.flatnonzero(np.r_[True, rr[1:] != rr[:-1]])
    ax = np.take(A_vals, rows_order, axis=1) * np.take(x, prog.cols[rows_order], axis=1)
    s[:, rr[rstarts]] -= np.add.reduceat(ax, rstarts, axis=1)
    strict = np.ones(B, bool)
    r = 0
    for kind, dim in prog.cones:
        if kind == "nonneg":
            strict &= np.all(s[:, r : r + dim] + z[:, r : r + dim] > 1e-7, axis=1)
        elif kind == "soc":
            strict &= np.linalg.norm(s[:, r : r + dim], axis=1) + np.linalg.norm(z[:, r : r + dim], axis=1) > 1e-7
        r += dim

    def rows(a: F) -> F:
        return np.where(ok.reshape((B,) + (1,) * (a.ndim - 1)), a, np.nan)

    return BatchSensitivities(
        rows(result.objective),
        rows(pos),
        rows(nrm),
        rows(dmu),
        rows(dmut),
        rows(fmin),
        rows(fmax),
        rows(d_fext),
        rows(d_rext),
        rows(d_mext),
        strict & ok,
    )
