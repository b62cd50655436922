"""A posture for holding on: the body height, offset and tilt that maximise the worst tick's load factor.

The moment of gravity about the feet grows with the centre of mass's height over the surface and with its offset
from the feet's centre; on a wall or a ceiling it loads the upper feet in pull-off, and the motors carry the legs'
share. :func:`best_posture` chooses the body height over the surface, the body centre's offset from its path (in its
own x and y) and, on a plane, its pitch and roll relative to the path (the footholds where the path puts them) that
maximise the smallest load factor of the walk, with the limits that count (the pads and the motors by default).

The search is a bounded Nelder–Mead simplex (:func:`scipy.optimize.minimize`), a continuous method, over probe walks
of the same gait on the same surface (up to two cycles at a tick of at least 20 ms, the run's distribution alone,
without the other one's load factor beside it). The first probe, at the start, finds the walk's stretched timing
(:mod:`~spidersym.gait.timing`); the others walk at that timing as given, not stretched again. Every probe
is a full walk (:func:`~spidersym.gait.walk`), so the posture is within reach, inside the approach window and the
joint limits at every tick; a posture the gait cannot walk, or whose body plate would come within its half-thickness
of the surface, scores minus infinity. The search's final posture, its three next best probes and the nominal posture
are then walked as the run itself (its ticks, its model): the best of them is the answer, so the figure it predicts is
the figure the run reports, and it is never worse than the nominal posture's.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Mapping
from dataclasses import replace

import numpy as np

from ..defaults import BODY_CLEARANCE
from ..errors import SpiderSymError, ValidationError
from ..model import SpiderModel
from ..statics import Pad, StaticsOptions
from ..surfaces import Plane, Surface
from .params import MAX_TILT, GaitParams
from .timing import timing_of
from .trajectory import Posture, Trajectory
from .walk import walk

__all__ = ["Posture", "best_posture", "search_posture", "POSTURES", "MAX_PROBES", "PROBE_DT"]

#: The ``posture`` choices of :func:`~spidersym.gait.simulate`.
POSTURES = ("nominal", "hold")
#: The most probe walks of one search.
MAX_PROBES = 60
#: The probe walks' shortest tick [s].
PROBE_DT = 0.02
#: How many of the search's best postures the run's own walk verifies.
VERIFIED = 4
#: The largest body offset searched in either direction [m].
MAX_OFFSET = 0.03


def best_posture(model: SpiderModel, *, slope: float = 0.0, terrain: Surface | None = None, gait: str | None = None,
                 pad: Pad | Mapping | None = None, params: GaitParams | None = None, cycles: int = 1,
                 dt: float = 0.02, min_height: float | None = None, statics: StaticsOptions | None = None,
                 progress: Callable[[int, int], None] | None = None) -> Posture:
    """The posture that maximises the worst tick's load factor of a walk of ``cycles`` at ``dt`` (see the module
    docstring).

    Args:
        model, slope, terrain, gait, pad, statics: as for :func:`~spidersym.gait.simulate`.
        params: the gait's other parameters (its ``height``, ``body_offset`` and ``body_tilt`` are the search's start).
        cycles, dt: the walk's cycles and tick [s] (the probes': up to two cycles, a tick of at least :data:`PROBE_DT`).
        min_height: the least body height searched [m] (default half the nominal height).
        progress: called as ``progress(step, steps)``: each probe, then each of the run's own walks.

    Raises:
        ValidationError: bad input.
        GaitError: the gait cannot walk even the starting posture.
    """
    kw = dict(slope=slope, terrain=terrain, gait=gait, pad=pad, statics=statics)

    def run(p: GaitParams, n_cycles: int = cycles, step: float = dt) -> Trajectory:
        return walk(model, cycles=n_cycles, dt=step, params=p, **kw)

    surface = terrain if terrain is not None else Plane.incline(slope)
    quick = replace(statics or StaticsOptions(), other=False)

    def probe(p: GaitParams, rate_limited: bool) -> Trajectory:
        return walk(model, cycles=min(2, cycles), dt=max(dt, PROBE_DT), params=p, rate_limited=rate_limited,
                    **{**kw, "statics": quick})

    return search_posture(model, run, probe, params, isinstance(surface, Plane), min_height, progress)[0]


def search_posture(model: SpiderModel, run: Callable[[GaitParams], Trajectory],
                   probe: Callable[[GaitParams, bool], Trajectory], params: GaitParams | None, tilt: bool,
                   min_height: float | None = None,
                   progress: Callable[[int, int], None] | None = None) -> tuple[Posture, Trajectory]:
    """The search of :func:`best_posture` over ``probe(params, rate_limited)`` walks (the first rate-limited, the
    others at its stretched timing), then ``run`` of the nominal and the found posture: the chosen :class:`Posture`
    and its run's trajectory (``tilt``: whether pitch and roll are searched)."""
    from scipy.optimize import minimize

    start = time.perf_counter()
    base = params or GaitParams()
    if not isinstance(base, GaitParams):
        raise ValidationError(f"params must be a spidersym.gait.GaitParams, got {type(base).__name__}")
    h0 = base.height if base.height is not None else model.nominal_height
    low = 0.5 * model.nominal_height if min_height is None else float(min_height)
    if not 0.0 < low <= h0:
        raise ValidationError(f"min_height must be in (0, {h0:.4g}] m (the starting height), got {low!r}")
    probes = 0
    seen: list[tuple[float, tuple]] = []  # (the probe's score, its posture)
    timed: list[GaitParams] = []  # (the first probe's stretched timing, which the others keep)

    def at(x) -> GaitParams:
        return replace(base, height=float(x[0]), body_offset=(float(x[1]), float(x[2])),
                       body_tilt=(float(x[3]), float(x[4])) if tilt else base.body_tilt)

    def walked(x) -> Trajectory:
        if not timed:
            traj = probe(at(x), True)
            timed.append(traj.plan.params)
            return traj
        return probe(timing_of(at(x), timed[0]), False)

    n_steps = MAX_PROBES + VERIFIED + 1  # (the probes, then the run's own walks of the best postures and the nominal one)

    def cost(x) -> float:
        nonlocal probes
        probes += 1
        if progress is not None:
            progress(min(probes, MAX_PROBES), n_steps)
        if tilt and x[0] - model.len_hip * math.sin(math.acos(math.cos(x[3]) * math.cos(x[4]))) < BODY_CLEARANCE:
            return math.inf  # (the body plate's rim would touch the surface)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # (a probe's joint-space swings are the real run's to announce)
                lf = float(walked(x).load_factor.min())
        except SpiderSymError:
            return math.inf  # (a posture the gait cannot walk)
        seen.append((-min(lf, 1e6), tuple(float(v) for v in x)))
        return -min(lf, 1e6)

    x0 = np.array([h0, *base.body_offset, *(base.body_tilt if tilt else ())])
    steps = np.array([0.15 * h0, 0.01, 0.01, 0.1, 0.1][: len(x0)])
    bounds = [(low, 1.5 * h0), (-MAX_OFFSET, MAX_OFFSET), (-MAX_OFFSET, MAX_OFFSET)] + [(-MAX_TILT, MAX_TILT)] * (2 if tilt else 0)
    simplex = np.vstack([x0] + [x0 + np.eye(len(x0))[i] * steps[i] for i in range(len(x0))])
    simplex = np.clip(simplex, [b[0] for b in bounds], [b[1] for b in bounds])
    found = minimize(cost, x0, method="Nelder-Mead", bounds=bounds,
                     options={"initial_simplex": simplex, "maxfev": MAX_PROBES - 1, "xatol": 1e-4, "fatol": 1e-3})
    done = MAX_PROBES
    if progress is not None:
        progress(done, n_steps)
    nominal = run(at(x0))  # (the start's own error, where it cannot be walked)
    chosen, x = nominal, x0
    for _, xc in _best_distinct(seen, found.x, VERIFIED):  # the run's own walk decides between the probes' best
        done += 1
        if progress is not None:
            progress(done, n_steps)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                candidate = run(at(np.array(xc)))
        except SpiderSymError:
            continue  # (the probes' coarser walk found a posture the run's own ticks cannot walk)
        if candidate.load_factor.min() > chosen.load_factor.min():
            chosen, x = candidate, np.array(xc)
    if progress is not None:
        progress(n_steps, n_steps)
    p = Posture(float(x[0]), (float(x[1]), float(x[2])), float(chosen.load_factor.min()), float(nominal.load_factor.min()),
                probes, (float(x[3]), float(x[4])) if tilt else tuple(base.body_tilt), time.perf_counter() - start)
    return p, chosen


def _best_distinct(seen: list[tuple[float, tuple]], final, k: int) -> list[tuple[float, tuple]]:
    """The search's final point and the best-scored probes, ``k`` postures in all, each at least 1 mm or 0.5 deg
    (in some coordinate) from those before it."""
    out: list[tuple[float, tuple]] = [(-math.inf, tuple(float(v) for v in final))]
    for score, x in sorted(seen):
        if len(out) >= k:
            break
        if all(np.abs(np.subtract(x, y))[:3].max() > 1e-3 or np.abs(np.subtract(x, y))[3:].max(initial=0.0) > 0.0087
               for _, y in out):
            out.append((score, x))
    return out
