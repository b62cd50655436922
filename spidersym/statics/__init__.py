"""Statics: does the robot hold on? Contact forces with directional adhesion, the load factor, joint torques.

:class:`Pad` is a foot's adhesive pad (pull-off, shear, friction, in newtons); :func:`solve_contact_forces` gives
the distribution of the surface's forces that minimises the largest pad utilisation, its load factor (the
largest multiple of gravity the pads can balance) and every motor's torque; :class:`ContactForceSolver` does it
pose after pose, or for a gait's every tick at once (:mod:`~spidersym.statics.series`). ``docs/statics.md`` derives it all, with frames and units.
"""

from .forces import FOOT_TOL, GRAVITY, ContactForces, ContactForceSolver, solve_contact_forces
from .pad import DETACH_BETA, OPTIMUM_BETA, Pad, approach_factor
from .qp import EPS, FACETS, ContactQP, contact_qp, pyramid_gauge
from .series import StaticsSeries, solve_series

__all__ = [
    "DETACH_BETA",
    "EPS",
    "FACETS",
    "FOOT_TOL",
    "GRAVITY",
    "OPTIMUM_BETA",
    "ContactForceSolver",
    "ContactForces",
    "ContactQP",
    "Pad",
    "StaticsSeries",
    "approach_factor",
    "contact_qp",
    "pyramid_gauge",
    "solve_contact_forces",
    "solve_series",
]
