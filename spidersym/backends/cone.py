"""QPs with two-dimensional second-order cones, refined by cuts: the declared reference of ``spidersym_qp_cone_batch``.

A batch of QPs of one shape, ``min 1/2 |x|^2 - d^T x`` s.t. ``C x >= b`` (the first ``meq`` rows equalities), each with
cones ``|(a1 . x, a2 . x)| <= c . x``. Each QP is solved, every cone that its solution exceeds by more than ``tol``
(relative to ``max(|(a1 . x, a2 . x)|, 1)``) gets the cut tangent to it along the solution's direction,
``c - u1 a1 - u2 a2 >= 0`` (normalised), and the QP is solved again, warm, until no cone is exceeded: the answer is the
cone's to ``tol``, never a point the cone forbids by more. Each QP starts from the previous one's active set and each
cone's last cut. Nothing here knows the statics: :mod:`spidersym.statics.program` and ``pad_rows`` write its rows and
cones. The C backend runs the same steps in C (``spidersym_qp_cone_batch``); this is the NumPy backend's path, and the
one any other QP solver takes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import SolverError

__all__ = ["ConeBatch", "cone_refined", "MAX_ROUNDS", "MAX_CUTS"]

#: The most solves of one QP, and the most cuts it may gather.
MAX_ROUNDS = 60
MAX_CUTS = 240

Array = NDArray[np.float64]
#: ``solve(C, b, d, meq, guess) -> (x or None, active set)``.
Solve = Callable[[Array, Array, Array, int, list], tuple[Array | None, list]]


@dataclass
class ConeBatch:
    """The answers of a batch: ``x (m, nv)`` (NaN where infeasible), ``ok (m,)``, ``rounds (m,)`` solves each."""

    x: Array
    ok: NDArray[np.bool_]
    rounds: NDArray[np.intp]


def cut(cone: Array, u1: float, u2: float) -> Array:
    """The unit cut row of ``cone (3, nv)`` along the unit direction ``(u1, u2)``."""
    row = cone[2] - u1 * cone[0] - u2 * cone[1]
    s = float(np.sqrt(row @ row))
    return row / s if s > 0.0 else row


def cone_refined(solve: Solve, C: Array, b: Array, d: Array, meq: int, cones: Array, tol: float, warm: list,
                 dirs: Array) -> ConeBatch:
    """The batch's answers (see the module docstring): QPs ``C (m, nc, nv)``, ``b (m, nc)``, one ``d (nv,)``, cones
    ``(m, k, 3, nv)``; ``warm`` (the last active set) and ``dirs (k, 2)`` (each cone's last cut direction, zero: none)
    are carried in and out.

    Raises:
        SolverError: a QP that does not converge in :data:`MAX_ROUNDS` solves or :data:`MAX_CUTS` cuts.
    """
    m, nc, nv = C.shape
    k = cones.shape[1]
    x = np.full((m, nv), np.nan)
    ok = np.zeros(m, dtype=bool)
    rounds = np.zeros(m, dtype=np.intp)
    for j in range(m):
        cuts = [cut(cones[j, c], *dirs[c]) for c in range(k) if dirs[c, 0] != 0.0 or dirs[c, 1] != 0.0]
        for r in range(MAX_ROUNDS):
            Cj = np.vstack([C[j], *cuts]) if cuts else C[j]
            bj = np.concatenate([b[j], np.zeros(len(cuts))]) if cuts else b[j]
            xj, active = solve(Cj, bj, d, meq, [i for i in warm if i < len(Cj)])
            warm[:] = active
            rounds[j] = r + 1
            if xj is None:
                warm[:] = []
                break
            v = np.einsum("kin,n->ki", cones[j], xj)  # (k, 3): a1 . x, a2 . x, c . x
            t = np.hypot(v[:, 0], v[:, 1])
            over = np.flatnonzero((t > 0.0) & (t - v[:, 2] > tol * np.maximum(t, 1.0)))
            if not len(over):
                x[j], ok[j] = xj, True
                break
            if len(cuts) + len(over) > MAX_CUTS:
                raise SolverError(f"the cones did not converge within {MAX_CUTS} cuts (QP {j})")
            for c in over.tolist():
                dirs[c] = v[c, :2] / t[c]
                cuts.append(cut(cones[j, c], *dirs[c]))
        else:
            raise SolverError(f"the cones did not converge in {MAX_ROUNDS} solves (QP {j})")
    return ConeBatch(x, ok, rounds)
