"""Gait simulator: the alternate-tetrapod gait on an inclined plane, with adhesion control."""

from .adhesion import E_ARCUATA, GRAVITY, SAFETY_FACTOR, AdhesionModel
from .output import animate, leg_clearance, plot_adhesion, plot_angles, plot_gait, summary, write_outputs
from .plan import GaitError, GaitParams, GaitPlan, Phase
from .simulate import Trajectory, simulate, text_progress

__all__ = [
    "E_ARCUATA",
    "GRAVITY",
    "SAFETY_FACTOR",
    "AdhesionModel",
    "GaitError",
    "GaitParams",
    "GaitPlan",
    "Phase",
    "Trajectory",
    "animate",
    "leg_clearance",
    "plot_adhesion",
    "plot_angles",
    "plot_gait",
    "simulate",
    "summary",
    "text_progress",
    "write_outputs",
]
