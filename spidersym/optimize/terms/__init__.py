"""Objective and limit terms of the body-pose QPs (see :mod:`spidersym.optimize.terms.base`)."""

from .approach_angle import ApproachAngle
from .approach_window import ApproachWindow
from .base import Box, Constraint, Limit, Objective, Term
from .body_target import COMPONENTS, BodyTarget, HardTarget
from .clearance import SurfaceClearance
from .contact import ContactConstraint
from .joint_limits import LIMIT_MARGIN, JointLimits
from .separable import Separable
from .step import StepRegularizer
from .swing import SwingPosture, SwingTarget
from .trust_region import TrustRegion

__all__ = [
    "COMPONENTS",
    "LIMIT_MARGIN",
    "ApproachAngle",
    "ApproachWindow",
    "BodyTarget",
    "Box",
    "Constraint",
    "ContactConstraint",
    "HardTarget",
    "JointLimits",
    "Limit",
    "Objective",
    "StepRegularizer",
    "SurfaceClearance",
    "SwingPosture",
    "SwingTarget",
    "Term",
    "Separable",
    "TrustRegion",
    "default_terms",
    "default_limits",
]


def default_terms() -> tuple[Term, ...]:
    """The objective terms when none are given: the body target, the approach optimum (30°), the step
    regulariser and the swing posture."""
    return (BodyTarget(), ApproachAngle(), StepRegularizer(), SwingPosture(), SwingTarget())


def default_limits() -> tuple[Limit, ...]:
    """The limits when none are given: feet on their points, joint limits, the 25–35° window, the trust region."""
    return (ContactConstraint(), JointLimits(), ApproachWindow(), TrustRegion())
