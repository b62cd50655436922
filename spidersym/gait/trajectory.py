"""A simulated walk: every tick's pose, joints, contacts, feet and statics."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..defaults import TIE
from ..model import SpiderModel
from ..stance import Stance
from ..statics import DirectionalPad, Pad, StaticsOptions
from ..surfaces import Surface
from .plan import GaitPlan
from .swing import true_runs

if TYPE_CHECKING:
    from .posture import Posture

__all__ = ["Trajectory"]

Array = NDArray[np.float64]


@dataclass
class Trajectory:
    """A walk sampled at every tick (T ticks, n legs).

    Attributes:
        t: (T,) time [s]; T_world_body: (T, 4, 4); pose: (T, 6) ZYZ pose [m, rad]; q: (T, n, 4) [rad].
        contact: (T, n) the supporting feet (support or detach; a foot preloading or dragging is on its surface
            but not supporting); foot: (T, n, 3) world foot positions [m]; approach: (T, n) approach angles to the
            surface under each foot [rad]; phase: (T, n) phase codes (:class:`~spidersym.gait.Phase`); normal:
            (T, n, 3) the surface's normal at each foot; surface_id: (T, n) the surface id under each foot;
            solver_status: (T,) the body solver's status per tick.
        force: (T, n, 3) the surface's force on each foot, world frame [N]; torque: (T, n, 4) motor torques [N m]
            (:mod:`spidersym.statics`); utilisation: (T, n); load_factor: (T,) (inf where nothing limits it);
            com: (T, 3) centre of mass, world [m]; binding: (T,) the binding ``(leg, limit)`` or ``None``.
        surface: the surface walked on; model: the model; pads: the pad(s); plan: the plan; posture: the posture
            chosen to hold on (``simulate(posture="hold")``), ``None`` for the nominal one.
        statics: the statics' settings (:class:`~spidersym.statics.StaticsOptions`: the limits that count, the cone,
            the distribution of ``force`` … ``binding``); other_load_factor: (T,) the other distribution's load factor
            (the passive split's where ``force`` is the minimax one: what a robot without force control holds).
    """

    t: Array
    T_world_body: Array
    pose: Array
    q: Array
    contact: NDArray[np.bool_]
    foot: Array
    approach: Array
    phase: NDArray[np.int64]
    normal: Array
    surface_id: NDArray[np.int64]
    solver_status: list[str]
    force: Array
    torque: Array
    utilisation: Array
    load_factor: Array
    com: Array
    binding: list
    surface: Surface
    model: SpiderModel
    pads: Pad | DirectionalPad | dict
    plan: GaitPlan = field(repr=False)
    posture: Posture | None = None
    statics: StaticsOptions | None = None
    other_load_factor: Array | None = None

    def stances(self) -> list[Stance]:
        """Every tick's supporting feet as a :class:`~spidersym.stance.Stance` (world points and normals), one object
        per support phase, as a controller holds it (a new one where the supporting feet change): what
        :meth:`spidersym.statics.ContactForceSolver.solve` takes pose after pose, warm-started."""
        out: list[Stance] = []
        prev = None
        for t in range(len(self.t)):
            legs = tuple(np.flatnonzero(self.contact[t]).tolist())
            pts = self.foot[t][list(legs)]
            if prev is None or prev[0] != legs or not np.allclose(prev[1], pts, rtol=0.0, atol=1e-12):
                prev = (legs, pts, Stance.of({k: self.foot[t, k] for k in legs}, {k: self.normal[t, k] for k in legs}))
            out.append(prev[2])
        return out

    def slip_events(self) -> list[dict]:
        """Intervals where the load factor drops below 1 (the pads cannot hold): start, end [s], the smallest load
        factor, the binding foot and limit at it (:meth:`binding_at`), the legs in contact."""
        events = []
        for i, j in true_runs(self.load_factor < 1.0):
            worst = i + _lowest(self.load_factor[i : j + 1])
            legs = sorted({self.model.leg_names[k] for r in range(i, j + 1) for k in np.flatnonzero(self.contact[r])})
            events.append({
                "t_start": float(self.t[i]), "t_end": float(self.t[j]), "min_load_factor": float(self.load_factor[worst]),
                "binding": self.binding_at(worst), "legs_in_contact": legs,
            })
        return events

    def binding_at(self, tick: int) -> dict | None:
        """The binding limit of ``tick`` as ``{"leg", "limit", "tied_with"}``: the limits that count (the feet in
        contact's pads, the motors) whose utilisation ties the tick's largest (within :data:`~spidersym.defaults.TIE`)
        bind together, and the first of them (pads in stance order, then motors) is the one named; the others as
        ``"L3"`` (a pad) or ``"L3 theta2"`` (a motor); ``None`` where nothing binds."""
        bind = self.binding[tick]
        if bind is None:
            return None
        limits = self.statics.limits if self.statics is not None else ("pads",)
        names, values = [], []
        if "pads" in limits:
            legs = np.flatnonzero(self.contact[tick])
            names += [self.model.leg_names[k] for k in legs]
            values += [float(self.utilisation[tick, k]) for k in legs]
        if "motors" in limits:
            util = np.abs(self.torque[tick]) / self.model.torque_limits_per_leg
            names += [f"{self.model.leg_names[k]} theta{j + 1}" for k in range(self.model.n_legs) for j in range(4)]
            values += util.ravel().tolist()
        top = max(values)
        me = bind[0] if not bind[1].startswith("theta") else f"{bind[0]} {bind[1]}"
        tied = [n for n, v in zip(names, values) if n != me and v >= top * (1.0 - TIE)]
        return {"leg": bind[0], "limit": bind[1], "tied_with": tied}

    @property
    def force_normal(self) -> Array:
        """(T, n) the forces' components along each foot's outward normal [N] (negative: pulling off)."""
        return np.einsum("tki,tki->tk", self.force, self.normal)

    @property
    def force_shear(self) -> Array:
        """(T, n) the forces' tangential magnitudes [N]."""
        tangential = self.force - self.force_normal[..., None] * self.normal
        return np.linalg.norm(tangential, axis=-1)

    def pad_of(self, leg: int) -> Pad | DirectionalPad:
        """The pad of ``leg`` (the default pad for a leg a mapping leaves out: one that never supports)."""
        if isinstance(self.pads, (Pad, DirectionalPad)):
            return self.pads
        by = {self.model.leg_index(k): v for k, v in self.pads.items()}
        return by.get(leg, Pad.default())

    @property
    def min_load_factor(self) -> tuple[float, int]:
        """The smallest load factor and its tick: the first within :data:`TIE` (relative) of it, so that ticks equal
        to rounding (a stance held still) name the earliest whatever the rounding."""
        i = _lowest(self.load_factor)
        return float(self.load_factor[i]), i

    @property
    def duration(self) -> float:
        """[s]."""
        return float(self.t[-1]) if len(self.t) else 0.0

    def speed(self) -> float:
        """Mean speed of the body [m/s] (distance from start to end over the duration)."""
        d = float(np.linalg.norm(self.pose[-1, :3] - self.pose[0, :3]))
        return d / self.duration if self.duration > 0 and math.isfinite(d) else 0.0


def _lowest(lf: Array) -> int:
    """The tick of the smallest load factor of ``lf (T,)``: the first within :data:`TIE` (relative) of it."""
    low = float(lf.min())
    return int(np.argmax(lf <= low + TIE * abs(low))) if math.isfinite(low) else int(np.argmin(lf))
