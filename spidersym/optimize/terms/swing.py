"""The swing legs: towards their posture, or their feet towards targets."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import Objective, Term, check_fields

__all__ = ["SwingPosture", "SwingTarget"]


@dataclass(frozen=True)
class SwingPosture(Term):
    """``w |q_k + dq_k - posture_k|^2`` for every swing leg without a foot target (the problem's swing posture).
    With the body held, the swing legs simply take their posture (clipped into the limits).

    Attributes:
        weight: [1/rad^2].
    """

    weight: float = 1.0

    def __post_init__(self) -> None:
        check_fields(self, "weight")

    def objective(self, lin) -> Objective | None:
        """See :class:`~spidersym.optimize.terms.base.Term`."""
        problem = lin.problem
        legs = [k for k in problem.swing if k not in problem.swing_targets]
        if not legs:
            return None
        n = lin.n_vars
        H, c = np.zeros(n), np.zeros(n)
        for k in legs:
            cols = slice(6 + 4 * k, 10 + 4 * k)
            H[cols] = 2 * self.weight
            c[cols] = 2 * self.weight * (lin.Q[k] - problem.swing_posture[k])
        return Objective(H, c)


@dataclass(frozen=True)
class SwingTarget(Term):
    """``w |foot_k - target_k|^2`` for every swing leg with a foot target (the problem's swing targets, world [m]).
    Its held form adds nothing: the held QP has no swing variables, so a problem with swing targets takes the full QP.

    Attributes:
        weight: [1/m^2].
    """

    weight: float = 1e3

    def __post_init__(self) -> None:
        check_fields(self, "weight")

    def objective(self, lin) -> Objective | None:
        """See :class:`~spidersym.optimize.terms.base.Term`."""
        targets = lin.problem.swing_targets
        if not targets:
            return None
        n = lin.n_vars
        H, c = np.zeros((n, n)), np.zeros(n)
        for k, p in targets.items():
            Jf = lin.expand(lin.J[k], np.full(3, k))
            r = lin.foot[k] - p
            H += 2 * self.weight * Jf.T @ Jf
            c += 2 * self.weight * Jf.T @ r
        return Objective(H, c)
