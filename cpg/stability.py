"""Largest stable fixed step of RK4 and explicit Euler for a Matsuoka network (Eqs 1-2).

The network is piecewise linear: where a set of neurons is active (``u_i > 0``) its Jacobian is

    J = [[(-I + W D) / tau, -beta I / tau], [D / tau', -I / tau']]

with ``D`` the diagonal of the active set. A fixed step ``h`` is stable for a piece when every
eigenvalue ``lambda`` of ``J`` puts ``h lambda`` inside the method's stability region
(``|1 + z| <= 1`` for Euler, ``|1 + z + z^2/2 + z^3/6 + z^4/24| <= 1`` for RK4).
:func:`max_stable_step` returns the largest such ``h`` over every active set (all ``2^n`` of
them up to ``n = 8`` neurons; beyond, the all-active and all-inactive pieces), found by
bisection on each eigenvalue. :func:`~cpg.simulate` and :func:`~cpg.step` refuse a larger
step with :class:`~cpg.errors.StepTooLargeError` instead of returning a blown-up trajectory.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["max_stable_step"]

#: neurons up to which every active set is checked
_ALL_SETS_UP_TO = 8
#: limits of small sets of networks already analysed: (method, n, parameter bytes) -> step [s]
_CACHE: dict[tuple[str, int, bytes], float] = {}


def _amplification(z: NDArray[np.complex128], method: str) -> NDArray[np.float64]:
    if method == "euler":
        return np.abs(1.0 + z)
    return np.abs(1.0 + z + z**2 / 2.0 + z**3 / 6.0 + z**4 / 24.0)


def _jacobians(
    inv_tau: NDArray[np.float64], inv_taup: NDArray[np.float64], beta: NDArray[np.float64], W: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Jacobians of every piece, shape (B, P, 2n, 2n), for (B,) parameters and (B, n, n) weights."""
    B, n = W.shape[0], W.shape[1]
    sets = np.array(list(itertools.product((0.0, 1.0), repeat=n)) if n <= _ALL_SETS_UP_TO else [(0.0,) * n, (1.0,) * n])
    P = sets.shape[0]
    eye = np.eye(n)
    J = np.zeros((B, P, 2 * n, 2 * n))
    it, ip, be = inv_tau[:, None, None, None], inv_taup[:, None, None, None], beta[:, None, None, None]
    WD = W[:, None, :, :] * sets[None, :, None, :]  # W @ diag(d)
    J[:, :, :n, :n] = (WD - eye) * it
    J[:, :, :n, n:] = -be * eye * it
    J[:, :, n:, :n] = sets[None, :, :, None] * eye * ip
    J[:, :, n:, n:] = -eye * ip
    return J


def _limits(lam: NDArray[Any], method: str) -> NDArray[np.float64]:
    """Largest ``h`` with ``h * lam`` stable, per eigenvalue (``inf`` where any ``h`` is)."""
    lam = np.asarray(lam, dtype=complex).ravel()
    mag = np.abs(lam)
    out = np.full(lam.shape, np.inf)
    # growing modes of the ODE itself are not the integrator's fault; zero modes never limit
    k = np.flatnonzero((lam.real <= 0) & (mag > 0))
    if k.size == 0:
        return out
    lk, mk = lam[k], mag[k]
    ok = lambda h: _amplification(h * lk, method) <= 1.0 + 1e-12  # noqa: E731
    hi = 1.0 / mk
    for _ in range(12):  # expand until unstable (at most |h lam| = 4096: then stable on the whole ray)
        grow = ok(hi)
        if not grow.any():
            break
        hi = np.where(grow, 2.0 * hi, hi)
    lo = np.zeros_like(hi)
    ray = ok(hi)  # still stable at |h lam| = 4096: stable for every step
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        good = ok(mid)
        lo = np.where(good, mid, lo)
        hi = np.where(good, hi, mid)
    out[k] = np.where(ray, np.inf, lo)
    return out


def max_stable_step(
    inv_tau: ArrayLike, inv_taup: ArrayLike, beta: ArrayLike, W: ArrayLike, method: str = "rk4"
) -> float:
    """Largest fixed step [s] that is stable for every piece of every network given.

    Parameters
    ----------
    inv_tau, inv_taup : float or array_like, shape (B,)
        ``1 / tau`` and ``1 / tau'`` [1/s].
    beta : float or array_like, shape (B,)
        Adaptation gain [-].
    W : array_like, shape (n, n) or (B, n, n)
        Signed weight matrices.
    method : {"rk4", "euler"}
        Integration scheme.
    """
    Wa = np.asarray(W, dtype=float)
    Wa = Wa[None] if Wa.ndim == 2 else Wa
    B, n = Wa.shape[0], Wa.shape[1]
    cols = [np.broadcast_to(np.asarray(a, dtype=float).ravel(), (B,)) for a in (inv_tau, inv_taup, beta)]
    rows = np.unique(np.column_stack([*cols, Wa.reshape(B, -1)]), axis=0)  # each distinct network once
    key = (method, n, rows.tobytes()) if rows.shape[0] <= 64 else None
    if key is not None and key in _CACHE:
        return _CACHE[key]
    lams = np.linalg.eigvals(_jacobians(rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3:].reshape(-1, n, n)))
    h = float(_limits(lams, method).min(initial=np.inf))
    if key is not None:
        if len(_CACHE) >= 1024:
            _CACHE.clear()
        _CACHE[key] = h
    return h
