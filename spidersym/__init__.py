"""spidersym: symbolic and numerical kinematics of an eight-legged spider-inspired climbing robot.

Frames, names, angles and units follow ``docs/conventions.md``. The public names are re-exported
here; submodules hold one concept each (``dh``, ``symbolic``, ``numeric``, ``model``,
``mobility``, …).
"""

from ._version import __version__
from .errors import (
    CodegenError,
    ContactError,
    JointLimitError,
    SolverError,
    SpiderSymError,
    UnknownLegError,
    UnreachableError,
    ValidationError,
)
from .model import GROUP_A, GROUP_B, JOINT_NAMES, LEG_NAMES, SpiderModel

__all__ = [
    "__version__",
    "CodegenError",
    "ContactError",
    "GROUP_A",
    "GROUP_B",
    "JOINT_NAMES",
    "JointLimitError",
    "LEG_NAMES",
    "SolverError",
    "SpiderModel",
    "SpiderSymError",
    "UnknownLegError",
    "UnreachableError",
    "ValidationError",
]
