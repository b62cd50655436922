"""The adhesion window of the stance approach angle (25–35° by default), held exactly (a gait's body solver holds its
own: :attr:`spidersym.gait.GaitParams.window`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..._validate import scalar
from ...defaults import WINDOW
from ...errors import ValidationError
from .base import Constraint, Limit, check_fields
from .separable import Separable

__all__ = ["ApproachWindow"]


@dataclass(frozen=True)
class ApproachWindow(Limit):
    """``low <= beta_k <= high`` for every stance leg (linearised rows in the full QP, bounds in the held one); the
    exact steps put the legs at angles clipped ``eps`` inside it, so every iterate is inside.

    Attributes:
        low, high: the window [rad], ``-pi/2 < low < high < pi/2``.
        eps: the clip's distance inside the window [rad].
    """

    low: float = WINDOW[0]
    high: float = WINDOW[1]
    eps: float = 1e-12

    def __post_init__(self) -> None:
        lo = scalar(self.low, "ApproachWindow.low")
        hi = scalar(self.high, "ApproachWindow.high")
        if not -math.pi / 2 < lo < hi < math.pi / 2:
            raise ValidationError(f"the approach window must satisfy -pi/2 < low < high < pi/2 rad, got ({lo}, {hi})")
        object.__setattr__(self, "low", lo)
        object.__setattr__(self, "high", hi)
        check_fields(self, "eps")

    def constraint(self, lin) -> Constraint | None:
        """See :class:`~spidersym.optimize.terms.base.Limit`."""
        if not len(lin.beta):
            return None
        G = lin.expand(lin.dbeta, lin.problem.stance.legs)
        return Constraint(G=np.vstack([G, -G]), h=np.concatenate([self.high - lin.beta, lin.beta - self.low]))

    def held_separable(self) -> Separable:
        """See :class:`~spidersym.optimize.terms.base.Limit`: the window ``eps`` inside (an iterate a hair outside
        keeps 0 feasible; the exact steps clip into it)."""
        return Separable(window_low=self.low + self.eps, window_high=self.high - self.eps)
