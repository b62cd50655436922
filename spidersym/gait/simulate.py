"""``simulate``: a walk of any gait over any surface, in the nominal posture or in the one that holds on best."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace

from ..backends import Backend
from ..errors import ValidationError
from ..model import SpiderModel
from ..statics import Pad, StaticsOptions
from ..surfaces import Plane, Surface
from .params import GaitParams
from .posture import POSTURES, PROBE_DT, search_posture
from .trajectory import Trajectory
from .walk import walk_spec
from .walk_spec import WalkSpec

__all__ = ["simulate"]


def simulate(
    model: SpiderModel,
    *,
    slope: float = 0.0,
    direction: float = 0.0,
    cycles: int | None = None,
    dt: float = 0.01,
    params: GaitParams | None = None,
    target: Sequence[float] | None = None,
    waypoints: Sequence | None = None,
    turn: float = 0.0,
    gait: str | None = None,
    pad: Pad | Mapping | None = None,
    terrain: Surface | None = None,
    statics: StaticsOptions | None = None,
    rate_limited: bool = True,
    posture: str = "nominal",
    progress: Callable[[int, int], None] | None = None,
    search_progress: Callable[[int, int], None] | None = None,
    backend: Backend | None = None,
    plan_progress: Callable[[int, int], None] | None = None,
) -> Trajectory:
    """Simulate a gait on an incline, a terrain profile or a pole.

    Args:
        model: the robot model.
        slope: the incline's slope sigma [rad], 0 (floor) … pi/2 (wall) … pi (ceiling).
        direction: direction of motion in the incline's plane from its "uphill" x axis towards its y axis [rad].
        cycles: cycles of the gait's schedule (>= 1; a tetrapod's fundamental steps; default 1, and on a terrain
            profile as many as bring every foot onto its last face); with ``target`` or ``waypoints``, as many as the
            path needs.
        dt: tick [s], 1e-4 … 0.1.
        params: gait parameters.
        target: a point ``(x, y)`` of the incline's plane (x uphill, y = y_W) [m] to walk to by the shortest path
            (instead of ``direction`` and ``cycles``).
        waypoints: points ``(m, 2)`` of the plane to walk through in turn (instead of ``target``).
        turn: turn about the surface's normal over the run [rad] (with no stride: in place).
        gait: a schedule of :data:`~spidersym.gait.GAITS` (default the alternating one: tetrapod, tripod, ...).
        pad: the feet's pads (default :meth:`~spidersym.statics.Pad.default`; or a
            :class:`~spidersym.statics.DirectionalPad`, or a mapping of every leg -> pad).
        statics: the statics' settings (default :class:`~spidersym.statics.StaticsOptions`: the exact cone, the pads
            and the motors counting, the minimax distribution, and the passive split's load factor beside it).
        rate_limited: stretch the slots where a joint would exceed the model's velocity or acceleration limits
            (:mod:`~spidersym.gait.timing`; the stretched parameters are the trajectory's ``plan.params``); ``False``:
            the timing of ``params`` as given.
        terrain: the surface instead of the incline: any :class:`~spidersym.surfaces.Plane`, a
            :class:`~spidersym.surfaces.Terrain` (walked along its profile) or a
            :class:`~spidersym.surfaces.Cylinder` (climbed along its axis).
        posture: ``"nominal"`` (the default: ``params``' height, or the nominal posture's, and no offset) or
            ``"hold"``: the body height, offset and (on a plane) tilt that maximise the worst tick's load factor,
            searched first by probe walks of up to two cycles (:func:`~spidersym.gait.best_posture`; at most
            :data:`~spidersym.gait.posture.MAX_PROBES`), the run then the better of that posture and the nominal one.
        progress: called as ``progress(tick, ticks)``.
        search_progress: with ``posture="hold"``, called as ``progress(step, steps)`` through the posture search.
        backend: the kinematics backend (default the model's).
        plan_progress: called as ``progress(step, steps)`` through a contact-sequence search (on a terrain over an
            edge the schedule's gait cannot cross, the run walks a planned free gait: docs/terrain.md).

    Raises:
        ValidationError: bad input; a run above the memory cap (:func:`~spidersym.gait.max_bytes`).
        GaitError: a foothold or swing the legs cannot reach inside their limits.
    """
    if posture not in POSTURES:
        raise ValidationError(f"posture must be one of {', '.join(POSTURES)}, got {posture!r}")
    spec = WalkSpec(slope=slope, direction=direction, cycles=cycles, dt=dt, params=params, target=target,
                    waypoints=waypoints, turn=turn, gait=gait, pad=pad, terrain=terrain, statics=statics, rate_limited=rate_limited)
    if posture == "nominal":
        return walk_spec(model, spec, progress=progress, backend=backend, plan_progress=plan_progress)
    # the probes: up to two cycles straight ahead at a tick of at least PROBE_DT, without the other distribution
    probe = replace(spec, direction=0.0, cycles=2 if spec.cycles is None else min(2, spec.cycles),
                    dt=max(spec.dt, PROBE_DT), target=None, waypoints=None, turn=0.0,
                    statics=replace(spec.statics, other=False))
    chosen, traj = search_posture(model, lambda p: walk_spec(model, replace(spec, params=p), backend=backend,
                                                                     plan_progress=plan_progress),
                                  lambda p, limited: walk_spec(model, replace(probe, params=p, rate_limited=limited and spec.rate_limited),
                                                               backend=backend), spec.params,
                                  isinstance(spec.surface, Plane), progress=search_progress)
    return replace(traj, posture=chosen)
