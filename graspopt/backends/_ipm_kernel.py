"""Compiled (numba) interior-point kernel of the native backend, ``L`` problems in lock-step.

The algorithm is the homogeneous embedding of Clarabel (Goulart and Chen, 2024) for
``min 1/2 x' P x + q' x  s.t.  A x + s = b, s in K`` with ``P`` diagonal and ``K`` a zero
cone (``nz`` rows), a non-negative orthant (``nn`` rows) and second-order cones, in the
spirit of Boyd and Wegbreit (2007): Nesterov-Todd scaling, Mehrotra predictor-corrector,
and the small KKT system ``[P + d, A'; A, -(H + d)]`` factorised by a sparse LDL' whose
pattern and elimination order are fixed per structure (:mod:`._ipm_symbolic`), with static
and dynamic regularisation and iterative refinement against the unregularised matrix.

``L`` problems ("lanes") iterate in lock-step with the lane index innermost in every array
(shape ``(dim, L)``) and every loop, so the sparse factorisation's index work is shared by the
lanes and the arithmetic vectorises (SIMD). ``L`` is the length of the tuple ``tag`` every
function takes first: a tuple's length is part of its numba type, so each lane count is
compiled separately with constant trip counts (``L = 1`` runs 1.6x faster than a run-time 1).
A lane that has converged is frozen (its iterate no longer changes) while the others go on;
lanes never mix, so a lane's numerical trouble cannot spoil another's answer. Work arrays
are allocated once per batch. All functions take plain arrays (numba-friendly);
:mod:`.native` prepares them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: LLVM fast-math flags: reassociation and fused multiply-add let the lane reductions
#: vectorise; no "nnan"/"ninf", so infinity and NaN checks keep their meaning
FASTMATH = {"contract", "reassoc", "nsz"}
_jit = njit(cache=True, fastmath=FASTMATH, error_model="numpy")

#: status codes (names in :data:`graspopt.backends.native.STATUS_NAMES`)
SOLVED, PINF, DINF, MAXIT, NUMERR, ASOLVED, APINF, ADINF, INSUFF = range(9)

#: settings vector layout (see :data:`graspopt.backends.native.DEFAULTS`)
(
    S_MAX_ITER,
    S_GAP_ABS,
    S_GAP_REL,
    S_FEAS,
    S_INF_ABS,
    S_INF_REL,
    S_KT,
    S_RGAP_ABS,
    S_RGAP_REL,
    S_RFEAS,
    S_RINF_ABS,
    S_RINF_REL,
    S_RKT,
    S_STATIC_REG,
    S_DYN_EPS,
    S_DYN_DELTA,
    S_IR_REL,
    S_IR_ABS,
    S_IR_MAX,
    S_STEP_FRAC,
    S_MIN_STEP,
    S_WARM_SHIFT,
    S_IR_MODE,
) = range(23)
N_SETTINGS = 23

# info columns
I_PCOST, I_DCOST, I_GAP, I_RPRIM, I_RDUAL = range(5)
N_INFO = 5


# ----------------------------------------------------------------------------------------
# sparse LDL' with a fixed pattern (up-looking, row patterns precomputed), lane-wise


@_jit
def ldl_factor(tag, nk, Kp, Ki, Kx, Lp, Li, rp_ptr, rp_i, rp_pos, sign, Lx, D, Y, d, yi, eps, delta, dyn, w1, w2, fwd):  # noqa: D103
    """LDL' of every lane's Kx; dyn[lane] = a pivot needed dynamic regularisation.

    With ``fwd``, the forward substitution L w = w of two right-hand sides (given in
    elimination order in ``w1``, ``w2``) is done on the fly, while each row of L is at hand.
    """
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


# ----------------------------------------------------------------------------------------
# cone operations on the rows nz..m-1 (zero-cone rows are skipped), lane-wise; ``tmp`` is a
# (4, L) scratch array (per-lane accumulators keep the lane loop innermost)


@_jit
def add_e(tag, v, a, nz, nn, soc_start):  # noqa: D103
    """V += a e per lane (e: identity of the cone product)."""
    L = len(tag)
    for i in range(nz, nz + nn):
        for lane in range(L):
            v[i, lane] += a[lane]
    for c in range(soc_start.size):
        r = soc_start[c]
        for lane in range(L):
            v[r, lane] += a[lane]


@_jit
def nt_scaling(tag, s, z, nz, nn, soc_start, soc_dim, w, eta, lam, ok, tmp):  # noqa: D103
    """Nesterov-Todd scaling: w (per row), eta (per SOC), lam = W z; ok[lane] = interior."""
    L = len(tag)
    for lane in range(L):
        ok[lane] = True
    for i in range(nz, nz + nn):
        for lane in range(L):
            si, zi = s[i, lane], z[i, lane]
            ok[lane] = ok[lane] and si > 0.0 and zi > 0.0
            w[i, lane] = math.sqrt(abs(si / zi))
    ns, nzz, ssc, zsc = tmp[0], tmp[1], tmp[2], tmp[3]
    for c in range(soc_start.size):
        r, dd = soc_start[c], soc_dim[c]
        for lane in range(L):
            ns[lane] = 0.0
            nzz[lane] = 0.0
        for j in range(r + 1, r + dd):
            for lane in range(L):
                ns[lane] += s[j, lane] * s[j, lane]
                nzz[lane] += z[j, lane] * z[j, lane]
        for lane in range(L):
            a = math.sqrt(ns[lane])
            b = math.sqrt(nzz[lane])
            s0, z0 = s[r, lane], z[r, lane]
            sdet = (s0 - a) * (s0 + a)
            zdet = (z0 - b) * (z0 + b)
            good = s0 - a > 0.0 and z0 - b > 0.0 and sdet > 0.0 and zdet > 0.0
            ok[lane] = ok[lane] and good
            ssc[lane] = math.sqrt(sdet) if good else 1.0
            zsc[lane] = math.sqrt(zdet) if good else 1.0
            ns[lane] = 0.0  # now: s_bar' z_bar
        for j in range(r, r + dd):
            for lane in range(L):
                ns[lane] += s[j, lane] * z[j, lane]
        for lane in range(L):
            g2 = 2.0 * math.sqrt(0.5 * (1.0 + ns[lane] / (ssc[lane] * zsc[lane])))
            w[r, lane] = (s[r, lane] / ssc[lane] + z[r, lane] / zsc[lane]) / g2
            eta[c, lane] = math.sqrt(ssc[lane] / zsc[lane])
            nzz[lane] = g2
        for j in range(r + 1, r + dd):
            for lane in range(L):
                w[j, lane] = (s[j, lane] / ssc[lane] - z[j, lane] / zsc[lane]) / nzz[lane]
    apply_w(tag, z, lam, nz, nn, soc_start, soc_dim, w, eta, False, tmp)


@_jit
def apply_w(tag, v, out, nz, nn, soc_start, soc_dim, w, eta, inverse, tmp):  # noqa: D103
    """Out = W v (or W^-1 v) on the cone rows."""
    L = len(tag)
    for i in range(nz, nz + nn):
        for lane in range(L):
            out[i, lane] = v[i, lane] / w[i, lane] if inverse else v[i, lane] * w[i, lane]
    sg = -1.0 if inverse else 1.0
    dot, f = tmp[0], tmp[1]
    for c in range(soc_start.size):
        r, dd = soc_start[c], soc_dim[c]
        for lane in range(L):
            dot[lane] = 0.0
        for j in range(r + 1, r + dd):
            for lane in range(L):
                dot[lane] += w[j, lane] * v[j, lane]
        for lane in range(L):
            e = 1.0 / eta[c, lane] if inverse else eta[c, lane]
            w0, v0 = w[r, lane], v[r, lane]
            out[r, lane] = e * (w0 * v0 + sg * dot[lane])
            f[lane] = sg * v0 + dot[lane] / (1.0 + w0)
            dot[lane] = e
        for j in range(r + 1, r + dd):
            for lane in range(L):
                out[j, lane] = dot[lane] * (v[j, lane] + f[lane] * w[j, lane])


@_jit
def apply_h(tag, v, out, nz, nn, soc_start, soc_dim, w, eta, tmp):  # noqa: D103
    """Out = H v = W W v on the cone rows, 0 on the zero-cone rows."""
    L = len(tag)
    for i in range(nz):
        for lane in range(L):
            out[i, lane] = 0.0
    for i in range(nz, nz + nn):
        for lane in range(L):
            out[i, lane] = w[i, lane] * w[i, lane] * v[i, lane]
    dot = tmp[0]
    for c in range(soc_start.size):
        r, dd = soc_start[c], soc_dim[c]
        for lane in range(L):
            dot[lane] = 0.0
        for j in range(r, r + dd):
            for lane in range(L):
                dot[lane] += w[j, lane] * v[j, lane]
        for lane in range(L):
            e2 = eta[c, lane] * eta[c, lane]
            out[r, lane] = e2 * (2.0 * w[r, lane] * dot[lane] - v[r, lane])
            dot[lane] *= 2.0 * e2
        for j in range(r + 1, r + dd):
            for lane in range(L):
                e2 = eta[c, lane] * eta[c, lane]
                out[j, lane] = dot[lane] * w[j, lane] + e2 * v[j, lane]


@_jit
def circ(tag, u, v, out, nz, nn, soc_start, soc_dim, tmp):  # noqa: D103
    """Jordan product out = u o v."""
    L = len(tag)
    for i in range(nz, nz + nn):
        for lane in range(L):
            out[i, lane] = u[i, lane] * v[i, lane]
    dot = tmp[0]
    for c in range(soc_start.size):
        r, dd = soc_start[c], soc_dim[c]
        for lane in range(L):
            dot[lane] = 0.0
        for j in range(r, r + dd):
            for lane in range(L):
                dot[lane] += u[j, lane] * v[j, lane]
        for j in range(r + 1, r + dd):
            for lane in range(L):
                out[j, lane] = u[r, lane] * v[j, lane] + v[r, lane] * u[j, lane]
        for lane in range(L):
            out[r, lane] = dot[lane]


@_jit
def inv_circ(tag, lam, v, out, nz, nn, soc_start, soc_dim, tmp):  # noqa: D103
    """Solve lam o out = v for out (Jordan product; out = lam^-1 v)."""
    L = len(tag)
    for i in range(nz, nz + nn):
        for lane in range(L):
            out[i, lane] = v[i, lane] / lam[i, lane]
    n2, dot = tmp[0], tmp[1]
    for c in range(soc_start.size):
        r, dd = soc_start[c], soc_dim[c]
        for lane in range(L):
            n2[lane] = 0.0
            dot[lane] = 0.0
        for j in range(r + 1, r + dd):
            for lane in range(L):
                n2[lane] += lam[j, lane] * lam[j, lane]
                dot[lane] += lam[j, lane] * v[j, lane]
        for lane in range(L):
            l0 = lam[r, lane]
            nl = math.sqrt(n2[lane])
            out[r, lane] = (l0 * v[r, lane] - dot[lane]) / ((l0 - nl) * (l0 + nl))
        for j in range(r + 1, r + dd):
            for lane in range(L):
                out[j, lane] = (v[j, lane] - out[r, lane] * lam[j, lane]) / lam[r, lane]


@_jit
def step_to_boundary(tag, u, du, nz, nn, soc_start, soc_dim, a, tmp):  # noqa: D103
    """a[lane] = min(a[lane], largest step keeping u + a du in the cone product)."""
    L = len(tag)
    for i in range(nz, nz + nn):
        for lane in range(L):
            if du[i, lane] < 0.0:
                a[lane] = min(a[lane], -u[i, lane] / du[i, lane])
    qa, qb, qc = tmp[0], tmp[1], tmp[2]
    for c in range(soc_start.size):
        r, dd = soc_start[c], soc_dim[c]
        for lane in range(L):
            u0, d0 = u[r, lane], du[r, lane]
            qa[lane] = d0 * d0
            qb[lane] = u0 * d0
            qc[lane] = u0 * u0
        for j in range(r + 1, r + dd):
            for lane in range(L):
                qa[lane] -= du[j, lane] * du[j, lane]
                qb[lane] -= u[j, lane] * du[j, lane]
                qc[lane] -= u[j, lane] * u[j, lane]
        for lane in range(L):
            u0, d0 = u[r, lane], du[r, lane]
            b2 = 2.0 * qb[lane]
            cc = max(qc[lane], 0.0)
            disc = b2 * b2 - 4.0 * qa[lane] * cc
            root = math.inf
            if b2 < 0.0:
                if disc >= 0.0:
                    root = 2.0 * cc / (-b2 + math.sqrt(disc))
            elif qa[lane] < 0.0:
                root = (-b2 - math.sqrt(max(disc, 0.0))) / (2.0 * qa[lane])
            if d0 < 0.0:  # the head must stay non-negative too (rounding near the apex)
                root = min(root, -u0 / d0)
            a[lane] = max(min(a[lane], root), 0.0)


# ----------------------------------------------------------------------------------------
# KKT assembly, multiply and refined solve


@_jit
def fill_h(tag, Kx, n, nz, nn, soc_start, soc_dim, w, eta, pos_diag, pos_soc, pos_soc_ptr, reg):  # noqa: D103
    """Write -(H + reg) into the row block of the KKT values."""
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


@_jit
def kkt_mul(tag, v, out, n, m, a_rows, a_cols, av, pv, nz, nn, soc_start, soc_dim, w, eta, tmp):  # noqa: D103
    """Out = [P, A'; A, -H] v (unregularised)."""
    L = len(tag)
    for j in range(n):
        for lane in range(L):
            out[j, lane] = pv[j, lane] * v[j, lane]
    apply_h(tag, v[n:], out[n:], nz, nn, soc_start, soc_dim, w, eta, tmp)
    for r in range(n, n + m):
        for lane in range(L):
            out[r, lane] = -out[r, lane]
    for k in range(a_rows.size):
        r, c = n + a_rows[k], a_cols[k]
        for lane in range(L):
            out[c, lane] += av[k, lane] * v[r, lane]
            out[r, lane] += av[k, lane] * v[c, lane]


@_jit
def refined_solve(tag, pat, kkt, rhs, out, work, ir, need):  # noqa: D103
    """Solve the factorised KKT system, then :func:`refine` the lanes with ``need``."""
    nk, Lp, Li, Lx, D, perm = pat
    ldl_solve(tag, nk, Lp, Li, Lx, D, perm, rhs, out, work[0])
    refine(tag, pat, kkt, rhs, out, work, ir, need)


@_jit
def refine(tag, pat, kkt, rhs, out, work, ir, need):  # noqa: D103
    """Refine ``out`` against the unregularised matrix in the lanes with ``need``.

    The static regularisation alone perturbs a solve by about its size relative to the
    pivots, far below what the iteration notices, so refinement is kept for lanes whose
    factorisation needed dynamic regularisation, or all lanes on request.
    """
    nk, Lp, Li, Lx, D, perm = pat
    n, m, a_rows, a_cols, av, pv, nz, nn, soc_start, soc_dim, w, eta = kkt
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
            t = max(t, abs(rhs[k, lane]))
        tol[lane] = ir_abs + ir_rel * t
        prev[lane] = math.inf if need[lane] else -1.0
    for _ in range(ir_max):
        kkt_mul(tag, out, kv, n, m, a_rows, a_cols, av, pv, nz, nn, soc_start, soc_dim, w, eta, tmp)
        for lane in range(L):
            nres[lane] = 0.0
        for k in range(nk):
            for lane in range(L):
                rr = rhs[k, lane] - kv[k, lane]
                res[k, lane] = rr
                nres[lane] = max(nres[lane], abs(rr))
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
        ldl_solve(tag, nk, Lp, Li, Lx, D, perm, res, corr, wv)
        for k in range(nk):
            for lane in range(L):
                if prev[lane] >= 0.0:
                    out[k, lane] += corr[k, lane]


# ----------------------------------------------------------------------------------------
# the solver


@_jit
def _load(lane, bi, A_vals, B_vals, P_vals, av, bv, pv, normb, Kx, pos_a, pos_diag, reg):
    """Put problem ``bi`` into ``lane`` (data and the constant part of its KKT values)."""
    n, m, nnza = pv.shape[0], bv.shape[0], av.shape[0]
    for k in range(nnza):
        av[k, lane] = A_vals[bi, k]
        Kx[pos_a[k], lane] = A_vals[bi, k]
    nb = 0.0
    for r in range(m):
        bv[r, lane] = B_vals[bi, r]
        nb = max(nb, abs(B_vals[bi, r]))
    normb[lane] = nb
    for j in range(n):
        pv[j, lane] = P_vals[bi, j]
        Kx[pos_diag[j], lane] = P_vals[bi, j] + reg


@_jit
def solve_batch(  # noqa: D103
    tag,
    dims,
    soc_start,
    soc_dim,
    a_rows,
    a_cols,
    Kp,
    Ki,
    perm,
    sign,
    pos_a,
    pos_diag,
    pos_soc,
    pos_soc_ptr,
    Lp,
    Li,
    rp_ptr,
    rp_i,
    rp_pos,
    q,
    A_vals,
    B_vals,
    P_vals,
    settings,
    warm,
    X0,
    S0,
    Z0,
    X,
    S,
    Z,
    TAU,
    KAPPA,
    STATUS,
    ITERS,
    INFO,
):
    n, m, nz, nn = dims[0], dims[1], dims[2], dims[3]
    nk = n + m
    nsoc = soc_start.size
    nnza = a_rows.size
    B = A_vals.shape[0]
    L = len(tag)  # lanes: a tuple's length is a compile-time constant
    # ---- work arrays (dim, L), allocated once
    Kx = np.zeros((Ki.size, L))
    Lx = np.zeros((max(Lp[nk], 1), L))
    D = np.zeros((nk, L))
    Y = np.zeros((nk, L))
    dwork = np.zeros(L)
    yi = np.zeros(L)
    wv = np.zeros((nk, L))
    res = np.zeros((nk, L))
    corr = np.zeros((nk, L))
    kv = np.zeros((nk, L))
    nres = np.zeros(L)
    prev = np.zeros(L)
    tolv = np.zeros(L)
    rhs = np.zeros((nk, L))
    rhs2 = np.zeros((nk, L))
    sol1 = np.zeros((nk, L))
    sol2 = np.zeros((nk, L))
    av = np.zeros((nnza, L))
    bv = np.zeros((m, L))
    pv = np.zeros((n, L))
    x = np.zeros((n, L))
    s = np.ones((m, L))
    z = np.ones((m, L))
    rx = np.zeros((n, L))
    rz = np.zeros((m, L))
    px = np.zeros((n, L))
    aty = np.zeros((n, L))
    w = np.ones((m, L))
    eta = np.ones((max(nsoc, 1), L))
    lam = np.ones((m, L))
    dx = np.zeros((n, L))
    dz = np.zeros((m, L))
    ds = np.zeros((m, L))
    dsa = np.zeros((m, L))
    dza = np.zeros((m, L))
    t1 = np.zeros((m, L))
    t2 = np.zeros((m, L))
    t3 = np.zeros((m, L))
    tau = np.ones(L)
    kappa = np.ones(L)
    rtau = np.zeros(L)
    xpx = np.zeros(L)
    den = np.zeros(L)
    mu = np.zeros(L)
    sigma = np.zeros(L)
    dtau = np.zeros(L)
    dkappa = np.zeros(L)
    dtau_a = np.zeros(L)
    dkappa_a = np.zeros(L)
    dkap = np.zeros(L)
    alpha = np.zeros(L)
    normb = np.zeros(L)
    qxv, bzv = np.zeros(L), np.zeros(L)
    normx, nrx, npx, naty = np.zeros(L), np.zeros(L), np.zeros(L), np.zeros(L)
    normz, norms, nrz, nas = np.zeros(L), np.zeros(L), np.zeros(L), np.zeros(L)
    sh = np.zeros(L)
    ok = np.zeros(L, np.bool_)
    dyn = np.zeros(L, np.bool_)
    need = np.zeros(L, np.bool_)
    pending = np.zeros(L, np.int64)
    iters = np.zeros(L, np.int64)
    owner = np.full(L, -1, np.int64)  # problem held by each lane (-1: none)
    max_iter = int(settings[S_MAX_ITER])
    reg = settings[S_STATIC_REG]
    deps, ddelta = settings[S_DYN_EPS], settings[S_DYN_DELTA]
    ir = (settings[S_IR_REL], settings[S_IR_ABS], int(settings[S_IR_MAX]))
    ir_mode = int(settings[S_IR_MODE])  # 0 never, 1 every lane, 2 lanes with dynamic regularisation
    frac, min_step = settings[S_STEP_FRAC], settings[S_MIN_STEP]
    shift = settings[S_WARM_SHIFT]
    nu = nn + nsoc + 1.0  # degree of the cone product plus tau-kappa
    normq = 0.0
    for j in range(n):
        normq = max(normq, abs(q[j]))
    patf = (nk, Lp, Li, Lx, D, perm)
    kkt = (n, m, a_rows, a_cols, av, pv, nz, nn, soc_start, soc_dim, w, eta)
    tmp = np.zeros((4, L))
    work = (wv, res, corr, kv, nres, prev, tolv, tmp)
    nxt = 0  # next problem to load

    # start of every problem: x = 0, s = z = e (the cones' identity), tau = kappa = 1: there the
    # Nesterov-Todd scaling is the identity, so a new problem takes its first step in the pass
    # that loads it (no separate initialisation solve; on the benchmark sets this start also
    # needs about one iteration fewer than Clarabel's least-squares one)
    def residuals() -> None:
        """r_x, r_z, r_tau and the norms of every lane at its current iterate."""
        for lane in range(L):
            xpx[lane] = 0.0
        for j in range(n):
            for lane in range(L):
                px[j, lane] = pv[j, lane] * x[j, lane]
                xpx[lane] += x[j, lane] * px[j, lane]
                aty[j, lane] = 0.0
        for r in range(m):
            for lane in range(L):
                rz[r, lane] = s[r, lane] - bv[r, lane] * tau[lane]
        for k in range(nnza):
            r, c = a_rows[k], a_cols[k]
            for lane in range(L):
                rz[r, lane] += av[k, lane] * x[c, lane]
                aty[c, lane] += av[k, lane] * z[r, lane]
        for lane in range(L):
            qxv[lane] = bzv[lane] = 0.0
            normx[lane] = nrx[lane] = npx[lane] = naty[lane] = 0.0
            normz[lane] = norms[lane] = nrz[lane] = nas[lane] = 0.0
        for j in range(n):
            qj = q[j]
            for lane in range(L):
                rxj = px[j, lane] + aty[j, lane] + qj * tau[lane]
                rx[j, lane] = rxj
                qxv[lane] += qj * x[j, lane]
                normx[lane] = max(normx[lane], abs(x[j, lane]))
                nrx[lane] = max(nrx[lane], abs(rxj))
                npx[lane] = max(npx[lane], abs(px[j, lane]))
                naty[lane] = max(naty[lane], abs(aty[j, lane]))
        for r in range(m):
            for lane in range(L):
                bzv[lane] += bv[r, lane] * z[r, lane]
                normz[lane] = max(normz[lane], abs(z[r, lane]))
                norms[lane] = max(norms[lane], abs(s[r, lane]))
                nrz[lane] = max(nrz[lane], abs(rz[r, lane]))
                nas[lane] = max(nas[lane], abs(rz[r, lane] + bv[r, lane] * tau[lane]))
        for lane in range(L):
            rtau[lane] = qxv[lane] + bzv[lane] + kappa[lane] + xpx[lane] / tau[lane]

    while True:
        # ---------------- residuals and termination of the running lanes
        residuals()
        for lane in range(L):
            bi = owner[lane]
            if bi < 0:
                continue
            tl, kl = tau[lane], kappa[lane]
            qx, bz = qxv[lane], bzv[lane]
            pcost = (0.5 * xpx[lane] / tl + qx) / tl
            dcost = (-0.5 * xpx[lane] / tl - bz) / tl
            gap_abs = abs(pcost - dcost)
            gap_rel = gap_abs / max(1.0, min(abs(pcost), abs(dcost)))
            res_p = nrz[lane] / tl
            res_d = nrx[lane] / tl
            kt = kl / tl
            inf_p = naty[lane] / max(1.0, normz[lane])
            inf_d = max(npx[lane], nas[lane]) / max(1.0, normx[lane])
            final = iters[lane] >= max_iter or pending[lane] >= 0
            found = -1
            for level in range(2):
                if level == 0:
                    ga, gr, fe = settings[S_GAP_ABS], settings[S_GAP_REL], settings[S_FEAS]
                    ia, irr, ktt = settings[S_INF_ABS], settings[S_INF_REL], settings[S_KT]
                else:
                    if not final:
                        break
                    ga, gr, fe = settings[S_RGAP_ABS], settings[S_RGAP_REL], settings[S_RFEAS]
                    ia, irr, ktt = settings[S_RINF_ABS], settings[S_RINF_REL], settings[S_RKT]
                solved = (
                    (gap_abs < ga or gap_rel < gr)
                    and res_p < fe * max(1.0, normb[lane])
                    and res_d < fe * max(1.0, normq + (normx[lane] + normz[lane]) / tl)
                )
                if kt <= 1.0 and solved:
                    found = SOLVED
                elif (kt > ktt or final) and iters[lane] > 0:
                    if bz < -ia and inf_p < -irr * bz:
                        found = PINF
                    elif qx < -ia and inf_d < -irr * qx:
                        found = DINF
                if found >= 0:
                    found += 5 if level == 1 else 0
                    break
            if found >= 0 or final:
                STATUS[bi] = found if found >= 0 else (pending[lane] if pending[lane] >= 0 else MAXIT)
                ITERS[bi] = iters[lane]
                INFO[bi, I_PCOST] = pcost
                INFO[bi, I_DCOST] = dcost
                INFO[bi, I_GAP] = gap_abs
                INFO[bi, I_RPRIM] = res_p
                INFO[bi, I_RDUAL] = res_d
                for j in range(n):
                    X[bi, j] = x[j, lane]
                for r in range(m):
                    S[bi, r] = s[r, lane]
                    Z[bi, r] = z[r, lane]
                TAU[bi] = tl
                KAPPA[bi] = kl
                owner[lane] = -1
        # ---------------- refill free lanes with new problems (or warm starts)
        n_run = 0
        loaded = False
        for lane in range(L):
            if owner[lane] < 0 and nxt < B:
                bi = nxt
                owner[lane] = bi
                _load(lane, bi, A_vals, B_vals, P_vals, av, bv, pv, normb, Kx, pos_a, pos_diag, reg)
                pending[lane] = -1
                iters[lane] = 0
                tau[lane] = 1.0
                kappa[lane] = 1.0
                for j in range(n):
                    x[j, lane] = X0[bi, j] if warm[bi] else 0.0
                for r in range(m):
                    if warm[bi]:
                        s[r, lane] = S0[bi, r] if r >= nz else 0.0
                        z[r, lane] = Z0[bi, r]
                    else:
                        s[r, lane] = 0.0
                        z[r, lane] = 0.0
                for v in (s, z):
                    if warm[bi]:  # the previous answer, pushed into the interior
                        lift = 0.0
                        for i in range(nz, nz + nn):
                            lift = max(lift, shift - v[i, lane])
                        for c in range(nsoc):
                            r0, dd = soc_start[c], soc_dim[c]
                            acc = 0.0
                            for jj in range(r0 + 1, r0 + dd):
                                acc += v[jj, lane] * v[jj, lane]
                            lift = max(lift, shift - (v[r0, lane] - math.sqrt(acc)))
                    else:
                        lift = 1.0
                    for i in range(nz, nz + nn):
                        v[i, lane] += lift
                    for c in range(nsoc):
                        v[soc_start[c], lane] += lift
                if warm[bi]:
                    kappa[lane] = shift
                nxt += 1
                loaded = True
            if owner[lane] >= 0:
                n_run += 1
        if n_run == 0:
            break
        if loaded:
            residuals()

        # ---------------- factorise and solve [P, A'; A, -H] v = [-q; b] and the affine system
        nt_scaling(tag, s, z, nz, nn, soc_start, soc_dim, w, eta, lam, ok, tmp)
        fill_h(tag, Kx, n, nz, nn, soc_start, soc_dim, w, eta, pos_diag, pos_soc, pos_soc_ptr, reg)
        # two right-hand sides: [-q; b] (sol1) and the affine step's [-r_x; -r_z + s] (sol2),
        # forward-substituted during the factorisation (elimination order)
        for j in range(n):
            for lane in range(L):
                rhs[j, lane] = -q[j]
                rhs2[j, lane] = -rx[j, lane]
        for r in range(m):
            for lane in range(L):
                rhs[n + r, lane] = bv[r, lane]
                rhs2[n + r, lane] = -rz[r, lane] + (s[r, lane] if r >= nz else 0.0)
        for k in range(nk):
            pk = perm[k]
            for lane in range(L):
                wv[k, lane] = rhs[pk, lane]
                corr[k, lane] = rhs2[pk, lane]
        ldl_factor(tag, nk, Kp, Ki, Kx, Lp, Li, rp_ptr, rp_i, rp_pos, sign, Lx, D, Y, dwork, yi, deps, ddelta, dyn,
                   wv, corr, True)  # fmt: skip
        ldl_back2(tag, nk, Lp, Li, Lx, D, perm, wv, sol1, corr, sol2)
        anyneed = False
        for lane in range(L):
            need[lane] = ir_mode == 1 or (ir_mode == 2 and dyn[lane])
            anyneed = anyneed or need[lane]
        if anyneed:  # refine the lanes that need it, starting from the answers above
            refine(tag, patf, kkt, rhs, sol1, work, ir, need)
            refine(tag, patf, kkt, rhs2, sol2, work, ir, need)

        # ---------------- Newton step of the running lanes (predictor-corrector)
        # den = (q + 2 P xi)' x1 + b' z1 - kappa / tau - xi' P xi, xi = x / tau (< 0)
        for lane in range(L):
            tl = tau[lane]
            den[lane] = -kappa[lane] / tl - xpx[lane] / (tl * tl)
            mu[lane] = kappa[lane] * tl
        for j in range(n):
            for lane in range(L):
                den[lane] += (q[j] + 2.0 * px[j, lane] / tau[lane]) * sol1[j, lane]
        for r in range(m):
            for lane in range(L):
                den[lane] += bv[r, lane] * sol1[n + r, lane]
        for r in range(nz, m):
            for lane in range(L):
                mu[lane] += s[r, lane] * z[r, lane]
        for lane in range(L):
            mu[lane] /= nu
        for phase in range(2):
            # right-hand side (phase 0: affine, phase 1: combined)
            if phase == 0:
                for lane in range(L):
                    dkap[lane] = tau[lane] * kappa[lane]
                    sigma[lane] = 0.0
                for r in range(m):
                    for lane in range(L):
                        t3[r, lane] = s[r, lane] if r >= nz else 0.0  # W (lam \ (lam o lam)) = s
            else:
                for lane in range(L):
                    dkap[lane] = tau[lane] * kappa[lane] + dtau_a[lane] * dkappa_a[lane] - sigma[lane] * mu[lane]
                    sh[lane] = -sigma[lane] * mu[lane]
                apply_w(tag, dsa, t1, nz, nn, soc_start, soc_dim, w, eta, True, tmp)
                apply_w(tag, dza, t2, nz, nn, soc_start, soc_dim, w, eta, False, tmp)
                circ(tag, t1, t2, t3, nz, nn, soc_start, soc_dim, tmp)
                circ(tag, lam, lam, t1, nz, nn, soc_start, soc_dim, tmp)
                for r in range(nz, m):
                    for lane in range(L):
                        t1[r, lane] += t3[r, lane]
                add_e(tag, t1, sh, nz, nn, soc_start)
                inv_circ(tag, lam, t1, t2, nz, nn, soc_start, soc_dim, tmp)
                apply_w(tag, t2, t3, nz, nn, soc_start, soc_dim, w, eta, False, tmp)
                for r in range(nz):
                    for lane in range(L):
                        t3[r, lane] = 0.0
            if phase == 1:  # (the affine step's system was solved together with sol1)
                for j in range(n):
                    for lane in range(L):
                        rhs[j, lane] = -(1.0 - sigma[lane]) * rx[j, lane]
                for r in range(m):
                    for lane in range(L):
                        rhs[n + r, lane] = -(1.0 - sigma[lane]) * rz[r, lane] + t3[r, lane]
                refined_solve(tag, patf, kkt, rhs, sol2, work, ir, need)
            for lane in range(L):
                dtau[lane] = -(1.0 - sigma[lane]) * rtau[lane] + dkap[lane] / tau[lane]
            for j in range(n):
                for lane in range(L):
                    dtau[lane] -= (q[j] + 2.0 * px[j, lane] / tau[lane]) * sol2[j, lane]
            for r in range(m):
                for lane in range(L):
                    dtau[lane] -= bv[r, lane] * sol2[n + r, lane]
            for lane in range(L):
                dtau[lane] /= den[lane]
                dkappa[lane] = -(dkap[lane] + kappa[lane] * dtau[lane]) / tau[lane]
                alpha[lane] = 1.0
                if dtau[lane] < 0.0:
                    alpha[lane] = min(1.0, -tau[lane] / dtau[lane])
                if dkappa[lane] < 0.0:
                    alpha[lane] = min(alpha[lane], -kappa[lane] / dkappa[lane])
            for j in range(n):
                for lane in range(L):
                    dx[j, lane] = sol2[j, lane] + dtau[lane] * sol1[j, lane]
            for r in range(m):
                for lane in range(L):
                    dz[r, lane] = sol2[n + r, lane] + dtau[lane] * sol1[n + r, lane]
            apply_h(tag, dz, ds, nz, nn, soc_start, soc_dim, w, eta, tmp)
            for r in range(m):
                for lane in range(L):
                    ds[r, lane] = -t3[r, lane] - ds[r, lane] if r >= nz else 0.0
            step_to_boundary(tag, s, ds, nz, nn, soc_start, soc_dim, alpha, tmp)
            step_to_boundary(tag, z, dz, nz, nn, soc_start, soc_dim, alpha, tmp)
            if phase == 0:
                for lane in range(L):
                    sigma[lane] = (1.0 - alpha[lane]) ** 3
                    dtau_a[lane] = dtau[lane]
                    dkappa_a[lane] = dkappa[lane]
                for r in range(m):
                    for lane in range(L):
                        dsa[r, lane] = ds[r, lane]
                        dza[r, lane] = dz[r, lane]
        for lane in range(L):
            a = min(1.0, frac * alpha[lane])
            good = ok[lane] and math.isfinite(dtau[lane]) and math.isfinite(dkappa[lane]) and math.isfinite(a)
            if owner[lane] < 0:
                alpha[lane] = 0.0
            elif not good:
                alpha[lane] = 0.0
                pending[lane] = NUMERR
            else:
                alpha[lane] = a
                iters[lane] += 1
                if a < min_step:
                    pending[lane] = INSUFF
        for j in range(n):
            for lane in range(L):
                if alpha[lane] > 0.0:
                    x[j, lane] += alpha[lane] * dx[j, lane]
        for r in range(m):
            for lane in range(L):
                if alpha[lane] > 0.0:
                    s[r, lane] += alpha[lane] * ds[r, lane]
                    z[r, lane] += alpha[lane] * dz[r, lane]
        for lane in range(L):
            if alpha[lane] > 0.0:
                tau[lane] += alpha[lane] * dtau[lane]
                kappa[lane] += alpha[lane] * dkappa[lane]
