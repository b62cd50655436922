"""The body's path along a terrain profile, pitching across its edges.

The body origin follows the profile's *offset curve*, at ``height`` from the faces along their normals, in the
plane ``y = y0``. Across an edge the offset curve is rounded by a *blend* tangent to the offsets of the two faces
where a circular arc of radius ``fillet`` (a concave edge: floor -> wall) or ``height`` (a convex one: the exact
offset of the edge) would touch them: the arc, but curvature-continuous. Its curvature rises from 0 to
``kappa0 = phi / ((1 - RAMP) L)`` over the first :data:`RAMP` of its length ``L`` (as the cubic smoothstep
``3 x^2 - 2 x^3``, so with a continuous slope), stays there, and falls back to 0 over the last :data:`RAMP`; the
body's pitch, the tangent's angle, turns by the edge's angle ``phi`` (:func:`pitch_fraction`). So the body's pitch
rate and pitch acceleration are continuous in time wherever it moves (along a circular arc the pitch rate steps by
``speed / radius`` where it begins and ends). The *pitch interval* of an edge is the blend:
``L = r tan(phi / 2) (1 + cos phi) / int_0^1 cos(phi F(x)) dx`` for the arc's radius ``r`` (``F``: the pitch
fraction), ``r phi`` to within 2.2 % up to 90° (a 90° corner with the gait's default fillet,
``GaitParams.corner_radius`` = 0.09 m: 0.144 m of path, against the arc's 0.141 m); it lies outside the arc's circle,
up to 90° by at most 3.3 % of ``r`` (at 90°: 2.9 mm; more at sharper edges: 6.2 % at 120°), so the body is at least
``height`` from every face and edge all along it (``tests/test_terrain.py``). The body's x axis is
the path's tangent (the direction of motion along the profile), z its normal (outward), y along y_W.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ...errors import ValidationError
from ...surfaces import Terrain
from .base import BodyPath, TimeLaw

__all__ = ["ProfilePath", "Piece"]

Array = NDArray[np.float64]


def _left(d: Array) -> Array:
    return np.array([-d[1], d[0]])


#: The fraction of an edge's blend over which its curvature ramps up, and again down at its end.
RAMP = 0.1
#: Gauss–Legendre nodes and weights on [0, 1] of the blend's position integrals, on each of its three parts (accurate
#: to rounding: the integrand is ``cos`` and ``sin`` of a polynomial of degree at most 4, at most pi in angle).
_GL = np.polynomial.legendre.leggauss(24)
_NODES, _WEIGHTS = 0.5 * (_GL[0] + 1.0), 0.5 * _GL[1]


def pitch_fraction(x: Array) -> Array:
    """The fraction of an edge's turn at the fraction ``x`` (in [0, 1]) of its blend: the integral of the curvature
    profile (0 to 1 over the first :data:`RAMP` as ``3 y^2 - 2 y^3``, 1, and back), over its total ``1 - RAMP``."""
    x = np.asarray(x, dtype=np.float64)
    rise = lambda y: y**3 - 0.5 * y**4  # noqa: E731  (the integral of 3 y^2 - 2 y^3 from 0 to y)
    out = np.where(x <= RAMP, RAMP * rise(np.clip(x, 0.0, RAMP) / RAMP), 0.5 * RAMP + (x - RAMP))
    out = np.where(x >= 1.0 - RAMP, (1.0 - RAMP) - RAMP * rise(np.clip(1.0 - x, 0.0, RAMP) / RAMP), out)
    return out / (1.0 - RAMP)


def blend_integrals(turn: float, x: Array) -> tuple[Array, Array]:
    """``(int_0^x cos(turn F(v)) dv, int_0^x sin(turn F(v)) dv)`` for ``x (N,)`` in [0, 1] (``F``:
    :func:`pitch_fraction`): the blend's position along its start direction and across it, in units of its length."""
    x = np.asarray(x, dtype=np.float64)
    along, across = np.zeros(len(x)), np.zeros(len(x))
    for a, b in ((0.0, RAMP), (RAMP, 1.0 - RAMP), (1.0 - RAMP, 1.0)):  # (each part's integrand smooth)
        span = np.clip(x, a, b) - a
        angle = turn * pitch_fraction(a + span[:, None] * _NODES[None])
        along += (np.cos(angle) @ _WEIGHTS) * span
        across += (np.sin(angle) @ _WEIGHTS) * span
    return along, across


def blend_length(radius: float, turn: float) -> float:
    """The length [m] of the blend of an edge of ``turn`` [rad] that touches the offsets where the arc of
    ``radius`` [m] would (the module docstring)."""
    phi = abs(turn)
    c1 = float(blend_integrals(phi, np.ones(1))[0][0])
    return radius * math.tan(phi / 2.0) * (1.0 + math.cos(phi)) / c1


@dataclass(frozen=True)
class Piece:
    """A straight piece (``radius == 0``: from ``start`` along ``direction``) or an edge's blend (from ``start`` along
    ``direction``, turning by ``turn`` [rad], touching the offsets where an arc of ``radius`` would), beginning at arc
    length ``s0``, ``length`` long [m]."""

    s0: float
    length: float
    start: Array
    direction: Array
    radius: float = 0.0
    turn: float = 0.0


@dataclass
class ProfilePath(BodyPath):
    """Along a :class:`~spidersym.surfaces.Terrain` profile (see the module docstring), from rest to rest over the run
    (:class:`~spidersym.gait.paths.base.TimeLaw`); the body's pose is C^2 in time across every edge's blend.

    Attributes:
        surface: the terrain.
        speed: the mean speed [m/s] (>= 0): the run covers ``speed x duration`` of path.
        height: the body's height over the faces [m].
        duration: [s].
        fillet: the radius of the body's path across a concave edge [m] (> 0).
        y0: the path's plane ``y = y0`` [m].
        start: arc length of the start on the offset curve from its first point [m] (default: over the point of
            the first face nearest to the world origin).
    """

    surface: Terrain
    speed: float
    height: float
    duration: float
    fillet: float = 0.12
    y0: float = 0.0
    start: float | None = None
    pieces: list[Piece] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.speed < 0 or self.duration < 0:
            raise ValidationError(f"a path needs speed >= 0 and duration >= 0, got {self.speed}, {self.duration}")
        if not self.fillet > 0 or not self.height > 0:
            raise ValidationError(f"a profile path needs fillet > 0 m and height > 0 m, got {self.fillet}, {self.height}")
        self.pieces = self._pieces()
        if self.start is None:
            self.start = float(-(self.surface.points2[0] @ self.pieces[0].direction))
        if self.start < 0:
            raise ValidationError(f"the path starts {self.start:.4g} m before the terrain's first point")
        # from rest to rest over the whole run (not at every arc's ends: a pause there moves the footholds out of reach)
        self._law = TimeLaw(np.array([self.speed * self.duration]), self.duration)

    def _pieces(self) -> list[Piece]:
        ter, h = self.surface, self.height
        a, d, n = ter.points2, ter.directions, ter.normals2
        m = ter.n_faces
        # the offset lines' corners: the first point, every pair of consecutive offset lines' intersection
        corners = [a[0] + h * n[0]]
        for e in range(m - 1):
            p, q = a[e + 1] + h * n[e], a[e + 1] + h * n[e + 1]
            denom = d[e, 0] * d[e + 1, 1] - d[e, 1] * d[e + 1, 0]
            u = ((q - p)[0] * d[e + 1, 1] - (q - p)[1] * d[e + 1, 0]) / denom
            corners.append(p + u * d[e])
        radius = [self.fillet if t > 0 else h for t in ter.turns]
        tangent = [r * math.tan(abs(t) / 2.0) for r, t in zip(radius, ter.turns)]
        pieces: list[Piece] = []
        s, pos = 0.0, corners[0]
        for i in range(m):
            end_cut = tangent[i] if i < m - 1 else 0.0
            if i < m - 1:
                straight = float(np.linalg.norm(corners[i + 1] - pos)) - end_cut
                if straight < -1e-12:
                    raise ValidationError(
                        f"terrain face {i} is too short for the body to turn onto face {i + 1} (the body's path at "
                        f"{h:.4g} m with a fillet of {radius[i]:.4g} m needs {end_cut:.4g} m more)")
            else:
                straight = math.inf
            pieces.append(Piece(s, max(straight, 0.0), pos, d[i]))
            if i == m - 1:
                break
            s += max(straight, 0.0)
            t1 = pos + max(straight, 0.0) * d[i]
            turn = float(ter.turns[i])
            length = blend_length(radius[i], turn)
            pieces.append(Piece(s, length, t1, d[i], radius[i], turn))
            s += length
            pos = corners[i + 1] + tangent[i] * d[i + 1]
        return pieces

    # ---------------------------------------------------------------- geometry
    def edges(self) -> list[tuple[float, float]]:
        """Each edge's pitch interval: ``(start, end)`` arc lengths of the body's path [m]."""
        return [(p.s0, p.s0 + p.length) for p in self.pieces if p.radius > 0]

    def face_start(self, i: int) -> float:
        """Arc length [m] where the body's path begins its straight piece over face ``i``."""
        return self.pieces[2 * i].s0

    def at(self, s: Array) -> tuple[Array, Array]:
        """Points ``(N, 2)`` (x, z) and unit tangents ``(N, 2)`` of the offset curve at arc lengths ``s (N,)``."""
        s = np.asarray(s, dtype=np.float64)
        starts = np.array([p.s0 for p in self.pieces])
        idx = np.clip(np.searchsorted(starts, s, side="right") - 1, 0, len(self.pieces) - 1)
        pts, tan = np.empty((len(s), 2)), np.empty((len(s), 2))
        for k in np.unique(idx).tolist():
            sel = idx == k
            p = self.pieces[k]
            u = s[sel] - p.s0
            if p.radius == 0.0:
                pts[sel] = p.start + u[:, None] * p.direction
                tan[sel] = p.direction
            else:
                x = np.clip(u, 0.0, p.length) / p.length
                along, across = blend_integrals(p.turn, x)
                left = _left(p.direction)
                pts[sel] = p.start + p.length * (along[:, None] * p.direction + across[:, None] * left)
                phi = p.turn * pitch_fraction(x)
                tan[sel] = np.cos(phi)[:, None] * p.direction + np.sin(phi)[:, None] * left
        return pts, tan

    def arc(self, t: Array) -> Array:
        """Arc length along the offset curve at times ``t`` [m]."""
        return self.start + self._law(t)

    def poses(self, t: Array) -> Array:
        """See :meth:`BodyPath.poses`."""
        t = np.asarray(t, dtype=np.float64)
        pts, tan = self.at(self.arc(t))
        out = np.zeros((len(t), 4, 4))
        out[:, 3, 3] = 1.0
        out[:, 0, 3], out[:, 1, 3], out[:, 2, 3] = pts[:, 0], self.y0, pts[:, 1]
        out[:, 0, 0], out[:, 2, 0] = tan[:, 0], tan[:, 1]  # x: the tangent
        out[:, 1, 1] = 1.0  # y: y_W
        out[:, 0, 2], out[:, 2, 2] = -tan[:, 1], tan[:, 0]  # z: the outward normal
        return out

    def direction(self, t: Array) -> Array:
        """See :meth:`BodyPath.direction`: the tangent."""
        return self.poses(t)[:, :3, 0]
