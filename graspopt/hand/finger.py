"""Closed-form kinematics of one finger on plain floats: the single scalar implementation.

Every per-finger IK/FK in the toolkit calls these functions: :class:`~graspopt.hand.FastIK`
and :class:`~graspopt.hand.FastFK` loop over them, and the sandbox's control tick
(:mod:`sim2d.tick`) compiles them with numba (they use only ``math`` and indexing, so numba
compiles them unchanged; graspopt itself never imports numba). The vectorised
:func:`~graspopt.hand.ik_closed_form` is the batch form of the same maths and is tested against
them and against Pinocchio.

The finger: joint 1 turns about the base's z axis, then a fixed offset ``l1`` along the finger's
direction, joints 2 and 3 flex in the vertical plane of that direction (links ``l2``, ``l3``).
The base frame ``R`` (3, 3) has its z axis pointing down (the fingers hang from a palm above the
grasp plane), so a tip below the base has a positive base-frame height ``h``.

Arguments: ``base`` (3,) [m] joint-1 position in the world, ``frame`` (3, 3) the base frame's
axes as columns (world = ``base + frame @ p_base``), ``lengths`` (3,) = (l1, l2, l3) [m].
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["finger_fk", "finger_ik", "finger_plane_on_cylinder"]


def finger_fk(base: Any, frame: Any, lengths: Any, a1: float, a2: float, a3: float) -> tuple[float, float, float]:
    """Fingertip position (x, y, z) [m] in the world for joint angles ``a1, a2, a3`` [rad]."""
    l1, l2, l3 = lengths[0], lengths[1], lengths[2]
    rho = l1 + l2 * math.cos(a2) + l3 * math.cos(a2 + a3)
    h = l2 * math.sin(a2) + l3 * math.sin(a2 + a3)
    x = rho * math.cos(a1)
    y = rho * math.sin(a1)
    return (
        base[0] + frame[0, 0] * x + frame[0, 1] * y + frame[0, 2] * h,
        base[1] + frame[1, 0] * x + frame[1, 1] * y + frame[1, 2] * h,
        base[2] + frame[2, 0] * x + frame[2, 1] * y + frame[2, 2] * h,
    )


def finger_ik(base: Any, frame: Any, lengths: Any, tx: float, ty: float, tz: float) -> tuple[float, float, float, bool]:
    """Joint angles (a1, a2, a3) [rad] putting the tip at (tx, ty, tz) [m], and whether it is reachable.

    Flexion branch ``a3 >= 0`` and ``|a1| <= pi/2`` (a tip behind the joint-1 axis gives a
    negative in-plane distance). An unreachable target (outside the annulus of links 2-3) gets
    the nearest stretched or folded posture and ``False``. Joint limits are not applied here.
    """
    l1, l2, l3 = lengths[0], lengths[1], lengths[2]
    dx = tx - base[0]
    dy = ty - base[1]
    dz = tz - base[2]
    px = frame[0, 0] * dx + frame[1, 0] * dy + frame[2, 0] * dz
    py = frame[0, 1] * dx + frame[1, 1] * dy + frame[2, 1] * dz
    pz = frame[0, 2] * dx + frame[1, 2] * dy + frame[2, 2] * dz
    sg = 1.0 if px >= 0.0 else -1.0
    a1 = math.atan2(sg * py, sg * px)
    rho = sg * math.hypot(px, py) - l1
    c3 = (rho * rho + pz * pz - l2 * l2 - l3 * l3) / (2.0 * l2 * l3)
    good = -1.0 <= c3 <= 1.0
    a3 = math.acos(min(1.0, max(-1.0, c3)))
    a2 = math.atan2(pz, rho) - math.atan2(l3 * math.sin(a3), l2 + l3 * math.cos(a3))
    return a1, a2, a3, good


def finger_plane_on_cylinder(
    base: Any, frame: Any, a1: float, radius: float, z: float
) -> tuple[float, float, float, bool]:
    """Where the finger's vertical plane at joint-1 angle ``a1`` meets the cylinder of ``radius``.

    The cylinder is the world z axis's, the point is at height ``z`` [m] and is the first
    crossing seen from the base. Returns (x, y, z, found); ``found`` is False when the plane
    misses the cylinder. Used when joint 1 is clamped at a limit: the tip then stays on the
    object's surface (which slides under it) instead of keeping joints 2-3 of an unreachable
    target, which would push the tip into the object.
    """
    c, s = math.cos(a1), math.sin(a1)
    ux = frame[0, 0] * c + frame[0, 1] * s  # horizontal direction of the finger plane
    uy = frame[1, 0] * c + frame[1, 1] * s
    bu = base[0] * ux + base[1] * uy
    disc = bu * bu - (base[0] * base[0] + base[1] * base[1]) + radius * radius
    if disc < 0.0:
        return 0.0, 0.0, z, False
    d = -bu - math.sqrt(disc)
    return base[0] + d * ux, base[1] + d * uy, z, True
