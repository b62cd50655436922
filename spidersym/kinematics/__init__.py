"""Kinematics on top of the backends: free-flight IK, contact IK/FK (two pitches × four branches), robot IK."""

from .contact import (
    DEFAULT_BETA,
    BodyEstimate,
    ContactSolution,
    body_from_contacts,
    candidate_index,
    contact_fk,
    contact_frame,
    contact_ik,
    contact_ik_candidates,
    nominal_stance,
    robot_ik,
)
from .ik import Branch, Pitch, approach_angle, leg_ik, leg_ik_branches, pitch_for_approach

__all__ = [
    "DEFAULT_BETA",
    "BodyEstimate",
    "Branch",
    "ContactSolution",
    "Pitch",
    "approach_angle",
    "body_from_contacts",
    "candidate_index",
    "contact_fk",
    "contact_frame",
    "contact_ik",
    "contact_ik_candidates",
    "leg_ik",
    "leg_ik_branches",
    "nominal_stance",
    "pitch_for_approach",
    "robot_ik",
]
