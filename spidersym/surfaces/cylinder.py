"""A cylinder climbed from the outside: a pole or a branch the legs straddle."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import scalar, unit_vector, vector
from ..errors import ValidationError
from .base import Surface

__all__ = ["Cylinder"]


@dataclass(frozen=True)
class Cylinder(Surface):
    """The points at ``radius`` from the axis through ``point`` along ``axis``; the outward normal points away
    from the axis (the robot stands outside).

    Attributes:
        point: a point of the axis, world frame [m].
        axis: the axis' unit direction, world frame (the way the robot climbs).
        radius: [m], > 0.
    """

    point: tuple[float, float, float]
    axis: tuple[float, float, float]
    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "point", tuple(vector(self.point, "point", 3).tolist()))
        object.__setattr__(self, "axis", tuple(unit_vector(self.axis, "axis").tolist()))
        r = scalar(self.radius, "radius")
        if not r > 0:
            raise ValidationError(f"a cylinder's radius must be > 0 m, got {r!r}")
        object.__setattr__(self, "radius", r)

    @classmethod
    def pole(cls, radius: float, slope: float = math.pi / 2) -> Cylinder:
        """A pole through the origin whose axis rises at ``slope`` [rad] in [0, pi/2] from the floor in the
        x_W–z_W plane: ``axis = (cos slope, 0, sin slope)``; pi/2 a vertical pole, 0 a horizontal branch."""
        s = scalar(slope, "axis slope")
        if not 0.0 <= s <= math.pi / 2:
            raise ValidationError(f"a pole's axis slope must be in [0, 90] deg, got {math.degrees(s):.6g} deg")
        return cls((0.0, 0.0, 0.0), (math.cos(s), 0.0, math.sin(s)), radius)

    @cached_property
    def a(self) -> NDArray[np.float64]:
        """The axis as an array (read-only)."""
        out = np.array(self.axis)
        out.setflags(write=False)
        return out

    @cached_property
    def side(self) -> NDArray[np.float64]:
        """The radial direction of the side a robot climbs on: the one of the plane ``Plane.incline`` of the
        axis' slope, ``(-sin s, 0, cos s)`` for an axis ``(cos s, 0, sin s)`` (else the axis turned up)."""
        up = np.array([-self.a[2], 0.0, self.a[0]])
        if np.linalg.norm(up) < 1e-9:  # (an axis along y_W)
            up = np.array([0.0, 0.0, 1.0])
        out = up - (up @ self.a) * self.a
        out /= np.linalg.norm(out)
        out.setflags(write=False)
        return out

    def _radial(self, x: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Axis points, radial unit vectors (the climbing side on the axis itself) and distances from the axis."""
        rel = x - np.array(self.point)
        along = rel @ self.a
        foot = np.array(self.point) + along[..., None] * self.a
        radial = x - foot
        dist = np.linalg.norm(radial, axis=-1)
        with np.errstate(invalid="ignore", divide="ignore"):
            unit = np.where(dist[..., None] > 1e-12, radial / dist[..., None], self.side)
        return foot, unit, dist

    def nearest(self, x: ArrayLike) -> NDArray[np.float64]:
        """See :meth:`Surface.nearest`: along the radius through ``x``."""
        foot, unit, _ = self._radial(self._points(x))
        return foot + self.radius * unit

    def normal_at(self, x: ArrayLike) -> NDArray[np.float64]:
        """See :meth:`Surface.normal_at`: radial, away from the axis."""
        return self._radial(self._points(x))[1]

    def signed_distance(self, x: ArrayLike) -> NDArray[np.float64] | float:
        """See :meth:`Surface.signed_distance`: distance from the axis minus the radius [m]."""
        return self._radial(self._points(x))[2] - self.radius

    def distances(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """See :meth:`Surface.distances`."""
        rel = points - np.array(self.point)
        radial = rel - (rel @ self.a)[..., None] * self.a
        return np.linalg.norm(radial, axis=-1) - self.radius

    def describe(self) -> dict:
        """See :meth:`Surface.describe`."""
        return {"type": "Cylinder", "point": list(self.point), "axis": list(self.axis), "radius": self.radius}
