"""Composite terrain: planar faces joined along edges, e.g. the floor meeting a wall.

A :class:`Terrain` is a *profile*, a polyline of points ``(x, z)`` in the x_W–z_W plane, extruded along y_W. Its
faces are the profile's segments; the first and the last extend without end. The free side is on the left
walking along the profile, so a segment of direction ``(t_x, t_z)`` has the outward normal ``(-t_z, t_x)``: the
floor walked along +x has the normal +z, a wall rising ahead of it the normal -x. A left turn of the profile is a
concave edge (floor -> wall), a right turn a convex one (wall -> top of the wall).

For a point, the nearest surface point is on the nearest face; near a convex edge it can be the edge itself, and
the normal there points from the edge to the point (the edge is rounded with radius 0). Face ids are the segment
indices, 0 first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import scalar
from ..errors import ValidationError
from .base import Surface
from .plane import Plane

__all__ = ["Terrain"]

Array = NDArray[np.float64]

#: Most faces of a terrain profile.
MAX_FACES = 1000


def _cross(a: Array, b: Array) -> Array:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


@dataclass(frozen=True)
class Terrain(Surface):
    """Planar faces joined along edges parallel to y_W (see the module docstring).

    Attributes:
        profile: ``(m + 1, 2)`` points ``(x, z)`` [m] of the x_W–z_W plane, m >= 1 faces.
    """

    profile: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        try:
            pts = np.array(self.profile, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValidationError(f"a terrain profile is a list of points [x, z] in metres, got {self.profile!r}") from None
        if pts.ndim != 2 or pts.shape[1] != 2 or not 2 <= len(pts) <= MAX_FACES + 1:
            raise ValidationError(f"a terrain profile needs 2..{MAX_FACES + 1} points [x, z], got shape {pts.shape}")
        if not np.isfinite(pts).all():
            raise ValidationError("a terrain profile's points must be finite")
        seg = np.diff(pts, axis=0)
        length = np.linalg.norm(seg, axis=1)
        if (length < 1e-6).any():
            raise ValidationError(f"terrain face {int(np.argmin(length))} has zero length (two equal profile points)")
        d = seg / length[:, None]
        turn = np.arctan2(_cross(d[:-1], d[1:]), np.einsum("ij,ij->i", d[:-1], d[1:]))
        if (np.abs(turn) > math.radians(179.0)).any():
            i = int(np.argmax(np.abs(turn)))
            raise ValidationError(f"terrain edge {i + 1} turns by {math.degrees(turn[i]):.4g} deg: at most 179 deg either way")
        object.__setattr__(self, "profile", tuple(map(tuple, pts.tolist())))
        self._check_simple(pts)

    @staticmethod
    def _check_simple(pts: Array) -> None:
        """No two faces cross (the extended ends excepted)."""
        m = len(pts) - 1
        for i in range(m):
            for j in range(i + 2, m):
                a, b, c, e = pts[i], pts[i + 1], pts[j], pts[j + 1]
                d1, d2 = _cross(b - a, c - a), _cross(b - a, e - a)
                d3, d4 = _cross(e - c, a - c), _cross(e - c, b - c)
                if d1 * d2 < 0 and d3 * d4 < 0:
                    raise ValidationError(f"terrain faces {i} and {j} cross each other")

    # ---------------------------------------------------------------- named terrains
    @classmethod
    def corner(cls, distance: float, angle: float = math.pi / 2, *, behind: float = 2.0, height: float = 3.0) -> Terrain:
        """The floor z = 0 (from ``-behind`` on), then a face rising ``distance`` [m] ahead of the origin along +x
        at ``angle`` [rad] from the floor (pi/2 a wall, more an overhang), ``height`` [m] long: a concave edge."""
        d = scalar(distance, "corner distance")
        a = scalar(angle, "corner angle")
        if not d > 0:
            raise ValidationError(f"the corner must be ahead of the robot: corner distance > 0 m, got {d!r}")
        if not math.radians(1.0) <= a <= math.radians(179.0):
            raise ValidationError(f"the corner angle must be in [1, 179] deg, got {math.degrees(a):.6g} deg")
        return cls(((-behind, 0.0), (d, 0.0), (d + height * math.cos(a), height * math.sin(a))))

    @classmethod
    def ledge(cls, distance: float, wall: float, *, behind: float = 2.0, top: float = 3.0) -> Terrain:
        """The floor, a vertical wall ``distance`` [m] ahead, ``wall`` [m] high, and its flat top: a concave then a
        convex edge."""
        d, h = scalar(distance, "ledge distance"), scalar(wall, "wall height")
        if not d > 0 or not h > 0:
            raise ValidationError(f"a ledge needs distance > 0 m and wall height > 0 m, got {d!r}, {h!r}")
        return cls(((-behind, 0.0), (d, 0.0), (d, h), (d + top, h)))

    # ---------------------------------------------------------------- geometry
    @cached_property
    def points2(self) -> Array:
        """The profile ``(m + 1, 2)`` [m] (read-only)."""
        out = np.array(self.profile)
        out.setflags(write=False)
        return out

    @cached_property
    def directions(self) -> Array:
        """Each face's unit direction ``(m, 2)`` along the profile."""
        seg = np.diff(self.points2, axis=0)
        out = seg / np.linalg.norm(seg, axis=1)[:, None]
        out.setflags(write=False)
        return out

    @cached_property
    def normals2(self) -> Array:
        """Each face's outward normal ``(m, 2)`` in (x, z)."""
        d = self.directions
        out = np.stack([-d[:, 1], d[:, 0]], axis=1)
        out.setflags(write=False)
        return out

    @cached_property
    def turns(self) -> Array:
        """The signed turn of each edge ``(m - 1,)`` [rad]: > 0 concave, < 0 convex."""
        d = self.directions
        return np.arctan2(_cross(d[:-1], d[1:]), np.einsum("ij,ij->i", d[:-1], d[1:]))

    @property
    def n_faces(self) -> int:
        """Faces of the profile."""
        return len(self.profile) - 1

    def face(self, i: int) -> Plane:
        """Face ``i`` as a :class:`Plane` (its first profile point, its normal)."""
        (x, z), (nx, nz) = self.points2[i], self.normals2[i]
        return Plane((x, 0.0, z), (nx, 0.0, nz))

    def _closest(self, x: Array) -> tuple[Array, NDArray[np.int64], Array]:
        """For points ``(N, 3)``: the nearest profile points ``(N, 2)``, their faces ``(N,)`` and the clipped segment
        parameters ``(N,)`` (``< 0`` or ``> 1`` only on the open ends)."""
        p = x[:, [0, 2]]
        a = self.points2[:-1]
        d = self.directions
        length = np.linalg.norm(np.diff(self.points2, axis=0), axis=1)
        s = np.einsum("nmj,mj->nm", p[:, None, :] - a[None], d) / length  # (N, m)
        lo = np.zeros(len(length))
        hi = np.ones(len(length))
        lo[0], hi[-1] = -np.inf, np.inf  # the first and last faces extend without end
        s = np.clip(s, lo, hi)
        c = a[None] + (s * length)[..., None] * d[None]  # (N, m, 2)
        gap = np.linalg.norm(p[:, None, :] - c, axis=-1)
        face = np.argmin(gap, axis=1)
        rows = np.arange(len(p))
        return c[rows, face], face, s[rows, face]

    def _geometry(self, x: ArrayLike) -> tuple[Array, Array, Array, NDArray[np.int64], tuple]:
        """Nearest points ``(N, 3)``, outward normals ``(N, 3)``, signed distances ``(N,)`` and faces ``(N,)`` of points
        ``(..., 3)`` (and the batch shape)."""
        arr = self._points(x)
        shape = arr.shape[:-1]
        pts = arr.reshape(-1, 3)
        c2, face, s = self._closest(pts)
        p2 = pts[:, [0, 2]]
        rel = p2 - c2
        dist = np.linalg.norm(rel, axis=1)
        n2 = self.normals2[face].copy()
        m = self.n_faces
        # at an edge (the parameter clipped to an inner end): convex -> outside, rounded; concave -> inside, the bisector
        at_end = np.where(s >= 1.0, face, np.where(s <= 0.0, face - 1, -1))
        edge = (at_end >= 0) & (at_end < m - 1) & (dist > 1e-12)
        if edge.any():
            e = at_end[edge]
            convex = self.turns[e] < 0
            radial = rel[edge] / dist[edge, None]
            bis = self.normals2[e] + self.normals2[e + 1]
            bis /= np.linalg.norm(bis, axis=1)[:, None]
            n2[edge] = np.where(convex[:, None], radial, bis)
            sign = np.ones(len(pts))
            sign[edge] = np.where(convex, 1.0, -1.0)
        else:
            sign = np.ones(len(pts))
        plain = ~edge
        sign[plain] = np.where(np.einsum("ij,ij->i", rel[plain], self.normals2[face[plain]]) < 0, -1.0, 1.0)
        nearest = np.stack([c2[:, 0], pts[:, 1], c2[:, 1]], axis=1)
        normal = np.stack([n2[:, 0], np.zeros(len(pts)), n2[:, 1]], axis=1)
        return nearest, normal, sign * dist, face, shape

    def nearest(self, x: ArrayLike) -> NDArray[np.float64]:
        """See :meth:`Surface.nearest`."""
        out, _, _, _, shape = self._geometry(x)
        return out.reshape(shape + (3,))

    def normal_at(self, x: ArrayLike) -> NDArray[np.float64]:
        """See :meth:`Surface.normal_at` (at an edge: see the module docstring)."""
        _, out, _, _, shape = self._geometry(x)
        return out.reshape(shape + (3,))

    def signed_distance(self, x: ArrayLike) -> NDArray[np.float64] | float:
        """See :meth:`Surface.signed_distance`."""
        _, _, out, _, shape = self._geometry(x)
        return out.reshape(shape) if shape else float(out[0])

    def face_at(self, x: ArrayLike) -> NDArray[np.int64]:
        """See :meth:`Surface.face_at`: the index of the nearest face."""
        _, _, _, out, shape = self._geometry(x)
        return out.reshape(shape)

    def describe(self) -> dict:
        """See :meth:`Surface.describe`."""
        return {"type": "Terrain", "profile": [list(p) for p in self.profile]}
