"""Tracking a moving body-pose target on fixed contacts: one warm-started solve per control tick."""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..backends import Backend
from ..backends.accelerators import accelerators
from ..model import SpiderModel
from ..pose import as_transform
from ..stance import Stance
from ..surfaces import Surface
from .held import HALVINGS, SINGULAR, solve_held
from .osqp_session import QPWorkspace
from .problem import BodyPoseProblem
from .result import BodyPoseResult, Status
from .solve import check_iterations, result_of, solve_problem
from .solve import solver_options as solve_options
from .sqp import CONVERGED_STEP
from .start import WARM_JOINT_STEP, at_target, stance_feet
from .terms import Limit, Term

__all__ = ["BodyPoseTracker"]


class BodyPoseTracker:
    """Solves a sequence of nearby body-pose targets on one stance (a gait's support phase, a control loop).

    The problem (stance, terms, limits, swing posture) is validated once. Every :meth:`solve` validates only its
    target and starts from the previous solution (the first from ``q0``/``T0``): each stance leg is put on its
    point at the new target at its approach angle extrapolated from its last two solutions (the last one, then
    small nudges of it, where a joint limit is in the way; on its candidate, within
    :data:`~spidersym.optimize.start.WARM_JOINT_STEP` of its joints), then the held QP
    (:mod:`~spidersym.optimize.held`) optimises them with the body at the target. Where every held piece is separable
    (:mod:`~spidersym.optimize.terms.separable`: the built-in ones are) and the backend compiles it (C), those steps
    are one call, with the same result; it hands the rarer cases (a nudge needed, a singular self-motion) back to
    Python. Where that start does not exist
    (no ``q0``/``T0``, a target out of reach, terms without a held form), the call is a full
    :func:`~spidersym.optimize.solve_body_pose`, warm-started from the previous solution. Results are those of
    :func:`~spidersym.optimize.solve_body_pose` (same statuses, the same optimum to its tolerance); ``counts`` says
    how the calls went.

    Args:
        model: the robot model.
        stance: the stance, or a mapping leg -> contact point with ``substrate``.
        substrate: the surface of a mapping's contact points.
        q0: (n_legs, 4) current joints [rad]; T0: current body pose (4x4 or ZYZ 6-vector) [m, rad].
        terms, limits, swing_posture, solver, solver_options, max_iter, backend: as for
            :func:`~spidersym.optimize.solve_body_pose` (the swing posture defaults to ``q0``).
        workspace: the OSQP workspace of the full solves (default: a new one).
    """

    def __init__(
        self,
        model: SpiderModel,
        stance: Stance | Mapping,
        *,
        substrate: Surface | None = None,
        q0: ArrayLike | None = None,
        T0: ArrayLike | None = None,
        terms: Sequence[Term] | None = None,
        limits: Sequence[Limit] | None = None,
        swing_posture: ArrayLike | None = None,
        solver: str = "osqp",
        solver_options: Mapping | None = None,
        max_iter: int = 50,
        workspace: QPWorkspace | None = None,
        backend: Backend | None = None,
    ):
        check_iterations(max_iter)
        start = np.eye(4) if T0 is None else as_transform(T0, "T0")
        self._problem = BodyPoseProblem.create(model, start, stance, substrate=substrate, q0=q0, terms=terms, limits=limits,
                                               swing_posture=swing_posture, backend=backend)
        self._held = self._problem.held()
        self._kernel = self._held_kernel()
        self._T = None if T0 is None else start
        self._Q = self._problem.q0
        self._candidates = self._problem.stance.candidates
        self._beta: NDArray[np.float64] | None = None  # stance approach angles of the last solution
        self._beta_before: NDArray[np.float64] | None = None  # and of the one before
        if self._Q is not None and self._T is not None and model.within_limits(self._Q, checked=False).all():
            # tracked from the first call: the stance legs at q0's approach angles (made admissible)
            self._beta = self._problem.admissible_beta(stance_feet(self._problem, self._T, self._Q)[1])
        self.solver = solver
        self._options = dict(solver_options or {})
        self._held_options = solve_options(solver, self._options)  # (the held QP's, as solve_body_pose's)
        self._max_iter = max_iter
        self.workspace = workspace if workspace is not None else QPWorkspace()
        #: How the calls went: ``"tracked"`` (the held QP from the previous solution) or ``"full"`` solves, and of
        #: the tracked ones those the backend's compiled held solve did in one call (``"compiled"``).
        self.counts = {"tracked": 0, "full": 0, "compiled": 0}

    @property
    def max_iter(self) -> int:
        """The QPs a solve may take at most (1..10,000)."""
        return self._max_iter

    @max_iter.setter
    def max_iter(self, value: int) -> None:
        check_iterations(value)
        self._max_iter = value

    def _held_kernel(self):
        """The backend's compiled held solve of this stance, where it has one and every held piece is separable."""
        held = self._held
        sep = held.separable
        if sep is None or not held.held_form:
            return None
        st = held.stance
        return accelerators(held.backend).held_kernel(st.legs, st.points, st.normals, held.swing_rest, sep.packed(),
                                                      max_jump=WARM_JOINT_STEP, singular=SINGULAR, halvings=HALVINGS,
                                                      converged_step=CONVERGED_STEP)

    @property
    def problem(self) -> BodyPoseProblem:
        """The validated problem (its target is the last one solved)."""
        return self._problem

    def solve(self, target: ArrayLike, *, checked: bool = True) -> BodyPoseResult:
        """The solution for ``target`` (4x4 ``T_world_body`` or ZYZ 6-vector [m, rad]).

        ``checked=False`` skips the target's checks: it must then be a rigid 4x4 float array the caller no longer
        changes (a planned pose, in a per-tick loop).
        """
        start = time.perf_counter()
        T = as_transform(target, "target") if checked else target
        problem = self._problem.retarget(T)
        tracked = self._tracked(problem, start) if self._beta is not None and self._held.held_form else None
        if tracked is not None:
            result, beta = tracked
            if result.status is not Status.INFEASIBLE:  # (the angles move on with the joints they belong to)
                self._beta_before, self._beta = self._beta, beta
        else:
            result = solve_problem(problem, T0=self._T, solver=self.solver, options=self._options, max_iter=self.max_iter,
                                   workspace=self.workspace, start=start)
            self.counts["full"] += 1
            feasible = result.status is not Status.INFEASIBLE
            self._candidates = result.candidates
            self._beta = result.approach[problem.stance.rows] if feasible else None
            self._beta_before = None
        self._problem = problem
        if result.status is not Status.INFEASIBLE:
            self._T, self._Q = result.T_world_body, result.q
        return result

    def _tracked(self, problem: BodyPoseProblem, start: float) -> tuple[BodyPoseResult, NDArray[np.float64]] | None:
        """The held solve from the extrapolated start and its stance approach angles, or ``None`` where that start
        does not exist."""
        held = self._held = self._held.retarget(problem.T_target)  # (kept: its cached properties carry on)
        if self._kernel is not None:  # (compiled: the same steps as below in one call)
            out = self._kernel(problem.T_target, self._Q, self._beta, self._beta_before, self._candidates, self.max_iter)
            if out is not None:
                Q, approach, iterations = out
                self.counts["tracked"] += 1
                self.counts["compiled"] += 1
                return result_of(problem, Status.OPTIMAL, problem.T_target, Q, None, self._candidates, iterations,
                                 start, approach=approach), approach[held.stance.rows]
        if self._beta_before is None:
            state = at_target(held, self._Q, self._beta, self._candidates)
        else:  # a leg moving along a joint limit keeps moving: extrapolate, fall back to the last angle
            guess = held.admissible_beta(2.0 * self._beta - self._beta_before)
            state = at_target(held, self._Q, guess, self._candidates, fallback=self._beta)
        if state is None:
            return None
        out = solve_held(held, state.q, self._candidates, start=state, max_iter=self.max_iter, solver=self.solver,
                         options=self._held_options)
        if out is None:
            return None
        Q, beta, iterations = out
        self.counts["tracked"] += 1
        return result_of(problem, Status.OPTIMAL, problem.T_target, Q, beta, self._candidates, iterations, start), beta
