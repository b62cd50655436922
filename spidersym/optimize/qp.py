"""One QP of the sequential-QP body-pose solver, built apart from its solve (as pink does).

Variables ``x = (xi, dq)``: the body's tangent increment ``xi = (v, w)`` (see
:func:`spidersym.pose.retract`; never Euler angles) and the joint increments ``dq`` of all eight
legs, ``x[6 + 4 k : 10 + 4 k]`` for leg k. Objective ``1/2 x^T P x + c^T x``; constraints:

- stance feet stay on their contact points (equality, linearised),
- stance approach angles inside the window (inequality, linearised),
- joints inside their limits, tightened by ``margin`` (bounds),
- a trust region on ``xi`` and ``dq`` (bounds); hard target components as equalities.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import qpsolvers
from numpy.typing import NDArray
from scipy import sparse

from ..model import N_LEGS
from ..pose import difference
from .problem import BodyPoseProblem, Linearization

__all__ = ["N_VARS", "TrustRegion", "build_qp"]

#: Number of QP variables: 6 body + 8 x 4 joints.
N_VARS = 6 + 4 * N_LEGS


@dataclass(frozen=True)
class TrustRegion:
    """Bounds on one step: translation [m], rotation [rad], joints [rad]."""

    translation: float = 0.02
    rotation: float = 0.1
    joints: float = 0.3

    def scaled(self, factor: float) -> TrustRegion:
        """The region scaled by ``factor``."""
        return TrustRegion(self.translation * factor, self.rotation * factor, self.joints * factor)


def _cols(k: int) -> slice:
    return slice(6 + 4 * k, 10 + 4 * k)


def _full(row: NDArray[np.float64], k: int) -> NDArray[np.float64]:
    """A (m, 10) block on (xi, q_k) as (m, N_VARS)."""
    out = np.zeros((row.shape[0], N_VARS))
    out[:, :6] = row[:, :6]
    out[:, _cols(k)] = row[:, 6:]
    return out


def build_qp(
    problem: BodyPoseProblem,
    T: NDArray[np.float64],
    Q: NDArray[np.float64],
    lin: Linearization,
    trust: TrustRegion,
    *,
    margin: float = 1e-7,
    sparse_matrices: bool = True,
) -> qpsolvers.Problem:
    """The QP at iterate ``(T, Q)`` with linearisation ``lin``.

    Args:
        problem: the validated problem.
        T: the body pose of the iterate.
        Q: (8, 4) joints of the iterate [rad].
        lin: the kinematics linearised at ``(T, Q)``.
        trust: the trust region of this step.
        margin: joint limits are tightened by this [rad] in the QP.
        sparse_matrices: CSC matrices (for OSQP and other sparse backends) or dense arrays.
    """
    w = problem.weights
    model = problem.model
    n = problem.substrate.n
    P = np.zeros((N_VARS, N_VARS))
    c = np.zeros(N_VARS)
    # body towards the target: sum_i w_i (xi_i - e_i)^2
    e = difference(problem.T_target, T)
    wp = np.array(w.pose)
    P[:6, :6] += 2 * np.diag(wp)
    c[:6] += -2 * wp * e
    P[:6, :6] += 2e-9 * np.eye(6)
    P[6:, 6:] += 2 * w.step * np.eye(4 * N_LEGS)
    A_rows, b_rows, G_rows, h_rows = [], [], [], []
    lo_b, hi_b = problem.beta_window
    for k, point in zip(problem.stance, problem.contacts):
        A_rows.append(_full(lin.J[k], k))
        b_rows.append(point - lin.foot[k])
        cosb = max(np.cos(lin.beta[k]), 1e-9)
        g = _full((-(n @ lin.Ja[k]) / cosb)[None, :], k)[0]  # d beta / d x
        G_rows += [g, -g]
        h_rows += [hi_b - lin.beta[k], lin.beta[k] - lo_b]
        P += 2 * w.approach * np.outer(g, g)
        c += 2 * w.approach * (lin.beta[k] - problem.beta_opt) * g
    for k in problem.swing:
        cols = _cols(k)
        if k in problem.swing_targets:
            Jf = _full(lin.J[k], k)
            r = lin.foot[k] - problem.swing_targets[k]
            P += 2 * w.swing_target * Jf.T @ Jf
            c += 2 * w.swing_target * Jf.T @ r
        else:
            P[cols, cols] += 2 * w.swing_posture * np.eye(4)
            c[cols] += 2 * w.swing_posture * (Q[k] - problem.swing_posture[k])
    for i in np.flatnonzero(problem.hard):
        row = np.zeros(N_VARS)
        row[i] = 1.0
        A_rows.append(row[None, :])
        b_rows.append(np.array([e[i]]))
    lb = np.empty(N_VARS)
    ub = np.empty(N_VARS)
    box = np.array([trust.translation] * 3 + [trust.rotation] * 3)
    lb[:6], ub[:6] = -box, box
    lb[:6][problem.hard] = -np.inf
    ub[:6][problem.hard] = np.inf
    q = Q.reshape(-1)
    lo = np.tile(model.lower + margin, N_LEGS)
    hi = np.tile(model.upper - margin, N_LEGS)
    lb[6:] = np.maximum(lo - q, -trust.joints)
    ub[6:] = np.minimum(hi - q, trust.joints)
    # an iterate a hair outside a tightened bound must not make the QP infeasible
    lb[6:] = np.minimum(lb[6:], 0.0)
    ub[6:] = np.maximum(ub[6:], 0.0)
    fmt = sparse.csc_matrix if sparse_matrices else np.asarray
    A = fmt(np.vstack(A_rows)) if A_rows else None
    b = np.concatenate(b_rows) if b_rows else None
    G = fmt(np.vstack(G_rows)) if G_rows else None
    h = np.array(h_rows) if h_rows else None
    return qpsolvers.Problem(fmt(0.5 * (P + P.T)), c, G, h, A, b, lb, ub)
