"""Flat substrates: planes and the inclines of the conventions."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import scalar, unit_vector, vector
from ..errors import ValidationError
from .base import Surface, contact_rotation

__all__ = ["Plane", "plane_rotation"]


def plane_rotation(normal: ArrayLike) -> NDArray[np.float64]:
    """``R_world_contact`` of a substrate of outward unit ``normal``: z along the normal, x the
    "uphill" reference ``normalize(y_W × n)`` (``normalize(n × x_W)`` where n ∥ y_W)."""
    return contact_rotation(unit_vector(normal, "normal"))


def _frozen(arr: NDArray[np.float64]) -> NDArray[np.float64]:
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class Plane(Surface):
    """A flat substrate: the points ``x`` with ``n · (x - point) = 0``, outward normal ``n``.

    Attributes:
        point: a point of the plane, world frame [m].
        normal: outward unit normal, world frame.
    """

    point: tuple[float, float, float]
    normal: tuple[float, float, float]

    def __post_init__(self) -> None:
        object.__setattr__(self, "point", tuple(vector(self.point, "point", 3).tolist()))
        object.__setattr__(self, "normal", tuple(unit_vector(self.normal, "normal").tolist()))

    @classmethod
    def incline(cls, sigma: float) -> Plane:
        """The floor turned about y_W by slope ``sigma`` [rad] in [0, pi], through the origin:
        ``n = (-sin sigma, 0, cos sigma)``; 0 floor, pi/2 wall, pi ceiling."""
        s = scalar(sigma, "sigma")
        if not 0.0 <= s <= math.pi:
            raise ValidationError(f"slope sigma must be in [0, pi] rad (0..180 deg), got {s!r} rad")
        return cls((0.0, 0.0, 0.0), (-math.sin(s), 0.0, math.cos(s)))

    @classmethod
    def floor(cls) -> Plane:
        """The level floor z = 0."""
        return cls((0.0, 0.0, 0.0), (0.0, 0.0, 1.0))

    @cached_property
    def n(self) -> NDArray[np.float64]:
        """The normal as an array (read-only)."""
        return _frozen(np.array(self.normal))

    @cached_property
    def rotation(self) -> NDArray[np.float64]:
        """``R_world_plane``: z along the normal, x uphill (see :func:`plane_rotation`); read-only."""
        return _frozen(plane_rotation(self.normal))

    @property
    def uphill(self) -> NDArray[np.float64]:
        """The plane's x axis, "uphill" for an incline."""
        return self.rotation[:, 0]

    def signed_distance(self, x: ArrayLike) -> NDArray[np.float64] | float:
        """``n · (x - point)`` [m] for points ``(..., 3)``."""
        return self.distances(vector(x, "x", 3, batch=True))

    def distances(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """See :meth:`Surface.distances`."""
        return points @ self.n - self._offset

    def distances_from(self, T: NDArray[np.float64], points: NDArray[np.float64]) -> NDArray[np.float64]:
        """See :meth:`Surface.distances_from`: the plane taken into the body frame (``(n, -n . point) T``, ``T`` rigid)."""
        v = self._homogeneous @ T
        return points @ v[:3] + v[3]

    @cached_property
    def _offset(self) -> float:
        return float(np.dot(self.point, self.normal))

    @cached_property
    def _homogeneous(self) -> NDArray[np.float64]:
        return np.append(self.n, -self._offset)

    def project(self, x: ArrayLike) -> NDArray[np.float64]:
        """Orthogonal projection of points ``(..., 3)`` onto the plane [m]."""
        arr = vector(x, "x", 3, batch=True)
        return arr - np.asarray(self.signed_distance(arr))[..., None] * self.n

    def nearest(self, x: ArrayLike) -> NDArray[np.float64]:
        """See :meth:`Surface.nearest`: the orthogonal projection."""
        return self.project(x)

    def normal_at(self, x: ArrayLike) -> NDArray[np.float64]:
        """See :meth:`Surface.normal_at`: ``n`` everywhere."""
        arr = vector(x, "x", 3, batch=True)
        return np.broadcast_to(self.n, arr.shape).copy()

    def describe(self) -> dict:
        """See :meth:`Surface.describe`."""
        return {"type": "Plane", "point": list(self.point), "normal": list(self.normal)}

    def frame(self, origin: ArrayLike | None = None) -> NDArray[np.float64]:
        """``T_world_plane`` at ``origin`` (default: the plane's point)."""
        T = np.eye(4)
        T[:3, :3] = self.rotation
        T[:3, 3] = self.point if origin is None else vector(origin, "origin", 3)
        return T
