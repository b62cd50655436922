"""Whole-body optimisation: a body-pose target with each stance leg's redundant DOF resolved by a QP.

:func:`solve_body_pose` solves one target (sequential QP over body and joints; with the body at its
target, the QP in the stance legs' redundant DOF of :mod:`~spidersym.optimize.redundancy`);
:class:`BodyPoseTracker` follows a moving target on fixed contacts, one warm-started solve per tick.
"""

from .problem import COMPONENTS, BodyPoseProblem, Linearization, Weights, linearize
from .qp import N_VARS, TrustRegion, build_qp
from .solve import BodyPoseResult, Status, feasible_start, solve_body_pose
from .tracker import BodyPoseTracker
from .workspace import QPWorkspace

__all__ = [
    "COMPONENTS",
    "N_VARS",
    "QPWorkspace",
    "BodyPoseProblem",
    "BodyPoseResult",
    "BodyPoseTracker",
    "Linearization",
    "Status",
    "TrustRegion",
    "Weights",
    "build_qp",
    "feasible_start",
    "linearize",
    "solve_body_pose",
]
