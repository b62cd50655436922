"""A persistent OSQP workspace for repeated solves of same-shaped QPs (the per-tick case of a gait).

``qpsolvers`` sets OSQP up anew for every QP (~1 ms here). A :class:`QPWorkspace` keeps OSQP set up
and updates its numbers in place, warm-started from the previous solution: for the full QP
(:meth:`QPWorkspace.solve`) it takes the very ``qpsolvers.Problem`` that
:func:`~spidersym.optimize.build_qp` builds, written in OSQP's form ``l <= [A; G; I] x <= u`` with every
entry kept in the sparsity pattern, so that the pattern never changes between updates; for the
held-pose QP it keeps one :class:`FixedQP` per stance size (:meth:`QPWorkspace.fixed`).
"""

from __future__ import annotations

from functools import cache

import numpy as np
import qpsolvers
from scipy import sparse

__all__ = ["QPWorkspace", "FixedQP"]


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
        self._osqp: _OSQP | None = None
        self._key: tuple | None = None
        self._P_idx = self._A_idx = None
        self._P_mask = self._A_mask = None
        self.setups = 0
        self.solves = 0
        self._fixed: dict[tuple, FixedQP] = {}

    def solve(self, problem: qpsolvers.Problem) -> qpsolvers.Solution:
        """Solve ``problem``; the result is a ``qpsolvers.Solution`` (``found``, ``x``)."""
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
        # OSQP's infinity: the compiled solver takes the bounds as they are
        lo = np.maximum(np.concatenate(lows), -OSQP_INFTY)
        hi = np.minimum(np.concatenate(highs), OSQP_INFTY)
        key = (n, A_full.shape[0], 0 if problem.A is None else problem.A.shape[0])
        P_nz, A_nz = (P != 0) & _upper_mask(n), A_full != 0
        fits = (
            self._osqp is not None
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
            self._osqp = _OSQP(Pp, problem.q, Ap, lo, hi, eps_abs=self.eps, eps_rel=self.eps, polishing=True, max_iter=self.max_iter)
            self._key = key
            self.setups += 1
        else:
            self._osqp.update_matrices(P[self._P_idx], A_full[self._A_idx])
            self._osqp.update_vectors(problem.q, lo, hi)
        x = self._osqp.solve()
        self.solves += 1
        sol = qpsolvers.Solution(problem)
        sol.found = x is not None
        sol.x = x
        return sol

    def fixed(self, key: tuple) -> FixedQP:
        """The :class:`FixedQP` kept under ``key`` (created on first use with this workspace's settings)."""
        qp = self._fixed.get(key)
        if qp is None:
            qp = self._fixed[key] = FixedQP(self.eps, self.max_iter, self)
        return qp


class FixedQP:
    """One OSQP problem kept set up, ``A`` of a fixed CSC pattern.

    The problem: ``min 1/2 x^T diag(p) x + q^T x`` s.t. ``lower <= A x <= upper`` (finite bounds); the
    held-pose QP of :mod:`spidersym.optimize.redundancy`. Set up on the first :meth:`solve`, updated in
    place after (the matrices only where they changed), warm-started from the previous solution.
    """

    def __init__(self, eps: float, max_iter: int, owner: QPWorkspace | None = None):
        self.eps = eps
        self.max_iter = max_iter
        self._owner = owner
        self._osqp: _OSQP | None = None
        self._p = self._A = None

    def solve(self, p, q, A_data, lower, upper, pattern: tuple) -> np.ndarray | None:
        """``x``, or ``None`` where OSQP finds no solution; ``pattern = (indices, indptr, shape)`` of ``A``
        (used at set-up), ``A_data`` its values in that order."""
        if self._osqp is None:
            indices, indptr, shape = pattern
            # no polishing: a separable QP is solved to eps by ADMM itself (and OSQP would print that
            # polishing is not needed); termination checked often: these QPs take a few iterations
            self._osqp = _OSQP(
                sparse.diags(p, format="csc"), q, sparse.csc_matrix((A_data, indices, indptr), shape=shape), lower, upper,
                eps_abs=self.eps, eps_rel=self.eps, polishing=False, max_iter=self.max_iter, check_termination=5,
            )
            self._p, self._A = _frozen(p), _frozen(A_data)
            if self._owner is not None:
                self._owner.setups += 1
        else:
            # the matrices only where they changed (a matrix update refactors the KKT system); the same
            # read-only array as before is unchanged without a look
            new_p = not (p is self._p or np.array_equal(p, self._p))
            new_A = not (A_data is self._A or np.array_equal(A_data, self._A))
            if new_p or new_A:
                self._osqp.update_matrices(p if new_p else None, A_data if new_A else None)
                self._p, self._A = _frozen(p), _frozen(A_data)
            self._osqp.update_vectors(q, lower, upper)
        x = self._osqp.solve()
        if self._owner is not None:
            self._owner.solves += 1
        return x


def _frozen(a) -> np.ndarray:
    """``a`` itself when it is a read-only array (it cannot change), else a read-only copy."""
    if isinstance(a, np.ndarray) and not a.flags.writeable:
        return a
    out = np.array(a, dtype=np.float64)
    out.setflags(write=False)
    return out


#: OSQP's infinity (``OSQP.constant("OSQP_INFTY")``): bounds beyond it are no bounds.
OSQP_INFTY = 1e30


class _OSQP:
    """One OSQP problem kept set up and warm-started from its own last solution.

    Updates and solves go to OSQP's compiled solver object (``OSQP._solver``) where the wrapper exposes
    it: for a QP this small the wrapper's per-call work (bound clipping, an info namespace) costs several
    times the solve. Elsewhere they go through the public wrapper.
    """

    _NEEDED = ("update_data_vec", "update_data_mat", "solve", "warm_start", "solution", "info")

    def __init__(self, P, q, A, lower, upper, **settings):
        import osqp

        self.solver = osqp.OSQP()
        self.solver.setup(P, q, A, lower, upper, verbose=False, warm_starting=True, **settings)
        ext = getattr(self.solver, "_solver", None)
        self.ext = ext if ext is not None and all(hasattr(ext, a) for a in self._NEEDED) else None
        self._ok = {int(osqp.SolverStatus.OSQP_SOLVED), int(osqp.SolverStatus.OSQP_SOLVED_INACCURATE)}
        self._x = self._y = None

    def update_vectors(self, q, lower, upper) -> None:
        """New ``q``, ``l``, ``u``."""
        if self.ext is not None:
            self.ext.update_data_vec(q=q, l=lower, u=upper)
        else:
            self.solver.update(q=q, l=lower, u=upper)

    def update_matrices(self, Px, Ax) -> None:
        """New values of ``P`` and/or ``A`` (``None``: unchanged)."""
        if self.ext is not None:
            self.ext.update_data_mat(P_x=Px, P_i=None, A_x=Ax, A_i=None)
        else:
            self.solver.update(**{k: v for k, v in (("Px", Px), ("Ax", Ax)) if v is not None})

    def solve(self) -> np.ndarray | None:
        """The solution ``x`` (finite), or ``None``; the next solve starts from it."""
        if self._x is not None:
            if self.ext is not None:
                self.ext.warm_start(self._x, self._y)
            else:
                self.solver.warm_start(x=self._x, y=self._y)
        if self.ext is not None:
            self.ext.solve()
            solved = int(self.ext.info.status_val) in self._ok
            x, y = (np.array(self.ext.solution.x), np.array(self.ext.solution.y)) if solved else (None, None)
        else:
            result = self.solver.solve(raise_error=False)
            solved = str(getattr(result.info, "status", "")) in ("solved", "solved inaccurate") and result.x is not None
            x, y = (np.array(result.x), np.array(result.y)) if solved else (None, None)
        if x is None or not np.isfinite(x).all():
            self._x = self._y = None
            return None
        self._x, self._y = x, y
        return x


@cache
def _upper_mask(n: int) -> np.ndarray:
    mask = np.triu(np.ones((n, n), dtype=bool))
    mask.setflags(write=False)
    return mask
