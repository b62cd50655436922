"""The alternate-tetrapod gait: its timing, the body's path, the footholds and the swing paths.

A *fundamental step* (``step_time``) is two half-steps. In half-step h, one group supports (A for even
h, B for odd h) while the other is in its motion phase: it first *detaches* (feet still on their
points, the metatarsus turning until the approach angle passes 70°) during the ``transition`` at the
start of the half-step, when all eight feet are in contact; then it *returns* (lift, retract towards the
body, swing about theta1, extend) and *attaches* (the foot comes down on its next foothold at the support
approach angle) by the half-step's end, when it starts to support.

The body moves at constant velocity, parallel to the substrate at a set height. The foothold of a leg
lies along its mount direction at ``stance_radius`` from the body centre, relative to the body pose at
the middle of its coming support interval, so
that front legs go from extended to retracted, back legs push from retracted to extended, and the
lateral legs row.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from .._validate import scalar
from ..errors import SpiderSymError, ValidationError
from ..model import GROUP_A, GROUP_B, SpiderModel
from ..plane import Plane
from ..pose import make_transform

__all__ = ["Phase", "GaitParams", "GaitPlan", "GaitError", "PlanSamples"]


class GaitError(SpiderSymError):
    """The gait cannot be carried out as planned (a foothold or swing path out of reach)."""


class Phase(Enum):
    """A leg's phase; ``code`` is the integer stored in trajectories."""

    SUPPORT = 0
    DETACH = 1
    RETURN = 2
    ATTACH = 3

    @property
    def code(self) -> int:
        """The integer code of the phase."""
        return self.value


@dataclass(frozen=True)
class GaitParams:
    """Gait parameters (SI units).

    Attributes:
        stride: body advance per fundamental step [m].
        step_time: duration of a fundamental step [s].
        transition: all-eight-in-contact overlap at the start of each half-step [s].
        height: body height above the substrate [m] (default: the nominal posture's).
        lift: swing foot clearance above the substrate [m].
        retract: how far the swing foot is pulled towards the body mid-swing [m].
        support_beta: approach angle at touch-down [rad] (30°).
        detach_beta: approach angle reached before lift-off [rad] (72°, past 70°).
        attach_fraction: last part of the swing counted as attaching.
        stance_radius: distance of the footholds from the body centre, in the substrate plane [m];
            default ``len_hip + 0.923 (r_nominal - len_hip)`` with ``r_nominal`` the nominal posture's
            foot distance (0.1735 m for the default model: a little inside the nominal foot leaves
            room to detach at 72°).
    """

    stride: float = 0.03
    step_time: float = 2.0
    transition: float = 0.2
    height: float | None = None
    lift: float = 0.02
    retract: float = 0.015
    support_beta: float = float(np.radians(30.0))
    detach_beta: float = float(np.radians(72.0))
    attach_fraction: float = 0.3
    stance_radius: float | None = None

    def __post_init__(self) -> None:
        for name in ("stride", "step_time", "transition", "lift", "retract", "support_beta", "detach_beta", "attach_fraction"):
            value = scalar(getattr(self, name), name)
            if value < 0 or (name in ("step_time",) and value == 0):
                raise ValidationError(f"{name} must be {'> 0' if name == 'step_time' else '>= 0'}, got {value}")
        if self.transition >= self.step_time / 2:
            raise ValidationError(f"transition ({self.transition} s) must be shorter than a half-step ({self.step_time / 2} s)")
        if self.stance_radius is not None and scalar(self.stance_radius, "stance_radius") <= 0:
            raise ValidationError(f"stance_radius must be > 0 m, got {self.stance_radius}")
        if self.height is not None and scalar(self.height, "height") <= 0:
            raise ValidationError(f"height must be > 0 m, got {self.height}")
        if not 0 < self.attach_fraction < 1:
            raise ValidationError(f"attach_fraction must be in (0, 1), got {self.attach_fraction}")


#: Default footholds: this fraction of the nominal foot's distance from the hip (see GaitParams).
STANCE_FRACTION = 0.923


def _smooth(s: NDArray[np.float64]) -> NDArray[np.float64]:
    """Smoothstep of ``s`` clipped to [0, 1]."""
    s = np.clip(s, 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


@dataclass(frozen=True)
class PlanSamples:
    """The plan sampled at T times (:meth:`GaitPlan.sample`); NaN where an entry does not apply.

    Attributes:
        t: (T,) times [s]; body: (T, 4, 4) planned ``T_world_body``; half_step: (T,) half-step index;
        phase: (T, 8) phase codes (:class:`Phase`); landing: (T, 8) the boundary index of each leg's
        last touch-down (its foothold's index); contact: (T, 8, 3) the contact point of each leg in
        contact (support or detach) [m]; swing: (T, 8, 3) the swing target of each leg in return or
        attach [m]; swing_beta: (T, 8) its approach angle [rad]; detach_ramp: (T,) the fraction (0…1)
        of the detach ramp reached (see :meth:`GaitPlan.detach_beta`).
    """

    t: NDArray[np.float64]
    body: NDArray[np.float64]
    half_step: NDArray[np.int64]
    phase: NDArray[np.int64]
    landing: NDArray[np.int64]
    contact: NDArray[np.float64]
    swing: NDArray[np.float64]
    swing_beta: NDArray[np.float64]
    detach_ramp: NDArray[np.float64]


class GaitPlan:
    """Timing, body path, footholds and swing paths of an alternate-tetrapod walk.

    Args:
        model: the robot model.
        plane: the substrate.
        direction: direction of motion in the substrate plane, from its x axis ("uphill") towards its
            y axis [rad].
        half_steps: number of half-steps (two per fundamental step).
        params: gait parameters.
        last_stride_fraction: the last fundamental step's stride as a fraction of ``stride`` (to stop
            exactly on a target point).
        origin: the body's start in the world (default: over the plane's point).
    """

    def __init__(
        self,
        model: SpiderModel,
        plane: Plane,
        direction: float,
        half_steps: int,
        params: GaitParams,
        *,
        last_stride_fraction: float = 1.0,
        origin: NDArray[np.float64] | None = None,
    ):
        self.model = model
        self.plane = plane
        self.params = params
        self.half_steps = int(half_steps)
        self.half = params.step_time / 2.0
        self.duration = self.half_steps * self.half
        R = plane.rotation
        self.R = R
        height = params.height if params.height is not None else model.nominal_height
        start = np.array(plane.point) if origin is None else plane.project(origin)
        self.origin = start + plane.n * height
        self.direction_world = math.cos(direction) * R[:, 0] + math.sin(direction) * R[:, 1]
        self.speed = params.stride / params.step_time
        self.last_fraction = float(last_stride_fraction)
        self.groups = (tuple(model.leg_index(n) for n in GROUP_A), tuple(model.leg_index(n) for n in GROUP_B))
        theta0 = model.mount_angles_array
        radius = params.stance_radius
        if radius is None:
            nominal = float(np.hypot(*model.leg_fk(0, model.nominal)[:2, 3]))
            radius = model.len_hip + STANCE_FRACTION * (nominal - model.len_hip)
        self.stance_radius = radius
        self._stance_feet = np.stack([radius * np.cos(theta0), radius * np.sin(theta0), np.full(8, -height)], axis=1)
        self._footholds: dict[tuple[int, int], NDArray[np.float64]] = {}
        self._landing_beta: dict[tuple[int, int], float] = {}

    # ---------------------------------------------------------------- body path
    # Every quantity of the plan is computed for arrays of times (``sample`` takes them all at once);
    # the methods of one time are those at a single time.
    def distance(self, t: float) -> float:
        """Body advance along the direction at time ``t`` [m]."""
        return float(self._distances(np.array([t], dtype=np.float64))[0])

    def _distances(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        tc = np.clip(t, 0.0, self.duration)
        last_start = self.duration - self.params.step_time if self.half_steps >= 2 else 0.0
        if self.last_fraction == 1.0:
            return self.speed * tc
        return np.where(tc <= last_start, self.speed * tc, self.speed * last_start + self.speed * self.last_fraction * (tc - last_start))

    def body(self, t: float) -> NDArray[np.float64]:
        """Planned ``T_world_body`` at time ``t``."""
        return make_transform(self.R, self.origin + self.distance(t) * self.direction_world)

    # ---------------------------------------------------------------- timing
    def half_step(self, t: float) -> int:
        """Index of the half-step at time ``t`` (the last one at the very end)."""
        return int(self._half_steps(np.array([t], dtype=np.float64))[0])

    def _half_steps(self, t: NDArray[np.float64]) -> NDArray[np.int64]:
        return np.minimum((t // self.half).astype(np.int64), self.half_steps - 1)

    def support_group(self, h: int) -> tuple[int, ...]:
        """Legs supporting during half-step ``h``."""
        return self.groups[h % 2]

    def moving_group(self, h: int) -> tuple[int, ...]:
        """Legs in their motion phase during half-step ``h``."""
        return self.groups[(h + 1) % 2]

    def phase(self, t: float, leg: int) -> Phase:
        """Phase of ``leg`` at time ``t``."""
        return Phase(int(self._phases(leg, np.array([t], dtype=np.float64))[0]))

    def _phases(self, leg: int, t: NDArray[np.float64]) -> NDArray[np.int64]:
        h = self._half_steps(t)
        local = t - h * self.half
        s = (local - self.params.transition) / (self.half - self.params.transition)
        supporting = (h % 2 == (0 if leg in self.groups[0] else 1)) | (t >= self.duration)
        moving = np.where(
            local < self.params.transition, Phase.DETACH.code,
            np.where(s >= 1.0 - self.params.attach_fraction, Phase.ATTACH.code, Phase.RETURN.code),
        )
        return np.where(supporting, Phase.SUPPORT.code, moving)

    # ---------------------------------------------------------------- footholds and swings
    def foothold(self, leg: int, h: int) -> NDArray[np.float64]:
        """Where ``leg`` stands from the end of half-step ``h - 1`` on (``h = 0``: the start) [m]."""
        key = (leg, h)
        if key not in self._footholds:
            if h <= 0:
                # the first supporting group stands for a whole support interval from the start; the other
                # group detaches at once
                first = leg in self.support_group(0)
                T = self.body((self.half + self.params.transition) / 2.0 if first else 0.0)
            else:
                land = h * self.half
                T = self.body(min(land + (self.half + self.params.transition) / 2.0, self.duration))
            p = T[:3, :3] @ self._stance_feet[leg] + T[:3, 3]
            self._footholds[key] = self.plane.project(p)
        return self._footholds[key]

    def landing(self, leg: int, t: float) -> int:
        """The boundary index b of the leg's last touch-down at or before ``t`` (0: the start)."""
        return int(self._landings(leg, np.array([t], dtype=np.float64))[0])

    def _landings(self, leg: int, t: NDArray[np.float64]) -> NDArray[np.int64]:
        bounds = np.array([h + 1 for h in range(self.half_steps) if leg in self.moving_group(h)], dtype=np.int64)
        if len(bounds) == 0:
            return np.zeros(len(t), dtype=np.int64)
        count = np.searchsorted(bounds * self.half, t + 1e-12, side="right")  # touch-downs at or before t
        return np.where(count > 0, bounds[np.maximum(count - 1, 0)], 0)

    def contact_point(self, leg: int, t: float) -> NDArray[np.float64]:
        """Where a leg in contact at time ``t`` stands [m]."""
        return self.foothold(leg, self.landing(leg, t))

    def landing_beta(self, leg: int, b: int) -> float:
        """Approach angle at touch-down on foothold ``b``: the one in the support window (25–35°)
        closest to ``support_beta`` for which the leg is inside its joint limits there."""
        key = (leg, b)
        if key not in self._landing_beta:
            self._landing_betas([key])
        return self._landing_beta[key]

    def _landing_betas(self, keys: list[tuple[int, int]]) -> None:
        """:meth:`landing_beta` of every ``(leg, b)`` of ``keys`` at once (cached): every candidate
        angle of every foothold through one batched pitch and free-flight IK."""
        from ..optimize.problem import engine

        keys = [k for k in dict.fromkeys(keys) if k not in self._landing_beta]
        if not keys:
            return
        kin = engine(self.model)
        offsets = np.radians(np.array([0, -1, 1, -2, 2, -3, 3, -4, 4, -4.9, 4.9]))
        m = len(offsets)
        n_body = self.R.T @ self.plane.n
        ok = np.zeros((len(keys), m), dtype=bool)
        p_body = np.array([self.R.T @ (self.foothold(leg, b) - self.body(min(b * self.half, self.duration))[:3, 3]) for leg, b in keys])
        legs = np.array([leg for leg, _ in keys])
        for leg in np.unique(legs).tolist():
            rows = np.flatnonzero(legs == leg)
            # the first candidate (the usual one) of every foothold of this leg, then the others where it fails
            for cand in (slice(0, 1), slice(1, m)):
                todo = rows[~ok[rows].any(axis=1)]
                if len(todo) == 0:
                    break
                c = len(offsets[cand])
                P = np.repeat(p_body[todo], c, axis=0)
                beta = np.tile(self.params.support_beta + offsets[cand], len(todo))
                phi, reached = kin.pitch(leg, P, beta, n_body)
                q, valid = kin.leg_ik(leg, P, phi)  # (., branch, joint)
                inside = self.model.within_limits(q, checked=False).any(axis=-1)
                ok[todo, cand] = (reached & valid[:, 0] & inside).reshape(len(todo), c)
        for i, (leg, b) in enumerate(keys):
            if not ok[i].any():
                raise GaitError(
                    f"foothold {b} of {self.model.leg_names[leg]} at {np.round(self.foothold(leg, b), 4).tolist()} m cannot be "
                    f"reached inside the joint limits at any approach angle of the support window; try a smaller stride "
                    f"(now {self.params.stride} m) or another stance_radius (now {self.stance_radius:.4f} m)"
                )
            self._landing_beta[(leg, b)] = float(self.params.support_beta + offsets[int(np.argmax(ok[i]))])

    def detach_beta(self, t: float, start_beta: float) -> float:
        """Approach angle of a detaching leg at time ``t``, from ``start_beta`` to ``detach_beta``
        (reached at 3/4 of the transition, then held)."""
        ramp = float(self._detach_ramps(np.array([t], dtype=np.float64))[0])
        return start_beta + (self.params.detach_beta - start_beta) * ramp

    def _detach_ramps(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        # the ramp ends at 3/4 of the transition and holds: past 70 deg before lift-off at any tick
        if self.params.transition <= 0:
            return np.ones(len(t))
        return _smooth((t - self._half_steps(t) * self.half) / (0.75 * self.params.transition))

    def swing(self, leg: int, t: float) -> tuple[NDArray[np.float64], float]:
        """Swing foot target (world) [m] and approach angle [rad] of a leg in RETURN or ATTACH."""
        p, beta = self._swings(leg, np.array([t], dtype=np.float64))
        return p[0], float(beta[0])

    def _swings(self, leg: int, t: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Swing targets ``(n, 3)`` [m] and approach angles ``(n,)`` [rad] of ``leg`` at times ``t`` of its
        return or attach: along the ground from foothold to foothold, lifted, pulled towards the body
        early and extended late."""
        params = self.params
        h = self._half_steps(t)
        s = (t - h * self.half - params.transition) / (self.half - params.transition)
        footholds = np.array([self.foothold(leg, b) for b in range(self.half_steps + 1)])
        start = footholds[self._landings(leg, h * self.half + params.transition)]
        end = footholds[h + 1]
        n = self.plane.n
        body = self.origin + self._distances(t)[:, None] * self.direction_world
        centre = body - np.outer((body - np.array(self.plane.point)) @ n, n)
        p = start + (end - start) * _smooth(s)[:, None]
        radial = p - centre
        radial -= np.outer(radial @ n, n)
        u = radial / np.maximum(np.linalg.norm(radial, axis=1), 1e-12)[:, None]
        s = np.clip(s, 0.0, 1.0)
        lift = np.sin(np.pi * s)
        pull = lift * (1.0 - s) * 2.0  # retract early, extend to the foothold late
        p = p + np.outer(lift * params.lift, n) - u * (params.retract * pull)[:, None]
        boundaries, where = np.unique(h + 1, return_inverse=True)
        landing = np.array([self.landing_beta(leg, int(b)) for b in boundaries])[where]
        ramp = _smooth(np.minimum(1.0, s / (1.0 - params.attach_fraction / 2)))
        return p, params.detach_beta + (landing - params.detach_beta) * ramp

    # ---------------------------------------------------------------- the whole plan at once
    def sample(self, times: NDArray[np.float64]) -> PlanSamples:
        """Everything the simulator needs of the plan at ``times`` [s], computed at once (the numbers of
        :meth:`body`, :meth:`phase`, :meth:`landing`, :meth:`contact_point`, :meth:`swing` and
        :meth:`detach_beta`)."""
        t = np.asarray(times, dtype=np.float64)
        T = len(t)
        body = np.zeros((T, 4, 4))
        body[:, :3, :3] = self.R
        body[:, :3, 3] = self.origin + self._distances(t)[:, None] * self.direction_world
        body[:, 3, 3] = 1.0
        phase = np.empty((T, 8), dtype=np.int64)
        landing = np.empty((T, 8), dtype=np.int64)
        contact = np.full((T, 8, 3), np.nan)
        swing = np.full((T, 8, 3), np.nan)
        swing_beta = np.full((T, 8), np.nan)
        h = self._half_steps(t)
        self._landing_betas([(leg, int(b) + 1) for leg in range(8) for b in np.unique(h) if leg in self.moving_group(int(b))])
        for leg in range(8):
            phase[:, leg] = self._phases(leg, t)
            landing[:, leg] = self._landings(leg, t)
            touching = phase[:, leg] <= Phase.DETACH.code
            footholds = np.array([self.foothold(leg, b) for b in range(self.half_steps + 1)])
            contact[touching, leg] = footholds[landing[touching, leg]]
            if not touching.all():
                swing[~touching, leg], swing_beta[~touching, leg] = self._swings(leg, t[~touching])
        return PlanSamples(t, body, h, phase, landing, contact, swing, swing_beta, self._detach_ramps(t))
