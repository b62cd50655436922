"""The run's route: the body's path over its surface and the number of cycles it takes.

On a plane the body walks a direction for some cycles, to a target, or through waypoints, and may turn. On a
terrain profile it walks along the profile until every foot stands on its last face (or for the cycles asked); up
a cylinder, along the axis for the cycles asked.
"""

from __future__ import annotations

import math

import numpy as np

from .._validate import as_float_array, scalar
from ..errors import ValidationError
from ..surfaces import Cylinder, Plane, Surface, Terrain
from .params import GaitParams
from .paths import BodyPath, CylinderPath, PlanePath, ProfilePath
from .schedule import ContactSchedule

__all__ = ["plane_route", "route", "MAX_AUTO_CYCLES"]

#: Most cycles a terrain run may take to bring every foot onto its last face.
MAX_AUTO_CYCLES = 400


def plane_route(plane: Plane, params: GaitParams, sched: ContactSchedule, height: float, cycles: int, direction: float,
                target, waypoints, turn: float) -> tuple[PlanePath, int]:
    """The path on a plane and its cycles: ``direction`` for ``cycles``, or to ``target``, or through ``waypoints``."""
    cycle_time = sched.n_slots * params.slot_time
    if waypoints is not None:
        pts = as_float_array(waypoints, "waypoints")
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 1 or not np.isfinite(pts).all():
            raise ValidationError(f"waypoints must be (m, 2) finite points of the surface's plane [m], got shape {pts.shape}")
        pts = np.vstack([[0.0, 0.0], pts])
        length = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
        cycles = max(1, math.ceil(length / params.stride - 1e-9)) if params.stride > 0 else cycles
        return PlanePath(plane, pts, length / (cycles * cycle_time), height, turn), cycles
    if target is not None:
        tx, ty = (scalar(v, "target") for v in target)
        dist = math.hypot(tx, ty)
        if dist == 0.0:
            raise ValidationError("target must differ from the start point (0, 0)")
        if params.stride <= 0:
            raise ValidationError("a target needs a stride > 0")
        cycles = max(1, math.ceil(dist / params.stride - 1e-9))
        return PlanePath(plane, [[0.0, 0.0], [tx, ty]], dist / (cycles * cycle_time), height, turn), cycles
    dist = params.stride * cycles
    end = [dist * math.cos(direction), dist * math.sin(direction)]
    speed = params.stride / cycle_time
    pts = [[0.0, 0.0], end] if dist > 0 else [[0.0, 0.0]]
    return PlanePath(plane, pts, speed, height, turn, duration=cycles * cycle_time), cycles



def route(surface: Surface, params: GaitParams, sched: ContactSchedule, height: float, cycles: int | None,
          direction: float, target, waypoints, turn: float, rear: float) -> tuple[BodyPath, int]:
    """The path over ``surface`` and its cycles; ``rear`` [m] is how far behind the body its rearmost foothold lies
    (a terrain run ends when it too is on the last face)."""
    if isinstance(surface, Plane):
        return plane_route(surface, params, sched, height, 1 if cycles is None else cycles, direction, target, waypoints, turn)
    kind = type(surface).__name__
    if target is not None or waypoints is not None or turn != 0.0 or direction != 0.0:
        raise ValidationError(f"on a {kind} the robot walks along it: direction, target, waypoints and turn apply to a plane")
    cycle_time = sched.n_slots * params.slot_time
    speed = params.stride / cycle_time
    if isinstance(surface, Cylinder):
        n = 1 if cycles is None else cycles
        return CylinderPath(surface, speed, height, n * cycle_time), n
    if isinstance(surface, Terrain):
        probe = ProfilePath(surface, speed, height, 0.0, params.corner_radius)
        if surface.n_faces > 1 and probe.start > probe.edges()[0][0] - rear:
            raise ValidationError(
                f"the terrain's first edge is {probe.edges()[0][0] - probe.start:.4g} m of path ahead of the start: the body "
                f"starts pitching there, so it must be at least the rear footholds' {rear:.4g} m ahead "
                f"(a corner behind or under the robot)")
        if cycles is None:
            if params.stride <= 0:
                raise ValidationError("a terrain run to its last face needs a stride > 0 (or give cycles)")
            need = probe.face_start(surface.n_faces - 1) + rear + 0.02 - probe.start
            cycles = max(1, math.ceil(need / params.stride))
            if cycles > MAX_AUTO_CYCLES:
                raise ValidationError(f"reaching the terrain's last face takes {cycles} cycles, over {MAX_AUTO_CYCLES}: a "
                                      f"longer stride, or fewer cycles asked for")
        return ProfilePath(surface, speed, height, cycles * cycle_time, params.corner_radius), cycles
    raise ValidationError(f"simulate walks on a Plane, a Cylinder or a Terrain, got {kind}")
