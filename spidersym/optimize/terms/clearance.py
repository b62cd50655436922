"""The body and the legs stay on the free side of the surface (checked on the result: a clear infeasible)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...defaults import BODY_CLEARANCE
from ...errors import ValidationError
from ...surfaces import Surface
from .base import Limit, check_fields

__all__ = ["SurfaceClearance"]


@dataclass(frozen=True)
class SurfaceClearance(Limit):
    """The body origin at least ``body`` [m] over ``surface`` and every leg's hip, knee and P4 (the end of the tibia)
    on its free side. It adds no QP rows: the solver checks the result, and a pose that goes through the surface
    is :attr:`~spidersym.optimize.Status.INFEASIBLE`, with the reason.

    Attributes:
        surface: the surface.
        body: the body origin's least height over it [m] (default 5 mm, the body plate's half thickness).
    """

    surface: Surface
    body: float = BODY_CLEARANCE

    def __post_init__(self) -> None:
        if not isinstance(self.surface, Surface):
            raise ValidationError(f"SurfaceClearance.surface must be a spidersym surface, got {type(self.surface).__name__}")
        check_fields(self, "body")

    def constraint(self, lin):
        """No rows (see the class docstring)."""
        return None

    def violation(self, problem, T: np.ndarray, Q: np.ndarray) -> str | None:
        """Why the pose ``(T, Q)`` goes through the surface, or ``None``."""
        pts = problem.backend.robot_points(Q)  # hip, knee, P4 and foot of every leg, body frame
        pts[:, 3] = 0.0  # (the body origin in the feet's place: the feet are on the surface by construction)
        d = self.surface.distances_from(T, pts.reshape(-1, 3))  # (4 n,): hip, knee, P4, origin of each leg
        h = float(d[3])
        if h < self.body:
            return f"the body origin would be {h:.4g} m over the surface (at least {self.body:g} m: the body plate)"
        if np.minimum.reduce(d) >= -1e-9:  # (the origin is over the surface: only a leg point can be behind it)
            return None
        legs = d.reshape(-1, 4)[:, :3]
        k, i = divmod(int(np.argmin(legs)), 3)
        point = ("hip", "knee", "P4 (end of the tibia)")[i]
        return f"the {point} of {problem.model.leg_names[k]} would be {-legs.min():.4g} m behind the surface (through it)"
