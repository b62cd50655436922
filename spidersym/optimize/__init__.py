"""Whole-body optimisation: a body-pose target with each stance leg's redundant DOF resolved by composed QPs.

:func:`solve_body_pose` solves one target (the full SQP over body and joints; with the body at its target, the
held QP in the stance legs' redundant DOF, :mod:`~spidersym.optimize.held`); :class:`BodyPoseTracker` follows a
moving target on one stance, one warm-started solve per tick. The QPs are the sums of objective and limit terms
(:mod:`spidersym.optimize.terms`); a new objective is one new term.
"""

from ..stance import Stance
from .linearization import HeldState, Linearization, linearize
from .osqp_session import QPWorkspace
from .problem import BodyPoseProblem
from .qp import HeldQP, build_held_qp, build_qp, solve_held_qp
from .result import BodyPoseResult, Status
from .solve import solve_body_pose, solve_problem
from .start import feasible_start
from .tracker import BodyPoseTracker

__all__ = [
    "BodyPoseProblem",
    "BodyPoseResult",
    "BodyPoseTracker",
    "HeldQP",
    "HeldState",
    "Linearization",
    "QPWorkspace",
    "Stance",
    "Status",
    "build_held_qp",
    "build_qp",
    "feasible_start",
    "linearize",
    "solve_body_pose",
    "solve_held_qp",
    "solve_problem",
]
