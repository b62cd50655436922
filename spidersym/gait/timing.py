"""The walk's timing within the joints' rate limits: where a joint would move faster than its velocity limit, or
accelerate harder than its acceleration limit, the part of the slot it moves in stretches.

Every motion of the plan is a time law over a part of the slot (the detach ramp over the transition; the swing,
preload and drag over the rest), so stretching a part by ``s`` divides the rates in it by ``s`` and the
accelerations by ``s^2``. :func:`stretch` gives each part the factor its worst joint needs (with
:data:`MARGIN`); the body's own motion slows with the longer slot.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ..model import SpiderModel
from .params import GaitParams
from .schedule import Phase

__all__ = ["MARGIN", "TIMING", "Stretch", "demand", "stretch", "timing_of"]

#: The gait parameters a walk's timing changes (a stretch changes them; the rest are the plan's geometry and rules).
TIMING = ("slot_time", "transition", "preload_time", "drag_time")
#: The factor a stretch adds beyond what the peaks ask for (the walk's geometry moves a little with its timing).
MARGIN = 1.04
#: The largest factor one stretch applies to a part of the slot.
MAX_FACTOR = 3.0


@dataclass(frozen=True)
class Stretch:
    """How much the walk's slot parts were stretched to keep the joints within their rate limits: ``transition``
    (the detach) and ``swing`` (return, attach, preload, drag) factors, 1 where nothing had to."""

    transition: float = 1.0
    swing: float = 1.0

    @property
    def stretched(self) -> bool:
        """Whether any part of the slot was stretched."""
        return self.transition > 1.0 or self.swing > 1.0


def demand(model: SpiderModel, qd: NDArray[np.float64], qdd: NDArray[np.float64]) -> NDArray[np.float64]:
    """(T, n) the time factor each leg needs at each tick: ``max(|qd| / v_max, sqrt(|qdd| / a_max))`` over its
    joints (at most 1: within its limits)."""
    v = np.abs(qd) / model.velocity_limits_per_leg
    a = np.sqrt(np.abs(qdd) / model.acceleration_limits_per_leg)
    return np.maximum(v, a).max(axis=2)


def stretch(model: SpiderModel, params: GaitParams, phase: NDArray[np.int64], qd: NDArray[np.float64],
            qdd: NDArray[np.float64], done: Stretch) -> tuple[GaitParams, Stretch] | None:
    """The parameters of a slower walk where a joint exceeds its limits (and the stretch so far, ``done``, times the
    new one), or ``None`` where every joint is within them."""
    need = demand(model, qd, qdd)
    if need.max() <= 1.0:
        return None
    detach = need[phase == Phase.DETACH.code]
    rest = need[phase != Phase.DETACH.code]
    f_t = min(MAX_FACTOR, MARGIN * float(detach.max())) if detach.size and detach.max() > 1.0 else 1.0
    f_s = min(MAX_FACTOR, MARGIN * float(rest.max())) if rest.size and rest.max() > 1.0 else 1.0
    swing = params.swing_time * f_s
    new = replace(params, transition=params.transition * f_t, slot_time=params.transition * f_t + swing,
                  preload_time=params.preload_time * f_s, drag_time=params.drag_time * f_s)
    return new, Stretch(done.transition * f_t, done.swing * f_s)


def timing_of(params: GaitParams, timed: GaitParams) -> GaitParams:
    """``params`` at the timing (:data:`TIMING`) of ``timed``."""
    return replace(params, **{f: getattr(timed, f) for f in TIMING})
