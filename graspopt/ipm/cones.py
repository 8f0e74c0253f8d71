"""Cone operations of the compiled kernel on the rows ``nz..m-1``, lane-wise.

Zero-cone rows are skipped; ``tmp`` is a (4, L) scratch array (per-lane accumulators keep the
lane loop innermost). See :mod:`.kernel` for the lane layout.
"""

from __future__ import annotations

import math

from numba import njit

from .settings import FASTMATH, INNER

_jit = njit(fastmath=FASTMATH, error_model="numpy", **INNER)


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
    apply_w(tag, z, lam, nz, nn, soc_start, soc_dim, w, eta, 1.0, tmp)


@_jit
def apply_w(tag, v, out, nz, nn, soc_start, soc_dim, w, eta, sg, tmp):  # noqa: D103
    """Out = W v (``sg = 1.0``) or W^-1 v (``sg = -1.0``) on the cone rows.

    (A float, not a bool: numba compiles a function once per *literal* bool or int argument,
    and a float is never typed as a literal.)
    """
    L = len(tag)
    inverse = sg < 0.0
    for i in range(nz, nz + nn):
        for lane in range(L):
            out[i, lane] = v[i, lane] / w[i, lane] if inverse else v[i, lane] * w[i, lane]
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
