"""Matsuoka networks: neuron constants plus a signed weight matrix.

``W[i, j]`` is the weight from neuron ``j`` to neuron ``i`` in Eq 1; a **negative** weight is
inhibitory. The paper's Table I prints the magnitude 1.8 of a *mutual inhibition* network, so
the preset :func:`mutual_inhibition` uses ``W_12 = W_21 = -1.8`` (docs/paper_readings.md §1).
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import finite_array
from .errors import ParameterError, ShapeError
from .params import MatsuokaParams, load_toml_table

__all__ = [
    "Equilibrium",
    "MatsuokaNetwork",
    "NetworkBatch",
    "mutual_inhibition",
    "oscillation_condition",
]

#: largest batch :meth:`NetworkBatch.repeat` allocates (parameters and weights) [bytes]
MAX_BATCH_BYTES = 8e9


@dataclass(frozen=True)
class Equilibrium:
    """A fixed point of Eqs 1-2 for constant feedback ``S``.

    Attributes
    ----------
    u : ndarray, shape (n,)
        Inner states at the fixed point (``v = y = max(0, u)`` there).
    active : tuple of bool
        Which neurons fire (``u_i > 0``).
    eigenvalues : ndarray, shape (2 n,)
        Eigenvalues [1/s] of the linearisation in the active region.
    stable : bool
        True when every eigenvalue has a negative real part.
    """

    u: NDArray[np.float64]
    active: tuple[bool, ...]
    eigenvalues: NDArray[np.complex128]
    stable: bool


@dataclass(frozen=True)
class MatsuokaNetwork:
    """An ``n``-neuron Matsuoka network.

    Parameters
    ----------
    params : MatsuokaParams
        Neuron constants, shared by every neuron.
    weights : array_like, shape (n, n)
        Signed connection weights ``W[i, j]`` (from ``j`` to ``i``); negative is inhibitory.
        Self-connections ``W[i, i]`` are allowed.
    """

    params: MatsuokaParams = field(default_factory=MatsuokaParams)
    weights: NDArray[np.float64] = field(default_factory=lambda: np.array([[0.0, -1.8], [-1.8, 0.0]]))

    def __post_init__(self) -> None:
        if not isinstance(self.params, MatsuokaParams):
            raise ParameterError("params", self.params, "a MatsuokaParams instance")
        w = finite_array("weights", self.weights, (None, None))
        if w.shape[0] != w.shape[1] or w.shape[0] < 1:
            raise ShapeError("weights", f"array of shape {w.shape}", "a square (n, n) matrix, n >= 1")
        w.setflags(write=False)
        object.__setattr__(self, "weights", w)

    # The default dataclass __eq__ would compare arrays element-wise; compare by value instead.
    def __eq__(self, other: object) -> bool:
        if not isinstance(other, MatsuokaNetwork):
            return NotImplemented
        return self.params == other.params and np.array_equal(self.weights, other.weights)

    __hash__ = None  # type: ignore[assignment]

    @property
    def n(self) -> int:
        """Number of neurons."""
        return int(self.weights.shape[0])

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> MatsuokaNetwork:
        """Build from ``{"params": {...}, "weights": [[...], ...]}`` (TOML layout)."""
        for key in data:
            if key not in ("params", "weights"):
                raise ParameterError(str(key), data[key], "one of the fields ['params', 'weights']")
        params = MatsuokaParams.from_dict(data.get("params", {}))
        if "weights" not in data:
            return mutual_inhibition(params=params)
        return cls(params=params, weights=np.asarray(data["weights"], dtype=float))

    @classmethod
    def from_toml(cls, path: str | Path, table: str | None = "network") -> MatsuokaNetwork:
        """Load from a TOML file: ``[network] weights = [[0, -1.8], [-1.8, 0]]`` and
        ``[network.params] tau = 1.0 ...``.
        """  # noqa: D205
        return cls.from_dict(load_toml_table(path, table))

    def to_dict(self) -> dict[str, Any]:
        """Return a TOML-serialisable ``dict``."""
        return {"params": self.params.to_dict(), "weights": self.weights.tolist()}

    def equilibria(self, S: ArrayLike | None = None) -> list[Equilibrium]:
        """Enumerate every fixed point for constant feedback ``S`` (shape (n,)).

        Each subset ``A`` of firing neurons gives at most one candidate, found by solving
        ``((1 + beta) I - W_AA) u_A = u0 + S_A``; it is kept when its sign pattern is consistent.
        The cost is ``2**n`` small solves, fine for the networks of this toolkit (n <= 12).
        """
        n = self.n
        if n > 12:
            raise ParameterError("n", n, "<= 12 neurons for equilibrium enumeration")
        p = self.params
        c = np.full(n, p.u0) + (np.zeros(n) if S is None else finite_array("S", S, (n,)))
        W = self.weights
        found: list[Equilibrium] = []
        for mask in itertools.product((False, True), repeat=n):
            act = np.array(mask)
            u = np.zeros(n)
            if act.any():
                M = (1.0 + p.beta) * np.eye(int(act.sum())) - W[np.ix_(act, act)]
                try:
                    u[act] = np.linalg.solve(M, c[act])
                except np.linalg.LinAlgError:
                    continue
            y = np.where(act, u, 0.0)
            u[~act] = (W @ y + c)[~act]
            if np.any(u[act] <= 0.0) or np.any(u[~act] > 0.0):
                continue
            D = np.diag(act.astype(float))
            J = np.block(
                [
                    [(-np.eye(n) + W @ D) / p.tau, -p.beta * np.eye(n) / p.tau],
                    [D / p.tau_prime, -np.eye(n) / p.tau_prime],
                ]
            )
            eig = np.linalg.eigvals(J)
            found.append(Equilibrium(u, tuple(bool(a) for a in act), eig, bool(np.all(eig.real < 0))))
        return found

    def oscillates(self, S: ArrayLike | None = None) -> bool:
        """Return True when the network has no stable fixed point for constant ``S``.

        Matsuoka networks have bounded trajectories, so without a stable fixed point they
        settle on a sustained oscillation. For the symmetric two-neuron network this is
        exactly the analytic condition :func:`oscillation_condition`.
        """
        return not any(e.stable for e in self.equilibria(S))


def oscillation_condition(params: MatsuokaParams, inhibition: float) -> bool:
    """Analytic oscillation condition of the symmetric two-neuron oscillator.

    Parameters
    ----------
    params : MatsuokaParams
        Neuron constants.
    inhibition : float
        Magnitude ``a >= 0`` of the mutual inhibition (``W_12 = W_21 = -a``).

    Returns
    -------
    bool
        ``1 + tau / tau' < a < 1 + beta`` (Matsuoka 1985; docs/paper_readings.md §1).
    """
    a = float(inhibition)
    return 1.0 + params.tau / params.tau_prime < a < 1.0 + params.beta


def mutual_inhibition(inhibition: float = 1.8, params: MatsuokaParams | None = None) -> MatsuokaNetwork:
    """Build the paper's two-neuron mutual inhibition network (Fig 5a, Table I).

    Parameters
    ----------
    inhibition : float
        Magnitude of the inhibitory weight, >= 0; the signed weights are ``-inhibition``.
    params : MatsuokaParams, optional
        Neuron constants; Table I values (tau=1 s, tau'=9 s, beta=6, u0=10) by default.
    """
    a = float(inhibition)
    if not np.isfinite(a) or a < 0.0:
        raise ParameterError("inhibition", inhibition, ">= 0 and finite (the magnitude; sign is -)")
    return MatsuokaNetwork(
        params=params if params is not None else MatsuokaParams(),
        weights=np.array([[0.0, -a], [-a, 0.0]]),
    )


@dataclass(frozen=True)
class NetworkBatch:
    """``B`` independent networks with the same neuron count, stored as arrays.

    Attributes
    ----------
    tau, tau_prime, beta, u0 : ndarray, shape (B,)
        Per-network neuron constants (seconds for the time constants).
    weights : ndarray, shape (B, n, n)
        Per-network signed weight matrices.
    """

    tau: NDArray[np.float64]
    tau_prime: NDArray[np.float64]
    beta: NDArray[np.float64]
    u0: NDArray[np.float64]
    weights: NDArray[np.float64]

    def __post_init__(self) -> None:
        w = finite_array("weights", self.weights, (None, None, None))
        B, n, n2 = w.shape
        if n != n2 or n < 1 or B < 1:
            raise ShapeError("weights", f"array of shape {w.shape}", "shape (B, n, n), B, n >= 1")
        for name, low in (("tau", 0.0), ("tau_prime", 0.0), ("beta", None), ("u0", None)):
            arr = finite_array(name, getattr(self, name), (B,))
            if low is not None and np.any(arr <= low):
                i = int(np.argmax(arr <= low))
                raise ParameterError(f"{name}[{i}]", float(arr[i]), "> 0 and finite")
            if name == "beta" and np.any(arr < 0):
                i = int(np.argmax(arr < 0))
                raise ParameterError(f"beta[{i}]", float(arr[i]), ">= 0 and finite")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        w.setflags(write=False)
        object.__setattr__(self, "weights", w)

    @property
    def size(self) -> int:
        """Number of networks ``B``."""
        return int(self.weights.shape[0])

    @property
    def n(self) -> int:
        """Number of neurons per network."""
        return int(self.weights.shape[1])

    @classmethod
    def from_networks(cls, networks: Sequence[MatsuokaNetwork]) -> NetworkBatch:
        """Stack a sequence of networks with the same ``n``."""
        if len(networks) == 0:
            raise ParameterError("networks", networks, "a non-empty sequence")
        n = networks[0].n
        for i, net in enumerate(networks):
            if net.n != n:
                raise ShapeError(f"networks[{i}].n", net.n, f"{n} (all networks the same size)")
        return cls(
            tau=np.array([x.params.tau for x in networks]),
            tau_prime=np.array([x.params.tau_prime for x in networks]),
            beta=np.array([x.params.beta for x in networks]),
            u0=np.array([x.params.u0 for x in networks]),
            weights=np.stack([x.weights for x in networks]),
        )

    @classmethod
    def repeat(cls, network: MatsuokaNetwork, size: int) -> NetworkBatch:
        """``size`` copies of one network (each can still get its own feedback input)."""
        if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 1:
            raise ParameterError("size", size, "an integer >= 1")
        p, B = network.params, int(size)
        need = B * (4 + network.n * network.n) * 8
        if need > MAX_BATCH_BYTES:
            raise ParameterError("size", size, f"a batch of at most {MAX_BATCH_BYTES / 1e9:.0f} GB of parameters")
        return cls(
            tau=np.full(B, p.tau),
            tau_prime=np.full(B, p.tau_prime),
            beta=np.full(B, p.beta),
            u0=np.full(B, p.u0),
            weights=np.broadcast_to(network.weights, (B, network.n, network.n)).copy(),
        )

    def network(self, b: int) -> MatsuokaNetwork:
        """Return network ``b`` of the batch as a :class:`MatsuokaNetwork`."""
        return MatsuokaNetwork(
            MatsuokaParams(float(self.tau[b]), float(self.tau_prime[b]), float(self.beta[b]), float(self.u0[b])),
            self.weights[b].copy(),
        )
