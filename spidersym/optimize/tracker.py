"""Tracking a moving body-pose target on fixed contacts: one warm-started solve per control tick."""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..model import SpiderModel
from ..plane import Plane
from ..pose import angle_difference, as_transform
from .problem import BodyPoseProblem, Weights
from .qp import LIMIT_MARGIN, TRUST
from .redundancy import solve_held
from .solve import (
    CONVERGED_STEP,
    WINDOW_EPS,
    BodyPoseResult,
    Status,
    _project,
    _result,
    at_target,
    into_window,
    solve_body_pose,
    solver_opts,
    stance_feet,
)
from .workspace import QPWorkspace

__all__ = ["BodyPoseTracker"]


class BodyPoseTracker:
    """Solves a sequence of nearby body-pose targets with one set of stance contacts (a gait's support phase).

    The problem (contacts, substrate, window, weights, swing posture) is validated once. Every
    :meth:`solve` validates only its target and starts from the previous solution (the first from
    ``q0``/``T0``): each stance leg is put on its point at the new target at its approach angle
    extrapolated from its last two solutions (the last one, then small nudges of it, where a joint limit
    is in the way; on branch 0, within :data:`~spidersym.optimize.solve.WARM_JOINT_STEP` of its joints),
    then the QP in the stance legs' redundant DOF (:mod:`~spidersym.optimize.redundancy`) optimises them,
    the body held at the target. Where that start does not exist (no ``q0``/``T0``, a target out of
    reach, a leg off branch 0), the call is a full :func:`~spidersym.optimize.solve_body_pose`,
    warm-started from the previous solution. Results are those of
    :func:`~spidersym.optimize.solve_body_pose` (same statuses, the same optimum to its tolerance).
    ``counts`` says how the calls went.

    Args:
        model: the robot model.
        contacts: stance leg (index or name) -> contact point on the substrate, world frame [m].
        substrate: the plane the stance feet are on.
        q0: (8, 4) current joints [rad]; T0: current body pose (4x4 or ZYZ 6-vector) [m, rad].
        beta_window, beta_opt, weights, swing_posture, solver, solver_options, max_iter: as for
            :func:`~spidersym.optimize.solve_body_pose` (the swing posture defaults to ``q0``).
        workspace: the OSQP workspace (default: a new one).
    """

    def __init__(
        self,
        model: SpiderModel,
        contacts: Mapping,
        *,
        substrate: Plane,
        q0: ArrayLike | None = None,
        T0: ArrayLike | None = None,
        beta_window: Sequence[float] = (np.radians(25.0), np.radians(35.0)),
        beta_opt: float = np.radians(30.0),
        weights: Weights | None = None,
        swing_posture: ArrayLike | None = None,
        solver: str = "osqp",
        solver_options: Mapping | None = None,
        max_iter: int = 50,
        workspace: QPWorkspace | None = None,
    ):
        start = np.eye(4) if T0 is None else as_transform(T0, "T0")
        self._problem = BodyPoseProblem.create(
            model, start, contacts, substrate=substrate, q0=q0, beta_window=beta_window, beta_opt=beta_opt,
            weights=weights, swing_posture=swing_posture,
        )
        self._contacts = dict(contacts)
        self._T = None if T0 is None else start
        self._Q = self._problem.q0
        self._beta: NDArray[np.float64] | None = None  # stance approach angles of the last solution
        self._beta_before: NDArray[np.float64] | None = None  # and of the one before
        if self._Q is not None and self._T is not None and model.within_limits(self._Q, checked=False).all():
            # tracked from the first call: the stance legs at q0's approach angles (into the window), as
            # the warm start of solve_body_pose
            self._beta = into_window(self._problem, stance_feet(self._problem, self._T, self._Q)[1])
        self.solver = solver
        self._options = dict(solver_options or {})
        self._opts = solver_opts(solver, self._options)
        self.max_iter = max_iter
        self.workspace = workspace if workspace is not None else QPWorkspace()
        #: How the calls went: ``"tracked"`` (from the previous solution) or ``"full"`` solves.
        self.counts = {"tracked": 0, "full": 0}

    @property
    def problem(self) -> BodyPoseProblem:
        """The validated problem (its target is the last one solved)."""
        return self._problem

    def solve(self, target: ArrayLike) -> BodyPoseResult:
        """The solution for ``target`` (4x4 ``T_world_body`` or ZYZ 6-vector [m, rad])."""
        start = time.perf_counter()
        return self._solve(as_transform(target, "target"), start)

    def _solve(self, T: NDArray[np.float64], start: float) -> BodyPoseResult:
        """:meth:`solve` for a target already validated (a 4x4 rigid transform the caller owns no longer)."""
        problem = self._problem.retarget(T)
        result = None
        if self._beta is not None:
            # the start: each stance leg's approach angle extrapolated from the last two solutions (a leg
            # moving along a joint limit keeps moving), the last one where that leaves the limits
            if self._beta_before is None:
                found = at_target(problem, self._Q, self._beta)
            else:
                guess = into_window(problem, 2.0 * self._beta - self._beta_before)
                found = at_target(problem, self._Q, guess, fallback=self._beta)
            if found is not None:
                Qs, beta, tangent, room = found
                out = solve_held(
                    problem, Qs, [0] * len(problem.stance), _project, solver=self.solver, opts=self._opts, max_iter=self.max_iter,
                    workspace=self.workspace, converged_step=CONVERGED_STEP, window_eps=WINDOW_EPS, start=(beta, tangent, room),
                    margin=LIMIT_MARGIN, trust=TRUST.joints,
                )
                if out is not None:
                    Q, beta, iterations = out
                    result = _result(problem, Status.OPTIMAL, T, Q, beta, iterations, start, stance_only=True)
                    self.counts["tracked"] += 1
                    self._beta_before, self._beta = self._beta, beta
        if result is None:
            p = self._problem
            result = solve_body_pose(
                p.model, T, self._contacts, substrate=p.substrate, q0=self._Q, T0=self._T, beta_window=p.beta_window,
                beta_opt=p.beta_opt, weights=p.weights, swing_posture=p.swing_posture, solver=self.solver,
                max_iter=self.max_iter, solver_options=self._options, workspace=self.workspace,
            )
            self.counts["full"] += 1
            # tracked from here on only where every stance leg is on branch 0 (the reduced path's)
            feasible = result.status is not Status.INFEASIBLE
            self._beta = result.approach[list(problem.stance)] if feasible and _branch0(problem, result) else None
            self._beta_before = None
        self._problem = problem
        if result.status is not Status.INFEASIBLE:
            self._T, self._Q = result.T_world_body, result.q.copy()
        return result


def _branch0(problem: BodyPoseProblem, result: BodyPoseResult) -> bool:
    """Whether the contact IK on branch 0 gives the result's stance joints back."""
    stance = list(problem.stance)
    Qs, ok = _project(problem, result.T_world_body, result.approach[stance], [0] * len(stance))
    return bool(ok and np.abs(angle_difference(Qs, result.q[stance])).max() < 1e-6)
