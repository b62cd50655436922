"""Objective and limit terms, the way pink and mink compose a QP.

Each term builds its piece of one QP from one linearisation of the current stance: an objective term its
``1/2 x^T H x + c^T x``, a limit term its rows ``G x <= h`` / ``A x = b`` or its bounds ``lb <= x <= ub``. The QP
of an iteration is their sum (:mod:`spidersym.optimize.qp`); the solver loop never learns a term's name.

There are two QPs, so a term has two forms:

- the *full* QP over ``x = (xi, dq)``: the body's tangent increment ``xi = (v, w)`` [m, rad] (see
  :func:`spidersym.pose.retract`) and every leg's joint increments, ``x[6 + 4 k : 10 + 4 k]`` for leg k,
  linearised in a :class:`~spidersym.optimize.linearization.Linearization`;
- the *held* QP, the body held at its target: ``x = delta``, one increment of approach angle per stance leg
  along its self-motion (:class:`~spidersym.optimize.linearization.HeldState`). A term without a held form
  (``held = False``) makes the solver use the full QP. A piece of the separable kind every built-in one is states
  its numbers (:meth:`Term.held_separable`, :class:`~spidersym.optimize.terms.separable.Separable`) and gets its
  held form from them; a problem whose held pieces all do is solved by the backend's compiled held solve where it
  has one.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import replace
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from ..linearization import HeldState, Linearization
    from .separable import Separable

__all__ = ["Objective", "Constraint", "Box", "Term", "Limit", "check_fields"]

Array = NDArray[np.float64]


def check_fields(term: object, *names: str, positive: bool = False) -> None:
    """Each named field of ``term`` a finite float ``>= 0`` (``> 0`` with ``positive``), stored as a float.

    Raises:
        ValidationError: naming the term, the field, its value and the valid range.
    """
    from ..._validate import scalar
    from ...errors import ValidationError

    for name in names:
        value = scalar(getattr(term, name), f"{type(term).__name__}.{name}")
        if value < 0 or (positive and value == 0):
            raise ValidationError(f"{type(term).__name__}.{name} must be {'> 0' if positive else '>= 0'}, got {value!r}")
        object.__setattr__(term, name, value)


class Objective(NamedTuple):
    """``1/2 x^T H x + c^T x``; ``H`` is ``(n, n)``, or ``(n,)`` for a diagonal one."""

    H: Array
    c: Array


class Constraint(NamedTuple):
    """Rows ``G x <= h`` and/or ``A x = b`` (either pair may be ``None``)."""

    G: Array | None = None
    h: Array | None = None
    A: Array | None = None
    b: Array | None = None


class Box(NamedTuple):
    """Bounds ``lb <= x <= ub`` (infinite entries bound nothing)."""

    lb: Array
    ub: Array


class Term(ABC):
    """An objective term; subclasses are frozen dataclasses with a ``weight``.

    Attributes:
        held: whether the term has a held form (:meth:`held_objective`).
        secondary: whether the term gives way to the body target (scaled down while the target has priority,
            see :func:`~spidersym.optimize.solve_body_pose`); a term that is not competes with the target.
        target: whether the term is the body target itself.
    """

    held: bool = True
    secondary: bool = True
    target: bool = False
    weight: float

    @abstractmethod
    def objective(self, lin: Linearization) -> Objective | None:
        """This term's piece of the full QP (``None``: nothing to add at this iterate)."""

    def held_objective(self, state: HeldState) -> Objective | None:
        """This term's piece of the held QP (only where :attr:`held`); by default that of :meth:`held_separable`."""
        sep = self.held_separable()
        return None if sep is None else Objective(*sep.objective(state))

    def held_separable(self) -> Separable | None:
        """This term's held piece as numbers of the separable vocabulary, or ``None`` where it is not of that kind."""
        return None

    def scaled(self, factor: float) -> Term:
        """The same term with its weight multiplied by ``factor``."""
        return replace(self, weight=self.weight * factor)


class Limit(ABC):
    """A limit term (hard constraints of the QP).

    Attributes:
        held: whether the limit has a held form (:meth:`held_box`).
    """

    held: bool = True

    @abstractmethod
    def constraint(self, lin: Linearization) -> Constraint | Box | None:
        """This limit's rows or bounds in the full QP."""

    def held_box(self, state: HeldState) -> Box | None:
        """This limit's bounds on the held QP's increments (only where :attr:`held`); by default those of
        :meth:`held_separable`."""
        sep = self.held_separable()
        return None if sep is None else Box(*sep.box(state))

    def held_separable(self) -> Separable | None:
        """This limit's held piece as numbers of the separable vocabulary, or ``None`` where it is not of that kind."""
        return None

    def admissible_beta(self, beta: Array) -> Array:
        """Approach angles [rad] made admissible before an exact step puts the legs there (a window clips them);
        by default those of :meth:`held_separable` (unchanged without one)."""
        sep = self.held_separable()
        return beta if sep is None else sep.admissible(beta)

    def violation(self, problem, T: Array, Q: Array) -> str | None:
        """Why a solution ``(T, Q)`` breaks this limit where the QP cannot express it, or ``None`` (checked on the
        result: a violation makes it infeasible)."""
        return None
