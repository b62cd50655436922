"""The stance approach angle towards its optimum (Gao's 30° peel angle by default)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..._validate import scalar
from ...defaults import SUPPORT_BETA
from ...errors import ValidationError
from .base import Objective, Term, check_fields
from .separable import Separable

__all__ = ["ApproachAngle"]


@dataclass(frozen=True)
class ApproachAngle(Term):
    """``w sum_k (beta_k - beta_opt)^2`` over the stance legs, each angle measured against its own surface.

    Attributes:
        beta_opt: the approach angle aimed at [rad].
        weight: [1/rad^2].
    """

    beta_opt: float = SUPPORT_BETA
    weight: float = 1.0

    def __post_init__(self) -> None:
        check_fields(self, "weight")
        object.__setattr__(self, "beta_opt", scalar(self.beta_opt, "ApproachAngle.beta_opt"))
        if not -math.pi / 2 < self.beta_opt < math.pi / 2:
            raise ValidationError(f"ApproachAngle.beta_opt must be in (-pi/2, pi/2) rad, got {self.beta_opt!r}")

    def objective(self, lin) -> Objective | None:
        """See :class:`~spidersym.optimize.terms.base.Term` (beta linearised: ``beta + dbeta . x``)."""
        if not len(lin.beta):
            return None
        G = lin.expand(lin.dbeta, lin.problem.stance.legs)
        return Objective(2 * self.weight * G.T @ G, 2 * self.weight * (lin.beta - self.beta_opt) @ G)

    def held_separable(self) -> Separable:
        """Exact in the held QP: the variable is the approach angle's own increment."""
        return Separable(beta_weight=self.weight, beta_ref=self.beta_opt)
