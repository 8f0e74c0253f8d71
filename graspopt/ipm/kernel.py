"""Compiled (numba) interior-point kernel of the native backend, ``L`` problems in lock-step.

The algorithm is the homogeneous embedding of Clarabel (Goulart and Chen, 2024) for
``min 1/2 x' P x + q' x  s.t.  A x + s = b, s in K`` with ``P`` diagonal and ``K`` a zero
cone (``nz`` rows), a non-negative orthant (``nn`` rows) and second-order cones, in the
spirit of Boyd and Wegbreit (2007): Nesterov-Todd scaling, Mehrotra predictor-corrector,
and the small KKT system ``[P + d, A'; A, -(H + d)]`` factorised by a sparse LDL' whose
pattern and elimination order are fixed per structure (:mod:`.symbolic`), with static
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

from .cones import add_e, apply_h, apply_w, circ, inv_circ, nt_scaling, step_to_boundary
from .kkt import fill_h, refine, refined_solve
from .ldl import ldl_back2, ldl_factor
from .settings import (
    DINF,
    FASTMATH,
    I_DCOST,
    I_GAP,
    I_PCOST,
    I_RDUAL,
    I_RPRIM,
    INSUFF,
    MAXIT,
    NUMERR,
    PINF,
    S_DYN_DELTA,
    S_DYN_EPS,
    S_FEAS,
    S_GAP_ABS,
    S_GAP_REL,
    S_INF_ABS,
    S_INF_REL,
    S_IR_ABS,
    S_IR_MAX,
    S_IR_MODE,
    S_IR_REL,
    S_KT,
    S_MAX_ITER,
    S_MIN_STEP,
    S_RFEAS,
    S_RGAP_ABS,
    S_RGAP_REL,
    S_RINF_ABS,
    S_RINF_REL,
    S_RKT,
    S_STATIC_REG,
    S_STEP_FRAC,
    S_WARM_SHIFT,
    SOLVED,
)

_jit = njit(cache=True, fastmath=FASTMATH, error_model="numpy")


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
