"""Where the body goes: its planned pose at every time, on the surface it walks on.

Every path gives the body's pose ``T_world_body`` at any time: its origin at the path's height over the surface
along the local normal, its z axis along that normal, its x axis along the direction of motion (a plane's path
may also turn the body about the normal). Paths: :class:`~spidersym.gait.paths.PlanePath` (a polyline on a plane),
:class:`~spidersym.gait.paths.ProfilePath` (along a terrain profile, pitching across its edges) and
:class:`~spidersym.gait.paths.CylinderPath` (up a pole).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import NDArray

from ...surfaces import Surface

__all__ = ["BodyPath", "rot_about"]

Array = NDArray[np.float64]


class BodyPath(ABC):
    """A planned body motion over a surface."""

    surface: Surface
    duration: float
    height: float

    @abstractmethod
    def poses(self, t: Array) -> Array:
        """Planned ``T_world_body (T, 4, 4)`` at times ``t (T,)`` [s]."""

    @abstractmethod
    def direction(self, t: Array) -> Array:
        """The direction of motion ``(T, 3)`` (unit, world frame; the last segment's when standing still)."""

    def centre(self, t: Array) -> Array:
        """The surface points under the body ``(T, 3)`` [m]."""
        return self.surface.nearest(self.poses(t)[:, :3, 3])


def rot_about(axis: Array, angle: Array) -> Array:
    """Rotations ``(T, 3, 3)`` by ``angle (T,)`` about one unit ``axis``."""
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)


