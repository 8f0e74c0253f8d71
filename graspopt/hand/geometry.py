"""Geometry of the paper's hand: 4 fingers, 3 joints each, palm down over a vertical cylinder.

Structure (docs/paper_readings.md §4): finger ``i`` has its base at ``(R_b cos psi_i, R_b sin psi_i, z_g + H)``
(``psi_i`` = 0, 90, 180, 270 deg) with a base frame ``x_b`` pointing at the object axis,
``z_b`` pointing down (-z world) and ``y_b = z_b x x_b`` (the counter-clockwise tangent).
Joint 1 rotates about ``z_b`` (parallel to the object axis), so positive angles move the tip
counter-clockwise, with a positive object rotation ``w_oz``. Joints 2 and 3 flex the finger in
its vertical plane, positive downwards. In the base frame the tip is at

``rho = l1 + l2 cos q2 + l3 cos(q2 + q3)``, ``h = l2 sin q2 + l3 sin(q2 + q3)``,
``p_b = (rho cos q1, rho sin q1, h)``.

Default dimensions (:data:`DEFAULT_GEOMETRY`): ``R_b = 70 mm``, ``H = 80 mm``, ``l1 = 20 mm``,
``l2 = 55 mm``, ``l3 = 50 mm`` (a human-sized finger). They were chosen by a grid search
(5 mm steps, l2, l3 in 25-60 mm, H in 20-80 mm, R_b in 70-80 mm) that maximises the smallest
margin of joints 2 and 3 along a whole rotation stroke (contact point following the surface
from joint 1 = 0 until joint 1 reaches its limit) for *both* a 50 mm and a 75 mm cylinder,
subject to joint 3 having the smallest margin at the initial posture (so the first part of the
rotation raises the finger's margin, as the paper's Fig 9 D/F shows). The winner keeps every
joint of both grasps inside its limits with at least 0.19 rad on joints 2-3.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ParameterError

__all__ = ["DEFAULT_GEOMETRY", "HandGeometry", "PAPER_JOINT_LOWER", "PAPER_JOINT_UPPER"]

#: Table I with the docs/paper_readings.md §2 reading of joint 2 (10 deg to 80 deg) [rad]
PAPER_JOINT_LOWER = (-math.pi / 9, math.pi / 18, 0.0)
PAPER_JOINT_UPPER = (math.pi / 9, 4 * math.pi / 9, math.pi / 2)


def _pos(name: str, v: Any) -> float:
    if isinstance(v, bool):
        raise ParameterError(name, v, "a positive length [m]")
    try:
        x = float(v)
    except (TypeError, ValueError, OverflowError):
        raise ParameterError(name, v, "a positive length [m]") from None
    if not math.isfinite(x) or x <= 0:
        raise ParameterError(name, v, "a finite length > 0 [m]")
    return x


def _floats(name: str, v: Any, allowed: str) -> tuple[float, ...]:
    if isinstance(v, (str, bytes)) or isinstance(v, bool):
        raise ParameterError(name, v, allowed)
    try:
        return tuple(float(x) for x in v)
    except (TypeError, ValueError, OverflowError):
        raise ParameterError(name, v, allowed) from None


@dataclass(frozen=True)
class HandGeometry:
    """Dimensions and joint limits of the hand (all lengths in metres, angles in radians).

    Parameters
    ----------
    base_radius : float
        ``R_b``: distance of every finger base (joint-1 axis) from the object axis.
    base_height : float
        ``H``: height of the bases above the grasp plane (``z = grasp_height``).
    l1, l2, l3 : float
        Joint-1 to joint-2 offset, proximal and distal link lengths (> 0).
    base_angles : sequence of float
        ``psi_i`` of each finger around the object axis (default 0, 90, 180, 270 deg:
        fingers 1 and 3 face each other, as do 2 and 4).
    grasp_height : float
        ``z`` of the grasp plane [m].
    lower, upper : sequence of 3 floats
        Joint limits shared by every finger; ``lower <= upper`` per joint.
    """

    base_radius: float = 0.070
    base_height: float = 0.080
    l1: float = 0.020
    l2: float = 0.055
    l3: float = 0.050
    base_angles: tuple[float, ...] = (0.0, math.pi / 2, math.pi, 3 * math.pi / 2)
    grasp_height: float = 0.0
    lower: tuple[float, ...] = PAPER_JOINT_LOWER
    upper: tuple[float, ...] = PAPER_JOINT_UPPER
    _frames: NDArray[np.float64] = field(init=False, repr=False, compare=False)
    _bases: NDArray[np.float64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("base_radius", "base_height", "l1", "l2", "l3"):
            object.__setattr__(self, name, _pos(name, getattr(self, name)))
        ang = _floats("base_angles", self.base_angles, "one finite angle [rad] per finger")
        if len(ang) < 1 or not all(math.isfinite(a) for a in ang):
            raise ParameterError("base_angles", self.base_angles, "one finite angle [rad] per finger")
        object.__setattr__(self, "base_angles", ang)
        gh = _floats("grasp_height", [self.grasp_height], "a finite height [m]")[0]
        if not math.isfinite(gh):
            raise ParameterError("grasp_height", self.grasp_height, "a finite height [m]")
        object.__setattr__(self, "grasp_height", gh)
        lo = _floats("lower", self.lower, "3 joint angles [rad]")
        hi = _floats("upper", self.upper, "3 joint angles [rad]")
        if len(lo) != 3 or len(hi) != 3:
            raise ParameterError("lower/upper", (self.lower, self.upper), "3 limits per finger")
        for j, (a, b) in enumerate(zip(lo, hi)):
            if not (math.isfinite(a) and math.isfinite(b)):
                raise ParameterError(f"joint {j + 1} limits", (a, b), "finite angles [rad]")
            if a > b:
                raise ParameterError(
                    f"joint {j + 1} limits",
                    (a, b),
                    f"min <= max for every finger (got min {a} > max {b})",
                )
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        frames = []
        for psi in ang:
            xb = np.array([-math.cos(psi), -math.sin(psi), 0.0])
            zb = np.array([0.0, 0.0, -1.0])
            frames.append(np.column_stack([xb, np.cross(zb, xb), zb]))
        f = np.stack(frames)
        f.setflags(write=False)
        object.__setattr__(self, "_frames", f)
        psis = np.asarray(ang)
        zs = np.full(psis.size, gh + self.base_height)
        bases = np.column_stack([self.base_radius * np.cos(psis), self.base_radius * np.sin(psis), zs])
        bases.setflags(write=False)
        object.__setattr__(self, "_bases", bases)

    @property
    def n_fingers(self) -> int:
        """Number of fingers."""
        return len(self.base_angles)

    @property
    def base_positions(self) -> NDArray[np.float64]:
        """Finger base positions (joint-1 axis at joint-2 height) [m], shape (F, 3) (read-only)."""
        return self._bases

    @property
    def base_frames(self) -> NDArray[np.float64]:
        """Base rotation matrices (columns ``x_b, y_b, z_b`` in world), shape (F, 3, 3)."""
        return self._frames

    @property
    def limits(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(lower, upper)`` broadcast to every finger, each shape (F, 3) [rad]."""
        F = self.n_fingers
        return np.tile(self.lower, (F, 1)), np.tile(self.upper, (F, 1))

    def to_dict(self) -> dict[str, Any]:
        """TOML-ready mapping."""
        d = asdict(self)
        d.pop("_frames", None)
        d.pop("_bases", None)
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> HandGeometry:
        """Build from a mapping; unknown keys raise naming the key."""
        allowed = [f for f in cls.__dataclass_fields__ if not f.startswith("_")]
        for k in data:
            if k not in allowed:
                raise ParameterError(f"hand.{k}", data[k], f"one of {allowed}")
        kw: dict[str, Any] = {}
        for k, v in data.items():
            kw[k] = tuple(v) if isinstance(v, Sequence) and not isinstance(v, str) else v
        return cls(**kw)


#: The default hand (module docstring says how it was chosen).
DEFAULT_GEOMETRY = HandGeometry()
