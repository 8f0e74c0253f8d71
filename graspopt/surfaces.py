"""Object surfaces for grasp synthesis: points, inward normals and their derivatives.

A surface maps parameters ``u`` (2 per contact) to a point ``p(u)`` [m] on it and the inward
unit normal ``n(u)``, with the derivatives ``dp/du`` (3, 2) and ``dn/du`` (3, 2) that carry the
optimal value's gradients (:func:`graspopt.sensitivities`) to the parameters. Parameters live
in a box (:attr:`Surface.bounds`); the object's reference point is its centre (the origin).

* :class:`CylinderSurface` -- diameter ``d``, height ``h``, axis z: ``u = (angle [rad], z [m])``;
* :class:`SphereSurface` -- diameter ``d``: ``u = (longitude, latitude)`` [rad] (the poles
  excluded, where the parametrisation is singular);
* :class:`SuperquadricSurface` -- half-axes ``a, b, c`` and shape exponents: ellipsoids,
  and boxes with rounded edges.

:func:`parse_surface` reads the command-line forms ``cylinder:d=0.075,h=0.1``,
``sphere:d=0.06``, ``box:x=0.05,y=0.04,z=0.06`` and ``superquadric:a=..,b=..,c=..,e1=..,e2=..``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .errors import ParameterError

__all__ = ["CylinderSurface", "SphereSurface", "SuperquadricSurface", "Surface", "parse_surface"]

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


def _spow(x: float, e: float) -> float:
    """``sign(x) |x|^e``."""
    return math.copysign(abs(x) ** e, x)


@dataclass(frozen=True)
class SuperquadricSurface(Surface):
    """Superellipsoid with half-axes ``a``, ``b``, ``c`` [m] and shape exponents ``e1``, ``e2``.

    ``p(eta, omega) = (a C(eta)^e1 C(omega)^e2, b C(eta)^e1 S(omega)^e2, c S(eta)^e1)`` with
    ``C(t)^e = sign(cos t) |cos t|^e`` (and ``S`` alike): ``e1 = e2 = 1`` is an ellipsoid, small
    exponents give a box with rounded edges (:func:`parse_surface` ``box:`` uses 0.2). The
    inward normal is the gradient of the implicit function, normalised; the derivatives with
    respect to ``u = (omega, eta)`` are central differences (step 1e-7 rad: the closed forms
    are long and the map is smooth away from the rounded edges).
    """

    a: float
    b: float
    c: float
    e1: float = 1.0
    e2: float = 1.0

    def __post_init__(self) -> None:
        for name in ("a", "b", "c"):
            object.__setattr__(self, name, _positive(name, getattr(self, name)))
        for name in ("e1", "e2"):
            v = getattr(self, name)
            try:
                x = float(v)
            except (TypeError, ValueError, OverflowError):
                raise ParameterError(name, v, "a shape exponent in [0.1, 2]") from None
            if not 0.1 <= x <= 2.0:
                raise ParameterError(name, v, "a shape exponent in [0.1, 2]")
            object.__setattr__(self, name, x)

    def bounds(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """Longitude ``omega`` in ``[-2 pi, 2 pi]``, latitude ``eta`` within 80 degrees of the equator."""
        return ((-2 * math.pi, 2 * math.pi), (-math.radians(80), math.radians(80)))

    def _pn(self, w: float, t: float) -> tuple[F, F]:
        ct, st, cw, sw = math.cos(t), math.sin(t), math.cos(w), math.sin(w)
        p = np.array(
            [
                self.a * _spow(ct, self.e1) * _spow(cw, self.e2),
                self.b * _spow(ct, self.e1) * _spow(sw, self.e2),
                self.c * _spow(st, self.e1),
            ]
        )
        g = np.array(
            [
                _spow(ct, 2 - self.e1) * _spow(cw, 2 - self.e2) / self.a,
                _spow(ct, 2 - self.e1) * _spow(sw, 2 - self.e2) / self.b,
                _spow(st, 2 - self.e1) / self.c,
            ]
        )
        return p, -g / np.linalg.norm(g)

    def point(self, u: F) -> tuple[F, F, F, F]:
        """Point, inward normal and derivatives at ``u = (omega, eta)``."""
        w, t = float(u[0]), float(u[1])
        p, n = self._pn(w, t)
        h = 1e-7
        dp = np.empty((3, 2))
        dn = np.empty((3, 2))
        for j, (dw, dt) in enumerate(((h, 0.0), (0.0, h))):
            pp, np_ = self._pn(w + dw, t + dt)
            pm, nm = self._pn(w - dw, t - dt)
            dp[:, j] = (pp - pm) / (2 * h)
            dn[:, j] = (np_ - nm) / (2 * h)
        return p, n, dp, dn

    def describe(self) -> str:
        """One-line description."""
        return (
            f"superquadric {1e3 * 2 * self.a:.1f} x {1e3 * 2 * self.b:.1f} x {1e3 * 2 * self.c:.1f} mm, "
            f"exponents {self.e1:g}, {self.e2:g}"
        )


def parse_surface(spec: str) -> Surface:
    """Read ``cylinder:d=0.075,h=0.1``, ``sphere:d=0.06``, ``box:x=0.05,y=0.04,z=0.06`` (edge
    lengths) or ``superquadric:a=..,b=..,c=..,e1=..,e2=..`` (half-axes; metres).
    """  # noqa: D205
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
    if kind == "box":
        if set(fields) != {"x", "y", "z"}:
            raise ParameterError("object", spec, "box:x=LENGTH,y=WIDTH,z=HEIGHT [m] (edge lengths)")
        half = [0.5 * _positive(f"box {k}", fields[k]) for k in ("x", "y", "z")]
        return SuperquadricSurface(half[0], half[1], half[2], 0.2, 0.2)
    if kind == "superquadric":
        if not {"a", "b", "c"} <= set(fields) <= {"a", "b", "c", "e1", "e2"}:
            raise ParameterError("object", spec, "superquadric:a=..,b=..,c=..[,e1=..,e2=..] [m]")
        vals: dict[str, object] = {"e1": 1.0, "e2": 1.0, **fields}
        return SuperquadricSurface(**vals)  # type: ignore[arg-type]  # checked in __post_init__
    raise ParameterError("object", spec, "cylinder:d=..,h=.., sphere:d=.., box:x=..,y=..,z=.. or superquadric:...")
