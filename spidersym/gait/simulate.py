"""Kinematic simulation of the alternate-tetrapod gait on an inclined plane, with adhesion control.

At every tick (default 100 Hz) the body pose is solved with the optimisation API, a
:class:`~spidersym.optimize.BodyPoseTracker` per set of footholds (validated once, warm-started from
the previous tick: the QP in the stance legs' redundant DOF; OSQP kept set up in a
:class:`~spidersym.optimize.QPWorkspace`) for the planned pose and the supporting feet; detaching legs follow their approach-angle
ramp by the closed-form contact IK (their feet stay on their points); swinging legs follow their swing
paths by the free-flight IK. Every foot in contact is placed by the exact contact IK, so no stance foot
slides.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .. import numeric
from .._validate import scalar
from ..errors import ValidationError
from ..model import N_LEGS, SpiderModel
from ..optimize import BodyPoseTracker, QPWorkspace
from ..optimize.problem import engine
from ..plane import Plane
from ..pose import angle_difference
from .adhesion import SAFETY_FACTOR, AdhesionModel
from .plan import GaitError, GaitParams, GaitPlan, Phase

__all__ = ["GaitError", "Trajectory", "simulate", "true_runs"]


@dataclass
class Trajectory:
    """A simulated walk, sampled at every tick (T ticks).

    Attributes:
        t: (T,) time [s]; T_world_body: (T, 4, 4); pose: (T, 6) ZYZ pose [m, rad]; q: (T, 8, 4) [rad];
        contact: (T, 8) bool; foot: (T, 8, 3) world foot positions [m]; approach: (T, 8) [rad];
        phase: (T, 8) phase codes (:class:`~spidersym.gait.Phase`: 0 support, 1 detach, 2 return,
        3 attach); adhesion_margin: (T,) adhesion of the feet in contact over gravity's demand (inf
        where there is none); solver_status: (T,) the body solver's status per tick.
    """

    t: NDArray[np.float64]
    T_world_body: NDArray[np.float64]
    pose: NDArray[np.float64]
    q: NDArray[np.float64]
    contact: NDArray[np.bool_]
    foot: NDArray[np.float64]
    approach: NDArray[np.float64]
    phase: NDArray[np.int64]
    adhesion_margin: NDArray[np.float64]
    solver_status: list[str]
    plane: Plane
    model: SpiderModel
    adhesion: AdhesionModel
    plan: GaitPlan = field(repr=False)

    def slip_events(self) -> list[dict]:
        """Intervals where the adhesion margin drops below 1: start, end [s], the legs in contact."""
        events = []
        for i, j in true_runs(self.adhesion_margin < 1.0):
            legs = sorted({self.model.leg_names[k] for r in range(i, j + 1) for k in np.flatnonzero(self.contact[r])})
            events.append({
                "t_start": float(self.t[i]), "t_end": float(self.t[j]),
                "min_margin": float(self.adhesion_margin[i : j + 1].min()), "legs_in_contact": legs,
            })
        return events


def true_runs(mask: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """``(first, last)`` index of every run of True in a 1-D mask."""
    m = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    starts = np.flatnonzero(m[1:] & ~m[:-1])
    ends = np.flatnonzero(~m[1:] & m[:-1]) - 1
    return list(zip(starts.tolist(), ends.tolist()))


def _branches(model: SpiderModel, kin, leg: int, p_body, betas, n_body) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Every free-flight IK branch of ``leg`` for body-frame foot targets ``p_body (n, 3)`` at approach
    angles ``betas (n,)`` to substrate normals ``n_body (n, 3)``: ``q (n, 4, 4)`` (item, branch, joint) and
    ``ok (n, 4)`` (the pitch exists, the target is reached, the joints are inside the limits)."""
    phi, reached = kin.pitch(leg, p_body, betas, n_body)
    q, valid = kin.leg_ik(leg, p_body, phi)
    return q, valid & model.within_limits(q, checked=False) & reached[:, None]


def _solve_swing(model: SpiderModel, kin, legs: list[int], T: NDArray, targets: NDArray, betas: NDArray,
                 plane: Plane, prev: NDArray) -> list[NDArray | None]:
    """Joints of the swinging ``legs`` for world foot targets at approach angles ``betas`` (one tick, the
    body at ``T``): the IK branch inside the limits closest to the previous joints, ``None`` where none is."""
    R, t = T[:3, :3], T[:3, 3]
    p_body = (targets - t) @ R
    n_body = R.T @ plane.n
    out: list[NDArray | None] = []
    for i, leg in enumerate(legs):
        q, ok = _branches(model, kin, leg, p_body[i : i + 1], betas[i : i + 1], n_body[None])
        qk = _follow_branches(q, ok, prev[leg])[0]
        out.append(None if np.isnan(qk[0]) else qk)
    return out


def simulate(
    model: SpiderModel,
    *,
    slope: float = 0.0,
    direction: float = 0.0,
    cycles: int = 1,
    dt: float = 0.01,
    params: GaitParams | None = None,
    target: tuple[float, float] | None = None,
    safety_factor: float = SAFETY_FACTOR,
    progress: Callable[[int, int], None] | None = None,
) -> Trajectory:
    """Simulate the alternate-tetrapod gait.

    Args:
        model: the robot model.
        slope: substrate slope sigma [rad], 0 (floor) … pi/2 (wall) … pi (ceiling).
        direction: direction of motion in the substrate plane from its "uphill" x axis towards its y
            axis [rad].
        cycles: fundamental steps (>= 1); with ``target``, as many as needed.
        dt: tick [s].
        params: gait parameters.
        target: a point ``(x, y)`` in the substrate's frame (x uphill, y = y_W) [m] to walk to by the
            shortest path (overrides ``direction`` and ``cycles``).
        safety_factor: SF of the adhesion model.
        progress: called as ``progress(tick, ticks)``.
    """
    sigma = scalar(slope, "slope")
    if not 0.0 <= sigma <= math.pi:
        raise ValidationError(f"slope must be in [0, pi] rad (0..180 deg), got {sigma!r}")
    step = scalar(dt, "dt")
    if step <= 0 or step > 0.1:
        raise ValidationError(f"dt must be in (0, 0.1] s, got {step}")
    params = params or GaitParams()
    if isinstance(cycles, bool) or not isinstance(cycles, (int, np.integer)) or cycles < 1:
        raise ValidationError(f"cycles must be an integer >= 1, got {cycles!r}")
    plane = Plane.incline(sigma)
    last_fraction = 1.0
    heading = scalar(direction, "direction")
    if target is not None:
        tx, ty = (scalar(v, "target") for v in target)
        dist = math.hypot(tx, ty)
        if dist == 0.0:
            raise ValidationError("target must differ from the start point (0, 0)")
        heading = math.atan2(ty, tx)
        cycles = max(1, math.ceil(dist / params.stride - 1e-9))
        last_fraction = (dist - (cycles - 1) * params.stride) / params.stride
    plan = GaitPlan(model, plane, heading, 2 * cycles, params, last_stride_fraction=last_fraction)
    adhesion = AdhesionModel(model.mass, safety_factor)
    ticks = int(round(plan.duration / step)) + 1
    times = np.linspace(0.0, plan.duration, ticks)
    samples = plan.sample(times)
    kin = engine(model)
    workspace = QPWorkspace()  # OSQP kept set up from tick to tick
    swing_q, swing_ok = _swing_candidates(model, kin, samples, plane)
    phase = samples.phase
    contact = phase <= Phase.DETACH.code
    out_T = np.empty((ticks, 4, 4))
    out_q = np.empty((ticks, N_LEGS, 4))
    statuses: list[str] = []
    tracker: BodyPoseTracker | None = None
    tracker_key = None
    prev_T = prev_q = None
    prev_beta = np.full(N_LEGS, np.nan)  # approach angles of the legs in contact at the previous tick
    detach_start: dict[int, tuple[int, float]] = {}
    last_beta: dict[int, float] = {}
    codes_list = phase.tolist()
    landing_list = samples.landing.tolist()
    half_list = samples.half_step.tolist()
    ramp_list = samples.detach_ramp.tolist()
    # each leg's swing runs (return + attach), resolved along their nearest IK branches as they start
    run_end = {}
    for k in range(N_LEGS):
        for a, b in true_runs(phase[:, k] >= Phase.RETURN.code):
            run_end[(a, k)] = b
    resolved: dict[int, tuple[int, NDArray[np.float64]]] = {}  # leg -> (first tick, (n, 4) joints)
    dirty: set[int] = set()  # legs whose current run left the planned body pose: solved tick by tick
    for i, t in enumerate(times):
        h = half_list[i]
        codes = codes_list[i]
        support = [k for k in range(N_LEGS) if codes[k] == 0]
        # one tracker per set of footholds: the problem is validated once, every tick warm-starts it
        key = tuple((k, landing_list[i][k]) for k in support)
        if key != tracker_key:
            contacts = {k: samples.contact[i, k] for k in support}
            tracker = BodyPoseTracker(model, contacts, substrate=plane, q0=prev_q, T0=prev_T, workspace=workspace)
            tracker_key = key
        res = tracker._solve(samples.body[i].copy(), time.perf_counter())  # (planned poses are rigid by construction)
        statuses.append(res.status.value)
        T = res.T_world_body
        Q = res.q.copy()
        beta_now = res.approach.copy()
        detaching = [k for k in range(N_LEGS) if codes[k] == 1]
        if detaching:
            for k in detaching:
                if k not in detach_start or detach_start[k][0] != h:
                    last_beta.pop(k, None)
                    start_beta = prev_beta[k] if not np.isnan(prev_beta[k]) else params.support_beta
                    detach_start[k] = (h, float(start_beta))
            # the planned ramp, never below the angle already reached; where the joints would leave their
            # limits (the body keeps moving), the metatarsus turns further, as detaching does anyway
            ramp = ramp_list[i]
            betas = np.array([
                max(detach_start[k][1] + (params.detach_beta - detach_start[k][1]) * ramp, last_beta.get(k, -np.inf))
                for k in detaching
            ])
            pts = samples.contact[i, detaching]
            qd, valid = kin.contact_ik_legs(detaching, T, pts, betas, plane.n)
            ok = valid & model.within_limits(qd, checked=False)
            for extra in np.radians([0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0]):
                if ok.all():
                    break
                trial = np.where(ok, betas, np.minimum(betas + extra, params.detach_beta + np.radians(5.0)))
                qt, vt = kin.contact_ik_legs(detaching, T, pts, trial, plane.n)
                okt = vt & model.within_limits(qt, checked=False)
                take = ~ok & okt
                betas, qd, ok = np.where(take, trial, betas), np.where(take[:, None], qt, qd), ok | okt
            for k, b in zip(detaching, betas.tolist()):
                last_beta[k] = b
            bad = [model.leg_names[k] for k, good in zip(detaching, ok) if not good]
            if bad:
                raise GaitError(
                    f"t = {t:.3f} s: detaching leg(s) {bad} cannot reach their approach-angle ramp within the joint "
                    f"limits; try a smaller stride (now {params.stride} m) or a lower detach angle"
                )
            Q[detaching] = qd
            beta_now[detaching] = betas
        swinging = [k for k in range(N_LEGS) if codes[k] >= 2]
        if swinging:
            previous = prev_q if prev_q is not None else Q
            planned = np.array_equal(T, samples.body[i])  # the body where planned: the precomputed solutions
            for k in swinging:
                if (i, k) in run_end:  # a run starts: follow its nearest branches from the lift-off joints
                    b = run_end[(i, k)]
                    resolved[k] = (i, _follow_branches(swing_q[i : b + 1, k], swing_ok[i : b + 1, k], previous[k]))
                    dirty.discard(k)
                if not planned:
                    dirty.add(k)
            late = [k for k in swinging if k in dirty]
            chosen = dict(zip(late, _solve_swing(
                model, kin, late, T, samples.swing[i, late], samples.swing_beta[i, late], plane, previous
            ))) if late else {}
            for k in swinging:
                if k not in dirty:
                    first, path = resolved[k]
                    qk = path[i - first]
                    chosen[k] = None if np.isnan(qk[0]) else qk
                if chosen[k] is None:
                    raise GaitError(
                        f"t = {t:.3f} s: the swing path of {model.leg_names[k]} leaves the reach or the joint limits; "
                        f"try a smaller stride (now {params.stride} m) or lift (now {params.lift} m)"
                    )
                Q[k] = chosen[k]
        out_T[i] = T
        out_q[i] = Q
        prev_T, prev_q = T, Q
        prev_beta = np.where(contact[i], beta_now, np.nan)
        if progress is not None:
            progress(i + 1, ticks)
    frames = model.robot_fk(out_q)  # (T, 8, 4, 4) T_body_foot
    R = out_T[:, :3, :3]
    feet = np.einsum("tij,tkj->tki", R, frames[..., :3, 3]) + out_T[:, None, :3, 3]
    a = np.einsum("tij,tkj->tki", R, frames[..., :3, 0])
    approach = np.arcsin(np.clip(-(a @ plane.n), -1.0, 1.0))
    margin = adhesion.margins(approach, contact, plane.n)
    angles = numeric.zyz_fn()(R.transpose(0, 2, 1).reshape(ticks, 9))["angles"]
    pose = np.concatenate([out_T[:, :3, 3], angles], axis=1)
    return Trajectory(times, out_T, pose, out_q, contact, feet, approach, phase.copy(), margin, statuses, plane, model, adhesion, plan)


def _follow_branches(cand: NDArray[np.float64], ok: NDArray[np.bool_], start: NDArray[np.float64]) -> NDArray[np.float64]:
    """The joints of a swing run along its nearest IK branches: at each tick the valid branch closest
    (largest joint difference, wrapped) to the previous tick's choice, the first tick's closest to
    ``start``. ``cand (n, 4, 4)`` (tick, branch, joint), ``ok (n, 4)`` -> ``(n, 4)``, NaN from the first
    tick without a valid branch on."""
    n = len(cand)
    out = np.full((n, 4), np.nan)

    def gap(a, b):
        return np.abs(angle_difference(a, b)).max(axis=-1)

    first = gap(cand[0], start).tolist()  # (4,)
    steps = gap(cand[1:, :, None, :], cand[:-1, None, :, :]).tolist()  # (n - 1, 4, 4): [t][i][j], i at t + 1
    valid = ok.tolist()
    choice = []
    dist = first
    for t in range(n):
        if t:
            j = choice[-1]
            dist = [row[j] for row in steps[t - 1]]
        best = -1
        for b in range(4):
            if valid[t][b] and (best < 0 or dist[b] < dist[best]):
                best = b
        if best < 0:
            break
        choice.append(best)
    m = len(choice)
    out[:m] = cand[np.arange(m), choice]
    return out


def _swing_candidates(model: SpiderModel, kin, samples, plane: Plane) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Every IK branch of every swinging leg at every tick, for the planned body poses:
    ``q (T, 8, 4, 4)`` (tick, leg, branch, joint) and ``ok (T, 8, 4)`` (reached and inside the limits)."""
    T = len(samples.t)
    q = np.zeros((T, N_LEGS, 4, 4))
    ok = np.zeros((T, N_LEGS, 4), dtype=bool)
    ti, legs = np.nonzero(samples.phase >= Phase.RETURN.code)
    if len(ti) == 0:
        return q, ok
    R = samples.body[ti, :3, :3]
    p_body = np.einsum("nji,nj->ni", R, samples.swing[ti, legs] - samples.body[ti, :3, 3])
    n_body = np.einsum("nji,j->ni", R, plane.n)
    betas = samples.swing_beta[ti, legs]
    for leg in np.unique(legs).tolist():
        sel = np.flatnonzero(legs == leg)
        q[ti[sel], leg], ok[ti[sel], leg] = _branches(model, kin, leg, p_body[sel], betas[sel], n_body[sel])
    return q, ok


def text_progress(stream=sys.stderr) -> Callable[[int, int], None]:
    """A one-line progress bar on ``stream``."""

    def show(i: int, n: int) -> None:
        if i == n or i % max(1, n // 50) == 0:
            done = int(30 * i / n)
            stream.write(f"\rsimulating [{'#' * done}{'.' * (30 - done)}] {i}/{n} ticks")
            if i == n:
                stream.write("\n")
            stream.flush()

    return show
