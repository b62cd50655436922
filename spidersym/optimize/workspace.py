"""A persistent OSQP workspace for repeated solves of same-shaped QPs (the per-tick case of a gait).

``qpsolvers`` sets OSQP up anew for every QP (~3 ms here). A :class:`QPWorkspace` keeps one OSQP
object per problem shape and updates its numbers in place, warm-started from the previous solution
(~0.2 ms). It takes the very ``qpsolvers.Problem`` that :func:`~spidersym.optimize.build_qp` builds,
written in OSQP's form ``l <= [A; G; I] x <= u`` with every entry kept in the sparsity pattern, so
that the pattern never changes between updates.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import qpsolvers
from scipy import sparse

__all__ = ["QPWorkspace"]


def _dense(M) -> np.ndarray:
    return M.toarray() if sparse.issparse(M) else np.asarray(M, dtype=np.float64)


class QPWorkspace:
    """Keeps OSQP set up between solves of QPs of one shape and sparsity.

    The sparsity pattern is that of the first problem (upper triangle of ``P``; ``[A; G; I]``); a later
    problem with an entry outside it is set up anew on the union of both patterns, so the pattern
    settles after a solve or two and every further solve is an in-place update.

    Args:
        eps: OSQP's absolute and relative tolerances.
        max_iter: OSQP's iteration limit.
    """

    def __init__(self, eps: float = 1e-9, max_iter: int = 10000):
        self.eps = eps
        self.max_iter = max_iter
        self._solver = None
        self._key: tuple | None = None
        self._P_idx = self._A_idx = None
        self._P_mask = self._A_mask = None
        self._x = None
        self._y = None
        self.setups = 0
        self.solves = 0

    def solve(self, problem: qpsolvers.Problem) -> qpsolvers.Solution:
        """Solve ``problem``; the result is a ``qpsolvers.Solution`` (``found``, ``x``)."""
        import osqp

        P = _dense(problem.P)
        n = P.shape[0]
        blocks, lows, highs = [], [], []
        if problem.A is not None:
            blocks.append(_dense(problem.A))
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
        key = (n, A_full.shape[0], 0 if problem.A is None else problem.A.shape[0])
        P_nz, A_nz = (P != 0) & _upper_mask(n), A_full != 0
        fits = (
            self._solver is not None
            and key == self._key
            and not np.any(P_nz & ~self._P_mask)
            and not np.any(A_nz & ~self._A_mask)
        )
        if not fits:
            if key == self._key and self._P_mask is not None:
                P_nz |= self._P_mask
                A_nz |= self._A_mask
            P_nz |= np.eye(n, dtype=bool)  # keep the diagonal: the regularised KKT needs it
            self._P_mask, self._A_mask = P_nz, A_nz
            self._P_idx = np.nonzero(P_nz.T)[::-1]  # column-major (CSC) order
            self._A_idx = np.nonzero(A_nz.T)[::-1]
            Pp = sparse.csc_matrix((P[self._P_idx], self._P_idx), shape=P.shape)
            Ap = sparse.csc_matrix((A_full[self._A_idx], self._A_idx), shape=A_full.shape)
            self._solver = osqp.OSQP()
            self._solver.setup(
                Pp, problem.q, Ap, lo, hi, verbose=False, eps_abs=self.eps, eps_rel=self.eps, polish=True,
                max_iter=self.max_iter, warm_starting=True,
            )
            self._key = key
            self._x = self._y = None
            self.setups += 1
        else:
            self._solver.update(Px=P[self._P_idx], Ax=A_full[self._A_idx], q=problem.q, l=lo, u=hi)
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


@cache
def _upper_mask(n: int) -> np.ndarray:
    mask = np.triu(np.ones((n, n), dtype=bool))
    mask.setflags(write=False)
    return mask
