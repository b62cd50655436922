"""The gait's parameters (SI units), validated."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .._validate import scalar
from ..defaults import BODY_CLEARANCE, DETACH_BETA, LIFTOFF_BETA, SUPPORT_BETA, WINDOW
from ..errors import ValidationError

__all__ = ["GaitParams", "STANCE_FRACTION", "LANDING_STEP", "LANDING_EDGE", "MAX_TILT"]

#: Default footholds: this fraction of the nominal foot's distance from the hip (see :class:`GaitParams`).
STANCE_FRACTION = 0.923


#: The touch-down angles tried, in turn, are ``support_beta`` and its offsets by whole steps of this [rad] (1 deg) ...
LANDING_STEP = float(np.radians(1.0))
#: ... inside the support window by at least this [rad] (0.1 deg), and the window's edges brought in by it.
LANDING_EDGE = float(np.radians(0.1))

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
        window: the support window ``(low, high)`` of the stance legs' approach angles [rad], ``0 < low < high < pi/2``
            (the paper's 25–35°): the body solver holds every supporting foot inside it, and a foot touches down at
            the angle of :attr:`landing_betas` nearest ``support_beta`` the leg reaches.
        liftoff_beta: a foot lifts off only past this approach angle [rad], above the window (the paper's 70°).
        support_beta: approach angle at touch-down [rad], inside the window (default 30°, the paper's, where the window
            holds it; else the window's middle). Once built, it and ``detach_beta`` hold their values: a
            :func:`dataclasses.replace` of the window or the lift-off angle keeps them unless given as ``None``.
        detach_beta: approach angle reached before lift-off [rad], in ``(liftoff_beta, pi/2)`` (default 2° past the
            lift-off angle, 72°; at most half the way from it to 90°).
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
    support_beta: float | None = None
    detach_beta: float | None = None
    attach_fraction: float = 0.3
    stance_radius: float | None = None
    preload_time: float = 0.05
    drag: float = 0.005
    drag_time: float = 0.05
    corner_radius: float = 0.09
    body_offset: tuple[float, float] = (0.0, 0.0)
    body_tilt: tuple[float, float] = (0.0, 0.0)
    window: tuple[float, float] = WINDOW
    liftoff_beta: float = LIFTOFF_BETA

    def __post_init__(self) -> None:
        self._angles()
        names = ("stride", "slot_time", "transition", "lift", "retract", "attach_fraction", "preload_time", "drag",
                 "drag_time")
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

    def _angles(self) -> None:
        """The window, the lift-off angle and the touch-down and detach angles, checked (and the last two defaulted)."""
        try:
            lo, hi = (float(v) for v in self.window)
        except (TypeError, ValueError):
            raise ValidationError(f"window must be two angles (low, high) [rad], got {self.window!r}") from None
        deg = lambda v: f"{np.degrees(v):.4g}"  # noqa: E731
        if not 0.0 < lo < hi < np.pi / 2:
            raise ValidationError(f"window must satisfy 0 < low < high < 90 deg, got ({deg(lo)}, {deg(hi)}) deg")
        lift = scalar(self.liftoff_beta, "liftoff_beta")
        if not hi < lift < np.pi / 2:
            raise ValidationError(f"liftoff_beta must be in ({deg(hi)}, 90) deg (above the window's high end), got {deg(lift)} deg")
        support = (SUPPORT_BETA if lo <= SUPPORT_BETA <= hi else 0.5 * (lo + hi)) if self.support_beta is None else \
            scalar(self.support_beta, "support_beta")
        if not lo <= support <= hi:
            raise ValidationError(f"support_beta must be inside the window [{deg(lo)}, {deg(hi)}] deg, got {deg(support)} deg")
        past = min(DETACH_BETA - LIFTOFF_BETA, 0.5 * (np.pi / 2 - lift))  # (2 deg, or half the way to 90 deg)
        detach = lift + past if self.detach_beta is None else scalar(self.detach_beta, "detach_beta")
        if not lift < detach < np.pi / 2:
            raise ValidationError(f"detach_beta must be in ({deg(lift)}, 90) deg (a foot lifts off only past {deg(lift)} deg), "
                                  f"got {deg(detach)} deg")
        for name, value in (("window", (lo, hi)), ("liftoff_beta", lift), ("support_beta", support), ("detach_beta", detach)):
            object.__setattr__(self, name, value)

    @property
    def landing_betas(self) -> NDArray[np.float64]:
        """The touch-down angles tried, nearest ``support_beta`` first (the lower of two as near) [rad]:
        ``support_beta`` and its whole :data:`LANDING_STEP` offsets at least :data:`LANDING_EDGE` inside the window,
        then its edges brought in by that much (the paper's window: 30°, 29°, 31°, ... 26°, 34°, 25.1°, 34.9°)."""
        # (counted in degrees, rounded to 1e-9 deg: whole steps and the edges' 0.1 deg exactly)
        step, edge = np.degrees(LANDING_STEP), np.degrees(LANDING_EDGE)
        b = self.support_beta
        below = round(float(np.degrees(b - self.window[0])) - edge, 9)  # the room below support_beta [deg]
        above = round(float(np.degrees(self.window[1] - b)) - edge, 9)
        whole = np.arange(-np.floor(max(below, 0.0) / step), np.floor(max(above, 0.0) / step) + 1) * step
        edges = [v for v, beyond in ((-below, -below < whole.min()), (above, above > whole.max())) if beyond]
        offsets = np.concatenate([whole, edges])
        return b + np.radians(offsets[np.lexsort((offsets, np.abs(offsets)))])

    @property
    def swing_time(self) -> float:
        """Return and attach of one slot [s]."""
        return self.slot_time - self.transition

    @property
    def attach_time(self) -> float:
        """Preload and drag, the end of the swing on the surface [s]."""
        return self.preload_time + self.drag_time
