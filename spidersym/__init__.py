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
from .kinematics import Branch, ContactSolution
from .model import GROUP_A, GROUP_B, JOINT_NAMES, LEG_NAMES, SpiderModel
from .plane import Plane
from .pose import matrix_to_zyz, pose_to_transform, transform_to_pose, zyz_to_matrix

__all__ = [
    "__version__",
    "Branch",
    "ContactSolution",
    "Plane",
    "matrix_to_zyz",
    "pose_to_transform",
    "transform_to_pose",
    "zyz_to_matrix",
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
