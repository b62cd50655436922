"""A posture for holding on: the body height and offset that maximise the worst tick's load factor.

The moment of gravity about the feet grows with the centre of mass's height over the surface and with its
offset from the feet's centre; on a wall or a ceiling it loads the upper feet in pull-off. :func:`best_posture`
chooses the body height over the surface and the body centre's offset from its path (in its own x and y, the
footholds where the path puts them) that maximise the smallest load factor over a probe walk of the same gait
on the same surface. Every probe is a full walk (:func:`~spidersym.gait.walk`), so the posture is within
reach, inside the approach window and the joint limits at every tick; a posture the gait cannot walk is
skipped. The search is a compass search: from the nominal posture, steps along each coordinate, halved when none
improves, to 1 % of the nominal height and 2.5 mm; the height stays at least ``min_height`` (by default half the
nominal one: room under the body for an uneven surface).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, replace

from ..errors import SpiderSymError, ValidationError
from ..model import SpiderModel
from ..statics import Pad, StaticsOptions
from ..surfaces import Surface
from .params import GaitParams
from .run import walk

__all__ = ["Posture", "best_posture", "POSTURES"]

#: The ``posture`` choices of :func:`~spidersym.gait.simulate`.
POSTURES = ("nominal", "hold")


@dataclass(frozen=True)
class Posture:
    """A body posture and what it holds.

    Attributes:
        height: body height over the surface [m].
        offset: the body centre's offset from its path in its own x and y [m].
        min_load_factor: the smallest load factor over the probe walk in this posture.
        nominal_min_load_factor: the same for the nominal posture (the nominal height, no offset).
        probes: walks simulated by the search.
    """

    height: float
    offset: tuple[float, float]
    min_load_factor: float
    nominal_min_load_factor: float
    probes: int

    def params(self, params: GaitParams | None = None) -> GaitParams:
        """``params`` (default :class:`GaitParams`) in this posture."""
        return replace(params or GaitParams(), height=self.height, body_offset=self.offset)


def best_posture(model: SpiderModel, *, slope: float = 0.0, terrain: Surface | None = None, gait: str | None = None,
                 pad: Pad | Mapping | None = None, params: GaitParams | None = None, cycles: int = 1,
                 dt: float = 0.02, min_height: float | None = None, statics: StaticsOptions | None = None) -> Posture:
    """The posture that maximises the worst tick's load factor of a probe walk (see the module docstring).

    Args:
        model, slope, terrain, gait, pad, statics: as for :func:`~spidersym.gait.simulate`.
        params: the gait's other parameters (its ``height`` and ``body_offset`` are the search's start).
        cycles, dt: the probe walks' cycles and tick [s].
        min_height: the least body height searched [m] (default half the nominal height).

    Raises:
        ValidationError: bad input.
        GaitError: the gait cannot walk even the starting posture.
    """
    base = params or GaitParams()
    if not isinstance(base, GaitParams):
        raise ValidationError(f"params must be a spidersym.gait.GaitParams, got {type(base).__name__}")
    h0 = base.height if base.height is not None else model.nominal_height
    low = 0.5 * model.nominal_height if min_height is None else float(min_height)
    if not 0.0 < low <= h0:
        raise ValidationError(f"min_height must be in (0, {h0:.4g}] m (the starting height), got {low!r}")
    probes = 0

    def worst(h: float, ox: float, oy: float) -> float:
        nonlocal probes
        probes += 1
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # (a probe's joint-space swings are the real run's to announce)
                traj = walk(model, slope=slope, terrain=terrain, gait=gait, pad=pad, cycles=cycles, dt=dt, statics=statics,
                            params=replace(base, height=h, body_offset=(ox, oy)))
        except SpiderSymError:
            return -math.inf  # (a posture the gait cannot walk)
        return float(traj.load_factor.min())

    x = [h0, *base.body_offset]
    best = start = worst(*x)
    if start == -math.inf:
        walk(model, slope=slope, terrain=terrain, gait=gait, pad=pad, cycles=cycles, dt=dt, params=base,
             statics=statics)  # (its error)
    steps = [0.2 * h0, 0.01, 0.01]
    floor = [0.01 * h0, 0.0025, 0.0025]
    while math.isfinite(best) and any(s >= f for s, f in zip(steps, floor)):
        moved = False
        for i in range(3):
            if steps[i] < floor[i]:
                continue
            for sign in (1.0, -1.0):
                trial = list(x)
                trial[i] += sign * steps[i]
                if trial[0] < low - 1e-12:
                    continue
                value = worst(*trial)
                if value > best + 1e-9:
                    x, best, moved = trial, value, True
                    break
        if not moved:
            steps = [s / 2.0 for s in steps]
    return Posture(float(x[0]), (float(x[1]), float(x[2])), best, start, probes)
