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
from functools import cache

import numpy as np
import qpsolvers
from numpy.typing import NDArray
from scipy import sparse

from ..model import N_LEGS
from ..pose import difference
from .problem import BodyPoseProblem, Linearization

__all__ = ["N_VARS", "LIMIT_MARGIN", "TRUST", "TrustRegion", "build_qp"]

#: Number of QP variables: 6 body + 8 x 4 joints.
N_VARS = 6 + 4 * N_LEGS


#: Joint limits are tightened by this in every QP [rad], so that rounding keeps the exact joints inside.
LIMIT_MARGIN = 1e-7


@dataclass(frozen=True)
class TrustRegion:
    """Bounds on one step: translation [m], rotation [rad], joints [rad]."""

    translation: float = 0.02
    rotation: float = 0.1
    joints: float = 0.3

    def scaled(self, factor: float) -> TrustRegion:
        """The region scaled by ``factor``."""
        return TrustRegion(self.translation * factor, self.rotation * factor, self.joints * factor)


#: The trust region every SQP starts from.
TRUST = TrustRegion()


_EYE = np.eye(N_VARS)


@cache
def _base_hessian(w) -> NDArray[np.float64]:
    """The weights' constant part of P: the pose weights and the joint-step regularisation."""
    P = np.zeros((N_VARS, N_VARS))
    P[:6, :6] = 2 * np.diag(w.pose) + 2e-9 * np.eye(6)
    P[6:, 6:] = 2 * w.step * np.eye(4 * N_LEGS)
    P.setflags(write=False)
    return P


@cache
def _tiled_limits(model) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    return np.tile(model.lower, N_LEGS), np.tile(model.upper, N_LEGS)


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
    margin: float = LIMIT_MARGIN,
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
    P = _base_hessian(w).copy()
    c = np.zeros(N_VARS)
    # body towards the target: sum_i w_i (xi_i - e_i)^2
    e = difference(problem.T_target, T)
    c[:6] += -2 * np.asarray(w.pose) * e
    A_rows, b_rows, G_rows, h_rows = [], [], [], []
    lo_b, hi_b = problem.beta_window
    st = np.array(problem.stance, dtype=int)
    g = len(st)
    if g:
        rows = np.arange(g)[:, None]
        cols = 6 + 4 * st[:, None] + np.arange(4)  # (g, 4): each stance leg's joint columns
        A_st = np.zeros((g, 3, N_VARS))
        A_st[:, :, :6] = lin.J[st, :, :6]
        A_st[rows[:, :, None], np.arange(3)[None, :, None], cols[:, None, :]] = lin.J[st, :, 6:]
        A_rows.append(A_st.reshape(3 * g, N_VARS))
        b_rows.append((problem.contacts - lin.foot[st]).reshape(-1))
        beta = lin.beta[st]
        grad = -(n @ lin.Ja[st]) / np.maximum(np.cos(beta), 1e-9)[:, None]  # d beta / d (xi, q_k)
        Gb = np.zeros((g, N_VARS))
        Gb[:, :6] = grad[:, :6]
        Gb[rows, cols] = grad[:, 6:]
        G_rows += [Gb, -Gb]
        h_rows += [hi_b - beta, beta - lo_b]
        P += 2 * w.approach * Gb.T @ Gb
        c += 2 * w.approach * (beta - problem.beta_opt) @ Gb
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
    if problem.hard.any():
        A_rows.append(_EYE[:6][problem.hard])
        b_rows.append(e[problem.hard])
    lb = np.empty(N_VARS)
    ub = np.empty(N_VARS)
    box = np.array([trust.translation] * 3 + [trust.rotation] * 3)
    lb[:6], ub[:6] = -box, box
    lb[:6][problem.hard] = -np.inf
    ub[:6][problem.hard] = np.inf
    q = Q.reshape(-1)
    lo_all, hi_all = _tiled_limits(model)
    lo, hi = lo_all + margin, hi_all - margin
    lb[6:] = np.maximum(lo - q, -trust.joints)
    ub[6:] = np.minimum(hi - q, trust.joints)
    # an iterate a hair outside a tightened bound must not make the QP infeasible
    lb[6:] = np.minimum(lb[6:], 0.0)
    ub[6:] = np.maximum(ub[6:], 0.0)
    fmt = sparse.csc_matrix if sparse_matrices else np.asarray
    A = fmt(np.vstack(A_rows)) if A_rows else None
    b = np.concatenate(b_rows) if b_rows else None
    G = fmt(np.vstack(G_rows)) if G_rows else None
    h = np.concatenate(h_rows) if h_rows else None
    return qpsolvers.Problem(fmt(0.5 * (P + P.T)), c, G, h, A, b, lb, ub)
