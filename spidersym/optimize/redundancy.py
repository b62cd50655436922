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

Each leg's rows bound its own delta_k, so they intersect into one interval per leg: a box QP
(:func:`reduced_qp`).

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

from ..errors import SolverError
from ..fast import beta_room
from .problem import BodyPoseProblem, engine
from .qp import LIMIT_MARGIN, TRUST
from .workspace import QPWorkspace

__all__ = ["self_motion_tangents", "reduced_qp", "solve_held"]

#: A tangent whose beta rate is below this fraction of its joints' norm counts as singular.
SINGULAR = 1e-9


def _tangents(kin, problem: BodyPoseProblem, Qs, margin: float, trust: float):
    """``(beta, tangent, room)`` of the stance legs at ``Qs``, or ``None`` (singular)."""
    out = self_motion_tangents(kin, problem.stance, Qs, problem.substrate.n @ problem.T_target[:3, :3])
    if out is None:
        return None
    return out[0], out[1], beta_room(problem.model, Qs, out[1], margin, trust)


def self_motion_tangents(
    kin, legs: NDArray[np.intp], Qs: NDArray[np.float64], n_body: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """Approach angles ``beta (g,)`` [rad] and self-motion tangents ``dq/dbeta (g, 4)`` of stance ``legs``
    at joints ``Qs (g, 4)`` (the generated C, or its NumPy twin: ``kin.stance_tangents``).

    Args:
        kin: the kinematics engine (:func:`~spidersym.optimize.problem.engine`).
        legs: the stance legs.
        Qs: their joints [rad].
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
    beta: NDArray[np.float64],
    tangent: NDArray[np.float64],
    room: NDArray[np.float64],
    *,
    window_eps: float = 1e-12,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The QP in the stance approach-angle increments: ``min 1/2 d^T diag(p) d + c^T d``, ``lb <= d <= ub``.

    Every constraint of leg k is on its one variable ``delta_k``: the window row is an interval of it
    and so is each joint's limit row ``lo_j <= g_kj delta_k <= hi_j`` (divided by ``g_kj``). Their
    intersection, the same feasible set as the rows, makes the QP box-constrained; ``room`` holds the
    joint rows' part (:func:`spidersym.fast.beta_room`, or the generated C's).

    Args:
        problem: the validated problem.
        beta: (g,) stance approach angles [rad].
        tangent: (g, 4) their self-motion tangents [rad/rad].
        room: (g, 2) the changes of beta that keep the joints inside their (tightened) limits and the
            trust region, linearised.
        window_eps: the window is tightened by this [rad].

    Returns:
        ``p (g,)``, ``c (g,)``, ``lb (g,)``, ``ub (g,)`` (finite; ``lb <= 0 <= ub``: an iterate a hair
        outside a tightened bound must not make the QP infeasible).
    """
    w = problem.weights
    if w.approach > 0:  # beta is the variable itself: the objective is exact, no proximal term needed
        p = _full(len(beta), 2.0 * w.approach)
    else:  # only the step regularisation is left
        p = np.maximum(2.0 * w.step * np.einsum("ij,ij->i", tangent, tangent), 1e-9)
    c = 2.0 * w.approach * (beta - problem.beta_opt)
    lo_b, hi_b = problem.beta_window
    lb = np.maximum(np.minimum(lo_b + window_eps - beta, 0.0), room[:, 0])
    ub = np.minimum(np.maximum(hi_b - window_eps - beta, 0.0), room[:, 1])
    return p, c, lb, ub


@cache
def _full(g: int, value: float) -> NDArray[np.float64]:
    out = np.full(g, value)
    out.setflags(write=False)
    return out


@cache
def _identity(g: int) -> tuple[NDArray[np.intc], NDArray[np.intc], tuple[int, int]]:
    """CSC pattern of the g x g identity (the box rows of OSQP's ``l <= A x <= u``)."""
    return np.arange(g, dtype=np.intc), np.arange(g + 1, dtype=np.intc), (g, g)


@cache
def _ones(g: int) -> NDArray[np.float64]:
    out = np.ones(g)
    out.setflags(write=False)
    return out


def _solve_qp(p, c, lb, ub, solver: str, opts: dict, workspace: QPWorkspace | None) -> NDArray[np.float64] | None:
    g = len(c)
    if workspace is not None:
        return workspace.fixed(("held", g)).solve(p, c, _ones(g), lb, ub, _identity(g))
    qp = qpsolvers.Problem(np.diag(p), c, lb=lb, ub=ub)
    if solver == "osqp":  # (see QPWorkspace.FixedQP: no polishing of a separable QP)
        opts = {**opts, "polish": False}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sol = qpsolvers.solve_problem(qp, solver=solver, **opts)
    if not sol.found or sol.x is None or not np.all(np.isfinite(sol.x)):
        return None
    return sol.x


def solve_held(
    problem: BodyPoseProblem,
    Qs: NDArray[np.float64],
    branches: list[int],
    project,
    *,
    solver: str = "osqp",
    opts: dict | None = None,
    max_iter: int = 50,
    workspace: QPWorkspace | None = None,
    converged_step: float = 1e-6,
    window_eps: float = 1e-12,
    trust: float = TRUST.joints,
    start: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]] | None = None,
    margin: float = LIMIT_MARGIN,
) -> tuple[NDArray[np.float64], NDArray[np.float64], int] | None:
    """SQP on the reduced QP, the body at the target; ``Qs`` must hold every hard constraint there.

    Args:
        problem: the validated problem (without swing targets).
        Qs: (g, 4) stance joints, exactly feasible at ``problem.T_target``.
        branches: each stance leg's contact-IK branch.
        project: ``project(problem, T, betas, branches) -> (Qs, ok)``, the exact contact IK.
        solver: the QP backend (see :func:`spidersym.optimize.solve_body_pose`).
        opts: its options.
        max_iter: QPs at most.
        workspace: a :class:`~spidersym.optimize.QPWorkspace` (OSQP kept set up), or ``None``.
        converged_step: a step (joints, rad) below this, or a linearisation error below it, ends the iterations.
        window_eps: the window is tightened by this [rad].
        trust: the largest joint change of one step [rad].
        start: the stance legs' ``(beta (g,), tangent (g, 4), room (g, 2))`` at ``Q`` (see
            :func:`reduced_qp`; ``room`` with this ``margin`` and ``trust``), where already known.
        margin: joint limits are tightened by this in the QP [rad].

    Returns:
        ``(Q, beta, iterations)``: the joints (swing legs at their posture, clipped into the limits), the
        stance approach angles [rad] and the QP count; ``None`` where the reduced problem does not apply
        (a singular self-motion) or a QP had no solution (the caller runs the full SQP).
    """
    T = problem.T_target
    stance = problem.stance
    lo_b, hi_b = problem.beta_window
    kin = engine(problem.model)
    on_branch0 = not any(branches)
    state = start if start is not None else _tangents(kin, problem, Qs, margin, trust)
    iterations = 0
    while iterations < max_iter:
        iterations += 1
        if state is None:
            return None
        beta, tangent, room = state
        p, c, lb, ub = reduced_qp(problem, beta, tangent, room, window_eps=window_eps)
        try:
            delta = _solve_qp(p, c, lb, ub, solver, opts or {}, workspace)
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
                legs = kin.stance_legs(stance, T, problem.contacts, new_beta, problem.substrate.n, None, np.inf, margin, trust)
                Qn = legs.q
                ok = bool(legs.ok.all())  # (reached and inside the limits; conditioning checked below)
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
            good = (legs.conditioning > SINGULAR).all() and math.isfinite(legs.tangent.sum())
            state = (beta, legs.tangent, legs.room) if good else None
        else:
            state = _tangents(kin, problem, Qs, margin, trust)
    # (a refused step leaves the current iterate, with the approach angles of its own kinematics)
    Q = problem.swing_rest.copy()  # the swing legs at their posture
    Q[stance, :] = Qs
    return Q, beta, iterations
