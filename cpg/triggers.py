"""Motion triggers (contact / return commands) and finger-group flags (docs/paper_readings.md §1).

* A **contact command** of neuron ``i`` is the instant its output ``y_i`` rises from 0 to a
  positive value, i.e. ``u_i`` crosses 0 upwards.
* A **return command** is the instant ``y_i`` falls back to 0, i.e. ``u_i`` crosses 0
  downwards.

Crossings are located between integration steps by linear interpolation of ``u`` (error
``O(dt^2)`` in time), never by thresholding a plotted curve.

A finger group (by default N1 -> fingers 1 and 3, N2 -> fingers 2 and 4; zero-based
``finger_neuron = (0, 1, 0, 1)``) grasps from its neuron's contact command to its return
command, i.e. exactly while ``y_i > 0``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import ParameterError, ShapeError

__all__ = [
    "PAPER_FINGER_NEURON",
    "TriggerDetector",
    "TriggerEvent",
    "Triggers",
    "find_triggers",
    "group_flags",
]

#: The paper's assignment: N1 drives fingers 1 and 3, N2 drives fingers 2 and 4 (zero-based).
PAPER_FINGER_NEURON: tuple[int, ...] = (0, 1, 0, 1)


@dataclass(frozen=True)
class Triggers:
    """Trigger times of every neuron of one trajectory.

    Attributes
    ----------
    contact : tuple of ndarray
        ``contact[i]`` holds the contact-command times [s] of neuron ``i``, ascending.
    release : tuple of ndarray
        ``release[i]`` holds the return-command times [s] of neuron ``i``, ascending.
    """

    contact: tuple[NDArray[np.float64], ...]
    release: tuple[NDArray[np.float64], ...]

    @property
    def n(self) -> int:
        """Number of neurons."""
        return len(self.contact)


def _crossings(t: NDArray[np.float64], x: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Upward (<= 0 to > 0) and downward (> 0 to <= 0) zero crossings of ``x(t)``."""
    pos = x > 0.0
    up = np.flatnonzero(~pos[:-1] & pos[1:])
    down = np.flatnonzero(pos[:-1] & ~pos[1:])

    def interp(idx: NDArray[np.intp]) -> NDArray[np.float64]:
        x0, x1 = x[idx], x[idx + 1]
        frac = np.where(x1 != x0, -x0 / np.where(x1 != x0, x1 - x0, 1.0), 0.0)
        return t[idx] + frac * (t[idx + 1] - t[idx])

    return interp(up), interp(down)


def find_triggers(t: ArrayLike, u: ArrayLike) -> Triggers:
    """Locate contact and return commands on an integrated trajectory.

    Parameters
    ----------
    t : array_like, shape (K,)
        Strictly increasing sample times [s].
    u : array_like, shape (K, n)
        Inner states ``u_i`` at those times (``Trajectory.u`` of a single network).

    Returns
    -------
    Triggers
        Per-neuron arrays of command times.
    """
    tt = np.asarray(t, dtype=float)
    uu = np.asarray(u, dtype=float)
    if tt.ndim != 1 or tt.size < 2:
        raise ShapeError("t", f"array of shape {tt.shape}", "shape (K,), K >= 2")
    if uu.ndim != 2 or uu.shape[0] != tt.size:
        raise ShapeError("u", f"array of shape {uu.shape}", f"shape ({tt.size}, n)")
    if np.any(np.diff(tt) <= 0):
        raise ParameterError("t", "non-increasing samples", "strictly increasing times")
    pairs = [_crossings(tt, uu[:, i]) for i in range(uu.shape[1])]
    return Triggers(tuple(p[0] for p in pairs), tuple(p[1] for p in pairs))


@dataclass(frozen=True)
class TriggerEvent:
    """One motion trigger found by :class:`TriggerDetector`.

    Attributes
    ----------
    neuron : int
        Zero-based neuron index.
    kind : str
        ``"contact"`` or ``"return"``.
    time : float
        Interpolated instant [s].
    """

    neuron: int
    kind: str
    time: float


class TriggerDetector:
    """Streaming trigger detection for a closed loop: feed ``(t, u)`` every tick.

    Parameters
    ----------
    n : int
        Number of neurons.
    """

    def __init__(self, n: int) -> None:
        if int(n) < 1:
            raise ParameterError("n", n, ">= 1")
        self._t: float | None = None
        self._u = np.zeros(int(n))

    def update(self, t: float, u: ArrayLike) -> list[TriggerEvent]:
        """Return the triggers between the previous sample and this one (``u`` shape (n,))."""
        uu = np.asarray(u, dtype=float)
        if uu.shape != self._u.shape:
            raise ShapeError("u", f"array of shape {uu.shape}", f"shape {self._u.shape}")
        events: list[TriggerEvent] = []
        if self._t is not None:
            if t <= self._t:
                raise ParameterError("t", t, f"> previous sample time {self._t}")
            for i in range(uu.size):
                a, b = self._u[i], uu[i]
                if (a > 0.0) != (b > 0.0):
                    ti = self._t + (-a / (b - a)) * (t - self._t)
                    events.append(TriggerEvent(i, "contact" if b > 0.0 else "return", float(ti)))
        self._t = float(t)
        self._u[...] = uu
        return events


def group_flags(y: ArrayLike, finger_neuron: Sequence[int] = PAPER_FINGER_NEURON) -> NDArray[np.bool_]:
    """Grasping flags ``a_i`` of every finger: True while its neuron's output is positive.

    Parameters
    ----------
    y : array_like, shape (..., n)
        Neuron outputs (any leading batch/time axes).
    finger_neuron : sequence of int, length F
        Zero-based index of the neuron that drives each finger.

    Returns
    -------
    ndarray of bool, shape (..., F)
        ``a_i`` of Eqs 6-8; the free-finger flags are ``b_i = ~a_i``.
    """
    yy = np.asarray(y, dtype=float)
    idx = np.asarray(finger_neuron, dtype=int)
    if idx.ndim != 1 or np.any(idx < 0) or np.any(idx >= yy.shape[-1]):
        raise ParameterError("finger_neuron", tuple(finger_neuron), f"indices in [0, {yy.shape[-1] - 1}]")
    return np.take(yy, idx, axis=-1) > 0.0
