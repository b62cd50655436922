"""``solve_body_pose``: the body pose closest to a target with every stance foot held, the redundancy resolved.

Every iterate, and the result, holds the hard constraints exactly: feet on their points (to rounding), joints
inside their limits, approach angles inside the window. The target comes first (the secondary terms scaled
down); once it is met it is held while they are optimised. From a start at the target itself (a warm start
that reaches it) only the stance legs' redundant DOF remain: the held QP (:mod:`~spidersym.optimize.held`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..backends import Backend
from ..errors import ValidationError
from ..model import SpiderModel
from ..pose import difference
from ..stance import Stance
from ..surfaces import Surface
from .held import held_state, solve_held
from .linearization import linearize
from .osqp_session import QPWorkspace
from .problem import BodyPoseProblem
from .qp import check_solver
from .result import BodyPoseResult, Status
from .sqp import TARGET_TOL, sqp
from .start import feasible_start, warm_start
from .target_scan import TargetScan, scan_target
from .terms import Limit, Term

__all__ = ["solve_body_pose", "solve_problem", "solver_options", "check_iterations", "result_of", "NEAR", "PRIORITY",
           "MAX_ITER"]

#: Within this of the target [m, rad] the target is held as a hard constraint from the start.
NEAR = 0.02
#: The secondary terms' scale while the target has priority.
PRIORITY = 1e-6
#: The most SQP iterations a solve may be given (a default solve takes a few; 50 is the default cap).
MAX_ITER = 10_000


def check_iterations(max_iter: int, target_tol: float = TARGET_TOL) -> None:
    """Raise :class:`~spidersym.ValidationError` unless ``max_iter`` is an integer in ``1 .. MAX_ITER`` and
    ``target_tol`` a finite positive residual [m, rad]."""
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or not 1 <= max_iter <= MAX_ITER:
        raise ValidationError(f"max_iter must be an integer from 1 to {MAX_ITER:,}, got {max_iter!r}")
    if isinstance(target_tol, bool) or not isinstance(target_tol, (int, float, np.floating, np.integer)) \
            or not math.isfinite(target_tol) or target_tol <= 0:
        raise ValidationError(f"target_tol must be a finite positive residual [m, rad] (e.g. {TARGET_TOL:g}), got {target_tol!r}")


def solver_options(solver: str, options: Mapping | None) -> dict:
    """The QP backend's options: OSQP to 1e-9 with polishing by default, then ``options``."""
    opts = {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iter": 10000, "polishing": True} if solver == "osqp" else {}
    opts.update(options or {})
    return opts


def result_of(problem: BodyPoseProblem, status: Status, T, Q, beta, candidates, iterations: int, start: float,
              reason: str = "", *, approach=None) -> BodyPoseResult:
    """The result; ``beta`` the stance legs' approach angles ``(g,)`` in the stance's order (or ``approach``: every
    leg's, NaN for the swing legs). A limit's violation the QP cannot express
    (:meth:`~spidersym.optimize.terms.Limit.violation`) makes it infeasible, with the reason."""
    if status is not Status.INFEASIBLE:
        for lim in problem.checked_limits:
            why = lim.violation(problem, T, Q)
            if why:
                status, reason = Status.INFEASIBLE, why
                break
    if approach is None:
        approach = np.empty(problem.model.n_legs)
        approach.fill(np.nan)
        approach[problem.stance.rows] = beta
    cands = candidates if type(candidates) is np.ndarray and candidates.dtype == np.intc else np.asarray(candidates, dtype=np.intc)
    return BodyPoseResult(status, T, Q, approach, cands, problem.stance_names, iterations,
                          time.perf_counter() - start, problem, reason)


def solve_problem(problem: BodyPoseProblem, *, T0: ArrayLike | None = None, solver: str = "osqp", options: Mapping | None = None,
                  max_iter: int = 50, target_tol: float = TARGET_TOL, workspace: QPWorkspace | None = None,
                  reduced: bool = True, start: float | None = None) -> BodyPoseResult:
    """:func:`solve_body_pose` of a problem already validated (see there for the arguments)."""
    start = time.perf_counter() if start is None else start
    check_solver(solver)
    opts = solver_options(solver, options)
    st = problem.stance
    init = warm_start(problem, T0) or feasible_start(problem, T0)
    if init is None:
        scan = scan_target(problem)
        if not scan.ok:
            T, Q = problem.T_target, np.array(problem.swing_rest)
            reason = ("no body pose holds every stance foot on its point inside the joint limits and the approach "
                      f"window ({scan.certificate(problem)})")
            return result_of(problem, Status.INFEASIBLE, T, Q, linearize(problem, T, Q).beta, st.candidates, 0, start, reason)
        if problem.target_first:  # (the target itself holds the stance, at angles the few of feasible_start missed)
            return _from_target(problem, scan, 0, start, solver=solver, options=opts, max_iter=max_iter, reduced=reduced)
        init = (problem.T_target, _with_stance(problem, scan.q), scan.candidates)  # (the start of the trade-off)
    T, Q, candidates = init[:3]
    held_start = init[3] if len(init) > 3 else None
    held = problem.held()
    if reduced and T is problem.T_target and held.held_form:  # the start is the target: only the redundancy remains
        out = solve_held(held, Q[st.legs], candidates, start=held_start, max_iter=max_iter, solver=solver, options=opts)
        if out is not None:
            Q, beta, iterations = out
            return result_of(problem, Status.OPTIMAL, T, Q, beta, candidates, iterations, start)
    iterations, met = 0, False
    run = dict(solver=solver, options=opts, max_iter=max_iter, workspace=workspace)
    if problem.target_first and np.max(np.abs(difference(problem.T_target, T))) <= NEAR:  # near the target: held from the start
        T, Q, iterations, solved, lin = sqp(held, T, Q, candidates, target_tol=-1.0, **run)
        met = solved and np.max(np.abs(lin.error)) <= target_tol
    if not met:
        stop = target_tol if problem.target_first else -1.0  # (a term competing with the target: to the trade-off)
        T, Q, it1, _, lin = sqp(problem.with_priority(PRIORITY), T, Q, candidates, target_tol=stop, **run)
        iterations += it1
        met = np.max(np.abs(lin.error)) <= target_tol
        if met and not problem.hard.all() and problem.target_first:
            T, Q, it2, _, lin = sqp(held, T, Q, candidates, target_tol=-1.0, **run)
            iterations += it2
    lin = linearize(problem, T, Q)
    if np.max(np.abs(lin.error)) <= target_tol:
        return result_of(problem, Status.OPTIMAL, T, Q, lin.beta, candidates, iterations, start)
    return _unreachable(problem, T, Q, lin.beta, candidates, iterations, start, solver=solver, options=opts,
                        max_iter=max_iter, target_tol=target_tol, reduced=reduced)


def _unreachable(problem: BodyPoseProblem, T, Q, beta, candidates, iterations: int, start: float, *, solver: str,
                 options: dict, max_iter: int, target_tol: float, reduced: bool) -> BodyPoseResult:
    """The SQP stopped short of the target: the target itself where :func:`scan_target` finds that it holds the
    stance (the restart, in the iterations of ``max_iter`` left), else the nearest pose found, its reason the
    limit that binds at the target."""
    scan = scan_target(problem)
    if scan.ok and problem.target_first and iterations < max_iter:
        out = _from_target(problem, scan, iterations, start, solver=solver, options=options,
                           max_iter=max_iter - iterations, reduced=reduced)
        if out.status is Status.OPTIMAL and np.max(np.abs(difference(problem.T_target, out.T_world_body))) <= target_tol:
            return out
        reason = out.reason or "the target holds every stance foot, but the solve from there did not converge"
    elif scan.ok and problem.target_first:
        reason = f"the target holds every stance foot, but the {max_iter} iterations of max_iter ended first"
    elif scan.ok:
        reason = "the target holds every stance foot; a term competing with the target keeps the solution from it"
    else:
        reason = scan.certificate(problem)
    return result_of(problem, Status.TARGET_UNREACHABLE, T, Q, beta, candidates, iterations, start, reason)


def _from_target(problem: BodyPoseProblem, scan: TargetScan, iterations: int, start: float, *, solver: str,
                 options: dict, max_iter: int, reduced: bool) -> BodyPoseResult:
    """The solve restarted at the target, each stance leg at its angle and candidate of ``scan``: the held QP (or
    the SQP with the target held) resolves the redundancy."""
    held = problem.held()
    Q = _with_stance(problem, scan.q)
    candidates = scan.candidates
    if reduced and held.held_form:
        state = held_state(held, scan.q)
        out = None if state is None else solve_held(held, scan.q, candidates, start=state, max_iter=max_iter,
                                                    solver=solver, options=options)
        if out is not None:
            Q, beta, it = out
            return result_of(problem, Status.OPTIMAL, problem.T_target, Q, beta, candidates, iterations + it, start)
    T, Q, it, _, lin = sqp(held, problem.T_target, Q, candidates, target_tol=-1.0, solver=solver, options=options,
                           max_iter=max_iter)
    status = Status.OPTIMAL if np.max(np.abs(lin.error)) <= TARGET_TOL else Status.TARGET_UNREACHABLE
    return result_of(problem, status, T, Q, lin.beta, candidates, iterations + it, start)


def _with_stance(problem: BodyPoseProblem, Qs) -> np.ndarray:
    """The swing legs at rest, the stance legs at ``Qs (g, 4)``."""
    Q = np.array(problem.swing_rest)
    Q[problem.stance.rows] = Qs
    return Q


def solve_body_pose(
    model: SpiderModel,
    target: ArrayLike,
    stance: Stance | Mapping,
    *,
    substrate: Surface | None = None,
    q0: ArrayLike | None = None,
    T0: ArrayLike | None = None,
    terms: Sequence[Term] | None = None,
    limits: Sequence[Limit] | None = None,
    hard: Sequence[str] = (),
    swing_targets: Mapping | None = None,
    swing_posture: ArrayLike | None = None,
    solver: str = "osqp",
    solver_options: Mapping | None = None,
    max_iter: int = 50,
    target_tol: float = TARGET_TOL,
    workspace: QPWorkspace | None = None,
    reduced: bool = True,
    backend: Backend | None = None,
) -> BodyPoseResult:
    """The body pose closest to ``target`` with every leg's joints, holding the stance feet.

    Args:
        model: the robot model.
        target: body pose, 4x4 ``T_world_body`` or ZYZ 6-vector [m, rad].
        stance: the stance (:class:`~spidersym.stance.Stance`: feet, their surfaces' normals, candidates), or a
            mapping leg -> contact point with ``substrate``.
        substrate: the surface of a mapping's contact points.
        q0: (n_legs, 4) current joints [rad]: candidates are kept, swing legs stay near them.
        T0: current body pose (warm start); default: start from the target.
        terms: the objective terms (default :func:`~spidersym.optimize.terms.default_terms`: body target, approach
            angle towards 30°, step regulariser, swing posture and targets).
        limits: the limit terms (default :func:`~spidersym.optimize.terms.default_limits`: feet on their points,
            joint limits, the 25–35° approach window, the trust region; and a
            :class:`~spidersym.optimize.terms.SurfaceClearance` for each surface the stance knows, ``substrate`` or
            those of :meth:`Stance.on <spidersym.stance.Stance.on>`. Given limits are used as they are).
        hard: target components held exactly, names from ``("x", "y", "z", "rx", "ry", "rz")``.
        swing_targets: swing leg -> world point its foot follows (soft).
        swing_posture: (4,) or (n_legs, 4) posture of the swing legs (default ``q0`` or nominal).
        solver: any qpsolvers backend name for the full QP (default ``"osqp"``).
        solver_options: extra keyword arguments for the QP solver.
        max_iter: SQP iterations at most (1 .. :data:`MAX_ITER`).
        target_tol: target residual [m, rad] that counts as met (finite, positive).
        workspace: a :class:`~spidersym.optimize.QPWorkspace` to keep OSQP set up between calls (the full QP solved
            by OSQP's own API instead of through qpsolvers; for repeated nearby solves).
        reduced: from a start at the target itself, solve the held QP in the stance legs' redundant DOF alone (the
            same optimum); ``False``: always the full QP over body and joints.
        backend: the kinematics backend (default the model's).

    Returns:
        A :class:`~spidersym.optimize.BodyPoseResult`; an unreachable target is a status, not an exception.

    Raises:
        ValidationError, ContactError: bad input (NaN, non-unit normal, unknown leg, a contact off its surface,
            fewer than 3 stance legs without a fully hard pose).
        SolverError: the QP backend failed where a step must exist.
    """
    start = time.perf_counter()
    check_iterations(max_iter, target_tol)
    problem = BodyPoseProblem.create(
        model, target, stance, substrate=substrate, q0=q0, terms=terms, limits=limits, hard=hard,
        swing_targets=swing_targets, swing_posture=swing_posture, backend=backend,
    )
    return solve_problem(problem, T0=T0, solver=solver, options=solver_options, max_iter=max_iter, target_tol=target_tol,
                         workspace=workspace, reduced=reduced, start=start)
