"""The joint limits, held exactly (tightened by a small margin so that rounding keeps every joint inside)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import Box, Limit, check_fields
from .separable import Separable

__all__ = ["JointLimits", "LIMIT_MARGIN"]

#: Joint limits are tightened by this in every QP [rad].
LIMIT_MARGIN = 1e-7


@dataclass(frozen=True)
class JointLimits(Limit):
    """``lower + margin <= q + dq <= upper - margin`` (full QP: bounds on ``dq``; held QP: the room of each stance
    leg's approach angle along its tangent, linearised). An iterate a hair outside keeps 0 feasible.

    Attributes:
        margin: [rad].
    """

    margin: float = LIMIT_MARGIN

    def __post_init__(self) -> None:
        check_fields(self, "margin")

    def constraint(self, lin) -> Box:
        """See :class:`~spidersym.optimize.terms.base.Limit`."""
        model = lin.problem.model
        q = lin.Q.reshape(-1)
        lo = np.tile(model.lower, model.n_legs) + self.margin - q
        hi = np.tile(model.upper, model.n_legs) - self.margin - q
        lb, ub = np.full(lin.n_vars, -np.inf), np.full(lin.n_vars, np.inf)
        lb[6:], ub[6:] = np.minimum(lo, 0.0), np.maximum(hi, 0.0)
        return Box(lb, ub)

    def held_separable(self) -> Separable:
        """See :class:`~spidersym.optimize.terms.base.Limit`."""
        return Separable(joint_margin=self.margin)
