"""The trust region of one step (scaled down by the SQP where an exact step is refused)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import Box, Limit, check_fields
from .separable import Separable

__all__ = ["TrustRegion"]


@dataclass(frozen=True)
class TrustRegion(Limit):
    """Bounds on one step, times the iteration's trust scale: body translation [m], rotation [rad], joints [rad]
    (held QP: no stance joint moves more than ``joints`` along its tangent). Hard target components are unbounded.

    Attributes:
        translation, rotation, joints: the full sizes.
    """

    translation: float = 0.02
    rotation: float = 0.1
    joints: float = 0.3

    def __post_init__(self) -> None:
        check_fields(self, "translation", "rotation", "joints", positive=True)

    def constraint(self, lin) -> Box:
        """See :class:`~spidersym.optimize.terms.base.Limit`."""
        s = lin.trust
        box = np.concatenate([np.full(3, self.translation * s), np.full(3, self.rotation * s), np.full(lin.n_vars - 6, self.joints * s)])
        box[:6][lin.problem.hard] = np.inf
        return Box(-box, box)

    def held_separable(self) -> Separable:
        """See :class:`~spidersym.optimize.terms.base.Limit`."""
        return Separable(joint_step=self.joints)
