"""Kinematic simulation of a gait, with the statics of every tick.

At every tick (default 100 Hz) the body pose is solved with the optimisation API: a
:class:`~spidersym.optimize.BodyPoseTracker` per set of footholds (validated once, warm-started from the
previous tick: the held QP in the stance legs' redundant DOF) for the planned pose and the supporting feet.
Detaching legs follow their approach-angle ramp by the closed-form contact IK (their feet stay on their points);
legs off their footholds follow their swing paths by the free-flight IK, along their nearest branches. Every
foot in contact is placed by the exact contact IK, so no stance foot slides.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from ..backends import Backend
from ..errors import SpiderSymWarning
from ..model import SpiderModel
from ..optimize import BodyPoseTracker, QPWorkspace
from ..optimize.terms import ApproachAngle, ApproachWindow, Limit, Term, default_limits, default_terms
from ..pose import angle_difference
from ..stance import Stance
from .footholds import gentler
from .held_angle import Pin, candidate_of, held_path, leaving_joint, pinned_beta, pinned_joint
from .joint_swing import Descent, joint_swing
from .params import GaitParams
from .plan import GaitError, GaitPlan, PlanSamples
from .schedule import Phase
from .swing import branches, follow_branches, swing_candidates, true_runs
from .swing_angle import ik_candidates, offsets

__all__ = ["run_plan", "Joints"]

Array = NDArray[np.float64]

#: Extra approach angle [rad] tried, in turn, for a detaching leg whose ramp would leave its limits.
_DETACH_EXTRA = np.radians([0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0])
#: The phases' codes, as plain ints for the per-tick loop.
_SUPPORT, _DETACH, _RETURN, _ATTACH = Phase.SUPPORT.code, Phase.DETACH.code, Phase.RETURN.code, Phase.ATTACH.code


@dataclass
class Joints:
    """The solved walk: ``T_world_body (T, 4, 4)``, ``q (T, n, 4)`` [rad], the body solver's status per tick, the
    closed forms of its joint-space flights by ``(leg, first tick, last tick)`` (:mod:`~spidersym.gait.rates`), the
    sign ``(T, n)`` along which a swing foot's angle was moved past its reachable boundary and that swing's law
    ``(T, n, 4)`` (:class:`~spidersym.gait.swing.SwingCandidates`), the ``(tick, leg)`` whose angle
    stepped instead, and the pinned detaches (:mod:`~spidersym.gait.held_angle`)."""

    T_world_body: Array
    q: Array
    status: list[str]
    flights: dict = field(default_factory=dict)
    swing_sign: NDArray[np.int8] | None = None
    swing_law: Array | None = None
    steps: list[tuple[int, int]] = field(default_factory=list)
    pins: dict = field(default_factory=dict)


def tracker_terms(params: GaitParams) -> tuple[tuple[Term, ...], tuple[Limit, ...]]:
    """The body solver's objective terms and limits for a gait: the default ones, the approach optimum at the gait's
    ``support_beta`` and the approach window at its ``window``."""
    terms = tuple(replace(t, beta_opt=params.support_beta) if isinstance(t, ApproachAngle) else t for t in default_terms())
    low, high = params.window
    limits = tuple(ApproachWindow(low, high) if isinstance(lim, ApproachWindow) else lim for lim in default_limits())
    return terms, limits


class _Walker:
    """The per-tick state of :func:`run_plan`."""

    def __init__(self, model: SpiderModel, plan: GaitPlan, samples: PlanSamples, backend: Backend):
        self.model, self.plan, self.s, self.backend = model, plan, samples, backend
        self.params = plan.params
        self.terms, self.limits = tracker_terms(plan.params)
        self.workspace = QPWorkspace()
        self.swings = swing_candidates(model, backend, samples)
        self.fallback = frozenset(self.swings.steps)  # (tick, leg) whose swing angle falls back tick by tick
        self.steps: set[tuple[int, int]] = set(self.fallback)  # (tick, leg) whose joints step
        self.swing_q, self.swing_ok = self.swings.q, self.swings.ok
        self.tracker: BodyPoseTracker | None = None
        self.key = None
        self.prev_T = self.prev_q = None
        n = model.n_legs
        self.prev_beta = np.full(n, np.nan)
        self.candidate = np.zeros(n, dtype=np.intc)
        self.detach_start: dict[int, tuple[int, float]] = {}
        self.last_beta: dict[int, float] = {}
        self.pins: dict[tuple[int, int], Pin] = {}  # (leg, first detach tick) -> the joint held, to which tick
        self.detach_first: dict[int, int] = {}
        self.last_held: dict[int, float] = {}
        self.held_plan: dict[int, Array] = {}  # leg -> the held angle at each tick of its pinned detach, bodies as planned
        self.landing = samples.landing.tolist()
        self.run_end = {(a, k): b for k in range(n) for a, b in true_runs(samples.phase[:, k] >= Phase.RETURN.code)}
        self.resolved: dict[int, tuple[int, Array]] = {}
        self.dirty: set[int] = set()  # legs whose swing left the planned body pose: solved tick by tick
        self.jointwise: set[int] = set()  # legs on a joint-space swing (kept where the body leaves its plan)
        self.joint_runs: list[tuple[float, int]] = []  # (start time, leg) of every joint-space swing
        self.flights: dict = {}  # (leg, first tick, last tick) -> the closed form of a joint-space flight or descent

    def support(self, i: int, codes: list[int]):
        """The body and the stance joints at tick ``i`` (the tracker of this tick's footholds), and whether the body is
        where planned."""
        s = self.s
        support = [k for k, c in enumerate(codes) if c == _SUPPORT]
        landing = self.landing[i]
        key = tuple((k, landing[k]) for k in support)
        if key != self.key:
            stance = Stance(tuple(support), s.contact[i, support], s.normal[i, support], tuple(self.candidate[support].tolist()))
            self.tracker = BodyPoseTracker(self.model, stance, q0=self.prev_q, T0=self.prev_T, terms=self.terms,
                                           limits=self.limits, workspace=self.workspace, backend=self.backend)
            self.key = key
        body = s.body[i]
        res = self.tracker.solve(body, checked=False)  # (planned poses are rigid by construction)
        self.candidate[res.problem.stance.rows] = res.candidates
        return res, res.T_world_body is body or np.array_equal(res.T_world_body, body)

    def detach(self, i: int, codes: list[int], T: Array, Q: Array, beta_now: Array, planned: bool) -> None:
        """The detaching legs at tick ``i`` (``planned``: the body where planned): their approach-angle ramp, feet on
        their points."""
        s, p = self.s, self.params
        legs = [k for k, c in enumerate(codes) if c == _DETACH]
        if not legs:
            return
        slot = int(s.slot[i])
        for k in legs:
            if k not in self.detach_start or self.detach_start[k][0] != slot:
                self.last_beta.pop(k, None)
                start = self.prev_beta[k] if not np.isnan(self.prev_beta[k]) else p.support_beta
                self.detach_start[k] = (slot, float(start))
                self._pin(i, k, float(start))
        # the planned ramp, from the angle the leg detached at (or, for a joint held at its limit, the angle that keeps
        # it there: held_angle), never below the angle already reached; where the joints would leave their limits
        # (the body keeps moving), the metatarsus turns further, as detaching does anyway
        ramp = float(s.detach_ramp[i])
        betas = []
        for k in legs:
            b0 = self.detach_start[k][1]
            held = self._held(i, k, T, planned)
            if held is not None:
                betas.append(held + (p.detach_beta - held) * ramp)
            else:
                betas.append(max(b0 + (p.detach_beta - b0) * ramp, self.last_beta.get(k, -np.inf)))
        betas = np.array(betas)
        qd, ok = self._contact(legs, T, i, betas)
        # where the ramp leaves the limits, the extra angles below: a step (but on a walk's first tick); at a detach's
        # first tick the ramp then starts from the angle taken
        self.steps.update((i, k) for k, good in zip(legs, ok.tolist()) if not good and i)
        first = [not good and self.detach_first[k] == i and (k, i) not in self.pins for k, good in zip(legs, ok.tolist())]
        for extra in _DETACH_EXTRA:
            if ok.all():
                break
            trial = np.where(ok, betas, np.minimum(betas + extra, p.detach_beta + math.radians(5.0)))
            qt, okt = self._contact(legs, T, i, trial)
            take = ~ok & okt
            betas, qd, ok = np.where(take, trial, betas), np.where(take[:, None], qt, qd), ok | okt
        for k, b, restart in zip(legs, betas.tolist(), first):
            self.last_beta[k] = b
            if restart:
                self.detach_start[k] = (slot, b)
        bad = [self.model.leg_names[k] for k, good in zip(legs, ok) if not good]
        if bad:
            raise GaitError(f"t = {s.t[i]:.3f} s: detaching leg(s) {bad} cannot reach their approach-angle ramp within the "
                            f"joint limits; {gentler(p.stride, self.plan.path.height, self.model.nominal_height)}")
        Q[legs] = qd
        beta_now[legs] = betas

    def _pin(self, i: int, k: int, beta: float) -> None:
        """At the first detach tick ``i`` of leg ``k``: where the support held one of its joints at a limit (or would
        have to, at this tick), that joint and its contact-IK candidate (:mod:`~spidersym.gait.held_angle`), and the
        angle holding it there at every tick of the detach for the planned body poses."""
        self.detach_first[k] = i
        self.last_held.pop(k, None)
        if self.prev_q is None or not i:
            return
        s, T, q = self.s, self.prev_T, self.prev_q[k]
        cand = candidate_of(self.backend, k, (s.contact[i, k] - T[:3, 3]) @ T[:3, :3], beta, s.normal[i, k] @ T[:3, :3], q)
        j = i
        while j + 1 < len(s.t) and s.phase[j + 1, k] == _DETACH:
            j += 1
        R, c = s.body[i : j + 1, :3, :3], s.body[i : j + 1, :3, 3]
        p_body = np.einsum("tji,tj->ti", R, s.contact[i : j + 1, k] - c)
        n_body = np.einsum("tji,tj->ti", R, s.normal[i : j + 1, k])
        pin = pinned_joint(self.model, q)
        if pin is not None:
            pin = (pin[0], float(q[pin[0]]))  # (held where the support held it)
        else:  # the ramp's first angle past a limit at this tick: held at that limit
            pin = leaving_joint(self.model, self.backend, k, p_body[0], beta, n_body[0], cand)
            if pin is None:
                return
        self.pins[(k, i)] = pin = Pin(cand, *pin, j)
        self.held_plan[k] = held_path(self.backend, k, p_body, n_body, beta, *pin[:3])

    def _held(self, i: int, k: int, T: Array, planned: bool) -> float | None:
        """The angle holding a pinned detaching leg's joint at its limit at tick ``i`` (``None``: not pinned, or the
        angle is lost: from then on the ramp's from where it began, every tick of it a step)."""
        first = self.detach_first[k]
        pin = self.pins.get((k, first))
        if pin is None or i > pin.until:
            return None
        if planned:
            held = float(self.held_plan[k][i - first])
        else:
            s, R, c = self.s, T[:3, :3], T[:3, 3]
            held = float(pinned_beta(self.backend, k, ((s.contact[i, k] - c) @ R)[None], (s.normal[i, k] @ R)[None],
                                     np.array([self.last_held.get(k, self.detach_start[k][1])]), *pin[:3])[0])
        if not np.isfinite(held):
            self.pins[(k, first)] = pin._replace(until=i - 1)
            self.steps.update((x, k) for x in range(i, pin.until + 1))
            return None
        self.last_held[k] = held
        return held

    def _contact(self, legs: list[int], T: Array, i: int, betas: Array) -> tuple[Array, NDArray[np.bool_]]:
        out = self.backend.stance_legs(np.array(legs), self.candidate[legs], T, self.s.contact[i, legs], betas,
                                       self.s.normal[i, legs], min_conditioning=-np.inf)
        return out.q, out.ok

    def swing(self, i: int, codes: list[int], T: Array, Q: Array, planned: bool) -> None:
        """The legs off their footholds at tick ``i``: their precomputed branch runs, or a solve where the body left
        its plan (``planned``: the body where planned, the precomputed solutions hold)."""
        s = self.s
        legs = [k for k, c in enumerate(codes) if c >= _RETURN]
        if not legs:
            return
        previous = self.prev_q if self.prev_q is not None else Q
        for k in legs:
            if (i, k) in self.run_end:  # a run starts: follow its nearest branches from the lift-off joints
                b = self.run_end[(i, k)]
                jumps: list[int] = []
                run = follow_branches(self.swing_q[i : b + 1, k], self.swing_ok[i : b + 1, k], previous[k], jumps)
                self.jointwise.discard(k)
                stepped = [x for x in range(b + 1 - i) if (i + x, k) in self.fallback and s.phase[i + x, k] <= _ATTACH]
                if np.isnan(run).any() or jumps or stepped:  # (out of reach, onto another IK branch, or its angle
                    cut = run.copy()  # falling back tick by tick in the air: in joint space)
                    cut[min(jumps[:1] + stepped[:1], default=len(cut)):] = np.nan
                    flown = self._joint_run(i, b, k, previous[k], cut)
                    if (jumps or stepped) and np.isnan(flown).any():  # (no flight either: the steps, said)
                        self.steps.update((i + x, k) for x in jumps)
                        flown = run
                    run = flown
                self.resolved[k] = (i, run)
                self.dirty.discard(k)
            if not planned and k not in self.jointwise:
                self.dirty.add(k)
        for k in legs:
            qk = self._resolve(i, k, T, previous) if k in self.dirty else self.resolved[k][1][i - self.resolved[k][0]]
            if np.isnan(qk[0]):
                raise GaitError(f"t = {s.t[i]:.3f} s: the swing path of {self.model.leg_names[k]} leaves the reach or the joint "
                                f"limits; {gentler(self.params.stride, self.plan.path.height, self.model.nominal_height)}")
            Q[k] = qk

    def _joint_run(self, i: int, b: int, k: int, start: Array, run: Array) -> Array:
        """A swing run ``i..b`` whose planned foot path leaves the reach (or its IK branch): its flight in joint space
        (:func:`~spidersym.gait.joint_swing.joint_swing`) to the touch-down joints nearest ``start``; the part on
        the surface (preload, drag) as planned."""
        s = self.s
        phase = s.phase[i : b + 1, k]
        m = int(np.count_nonzero(phase <= Phase.ATTACH.code))  # the flight comes first
        land = i + m  # the first tick on the surface (preload, drag or support)
        if land >= len(s.t):
            return run
        T = s.body[land]
        R, p = T[:3, :3], T[:3, 3]
        on = s.phase[land, k] >= Phase.RETURN.code
        point = s.swing[land, k] if on else s.contact[land, k]
        beta = self.swings.beta[land, k] if on else self.plan.landing_beta(k, int(s.landing[land, k]))
        q, ok = branches(self.model, self.backend, k, ((point - p) @ R)[None], np.array([beta]), (s.normal[land, k] @ R)[None])
        if not ok[0].any():
            return run
        gap = np.abs(angle_difference(q[0], start)).max(axis=1)
        end = q[0, int(np.argmin(np.where(ok[0], gap, np.inf)))]
        flight = self._descent(i, m, k, point, beta, start, end)
        if flight is None:
            return run
        out = run.copy()
        out[:m] = flight
        self.steps -= {(x, k) for x in range(i, i + m)}  # (the flight, in joint space: no angle)
        if m < len(out):  # on the surface: its branches from the touch-down joints
            jumps: list[int] = []
            out[m:] = follow_branches(self.swing_q[land : b + 1, k], self.swing_ok[land : b + 1, k], end, jumps)
            self.steps.update((land + x, k) for x in jumps)
        self.jointwise.add(k)
        self.joint_runs.append((float(s.t[i]), k))
        return out

    def _descent(self, i: int, m: int, k: int, point: Array, beta: float, start: Array, end: Array) -> Array | None:
        """The flight ``i .. i + m - 1`` of a joint-space swing: a straight descent along the normal onto ``point``
        over its last quarter (from the lift height, at the landing angle ``beta``, by the quintic smoothstep, its IK
        branches followed back from ``end``) reached in joint space from ``start``; the whole flight in joint space
        where that descent is out of reach. Its closed forms go into :attr:`flights`."""
        s = self.s
        t = s.t
        n_down = max(2, m // 4) if m >= 8 else 0
        if n_down:
            ticks = np.arange(i + m - n_down, i + m)
            normal = self.plan.surface.normal_at(point)
            drop = Descent(point, normal, self.params.lift, float(t[ticks[0]]), float(t[i + m]))
            pts = drop.target(t[ticks])[0]
            T = s.body[ticks]
            p_body = np.einsum("tji,tj->ti", T[:, :3, :3], pts - T[:, :3, 3])
            n_body = np.einsum("tji,j->ti", T[:, :3, :3], normal)
            q, ok = ik_candidates(self.model, self.backend, k, p_body, np.full(n_down, beta), n_body)
            jumps: list[int] = []
            down = follow_branches(q[::-1], ok[::-1], end, jumps)[::-1]
            if not np.isnan(down).any() and not jumps:  # (at the landing angle on one branch; else all in joint space)
                head = joint_swing(self.model, self.backend, self.plan.surface, k, s.body[i : i + m - n_down], start, down[0],
                                   t[i - 1 : i + m - n_down + 1])
                if head is not None:
                    self.flights[(k, i, i + m - n_down - 1)] = head
                    self.flights[(k, i + m - n_down, i + m - 1)] = drop
                    return np.vstack([head.jets(t[i : i + m - n_down])[0], down])
        flight = joint_swing(self.model, self.backend, self.plan.surface, k, s.body[i : i + m], start, end, t[i - 1 : i + m + 1])
        if flight is None:
            return None
        self.flights[(k, i, i + m - 1)] = flight
        return flight.jets(t[i : i + m])[0]

    def _resolve(self, i: int, k: int, T: Array, previous: Array) -> Array:
        """One swing leg at one tick for the body where it is: the valid branch nearest the previous joints."""
        s = self.s
        R, p = T[:3, :3], T[:3, 3]
        p_body, n_body, beta = ((s.swing[i, k] - p) @ R)[None], (s.normal[i, k] @ R)[None], s.swing_beta[i, k : k + 1]
        sign = self.swings.sign[i, k : k + 1]
        if sign[0]:  # (the plan's angle moved past the reachable ones, for the body where it is)
            law = self.swings.law[i, k][None]
            beta = beta + np.nan_to_num(offsets(self.model, self.backend, k, p_body, beta, n_body, sign, law, s.t[i : i + 1]))
        q, ok = ik_candidates(self.model, self.backend, k, p_body, beta, n_body)
        if not ok.any():  # (not reachable here: the nearest angle that is, a step)
            self.steps.add((i, k))
            q, ok = branches(self.model, self.backend, k, p_body, beta, n_body)
        return follow_branches(q, ok, previous[k])[0]


def run_plan(model: SpiderModel, plan: GaitPlan, times: Array, *, backend: Backend | None = None,
             progress: Callable[[int, int], None] | None = None) -> tuple[PlanSamples, Joints]:
    """Solve a plan at ``times``: the samples of the plan and the body and joints of every tick."""
    backend = backend or model.backend
    samples = plan.sample(times)
    walker = _Walker(model, plan, samples, backend)
    ticks = len(times)
    out_T, out_q = np.empty((ticks, 4, 4)), np.empty((ticks, model.n_legs, 4))
    statuses: list[str] = []
    codes_list = samples.phase.tolist()
    contact = samples.phase <= Phase.DETACH.code
    for i in range(ticks):
        codes = codes_list[i]
        res, planned = walker.support(i, codes)
        statuses.append(res.status.value)
        T, Q, beta_now = res.T_world_body, res.q.copy(), res.approach.copy()
        walker.detach(i, codes, T, Q, beta_now, planned)
        walker.swing(i, codes, T, Q, planned)
        out_T[i], out_q[i] = T, Q
        walker.prev_T, walker.prev_q = T, Q
        walker.prev_beta = np.where(contact[i], beta_now, np.nan)
        if progress is not None:
            progress(i + 1, ticks)
    if walker.joint_runs:
        t0, k0 = walker.joint_runs[0]
        legs = sorted({model.leg_names[k] for _, k in walker.joint_runs})
        warnings.warn(f"{len(walker.joint_runs)} swing(s) of {', '.join(legs)} (the first of {model.leg_names[k0]} at "
                      f"t = {t0:.2f} s) left the reach along their planned foot path, or its IK branch (a step onto "
                      f"another): they ran in joint space from lift-off to touch-down instead, clear of the surface",
                      SpiderSymWarning, stacklevel=3)
    return samples, Joints(out_T, out_q, statuses, walker.flights, walker.swings.sign, walker.swings.law,
                            sorted(walker.steps),
                            walker.pins)
