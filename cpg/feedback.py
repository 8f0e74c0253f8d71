"""Joint margins and joint-angle feedback (Eqs 4-7, docs/paper_readings.md §2).

* Eq 4 (signed reading): ``m_ij = min(theta_ij - Cmin_j, Cmax_j - theta_ij)`` [rad]; negative
  means the joint is past a limit. The printed ``min(|.|, |.|)`` would turn positive again
  outside the range.
* Eq 5: ``n_i = min_j m_ij`` [rad], the total margin of finger ``i``.
* Eqs 6-7: neuron ``k`` receives ``S_k = k_s * max(0, min_{i in M_k} n_i)`` where ``M_k`` is a
  set of fingers given by a boolean mask. The minimum runs only over the fingers in the mask;
  for an empty set ``S_k`` equals ``empty`` (0 by default: a neuron with no finger to watch
  gets no feedback).

Two masks are offered:

* :func:`group_mask` (default reading, ``feedback="group"``): neuron ``k`` watches the fingers
  it drives, always.
* :func:`role_mask` (the literal reading of Eqs 6-7): ``S_1`` watches the grasping fingers
  (``a_i = 1``), ``S_2`` the free ones (``b_i = 1``). During an overlap every finger grasps, so
  ``S_2``'s set is empty and it gets ``empty``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import finite_array, nonnegative
from .errors import ParameterError, ShapeError
from .triggers import PAPER_FINGER_NEURON

__all__ = [
    "JointLimits",
    "PAPER_LIMITS",
    "feedback",
    "finger_margin",
    "group_mask",
    "joint_margin",
    "role_mask",
]


@dataclass(frozen=True)
class JointLimits:
    """Movable range of the joints of one finger [rad].

    Parameters
    ----------
    lower, upper : sequence of float, length J
        ``Cmin_j`` and ``Cmax_j``; ``lower[j] <= upper[j]`` is required (a reversed range
        raises, naming the joint, and is never silently swapped).
    """

    lower: tuple[float, ...]
    upper: tuple[float, ...]

    def __post_init__(self) -> None:
        lo = tuple(float(x) for x in finite_array("lower", self.lower, (None,)))
        hi = tuple(float(x) for x in finite_array("upper", self.upper, (len(lo),)))
        for j, (a, b) in enumerate(zip(lo, hi)):
            if a > b:
                raise ParameterError(f"joint {j + 1} limits", (a, b), f"lower <= upper (got min {a} > max {b})")
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)

    @property
    def n_joints(self) -> int:
        """Number of joints ``J``."""
        return len(self.lower)


#: Table I with the docs/paper_readings.md §2 reading of joint 2 (10 deg to 80 deg).
PAPER_LIMITS = JointLimits(
    lower=(-np.pi / 9, np.pi / 18, 0.0),
    upper=(np.pi / 9, 4 * np.pi / 9, np.pi / 2),
)


def joint_margin(theta: ArrayLike, limits: JointLimits = PAPER_LIMITS) -> NDArray[np.float64]:
    """Signed joint margins (Eq 4), shape ``(..., J)`` [rad] for angles ``theta`` ``(..., J)``."""
    th = np.asarray(theta, dtype=float)
    if th.ndim == 0 or th.shape[-1] != limits.n_joints:
        raise ShapeError("theta", f"array of shape {th.shape}", f"shape (..., {limits.n_joints})")
    lo = np.asarray(limits.lower)
    hi = np.asarray(limits.upper)
    return np.minimum(th - lo, hi - th)


def finger_margin(theta: ArrayLike, limits: JointLimits = PAPER_LIMITS) -> NDArray[np.float64]:
    """Total finger margins ``n_i`` (Eq 5), shape ``(...,)`` for angles ``(..., J)`` [rad]."""
    return joint_margin(theta, limits).min(axis=-1)


def group_mask(finger_neuron: Sequence[int] = PAPER_FINGER_NEURON, n_neurons: int = 2) -> NDArray[np.bool_]:
    """Mask ``(n_neurons, F)``: neuron ``k`` watches the fingers it drives."""
    idx = np.asarray(finger_neuron, dtype=int)
    if idx.ndim != 1 or np.any(idx < 0) or np.any(idx >= n_neurons):
        raise ParameterError("finger_neuron", tuple(finger_neuron), f"indices in [0, {n_neurons - 1}]")
    return idx[None, :] == np.arange(n_neurons)[:, None]


def role_mask(grasping: ArrayLike) -> NDArray[np.bool_]:
    """Mask ``(..., 2, F)`` of the literal Eqs 6-7: row 0 = grasping fingers, row 1 = free ones."""
    a = np.asarray(grasping, dtype=bool)
    return np.stack([a, ~a], axis=-2)


def feedback(margins: ArrayLike, mask: ArrayLike, k_s: float, *, empty: float = 0.0) -> NDArray[np.float64]:
    """Feedback ``S_k = k_s * max(0, min_{i: mask[k, i]} n_i)`` (Eqs 6-7).

    Parameters
    ----------
    margins : array_like, shape (..., F)
        Total finger margins ``n_i`` [rad] (any leading batch axes).
    mask : array_like of bool, shape (K, F) or (..., K, F)
        Which fingers each neuron's minimum runs over.
    k_s : float
        Feedback gain [1/rad], finite.
    empty : float
        Value given to a neuron whose finger set is empty.

    Returns
    -------
    ndarray, shape (..., K)
        Feedback of every neuron, dimensionless.
    """
    ks = nonnegative("k_s", k_s)
    n = np.asarray(margins, dtype=float)
    m = np.asarray(mask, dtype=bool)
    if m.ndim < 2 or n.ndim < 1 or m.shape[-1] != n.shape[-1]:
        raise ShapeError("mask", f"array of shape {m.shape}", f"shape (..., K, {n.shape[-1] if n.ndim else 'F'})")
    masked = np.where(m, n[..., None, :], np.inf)
    low = masked.min(axis=-1)
    empty_row = np.isinf(low)
    out = ks * np.maximum(np.where(empty_row, 0.0, low), 0.0)  # no 0 * inf for k_s = 0
    return np.where(empty_row, float(empty), out)
