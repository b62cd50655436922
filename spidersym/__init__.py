"""spidersym: symbolic and numerical kinematics and statics of a spider-inspired climbing robot.

Frames, names, angles and units follow ``docs/conventions.md``; ``docs/architecture.md`` maps the package.
The public names are re-exported here; submodules hold one concept each.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from ._version import __version__

#: Each public name and the module that holds it (imported on first use, so ``import spidersym`` and
#: ``spidersym --help`` stay quick).
_WHERE = {
    "Backend": ".backends", "default_backend": ".backends",
    **{name: ".errors" for name in ("CodegenError", "ContactError", "JointLimitError", "SolverError", "SpiderSymError",
                                    "SpiderSymWarning", "UnknownLegError", "UnreachableError", "ValidationError")},
    "Branch": ".kinematics", "ContactSolution": ".kinematics", "Pitch": ".kinematics",
    **{name: ".model" for name in ("GROUP_A", "GROUP_B", "JOINT_NAMES", "LEG_NAMES", "SpiderModel")},
    **{name: ".pose" for name in ("matrix_to_zyz", "pose_to_transform", "transform_to_pose", "zyz_to_matrix")},
    "Plane": ".surfaces", "Surface": ".surfaces", "Cylinder": ".surfaces", "Terrain": ".surfaces",
    "Trajectory": ".gait", "load": ".gait",
}


def __getattr__(name: str):
    if name in _WHERE:
        value = getattr(importlib.import_module(_WHERE[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'spidersym' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_WHERE))


if TYPE_CHECKING:
    from .backends import Backend, default_backend
    from .errors import (
        CodegenError,
        ContactError,
        JointLimitError,
        SolverError,
        SpiderSymError,
        SpiderSymWarning,
        UnknownLegError,
        UnreachableError,
        ValidationError,
    )
    from .gait import Trajectory, load
    from .kinematics import Branch, ContactSolution, Pitch
    from .model import GROUP_A, GROUP_B, JOINT_NAMES, LEG_NAMES, SpiderModel
    from .pose import matrix_to_zyz, pose_to_transform, transform_to_pose, zyz_to_matrix
    from .surfaces import Cylinder, Plane, Surface, Terrain

__all__ = [
    "__version__",
    "Backend",
    "Branch",
    "CodegenError",
    "ContactError",
    "ContactSolution",
    "Cylinder",
    "GROUP_A",
    "GROUP_B",
    "JOINT_NAMES",
    "JointLimitError",
    "LEG_NAMES",
    "Pitch",
    "Plane",
    "SolverError",
    "SpiderModel",
    "SpiderSymError",
    "SpiderSymWarning",
    "Surface",
    "Terrain",
    "Trajectory",
    "UnknownLegError",
    "UnreachableError",
    "ValidationError",
    "load",
    "default_backend",
    "matrix_to_zyz",
    "pose_to_transform",
    "transform_to_pose",
    "zyz_to_matrix",
]
