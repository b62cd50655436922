"""The typed summary of a walk: frozen values whose :meth:`to_dict` is ``summary.json`` (SI units; degrees where a
field's name says so). :func:`spidersym.gait.outputs.summary` makes one from a trajectory."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

from ...statics import DirectionalPad, Pad

__all__ = ["Binding", "PeakRate", "PeakTorque", "PostureSummary", "RatesSummary", "RunSummary", "SlipEvent",
           "StaticsSummary"]


def _plain(value: Any) -> Any:
    """JSON-ready form of a field's value: parts as their dicts, tuples as lists, a pad as its figures with its kind."""
    if isinstance(value, _Part):
        return value.to_dict()
    if isinstance(value, (Pad, DirectionalPad)):
        return {"kind": "isotropic" if isinstance(value, Pad) else "directional", **vars(value)}
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


class _Part:
    """A frozen part of the summary: :meth:`to_dict` gives its fields, in order, under their names."""

    def to_dict(self) -> dict[str, Any]:
        """The part as ``summary.json`` holds it."""
        return {f.name: _plain(getattr(self, f.name)) for f in fields(self)}  # type: ignore[arg-type]


@dataclass(frozen=True)
class Binding(_Part):
    """The limit that binds at a tick: the foot (``leg``), the limit (``"shear"``, ``"pull_off"``, ``"theta2"``, ...)
    and the limits tied with it (``"L3"`` a pad, ``"L3 theta2"`` a motor)."""

    leg: str
    limit: str
    tied_with: tuple[str, ...]

    @classmethod
    def of(cls, bind: dict | None) -> Binding | None:
        """From :meth:`~spidersym.gait.Trajectory.binding_at`'s dict (``None`` where nothing binds)."""
        return None if bind is None else cls(bind["leg"], bind["limit"], tuple(bind["tied_with"]))


@dataclass(frozen=True)
class SlipEvent(_Part):
    """An interval where the load factor is below 1: start and end [s], its smallest load factor, the limit binding
    there, the legs in contact."""

    t_start: float
    t_end: float
    min_load_factor: float
    binding: Binding | None
    legs_in_contact: tuple[str, ...]

    @classmethod
    def of(cls, event: dict) -> SlipEvent:
        """From one of :meth:`~spidersym.gait.Trajectory.slip_events`."""
        return cls(event["t_start"], event["t_end"], event["min_load_factor"], Binding.of(event["binding"]),
                   tuple(event["legs_in_contact"]))


@dataclass(frozen=True)
class PeakTorque(_Part):
    """A joint's largest torque magnitude over the walk (signed, [N m]), its leg, tick, time [s] and limit [N m]."""

    torque_nm: float
    leg: str
    tick: int
    t_s: float
    limit_nm: float


@dataclass(frozen=True)
class PeakRate(_Part):
    """A joint's largest rate or acceleration magnitude over the walk (signed, [rad/s] or [rad/s^2]), its leg, time
    [s], its limit and the share of the limit it takes."""

    value: float
    leg: str
    t_s: float
    limit: float
    share: float


@dataclass(frozen=True)
class RatesSummary(_Part):
    """The joints' rates and accelerations (:mod:`~spidersym.gait.rates`) per joint (``theta1`` ..), the largest
    share of a limit (``max_share``: at most 1 where every joint is within its limits), and how much the slots'
    parts were stretched for them (``stretch``: ``transition`` (the detach), ``swing``; 1 where not); the dynamic
    and static smallest load factors (with and without the motion's inertial loads) and their difference; the
    ticks where a leg's joints step instead (``angle_steps``: :attr:`~spidersym.gait.Trajectory.angle_steps`, ``None``
    on a run read back)."""

    peak_rate_rad_s: dict[str, PeakRate]
    peak_acceleration_rad_s2: dict[str, PeakRate]
    max_share: float
    within_limits: bool
    stretch: dict[str, float]
    dynamic_min_load_factor: float | None
    static_min_load_factor: float | None
    dynamic_minus_static: float | None
    angle_steps: int | None = None


@dataclass(frozen=True)
class StaticsSummary(_Part):
    """The statics of a walk: the options (``None`` where the run has none), the load factor (``None`` where it is
    unlimited or NaN), the binding limit, the torques, the utilisation, the pads and the slip events."""

    limits: tuple[str, ...] | None
    cone: str | None
    distribution: str | None
    other_distribution: str | None
    other_min_load_factor: float | None
    holds_without_force_control: bool | None
    min_load_factor: float | None
    min_load_factor_unlimited: bool
    min_load_factor_tick: int
    min_load_factor_t_s: float
    binding: Binding | None
    holds: bool
    peak_torque: dict[str, PeakTorque]
    peak_torque_nm: float
    max_torque_utilisation: float
    max_utilisation: float | None
    max_utilisation_leg: str
    max_utilisation_t_s: float
    pad: Pad | DirectionalPad | dict[str, Pad | DirectionalPad]
    slip_events: tuple[SlipEvent, ...]

    @property
    def load_factor(self) -> float:
        """The smallest load factor as a number: ``inf`` where nothing limits it, NaN where it is not a number."""
        if self.min_load_factor_unlimited:
            return math.inf
        return math.nan if self.min_load_factor is None else self.min_load_factor


#: The fields only a posture chosen by the search has (left out of a nominal posture's dict).
_HOLD_ONLY = ("min_load_factor", "nominal_min_load_factor", "probes", "search_s")


@dataclass(frozen=True)
class PostureSummary(_Part):
    """The body's posture: ``kind`` ``"nominal"`` or ``"hold"`` (chosen to hold on), height [m], offset in the body's
    x and y [m], pitch and roll [deg]; for ``"hold"`` the search's worst load factors, probes and wall time [s]."""

    kind: str
    height_m: float
    offset_m: tuple[float, float]
    tilt_deg: tuple[float, float]
    min_load_factor: float | None = None
    nominal_min_load_factor: float | None = None
    probes: int | None = None
    search_s: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """The posture as ``summary.json`` holds it (a nominal posture without the search's fields)."""
        d = super().to_dict()
        return {k: v for k, v in d.items() if k not in _HOLD_ONLY} if self.kind == "nominal" else d


@dataclass(frozen=True)
class RunSummary(_Part):
    """Figures of a walk: motion, approach angles, joint margins, clearance, contact sets, statics.

    ``slope_deg`` is ``None`` off a plane; ``support_approach_deg`` (smallest, largest) and
    ``liftoff_approach_deg_min`` are ``None`` where no foot supported or lifted off; ``body_solver_status`` counts
    the ticks of each status; ``phase_codes`` names the codes of ``trajectory.npz``'s ``phase``.
    """

    gait: str
    gait_schedule: tuple[tuple[str, ...], ...]
    n_legs: int
    surface: str
    terrain: Any
    slope_deg: float | None
    faces_under_feet_at_end: tuple[int, ...]
    posture: PostureSummary
    duration_s: float
    ticks: int
    distance_travelled_m: float
    advance_per_cycle_m: tuple[float, ...]
    mean_speed_m_s: float
    support_window_deg: tuple[float, float]
    liftoff_deg: float
    support_approach_deg: tuple[float, float] | None
    liftoff_approach_deg_min: float | None
    min_joint_limit_margin_rad: float
    min_leg_clearance_m: float
    max_foot_slip_m: float
    contact_sets_follow_the_schedule: bool
    body_solver_status: dict[str, int]
    statics: StaticsSummary
    phase_codes: dict[str, int]
    rates: RatesSummary | None = None
