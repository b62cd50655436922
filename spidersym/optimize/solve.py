"""Sequential QP for a body-pose target, every stance leg's redundant DOF resolved over all legs.

Each iteration linearises the kinematics (:func:`~spidersym.optimize.problem.linearize`), builds a QP
(:func:`~spidersym.optimize.qp.build_qp`) and solves it (OSQP through qpsolvers by default). The step
is then made exact: the body moves by the QP's tangent increment, and every stance leg is put back on
its contact point by the closed-form contact IK, at the QP's predicted approach angle clipped into the
window, on the leg's own IK branch (no knee flips). A step whose exact joints leave their limits is
refused and the trust region shrinks. So every iterate, and the result, holds the hard constraints
exactly: feet on their points (to rounding), joints inside their limits, approach angles inside the
window.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from enum import Enum
from functools import cache, cached_property

import numpy as np
import qpsolvers
from numpy.typing import ArrayLike, NDArray

from .. import numeric
from ..errors import SolverError
from ..kinematics.ik import Branch
from ..model import N_LEGS, SpiderModel
from ..plane import Plane
from ..pose import angle_difference, as_transform, difference, make_transform, retract, transform_to_pose
from .problem import COMPONENTS, BodyPoseProblem, Weights, engine, linearize
from .qp import LIMIT_MARGIN, TRUST, build_qp
from .redundancy import SINGULAR, solve_held
from .workspace import QPWorkspace

__all__ = ["Status", "BodyPoseResult", "solve_body_pose", "feasible_start"]

#: Target residual [m, rad] below which a pose counts as met.
TARGET_TOL = 1e-7
#: Within this of the target [m, rad] the target is tried as a hard constraint from the start.
NEAR = 0.02
#: Largest joint change [rad] between q0 and the warm start at the target that keeps q0's branch.
WARM_JOINT_STEP = 0.5
#: With the target met, a step below this [m, rad] ends the iterations.
CONVERGED_STEP = 1e-6
#: An SQP step below this [m, rad] ends the iterations (the QP's own accuracy is ~1e-9).
STEP_TOL = 1e-9


class Status(Enum):
    """Outcome of :func:`solve_body_pose`."""

    OPTIMAL = "optimal"
    TARGET_UNREACHABLE = "target_unreachable"
    INFEASIBLE = "infeasible"


@dataclass(frozen=True)
class BodyPoseResult:
    """The solution of a body-pose problem.

    Attributes:
        status: optimal (target met), target_unreachable (the nearest feasible pose) or infeasible.
        T_world_body: the body pose (4x4); ``pose`` gives it as ZYZ ``(x, y, z, phi_B, theta_B, psi_B)``.
        q: (8, 4) joints [rad].
        approach: (8,) approach angles to the substrate [rad] (NaN for swing legs).
        stance: stance leg names.
        iterations: SQP iterations (QPs solved).
        solve_time: wall time [s].
        problem: the validated problem.

    ``residuals`` and ``active`` are computed on first access.
    """

    status: Status
    T_world_body: NDArray[np.float64]
    q: NDArray[np.float64]
    approach: NDArray[np.float64]
    stance: tuple[str, ...]
    iterations: int
    solve_time: float
    problem: BodyPoseProblem = field(repr=False)

    @cached_property
    def residuals(self) -> dict[str, float]:
        """Target position/orientation error [m, rad], max stance foot error [m] (from the forward
        kinematics of ``q`` at ``T_world_body``), approach window violation [rad], joint limit violation
        [rad] (0 when inside)."""
        problem = self.problem
        model = problem.model
        e = difference(problem.T_target, self.T_world_body)
        stance = list(problem.stance)
        lo, hi = problem.beta_window
        beta = self.approach[stance]
        window = float(np.max(np.maximum(lo - beta, beta - hi), initial=0.0))
        R, p = self.T_world_body[:3, :3], self.T_world_body[:3, 3]
        feet = model.robot_fk(self.q)[stance, :3, 3] @ R.T + p
        d = feet - problem.contacts
        return {
            "target_position": float(np.linalg.norm(e[:3])),
            "target_orientation": float(np.linalg.norm(e[3:])),
            "foot": float(np.sqrt(np.max(np.einsum("ij,ij->i", d, d), initial=0.0))),
            "approach_window": max(window, 0.0),
            "joint_limits": float(max(-model.limit_margin(self.q).min(), 0.0)),
        }

    @cached_property
    def active(self) -> list[str]:
        """Names of the active constraints (within 1e-6), e.g. ``"L1.theta3 upper"``, ``"R2.beta lower"``, ``"hard x"``."""
        problem = self.problem
        model = problem.model
        Q = self.q
        out = [
            f"{model.leg_names[k]}.theta{j + 1} {side}"
            for side, gap in (("lower", Q - model.lower), ("upper", model.upper - Q))
            for k, j in zip(*np.nonzero(gap < 1e-6))
        ]
        lo, hi = problem.beta_window
        for k in problem.stance:
            if self.approach[k] - lo < 1e-6:
                out.append(f"{model.leg_names[k]}.beta lower")
            if hi - self.approach[k] < 1e-6:
                out.append(f"{model.leg_names[k]}.beta upper")
        out += [f"hard {COMPONENTS[i]}" for i in np.flatnonzero(problem.hard)]
        return out

    @property
    def pose(self) -> NDArray[np.float64]:
        """The body pose as ZYZ ``(x, y, z, phi_B, theta_B, psi_B)`` [m, rad]."""
        return transform_to_pose(self.T_world_body)

    def to_dict(self) -> dict:
        """JSON-ready form (radians, metres)."""
        names = self.problem.model.leg_names
        return {
            "status": self.status.value,
            "pose": self.pose.tolist(),
            "T_world_body": self.T_world_body.tolist(),
            "q": {names[k]: self.q[k].tolist() for k in range(N_LEGS)},
            "approach": {names[k]: (None if np.isnan(self.approach[k]) else float(self.approach[k])) for k in range(N_LEGS)},
            "stance": list(self.stance),
            "iterations": self.iterations,
            "residuals": self.residuals,
            "active": self.active,
            "solve_time": self.solve_time,
        }


def _project(
    problem: BodyPoseProblem, T: NDArray[np.float64], betas: NDArray[np.float64], branches: Sequence[int]
) -> tuple[NDArray[np.float64], bool]:
    """Stance joints (g, 4) from the contact IK at body pose ``T``; ok = valid and inside the limits."""
    model = problem.model
    if not any(branches):  # every leg on branch 0 (the usual case): one call of the generated C
        q, valid = engine(model).contact_ik_legs(problem.stance, T, problem.contacts, betas, problem.substrate.n)
        return q, bool(valid.all()) and bool(model.within_limits(q, checked=False).all())
    g = len(problem.stance)
    out = np.empty((g, 4))
    ok = True
    for br in sorted(set(branches)):
        idx = [i for i in range(g) if branches[i] == br]
        legs = np.array(problem.stance)[idx]
        if br == 0:  # the generated C (or its NumPy twin)
            q, valid = engine(model).contact_ik_legs(legs, T, problem.contacts[idx], betas[idx], problem.substrate.n)
        else:
            res = numeric.contact_ik_fn(br)(
                T.reshape(16, order="F"), model.mount_angles_array[legs], problem.contacts[idx], betas[idx],
                problem.substrate.n, model.lengths,
            )
            q, valid = res["q"], res["valid"][..., 0] > 0.5
        out[idx] = q
        ok = ok and bool(np.all(valid))
    return out, ok and bool(model.within_limits(out, checked=False).all())


@cache
def _names(model: SpiderModel, legs: tuple[int, ...]) -> tuple[str, ...]:
    return tuple(model.leg_names[k] for k in legs)


#: Approach angles are set this far inside the window [rad], so that rounding keeps them inside.
WINDOW_EPS = 1e-12
#: Approach angles tried (as fractions of the window) when looking for a feasible start.
_START_FRACTIONS = (0.0, 0.25, 0.5, 0.75, 1.0)


def _all_branches(problem: BodyPoseProblem, T: NDArray[np.float64], betas: NDArray[np.float64]):
    """Contact IK of every stance leg on every branch at approach angles ``betas`` (m, g):
    ``q (4, m, g, 4)`` and ``ok (4, m, g)`` (valid and inside the limits)."""
    model = problem.model
    legs = np.array(problem.stance)
    qs, oks = [], []
    theta0 = np.broadcast_to(model.mount_angles_array[legs], betas.shape)
    points = np.broadcast_to(problem.contacts, betas.shape + (3,))
    for br in Branch:
        res = numeric.contact_ik_fn(br.index)(
            T.reshape(16, order="F"), theta0, points, betas, problem.substrate.n, model.lengths
        )
        qs.append(res["q"])
        oks.append((res["valid"][..., 0] > 0.5) & model.within_limits(res["q"]))
    return np.array(qs), np.array(oks)


#: Approach-angle changes [rad] tried, smallest first, for a warm-started leg that leaves its limits at the target.
_NUDGES = np.radians([0.05, -0.05, 0.1, -0.1, 0.2, -0.2, 0.5, -0.5, 1.0, -1.0, 2.0, -2.0, 4.0, -4.0, 8.0, -8.0, 10.0, -10.0])
_NUDGE_STAGES = (_NUDGES[:4], _NUDGES[4:])
_FALLBACK_STAGES = (np.zeros(1), *_NUDGE_STAGES)


def at_target(problem: BodyPoseProblem, Q: NDArray[np.float64], beta: NDArray[np.float64],
              fallback: NDArray[np.float64] | None = None):
    """The stance legs at the target pose, each at its approach angle ``beta (g,)``.

    Branch 0, close to ``Q`` (within :data:`WARM_JOINT_STEP`: a nearby target moves the joints a little,
    a branch change moves them by far more). A leg that would leave its limits there (a leg at a limit
    as the body moves on) takes its ``fallback`` angle (g,) instead, where given, or else the nearest
    approach angle of :data:`_NUDGES` from it (from ``beta`` without a fallback) inside the window that
    keeps it inside. Returns ``(Qs (g, 4), beta (g,), tangent (g, 4), room (g, 2))`` (the stance joints,
    their approach angles, self-motion tangents and the room of the held-pose QP, see
    :func:`~spidersym.optimize.redundancy.reduced_qp`), or ``None`` where some leg has no such
    solution or a singular self-motion.
    """
    model = problem.model
    kin = engine(model)
    stance = problem.stance
    n = problem.substrate.n
    Q0 = Q[stance, :]
    legs = kin.stance_legs(stance, problem.T_target, problem.contacts, beta, n, Q0, WARM_JOINT_STEP, LIMIT_MARGIN, TRUST.joints, SINGULAR)
    if legs.count == len(stance):  # (the usual case)
        return legs.q, legs.beta, legs.tangent, legs.room
    Qs, ok, tangent, beta_q, _, room, _ = legs
    lo, hi = problem.beta_window
    base = beta if fallback is None else fallback
    for nudges in _NUDGE_STAGES if fallback is None else _FALLBACK_STAGES:  # the small changes first (the usual ones)
        bad = np.flatnonzero(~ok)
        m = len(nudges)
        trial = into_window(problem, base[bad, None] + nudges).reshape(-1)  # (f m,)
        alt = kin.stance_legs(
            np.repeat(np.asarray(stance)[bad], m), problem.T_target, np.repeat(problem.contacts[bad], m, axis=0), trial, n,
            np.repeat(Q0[bad], m, axis=0), WARM_JOINT_STEP, LIMIT_MARGIN, TRUST.joints, SINGULAR,
        )
        okt = alt.ok.reshape(len(bad), m)
        found = okt.any(axis=1)
        pick = (np.arange(len(bad)) * m + np.argmax(okt, axis=1))[found]  # the smallest change of approach angle that works
        fixed = bad[found]
        Qs[fixed], tangent[fixed], beta_q[fixed], room[fixed] = alt.q[pick], alt.tangent[pick], alt.beta[pick], alt.room[pick]
        ok[fixed] = True
        if ok.all():
            return Qs, beta_q, tangent, room
    return None


def solver_opts(solver: str, options: Mapping | None) -> dict:
    """The QP backend's options: OSQP to 1e-9 with polishing by default, then ``options``."""
    opts = {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iter": 10000, "polish": True} if solver == "osqp" else {}
    opts.update(options or {})
    return opts


def stance_feet(problem: BodyPoseProblem, T: NDArray[np.float64], Q: NDArray[np.float64]):
    """World feet ``(g, 3)`` [m] and approach angles ``(g,)`` [rad] of the stance legs of joints ``Q (8, 4)``
    at body pose ``T``."""
    Tb, _ = engine(problem.model).robot_kinematics(Q)
    stance = list(problem.stance)
    R, p = T[:3, :3], T[:3, 3]
    a = Tb[stance, :3, 0] @ R.T
    return Tb[stance, :3, 3] @ R.T + p, np.arcsin(np.clip(-(a @ problem.substrate.n), -1.0, 1.0))


def into_window(problem: BodyPoseProblem, beta: NDArray[np.float64]) -> NDArray[np.float64]:
    """Approach angles clipped into the window, :data:`WINDOW_EPS` inside it."""
    lo, hi = problem.beta_window
    return np.minimum(np.maximum(beta, lo + WINDOW_EPS), hi - WINDOW_EPS)


def _warm_start(problem: BodyPoseProblem, T0: ArrayLike | None):
    """A warm start ``(T, Q, branches)`` from ``(T0, q0)``, or ``None`` (the full search decides).

    When the stance legs reach the target pose at ``q0``'s approach angles (clipped into the window;
    :func:`at_target`), the start is the target itself. Otherwise ``(T0, q0)``, when they already hold
    every hard constraint exactly (feet on their points, approach angles in the window, branch 0).
    """
    if T0 is None or problem.q0 is None:
        return None
    model = problem.model
    T = as_transform(T0, "T0")
    Q = problem.q0
    stance = list(problem.stance)
    if not model.within_limits(Q, checked=False).all():
        return None
    feet, beta = stance_feet(problem, T, Q)
    lo, hi = problem.beta_window
    branches = [0] * len(stance)
    # the target itself, each stance leg at q0's approach angle (into the window: a leg touching down
    # comes with the approach angle of its swing's end)
    found = at_target(problem, Q, into_window(problem, beta))
    if found is not None:
        Q_target = Q.copy()
        Q_target[stance] = found[0]
        return problem.T_target, Q_target, branches
    if (np.abs(feet - problem.contacts) > 1e-9 / math.sqrt(3.0)).any() or (beta < lo).any() or (beta > hi).any():
        return None
    q, valid = engine(model).contact_ik_legs(stance, T, problem.contacts, beta, problem.substrate.n)
    same = valid & (np.abs(angle_difference(q, Q[stance])) < 1e-6).all(axis=1)
    if not same.all():
        return None
    return T, Q.copy(), branches


def feasible_start(problem: BodyPoseProblem, T0: ArrayLike | None = None):
    """A configuration that holds every hard constraint: ``(T, Q, branches)`` or ``None``.

    Body poses tried, in order: ``T0``, the target, and a body parallel to the substrate (yaw from
    the target) placed where the contacts put it if every stance leg stood in the nominal posture.
    For each, every stance leg takes the approach angle closest to ``beta_opt`` (of a few across the
    window) and the valid branch inside the limits closest to ``q0`` (without ``q0``: the first in
    the standard order).
    """
    model = problem.model
    n = problem.substrate.n
    candidates = [] if T0 is None else [as_transform(T0, "T0")]
    candidates.append(problem.T_target)
    g = len(problem.stance)
    if g:
        x = problem.T_target[:3, 0] - (problem.T_target[:3, 0] @ n) * n
        if np.linalg.norm(x) < 1e-9:
            x = problem.substrate.uphill
        x /= np.linalg.norm(x)
        R = np.column_stack([x, np.cross(n, x), n])
        nominal_feet = model.robot_fk(model.nominal_robot_q())[list(problem.stance), :3, 3]
        centre = np.mean(problem.contacts - nominal_feet @ R.T, axis=0)
        candidates.append(make_transform(R, centre))
    lo, hi = problem.beta_window[0] + WINDOW_EPS, problem.beta_window[1] - WINDOW_EPS
    fractions = np.array(_START_FRACTIONS)
    betas = np.unique(np.concatenate([[problem.beta_opt], lo + fractions * (hi - lo)]))
    betas = betas[np.argsort(np.abs(betas - problem.beta_opt), kind="stable")]
    grid = np.repeat(betas[:, None], g, axis=1)  # (m, g)
    legs = np.array(problem.stance)
    for T in candidates:
        # branch 0 (facing, knee up: the nominal posture's) first, through the fast kinematics
        q0s, v0 = engine(model).contact_ik_legs(
            np.tile(legs, len(betas)), T, np.tile(problem.contacts, (len(betas), 1)), grid.ravel(), n
        )
        q0s = q0s.reshape(len(betas), g, 4)
        ok0 = v0.reshape(len(betas), g) & model.within_limits(q0s)
        if ok0.any(axis=0).all():
            first = [int(np.flatnonzero(ok0[:, i])[0]) for i in range(g)]
            Qs = np.array([q0s[first[i], i] for i in range(g)])
            near = problem.q0 is None or np.all(np.abs(angle_difference(Qs, problem.q0[list(problem.stance)])) < WARM_JOINT_STEP)
            if near:
                return T, _assemble(problem, Qs), [0] * g
        qs, oks = _all_branches(problem, T, grid)  # (4, m, g, 4), (4, m, g)
        if not oks.any(axis=(0, 1)).all():
            continue
        Qs = np.empty((g, 4))
        branches = []
        for i in range(g):
            m_idx = int(np.flatnonzero(oks[:, :, i].any(axis=0))[0])  # the beta closest to the optimum
            ok_b = oks[:, m_idx, i]
            if problem.q0 is not None:
                dist = np.abs(angle_difference(qs[:, m_idx, i], problem.q0[problem.stance[i]])).max(axis=-1)
                dist[~ok_b] = np.inf
                br = int(np.argmin(dist))
            else:
                br = int(np.flatnonzero(ok_b)[0])
            branches.append(br)
            Qs[i] = qs[br, m_idx, i]
        return T, _assemble(problem, Qs), branches
    return None


def _assemble(problem: BodyPoseProblem, Qs: NDArray[np.float64]) -> NDArray[np.float64]:
    Q = np.clip(problem.swing_posture.copy(), problem.model.lower, problem.model.upper)
    Q[list(problem.stance)] = Qs
    return Q


def _result(problem, status, T, Q, beta, iterations, start, stance_only: bool = False) -> BodyPoseResult:
    """The result; ``beta`` are the approach angles of every leg (8,) (stance ones are reported), or
    with ``stance_only`` of the stance legs (g,)."""
    stance = problem.stance
    approach = np.full(N_LEGS, np.nan)
    approach[stance,] = beta if stance_only else beta[stance,]
    return BodyPoseResult(
        status=status,
        T_world_body=T,
        q=Q,
        approach=approach,
        stance=_names(problem.model, stance),
        iterations=iterations,
        solve_time=time.perf_counter() - start,
        problem=problem,
    )


def _sqp(problem: BodyPoseProblem, T, Q, branches, solver, opts, max_iter, target_tol, workspace=None):
    """SQP iterations from a feasible ``(T, Q)``; every accepted iterate is exactly feasible.

    Returns ``(T, Q, iterations, solved, lin)``; ``solved`` is False when a QP had no solution; ``lin``
    is the linearisation at the returned iterate.
    """
    model = problem.model
    n = problem.substrate.n
    trust = TRUST
    stance = list(problem.stance)
    lo_b, hi_b = problem.beta_window
    lin = linearize(model, T, Q, n)
    iterations = 0
    failures = 0
    for iterations in range(1, max_iter + 1):
        if target_tol >= 0 and np.max(np.abs(difference(problem.T_target, T))) <= target_tol:
            break
        sparse_qp = solver in qpsolvers.sparse_solvers and workspace is None
        qp = build_qp(problem, T, Q, lin, trust, sparse_matrices=sparse_qp)
        try:
            with warnings.catch_warnings():  # an inaccurate QP is handled below
                warnings.simplefilter("ignore")
                sol = workspace.solve(qp) if workspace is not None else qpsolvers.solve_problem(qp, solver=solver, **opts)
        except Exception as exc:  # backend errors become ours
            raise SolverError(f"QP solver {solver} failed: {exc}", problem=qp) from exc
        if not sol.found or sol.x is None:
            # no (accurate) QP solution: a smaller step, or stop at the current feasible iterate
            failures += 1
            if failures > 3 or problem.hard.all():
                return T, Q, iterations, False, lin
            trust = trust.scaled(0.25)
            continue
        failures = 0
        xi = sol.x[:6]
        dq = sol.x[6:].reshape(N_LEGS, 4)
        # predicted approach angles, clipped into the window
        st = np.array(stance, dtype=int)
        step_k = np.concatenate([np.broadcast_to(xi, (len(st), 6)), dq[st]], axis=1)  # (g, 10)
        dbeta = -np.einsum("i,kij,kj->k", n, lin.Ja[st], step_k) / np.maximum(np.cos(lin.beta[st]), 1e-9)
        accepted = False
        for _ in range(8):
            T_new = retract(T, xi)
            Qs, ok = _project(problem, T_new, np.clip(lin.beta[stance] + dbeta, lo_b + WINDOW_EPS, hi_b - WINDOW_EPS), branches)
            if ok:
                accepted = True
                break
            xi, dq, dbeta = xi * 0.5, dq * 0.5, dbeta * 0.5
            trust = trust.scaled(0.5)
        if not accepted:
            break
        if trust.translation < TRUST.translation:
            trust = trust.scaled(2.0)
        Q_new = np.clip(Q + dq, model.lower, model.upper)
        Q_new[stance] = Qs
        step = max(np.max(np.abs(xi)), np.max(np.abs(Q_new - Q)))
        T, Q = T_new, Q_new
        lin = linearize(model, T, Q, n)
        if step < STEP_TOL or (step < CONVERGED_STEP and np.max(np.abs(difference(problem.T_target, T))) <= TARGET_TOL):
            break  # (a step this small leaves the next one at the QP's accuracy: SQP converges quadratically)
    return T, Q, iterations, True, lin


def solve_body_pose(
    model: SpiderModel,
    target: ArrayLike,
    contacts: Mapping,
    *,
    substrate: Plane,
    q0: ArrayLike | None = None,
    T0: ArrayLike | None = None,
    beta_window: Sequence[float] = (np.radians(25.0), np.radians(35.0)),
    beta_opt: float = np.radians(30.0),
    hard: Sequence[str] = (),
    weights: Weights | None = None,
    swing_targets: Mapping | None = None,
    swing_posture: ArrayLike | None = None,
    solver: str = "osqp",
    max_iter: int = 50,
    target_tol: float = TARGET_TOL,
    solver_options: Mapping | None = None,
    workspace: QPWorkspace | None = None,
    reduced: bool = True,
) -> BodyPoseResult:
    """The body pose closest to ``target`` with every leg's joints, holding the stance feet.

    Args:
        model: the robot model.
        target: body pose, 4x4 ``T_world_body`` or ZYZ 6-vector [m, rad].
        contacts: stance leg (index or name) -> contact point on the substrate, world frame [m].
        substrate: the plane the stance feet are on.
        q0: (8, 4) current joints [rad]: IK branches are kept, swing legs stay near them.
        T0: current body pose (warm start); default: start from the target.
        beta_window: hard (low, high) window of the stance approach angle [rad], default 25–35 deg.
        beta_opt: the approach angle aimed at (soft) [rad], default 30 deg.
        hard: target components held exactly, names from ``("x", "y", "z", "rx", "ry", "rz")``.
        weights: objective weights (:class:`~spidersym.optimize.Weights`).
        swing_targets: swing leg -> world point its foot follows (soft).
        swing_posture: (4,) or (8, 4) posture of the swing legs (default ``q0`` or nominal).
        solver: any qpsolvers backend name (default ``"osqp"``).
        max_iter: SQP iterations at most.
        target_tol: target residual [m, rad] that counts as met.
        solver_options: extra keyword arguments for the QP solver.
        workspace: a :class:`~spidersym.optimize.QPWorkspace` to keep OSQP set up between calls (solves
            the same QPs with OSQP directly instead of through qpsolvers; for repeated nearby solves).
        reduced: when the start is the target itself (a warm start that reaches it, the per-tick case)
            and there are no swing targets, solve the QP in the stance legs' redundant DOF alone
            (:mod:`spidersym.optimize.redundancy`: one variable per stance leg, the same optimum);
            ``False``: always the full QP over body and joints.

    Returns:
        A :class:`BodyPoseResult`; an unreachable target is a status, not an exception.

    Raises:
        ValidationError, ContactError: bad input (NaN, non-unit normal, unknown leg, a contact off the
            substrate, fewer than 3 stance legs without a fully hard pose).
        SolverError: the QP backend failed where a step must exist.
    """
    start = time.perf_counter()
    problem = BodyPoseProblem.create(
        model, target, contacts, substrate=substrate, q0=q0, beta_window=beta_window, beta_opt=beta_opt,
        hard=hard, weights=weights, swing_targets=swing_targets, swing_posture=swing_posture,
    )
    if solver not in qpsolvers.available_solvers:
        raise SolverError(f"QP solver {solver!r} is not available; installed: {', '.join(qpsolvers.available_solvers)}")
    n = problem.substrate.n
    init = _warm_start(problem, T0) or feasible_start(problem, T0)
    if init is None:
        T = problem.T_target
        Q = np.array(problem.swing_posture)
        return _result(problem, Status.INFEASIBLE, T, Q, linearize(model, T, Q, n).beta, 0, start)
    T, Q, branches = init
    opts = solver_opts(solver, solver_options)
    # 1. the target first: the soft terms that compete with it (approach optimum, swing targets) are
    #    scaled down; 2. if it is met, it is held (every component hard) while those terms are optimised.
    #    Near the target (the warm-started, per-tick case) both happen at once: the target as hard
    #    equalities from the start; if that QP has no solution, the two stages run in turn.
    w = problem.weights
    held = replace(problem, hard=np.ones(6, dtype=bool))
    if reduced and T is problem.T_target and not problem.swing_targets:
        # the start is the target itself: only the stance legs' redundant DOF remain (the reduced QP)
        out = solve_held(held, Q[problem.stance, :], branches, _project, solver=solver, opts=opts, max_iter=max_iter, workspace=workspace,
                         converged_step=CONVERGED_STEP, window_eps=WINDOW_EPS, margin=LIMIT_MARGIN, trust=TRUST.joints)
        if out is not None:
            Q, beta, iterations = out
            return _result(problem, Status.OPTIMAL, T, Q, beta, iterations, start, stance_only=True)
    iterations = 0
    if np.max(np.abs(difference(problem.T_target, T))) <= NEAR:
        T, Q, iterations, solved, lin = _sqp(held, T, Q, branches, solver, opts, max_iter, -1.0, workspace)
        met = solved and np.max(np.abs(difference(problem.T_target, T))) <= target_tol
    else:
        met = False
    if not met:
        priority = replace(problem, weights=replace(w, approach=w.approach * 1e-6, swing_target=w.swing_target * 1e-6))
        T, Q, it1, _, lin = _sqp(priority, T, Q, branches, solver, opts, max_iter, target_tol, workspace)
        iterations += it1
        met = np.max(np.abs(difference(problem.T_target, T))) <= target_tol
        if met and not problem.hard.all():
            T, Q, it2, _, lin = _sqp(held, T, Q, branches, solver, opts, max_iter, -1.0, workspace)
            iterations += it2
    e = difference(problem.T_target, T)
    status = Status.OPTIMAL if np.max(np.abs(e)) <= target_tol else Status.TARGET_UNREACHABLE
    return _result(problem, status, T, Q, lin.beta, iterations, start)
