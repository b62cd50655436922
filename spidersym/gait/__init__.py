"""The gait simulator: contact schedules (tetrapod, tripod, wave, ripple) walked over a body path, with the
statics of every tick (:func:`simulate`), and its summaries, figures and files (:mod:`spidersym.gait.outputs`)."""

from .params import GaitParams
from .paths import BodyPath, CylinderPath, PlanePath, ProfilePath
from .plan import GaitError, GaitPlan, PlanSamples
from .posture import POSTURES, Posture, best_posture
from .schedule import GAITS, MIN_SUPPORT, ContactSchedule, Phase, schedule, walkable
from .simulate import simulate
from .trajectory import Trajectory, load
from .walk import default_gait, estimate_bytes, max_bytes, walk

__all__ = [
    "GAITS",
    "MIN_SUPPORT",
    "POSTURES",
    "Posture",
    "best_posture",
    "CylinderPath",
    "ProfilePath",
    "BodyPath",
    "ContactSchedule",
    "GaitError",
    "GaitParams",
    "GaitPlan",
    "Phase",
    "PlanePath",
    "PlanSamples",
    "Trajectory",
    "default_gait",
    "estimate_bytes",
    "load",
    "max_bytes",
    "schedule",
    "simulate",
    "walk",
    "walkable",
]
