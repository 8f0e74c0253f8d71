"""The numpy reference integrator of :mod:`cpg.integrate`: vectorised over the batch, the one the tests trust.

Layout as :mod:`cpg._kernels`: states ``(n, B)``, feedback ``(Ks, n, B)`` read at
``S[k * s_stride]``, recordings ``out_u[k // rec_every]``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from .integrate import _Pack

__all__ = ["deriv", "run_numpy"]


def deriv(
    pack: _Pack,
    u: NDArray[np.float64],
    v: NDArray[np.float64],
    S: NDArray[np.float64],
    y: NDArray[np.float64],
    du: NDArray[np.float64],
    dv: NDArray[np.float64],
) -> None:
    """Right-hand side of Eqs 1-2 on (n, B) arrays, written into ``du`` and ``dv``."""
    np.maximum(u, 0.0, out=y)
    np.einsum("ijb,jb->ib", pack.W, y, out=du)
    du -= u
    du -= pack.beta * v
    du += pack.u0
    du += S
    du *= pack.inv_tau
    np.subtract(y, v, out=dv)
    dv *= pack.inv_taup


def run_numpy(  # noqa: D103 - arguments as cpg.integrate._run
    method: str,
    pack: _Pack,
    state: tuple[NDArray[np.float64], NDArray[np.float64]],
    feed: tuple[NDArray[np.float64], int],
    sched: tuple[float, int, int],
    rec: tuple[NDArray[np.float64], NDArray[np.float64]],
    scratch: dict[str, NDArray[np.float64]] | None = None,
) -> None:
    u, v = state
    S, s_stride = feed
    dt, nsteps, rec_every = sched
    out_u, out_v = rec
    shape = u.shape
    if scratch is None:
        scratch = {k: np.empty(shape) for k in ("y", "pu", "pv", "ku", "kv", "au", "av")}
    y, pu, pv, ku, kv, au, av = (scratch[k] for k in ("y", "pu", "pv", "ku", "kv", "au", "av"))
    for k in range(nsteps):
        Sk = S[k * s_stride]
        if method == "rk4":
            deriv(pack, u, v, Sk, y, ku, kv)
            au[...] = ku
            av[...] = kv
            for h, wgt in ((0.5 * dt, 2.0), (0.5 * dt, 2.0), (dt, 1.0)):
                np.multiply(ku, h, out=pu)
                pu += u
                np.multiply(kv, h, out=pv)
                pv += v
                deriv(pack, pu, pv, Sk, y, ku, kv)
                au += wgt * ku
                av += wgt * kv
            u += (dt / 6.0) * au
            v += (dt / 6.0) * av
        else:
            deriv(pack, u, v, Sk, y, ku, kv)
            u += dt * ku
            v += dt * kv
        if rec_every > 0 and (k + 1) % rec_every == 0:
            out_u[(k + 1) // rec_every] = u
            out_v[(k + 1) // rec_every] = v
