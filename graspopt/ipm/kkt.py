"""KKT assembly, multiply and refined solve of the compiled kernel, lane-wise."""

from __future__ import annotations

import math

from .cones import apply_h
from .jit import hot, inner
from .ldl import ldl_solve
from .scalar import fmax

# ----------------------------------------------------------------------------------------
# KKT assembly, multiply and refined solve


@hot
def fill_h(tag, Kx, n, cones, scaling, pos, reg):
    """Write -(H + reg) into the row block of the KKT values.

    ``cones = (nz, nn, soc_start, soc_dim)``, ``scaling = (w, eta)``, ``pos = (pos_diag,
    pos_soc, pos_soc_ptr)``.
    """
    nz, nn, soc_start, soc_dim = cones
    w, eta = scaling
    pos_diag, pos_soc, pos_soc_ptr = pos
    L = len(tag)
    for i in range(nz):
        for lane in range(L):
            Kx[pos_diag[n + i], lane] = -reg
    for i in range(nz, nz + nn):
        pd = pos_diag[n + i]
        for lane in range(L):
            Kx[pd, lane] = -(w[i, lane] * w[i, lane] + reg)
    for c in range(soc_start.size):
        r, dd = soc_start[c], soc_dim[c]
        k = pos_soc_ptr[c]
        for i in range(dd):
            pd = pos_diag[n + r + i]
            jsg = -1.0 if i == 0 else 1.0
            for lane in range(L):
                e2 = eta[c, lane] * eta[c, lane]
                Kx[pd, lane] = -(e2 * (2.0 * w[r + i, lane] * w[r + i, lane] + jsg) + reg)
            for j in range(i + 1, dd):
                ps = pos_soc[k]
                for lane in range(L):
                    Kx[ps, lane] = -eta[c, lane] * eta[c, lane] * 2.0 * w[r + i, lane] * w[r + j, lane]
                k += 1


@inner
def kkt_mul(tag, v, out, kkt, tmp):
    """Out = [P, A'; A, -H] v (unregularised); ``kkt`` as in :func:`refine`."""
    n, m, a_rows, a_cols, pos_a, Kx, pv, nz, nn, soc_start, soc_dim, w, eta = kkt
    L = len(tag)
    for j in range(n):
        for lane in range(L):
            out[j, lane] = pv[j, lane] * v[j, lane]
    apply_h(tag, v[n:], out[n:], nz, nn, soc_start, soc_dim, w, eta, tmp)
    for r in range(n, n + m):
        for lane in range(L):
            out[r, lane] = -out[r, lane]
    vr, outr = v[n:], out[n:]  # the row block (A's row indices are unsigned: no n + r)
    for k in range(a_rows.size):
        r, c, pa = a_rows[k], a_cols[k], pos_a[k]
        for lane in range(L):
            out[c, lane] += Kx[pa, lane] * vr[r, lane]
            outr[r, lane] += Kx[pa, lane] * v[c, lane]


@hot
def refined_solve(tag, pat, kkt, rhs, out, work, ir, need):  # noqa: D103
    """Solve the factorised KKT system, then :func:`refine` the lanes with ``need``."""
    nk, Lp, Li, Lx, Di, perm = pat
    ldl_solve(tag, nk, Lp, Li, Lx, Di, perm, rhs, out, work[0])
    refine(tag, pat, kkt, rhs, out, work, ir, need)


@inner
def refine(tag, pat, kkt, rhs, out, work, ir, need):  # noqa: D103
    """Refine ``out`` against the unregularised matrix in the lanes with ``need``.

    The static regularisation alone perturbs a solve by about its size relative to the
    pivots, far below what the iteration notices, so refinement is kept for lanes whose
    factorisation needed dynamic regularisation, or all lanes on request.
    """
    nk, Lp, Li, Lx, Di, perm = pat
    wv, res, corr, kv, nres, prev, tol, tmp = work
    ir_rel, ir_abs, ir_max = ir
    L = len(tag)
    anyneed = False
    for lane in range(L):
        anyneed = anyneed or need[lane]
    if ir_max == 0 or not anyneed:
        return
    for lane in range(L):
        t = 0.0
        for k in range(nk):
            t = fmax(t, abs(rhs[k, lane]))
        tol[lane] = ir_abs + ir_rel * t
        prev[lane] = math.inf if need[lane] else -1.0
    for _ in range(ir_max):
        kkt_mul(tag, out, kv, kkt, tmp)
        for lane in range(L):
            nres[lane] = 0.0
        for k in range(nk):
            for lane in range(L):
                rr = rhs[k, lane] - kv[k, lane]
                res[k, lane] = rr
                nres[lane] = fmax(nres[lane], abs(rr))
        more = False
        for lane in range(L):
            # a lane stops when accurate or no longer improving 5x per step (Clarabel's rule)
            if nres[lane] <= tol[lane] or not nres[lane] < prev[lane] / 5.0:
                prev[lane] = -1.0
            else:
                prev[lane] = nres[lane]
                more = True
        if not more:
            return
        ldl_solve(tag, nk, Lp, Li, Lx, Di, perm, res, corr, wv)
        for k in range(nk):
            for lane in range(L):
                if prev[lane] >= 0.0:
                    out[k, lane] += corr[k, lane]
