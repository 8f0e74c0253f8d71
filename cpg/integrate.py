"""Fixed-step integration of Matsuoka networks (RK4 and explicit Euler), single or batched.

Two implementations share one data layout and one set of semantics:

* ``backend="numpy"``: a plain vectorised numpy reference, the one the tests trust;
* ``backend="numba"``: compiled kernels in :mod:`cpg._kernels` (time outer, batch inner),
  used automatically (``backend="auto"``) when numba is installed (extra ``fast``).

The feedback ``S`` is held constant during a step (zero-order hold), as a controller that
updates it every tick would. Times are in seconds; ``u``, ``v``, ``y`` and ``S`` are
dimensionless.

Entry points
------------
:func:`simulate`
    Integrate for a duration and return a :class:`Trajectory`.
:func:`init_state` and :func:`step`
    Streaming API for closed loops: ``step(state, S, dt)`` advances a :class:`CPGState` in
    place, without allocating, so a controller can feed ``S`` every control tick.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import finite_array, positive
from .errors import MissingExtraError, NumericalError, ParameterError, ShapeError, StepTooLargeError
from .network import MatsuokaNetwork, NetworkBatch
from .stability import max_stable_step

__all__ = [
    "Backend",
    "CPGState",
    "Method",
    "Trajectory",
    "default_backend",
    "init_state",
    "simulate",
    "step",
]

Method = Literal["rk4", "euler"]
Backend = Literal["auto", "numpy", "numba"]
_METHODS = ("rk4", "euler")
#: largest recording :func:`simulate` allocates (u and v together) [bytes]
MAX_RECORD_BYTES = 8e9


def _have_numba() -> bool:
    return importlib.util.find_spec("numba") is not None


def default_backend() -> str:
    """Return the backend ``"auto"`` resolves to: ``"numba"`` if installed, else ``"numpy"``."""
    return "numba" if _have_numba() else "numpy"


def _resolve_backend(backend: str) -> str:
    if backend == "auto":
        return default_backend()
    if backend == "numba":
        if not _have_numba():
            raise MissingExtraError("numba", "fast", "backend='numba'")
        return backend
    if backend == "numpy":
        return backend
    raise ParameterError("backend", backend, "one of 'auto', 'numpy', 'numba'")


def _check_method(method: str) -> str:
    if method not in _METHODS:
        raise ParameterError("method", method, "one of 'rk4', 'euler'")
    return method


class _Pack:
    """Network parameters laid out for the kernels: (B,) vectors and (n, n, B) weights."""

    __slots__ = ("inv_tau", "inv_taup", "beta", "u0", "W", "n", "B", "batched", "_hmax")

    def __init__(self, net: MatsuokaNetwork | NetworkBatch) -> None:
        if isinstance(net, MatsuokaNetwork):
            p = net.params
            self.inv_tau = np.array([1.0 / p.tau])
            self.inv_taup = np.array([1.0 / p.tau_prime])
            self.beta = np.array([p.beta])
            self.u0 = np.array([p.u0])
            self.W = np.ascontiguousarray(net.weights[:, :, None])
            self.batched = False
        elif isinstance(net, NetworkBatch):
            self.inv_tau = 1.0 / net.tau
            self.inv_taup = 1.0 / net.tau_prime
            self.beta = net.beta.copy()
            self.u0 = net.u0.copy()
            self.W = np.ascontiguousarray(np.transpose(net.weights, (1, 2, 0)))
            self.batched = True
        else:
            raise ParameterError("network", type(net).__name__, "a MatsuokaNetwork or NetworkBatch")
        self.n, self.B = int(self.W.shape[0]), int(self.W.shape[2])
        self._hmax: dict[str, float] = {}

    def check_step(self, h: float, method: str) -> None:
        """Raise :class:`StepTooLargeError` when ``h`` is beyond the method's stability limit."""
        hmax = self._hmax.get(method)
        if hmax is None:
            W = np.transpose(self.W, (2, 0, 1))
            hmax = self._hmax[method] = max_stable_step(self.inv_tau, self.inv_taup, self.beta, W, method)
        if h > hmax:
            raise StepTooLargeError("dt", h, f"<= {hmax:.4g} s, the {method} stability limit for these time constants")


class CPGState:
    """Mutable integration state of one network or a batch.

    Internally the arrays are stored neuron-major, shape ``(n, B)``; the properties return
    views in the user's layout: ``(n,)`` for a single network, ``(B, n)`` for a batch.

    Attributes
    ----------
    t : float
        Time [s] of the state.
    """

    def __init__(self, pack: _Pack, u: NDArray[np.float64], v: NDArray[np.float64], t: float) -> None:
        self._pack = pack
        self._u = u  # (n, B)
        self._v = v
        self._S = np.zeros((1, pack.n, pack.B))
        self._dummy = np.zeros((0, pack.n, pack.B))
        self._scratch: dict[str, NDArray[np.float64]] | None = None
        self.t = float(t)

    def _view(self, a: NDArray[np.float64]) -> NDArray[np.float64]:
        return a.T if self._pack.batched else a[:, 0]

    @property
    def u(self) -> NDArray[np.float64]:
        """Inner states, shape ``(n,)`` or ``(B, n)`` (a view: writing to it changes the state)."""
        return self._view(self._u)

    @property
    def v(self) -> NDArray[np.float64]:
        """Adaptation states, shape ``(n,)`` or ``(B, n)`` (a view)."""
        return self._view(self._v)

    @property
    def y(self) -> NDArray[np.float64]:
        """Outputs ``max(0, u)``, shape ``(n,)`` or ``(B, n)`` (a new array)."""
        return np.maximum(self.u, 0.0)

    @property
    def n(self) -> int:
        """Neurons per network."""
        return self._pack.n

    def copy(self) -> CPGState:
        """Return an independent copy of the state (same network)."""
        return CPGState(self._pack, self._u.copy(), self._v.copy(), self.t)


def init_state(
    network: MatsuokaNetwork | NetworkBatch,
    u: ArrayLike | None = None,
    v: ArrayLike | None = None,
    t: float = 0.0,
) -> CPGState:
    """Create the integration state of ``network``.

    Parameters
    ----------
    network : MatsuokaNetwork or NetworkBatch
        The network(s) to integrate.
    u, v : array_like, optional
        Initial inner and adaptation states, shape ``(n,)`` (broadcast over a batch) or
        ``(B, n)``. Default: ``u = (1, 0, ..., 0)``, ``v = 0``. The asymmetry matters: a
        perfectly symmetric start of identical neurons stays symmetric.
    t : float
        Initial time [s].
    """
    pack = _Pack(network)
    n, B = pack.n, pack.B

    def arr(name: str, x: ArrayLike | None, default: NDArray[np.float64]) -> NDArray[np.float64]:
        if x is None:
            return np.broadcast_to(default[:, None], (n, B)).copy()
        a = np.asarray(x, dtype=float)
        if a.ndim == 1:
            a = finite_array(name, a, (n,))
            return np.broadcast_to(a[:, None], (n, B)).copy()
        if not pack.batched:
            raise ShapeError(name, f"array of shape {a.shape}", f"shape ({n},)")
        a = finite_array(name, a, (B, n))
        return a.T.copy()

    u_default = np.zeros(n)
    u_default[0] = 1.0
    return CPGState(pack, arr("u", u, u_default), arr("v", v, np.zeros(n)), t)


def _run(
    backend: str,
    method: str,
    pack: _Pack,
    state: tuple[NDArray[np.float64], NDArray[np.float64]],
    feed: tuple[NDArray[np.float64], int],
    sched: tuple[float, int, int],
    rec: tuple[NDArray[np.float64], NDArray[np.float64]],
    scratch: dict[str, NDArray[np.float64]] | None = None,
) -> None:
    """Integrate ``state`` = (u, v) in place: ``feed`` = (S, s_stride), ``sched`` = (dt, nsteps,
    rec_every), ``rec`` = (out_u, out_v) (see :mod:`cpg._kernels` for the layout).
    """  # noqa: D205
    if backend == "numba":
        from . import _kernels

        _kernels.run(method, state, feed, (pack.inv_tau, pack.inv_taup, pack.beta, pack.u0, pack.W), sched, rec)
    else:
        from .reference import run_numpy

        run_numpy(method, pack, state, feed, sched, rec, scratch)


# --------------------------------------------------------------------------- streaming API
def step(
    state: CPGState,
    S: ArrayLike | None,
    dt: float,
    *,
    substeps: int = 1,
    method: Method = "rk4",
    backend: Backend = "auto",
) -> CPGState:
    """Advance ``state`` in place by ``substeps`` steps of ``dt`` seconds with feedback ``S``.

    Parameters
    ----------
    state : CPGState
        State from :func:`init_state`; modified in place and returned.
    S : array_like or None
        Feedback held for the whole call: shape ``(n,)`` (single network, or broadcast over a
        batch) or ``(B, n)``. ``None`` means zero.
    dt : float
        Step length [s], > 0.
    substeps : int
        Number of steps to take, >= 1 (e.g. 10 steps of 1 ms per 100 Hz control tick).
    method : {"rk4", "euler"}
        Integration scheme.
    backend : {"auto", "numpy", "numba"}
        Implementation (see module docstring).

    Notes
    -----
    No array is allocated per call once the backend's scratch space exists (first call).
    """
    h = positive("dt", dt)
    _check_method(method)
    if int(substeps) < 1:
        raise ParameterError("substeps", substeps, "an integer >= 1")
    be = _resolve_backend(backend)
    state._pack.check_step(h, method)
    buf = state._S
    if S is None:
        buf.fill(0.0)
    else:
        try:
            s = np.asarray(S, dtype=float)
        except (TypeError, ValueError, OverflowError):
            raise ParameterError("S", type(S).__name__, "a real array") from None
        if not np.isfinite(s).all():
            raise ParameterError("S", "array with non-finite entries", "finite values")
        n, B = state._pack.n, state._pack.B
        if s.shape == (n,):
            buf[0] = s[:, None]
        elif state._pack.batched and s.shape == (B, n):
            buf[0] = s.T
        else:
            want = f"({n},)" + (f" or ({B}, {n})" if state._pack.batched else "")
            raise ShapeError("S", f"array of shape {s.shape}", f"shape {want}")
    if be == "numpy" and state._scratch is None:
        state._scratch = {k: np.empty_like(state._u) for k in ("y", "pu", "pv", "ku", "kv", "au", "av")}
    _run(
        be,
        method,
        state._pack,
        (state._u, state._v),
        (buf, 0),
        (h, int(substeps), 0),
        (state._dummy, state._dummy),
        state._scratch,
    )
    state.t += h * int(substeps)
    if not (np.isfinite(state._u).all() and np.isfinite(state._v).all()):
        raise NumericalError(f"cpg.step produced non-finite states at t = {state.t:g} s (is the feedback S sane?)")
    return state


# --------------------------------------------------------------------------- bulk API
@dataclass(frozen=True)
class Trajectory:
    """Recorded integration of a network or batch.

    Attributes
    ----------
    t : ndarray, shape (K,)
        Sample times [s].
    u, v : ndarray, shape (K, n) or (K, B, n)
        Inner and adaptation states at the sample times.
    final : CPGState
        State at the end of the run (continue from it with :func:`step` or ``initial=``).
    dt : float
        Step length [s].
    method, backend : str
        What produced the trajectory.
    """

    t: NDArray[np.float64]
    u: NDArray[np.float64]
    v: NDArray[np.float64]
    final: CPGState
    dt: float
    method: str
    backend: str

    @property
    def y(self) -> NDArray[np.float64]:
        """Outputs ``max(0, u)``, same shape as ``u``."""
        return np.maximum(self.u, 0.0)


def _feedback_array(S: ArrayLike | None, pack: _Pack, nsteps: int) -> tuple[NDArray[np.float64], int]:
    """Return feedback as ``(Ks, n, B)`` plus its per-step stride (0 constant, 1 per step)."""
    n, B = pack.n, pack.B
    if S is None:
        return np.zeros((1, n, B)), 0
    s = np.asarray(S, dtype=float)
    per_step = s.ndim == (3 if pack.batched else 2)
    if not np.all(np.isfinite(s)):
        raise ParameterError("S", "array with non-finite entries", "finite values")
    if pack.batched:
        if s.shape in ((n,), (B, n)):
            return np.ascontiguousarray(np.broadcast_to(s.T if s.ndim == 2 else s[:, None], (n, B))[None]), 0
        if per_step and s.shape == (nsteps, B, n):
            return np.ascontiguousarray(np.transpose(s, (0, 2, 1))), 1
        raise ShapeError("S", f"array of shape {s.shape}", f"shape ({n},), ({B}, {n}) or ({nsteps}, {B}, {n})")
    if s.shape == (n,):
        return np.ascontiguousarray(s[None, :, None]), 0
    if per_step and s.shape == (nsteps, n):
        return np.ascontiguousarray(s[:, :, None]), 1
    raise ShapeError("S", f"array of shape {s.shape}", f"shape ({n},) or ({nsteps}, {n})")


def simulate(
    network: MatsuokaNetwork | NetworkBatch,
    duration: float,
    dt: float = 1e-3,
    *,
    method: Method = "rk4",
    S: ArrayLike | None = None,
    initial: CPGState | None = None,
    record_every: int = 1,
    backend: Backend = "auto",
) -> Trajectory:
    """Integrate ``network`` for ``duration`` seconds with fixed steps.

    Parameters
    ----------
    network : MatsuokaNetwork or NetworkBatch
        One network, or ``B`` independent networks.
    duration : float
        Simulated time [s], > 0; the number of steps is ``round(duration / dt)``.
    dt : float
        Step length [s], > 0.
    method : {"rk4", "euler"}
        Classic fourth-order Runge-Kutta, or explicit Euler (for comparison).
    S : array_like, optional
        Feedback input: constant, shape ``(n,)`` or ``(B, n)``; or one value per step, shape
        ``(nsteps, n)`` / ``(nsteps, B, n)``.
    initial : CPGState, optional
        Start state (it is copied, not modified); default from :func:`init_state`.
    record_every : int
        Keep every ``record_every``-th step (>= 1), or 0 to keep only the initial and final
        states (a 10000-network, 30 s run at 1 ms would otherwise need 4.8 GB per variable).
    backend : {"auto", "numpy", "numba"}
        Implementation.

    Returns
    -------
    Trajectory
        Samples at ``t = t0 + k * record_every * dt``, including the initial state.
    """
    T = positive("duration", duration)
    h = positive("dt", dt)
    _check_method(method)
    be = _resolve_backend(backend)
    rec = int(record_every)
    if rec < 0 or rec != record_every:
        raise ParameterError("record_every", record_every, "an integer >= 0")
    nsteps = int(round(T / h))
    if nsteps < 1:
        raise ParameterError("duration", duration, f">= dt ({h})")
    state = (init_state(network) if initial is None else initial).copy()
    pack = state._pack
    if initial is not None:
        want = _Pack(network)
        if (pack.n, pack.B) != (want.n, want.B):
            raise ShapeError("initial", "state of another network shape", "a state of this network")
    pack.check_step(h, method)
    Sarr, stride = _feedback_array(S, pack, nsteps)
    t0 = state.t
    K = nsteps // rec + 1 if rec > 0 else 2
    need = 2 * K * pack.n * pack.B * 8
    if need > MAX_RECORD_BYTES:
        raise ParameterError(
            "duration",
            duration,
            f"a recording of at most {MAX_RECORD_BYTES / 1e9:.0f} GB (this one needs {need / 1e9:.3g} GB: "
            "shorten it, raise record_every or pass record_every=0)",
        )
    if rec > 0:
        out_u = np.empty((K, pack.n, pack.B))
        out_v = np.empty((K, pack.n, pack.B))
        out_u[0] = state._u
        out_v[0] = state._v
        t = t0 + h * rec * np.arange(K, dtype=np.float64)
    else:
        out_u = np.empty((0, pack.n, pack.B))
        out_v = out_u
        u_first, v_first = state._u.copy(), state._v.copy()  # the run overwrites the state
    _run(be, method, pack, (state._u, state._v), (Sarr, stride), (h, nsteps, rec), (out_u, out_v))
    state.t = t0 + h * nsteps
    if rec == 0:
        out_u = np.stack([u_first, state._u])
        out_v = np.stack([v_first, state._v])
        t = np.array([t0, state.t])
    if not (np.isfinite(state._u).all() and np.isfinite(state._v).all()):
        raise NumericalError("the integration produced non-finite states (check the feedback S and the parameters)")
    U = np.transpose(out_u, (0, 2, 1)) if pack.batched else out_u[:, :, 0]
    V = np.transpose(out_v, (0, 2, 1)) if pack.batched else out_v[:, :, 0]
    return Trajectory(t=t, u=U, v=V, final=state, dt=h, method=method, backend=be)
