"""The contact-sequence planner for a terrain profile: the body's path (its height and the radius it pitches
along across a concave edge, chosen from :data:`HEIGHTS` and :data:`FILLETS`) and the transfers
(:class:`~spidersym.gait.contact_plan.search.Search`), as a plan the tracker walks (:class:`ContactPlan`)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ...backends import Backend
from ...errors import ValidationError
from ...model import SpiderModel
from ...statics import StaticsOptions
from ...surfaces import Terrain
from ..params import GaitParams
from ..plan import stance_radius
from ..timing import timing_of
from .check import Checker
from .free_gait import FreeGait, PlannedGait, PlannedPath, arc_knots
from .search import PlanningError, Search, Transfer

__all__ = ["ContactPlan", "plan_contacts", "HEIGHTS", "FILLETS"]

Array = NDArray[np.float64]

#: The body heights tried, as offsets from the gait's height [m], in turn.
HEIGHTS = (-0.008, 0.0, 0.008)
#: The radii of the body's path across a concave edge tried, as multiples of the gait's ``corner_radius``.
FILLETS = (1.5, 1.75, 1.0)


@dataclass(frozen=True)
class ContactPlan:
    """A planned contact sequence: ``transfers`` (legs, lift-off and landing arc indices, landing points),
    ``start`` (the feet at the start, ``(n, 3)`` [m]), ``arcs`` (the search's arc grid [m]), and the body's ``height``
    [m] and ``fillet`` [m]; :attr:`gait` is its :class:`~spidersym.gait.contact_plan.FreeGait`."""

    model: SpiderModel
    surface: Terrain
    params: GaitParams
    height: float
    fillet: float
    start: Array
    arcs: Array
    transfers: tuple[Transfer, ...]

    @property
    def most_in_air(self) -> int:
        """The most legs in the air at once."""
        return max(len(t.legs) for t in self.transfers)

    @property
    def gait(self) -> FreeGait:
        """The sequence as a schedule: one slot per transfer."""
        many = "one leg" if self.most_in_air == 1 else f"up to {self.most_in_air} legs"
        name = f"free gait ({many} at a time, {len(self.transfers)} transfers)"
        return FreeGait(name, tuple(t.legs for t in self.transfers), self.model.n_legs)

    def timed(self, timing: GaitParams) -> ContactPlan:
        """The same sequence walked with the parameters ``timing``: the plan's own but for the durations of the slot's
        parts (a walk stretched within the joints' rate limits, :func:`~spidersym.gait.timing.stretch`)."""
        if timing_of(timing, self.params) != self.params:
            raise ValidationError("a contact plan is walked at another timing only: the other gait parameters are the plan's")
        return replace(self, params=timing)

    def describe(self) -> str:
        """The gait, the body's height and the radius it pitches along."""
        return f"{self.gait.name}, the body at {self.height * 1000:.1f} mm pitching along {self.fillet * 1000:.0f} mm"

    def path(self) -> PlannedPath:
        """The body's path at the plan's pace."""
        arcs = np.array([self.arcs[self.transfers[0].start]] + [self.arcs[t.end] for t in self.transfers])
        knots = arc_knots(arcs, self.params)
        return PlannedPath(self.surface, 0.0, self.height, float(knots[0][-1]), self.fillet, start=float(self.arcs[0]),
                           knots=knots)

    def footholds(self) -> dict[int, Array]:
        """Each leg's foothold from each boundary on ``(n_slots + 1, 3)`` [m]."""
        feet = [self.start.copy()]
        for t in self.transfers:
            now = feet[-1].copy()
            now[list(t.legs)] = t.points
            feet.append(now)
        stacked = np.stack(feet)
        return {k: stacked[:, k] for k in range(self.model.n_legs)}

    def gait_plan(self, backend: Backend | None = None, fallback: str = "") -> PlannedGait:
        """The plan as the tracker walks it (its gait's name saying, after ``fallback``, what it stands in for)."""
        params = replace(self.params, height=self.height, corner_radius=self.fillet)
        gait = self.gait
        if fallback:
            gait = FreeGait(f"{gait.name}; {fallback}", gait.slots, gait.n_legs)
        plan = PlannedGait(self.model, self.path(), gait, params, self.footholds(), backend)
        plan.contact_plan = self
        return plan

    def to_dict(self) -> dict:
        """``plan.json``: the path, the transfers (legs, times, arcs, landing points and faces) and the body poses at
        every boundary (SI units, angles in degrees)."""
        plan = self.gait_plan()
        slot = self.params.slot_time
        bounds = np.arange(len(self.transfers) + 1) * slot
        T = plan.bodies(bounds)
        names = self.model.leg_names
        return {
            "gait": self.gait.name,
            "terrain": self.surface.describe(),
            "height_m": self.height,
            "fillet_m": self.fillet,
            "slot_time_s": slot,
            "start_footholds": {names[k]: self.start[k].tolist() for k in range(self.model.n_legs)},
            "transfers": [
                {"legs": [names[k] for k in t.legs], "lift_off_s": j * slot, "touch_down_s": (j + 1) * slot,
                 "arc_from_m": float(self.arcs[t.start] - self.arcs[0]), "arc_to_m": float(self.arcs[t.end] - self.arcs[0]),
                 "footholds": {names[k]: p.tolist() for k, p in zip(t.legs, t.points)},
                 "faces": {names[k]: int(f) for k, f in zip(t.legs, self.surface.face_at(t.points))}}
                for j, t in enumerate(self.transfers)],
            "body_poses": [{"t_s": float(b), "position_m": T[i, :3, 3].tolist(),
                            "pitch_deg": math.degrees(math.atan2(T[i, 2, 0], T[i, 0, 0]))} for i, b in enumerate(bounds)],
        }


def plan_contacts(model: SpiderModel, surface: Terrain, params: GaitParams, *, backend: Backend | None = None,
                  pad=None, statics: StaticsOptions | None = None,
                  progress: Callable[[int, int], None] | None = None) -> ContactPlan:
    """A contact sequence that takes ``model`` from the first face of ``surface`` onto its last.

    Raises:
        PlanningError: no path of :data:`HEIGHTS` x :data:`FILLETS` has a sequence; the message names the binding
            constraint of the try that went farthest (leg, joint limits or window, body pitch).
    """
    if not isinstance(surface, Terrain):
        raise ValidationError(f"the contact planner plans on a Terrain profile, got {type(surface).__name__}")
    backend = backend or model.backend
    base = params.height if params.height is not None else model.nominal_height
    radius = stance_radius(model, params, backend)
    rear = radius * max(0.0, float(-np.cos(model.mount_angles_array).min()))
    checker = Checker(model, backend, surface, params, pad, statics)
    best: PlanningError | None = None
    depth = -2  # (the farthest arc index a failed try reached; -1: it failed at its start stance)
    for dh in HEIGHTS:
        for f in FILLETS:
            h, fillet = base + dh, params.corner_radius * f
            geom = PlannedPath(surface, 0.0, h, 1.0, fillet, knots=(np.zeros(1), np.zeros(1)))
            end = geom.face_start(surface.n_faces - 1) + rear + 0.02
            search = Search(checker, geom, radius, end, params.drag)
            if not checker.plate_clear(search.T).all():
                continue
            try:
                transfers = search.run(progress)
            except PlanningError as exc:
                if search.deepest[0] > depth:
                    best, depth = exc, search.deepest[0]
                continue
            return ContactPlan(model, surface, params, h, fillet, search.start_state().feet, search.s,
                               tuple(transfers))
    raise best if best is not None else PlanningError("no body path clears the faces", "body plate")
