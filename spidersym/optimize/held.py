"""The body held at its target: the SQP in the stance legs' redundant DOF alone.

With the body pose fixed, a stance leg whose foot stays on its point keeps one DOF, its self-motion, and the
closed-form contact IK parametrises it exactly by the approach angle. The full QP then separates: the body's
increment is fixed, each stance leg's joint increment is ``dq_k = g_k delta_k`` along its self-motion tangent
``g_k = dq_k / d beta_k`` (the null vector of the leg's foot Jacobian, scaled to a unit change of beta), and each
swing leg takes its posture. What remains is the held QP in the increments ``delta`` of the stance approach
angles (:func:`~spidersym.optimize.qp.build_held_qp`); each limit bounds each leg's own increment, so with the
default terms it is separable and solved exactly in closed form.

Its solution is made exact as in the full SQP: every stance leg is put on its point by the contact IK at
``beta_k + delta_k`` (made admissible), on its own candidate; a step whose joints leave their limits is halved.
The iterations stop when the QP asks for no move, or when the step's own linearisation error (the distance of
the exact joints from ``q_k + g_k delta_k``, what the next QP would correct) is below the tolerance.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .linearization import HeldState
from .qp import build_held_qp, solve_held_qp
from .sqp import CONVERGED_STEP

if TYPE_CHECKING:
    from .problem import BodyPoseProblem

__all__ = ["SINGULAR", "HALVINGS", "held_state", "solve_held"]

#: A self-motion whose beta rate is below this fraction of its joints' norm counts as singular.
SINGULAR = 1e-9
#: Halvings of a step whose joints leave their limits before the iterations stop.
HALVINGS = 8

Array = NDArray[np.float64]


def held_state(problem: BodyPoseProblem, Qs: Array, trust: float = 1.0) -> HeldState | None:
    """The held state of stance joints ``Qs (g, 4)`` at the target, or ``None`` where a self-motion is singular."""
    st = problem.stance
    n_body = st.normals @ problem.T_target[:3, :3]
    tangent, beta, conditioning = problem.backend.stance_tangents(st.legs, Qs, n_body)
    if not (conditioning > SINGULAR).all() or not math.isfinite(tangent.sum()):
        return None
    return HeldState(problem, Qs, beta, tangent, trust, {})


def solve_held(problem: BodyPoseProblem, Qs: Array, candidates: NDArray[np.intc], *, start: HeldState | None = None,
               max_iter: int = 50, converged_step: float = CONVERGED_STEP, solver: str = "osqp",
               options: dict | None = None) -> tuple[Array, Array, int] | None:
    """The held SQP; ``Qs (g, 4)`` must hold every hard constraint exactly at ``problem.T_target``.

    Args:
        problem: the problem (with a held form: :attr:`~spidersym.optimize.BodyPoseProblem.held_form`).
        Qs: the stance joints.
        candidates: each stance leg's contact-IK candidate.
        start: the held state at ``Qs`` where already known.
        max_iter: QPs at most.
        converged_step: a step (joints, rad) below this, or a linearisation error below it, ends the iterations.
        solver, options: the QP backend of a coupled held QP (a separable one is solved in closed form).

    Returns:
        ``(Q, beta, iterations)``: the joints (swing legs at their posture, clipped into the limits), the stance
        approach angles [rad] and the QP count; ``None`` where the held problem does not apply (a singular
        self-motion) or a QP has no solution (the caller runs the full SQP).
    """
    T = problem.T_target
    st = problem.stance
    backend = problem.backend
    margin = problem.joint_margin
    state = start if start is not None else held_state(problem, Qs)
    iterations = 0
    beta = None if state is None else state.beta
    while iterations < max_iter:
        iterations += 1
        if state is None:
            return None
        beta, tangent, trust = state.beta, state.tangent, state.trust
        delta = solve_held_qp(build_held_qp(problem, state), solver, options)
        if delta is None:
            return None
        if np.maximum.reduce(np.abs(tangent * delta[:, None]), None) < converged_step:  # the QP keeps this iterate: the optimum
            break
        accepted = full_step = False
        for attempt in range(HALVINGS):
            new_beta = problem.admissible_beta(beta + delta)
            legs = backend.stance_legs(st.legs, candidates, T, st.points, new_beta, st.normals, margin=margin,
                                       min_conditioning=-np.inf)
            if legs.ok.all():  # (reached and inside the limits; the conditioning is checked below)
                accepted, full_step = True, attempt == 0
                break
            delta = delta * 0.5
            trust *= 0.5
        if not accepted:
            break
        step = np.abs(legs.q - Qs).max()
        # what the next QP would correct after a full step: the exact joints' distance from the linear prediction
        error = np.abs(legs.q - Qs - tangent * (new_beta - beta)[:, None]).max() if full_step else np.inf
        Qs, beta = legs.q, new_beta
        if step < converged_step or error < converged_step:
            break
        good = (legs.conditioning > SINGULAR).all() and math.isfinite(legs.tangent.sum())
        state = HeldState(problem, Qs, legs.beta, legs.tangent, trust, {margin: legs.room}) if good else None
    Q = problem.swing_rest.copy()
    Q[st.rows] = Qs
    return Q, beta, iterations
