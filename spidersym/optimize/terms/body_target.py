"""The body target: the pose the body is asked to reach, as an objective or as hard components."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..._validate import vector
from ...errors import ValidationError
from .base import Constraint, Limit, Objective, Term, check_fields

__all__ = ["BodyTarget", "HardTarget", "COMPONENTS"]

#: Names of the body's tangent-space components: translation (m), world rotation vector (rad).
COMPONENTS = ("x", "y", "z", "rx", "ry", "rz")


@dataclass(frozen=True)
class BodyTarget(Term):
    """``sum_i w_i (xi_i - e_i)^2``: the body's step towards the target (``e`` the tangent increment from the
    body to the target). Not secondary: the other terms give way to it while the target has priority.

    Attributes:
        weights: per component (x, y, z [1/m^2], rx, ry, rz [1/rad^2]).
        weight: a factor on all of them.
    """

    weights: tuple[float, ...] = (1e4, 1e4, 1e4, 1e2, 1e2, 1e2)
    weight: float = 1.0
    held = True  # (nothing to add with the body held)
    secondary = False
    target = True

    def __post_init__(self) -> None:
        w = vector(self.weights, "BodyTarget.weights", 6)
        if np.any(w < 0):
            raise ValidationError(f"BodyTarget.weights must be >= 0, got {w.tolist()}")
        object.__setattr__(self, "weights", tuple(w.tolist()))
        check_fields(self, "weight")

    def objective(self, lin) -> Objective:
        """See :class:`~spidersym.optimize.terms.base.Term`."""
        n = lin.n_vars
        w = self.weight * np.asarray(self.weights)
        H = np.zeros((n, n))
        H[:6, :6] = 2 * np.diag(w) + 2e-9 * np.eye(6)  # (strictly convex in xi even with a zero weight)
        c = np.zeros(n)
        c[:6] = -2 * w * lin.error
        return Objective(H, c)


@dataclass(frozen=True)
class HardTarget(Limit):
    """Target components held exactly: ``xi_i = e_i`` for ``i`` in ``components`` (names of :data:`COMPONENTS`)."""

    components: tuple[str, ...] = COMPONENTS

    def __post_init__(self) -> None:
        names = (self.components,) if isinstance(self.components, str) else tuple(self.components)
        for name in names:
            if name not in COMPONENTS:
                raise ValidationError(f"unknown hard component {name!r}; valid are {', '.join(COMPONENTS)}")
        object.__setattr__(self, "components", names)

    @property
    def mask(self) -> np.ndarray:
        """Boolean mask over :data:`COMPONENTS`."""
        return np.array([c in self.components for c in COMPONENTS])

    def constraint(self, lin) -> Constraint | None:
        """See :class:`~spidersym.optimize.terms.base.Limit`."""
        mask = self.mask
        if not mask.any():
            return None
        A = np.zeros((int(mask.sum()), lin.n_vars))
        A[np.arange(int(mask.sum())), np.flatnonzero(mask)] = 1.0
        return Constraint(A=A, b=lin.error[mask])
