"""Where the body goes: a path over each kind of surface (see :mod:`~spidersym.gait.paths.base`)."""

from .base import BodyPath
from .cylinder import CylinderPath
from .plane import PlanePath
from .profile import ProfilePath

__all__ = ["BodyPath", "CylinderPath", "PlanePath", "ProfilePath"]
