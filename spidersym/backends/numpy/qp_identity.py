"""The NumPy twin of the C library's ``spidersym_qp_identity``: the same dual active-set method, step for step.

Minimise ``1/2 |x|^2 - d^T x`` subject to ``C[j] . x = b[j]`` for ``j < meq`` and ``>= b[j]`` for the rest (rows of
unit length), by Goldfarb and Idnani's dual method for the identity Hessian (see
``spidersym/codegen/templates/spidersym_qp.c``), then the least-norm correction of the equality rows.
:func:`qp_identity_warm` first tries a guessed active set (``spidersym_qp_identity_warm``).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["qp_identity", "qp_identity_warm"]

Array = NDArray[np.float64]
_TOL = 1e-11


def _givens(a: float, b: float) -> tuple[float, float]:
    h = math.hypot(a, b)
    return (1.0, 0.0) if h == 0.0 else (a / h, b / h)


def _rotate(J: Array, i: int, j: int, c: float, s: float) -> None:
    a, b = J[:, i].copy(), J[:, j].copy()
    J[:, i], J[:, j] = c * a + s * b, -s * a + c * b


def _drop(J: Array, R: Array, u: list, active: list, q: int, k: int) -> None:
    del active[k], u[k]
    R[:, k : q - 1] = R[:, k + 1 : q]
    for j in range(k, q - 1):
        c, s = _givens(R[j, j], R[j + 1, j])
        a, b = R[j, j : q - 1].copy(), R[j + 1, j : q - 1].copy()
        R[j, j : q - 1], R[j + 1, j : q - 1] = c * a + s * b, -s * a + c * b
        _rotate(J, j, j + 1, c, s)


def _add(J: Array, R: Array, dv: Array, q: int) -> None:
    """The row of ``dv = J^T n`` joins the ``q`` active ones (the C's ``add_active``; ``dv`` is changed)."""
    nv = len(dv)
    for i in range(nv - 1, q, -1):
        c, s = _givens(dv[i - 1], dv[i])
        dv[i - 1], dv[i] = c * dv[i - 1] + s * dv[i], 0.0
        _rotate(J, i - 1, i, c, s)
    R[:, q] = 0.0
    R[: q + 1, q] = dv[: q + 1]


def _solve(C: Array, b: Array, d: Array, meq: int, start: tuple[list[int], Array, Array] | None = None
           ) -> tuple[Array | None, list[int]]:
    """The dual method from the unconstrained minimum, or from ``start = (held rows, their optimum x, multipliers)``
    (a dual start of :func:`_guess`: the C's ``qp_identity`` with a start)."""
    nc, nv = C.shape
    x = d.astype(np.float64).copy() if start is None else start[1].copy()
    J, R = np.eye(nv), np.zeros((nv, nv))
    sgn, done = np.ones(nc), np.zeros(nc, dtype=bool)
    active: list[int] = []
    u: list[float] = []
    next_eq = 0
    if start is not None:  # the held rows join in order, their multipliers the start's
        for p in start[0]:
            _add(J, R, J.T @ C[p], len(active))
            active.append(p)
            done[p] = True
        u = [float(v) for v in start[2]]
        done[:meq] = True  # (the equalities not held are met: _guess checked them)
        next_eq = meq
    for _ in range(10 * (nc + nv) + 100):
        q = len(active)
        xnorm = float(np.abs(x).max())
        if next_eq < meq:
            p = next_eq
            next_eq += 1
            sp = float(C[p] @ x - b[p])
            sgn[p] = -1.0 if sp > 0.0 else 1.0
            sp *= sgn[p]
        else:
            slack = C[meq:] @ x - b[meq:]
            slack[done[meq:]] = np.inf
            worst = -_TOL * max(1.0, xnorm)
            if not len(slack) or slack.min() >= worst:
                return x, active
            p = meq + int(np.argmin(slack))  # (the first of equal minima, as the C loop's strict <)
            sp = float(slack[p - meq])
        uplus = 0.0
        while True:
            q = len(active)
            dv = sgn[p] * (J.T @ C[p])
            z = J[:, q:] @ dv[q:]
            zn = float(dv[q:] @ dv[q:])
            r = np.zeros(q)
            for i in range(q - 1, -1, -1):
                r[i] = (dv[i] - R[i, i + 1 : q] @ r[i + 1 :]) / R[i, i]
            t1, drop = math.inf, -1
            for i in range(q):
                if active[i] >= meq and r[i] > 0.0 and u[i] / r[i] < t1:
                    t1, drop = u[i] / r[i], i
            t2 = -sp / zn if zn > 1e-24 else math.inf
            if t2 == math.inf and p < meq and abs(sp) <= _TOL * max(1.0, xnorm):
                done[p] = True  # an equality dependent on the active ones and already met
                break
            t = min(t1, t2)
            if t == math.inf:
                return None, []
            for i in range(q):
                u[i] -= t * r[i]
            uplus += t
            if t2 != math.inf:
                x += t * z
                sp += t * zn
            if t == t2:
                _add(J, R, dv, q)
                active.append(p)
                u.append(uplus)
                done[p] = True
                break
            done[active[drop]] = False
            _drop(J, R, u, active, q, drop)
    raise RuntimeError("the dual active-set method did not terminate")  # pragma: no cover - a finite QP terminates


def _guess(C: Array, b: Array, d: Array, meq: int, guess: list[int]) -> tuple[int, Array | None, Array | None]:
    """The optimum ``x`` of the QP with the rows ``guess`` held as equalities and its multipliers, as the C's
    ``qp_guess``: ``(1, x, lam)`` where it is the QP's optimum (every row met and every held row active to the dual
    method's tolerance, every multiplier of a held inequality >= 0); ``(2, x, lam)`` where it is a dual start that
    some inequality violates (held rows active, multipliers >= 0, every equality held); else ``(0, None, None)``.
    The normal equations by Cholesky and one step of refinement."""
    nc, nv = C.shape
    q = len(guess)
    if not 1 <= q <= nv or min(guess) < 0 or max(guess) >= nc:
        return 0, None, None
    A = C[guess]
    M = A @ A.T
    L = np.zeros((q, q))
    for j in range(q):  # (the C's loop: a pivot at most 1e-10 means dependent held rows)
        s = M[j, j] - L[j, :j] @ L[j, :j]
        if s <= 1e-10:
            return 0, None, None
        L[j, j] = math.sqrt(s)
        L[j + 1 :, j] = (M[j + 1 :, j] - L[j + 1 :, :j] @ L[j, :j]) / L[j, j]
    x, lam = d.astype(np.float64).copy(), np.zeros(q)
    for _ in range(2):  # the solve, then one refinement
        y = np.linalg.solve(L, b[guess] - A @ x)
        delta = np.linalg.solve(L.T, y)
        lam += delta
        x += A.T @ delta
    if not (lam[np.asarray(guess) >= meq] >= 0.0).all() or not np.isfinite(x).all():
        return 0, None, None
    slack = C @ x - b
    tol = _TOL * max(1.0, float(np.abs(x).max()))
    if not (np.abs(slack[guess]) <= tol).all():  # the held rows active (as the C: the solve's rounding bounded)
        return 0, None, None
    if not (np.abs(slack[:meq]) <= tol).all():
        return 0, None, None
    if slack[meq:].min(initial=0.0) >= -tol:
        return 1, x, lam
    # (a dual start holds every equality: one met here but not held may fail once the method moves x)
    return (2, x, lam) if sum(1 for j in guess if j < meq) == meq else (0, None, None)


def _polish(C: Array, b: Array, x: Array, meq: int) -> Array:
    if meq == 0:
        return x
    A = C[:meq]
    M = A @ A.T
    try:
        L = np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        return x  # (dependent rows: they are met as far as they can be)
    if np.diag(L).min() ** 2 <= 1e-14:
        return x
    y = np.linalg.solve(M, b[:meq] - A @ x)
    return x + A.T @ y


def qp_identity(C: Array, b: Array, d: Array, meq: int) -> Array | None:
    """The exact ``x``, or ``None`` where no ``x`` meets the constraints (``C (nc, nv)`` rows of unit length)."""
    x, _ = _solve(C, b, d, meq)
    return None if x is None else _polish(C, b, x, meq)


def qp_identity_warm(C: Array, b: Array, d: Array, meq: int, guess: list[int]) -> tuple[Array | None, list[int], bool]:
    """:func:`qp_identity` warm-started from a guess of the optimum's active set (row indices; empty: none): the
    solution (``None`` where none), the optimum's active set and whether the guess was it."""
    held, x, lam = _guess(C, b, d, meq, list(guess)) if len(guess) else (0, None, None)
    if held == 1:
        return _polish(C, b, x, meq), list(guess), True
    x, active = _solve(C, b, d, meq, (list(guess), x, lam) if held == 2 else None)  # (from the guess: a dual start)
    return (None, [], False) if x is None else (_polish(C, b, x, meq), list(active), False)
