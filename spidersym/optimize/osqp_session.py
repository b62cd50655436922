"""OSQP kept set up between solves of same-shaped full QPs, through OSQP's public API.

``qpsolvers`` sets OSQP up anew for every QP. A :class:`QPWorkspace` takes the very ``qpsolvers.Problem`` that
:func:`~spidersym.optimize.qp.build_qp` builds, writes it in OSQP's form ``l <= [A; G; I] x <= u`` with every
entry kept in one sparsity pattern, and updates OSQP in place (``OSQP.update``), warm-started from its last
solution. The pattern is the first problem's; a later problem with an entry outside it is set up anew on the
union of both, so it settles after a solve or two.
"""

from __future__ import annotations

from functools import cache
from typing import TYPE_CHECKING

import numpy as np

from ..errors import SolverError

if TYPE_CHECKING:
    import osqp
    import qpsolvers

__all__ = ["QPWorkspace", "osqp_infinity"]


@cache
def osqp_infinity() -> float:
    """OSQP's infinity: bounds beyond it are no bounds (OSQP is imported on first use)."""
    import osqp

    return float(osqp.constant("OSQP_INFTY"))


def _solved() -> tuple:
    import osqp

    return (osqp.SolverStatus.OSQP_SOLVED, osqp.SolverStatus.OSQP_SOLVED_INACCURATE)


def _dense(M) -> np.ndarray:
    return M.toarray() if hasattr(M, "toarray") else np.asarray(M, dtype=np.float64)


@cache
def _upper(n: int) -> np.ndarray:
    mask = np.triu(np.ones((n, n), dtype=bool))
    mask.setflags(write=False)
    return mask


class QPWorkspace:
    """OSQP set up once for QPs of one shape and sparsity (see the module docstring).

    Args:
        eps: OSQP's absolute and relative tolerances.
        max_iter: OSQP's iteration limit.
    """

    def __init__(self, eps: float = 1e-9, max_iter: int = 10000):
        self.eps = eps
        self.max_iter = max_iter
        self._solver: osqp.OSQP | None = None
        self._key: tuple | None = None
        self._P_mask = self._A_mask = None
        self._P_idx = self._A_idx = None
        #: How many times OSQP was set up, and how many QPs it solved.
        self.setups = 0
        self.solves = 0

    def solve(self, problem: qpsolvers.Problem) -> np.ndarray | None:
        """The solution ``x`` of ``problem``, or ``None`` where OSQP finds none."""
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
        A = np.vstack(blocks)
        inf = osqp_infinity()
        lo = np.clip(np.concatenate(lows), -inf, inf)
        hi = np.clip(np.concatenate(highs), -inf, inf)
        key = (n, A.shape[0])
        P_nz, A_nz = (P != 0) & _upper(n), A != 0
        fits = self._solver is not None and key == self._key and not (P_nz & ~self._P_mask).any() and not (A_nz & ~self._A_mask).any()
        if fits:
            self._solver.update(q=problem.q, l=lo, u=hi, Px=P[self._P_idx], Ax=A[self._A_idx])
        else:
            self._setup(P, problem.q, A, lo, hi, P_nz, A_nz, key)
        result = self._solver.solve(raise_error=False)
        self.solves += 1
        if result.info.status_val not in _solved() or result.x is None or not np.isfinite(result.x).all():
            return None
        return np.array(result.x)

    def _setup(self, P, q, A, lo, hi, P_nz, A_nz, key) -> None:
        import osqp
        from scipy import sparse

        if key == self._key and self._P_mask is not None:
            P_nz, A_nz = P_nz | self._P_mask, A_nz | self._A_mask
        P_nz = P_nz | np.eye(len(q), dtype=bool)  # keep the diagonal: the regularised KKT system needs it
        self._P_mask, self._A_mask = P_nz, A_nz
        self._P_idx = np.nonzero(P_nz.T)[::-1]  # column-major (CSC) order
        self._A_idx = np.nonzero(A_nz.T)[::-1]
        Pp = sparse.csc_matrix((P[self._P_idx], self._P_idx), shape=P.shape)
        Ap = sparse.csc_matrix((A[self._A_idx], self._A_idx), shape=A.shape)
        solver = osqp.OSQP()
        try:
            solver.setup(Pp, q, Ap, lo, hi, verbose=False, warm_starting=True, polishing=True, eps_abs=self.eps,
                         eps_rel=self.eps, max_iter=self.max_iter)
        except (ValueError, osqp.OSQPException) as exc:
            raise SolverError(f"OSQP could not be set up: {exc}") from exc
        self._solver, self._key = solver, key
        self.setups += 1
