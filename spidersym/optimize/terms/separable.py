"""The separable held QP's vocabulary: what a built-in term or limit adds to it, as a few numbers.

The held QP's variable is ``delta_k``, the increment of stance leg k's approach angle ``beta_k`` along its
self-motion tangent ``t_k`` (``dq_k = t_k delta_k``; see :mod:`~spidersym.optimize.held`). Every built-in piece of
it is one of these, per stance leg and independent of the others:

- ``beta_weight (beta_k + delta_k - beta_ref)^2`` [1/rad^2, rad]: the approach angle towards an optimum;
- ``joint_weight |t_k delta_k|^2`` [1/rad^2]: a joint-step regulariser;
- ``|t_kj delta_k| <= joint_step * trust`` [rad]: the trust region of the joints;
- ``lower_j + margin <= q_kj + t_kj delta_k <= upper_j - margin`` [rad]: the joint limits (linearised);
- ``window_low <= beta_k + delta_k <= window_high`` [rad]: the approach window (the exact steps clip into it).

A piece states its numbers (:meth:`~spidersym.optimize.terms.Term.held_separable`); a problem whose held pieces
all do has them combined once (:func:`combine`) and its held QP evaluated in one go: here in NumPy
(:meth:`Separable.objective`, :meth:`Separable.box`), or with the whole held solve in the compiled backend (``spidersym_held_solve``, the twin
of :func:`~spidersym.optimize.start.at_target` and :func:`~spidersym.optimize.held.solve_held`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from ..linearization import HeldState

__all__ = ["Separable", "combine"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Separable:
    """One piece, or the sum of several, of the separable held QP (see the module docstring).

    Attributes:
        beta_weight: [1/rad^2] (0: no approach-angle term).
        beta_ref: the angle aimed at [rad].
        joint_weight: [1/rad^2] (0: no step regulariser).
        joint_step: the trust region's full joint step [rad] (inf: none).
        joint_margin: the joint limits' margin [rad] (``None``: the joint limits bound nothing).
        window_low, window_high: the admissible approach angles [rad] (``-inf``/``inf``: none).
    """

    beta_weight: float = 0.0
    beta_ref: float = 0.0
    joint_weight: float = 0.0
    joint_step: float = math.inf
    joint_margin: float | None = None
    window_low: float = -math.inf
    window_high: float = math.inf

    def objective(self, state: HeldState) -> tuple[Array, Array]:
        """``(H (g,), c (g,))`` of ``1/2 delta^T diag(H) delta + c^T delta``."""
        t = state.tangent
        H = (2.0 * self.joint_weight) * (t * t).sum(axis=1) + 2.0 * self.beta_weight
        return H, (state.beta - self.beta_ref) * (2.0 * self.beta_weight)

    def box(self, state: HeldState) -> tuple[Array, Array]:
        """``(lb, ub)`` of ``delta`` (each ``(g,)``; ``lb <= 0 <= ub``, so an iterate a hair outside keeps 0 feasible)."""
        lb = np.minimum(self.window_low - state.beta, 0.0)
        ub = np.maximum(self.window_high - state.beta, 0.0)
        if self.joint_step < math.inf:
            d = (self.joint_step * state.trust) / np.maximum.reduce(np.abs(state.tangent), 1)  # (tangents are not 0)
            lb, ub = np.maximum(lb, -d), np.minimum(ub, d)
        if self.joint_margin is not None:
            room = state.room(self.joint_margin)
            lb, ub = np.maximum(lb, room[:, 0]), np.minimum(ub, room[:, 1])
        return lb, ub

    def admissible(self, beta: Array) -> Array:
        """Approach angles clipped into the window [rad]."""
        if self.window_low == -math.inf and self.window_high == math.inf:
            return beta
        return np.minimum(np.maximum(beta, self.window_low), self.window_high)

    def packed(self) -> tuple[float, ...]:
        """The seven numbers of the C API's ``held`` argument, in its order (no joint limits: a margin of -1)."""
        margin = -1.0 if self.joint_margin is None else self.joint_margin
        return (self.beta_weight, self.beta_ref, self.joint_weight, self.joint_step, margin, self.window_low,
                self.window_high)


def combine(pieces: Iterable[Separable]) -> Separable:
    """The sum of the pieces: the quadratics added (the approach angles' optimum their weighted mean), the bounds
    intersected (the largest joint margin, the narrowest window, the smallest trust region)."""
    pieces = tuple(pieces)
    aims = [p for p in pieces if p.beta_weight > 0]
    weight = math.fsum(p.beta_weight for p in aims)
    ref = aims[0].beta_ref if len(aims) == 1 else (math.fsum(p.beta_weight * p.beta_ref for p in aims) / weight if aims else 0.0)
    margins = [p.joint_margin for p in pieces if p.joint_margin is not None]
    return Separable(
        beta_weight=weight,
        beta_ref=ref,
        joint_weight=math.fsum(p.joint_weight for p in pieces),
        joint_step=min((p.joint_step for p in pieces), default=math.inf),
        joint_margin=max(margins) if margins else None,
        window_low=max((p.window_low for p in pieces), default=-math.inf),
        window_high=min((p.window_high for p in pieces), default=math.inf),
    )
