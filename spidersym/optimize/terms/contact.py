"""The stance feet stay on their contact points (the full QP's equality rows; implicit in the held QP)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import Constraint, Limit

__all__ = ["ContactConstraint"]


@dataclass(frozen=True)
class ContactConstraint(Limit):
    """``foot_k + J_k x = p_k`` for every stance leg, linearised (the exact step then puts the feet back exactly)."""

    def constraint(self, lin) -> Constraint | None:
        """See :class:`~spidersym.optimize.terms.base.Limit`."""
        st = lin.problem.stance
        if not len(st):
            return None
        rows = lin.J[st.legs].reshape(-1, 10)
        A = lin.expand(rows, np.repeat(st.legs, 3))
        return Constraint(A=A, b=(st.points - lin.foot[st.legs]).reshape(-1))
