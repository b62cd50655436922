"""The conventions' angles and the defaults several layers share, each written once (no imports: the command
line reads them for its help).

Angles in radians (the ``_DEG`` twins in degrees, for text and figures).
"""

from __future__ import annotations

import math
import os

__all__ = ["BODY_CLEARANCE", "SUPPORT_BETA", "WINDOW", "LIFTOFF_BETA", "DETACH_BETA", "CORNER_DISTANCE", "C3_SNAP", "TIE", "SUPPORT_BETA_DEG", "WINDOW_DEG",
           "LIFTOFF_BETA_DEG", "DETACH_BETA_DEG", "MAX_LEGS", "usable_cores"]

#: The most legs a model may have (the model's checks; the C parameter block has room for as many).
MAX_LEGS = 32

#: The approach angle of touch-down and the optimum of support (Gao's 30°) [deg].
SUPPORT_BETA_DEG = 30.0
#: The support window of the stance legs' approach angles [deg] (the paper's: the default of a gait's
#: ``GaitParams.window`` and of the body solver's ``ApproachWindow``).
WINDOW_DEG = (25.0, 35.0)
#: A foot lifts off only past this approach angle [deg] (the paper's detachment; the default of
#: ``GaitParams.liftoff_beta``).
LIFTOFF_BETA_DEG = 70.0
#: The approach angle a detaching foot turns to before lift-off [deg].
DETACH_BETA_DEG = 72.0

SUPPORT_BETA = math.radians(SUPPORT_BETA_DEG)
WINDOW = (math.radians(WINDOW_DEG[0]), math.radians(WINDOW_DEG[1]))
LIFTOFF_BETA = math.radians(LIFTOFF_BETA_DEG)
DETACH_BETA = math.radians(DETACH_BETA_DEG)

#: The body origin's least height over a surface [m]: the body plate's half thickness.
BODY_CLEARANCE = 0.005

#: Figures within this relative difference of an extreme are the same (rounding): the first of them is the one named
#: (the tick of a run's smallest load factor; a tick's binding foot, in stance order, in NumPy and in C alike).
TIE = 1e-9

#: |cos(theta3)| within this of 1 is taken as exactly 1 (stretched / folded knee, sin theta3 = 0): one IK solution
#: per side instead of two a few 1e-8 rad apart (the symbolic IK program and its NumPy post-processing alike).
#: Moves the ankle by at most ``len_f len_t C3_SNAP / |P4|`` (~3e-14 m for the default model).
C3_SNAP = 1e-12

#: The default distance of a corner's face ahead of the body centre [m] (``--terrain corner``, sweeps).
CORNER_DISTANCE = 0.6


def usable_cores() -> int:
    """The cores this process may use (its CPU affinity where the system has one): one worker process per core."""
    affinity = getattr(os, "sched_getaffinity", None)
    return len(affinity(0)) if affinity else (os.cpu_count() or 1)
