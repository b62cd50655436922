"""Whole-body optimisation: a body-pose target with each stance leg's redundant DOF resolved by a QP."""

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
