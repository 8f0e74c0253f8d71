"""Object surfaces for grasp synthesis: points, inward normals and their derivatives.

A surface maps parameters ``u`` (2 per contact) to a point ``p(u)`` [m] on it and the inward
unit normal ``n(u)``, with the derivatives ``dp/du`` (3, 2) and ``dn/du`` (3, 2) that carry the
optimal value's gradients (:func:`graspopt.sensitivities`) to the parameters. Parameters live
in a box (:attr:`Surface.bounds`); the object's reference point is its centre (the origin).

* :class:`CylinderSurface` -- diameter ``d``, height ``h``, axis z: ``u = (angle [rad], z [m])``;
* :class:`SphereSurface` -- diameter ``d``: ``u = (longitude, latitude)`` [rad] (the poles
  excluded, where the parametrisation is singular);
* :class:`SuperquadricSurface` -- half-axes ``a, b, c`` and shape exponents: ellipsoids,
  and boxes with rounded edges;
* :class:`MeshSurface` -- a triangle mesh (STL, OBJ, PLY, ... read by trimesh, the ``mesh``
  extra), star-shaped about its centroid: ``u = (longitude, latitude)`` of the ray from the
  centroid, the point where it leaves the mesh and that face's normal.

:func:`parse_surface` reads the command-line forms ``cylinder:d=0.075,h=0.1``,
``sphere:d=0.06``, ``box:x=0.05,y=0.04,z=0.06``, ``superquadric:a=..,b=..,c=..,e1=..,e2=..``
and ``mesh:file=PATH[,scale=0.001][,max_faces=N]``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import MissingExtraError, ParameterError

__all__ = [
    "MAX_MESH_FACES",
    "CylinderSurface",
    "MeshSurface",
    "SphereSurface",
    "SuperquadricSurface",
    "Surface",
    "parse_surface",
    "points_of",
]

F64 = NDArray[np.float64]

#: Largest mesh (faces) a :class:`MeshSurface` accepts unless its ``max_faces`` says more.
#: Every surface point casts a ray against every face (numpy, no acceleration structure), and a
#: default synthesis (8 starts of 4 contacts) places a few thousand points, so the time grows
#: with the faces while grasp synthesis needs the shape, not the fine detail: decimate a finer mesh
#: (e.g. trimesh's ``simplify_quadric_decimation``) or pass a larger ``max_faces`` knowingly.
MAX_MESH_FACES = 100_000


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

    def point(self, u: F64) -> tuple[F64, F64, F64, F64]:  # pragma: no cover - abstract
        """``(p (3,), n (3,), dp/du (3, 2), dn/du (3, 2))`` at parameters ``u`` (2,)."""
        raise NotImplementedError

    def points(self, U: F64) -> tuple[F64, F64, F64, F64]:
        """:meth:`point` at many parameters ``U`` (R, 2): ``p, n`` (R, 3) and ``dp/du, dn/du`` (R, 3, 2).

        The analytic surfaces compute it vectorised, with the same numbers as :meth:`point`; the
        others call :meth:`point` row by row.
        """
        U = np.asarray(U, dtype=float).reshape(-1, 2)
        R = U.shape[0]
        P, N, dP, dN = np.empty((R, 3)), np.empty((R, 3)), np.empty((R, 3, 2)), np.empty((R, 3, 2))
        for r in range(R):
            P[r], N[r], dP[r], dN[r] = self.point(U[r])
        return P, N, dP, dN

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

    def point(self, u: F64) -> tuple[F64, F64, F64, F64]:
        """Point, inward normal and derivatives at ``u = (angle, z)``."""
        a, z = float(u[0]), float(u[1])
        r = 0.5 * self.diameter
        c, s = math.cos(a), math.sin(a)
        p = np.array([r * c, r * s, z])
        n = np.array([-c, -s, 0.0])
        dp = np.array([[-r * s, 0.0], [r * c, 0.0], [0.0, 1.0]])
        dn = np.array([[s, 0.0], [-c, 0.0], [0.0, 0.0]])
        return p, n, dp, dn

    def points(self, U: F64) -> tuple[F64, F64, F64, F64]:
        """:meth:`point` at many ``U`` (R, 2) at once (see :meth:`Surface.points`)."""
        U = np.asarray(U, dtype=float).reshape(-1, 2)
        return _cylinder_points(np.full(U.shape[0], 0.5 * self.diameter), U)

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

    def point(self, u: F64) -> tuple[F64, F64, F64, F64]:
        """Point, inward normal and derivatives at ``u = (longitude, latitude)``."""
        r = 0.5 * self.diameter
        e, de = _direction(u)
        return r * e, -e, r * de, -de

    def points(self, U: F64) -> tuple[F64, F64, F64, F64]:
        """:meth:`point` at many ``U`` (R, 2) at once (see :meth:`Surface.points`)."""
        U = np.asarray(U, dtype=float).reshape(-1, 2)
        return _sphere_points(np.full(U.shape[0], 0.5 * self.diameter), U)

    def describe(self) -> str:
        """One-line description."""
        return f"sphere d = {1e3 * self.diameter:.1f} mm"


def _cylinder_points(r: F64, U: F64) -> tuple[F64, F64, F64, F64]:
    """Cylinder points of radii ``r`` (R,) [m] at ``U`` (R, 2): as :meth:`CylinderSurface.point`, row by row."""
    R = U.shape[0]
    c, s = np.cos(U[:, 0]), np.sin(U[:, 0])
    P = np.stack([r * c, r * s, U[:, 1]], -1)
    N = np.stack([-c, -s, np.zeros(R)], -1)
    dP = np.zeros((R, 3, 2))
    dP[:, 0, 0], dP[:, 1, 0], dP[:, 2, 1] = -r * s, r * c, 1.0
    dN = np.zeros((R, 3, 2))
    dN[:, 0, 0], dN[:, 1, 0] = s, -c
    return P, N, dP, dN


def _sphere_points(r: F64, U: F64) -> tuple[F64, F64, F64, F64]:
    """Sphere points of radii ``r`` (R,) [m] at ``U`` (R, 2): as :meth:`SphereSurface.point`, row by row."""
    ca, sa, cb, sb = np.cos(U[:, 0]), np.sin(U[:, 0]), np.cos(U[:, 1]), np.sin(U[:, 1])
    e = np.stack([cb * ca, cb * sa, sb], -1)
    de = np.zeros((U.shape[0], 3, 2))
    de[:, 0, 0], de[:, 0, 1] = -cb * sa, -sb * ca
    de[:, 1, 0], de[:, 1, 1] = cb * ca, -sb * sa
    de[:, 2, 1] = cb
    return r[:, None] * e, -e, r[:, None, None] * de, -de


def points_of(surfaces: Sequence[Surface], which: NDArray[np.int64], U: F64) -> tuple[F64, F64, F64, F64]:
    """Points of many surfaces at once: row ``r`` is ``surfaces[which[r]].point(U[r])``.

    ``U`` is (R, 2); returns ``p, n`` (R, 3) and ``dp/du, dn/du`` (R, 3, 2). Cylinders and
    spheres of any sizes are computed together, vectorised; other surfaces call their own
    :meth:`Surface.points`.
    """
    R = U.shape[0]
    P, N, dP, dN = np.empty((R, 3)), np.empty((R, 3)), np.empty((R, 3, 2)), np.empty((R, 3, 2))
    kinds = np.array([type(s) is CylinderSurface or 2 * (type(s) is SphereSurface) for s in surfaces], np.int64)
    radius = np.array([0.5 * getattr(s, "diameter", 0.0) for s in surfaces])
    kind = kinds[which]
    for code, fn in ((1, _cylinder_points), (2, _sphere_points)):
        rows = np.flatnonzero(kind == code)
        if rows.size:
            P[rows], N[rows], dP[rows], dN[rows] = fn(radius[which[rows]], U[rows])
    other = np.flatnonzero(kind == 0)
    for o in np.unique(which[other]).tolist():
        rows = other[which[other] == o]
        P[rows], N[rows], dP[rows], dN[rows] = surfaces[o].points(U[rows])
    return P, N, dP, dN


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

    def _pn(self, w: float, t: float) -> tuple[F64, F64]:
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

    def point(self, u: F64) -> tuple[F64, F64, F64, F64]:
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


def _direction(u: F64) -> tuple[F64, F64]:
    """Return the unit direction at ``u = (longitude, latitude)`` and its derivative (3, 2)."""
    a, b = float(u[0]), float(u[1])
    ca, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
    e = np.array([cb * ca, cb * sa, sb])
    de = np.array([[-cb * sa, -sb * ca], [cb * ca, -sb * sa], [0.0, cb]])
    return e, de


def _corner_normals(faces: NDArray[np.int64], nrm: F64, cos_crease: float) -> F64:
    """Return each face corner's normal (T, 3 corners, 3): the mean of the faces around its vertex within the crease.

    ``nrm`` are the faces' unit normals; neighbours count equally (a regular mesh's faces
    around a vertex have similar areas).
    """
    T = faces.shape[0]
    cv = faces.ravel()  # vertex of each corner
    cf = np.repeat(np.arange(T), 3)  # face of each corner
    order = np.argsort(cv, kind="stable")
    sv, sf = cv[order], cf[order]
    starts = np.flatnonzero(np.r_[True, sv[1:] != sv[:-1]])
    ends = np.r_[starts[1:], sv.size]
    out = np.zeros((T * 3, 3))
    for s0, s1 in zip(starts.tolist(), ends.tolist()):
        fs = sf[s0:s1]  # faces around this vertex
        N = nrm[fs]  # (d, 3) unit normals
        W = (N @ N.T) >= cos_crease  # (d, d): which neighbours each face averages with
        M = W.astype(float) @ N
        M /= np.linalg.norm(M, axis=1, keepdims=True)
        out[order[s0:s1]] = M
    return out.reshape(T, 3, 3)


@dataclass(frozen=True, eq=False)
class MeshSurface(Surface):
    """A closed triangle mesh, star-shaped about its centroid (moved to the origin).

    ``u = (longitude, latitude)`` [rad] gives the ray ``c + t e(u)`` from the centroid; the point
    is where the ray leaves the mesh (the farthest crossing); ``dp/du`` is the ray-plane
    intersection's derivative. The normal is smooth where the object is: each face corner
    carries the mean normal of the faces around its vertex that lie within
    ``crease`` degrees of the face (so a faceted sphere gets a continuous normal field and a
    box keeps its flat faces and sharp edges), interpolated with the point's barycentric
    coordinates (Phong normals) and normalised, with its exact derivative. Rays are cast
    against every face at once (Moller-Trumbore in numpy).

    Parameters
    ----------
    vertices : array_like, shape (V, 3)
        Vertex positions [m] (already scaled).
    faces : array_like of int, shape (T, 3)
        Triangles, counter-clockwise seen from outside (outward normals).
    name : str
        What :meth:`describe` calls it (e.g. the file name).
    crease : float
        Faces meeting at a larger angle [deg] keep separate normals (a sharp edge).
    max_faces : int
        Largest number of faces accepted (default :data:`MAX_MESH_FACES`, which says why);
        checked before any work on the mesh.
    """

    vertices: F64
    faces: NDArray[np.int64]
    name: str = "mesh"
    crease: float = 30.0
    max_faces: int = MAX_MESH_FACES

    def __post_init__(self) -> None:
        limit = self.max_faces
        if isinstance(limit, bool) or not isinstance(limit, (int, np.integer)) or limit < 4:
            raise ParameterError("max_faces", limit, f"a whole number >= 4 (default {MAX_MESH_FACES})")
        v = np.asarray(self.vertices, dtype=float)
        f = np.asarray(self.faces)
        if f.ndim == 2 and f.shape[0] > limit:
            raise ParameterError(
                "mesh faces", int(f.shape[0]), f"at most max_faces = {limit} (decimate the mesh or raise max_faces)"
            )
        if v.ndim != 2 or v.shape[1] != 3 or v.shape[0] < 4 or not np.isfinite(v).all():
            raise ParameterError("mesh vertices", v.shape, "(V >= 4, 3) finite coordinates [m]")
        if (
            f.ndim != 2
            or f.shape[1] != 3
            or f.shape[0] < 4
            or not np.issubdtype(f.dtype, np.integer)
            or f.min() < 0
            or f.max() >= v.shape[0]
        ):
            raise ParameterError("mesh faces", f.shape, "(T >= 4, 3) vertex indices")
        a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
        cross = np.cross(b - a, c - a)
        area2 = np.linalg.norm(cross, axis=1)
        flat = ~(area2 > 1e-12 * float(np.abs(v).max()) ** 2)
        if flat.any():
            raise ParameterError(
                "mesh faces",
                f"{int(flat.sum())} of {len(f)} have zero area (face {int(np.argmax(flat))} first)",
                "triangles of non-zero area (trimesh: mesh.update_faces(mesh.nondegenerate_faces()) drops the others)",
            )
        volume = float(np.einsum("ti,ti->t", a, cross).sum() / 6.0)
        if not volume > 0:
            raise ParameterError("mesh", self.name, "a closed mesh with outward (counter-clockwise) faces")
        # centroid of the solid (signed tetrahedra from the origin)
        centroid = (np.einsum("ti,ti->t", a, cross)[:, None] * (a + b + c)).sum(0) / (24.0 * volume)
        v = v - centroid
        extent = float(np.abs(v).max())
        if not 1e-4 <= extent <= 10.0:
            raise ParameterError("mesh size", extent, "half-extent in [0.1 mm, 10 m]: check the scale")
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "faces", f.astype(np.int64))
        a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
        nrm = np.cross(b - a, c - a)
        object.__setattr__(self, "_tri", (a, b - a, c - a, nrm / np.linalg.norm(nrm, axis=1, keepdims=True)))
        # star-shaped about the centroid: every face seen from it from the outside
        if np.any(np.einsum("ti,ti->t", a, nrm) <= 0):
            raise ParameterError("mesh", self.name, "star-shaped about its centroid (every face facing away from it)")
        unit = self._tri[3]  # type: ignore[attr-defined]
        object.__setattr__(self, "_corners", _corner_normals(f, unit, math.cos(math.radians(float(self.crease)))))

    def bounds(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """Longitude in ``[-2 pi, 2 pi]``, latitude within 80 degrees of the equator."""
        return ((-2 * math.pi, 2 * math.pi), (-math.radians(80), math.radians(80)))

    def _hit(self, e: F64) -> tuple[float, int]:
        """Distance and face where the ray from the centroid along ``e`` leaves the mesh."""
        a, e1, e2, _ = self._tri  # type: ignore[attr-defined]
        h = np.cross(e, e2)
        det = np.einsum("ti,ti->t", e1, h)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / det
            sv = -a
            bu = inv * np.einsum("ti,ti->t", sv, h)
            q = np.cross(sv, e1)
            bv = inv * (q @ e)
            t = inv * np.einsum("ti,ti->t", e2, q)
            eps = 1e-9
            ok = (np.abs(det) > 1e-18) & (bu >= -eps) & (bv >= -eps) & (bu + bv <= 1 + eps) & (t > 0)
        if not ok.any():  # pragma: no cover - a closed mesh around the centroid is always hit
            raise ParameterError("mesh", self.name, "closed around its centroid (a ray found no face)")
        j = int(np.flatnonzero(ok)[np.argmax(t[ok])])
        return float(t[j]), j

    def point(self, u: F64) -> tuple[F64, F64, F64, F64]:
        """Point, inward normal and derivatives at ``u = (longitude, latitude)``."""
        e, de = _direction(u)
        t, j = self._hit(e)
        a, e1, e2, nrm = self._tri  # type: ignore[attr-defined]
        nf = nrm[j]
        p = t * e
        # on the plane nf . p = nf . a: t = (nf . a) / (nf . e), dt = -t (nf . de) / (nf . e)
        dt = -t * (nf @ de) / (nf @ e)
        dp = t * de + np.outer(e, dt)
        # barycentric coordinates of p on face j (linear in p) and the Phong normal
        E = np.column_stack([e1[j], e2[j]])  # (3, 2)
        Einv = np.linalg.pinv(E)  # (2, 3): (b1, b2) = Einv (p - a)
        b12 = Einv @ (p - a[j])
        b = np.array([1.0 - b12.sum(), b12[0], b12[1]])
        db12 = Einv @ dp  # (2, 2)
        db = np.vstack([-db12.sum(0), db12])  # (3 corners, 2)
        C = self._corners[j]  # type: ignore[attr-defined]  # (3 corners, 3)
        m = b @ C
        mn = float(np.linalg.norm(m))
        n = m / mn
        dm = C.T @ db  # (3, 2)
        dn = (dm - np.outer(n, n @ dm)) / mn
        return p, -n, dp, -dn

    def describe(self) -> str:
        """One-line description."""
        ext = 2e3 * np.abs(self.vertices).max(0)
        return f"mesh {self.name} ({len(self.faces)} faces, about {ext[0]:.0f} x {ext[1]:.0f} x {ext[2]:.0f} mm)"

    @classmethod
    def from_file(cls, path: str, scale: float = 1.0, max_faces: int = MAX_MESH_FACES) -> MeshSurface:
        """Read a mesh file with trimesh (the ``mesh`` extra); ``scale`` converts its units to metres.

        Raises
        ------
        MeshFileError
            The file is missing, empty or unreadable, holds no triangles, or its mesh cannot be a
            surface (non-finite, degenerate, open, not star-shaped): the message names the file
            and what was wrong.
        ParameterError
            ``scale`` outside (0, 1000], or more than ``max_faces`` faces (field ``mesh faces``).
        MissingExtraError
            trimesh is not installed (the ``mesh`` extra).
        """
        import warnings
        from pathlib import Path

        from .errors import MeshFileError

        if isinstance(max_faces, bool) or not isinstance(max_faces, (int, np.integer)) or max_faces < 4:
            raise ParameterError("max_faces", max_faces, f"a whole number >= 4 (default {MAX_MESH_FACES})")
        try:
            s = float(scale)
        except (TypeError, ValueError, OverflowError):
            raise ParameterError("mesh scale", scale, "a factor to metres in (0, 1000]") from None
        if not (math.isfinite(s) and 0 < s <= 1000):
            raise ParameterError("mesh scale", scale, "a factor to metres in (0, 1000]")
        file = Path(path)
        if not file.is_file():
            what = "not a file (a folder?)" if file.exists() else "no such file"
            raise MeshFileError(str(path), f"{what} (an existing mesh file: STL, OBJ, PLY, ...)")
        try:
            size = file.stat().st_size
        except OSError as exc:
            raise MeshFileError(str(path), f"unreadable ({exc.strerror or exc})") from None
        if size == 0:
            raise MeshFileError(str(path), "unreadable mesh: the file is empty")
        try:
            import trimesh
        except ImportError:
            raise MissingExtraError("trimesh", "mesh", "triangle-mesh surfaces") from None
        try:
            with warnings.catch_warnings(), np.errstate(all="ignore"):
                warnings.simplefilter("ignore")  # junk read as numbers: casts of NaN, overflows
                mesh: Any = trimesh.load(str(path), force="mesh")
                vertices = np.asarray(mesh.vertices, dtype=np.float64)
                faces = np.asarray(mesh.faces)
        except Exception as exc:  # trimesh raises many kinds on unreadable files (ImportError too: its
            # optional loaders raise it when they fail, so it says nothing about graspopt's extras)
            raise MeshFileError(
                str(path), f"unreadable mesh: trimesh could not parse it ({type(exc).__name__}: {exc})"[:300]
            ) from None
        if faces.ndim != 2 or faces.shape[0] < 4:
            n = 0 if faces.ndim != 2 else faces.shape[0]
            raise MeshFileError(
                str(path), f"unreadable mesh: trimesh found {n} triangles in its {size} bytes (a closed mesh has >= 4)"
            )
        if faces.shape[0] > max_faces:  # before any work on it (ParameterError: the limit, not the file)
            raise ParameterError(
                f"mesh faces ({file.name})",
                int(faces.shape[0]),
                f"at most max_faces = {max_faces} (decimate the mesh or raise max_faces; see MAX_MESH_FACES)",
            )
        if not np.isfinite(vertices).all():
            raise MeshFileError(str(path), "unreadable mesh: non-finite vertex coordinates (junk read as numbers?)")
        try:
            with np.errstate(all="ignore"):
                return cls(vertices * s, faces, file.name, max_faces=max_faces)
        except ParameterError as exc:
            raise MeshFileError(str(path), f"not usable as a surface: {exc}") from None


def parse_surface(spec: str) -> Surface:
    """Read ``cylinder:d=0.075,h=0.1``, ``sphere:d=0.06``, ``box:x=0.05,y=0.04,z=0.06`` (edge
    lengths), ``superquadric:a=..,b=..,c=..,e1=..,e2=..`` (half-axes; metres) or
    ``mesh:file=PATH[,scale=0.001][,max_faces=N]`` (a mesh file, the factor to metres and the
    largest face count accepted, :data:`MAX_MESH_FACES` unless given).
    """  # noqa: D205
    kind, _, rest = str(spec).partition(":")
    fields: dict[str, str] = {}
    for part in filter(None, rest.split(",")):
        key, eq, val = part.partition("=")
        if not eq:
            raise ParameterError("object", spec, "KIND:key=value,... e.g. cylinder:d=0.075,h=0.1")
        if key.strip() in fields:  # never the last one silently
            raise ParameterError("object", spec, f"each key once ({key.strip()!r} is given twice)")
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
    if kind == "mesh":
        if not {"file"} <= set(fields) <= {"file", "scale", "max_faces"}:
            raise ParameterError("object", spec, "mesh:file=PATH[,scale=FACTOR to metres][,max_faces=N]")
        limit: Any = fields.get("max_faces", MAX_MESH_FACES)
        if isinstance(limit, str):
            if not limit.isdigit():
                raise ParameterError("max_faces", limit, f"a whole number >= 4 (default {MAX_MESH_FACES})")
            limit = int(limit)
        return MeshSurface.from_file(fields["file"], fields.get("scale", 1.0), limit)  # type: ignore[arg-type]
    raise ParameterError(
        "object", spec, "cylinder:d=..,h=.., sphere:d=.., box:x=..,y=..,z=.., superquadric:... or mesh:file=.."
    )
