"""Sparse LDL' with a pattern fixed per structure (up-looking, row patterns precomputed), lane-wise.

Part of the compiled kernel (see :mod:`.kernel` for the lane layout).
"""

from __future__ import annotations

from numba import njit

from .settings import FASTMATH, INNER

_jit = njit(fastmath=FASTMATH, error_model="numpy", **INNER)


# ----------------------------------------------------------------------------------------
# sparse LDL' with a fixed pattern (up-looking, row patterns precomputed), lane-wise


@_jit
def ldl_factor(tag, sym, Kx, fac, work, reg, dyn, rhs, fwd):
    """LDL' of every lane's Kx into ``fac = (Lx, D)``; dyn[lane] = a pivot needed dynamic regularisation.

    ``sym = (nk, Kp, Ki, Lp, Li, rp_ptr, rp_i, rp_pos, sign)`` is the fixed pattern, ``work =
    (Y, d, yi)`` scratch, ``reg = (eps, delta)`` the dynamic regularisation. With ``fwd``, the
    forward substitution L w = w of two right-hand sides ``rhs = (w1, w2)`` (in elimination
    order) is done on the fly, while each row of L is at hand.
    """
    nk, Kp, Ki, Lp, Li, rp_ptr, rp_i, rp_pos, sign = sym
    Lx, D = fac
    Y, d, yi = work
    eps, delta = reg
    w1, w2 = rhs
    L = len(tag)
    for lane in range(L):
        dyn[lane] = False
    for k in range(nk):
        for p in range(Kp[k], Kp[k + 1]):
            i = Ki[p]
            for lane in range(L):
                Y[i, lane] = Kx[p, lane]
        for lane in range(L):
            d[lane] = Y[k, lane]
            Y[k, lane] = 0.0
        for q in range(rp_ptr[k], rp_ptr[k + 1]):
            i = rp_i[q]
            pend = rp_pos[q]
            for lane in range(L):
                yi[lane] = Y[i, lane]
                Y[i, lane] = 0.0
            for p in range(Lp[i], pend):
                r = Li[p]
                for lane in range(L):
                    Y[r, lane] -= Lx[p, lane] * yi[lane]
            if fwd:
                for lane in range(L):
                    lki = yi[lane] / D[i, lane]
                    d[lane] -= lki * yi[lane]
                    Lx[pend, lane] = lki
                    w1[k, lane] -= lki * w1[i, lane]
                    w2[k, lane] -= lki * w2[i, lane]
            else:
                for lane in range(L):
                    lki = yi[lane] / D[i, lane]
                    d[lane] -= lki * yi[lane]
                    Lx[pend, lane] = lki
        sg = sign[k]
        for lane in range(L):
            dk = d[lane]
            if sg * dk <= eps:  # wrong sign or too small: dynamic regularisation
                D[k, lane] = sg * delta
                dyn[lane] = True
            else:
                D[k, lane] = dk


@_jit
def ldl_back2(tag, nk, Lp, Li, Lx, D, perm, w, out, w2, out2):  # noqa: D103
    """Finish two solves whose forward substitution was done by ``ldl_factor(fwd=True)``."""
    L = len(tag)
    for j in range(nk):
        for lane in range(L):
            w[j, lane] /= D[j, lane]
            w2[j, lane] /= D[j, lane]
    for j in range(nk - 1, -1, -1):
        for p in range(Lp[j], Lp[j + 1]):
            r = Li[p]
            for lane in range(L):
                lx = Lx[p, lane]
                w[j, lane] -= lx * w[r, lane]
                w2[j, lane] -= lx * w2[r, lane]
    for k in range(nk):
        pk = perm[k]
        for lane in range(L):
            out[pk, lane] = w[k, lane]
            out2[pk, lane] = w2[k, lane]


@_jit
def ldl_solve(tag, nk, Lp, Li, Lx, D, perm, rhs, out, w):  # noqa: D103
    L = len(tag)
    for k in range(nk):
        for lane in range(L):
            w[k, lane] = rhs[perm[k], lane]
    for j in range(nk):
        for p in range(Lp[j], Lp[j + 1]):
            r = Li[p]
            for lane in range(L):
                w[r, lane] -= Lx[p, lane] * w[j, lane]
    for j in range(nk):
        for lane in range(L):
            w[j, lane] /= D[j, lane]
    for j in range(nk - 1, -1, -1):
        for p in range(Lp[j], Lp[j + 1]):
            r = Li[p]
            for lane in range(L):
                w[j, lane] -= Lx[p, lane] * w[r, lane]
    for k in range(nk):
        for lane in range(L):
            out[perm[k], lane] = w[k, lane]
