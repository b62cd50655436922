"""The body held at its target: the QP in the stance legs' redundant DOF alone.

With the body pose fixed, a stance leg whose foot stays on its point keeps one DOF, its self-motion,
and the closed-form contact IK parametrises it exactly by the approach angle beta. The full QP of
:func:`~spidersym.optimize.qp.build_qp` then separates: the body increment is fixed by the hard
target, each stance leg's joint increment is ``dq_k = g_k delta_k`` along its self-motion tangent
``g_k = dq_k / d beta_k`` (the null vector of the leg's foot Jacobian, scaled to a unit change of
beta), and each swing leg goes to its posture on its own. What remains is a QP in the g increments
``delta`` of the stance approach angles:

    minimise  sum_k  w_a (beta_k + delta_k - beta_opt)^2      (+ w_step |g_k delta_k|^2 where w_a = 0)
    subject to  beta_low <= beta_k + delta_k <= beta_high          (the adhesion window, exact)
                lower + margin <= q_k + g_k delta_k <= upper - margin  (the joint limits, linearised)
                |g_k delta_k| <= trust                                  (the trust region)

The objective is exact in beta (the variable is the approach angle itself), so it needs no proximal
term (the full QP's step regularisation vanishes at its fixed point anyway). The solution is made
exact as in the full SQP: every stance leg is put on its point by the contact IK at
``beta_k + delta_k``, on its own branch; a step whose joints leave their limits is halved. The
iterations stop when the QP asks for no move, or when the step's own linearisation error (the
distance of the exact joints from ``q_k + g_k delta_k``, what the next QP would correct) is below
the tolerance. The fixed point is the full problem's: the optimum of the approach objective over the
feasible betas.
"""

from __future__ import annotations

import math
import warnings
from functools import cache

import numpy as np
import qpsolvers
from numpy.typing import NDArray
from scipy import sparse

from ..errors import SolverError
from .problem import BodyPoseProblem, engine
from .workspace import QPWorkspace

__all__ = ["self_motion_tangents", "reduced_qp", "solve_held"]

#: A tangent whose beta rate is below this fraction of its joints' norm counts as singular.
SINGULAR = 1e-9


def self_motion_tangents(
    kin, legs: NDArray[np.intp], Qs: NDArray[np.float64], n_body: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """Approach angles ``beta (g,)`` [rad] and self-motion tangents ``dq/dbeta (g, 4)`` of stance ``legs``
    at joints ``Qs (g, 4)`` (the generated C, or its NumPy twin: ``kin.stance_tangents``).

    Args:
        kin: the kinematics engine (:func:`~spidersym.optimize.problem.engine`).
        legs: the stance legs; Qs: their joints [rad].
        n_body: the substrate's normal in the body frame.

    Returns ``None`` where a leg's self-motion does not change its approach angle (a singular
    parametrisation: conditioning below :data:`SINGULAR`).
    """
    tangent, sin_beta, conditioning = kin.stance_tangents(legs, Qs, n_body)
    if not (conditioning > SINGULAR).all() or not math.isfinite(tangent.sum()):
        return None
    return np.arcsin(np.minimum(np.maximum(sin_beta, -1.0), 1.0)), tangent


def reduced_qp(
    problem: BodyPoseProblem,
    Qs: NDArray[np.float64],
    beta: NDArray[np.float64],
    tangent: NDArray[np.float64],
    trust: float,
    *,
    margin: float = 1e-7,
    window_eps: float = 1e-12,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The QP in the stance approach-angle increments, in OSQP's form ``l <= C delta <= u``.

    Args:
        problem: the validated problem.
        Qs: (g, 4) stance joints [rad]; beta: (g,) their approach angles [rad]; tangent: (g, 4)
            their self-motion tangents [rad/rad].
        trust: largest joint change of the step [rad].
        margin: joint limits are tightened by this [rad].
        window_eps: the window is tightened by this [rad].

    Returns:
        ``P_diag (g,)``, ``c (g,)``, ``C_cols (g, 5)`` (column k of ``C``: the 1 of the window row,
        then ``g_k`` on the leg's four limit rows), ``l``, ``u`` (5 g,) with rows ordered
        window (g), then limits (4 per leg).
    """
    w = problem.weights
    model = problem.model
    g = len(beta)
    if w.approach > 0:  # beta is the variable itself: the objective is exact, no proximal term needed
        P_diag = np.full(g, 2.0 * w.approach)
    else:  # only the step regularisation is left
        P_diag = np.maximum(2.0 * w.step * np.einsum("ij,ij->i", tangent, tangent), 1e-9)
    c = 2.0 * w.approach * (beta - problem.beta_opt)
    lo_b, hi_b = problem.beta_window
    l = np.empty(5 * g)
    u = np.empty(5 * g)
    # window rows; limit rows, tightened by the margin and cut to the trust region. An iterate a hair
    # outside a tightened bound must not make the QP infeasible: every bound keeps 0 inside.
    np.minimum(lo_b + window_eps - beta, 0.0, out=l[:g])
    np.maximum(hi_b - window_eps - beta, 0.0, out=u[:g])
    lo = l[g:].reshape(g, 4)
    hi = u[g:].reshape(g, 4)
    np.subtract(model.lower + margin, Qs, out=lo)
    np.maximum(lo, -trust, out=lo)
    np.minimum(lo, 0.0, out=lo)
    np.subtract(model.upper - margin, Qs, out=hi)
    np.minimum(hi, trust, out=hi)
    np.maximum(hi, 0.0, out=hi)
    C_cols = np.empty((g, 5))
    C_cols[:, 0] = 1.0
    C_cols[:, 1:] = tangent
    return P_diag, c, C_cols, l, u


@cache
def _pattern(g: int) -> tuple[NDArray[np.intc], NDArray[np.intc], tuple[int, int]]:
    """CSC pattern of ``C`` (5 g, g): column k has the window row k and the limit rows g + 4 k … g + 4 k + 3."""
    rows = np.concatenate([np.arange(g)[:, None], g + 4 * np.arange(g)[:, None] + np.arange(4)], axis=1)
    return rows.reshape(-1).astype(np.intc), np.arange(0, 5 * g + 1, 5, dtype=np.intc), (5 * g, g)


def _csc(g: int, C_cols: NDArray[np.float64]) -> sparse.csc_matrix:
    indices, indptr, shape = _pattern(g)
    return sparse.csc_matrix((C_cols.reshape(-1), indices, indptr), shape=shape)


def _solve_qp(P_diag, c, C_cols, l, u, solver: str, opts: dict, workspace: QPWorkspace | None) -> NDArray[np.float64] | None:
    g = len(c)
    if workspace is not None:
        return workspace.fixed(("held", g)).solve(P_diag, c, C_cols.ravel(), l, u, _pattern(g))
    C = _csc(g, C_cols).toarray()
    # l <= C d <= u as G d <= h (solvers differ in how they take two-sided rows)
    G = np.vstack([C, -C])
    h = np.concatenate([u, -l])
    qp = qpsolvers.Problem(np.diag(P_diag), c, G if solver not in qpsolvers.sparse_solvers else sparse.csc_matrix(G), h)
    if solver == "osqp":  # (see QPWorkspace.solve_fixed: no polishing of a separable QP)
        opts = {**opts, "polish": False}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sol = qpsolvers.solve_problem(qp, solver=solver, **opts)
    if not sol.found or sol.x is None or not np.all(np.isfinite(sol.x)):
        return None
    return sol.x


def solve_held(
    problem: BodyPoseProblem,
    Q: NDArray[np.float64],
    branches: list[int],
    project,
    *,
    solver: str = "osqp",
    opts: dict | None = None,
    max_iter: int = 50,
    workspace: QPWorkspace | None = None,
    converged_step: float = 1e-6,
    window_eps: float = 1e-12,
    trust: float = 0.3,
    start: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], int] | None:
    """SQP on the reduced QP, the body at the target; ``Q`` must hold every hard constraint there.

    Args:
        problem: the validated problem (without swing targets).
        Q: (8, 4) joints, exactly feasible at ``problem.T_target``.
        branches: each stance leg's contact-IK branch.
        project: ``project(problem, T, betas, branches) -> (Qs, ok)``, the exact contact IK.
        solver, opts, workspace: the QP backend (see :func:`spidersym.optimize.solve_body_pose`).
        start: the stance legs' ``(beta (g,), tangent (g, 4))`` at ``Q``, where already known.

    Returns:
        ``(Q, beta, iterations)``: the joints (swing legs at their posture, clipped into the limits), the
        stance approach angles [rad] and the QP count; ``None`` where the reduced problem does not apply
        (a singular self-motion) or a QP had no solution (the caller runs the full SQP).
    """
    model = problem.model
    T = problem.T_target
    stance = problem.stance
    Q = Q.copy()
    if problem.swing:
        Q[problem.swing, :] = problem.swing_rest[problem.swing, :]
    lo_b, hi_b = problem.beta_window
    kin = engine(model)
    on_branch0 = not any(branches)
    Qs = Q[stance, :]
    state = start if start is not None else self_motion_tangents(kin, stance, Qs, problem.substrate.n @ T[:3, :3])
    iterations = 0
    for iterations in range(1, max_iter + 1):
        if state is None:
            return None
        beta, tangent = state
        P_diag, c, C_cols, l, u = reduced_qp(problem, Qs, beta, tangent, trust, window_eps=window_eps)
        try:
            delta = _solve_qp(P_diag, c, C_cols, l, u, solver, opts or {}, workspace)
        except Exception as exc:  # backend errors become ours
            raise SolverError(f"QP solver {solver} failed on the held-pose QP: {exc}") from exc
        if delta is None:
            return None
        if np.abs(tangent * delta[:, None]).max() < converged_step:  # the QP keeps this iterate: the optimum
            break
        accepted = False
        full_step = True
        for _ in range(8):
            new_beta = np.minimum(np.maximum(beta + delta, lo_b + window_eps), hi_b - window_eps)
            if on_branch0:  # the exact joints and their self-motion, in one call of the generated C
                Qn, ok_legs, tangent_n, sin_n, cond_n = kin.stance_legs(stance, T, problem.contacts, new_beta, problem.substrate.n)
                ok = bool(ok_legs.all())
            else:
                Qn, ok = project(problem, T, new_beta, branches)
            if ok:
                accepted = True
                break
            delta = delta * 0.5
            trust *= 0.5
            full_step = False
        if not accepted:
            break
        step = np.abs(Qn - Qs).max()
        # what the next QP would correct after a full step: the exact joints' distance from the linear
        # prediction (after a halved one, the rest of the step)
        error = np.abs(Qn - Qs - tangent * (new_beta - beta)[:, None]).max() if full_step else np.inf
        Qs = Qn
        beta = new_beta
        if step < converged_step or error < converged_step:
            break
        if on_branch0:
            state = (beta, tangent_n) if (cond_n > SINGULAR).all() and math.isfinite(tangent_n.sum()) else None
        else:
            state = self_motion_tangents(kin, stance, Qs, problem.substrate.n @ T[:3, :3])
    # (a refused step leaves the current iterate, with the approach angles of its own kinematics)
    Q[stance, :] = Qs
    return Q, beta, iterations
