"""Where a solve starts: a configuration that already holds every hard constraint exactly."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..pose import angle_difference, as_transform, compose
from .held import SINGULAR
from .linearization import HeldState
from .terms import ApproachAngle

if TYPE_CHECKING:
    from .problem import BodyPoseProblem

__all__ = ["WARM_JOINT_STEP", "at_target", "warm_start", "feasible_start", "stance_feet"]

#: Largest joint change [rad] between q0 and a warm start at the target that keeps q0's candidate.
WARM_JOINT_STEP = 0.5
#: Approach angles tried (as fractions of the window) when looking for a feasible start.
_START_FRACTIONS = (0.0, 0.25, 0.5, 0.75, 1.0)
#: Approach-angle changes [rad] tried, smallest first, for a leg that leaves its limits at the target.
_NUDGES = np.radians([0.05, -0.05, 0.1, -0.1, 0.2, -0.2, 0.5, -0.5, 1.0, -1.0, 2.0, -2.0, 4.0, -4.0, 8.0, -8.0, 10.0, -10.0])
_NUDGE_STAGES = (_NUDGES[:4], _NUDGES[4:])
_FALLBACK_STAGES = (np.zeros(1), *_NUDGE_STAGES)

Array = NDArray[np.float64]


def stance_feet(problem: BodyPoseProblem, T: Array, Q: Array) -> tuple[Array, Array]:
    """World feet ``(g, 3)`` [m] and approach angles ``(g,)`` [rad] (each to its own surface) of the stance legs of
    joints ``Q (n_legs, 4)`` at body pose ``T``."""
    st = problem.stance
    R, p = T[:3, :3], T[:3, 3]
    beta, _, _ = problem.backend.legs_approach(st.legs, Q[st.legs], st.normals @ R)
    return problem.backend.robot_fk(Q)[st.legs] @ R.T + p, beta


def at_target(problem: BodyPoseProblem, Q: Array, beta: Array, candidates: NDArray[np.intc],
              fallback: Array | None = None) -> HeldState | None:
    """The stance legs at the target pose, each at its approach angle ``beta (g,)`` on its candidate.

    Close to ``Q`` (within :data:`WARM_JOINT_STEP`: a nearby target moves the joints a little, a candidate change
    by far more). A leg that would leave its limits there takes its ``fallback`` angle instead, where given, or
    the nearest angle of ``beta`` (or the fallback) plus the small changes of :data:`_NUDGES` that keeps it inside.
    Returns the held state (stance joints, approach angles, tangents, the room of the limits), or ``None`` where
    some leg has no such solution or a singular self-motion.
    """
    st = problem.stance
    backend = problem.backend
    T = problem.T_target
    margin = problem.joint_margin
    Q0 = Q.take(st.rows, axis=0)
    legs = backend.stance_legs(st.legs, candidates, T, st.points, beta, st.normals, Q0, WARM_JOINT_STEP, margin, np.inf, SINGULAR)
    if legs.count == len(st):  # (the usual case)
        return HeldState(problem, legs.q, legs.beta, legs.tangent, 1.0, {margin: legs.room})
    Qs, ok, tangent, beta_q, _, room, _ = (np.array(a) if isinstance(a, np.ndarray) else a for a in legs)
    base = beta if fallback is None else fallback
    for nudges in _NUDGE_STAGES if fallback is None else _FALLBACK_STAGES:  # the small changes first (the usual ones)
        bad = np.flatnonzero(~ok)
        m = len(nudges)
        trial = problem.admissible_beta(base[bad, None] + nudges).reshape(-1)  # (f m,)
        alt = backend.stance_legs(
            np.repeat(st.legs[bad], m), np.repeat(candidates[bad], m), T, np.repeat(st.points[bad], m, axis=0), trial,
            np.repeat(st.normals[bad], m, axis=0), np.repeat(Q0[bad], m, axis=0), WARM_JOINT_STEP, margin, np.inf, SINGULAR,
        )
        okt = alt.ok.reshape(len(bad), m)
        found = okt.any(axis=1)
        pick = (np.arange(len(bad)) * m + np.argmax(okt, axis=1))[found]  # the smallest change that works
        fixed = bad[found]
        Qs[fixed], tangent[fixed], beta_q[fixed], room[fixed] = alt.q[pick], alt.tangent[pick], alt.beta[pick], alt.room[pick]
        ok[fixed] = True
        if ok.all():
            return HeldState(problem, Qs, beta_q, tangent, 1.0, {margin: room})
    return None


def warm_start(problem: BodyPoseProblem, T0: ArrayLike | None):
    """A warm start ``(T, Q, candidates, held)`` from ``(T0, q0)``, or ``None`` (the full search decides).

    Where the stance legs reach the target pose at ``q0``'s approach angles (made admissible; :func:`at_target`),
    the start is the target itself and ``held`` its held state. Otherwise ``(T0, q0)`` where it already holds
    every hard constraint exactly (feet on their points, approach angles admissible, the stance's candidates).
    """
    if T0 is None or problem.q0 is None:
        return None
    model = problem.model
    st = problem.stance
    T = as_transform(T0, "T0")
    Q = problem.q0
    if not model.within_limits(Q, checked=False).all():
        return None
    feet, beta = stance_feet(problem, T, Q)
    state = at_target(problem, Q, problem.admissible_beta(beta), st.candidates)
    if state is not None:
        Q_target = Q.copy()
        Q_target[st.legs] = state.q
        return problem.T_target, Q_target, st.candidates, state
    if (np.abs(feet - st.points) > 1e-9 / math.sqrt(3.0)).any() or (problem.admissible_beta(beta) != beta).any():
        return None
    legs = problem.backend.stance_legs(st.legs, st.candidates, T, st.points, beta, st.normals, min_conditioning=-np.inf)
    same = legs.ok & (np.abs(angle_difference(legs.q, Q[st.legs])) < 1e-6).all(axis=1)
    return (T, Q.copy(), st.candidates, None) if same.all() else None


def _candidate_bodies(problem: BodyPoseProblem, T0: ArrayLike | None) -> list[Array]:
    """Body poses to try: ``T0``, the target, and the body parallel to the stance's mean surface (yaw from the
    target) where the contacts put it if every stance leg stood in the nominal posture."""
    model = problem.model
    st = problem.stance
    out = [] if T0 is None else [as_transform(T0, "T0")]
    out.append(problem.T_target)
    if len(st):
        n = st.normals.mean(axis=0)
        n /= np.linalg.norm(n)
        x = problem.T_target[:3, 0] - (problem.T_target[:3, 0] @ n) * n
        if np.linalg.norm(x) < 1e-9:
            x = np.cross(np.cross(n, [1.0, 0.0, 0.0]), n) if abs(n[0]) < 0.9 else np.cross(np.cross(n, [0.0, 1.0, 0.0]), n)
        x /= np.linalg.norm(x)
        R = np.column_stack([x, np.cross(n, x), n])
        nominal_feet = problem.backend.robot_fk(model.nominal_robot_q())[st.legs]
        out.append(compose(R, np.mean(st.points - nominal_feet @ R.T, axis=0)))
    return out


def feasible_start(problem: BodyPoseProblem, T0: ArrayLike | None = None):
    """A configuration that holds every hard constraint: ``(T, Q, candidates)`` or ``None``.

    For each body pose of :func:`_candidate_bodies`, every stance leg takes, of a few approach angles across the
    window, the one closest to the :class:`~spidersym.optimize.terms.ApproachAngle` optimum (the window's centre
    without one), on the stance's own candidate where that works within :data:`WARM_JOINT_STEP` of ``q0``, else
    on the candidate inside the limits closest to ``q0`` (without ``q0``: the first in candidate order).
    """
    st = problem.stance
    g = len(st)
    lo, hi = problem.window
    lo, hi = max(lo, -1.5), min(hi, 1.5)
    aim = next((t.beta_opt for t in problem.terms if isinstance(t, ApproachAngle)), 0.5 * (lo + hi))
    betas = np.unique(np.concatenate([[aim], lo + np.array(_START_FRACTIONS) * (hi - lo)]))
    betas = problem.admissible_beta(betas[np.argsort(np.abs(betas - aim), kind="stable")])
    m = len(betas)
    for T in _candidate_bodies(problem, T0):
        legs = problem.backend.stance_legs(
            np.tile(st.legs, m), np.tile(st.candidates, m), T, np.tile(st.points, (m, 1)), np.repeat(betas, g),
            np.tile(st.normals, (m, 1)), min_conditioning=-np.inf,
        )
        ok = legs.ok.reshape(m, g)
        if ok.any(axis=0).all():
            first = np.argmax(ok, axis=0)
            Qs = legs.q.reshape(m, g, 4)[first, np.arange(g)]
            if problem.q0 is None or np.all(np.abs(angle_difference(Qs, problem.q0[st.legs])) < WARM_JOINT_STEP):
                return T, _assemble(problem, Qs), st.candidates
        found = _other_candidates(problem, T, betas)
        if found is not None:
            return (T, *found)
    return None


def _other_candidates(problem: BodyPoseProblem, T: Array, betas: Array):
    """Each stance leg on the candidate inside the limits closest to ``q0`` (or the first), at the first angle of
    ``betas`` where it has one: ``(Q, candidates)`` or ``None``."""
    st = problem.stance
    Qs = np.empty((len(st), 4))
    candidates = np.empty(len(st), dtype=np.intc)
    for i, leg in enumerate(st.legs.tolist()):
        c = problem.backend.contact_ik_candidates(leg, T, st.points[i], betas, st.normals[i])  # (m, 8, ...)
        rows = np.flatnonzero(c.inside.any(axis=1))
        if not len(rows):
            return None
        r = rows[0]
        inside = np.flatnonzero(c.inside[r])
        if problem.q0 is not None:
            dist = np.abs(angle_difference(c.q[r, inside], problem.q0[leg])).max(axis=1)
            pick = int(inside[np.argmin(dist)])
        else:
            pick = int(inside[0])
        Qs[i], candidates[i] = c.q[r, pick], pick
    return _assemble(problem, Qs), candidates


def _assemble(problem: BodyPoseProblem, Qs: Array) -> Array:
    Q = problem.swing_rest.copy()
    Q[problem.stance.rows] = Qs
    return Q
