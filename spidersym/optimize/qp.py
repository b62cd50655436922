"""The QPs as the sums of their terms, built apart from their solve (as pink does), and solved by what they are.

:func:`build_qp` sums every term's piece of the full QP into a ``qpsolvers.Problem`` (inspect it, or hand it to
any qpsolvers backend); :func:`build_held_qp` sums the held QP, which with the default terms is separable (a
diagonal Hessian and bounds only) and :func:`solve_held_qp` then solves exactly in closed form,
``clip(-c / p, lb, ub)``; a coupled held QP (a term with a full Hessian) goes to a QP solver.
"""

from __future__ import annotations

import math
import warnings
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..errors import SolverError
from .terms import Box, Constraint, Objective

if TYPE_CHECKING:
    import qpsolvers

    from .linearization import HeldState, Linearization
    from .problem import BodyPoseProblem

__all__ = ["build_qp", "HeldQP", "build_held_qp", "check_solver", "solve_held_qp", "solve_qp"]

Array = NDArray[np.float64]


def _add(P: Array, c: Array, obj: Objective) -> None:
    if obj.H.ndim == 1:
        P[np.diag_indices(len(c))] += obj.H
    else:
        P += obj.H
    c += obj.c


def build_qp(problem: BodyPoseProblem, lin: Linearization, *, sparse_matrices: bool = True) -> qpsolvers.Problem:
    """The full QP at the linearisation ``lin``: ``min 1/2 x^T P x + q^T x`` s.t. ``G x <= h``, ``A x = b``,
    ``lb <= x <= ub``, with ``x = (xi, dq)`` (see :mod:`spidersym.optimize.terms.base`).

    Args:
        problem: the problem (its terms and limits).
        lin: the kinematics at the iterate.
        sparse_matrices: CSC matrices (for OSQP and other sparse backends) or dense arrays.
    """
    n = lin.n_vars
    P, c = np.zeros((n, n)), np.zeros(n)
    for term in problem.terms:
        obj = term.objective(lin)
        if obj is not None:
            _add(P, c, obj)
    G, h, A, b = [], [], [], []
    lb, ub = np.full(n, -np.inf), np.full(n, np.inf)
    for limit in problem.limits:
        con = limit.constraint(lin)
        if isinstance(con, Box):
            lb, ub = np.maximum(lb, con.lb), np.minimum(ub, con.ub)
        elif isinstance(con, Constraint):
            if con.G is not None:
                G.append(con.G)
                h.append(con.h)
            if con.A is not None:
                A.append(con.A)
                b.append(con.b)
    import qpsolvers
    from scipy import sparse

    fmt = sparse.csc_matrix if sparse_matrices else np.asarray
    return qpsolvers.Problem(
        fmt(0.5 * (P + P.T)), c,
        fmt(np.vstack(G)) if G else None, np.concatenate(h) if h else None,
        fmt(np.vstack(A)) if A else None, np.concatenate(b) if b else None,
        lb, ub,
    )


def check_solver(solver: str) -> None:
    """Raise :class:`~spidersym.errors.SolverError` where ``solver`` is no installed qpsolvers backend (``"osqp"``
    is taken on trust until a QP needs it: a solve that needs none imports no QP library)."""
    if solver == "osqp":
        return
    import qpsolvers

    if solver not in qpsolvers.available_solvers:
        raise SolverError(f"QP solver {solver!r} is not available; installed: {', '.join(qpsolvers.available_solvers)}")


def solve_qp(qp: qpsolvers.Problem, solver: str, options: dict) -> Array | None:
    """``x`` of a full QP by a qpsolvers backend, ``None`` where it finds no (accurate) solution.

    Raises:
        SolverError: the backend failed (its error, re-raised as spidersym's, carrying the problem).
    """
    import qpsolvers

    try:
        with warnings.catch_warnings():  # an inaccurate solution is a None, handled by the caller
            warnings.simplefilter("ignore")
            sol = qpsolvers.solve_problem(qp, solver=solver, **options)
    except Exception as exc:  # noqa: BLE001 - any backend error becomes ours, with the problem
        raise SolverError(f"QP solver {solver} failed: {exc}", problem=qp) from exc
    if not sol.found or sol.x is None or not np.isfinite(sol.x).all():
        return None
    return sol.x


class HeldQP(NamedTuple):
    """The held QP ``min 1/2 d^T H d + c^T d``, ``lb <= d <= ub`` over the stance approach-angle increments;
    ``H`` is ``(g,)`` where it is diagonal (separable)."""

    H: Array
    c: Array
    lb: Array
    ub: Array

    @property
    def separable(self) -> bool:
        """A diagonal Hessian: solved exactly in closed form."""
        return self.H.ndim == 1


def build_held_qp(problem: BodyPoseProblem, state: HeldState) -> HeldQP:
    """The held QP of ``state`` (every term's and limit's held form, summed)."""
    sep = problem.separable
    if sep is not None:  # (the built-in pieces, combined once)
        return HeldQP(*sep.objective(state), *sep.box(state))
    g = len(state.beta)
    H = c = lb = ub = None
    terms, limits = problem.held_pieces
    for term in terms:
        obj = term.held_objective(state)
        if obj is None:
            continue
        if H is None:
            H, c = obj.H, obj.c
            continue
        if obj.H.ndim != H.ndim:  # a coupled term: the sum is coupled
            H = (np.diag(H) if H.ndim == 1 else H) + (np.diag(obj.H) if obj.H.ndim == 1 else obj.H)
        else:
            H = H + obj.H
        c = c + obj.c
    for limit in limits:
        box = limit.held_box(state)
        if box is None:
            continue
        if lb is None:
            lb, ub = box.lb, box.ub
        else:
            lb, ub = np.maximum(lb, box.lb), np.minimum(ub, box.ub)
    if H is None:
        H, c = np.zeros(g), np.zeros(g)
    if lb is None:
        lb, ub = np.full(g, -np.inf), np.full(g, np.inf)
    return HeldQP(H, c, lb, ub)


def solve_held_qp(qp: HeldQP, solver: str = "osqp", options: dict | None = None) -> Array | None:
    """The held QP's solution ``delta (g,)``: separable, exactly ``clip(-c / H, lb, ub)`` (a zero curvature goes to
    the bound ``c`` points away from, or stays at 0); coupled, by a qpsolvers backend. ``None`` where the QP is
    unbounded or the backend finds no solution."""
    if qp.separable:
        if qp.H.min() > 0:  # (the usual case)
            free = -qp.c / qp.H
        else:  # a zero curvature goes to a bound
            free = np.where(qp.c > 0, -np.inf, np.where(qp.c < 0, np.inf, 0.0))
            np.divide(-qp.c, qp.H, out=free, where=qp.H > 0)
        delta = np.minimum(np.maximum(free, qp.lb), qp.ub)
        return delta if math.isfinite(np.add.reduce(delta)) else None  # (a finite sum: finite entries)
    import qpsolvers

    problem = qpsolvers.Problem(0.5 * (qp.H + qp.H.T), qp.c, lb=qp.lb, ub=qp.ub)
    return solve_qp(problem, solver, options or {})
