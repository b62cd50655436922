"""Symbolic core (SymPy): DH chains, forward kinematics, Jacobians and the closed-form IK."""

from .chain import (
    approach_jacobian,
    approach_vector,
    chain,
    dh_matrix,
    foot_position,
    latex,
    leg_frames,
    leg_transform,
    position_jacobian,
    spherical_transform,
)
from .ik import (
    SYMBOLS,
    contact_ik_expressions,
    leg_ik_expressions,
    pitch_from_approach,
    plane_frame,
    wrap_angle,
    zyz_from_rotation,
)

__all__ = [
    "SYMBOLS",
    "approach_jacobian",
    "approach_vector",
    "chain",
    "contact_ik_expressions",
    "dh_matrix",
    "foot_position",
    "latex",
    "leg_frames",
    "leg_ik_expressions",
    "leg_transform",
    "pitch_from_approach",
    "plane_frame",
    "position_jacobian",
    "spherical_transform",
    "wrap_angle",
    "zyz_from_rotation",
]
