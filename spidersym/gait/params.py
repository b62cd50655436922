"""The gait's parameters (SI units), validated."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validate import scalar
from ..defaults import BODY_CLEARANCE, DETACH_BETA, LIFTOFF_BETA, LIFTOFF_BETA_DEG, SUPPORT_BETA
from ..errors import ValidationError

__all__ = ["GaitParams", "STANCE_FRACTION"]

#: Default footholds: this fraction of the nominal foot's distance from the hip (see :class:`GaitParams`).
STANCE_FRACTION = 0.923


#: The largest body pitch or roll relative to its path [rad] (30 deg).
MAX_TILT = float(np.radians(30.0))


@dataclass(frozen=True)
class GaitParams:
    """Gait parameters.

    Attributes:
        stride: body advance per cycle of the schedule [m] (a fundamental step of the tetrapod).
        slot_time: duration of one slot of the schedule: one group's detach, return and attach [s]; a tetrapod's
            fundamental step is two slots.
        transition: the start of each slot with every foot down, the moving group detaching [s].
        height: body height above the surface [m] (default: the nominal posture's).
        lift: swing foot clearance above the surface [m].
        retract: how far the swing foot is pulled towards the body mid-swing [m].
        support_beta: approach angle at touch-down [rad] (30°).
        detach_beta: approach angle reached before lift-off [rad] (72°, past 70°).
        attach_fraction: last part of the swing counted as attaching.
        stance_radius: distance of the footholds from the body centre, in the surface's plane [m]; default
            ``len_hip + 0.923 (r_nominal - len_hip)`` with ``r_nominal`` the nominal posture's foot distance
            (0.1735 m for the default model: a little inside the nominal foot leaves room to detach at 72°).
        preload_time: at touch-down, how long the foot presses along the surface's normal before it drags [s]
            (0: no preload).
        drag: how far the foot then slides on the surface towards the body onto its foothold [m] (0: no drag).
        drag_time: how long that slide takes [s].
        corner_radius: the radius of the body's path across a concave terrain edge [m]: the body pitches from one
            face to the next along this arc (:mod:`~spidersym.gait.paths.profile`).
        body_offset: the body centre's offset from its path, in its own x and y [m] (the footholds stay where the
            path puts them): with ``height``, the posture :func:`~spidersym.gait.best_posture` chooses.
        body_tilt: the body's pitch and roll relative to its path, about its own y then x axis [rad], each within
            +-MAX_TILT (the footholds stay where the path's poses put them).
    """

    stride: float = 0.03
    slot_time: float = 1.0
    transition: float = 0.2
    height: float | None = None
    lift: float = 0.02
    retract: float = 0.015
    support_beta: float = SUPPORT_BETA
    detach_beta: float = DETACH_BETA
    attach_fraction: float = 0.3
    stance_radius: float | None = None
    preload_time: float = 0.05
    drag: float = 0.005
    drag_time: float = 0.05
    corner_radius: float = 0.09
    body_offset: tuple[float, float] = (0.0, 0.0)
    body_tilt: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        names = ("stride", "slot_time", "transition", "lift", "retract", "support_beta", "detach_beta", "attach_fraction",
                 "preload_time", "drag", "drag_time")
        for name in names:
            value = scalar(getattr(self, name), name)
            if value < 0 or (name == "slot_time" and value == 0):
                raise ValidationError(f"{name} must be {'> 0' if name == 'slot_time' else '>= 0'}, got {value}")
            object.__setattr__(self, name, value)
        swing = self.slot_time - self.transition
        if swing <= 0:
            raise ValidationError(f"transition ({self.transition} s) must be shorter than a slot ({self.slot_time} s)")
        if self.preload_time + self.drag_time >= self.attach_fraction * swing:
            raise ValidationError(
                f"preload_time + drag_time ({self.preload_time + self.drag_time} s) must fit in the attach part of the swing "
                f"({self.attach_fraction * swing:.4g} s = attach_fraction x (slot_time - transition))"
            )
        if (self.drag > 0) != (self.drag_time > 0):
            raise ValidationError(f"drag ({self.drag} m) and drag_time ({self.drag_time} s) must be both zero or both positive")
        for name in ("stance_radius", "height", "corner_radius"):
            value = getattr(self, name)
            if value is not None:
                v = scalar(value, name)
                if v <= 0:
                    raise ValidationError(f"{name} must be > 0 m, got {v}")
                object.__setattr__(self, name, v)
        if self.height is not None and self.height < BODY_CLEARANCE:
            raise ValidationError(f"height must be at least {BODY_CLEARANCE:g} m (the body plate's half thickness over the "
                                  f"surface), got {self.height!r}")
        try:
            off = tuple(float(v) for v in self.body_offset)
        except (TypeError, ValueError):
            raise ValidationError(f"body_offset must be two numbers (x, y) [m], got {self.body_offset!r}") from None
        if len(off) != 2 or not all(np.isfinite(off)):
            raise ValidationError(f"body_offset must be two finite numbers (x, y) [m], got {self.body_offset!r}")
        object.__setattr__(self, "body_offset", off)
        try:
            tilt = tuple(float(v) for v in self.body_tilt)
        except (TypeError, ValueError):
            raise ValidationError(f"body_tilt must be two angles (pitch, roll) [rad], got {self.body_tilt!r}") from None
        if len(tilt) != 2 or not all(np.isfinite(tilt)) or max(abs(v) for v in tilt) > MAX_TILT:
            raise ValidationError(f"body_tilt must be two finite angles (pitch, roll) within +-{np.degrees(MAX_TILT):g} deg "
                                  f"[rad], got {self.body_tilt!r}")
        object.__setattr__(self, "body_tilt", tilt)
        if not 0 < self.attach_fraction < 1:
            raise ValidationError(f"attach_fraction must be in (0, 1), got {self.attach_fraction}")
        if not LIFTOFF_BETA < self.detach_beta < np.pi / 2:
            raise ValidationError(f"detach_beta must be in ({LIFTOFF_BETA_DEG:g}, 90) deg (a foot lifts off only past "
                                  f"{LIFTOFF_BETA_DEG:g} deg), got "
                                  f"{np.degrees(self.detach_beta):.4g} deg")

    @property
    def swing_time(self) -> float:
        """Return and attach of one slot [s]."""
        return self.slot_time - self.transition

    @property
    def attach_time(self) -> float:
        """Preload and drag, the end of the swing on the surface [s]."""
        return self.preload_time + self.drag_time
