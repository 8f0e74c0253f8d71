"""Cone operations of the compiled kernel on the rows ``nz..m-1``, lane-wise.

Zero-cone rows are skipped; ``tmp`` is a (4, L) scratch array (per-lane accumulators keep the
lane loop innermost). See :mod:`.kernel` for the lane layout. Each block of rows (the
non-negative rows, each second-order cone) is addressed through views starting at its first
row, indexed from 0: numba then knows every index is non-negative and emits no wrap-around
test on each access (it did for ``r + j`` with ``r`` read from an array).
"""

from __future__ import annotations

import math

from .jit import hot
from .scalar import fmax, fmin

# ----------------------------------------------------------------------------------------
# cone operations on the rows nz..m-1 (zero-cone rows are skipped), lane-wise; ``tmp`` is a
# (4, L) scratch array (per-lane accumulators keep the lane loop innermost)


@hot
def add_e(tag, v, a, nz, nn, soc_start):  # noqa: D103
    """V += a e per lane (e: identity of the cone product)."""
    L = len(tag)
    vn = v[nz : nz + nn]
    for i in range(nn):
        for lane in range(L):
            vn[i, lane] += a[lane]
    for c in range(soc_start.size):
        vc = v[soc_start[c] :]
        for lane in range(L):
            vc[0, lane] += a[lane]


@hot
def nt_scaling(tag, s, z, nz, nn, soc_start, soc_dim, w, eta, lam, ok, tmp):  # noqa: D103
    """Nesterov-Todd scaling: w (per row), eta (per SOC), lam = W z; ok[lane] = interior."""
    L = len(tag)
    for lane in range(L):
        ok[lane] = True
    sn, zn, wn = s[nz : nz + nn], z[nz : nz + nn], w[nz : nz + nn]
    for i in range(nn):
        for lane in range(L):
            si, zi = sn[i, lane], zn[i, lane]
            ok[lane] = ok[lane] and si > 0.0 and zi > 0.0
            wn[i, lane] = math.sqrt(abs(si / zi))
    ns, nzz, ssc, zsc = tmp[0], tmp[1], tmp[2], tmp[3]
    for c in range(soc_start.size):
        r, dd = soc_start[c], soc_dim[c]
        sc, zc, wc = s[r : r + dd], z[r : r + dd], w[r : r + dd]
        for lane in range(L):
            ns[lane] = 0.0
            nzz[lane] = 0.0
        for j in range(1, dd):
            for lane in range(L):
                ns[lane] += sc[j, lane] * sc[j, lane]
                nzz[lane] += zc[j, lane] * zc[j, lane]
        for lane in range(L):
            a = math.sqrt(ns[lane])
            b = math.sqrt(nzz[lane])
            s0, z0 = sc[0, lane], zc[0, lane]
            sdet = (s0 - a) * (s0 + a)
            zdet = (z0 - b) * (z0 + b)
            good = s0 - a > 0.0 and z0 - b > 0.0 and sdet > 0.0 and zdet > 0.0
            ok[lane] = ok[lane] and good
            ssc[lane] = math.sqrt(sdet) if good else 1.0
            zsc[lane] = math.sqrt(zdet) if good else 1.0
            ns[lane] = 0.0  # now: s_bar' z_bar
        for j in range(dd):
            for lane in range(L):
                ns[lane] += sc[j, lane] * zc[j, lane]
        for lane in range(L):
            g2 = 2.0 * math.sqrt(0.5 * (1.0 + ns[lane] / (ssc[lane] * zsc[lane])))
            wc[0, lane] = (sc[0, lane] / ssc[lane] + zc[0, lane] / zsc[lane]) / g2
            eta[c, lane] = math.sqrt(ssc[lane] / zsc[lane])
            nzz[lane] = g2
        for j in range(1, dd):
            for lane in range(L):
                wc[j, lane] = (sc[j, lane] / ssc[lane] - zc[j, lane] / zsc[lane]) / nzz[lane]
    apply_w(tag, z, lam, nz, nn, soc_start, soc_dim, w, eta, 1.0, tmp)


@hot
def apply_w(tag, v, out, nz, nn, soc_start, soc_dim, w, eta, sg, tmp):  # noqa: D103
    """Out = W v (``sg = 1.0``) or W^-1 v (``sg = -1.0``) on the cone rows.

    (A float, not a bool: numba compiles a function once per *literal* bool or int argument,
    and a float is never typed as a literal.)
    """
    L = len(tag)
    inverse = sg < 0.0
    vn, on, wn = v[nz : nz + nn], out[nz : nz + nn], w[nz : nz + nn]
    for i in range(nn):
        for lane in range(L):
            on[i, lane] = vn[i, lane] / wn[i, lane] if inverse else vn[i, lane] * wn[i, lane]
    dot, f = tmp[0], tmp[1]
    for c in range(soc_start.size):
        r, dd = soc_start[c], soc_dim[c]
        vc, oc, wc = v[r : r + dd], out[r : r + dd], w[r : r + dd]
        for lane in range(L):
            dot[lane] = 0.0
        for j in range(1, dd):
            for lane in range(L):
                dot[lane] += wc[j, lane] * vc[j, lane]
        for lane in range(L):
            e = 1.0 / eta[c, lane] if inverse else eta[c, lane]
            w0, v0 = wc[0, lane], vc[0, lane]
            oc[0, lane] = e * (w0 * v0 + sg * dot[lane])
            f[lane] = sg * v0 + dot[lane] / (1.0 + w0)
            dot[lane] = e
        for j in range(1, dd):
            for lane in range(L):
                oc[j, lane] = dot[lane] * (vc[j, lane] + f[lane] * wc[j, lane])


@hot
def apply_h(tag, v, out, nz, nn, soc_start, soc_dim, w, eta, tmp):  # noqa: D103
    """Out = H v = W W v on the cone rows, 0 on the zero-cone rows."""
    L = len(tag)
    for i in range(nz):
        for lane in range(L):
            out[i, lane] = 0.0
    vn, on, wn = v[nz : nz + nn], out[nz : nz + nn], w[nz : nz + nn]
    for i in range(nn):
        for lane in range(L):
            on[i, lane] = wn[i, lane] * wn[i, lane] * vn[i, lane]
    dot = tmp[0]
    for c in range(soc_start.size):
        r, dd = soc_start[c], soc_dim[c]
        vc, oc, wc = v[r : r + dd], out[r : r + dd], w[r : r + dd]
        for lane in range(L):
            dot[lane] = 0.0
        for j in range(dd):
            for lane in range(L):
                dot[lane] += wc[j, lane] * vc[j, lane]
        for lane in range(L):
            e2 = eta[c, lane] * eta[c, lane]
            oc[0, lane] = e2 * (2.0 * wc[0, lane] * dot[lane] - vc[0, lane])
            dot[lane] *= 2.0 * e2
        for j in range(1, dd):
            for lane in range(L):
                e2 = eta[c, lane] * eta[c, lane]
                oc[j, lane] = dot[lane] * wc[j, lane] + e2 * vc[j, lane]


@hot
def circ(tag, u, v, out, nz, nn, soc_start, soc_dim, tmp):  # noqa: D103
    """Jordan product out = u o v."""
    L = len(tag)
    un, vn, on = u[nz : nz + nn], v[nz : nz + nn], out[nz : nz + nn]
    for i in range(nn):
        for lane in range(L):
            on[i, lane] = un[i, lane] * vn[i, lane]
    dot = tmp[0]
    for c in range(soc_start.size):
        r, dd = soc_start[c], soc_dim[c]
        uc, vc, oc = u[r : r + dd], v[r : r + dd], out[r : r + dd]
        for lane in range(L):
            dot[lane] = 0.0
        for j in range(dd):
            for lane in range(L):
                dot[lane] += uc[j, lane] * vc[j, lane]
        for j in range(1, dd):
            for lane in range(L):
                oc[j, lane] = uc[0, lane] * vc[j, lane] + vc[0, lane] * uc[j, lane]
        for lane in range(L):
            oc[0, lane] = dot[lane]


@hot
def inv_circ(tag, lam, v, out, nz, nn, soc_start, soc_dim, tmp):  # noqa: D103
    """Solve lam o out = v for out (Jordan product; out = lam^-1 v)."""
    L = len(tag)
    ln, vn, on = lam[nz : nz + nn], v[nz : nz + nn], out[nz : nz + nn]
    for i in range(nn):
        for lane in range(L):
            on[i, lane] = vn[i, lane] / ln[i, lane]
    n2, dot = tmp[0], tmp[1]
    for c in range(soc_start.size):
        r, dd = soc_start[c], soc_dim[c]
        lc, vc, oc = lam[r : r + dd], v[r : r + dd], out[r : r + dd]
        for lane in range(L):
            n2[lane] = 0.0
            dot[lane] = 0.0
        for j in range(1, dd):
            for lane in range(L):
                n2[lane] += lc[j, lane] * lc[j, lane]
                dot[lane] += lc[j, lane] * vc[j, lane]
        for lane in range(L):
            l0 = lc[0, lane]
            nl = math.sqrt(n2[lane])
            oc[0, lane] = (l0 * vc[0, lane] - dot[lane]) / ((l0 - nl) * (l0 + nl))
        for j in range(1, dd):
            for lane in range(L):
                oc[j, lane] = (vc[j, lane] - oc[0, lane] * lc[j, lane]) / lc[0, lane]


@hot
def step_to_boundary(tag, u, du, nz, nn, soc_start, soc_dim, a, tmp):  # noqa: D103
    """a[lane] = min(a[lane], largest step keeping u + a du in the cone product)."""
    L = len(tag)
    un, dn = u[nz : nz + nn], du[nz : nz + nn]
    for i in range(nn):
        for lane in range(L):
            if dn[i, lane] < 0.0:
                a[lane] = fmin(a[lane], -un[i, lane] / dn[i, lane])
    qa, qb, qc = tmp[0], tmp[1], tmp[2]
    for c in range(soc_start.size):
        r, dd = soc_start[c], soc_dim[c]
        uc, dc = u[r : r + dd], du[r : r + dd]
        for lane in range(L):
            u0, d0 = uc[0, lane], dc[0, lane]
            qa[lane] = d0 * d0
            qb[lane] = u0 * d0
            qc[lane] = u0 * u0
        for j in range(1, dd):
            for lane in range(L):
                qa[lane] -= dc[j, lane] * dc[j, lane]
                qb[lane] -= uc[j, lane] * dc[j, lane]
                qc[lane] -= uc[j, lane] * uc[j, lane]
        for lane in range(L):
            u0, d0 = uc[0, lane], dc[0, lane]
            b2 = 2.0 * qb[lane]
            cc = fmax(qc[lane], 0.0)
            disc = b2 * b2 - 4.0 * qa[lane] * cc
            # one square root for both branches (where the first takes it, disc >= 0 and the two are
            # the same number; the lane loop computes both branches, so this saved one per lane and cone)
            sq = math.sqrt(fmax(disc, 0.0))
            root = math.inf
            if b2 < 0.0:
                if disc >= 0.0:
                    root = 2.0 * cc / (-b2 + sq)
            elif qa[lane] < 0.0:
                root = (-b2 - sq) / (2.0 * qa[lane])
            if d0 < 0.0:  # the head must stay non-negative too (rounding near the apex)
                root = fmin(root, -u0 / d0)
            a[lane] = fmax(fmin(a[lane], root), 0.0)
