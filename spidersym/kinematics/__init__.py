"""Numeric kinematics on top of the symbolic programs: free-flight IK, contact IK/FK, robot IK."""

from .contact import (
    DEFAULT_BETA,
    BodyEstimate,
    ContactSolution,
    body_from_contacts,
    contact_fk,
    contact_frame,
    contact_ik,
    nominal_stance,
    robot_ik,
)
from .ik import Branch, approach_angle, leg_ik, leg_ik_branches, pitch_for_approach

__all__ = [
    "DEFAULT_BETA",
    "BodyEstimate",
    "Branch",
    "ContactSolution",
    "approach_angle",
    "body_from_contacts",
    "contact_fk",
    "contact_frame",
    "contact_ik",
    "leg_ik",
    "leg_ik_branches",
    "nominal_stance",
    "pitch_for_approach",
    "robot_ik",
]
