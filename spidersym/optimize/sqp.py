"""The full SQP over body and joints, every accepted iterate exactly feasible.

Each iteration linearises the kinematics (:func:`~spidersym.optimize.linearization.linearize`), builds the QP
of its terms (:func:`~spidersym.optimize.qp.build_qp`) and solves it (OSQP through qpsolvers by default, or a
kept-up :class:`~spidersym.optimize.osqp_session.QPWorkspace`). The step is then made exact: the body moves by
the QP's tangent increment, and every stance leg is put back on its contact point by the closed-form contact IK
at the QP's predicted approach angle made admissible (clipped into the window), on the leg's own candidate (no
knee flips). A step whose exact joints leave their limits is halved, the trust region with it; cut back below
:data:`MIN_TRUST`, the iterations stop.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..pose import retract
from .linearization import Linearization, linearize
from .qp import build_qp, solve_qp

if TYPE_CHECKING:
    from .osqp_session import QPWorkspace
    from .problem import BodyPoseProblem

__all__ = ["project", "sqp", "STEP_TOL", "CONVERGED_STEP", "TARGET_TOL", "MIN_TRUST"]

#: An SQP step below this [m, rad] ends the iterations (the QP's own accuracy is ~1e-9).
STEP_TOL = 1e-9
#: With the target met, a step below this [m, rad] ends the iterations.
CONVERGED_STEP = 1e-6
#: Target residual [m, rad] below which a pose counts as met.
TARGET_TOL = 1e-7
#: A step cut back by the halvings below this fraction of the trust region ends the iterations (stalled: the
#: caller restarts, :func:`~spidersym.optimize.target_scan.scan_target`).
MIN_TRUST = 1e-3

Array = NDArray[np.float64]


def project(problem: BodyPoseProblem, T: Array, beta: Array, candidates: NDArray[np.intc]) -> tuple[Array, bool]:
    """The stance joints ``(g, 4)`` at body pose ``T``, each leg at approach angle ``beta`` on its candidate (the
    exact contact IK); ``ok``: every leg reached, inside its joint limits."""
    st = problem.stance
    legs = problem.backend.stance_legs(st.legs, candidates, T, st.points, beta, st.normals, min_conditioning=-np.inf)
    return legs.q, bool(legs.ok.all())


def _step_beta(lin: Linearization, x: Array) -> Array:
    """The approach angles' predicted change for the step ``x`` of the full QP."""
    st = lin.problem.stance.legs
    dq = x[6:].reshape(-1, 4)
    return lin.dbeta[:, :6] @ x[:6] + np.einsum("kj,kj->k", lin.dbeta[:, 6:], dq[st])


def sqp(problem: BodyPoseProblem, T: Array, Q: Array, candidates: NDArray[np.intc], *, solver: str, options: dict,
        max_iter: int, target_tol: float, workspace: QPWorkspace | None = None):
    """SQP iterations from a feasible ``(T, Q)`` (every hard constraint held exactly).

    Args:
        problem: the problem.
        T, Q: the start (body pose, joints).
        candidates: each stance leg's contact-IK candidate.
        solver: the qpsolvers backend (when there is no workspace).
        options: its options.
        max_iter: QPs at most.
        target_tol: stop once the target is met to this [m, rad] (negative: never stop for it).
        workspace: OSQP kept set up, or ``None``.

    Returns:
        ``(T, Q, iterations, solved, lin)``: ``solved`` False where a QP had no solution; ``lin`` the linearisation
        at the returned iterate.
    """
    st = problem.stance
    model = problem.model
    trust = 1.0
    lin = linearize(problem, T, Q, trust)
    iterations = failures = 0
    for iterations in range(1, max_iter + 1):
        if target_tol >= 0 and np.max(np.abs(lin.error)) <= target_tol:
            break
        qp = build_qp(problem, lin, sparse_matrices=workspace is None)
        x = workspace.solve(qp) if workspace is not None else solve_qp(qp, solver, options)
        if x is None:  # no (accurate) QP solution: a smaller step, or stop at the current feasible iterate
            failures += 1
            if failures > 3 or problem.hard.all():
                return T, Q, iterations, False, lin
            trust *= 0.25
            lin = linearize(problem, T, Q, trust)
            continue
        failures = 0
        xi, dq = x[:6], x[6:].reshape(model.n_legs, 4)
        dbeta = _step_beta(lin, x)
        accepted = False
        for _ in range(8):
            T_new = retract(T, xi)
            Qs, ok = project(problem, T_new, problem.admissible_beta(lin.beta + dbeta), st.candidates if candidates is None else candidates)
            if ok:
                accepted = True
                break
            xi, dq, dbeta = xi * 0.5, dq * 0.5, dbeta * 0.5
            trust *= 0.5
        if not accepted:
            break
        if trust < MIN_TRUST:  # (steps this much cut back crawl along a limit the linearisation misses: stalled)
            break
        trust = min(1.0, trust * 2.0)
        Q_new = np.clip(Q + dq, model.lower, model.upper)
        Q_new[st.legs] = Qs
        step = max(np.max(np.abs(xi)), np.max(np.abs(Q_new - Q)))
        T, Q = T_new, Q_new
        lin = linearize(problem, T, Q, trust)
        if step < STEP_TOL or (step < CONVERGED_STEP and np.max(np.abs(lin.error)) <= TARGET_TOL):
            break  # (a step this small leaves the next one at the QP's accuracy: SQP converges quadratically)
    return T, Q, iterations, True, lin
