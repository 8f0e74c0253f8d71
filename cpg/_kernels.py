"""Numba kernels for Eqs 1-3: the same maths as :mod:`cpg.integrate`'s numpy reference.

Layout: every state array is ``(n, B)`` (neuron-major, batch contiguous), parameters are
``(B,)`` and weights ``(n, n, B)``. Feedback ``S`` has shape ``(Ks, n, B)``; step ``k`` reads
``S[k * s_stride]`` (stride 0 holds one value for the whole call). When ``rec_every > 0`` the
state after every ``rec_every``-th step is written to ``out_u[k // rec_every]`` (index 0 is
the initial state, written by the caller).

Loop order: the batch is cut into chunks of :data:`CHUNK` networks copied to local arrays;
within a chunk, time runs in the outer loop and the batch in the inner loop, a straight,
branch-free pass over contiguous memory that LLVM vectorises.

On CPUs with AVX-512, LLVM's default tuning prefers 256-bit vectors. ``CPG_NUMBA_WIDE_VECTORS=1``
lifts that preference (the batched kernels are wide, regular loops). It is opt-in because
numba has one code generator per process: the setting (``numba.config.CPU_FEATURES``) changes
every kernel compiled after it, other packages' too, and only takes effect if nothing was
compiled earlier in the process; it is ignored when ``NUMBA_CPU_FEATURES`` is already set.

This module imports numba at import time; import it only through :mod:`cpg.integrate`.
"""

from __future__ import annotations

import logging
import os
from typing import Any

import numba as nb
import numba.core.config as _cfg_mod
import numpy as np

from ._numba_cache import cache_option

_cfg: Any = _cfg_mod


#: the environment switch that lifts LLVM's 256-bit preference for the whole process (opt-in)
WIDE_VECTORS = "CPG_NUMBA_WIDE_VECTORS"


def _wide_vectors_asked() -> bool:
    """Whether ``CPG_NUMBA_WIDE_VECTORS`` asks for the tuning: 1/true/yes/on; 0/false/no/off or unset do not.

    Any other value is read as 0 (numba's configuration left alone), with a warning naming it.
    """
    raw = os.environ.get(WIDE_VECTORS, "")
    value = raw.strip().lower()
    if value in ("1", "true", "yes", "on"):
        return True
    if value not in ("", "0", "false", "no", "off"):
        logging.getLogger("cpg").warning(
            "cpg: %s=%r is not one of 1/true/yes/on or 0/false/no/off: read as 0", WIDE_VECTORS, raw
        )
    return False


def _tune_vector_width() -> None:
    if not _wide_vectors_asked():
        return
    if _cfg.CPU_FEATURES is not None:
        return
    try:
        import llvmlite.binding as ll

        feats = ll.get_host_cpu_features().flatten()
    except Exception:  # pragma: no cover - exotic llvmlite builds
        return
    if "+avx512f" in feats.split(","):
        _cfg.CPU_NAME = _cfg.CPU_NAME or ll.get_host_cpu_name()
        _cfg.CPU_FEATURES = feats + ",-prefer-256-bit"


_tune_vector_width()

# Only FMA contraction is allowed: with "reassoc" (and the flags that come with it) a kernel
# inlined into a caller compiled without fastmath gave different bits when freshly compiled than
# when loaded from numba's cache. Contraction alone is deterministic and loses nothing here.
# Cached where numba can cache, else compiled in memory with one warning (cpg._numba_cache).
_opts: dict[str, Any] = {
    "nogil": True,
    "cache": cache_option(__file__),
    "fastmath": {"contract"},
}

#: Networks integrated together through all time steps (keeps the working set in L1).
CHUNK = 256


@nb.njit(**_opts)
def _f2(x0, x1, z0, z1, c0, c1, p):  # pragma: no cover - compiled
    """Right-hand side of Eqs 1-2 for one network; ``p`` as :func:`cpg.scalar.two_neuron_step`."""
    it, ip, be, a00, a01, a10, a11 = p
    y0 = max(x0, 0.0)
    y1 = max(x1, 0.0)
    return (
        (-x0 - be * z0 + a00 * y0 + a01 * y1 + c0) * it,
        (-x1 - be * z1 + a10 * y0 + a11 * y1 + c1) * it,
        (y0 - z0) * ip,
        (y1 - z1) * ip,
    )


@nb.njit(**_opts)
def two_neuron(state, feed, par, sched, rec):  # pragma: no cover - compiled
    """RK4 (``sched.rk4``) or explicit Euler for two-neuron networks, fused per network.

    ``state`` = (u, v) updated in place; ``feed`` = (S, s_stride); ``par`` = (inv_tau, inv_taup,
    beta, u0, W); ``sched`` = (dt, nsteps, rec_every, rk4); ``rec`` = (out_u, out_v).
    """
    u, v = state
    S, s_stride = feed
    inv_tau, inv_taup, beta, u0, W = par
    dt, nsteps, rec_every, rk4 = sched
    out_u, out_v = rec
    B = u.shape[1]
    C = min(CHUNK, B)
    X0 = np.empty(C)
    X1 = np.empty(C)
    Z0 = np.empty(C)
    Z1 = np.empty(C)
    P = np.empty((8, C))  # it, ip, beta, u0, w00, w01, w10, w11
    h2 = 0.5 * dt
    h6 = dt / 6.0
    for lo in range(0, B, C):
        m = min(C, B - lo)
        for i in range(m):
            b = lo + i
            X0[i] = u[0, b]
            X1[i] = u[1, b]
            Z0[i] = v[0, b]
            Z1[i] = v[1, b]
            P[0, i] = inv_tau[b]
            P[1, i] = inv_taup[b]
            P[2, i] = beta[b]
            P[3, i] = u0[b]
            P[4, i] = W[0, 0, b]
            P[5, i] = W[0, 1, b]
            P[6, i] = W[1, 0, b]
            P[7, i] = W[1, 1, b]
        for k in range(nsteps):
            s0 = S[k * s_stride, 0, lo : lo + m]
            s1 = S[k * s_stride, 1, lo : lo + m]
            for i in range(m):
                # the same maths as cpg.scalar.two_neuron_step, written out here: calling that
                # function (even inlined by numba) stops LLVM vectorising this loop
                p = (P[0, i], P[1, i], P[2, i], P[4, i], P[5, i], P[6, i], P[7, i])
                c0 = P[3, i] + s0[i]
                c1 = P[3, i] + s1[i]
                x0 = X0[i]
                x1 = X1[i]
                z0 = Z0[i]
                z1 = Z1[i]
                k0, k1, k2, k3 = _f2(x0, x1, z0, z1, c0, c1, p)
                if rk4:
                    l0, l1, l2, l3 = _f2(x0 + h2 * k0, x1 + h2 * k1, z0 + h2 * k2, z1 + h2 * k3, c0, c1, p)
                    m0, m1, m2, m3 = _f2(x0 + h2 * l0, x1 + h2 * l1, z0 + h2 * l2, z1 + h2 * l3, c0, c1, p)
                    n0, n1, n2, n3 = _f2(x0 + dt * m0, x1 + dt * m1, z0 + dt * m2, z1 + dt * m3, c0, c1, p)
                    X0[i] = x0 + h6 * (k0 + 2.0 * (l0 + m0) + n0)
                    X1[i] = x1 + h6 * (k1 + 2.0 * (l1 + m1) + n1)
                    Z0[i] = z0 + h6 * (k2 + 2.0 * (l2 + m2) + n2)
                    Z1[i] = z1 + h6 * (k3 + 2.0 * (l3 + m3) + n3)
                else:
                    X0[i] = x0 + dt * k0
                    X1[i] = x1 + dt * k1
                    Z0[i] = z0 + dt * k2
                    Z1[i] = z1 + dt * k3
            if rec_every > 0 and (k + 1) % rec_every == 0:
                r = (k + 1) // rec_every
                out_u[r, 0, lo : lo + m] = X0[:m]
                out_u[r, 1, lo : lo + m] = X1[:m]
                out_v[r, 0, lo : lo + m] = Z0[:m]
                out_v[r, 1, lo : lo + m] = Z1[:m]
        for i in range(m):
            b = lo + i
            u[0, b] = X0[i]
            u[1, b] = X1[i]
            v[0, b] = Z0[i]
            v[1, b] = Z1[i]


@nb.njit(**_opts)
def _deriv(pu, pv, Sk, par, y, du, dv):  # pragma: no cover
    inv_tau, inv_taup, beta, u0, W = par
    n, B = pu.shape
    for j in range(n):
        for b in range(B):
            y[j, b] = max(pu[j, b], 0.0)
    for i in range(n):
        for b in range(B):
            du[i, b] = -pu[i, b] - beta[b] * pv[i, b] + u0[b] + Sk[i, b]
        for j in range(n):
            for b in range(B):
                du[i, b] += W[i, j, b] * y[j, b]
        for b in range(B):
            du[i, b] *= inv_tau[b]
            dv[i, b] = (y[i, b] - pv[i, b]) * inv_taup[b]


@nb.njit(**_opts)
def general(state, feed, par, sched, rec):  # pragma: no cover - compiled
    """RK4 or explicit Euler for any ``n``, batch-inner loops (arguments as :func:`two_neuron`)."""
    u, v = state
    S, s_stride = feed
    dt, nsteps, rec_every, rk4 = sched
    out_u, out_v = rec
    n, B = u.shape
    y = np.empty((n, B))
    ku = np.empty((4, n, B))
    kv = np.empty((4, n, B))
    pu = np.empty((n, B))
    pv = np.empty((n, B))
    for k in range(nsteps):
        Sk = S[k * s_stride]
        _deriv(u, v, Sk, par, y, ku[0], kv[0])
        if rk4:
            for s in range(1, 4):
                h = dt if s == 3 else 0.5 * dt
                for i in range(n):
                    for b in range(B):
                        pu[i, b] = u[i, b] + h * ku[s - 1, i, b]
                        pv[i, b] = v[i, b] + h * kv[s - 1, i, b]
                _deriv(pu, pv, Sk, par, y, ku[s], kv[s])
            h6 = dt / 6.0
            for i in range(n):
                for b in range(B):
                    u[i, b] += h6 * (ku[0, i, b] + 2.0 * (ku[1, i, b] + ku[2, i, b]) + ku[3, i, b])
                    v[i, b] += h6 * (kv[0, i, b] + 2.0 * (kv[1, i, b] + kv[2, i, b]) + kv[3, i, b])
        else:
            for i in range(n):
                for b in range(B):
                    u[i, b] += dt * ku[0, i, b]
                    v[i, b] += dt * kv[0, i, b]
        if rec_every > 0 and (k + 1) % rec_every == 0:
            r = (k + 1) // rec_every
            out_u[r] = u
            out_v[r] = v


def run(method: str, state: tuple, feed: tuple, par: tuple, sched: tuple, rec: tuple) -> None:
    """Dispatch to the fused two-neuron kernel or the general one (``sched`` = (dt, nsteps, rec_every))."""
    kern = two_neuron if state[0].shape[0] == 2 else general
    kern(state, feed, par, (float(sched[0]), int(sched[1]), int(sched[2]), method == "rk4"), rec)
