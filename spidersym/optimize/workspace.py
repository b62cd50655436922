"""A persistent OSQP workspace for repeated solves of same-shaped QPs (the per-tick case of a gait).

``qpsolvers`` sets OSQP up anew for every QP (~3 ms here). A :class:`QPWorkspace` keeps one OSQP
object per problem shape and updates its numbers in place, warm-started from the previous solution
(~0.2 ms). It takes the very ``qpsolvers.Problem`` that :func:`~spidersym.optimize.build_qp` builds,
written in OSQP's form ``l <= [A; G; I] x <= u`` with every entry kept in the sparsity pattern, so
that the pattern never changes between updates.
"""

from __future__ import annotations

import numpy as np
import qpsolvers
from scipy import sparse

__all__ = ["QPWorkspace"]


def _dense(M) -> np.ndarray:
    return M.toarray() if sparse.issparse(M) else np.asarray(M, dtype=np.float64)


class QPWorkspace:
    """Keeps OSQP set up between solves of QPs of one shape.

    Args:
        eps: OSQP's absolute and relative tolerances.
        max_iter: OSQP's iteration limit.
    """

    def __init__(self, eps: float = 1e-9, max_iter: int = 10000):
        self.eps = eps
        self.max_iter = max_iter
        self._solver = None
        self._shape: tuple[int, int, int] | None = None
        self._x = None
        self._y = None
        self.setups = 0
        self.solves = 0

    def _pattern(self, n: int, m: int):
        iu = np.triu_indices(n)
        P = sparse.csc_matrix((np.ones(len(iu[0])), iu), shape=(n, n))
        A = sparse.csc_matrix(np.ones((m, n)))
        return P, A

    def solve(self, problem: qpsolvers.Problem) -> qpsolvers.Solution:
        """Solve ``problem``; the result is a ``qpsolvers.Solution`` (``found``, ``x``)."""
        import osqp

        P = _dense(problem.P)
        n = P.shape[0]
        blocks, lows, highs = [], [], []
        if problem.A is not None:
            A = _dense(problem.A)
            blocks.append(A)
            lows.append(problem.b)
            highs.append(problem.b)
        if problem.G is not None:
            G = _dense(problem.G)
            blocks.append(G)
            lows.append(np.full(G.shape[0], -np.inf))
            highs.append(problem.h)
        blocks.append(np.eye(n))
        lows.append(problem.lb if problem.lb is not None else np.full(n, -np.inf))
        highs.append(problem.ub if problem.ub is not None else np.full(n, np.inf))
        A_full = np.vstack(blocks)
        lo, hi = np.concatenate(lows), np.concatenate(highs)
        m = A_full.shape[0]
        shape = (n, m, 0 if problem.A is None else problem.A.shape[0])
        # the data arrays in the order of the fixed (full) CSC patterns
        Px = _upper_data(P)
        Ax = A_full.flatten(order="F")
        if self._solver is None or shape != self._shape:
            Pp, Ap = self._pattern(n, m)
            Pp.data = Px.copy()
            Ap.data = Ax.copy()
            self._solver = osqp.OSQP()
            self._solver.setup(
                Pp, problem.q, Ap, lo, hi, verbose=False, eps_abs=self.eps, eps_rel=self.eps, polish=True,
                max_iter=self.max_iter, warm_starting=True,
            )
            self._shape = shape
            self._x = self._y = None
            self.setups += 1
        else:
            self._solver.update(Px=Px, Ax=Ax, q=problem.q, l=lo, u=hi)
        if self._x is not None:
            self._solver.warm_start(x=self._x, y=self._y)
        result = self._solver.solve()
        self.solves += 1
        sol = qpsolvers.Solution(problem)
        status = str(getattr(result.info, "status", ""))
        sol.found = status in ("solved", "solved inaccurate") and result.x is not None and np.all(np.isfinite(result.x))
        sol.x = result.x if sol.found else None
        if sol.found:
            self._x, self._y = result.x, result.y
        return sol


def _upper_data(P: np.ndarray) -> np.ndarray:
    """Entries of the upper triangle of ``P`` in CSC order (column by column, rows 0..j)."""
    n = P.shape[0]
    return np.concatenate([P[: j + 1, j] for j in range(n)])
