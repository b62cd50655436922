"""What a surface gives the robot's feet: the nearest surface point, the outward normal, the contact frame.

Every surface (:class:`~spidersym.surfaces.Plane`, and the curved and composite ones) answers for points
``(..., 3)`` in the world frame [m]. The contact frame (frame 7 of a foot on the surface) has z along the
outward normal and x the "uphill" reference ``normalize(y_W × n)`` (``normalize(n × x_W)`` where n is
parallel to y_W), on a curved surface at the point itself: :func:`contact_rotation`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import vector
from ..kernels import kernel

__all__ = ["Surface", "contact_rotation"]


def contact_rotation(normal: ArrayLike) -> NDArray[np.float64]:
    """``R_world_contact (..., 3, 3)`` for outward unit normals ``(..., 3)``: z along the normal, x uphill."""
    return kernel("plane_frame")(normal)["R"]


class Surface(ABC):
    """A surface the feet stand on (see the module docstring)."""

    @abstractmethod
    def nearest(self, x: ArrayLike) -> NDArray[np.float64]:
        """The surface points ``(..., 3)`` nearest to ``x (..., 3)`` [m]."""

    @abstractmethod
    def normal_at(self, x: ArrayLike) -> NDArray[np.float64]:
        """The outward unit normals ``(..., 3)`` at the surface points nearest to ``x``."""

    @abstractmethod
    def signed_distance(self, x: ArrayLike) -> NDArray[np.float64] | float:
        """Distance of ``x`` from the surface along the outward normal [m] (negative inside / behind)."""

    def face_at(self, x: ArrayLike) -> NDArray[np.int64]:
        """The id of the face under each point ``(..., 3)``: 0 for a single smooth surface, the face index of a
        :class:`~spidersym.surfaces.Terrain`."""
        return np.zeros(self._points(x).shape[:-1], dtype=np.int64)

    def describe(self) -> dict:
        """The surface as JSON-ready data (its type and parameters, SI units)."""
        return {"type": type(self).__name__}

    def distances(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """:meth:`signed_distance` of a float array ``(N, 3)`` [m] without its checks (for per-tick loops)."""
        return np.asarray(self.signed_distance(points), dtype=np.float64)

    def distances_from(self, T: NDArray[np.float64], points: NDArray[np.float64]) -> NDArray[np.float64]:
        """:meth:`distances` of body-frame points ``(N, 3)`` of a body at pose ``T (4, 4)`` (unchecked)."""
        return self.distances(points @ T[:3, :3].T + T[:3, 3])

    def frame_at(self, x: ArrayLike) -> NDArray[np.float64]:
        """``R_world_contact (..., 3, 3)`` at the surface points nearest to ``x`` (see :func:`contact_rotation`)."""
        return contact_rotation(self.normal_at(x))

    def _points(self, x: ArrayLike) -> NDArray[np.float64]:
        return vector(x, "x", 3, batch=True)
