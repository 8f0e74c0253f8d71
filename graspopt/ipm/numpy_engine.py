"""Vectorised numpy engine of the native backend (used when numba is not installed).

The same iteration as :mod:`.kernel` (Clarabel's homogeneous embedding, Nesterov-Todd
scaling, Mehrotra predictor-corrector, Clarabel's termination rules), run on the whole batch
at once: arrays have the batch as their first axis, the KKT matrices are dense
``(B, n + m, n + m)`` stacks inverted by LAPACK, and problems that have finished are frozen
while the others go on. Written independently of the compiled kernel's sparse LDL', so the
two engines cross-check each other (``tests/graspopt/test_native.py``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .layout import Batch, Output
from .settings import ALMOST, DINF, INSUFF, IR_MODES, MAXIT, NUMERR, PINF, SETTING_KEYS, SOLVED
from .symbolic import KKTPattern

__all__ = ["solve_batch"]

F64 = NDArray[np.float64]


class _Cones:
    """Cone layout: non-negative rows and second-order cones grouped by dimension."""

    def __init__(self, pat: KKTPattern) -> None:
        n, m, nz, nn = (int(v) for v in pat.dims)
        self.m, self.nz = m, nz
        self.nn = np.arange(nz, nz + nn)
        self.groups: list[NDArray[np.int64]] = []  # (k, d) row indices per dimension
        for d in sorted(set(int(v) for v in pat.soc_dim)):
            starts = pat.soc_start[pat.soc_dim == d]
            self.groups.append(starts[:, None] + np.arange(d)[None, :])
        self.heads = np.array(pat.soc_start, np.int64)
        self.degree = nn + len(pat.soc_start)

    def margin(self, v: F64) -> F64:
        """Smallest 'eigenvalue' per problem, shape (B,)."""
        out = np.full(v.shape[0], np.inf)
        if self.nn.size:
            out = np.minimum(out, v[:, self.nn].min(axis=1))
        for g in self.groups:
            c = v[:, g]
            out = np.minimum(out, (c[..., 0] - np.linalg.norm(c[..., 1:], axis=-1)).min(axis=1))
        return out

    def add_e(self, v: F64, a: F64) -> None:
        """V += a e per problem."""
        v[:, self.nn] += a[:, None]
        v[:, self.heads] += a[:, None]

    def scaling(self, s: F64, z: F64) -> tuple[F64, list[tuple[F64, F64]], F64, NDArray[np.bool_]]:
        """NT scaling: ``(w_nn, [(w_bar, eta) per group], lam, interior)``."""
        with np.errstate(all="ignore"):
            ok = np.ones(s.shape[0], bool)
            sn, zn = s[:, self.nn], z[:, self.nn]
            ok &= (sn > 0).all(axis=1) & (zn > 0).all(axis=1)
            wn = np.sqrt(np.abs(sn / zn))
            soc = []
            for g in self.groups:
                sc, zc = s[:, g], z[:, g]
                sd = sc[..., 0] ** 2 - (sc[..., 1:] ** 2).sum(-1)
                zd = zc[..., 0] ** 2 - (zc[..., 1:] ** 2).sum(-1)
                ok &= ((sd > 0) & (zd > 0) & (sc[..., 0] > 0) & (zc[..., 0] > 0)).all(axis=1)
                ss, zs = np.sqrt(np.abs(sd)), np.sqrt(np.abs(zd))
                sb, zb = sc / ss[..., None], zc / zs[..., None]
                gam = np.sqrt(0.5 * (1 + (sb * zb).sum(-1)))
                wb = np.concatenate([sb[..., :1] + zb[..., :1], sb[..., 1:] - zb[..., 1:]], axis=-1) / (
                    2 * gam[..., None]
                )
                soc.append((wb, np.sqrt(ss / zs)))
            lam = self.apply_w(wn, soc, z, inverse=False)
        return wn, soc, lam, ok

    def apply_w(self, wn: F64, soc: list[tuple[F64, F64]], v: F64, inverse: bool) -> F64:
        """W v (or W^-1 v) on the cone rows, 0 on the zero-cone rows."""
        out = np.zeros_like(v)
        out[:, self.nn] = v[:, self.nn] / wn if inverse else v[:, self.nn] * wn
        sg = -1.0 if inverse else 1.0
        for g, (wb, eta) in zip(self.groups, soc, strict=True):
            vc = v[:, g]
            w0, w1, v0, v1 = wb[..., 0], wb[..., 1:], vc[..., 0], vc[..., 1:]
            dot = (w1 * v1).sum(-1)
            e = 1 / eta if inverse else eta
            head = e * (w0 * v0 + sg * dot)
            tail = e[..., None] * (v1 + (sg * v0 + dot / (1 + w0))[..., None] * w1)
            out[:, g] = np.concatenate([head[..., None], tail], axis=-1)
        return out

    def h_blocks(self, wn: F64, soc: list[tuple[F64, F64]]) -> list[F64]:
        """Dense H blocks per group, shape (B, k, d, d)."""
        out = []
        for wb, eta in soc:
            d = wb.shape[-1]
            J = np.diag(np.r_[1.0, -np.ones(d - 1)])
            out.append((eta**2)[..., None, None] * (2 * wb[..., :, None] * wb[..., None, :] - J))
        return out

    def full(self, wn: F64, hb: list[F64]) -> F64:
        """H as a dense (B, m, m) matrix (zero on the zero-cone rows)."""
        H = np.zeros((wn.shape[0], self.m, self.m))
        H[:, self.nn, self.nn] = wn * wn
        for g, blk in zip(self.groups, hb, strict=True):
            H[:, g[:, :, None], g[:, None, :]] = blk
        return H

    def apply_h(self, wn: F64, hb: list[F64], v: F64) -> F64:
        """H v on the cone rows, 0 on the zero-cone rows."""
        out = np.zeros_like(v)
        out[:, self.nn] = wn * wn * v[:, self.nn]
        for g, H in zip(self.groups, hb, strict=True):
            out[:, g] = np.einsum("bkij,bkj->bki", H, v[:, g])
        return out

    def circ(self, u: F64, v: F64) -> F64:
        """Jordan product."""
        out = np.zeros_like(u)
        out[:, self.nn] = u[:, self.nn] * v[:, self.nn]
        for g in self.groups:
            uc, vc = u[:, g], v[:, g]
            out[:, g] = np.concatenate(
                [(uc * vc).sum(-1, keepdims=True), uc[..., :1] * vc[..., 1:] + vc[..., :1] * uc[..., 1:]], axis=-1
            )
        return out

    def inv_circ(self, lam: F64, v: F64) -> F64:
        """Solve lam o out = v for out (Jordan product)."""
        out = np.zeros_like(v)
        out[:, self.nn] = v[:, self.nn] / lam[:, self.nn]
        for g in self.groups:
            lc, vc = lam[:, g], v[:, g]
            l0, l1 = lc[..., 0], lc[..., 1:]
            o0 = (l0 * vc[..., 0] - (l1 * vc[..., 1:]).sum(-1)) / (l0**2 - (l1**2).sum(-1))
            out[:, g] = np.concatenate([o0[..., None], (vc[..., 1:] - o0[..., None] * l1) / l0[..., None]], axis=-1)
        return out

    def step(self, u: F64, du: F64, a: F64) -> F64:
        """Largest step <= a keeping u + a du in the cones, per problem."""
        with np.errstate(all="ignore"):
            un, dn = u[:, self.nn], du[:, self.nn]
            r = np.where(dn < 0, -un / dn, np.inf)
            a = np.minimum(a, r.min(axis=1, initial=np.inf))
            for g in self.groups:
                uc, dc = u[:, g], du[:, g]
                qa = dc[..., 0] ** 2 - (dc[..., 1:] ** 2).sum(-1)
                qb = 2 * (uc[..., 0] * dc[..., 0] - (uc[..., 1:] * dc[..., 1:]).sum(-1))
                qc = np.maximum(uc[..., 0] ** 2 - (uc[..., 1:] ** 2).sum(-1), 0.0)
                disc = qb * qb - 4 * qa * qc
                sq = np.sqrt(np.maximum(disc, 0.0))
                root = np.where(
                    qb < 0,
                    np.where(disc >= 0, 2 * qc / (-qb + sq), np.inf),
                    np.where(qa < 0, (-qb - sq) / (2 * qa), np.inf),
                )
                root = np.where(dc[..., 0] < 0, np.minimum(root, -uc[..., 0] / dc[..., 0]), root)
                a = np.minimum(a, root.min(axis=1))
        return np.maximum(a, 0.0)


def solve_batch(pat: KKTPattern, batch: Batch, settings: F64, out: Output) -> None:
    """Solve a batch; same arguments and outputs as the compiled kernel (``out`` filled in place)."""
    A_vals, B_vals, P_vals, warm, X0, S0, Z0 = batch
    X, S, Z, TAU, KAPPA, STATUS, ITERS, INFO = out
    st = dict(zip(SETTING_KEYS, settings, strict=True))
    n, m, nz, _ = (int(v) for v in pat.dims)
    nk = n + m
    B = A_vals.shape[0]
    cones = _Cones(pat)
    q = pat.prog.q
    Am = np.zeros((B, m, n))
    Am[:, pat.prog.rows, pat.prog.cols] = A_vals
    reg = st["static_regularization_constant"]
    K0 = np.zeros((B, nk, nk))  # unregularised KKT without its H block (for refinement)
    K0[:, :n, n:] = Am.transpose(0, 2, 1)
    K0[:, n:, :n] = Am
    idx = np.arange(n)
    K0[:, idx, idx] = P_vals
    bscale = np.maximum(1.0, np.abs(B_vals))  # each row's primal residual against its own |b| (see lanes.finish)
    normq = float(np.abs(q).max(initial=0.0))
    active = np.ones(B, bool)
    diag = np.arange(nk)
    dreg = np.r_[np.full(n, reg), np.full(m, -reg)]

    def mv(M: F64, v: F64) -> F64:
        return np.matmul(M, v[..., None])[..., 0]

    def factor(H: F64) -> tuple[F64, F64]:
        """``(K, inverse of K + reg diag(I, -I))`` for dense H (B, m, m), by LAPACK."""
        K = K0.copy()
        K[:, n:, n:] = -H
        R = K.copy()
        R[:, diag, diag] += dreg
        R = np.where(np.isfinite(R), R, 0.0)
        R[~active] = np.eye(nk)  # frozen problems: keep LAPACK away from their numbers
        return K, np.linalg.inv(R)

    def solve(fac: tuple[F64, F64], rhs: F64) -> F64:
        K, Rinv = fac
        out = mv(Rinv, rhs)
        for _ in range(
            int(st["iterative_refinement_max_iter"]) if st["iterative_refinement"] == IR_MODES["always"] else 1
        ):
            out += mv(Rinv, rhs - mv(K, out))
        return out

    # start: x = 0, s = z = e (the cones' identity), tau = kappa = 1, as the compiled kernel
    rhs0 = np.concatenate([np.broadcast_to(-q, (B, n)), B_vals], axis=1)
    x = np.zeros((B, n))
    s = np.zeros((B, m))
    z = np.zeros((B, m))
    cones.add_e(s, np.ones(B))
    cones.add_e(z, np.ones(B))
    tau = np.ones(B)
    kappa = np.ones(B)
    if warm.any():
        sh = st["warm_start_shift"]
        x[warm], s[warm], z[warm] = X0[warm], S0[warm], Z0[warm]
        s[:, :nz] = 0.0
        kappa[warm] = sh
        for u in (s, z):
            mg = cones.margin(u)
            cones.add_e(u, np.where(warm & (mg < sh), sh - mg, 0.0))
    pending = np.full(B, -1)
    iters = np.zeros(B, np.int64)
    STATUS[:] = -1
    max_iter = int(st["max_iter"])
    while True:
        with np.errstate(all="ignore"):
            px = P_vals * x
            xpx = (x * px).sum(1)
            qx = x @ q
            bz = (B_vals * z).sum(1)
            aty = mv(Am.transpose(0, 2, 1), z)
            ax = mv(Am, x)
            rx = px + aty + q[None, :] * tau[:, None]
            rz = ax + s - B_vals * tau[:, None]
            rtau = qx + bz + kappa + xpx / tau
            pcost = (0.5 * xpx / tau + qx) / tau
            dcost = (-0.5 * xpx / tau - bz) / tau
            gap_abs = np.abs(pcost - dcost)
            gap_rel = gap_abs / np.maximum(1.0, np.minimum(np.abs(pcost), np.abs(dcost)))
            nx_, ns_, nzz = (np.abs(a).max(axis=1) for a in (x, s, z))
            res_p = (np.abs(rz) / bscale).max(axis=1) / tau
            res_d = np.abs(rx).max(axis=1) / tau
            kt = kappa / tau
            inf_p = np.abs(aty).max(axis=1) / np.maximum(1.0, nzz)
            inf_d = np.maximum(np.abs(px).max(axis=1), np.abs(ax + s).max(axis=1)) / np.maximum(1.0, nx_)
        final = (iters >= max_iter) | (pending >= 0)
        found = np.full(B, -1)
        for level, pre in ((0, "tol_"), (1, "reduced_tol_")):
            open_ = active & (found < 0) & (final if level else True)
            solved = (
                ((gap_abs < st[pre + "gap_abs"]) | (gap_rel < st[pre + "gap_rel"]))
                & (res_p < st[pre + "feas"])
                & (res_d < st[pre + "feas"] * np.maximum(1.0, normq + (nx_ + nzz) / tau))
            )
            check_inf = ((kt > st[pre + "ktratio"]) | final) & (iters > 0)
            pinf = (bz < -st[pre + "infeas_abs"]) & (inf_p < -st[pre + "infeas_rel"] * bz)
            dinf = (qx < -st[pre + "infeas_abs"]) & (inf_d < -st[pre + "infeas_rel"] * qx)
            code = np.where(
                (kt <= 1) & solved, SOLVED, np.where(check_inf & pinf, PINF, np.where(check_inf & dinf, DINF, -1))
            )
            hit = open_ & (code >= 0)
            found[hit] = code[hit] + ALMOST * level  # (the reduced level: AlmostSolved, ...)
        done = active & ((found >= 0) | final)
        STATUS[done] = np.where(found[done] >= 0, found[done], np.where(pending[done] >= 0, pending[done], MAXIT))
        ITERS[done] = iters[done]
        INFO[done] = np.stack([pcost, dcost, gap_abs, res_p, res_d], axis=1)[done]
        X[done], S[done], Z[done], TAU[done], KAPPA[done] = x[done], s[done], z[done], tau[done], kappa[done]
        active &= ~done
        if not active.any():
            return
        with np.errstate(all="ignore"):
            wn, soc, lam, ok = cones.scaling(s, z)
            hb = cones.h_blocks(wn, soc)
            fac = factor(cones.full(wn, hb))
            sol1 = solve(fac, rhs0)
            den = (
                -kappa / tau
                - xpx / tau**2
                + ((q + 2 * px / tau[:, None]) * sol1[:, :n]).sum(1)
                + (B_vals * sol1[:, n:]).sum(1)
            )
            mu = (kappa * tau + (s[:, nz:] * z[:, nz:]).sum(1)) / (cones.degree + 1)
            sigma = np.zeros(B)
            dtau_a = dkappa_a = np.zeros(B)
            dsa = dza = np.zeros((B, m))
            for phase in range(2):
                if phase == 0:
                    dkap = tau * kappa
                    t3 = s.copy()
                    t3[:, :nz] = 0.0
                else:
                    dkap = tau * kappa + dtau_a * dkappa_a - sigma * mu
                    ds_ = cones.circ(lam, lam) + cones.circ(
                        cones.apply_w(wn, soc, dsa, True), cones.apply_w(wn, soc, dza, False)
                    )
                    cones.add_e(ds_, -sigma * mu)
                    t3 = cones.apply_w(wn, soc, cones.inv_circ(lam, ds_), False)
                    t3[:, :nz] = 0.0
                rhs = np.concatenate([-(1 - sigma)[:, None] * rx, -(1 - sigma)[:, None] * rz + t3], axis=1)
                sol2 = solve(fac, rhs)
                num = (
                    -(1 - sigma) * rtau
                    + dkap / tau
                    - ((q + 2 * px / tau[:, None]) * sol2[:, :n]).sum(1)
                    - (B_vals * sol2[:, n:]).sum(1)
                )
                dtau = num / den
                dkappa = -(dkap + kappa * dtau) / tau
                dx = sol2[:, :n] + dtau[:, None] * sol1[:, :n]
                dz = sol2[:, n:] + dtau[:, None] * sol1[:, n:]
                ds = -t3 - cones.apply_h(wn, hb, dz)
                ds[:, :nz] = 0.0
                alpha = np.ones(B)
                alpha = np.where(dtau < 0, np.minimum(alpha, -tau / dtau), alpha)
                alpha = np.where(dkappa < 0, np.minimum(alpha, -kappa / dkappa), alpha)
                alpha = cones.step(z, dz, cones.step(s, ds, alpha))
                if phase == 0:
                    sigma = (1 - alpha) ** 3
                    dtau_a, dkappa_a, dsa, dza = dtau, dkappa, ds, dz
            a = np.minimum(1.0, st["max_step_fraction"] * alpha)
            good = ok & np.isfinite(dtau) & np.isfinite(dkappa) & np.isfinite(a)
            pending[active & ~good] = NUMERR
            move = active & good
            iters[move] += 1
            pending[move & (a < st["min_terminate_step_length"])] = INSUFF
            a = np.where(move, a, 0.0)
            x = np.where(move[:, None], x + a[:, None] * dx, x)
            s = np.where(move[:, None], s + a[:, None] * ds, s)
            z = np.where(move[:, None], z + a[:, None] * dz, z)
            tau = np.where(move, tau + a * dtau, tau)
            kappa = np.where(move, kappa + a * dkappa, kappa)
