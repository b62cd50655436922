"""A small regulariser of every joint step (it makes the full QP strictly convex in the joints)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import Objective, Term, check_fields
from .separable import Separable

__all__ = ["StepRegularizer"]


@dataclass(frozen=True)
class StepRegularizer(Term):
    """``w |dq|^2`` over every leg's joint increments (held QP: ``w |g_k delta_k|^2``, g_k the leg's tangent).

    Attributes:
        weight: [1/rad^2].
    """

    weight: float = 1e-3

    def __post_init__(self) -> None:
        check_fields(self, "weight")

    def objective(self, lin) -> Objective:
        """See :class:`~spidersym.optimize.terms.base.Term`."""
        n = lin.n_vars
        H = np.zeros(n)
        H[6:] = 2 * self.weight
        return Objective(H, np.zeros(n))

    def held_separable(self) -> Separable:
        """See :class:`~spidersym.optimize.terms.base.Term`."""
        return Separable(joint_weight=self.weight)
