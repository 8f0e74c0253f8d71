"""Object surfaces for grasp synthesis: points, inward normals and their derivatives.

A surface maps parameters ``u`` (2 per contact) to a point ``p(u)`` [m] on it and the inward
unit normal ``n(u)``, with the derivatives ``dp/du`` (3, 2) and ``dn/du`` (3, 2) that carry the
optimal value's gradients (:func:`graspopt.sensitivities`) to the parameters. Parameters live
in a box (:attr:`Surface.bounds`); the object's reference point is its centre (the origin).

* :class:`CylinderSurface` -- diameter ``d``, height ``h``, axis z: ``u = (angle [rad], z [m])``;
* :class:`SphereSurface` -- diameter ``d``: ``u = (longitude, latitude)`` [rad] (the poles
  excluded, where the parametrisation is singular).

:func:`parse_surface` reads the command-line form ``cylinder:d=0.075,h=0.1`` or
``sphere:d=0.06``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .errors import ParameterError

__all__ = ["CylinderSurface", "SphereSurface", "Surface", "parse_surface"]

F = NDArray[np.float64]


def _positive(name: str, v: object) -> float:
    try:
        x = float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError):
        raise ParameterError(name, v, "a length > 0 [m]") from None
    if not math.isfinite(x) or x <= 0 or x > 10.0:
        raise ParameterError(name, v, "a length > 0 and <= 10 [m]")
    return x


@dataclass(frozen=True)
class Surface:
    """Base of the surfaces: :meth:`point` and the parameter box."""

    def bounds(self) -> tuple[tuple[float, float], tuple[float, float]]:  # pragma: no cover - abstract
        """Box of the two parameters."""
        raise NotImplementedError

    def point(self, u: F) -> tuple[F, F, F, F]:  # pragma: no cover - abstract
        """``(p (3,), n (3,), dp/du (3, 2), dn/du (3, 2))`` at parameters ``u`` (2,)."""
        raise NotImplementedError

    def describe(self) -> str:  # pragma: no cover - abstract
        """One-line description."""
        raise NotImplementedError


@dataclass(frozen=True)
class CylinderSurface(Surface):
    """Lateral surface of a cylinder of ``diameter`` and ``height`` [m] about the z axis."""

    diameter: float
    height: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "diameter", _positive("diameter", self.diameter))
        object.__setattr__(self, "height", _positive("height", self.height))

    def bounds(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """Angle in ``[-2 pi, 2 pi]`` (periodic), z within the height."""
        return ((-2 * math.pi, 2 * math.pi), (-0.5 * self.height, 0.5 * self.height))

    def point(self, u: F) -> tuple[F, F, F, F]:
        """Point, inward normal and derivatives at ``u = (angle, z)``."""
        a, z = float(u[0]), float(u[1])
        r = 0.5 * self.diameter
        c, s = math.cos(a), math.sin(a)
        p = np.array([r * c, r * s, z])
        n = np.array([-c, -s, 0.0])
        dp = np.array([[-r * s, 0.0], [r * c, 0.0], [0.0, 1.0]])
        dn = np.array([[s, 0.0], [-c, 0.0], [0.0, 0.0]])
        return p, n, dp, dn

    def describe(self) -> str:
        """One-line description."""
        return f"cylinder d = {1e3 * self.diameter:.1f} mm, h = {1e3 * self.height:.1f} mm"


@dataclass(frozen=True)
class SphereSurface(Surface):
    """Sphere of ``diameter`` [m] centred at the origin."""

    diameter: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "diameter", _positive("diameter", self.diameter))

    def bounds(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """Longitude in ``[-2 pi, 2 pi]``, latitude within 80 degrees of the equator."""
        return ((-2 * math.pi, 2 * math.pi), (-math.radians(80), math.radians(80)))

    def point(self, u: F) -> tuple[F, F, F, F]:
        """Point, inward normal and derivatives at ``u = (longitude, latitude)``."""
        a, b = float(u[0]), float(u[1])
        r = 0.5 * self.diameter
        ca, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
        e = np.array([cb * ca, cb * sa, sb])
        de = np.array([[-cb * sa, -sb * ca], [cb * ca, -sb * sa], [0.0, cb]])
        return r * e, -e, r * de, -de

    def describe(self) -> str:
        """One-line description."""
        return f"sphere d = {1e3 * self.diameter:.1f} mm"


def parse_surface(spec: str) -> Surface:
    """Read ``cylinder:d=0.075,h=0.1`` or ``sphere:d=0.06`` (metres)."""
    kind, _, rest = str(spec).partition(":")
    fields: dict[str, str] = {}
    for part in filter(None, rest.split(",")):
        key, eq, val = part.partition("=")
        if not eq:
            raise ParameterError("object", spec, "KIND:key=value,... e.g. cylinder:d=0.075,h=0.1")
        fields[key.strip()] = val.strip()
    if kind == "cylinder":
        if set(fields) != {"d", "h"}:
            raise ParameterError("object", spec, "cylinder:d=DIAMETER,h=HEIGHT [m]")
        return CylinderSurface(fields["d"], fields["h"])  # type: ignore[arg-type]
    if kind == "sphere":
        if set(fields) != {"d"}:
            raise ParameterError("object", spec, "sphere:d=DIAMETER [m]")
        return SphereSurface(fields["d"])  # type: ignore[arg-type]
    raise ParameterError("object", spec, "cylinder:d=...,h=... or sphere:d=...")
