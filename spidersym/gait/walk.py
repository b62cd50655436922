"""A walk of any gait over any surface, with the statics of every tick (:func:`walk`; ``simulate`` adds the
posture for holding on)."""

from __future__ import annotations

import functools
import os
import warnings
from collections.abc import Callable, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from ..backends import Backend
from ..errors import SpiderSymWarning, ValidationError
from ..kernels import kernel
from ..model import SpiderModel
from ..statics import InertialLoads, Pad, StaticsOptions
from ..surfaces import Surface, Terrain
from .contact_plan import PlanningError, plan_contacts
from .inertia import inertial_loads
from .params import GaitParams
from .paths import ProfilePath
from .plan import GaitError, GaitPlan, stance_radius
from .rates import JointRates, PlanJets, joint_rates
from .route import MAX_AUTO_CYCLES, route
from .run_plan import run_plan
from .schedule import Phase, default_gait, schedule
from .timing import Stretch, demand, stretch
from .trajectory import Trajectory
from .walk_spec import WalkSpec

__all__ = ["walk", "walk_spec", "default_gait", "estimate_bytes", "MAX_BYTES", "max_bytes"]

#: Default cap on a run's memory [bytes]; ``$SPIDERSYM_MAX_MEMORY_GB`` raises or lowers it.
MAX_BYTES = 4 * 1024**3


def max_bytes() -> int:
    """The cap on a run's memory: ``$SPIDERSYM_MAX_MEMORY_GB`` (GiB) or :data:`MAX_BYTES`."""
    value = os.environ.get("SPIDERSYM_MAX_MEMORY_GB")
    if not value:
        return MAX_BYTES
    try:
        gb = float(value)
    except ValueError:
        raise ValidationError(f"$SPIDERSYM_MAX_MEMORY_GB must be a number of GiB, got {value!r}") from None
    if not gb > 0:
        raise ValidationError(f"$SPIDERSYM_MAX_MEMORY_GB must be > 0, got {value!r}")
    return int(gb * 1024**3)


def estimate_bytes(ticks: int, n_legs: int) -> int:
    """A run's peak memory [bytes]: about 2.6 KB per tick and leg (the plan's samples, every IK branch of the swing
    legs, the trajectory and its statics)."""
    return int(ticks) * (600 + 2600 * int(n_legs))


def walk(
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
    progress: Callable[[int, int], None] | None = None,
    backend: Backend | None = None,
    plan_progress: Callable[[int, int], None] | None = None,
) -> Trajectory:
    """Walk a gait on an incline, a terrain profile or a pole, in the posture ``params`` set (the arguments are
    :func:`~spidersym.gait.simulate`'s, but for its ``posture``).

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
        pad: the feet's pads (default :meth:`~spidersym.statics.Pad.default`).
        statics: the statics' settings (default :class:`~spidersym.statics.StaticsOptions`: the exact cone, pads
            and motors, the minimax distribution reported first and the passive one's load factor beside it).
        rate_limited: stretch the slots where a joint would exceed the model's velocity or acceleration limits
            (:mod:`~spidersym.gait.timing`; the stretched parameters are the trajectory's ``plan.params``); ``False``:
            the timing of ``params`` as given.
        terrain: the surface instead of the incline: any :class:`~spidersym.surfaces.Plane`, a
            :class:`~spidersym.surfaces.Terrain` (walked along its profile) or a
            :class:`~spidersym.surfaces.Cylinder` (climbed along its axis).
        progress: called as ``progress(tick, ticks)``.
        backend: the kinematics backend (default the model's).
        plan_progress: called as ``progress(step, steps)`` through a contact-sequence search (a terrain the
            schedule's gait cannot cross).

    Raises:
        ValidationError: bad input; a run above the memory cap (:func:`max_bytes`).
        GaitError: a foothold or swing the legs cannot reach inside their limits.
    """
    spec = WalkSpec(slope=slope, direction=direction, cycles=cycles, dt=dt, params=params, target=target,
                    waypoints=waypoints, turn=turn, gait=gait, pad=pad, terrain=terrain, statics=statics, rate_limited=rate_limited)
    return walk_spec(model, spec, progress=progress, backend=backend, plan_progress=plan_progress)


def walk_spec(model: SpiderModel, spec: WalkSpec, *, progress: Callable[[int, int], None] | None = None,
              backend: Backend | None = None, plan_progress: Callable[[int, int], None] | None = None) -> Trajectory:
    """:func:`walk` of a :class:`~spidersym.gait.walk_spec.WalkSpec` (checked already), its slots stretched where a
    joint would exceed its rate limits (:mod:`~spidersym.gait.timing`; the stretch found on probe walks, the summary's
    rates say whether the walk is within them on every tick). On a terrain walked to its last face over an edge,
    where the schedule's gait cannot go on, the run walks a planned contact sequence instead
    (:func:`~spidersym.gait.contact_plan.plan_contacts`, searched once; ``plan_progress(step, steps)`` through it)."""
    backend = backend or model.backend
    params, done = spec.params, Stretch()
    planned: dict = {}  # (the contact plan, where one is needed: searched once for every walk of this spec)
    walk_once = functools.partial(_walk_plan, planned=planned, plan_progress=plan_progress)
    # the timing found on probe walks (at a tick of at least RATE_PROBE_DT, silent), then the walk that stands, at the
    # run's tick, with its progress (or the last probe itself, where its tick is the run's)
    probe = max(spec.dt, RATE_PROBE_DT) if spec.rate_limited else spec.dt
    walked = walk_once(model, spec, params, backend, None if spec.rate_limited else progress, probe)
    for _ in range(MAX_STRETCHES if spec.rate_limited else 0):
        more = stretch(model, params, walked[1].phase, walked[3].qd, walked[3].qdd, done)
        if more is None:
            break
        try:
            walked = walk_once(model, spec, more[0], backend, None, probe)
        except GaitError as e:  # (the slower walk leaves the legs' reach: the one before, over the limits, stands)
            _not_slowed(e)
            break
        params, done = more
    if spec.rate_limited and probe != spec.dt:
        try:
            walked = walk_once(model, spec, params, backend, progress, spec.dt)
        except GaitError as e:
            if done == Stretch():
                raise
            _not_slowed(e)
            params, done = spec.params, Stretch()
            walked = walk_once(model, spec, params, backend, progress, spec.dt)
    elif spec.rate_limited and progress is not None:
        progress(len(walked[1].t), len(walked[1].t))
    plan, samples, joints, rates, jets, approach = walked
    if spec.rate_limited:
        _over_limits(model, samples.t, rates)
    loads = inertial_loads(model, backend, jets, joints.q, rates)
    return _trajectory(model, plan, samples, joints, rates, approach, done, loads, spec.pad, spec.statics, backend)


def _over_limits(model: SpiderModel, t, rates: JointRates) -> None:
    """The one warning of a rate-limited walk whose joints still exceed their rate limits at its own tick."""
    need = demand(model, rates.qd, rates.qdd)
    if need.max() <= 1.0 + 1e-9:
        return
    i, k = np.unravel_index(int(np.argmax(need)), need.shape)
    warnings.warn(f"the walk's joints exceed their rate limits at {int((need > 1.0 + 1e-9).any(axis=1).sum())} tick(s) "
                  f"(the most {need[i, k]:.2f} times the time they would need, {model.leg_names[k]} at t = {t[i]:.2f} s): "
                  f"the stretch was found on probe walks (the summary's rates)", SpiderSymWarning, stacklevel=4)


def _not_slowed(error: GaitError) -> None:
    """The one warning of a walk whose stretched timing leaves the legs' reach (the walk before it stands)."""
    warnings.warn(f"the walk could not be slowed to keep its joints within their rate limits ({error}); its rates "
                  f"exceed them (the summary's rates)", SpiderSymWarning, stacklevel=4)


#: How many times a walk is stretched, at most, to bring its joints within their rate limits.
MAX_STRETCHES = 6
#: The shortest tick of the probe walks that find the joints' peak rates and the stretch [s].
RATE_PROBE_DT = 0.02


def _walk_plan(model, spec: WalkSpec, params: GaitParams, backend: Backend, progress, step: float, *, planned: dict,
               plan_progress=None):
    """One walk of ``spec`` with ``params`` at the tick ``step``: its plan, samples, joints, joint rates and the plan's
    stencil. Over an edge the schedule's gait where it goes on, else the contact plan (``planned``: searched once)."""
    cycles = spec.cycles
    sched = schedule(spec.gait or default_gait(model.n_legs), model.n_legs)
    surface = spec.surface
    height = params.height if params.height is not None else model.nominal_height
    rear = stance_radius(model, params, backend) * max(0.0, float(-np.cos(model.mount_angles_array).min()))
    path, n_cycles = route(surface, params, sched, height, None if cycles is None else int(cycles), spec.direction,
                           spec.target, spec.waypoints, spec.turn, rear)
    to_last = isinstance(surface, Terrain) and cycles is None
    _plan_fits(model, n_cycles * sched.n_slots * params.slot_time, spec.dt)  # (the run's own tick: before a probe)
    if not (to_last and surface.n_faces > 1):
        return _run(model, _scheduled(model, surface, path, sched, n_cycles, params, backend, step, to_last, height),
                    step, backend, progress)
    if "contacts" not in planned:
        try:  # over an edge: the schedule's gait where it goes on, else a planned contact sequence
            return _run(model, _scheduled(model, surface, path, sched, n_cycles, params, backend, step, to_last, height),
                        step, backend, progress)
        except GaitError as exc:
            gave_up = f"the {sched.name} cannot go on: {str(exc).split(';')[0]}"
        try:
            planned["contacts"] = plan_contacts(model, surface, params, backend=backend, pad=spec.pad,
                                                statics=spec.statics, progress=plan_progress), gave_up
        except PlanningError as exc:
            raise PlanningError(f"{gave_up}; and {exc}", exc.binding) from None
    contacts, gave_up = planned["contacts"]
    plan = contacts.timed(params).gait_plan(backend, fallback=gave_up)  # (at the walk's timing: stretched, maybe)
    _plan_fits(model, plan.duration, step)
    return _run(model, plan, step, backend, progress)


def _scheduled(model, surface, path, sched, n_cycles, params, backend, step, to_last, height) -> GaitPlan:
    """The schedule's plan over ``path`` (on a terrain to its last face: with cycles added until every foot is)."""
    plan = _plan(model, path, sched, n_cycles, params, backend, step)
    while to_last and not _on_last_face(plan):
        n_cycles += 1
        if n_cycles > MAX_AUTO_CYCLES:
            raise GaitError(f"the feet do not all reach the terrain's last face within {MAX_AUTO_CYCLES} cycles")
        path = ProfilePath(surface, path.speed, height, n_cycles * sched.n_slots * params.slot_time, params.corner_radius)
        plan = _plan(model, path, sched, n_cycles, params, backend, step)
    return plan


def _run(model, plan: GaitPlan, step: float, backend, progress):
    """The plan walked by the tracker at every tick: the plan, its samples, joints, joint rates, stencil and every leg's
    approach angle."""
    times = np.linspace(0.0, plan.duration, int(round(plan.duration / step)) + 1)
    samples, joints = run_plan(model, plan, times, backend=backend, progress=progress)
    jets = PlanJets(plan, samples)
    approach = _approach(backend, joints.T_world_body, joints.q, samples.normal)
    rates = joint_rates(model, backend, plan, jets, joints.q, joints.T_world_body, approach, joints.flights,
                        (joints.swing_sign, joints.swing_law), joints.pins)
    return plan, samples, joints, rates, jets, approach


def _plan_fits(model, duration: float, step: float) -> None:
    """A :class:`~spidersym.errors.ValidationError` where a run of ``duration`` [s] would not fit in memory."""
    ticks = int(round(duration / step)) + 1
    need, cap = estimate_bytes(ticks, model.n_legs), max_bytes()
    if need > cap:
        raise ValidationError(
            f"this run has {ticks:,} ticks ({duration:g} s at dt = {step:g} s) and needs about {need / 1024**3:.3g} GiB, over the "
            f"cap of {cap / 1024**3:.3g} GiB: fewer cycles or a longer dt, or raise the cap with SPIDERSYM_MAX_MEMORY_GB"
        )


def _plan(model, path, sched, n_cycles, params, backend, step) -> GaitPlan:
    """The plan, once the run is known to fit in memory."""
    n_slots = n_cycles * sched.n_slots
    _plan_fits(model, n_slots * params.slot_time, step)
    return GaitPlan(model, path, sched, n_slots, params, backend)


def _on_last_face(plan: GaitPlan) -> bool:
    """Whether every leg's last foothold is on the terrain's last face."""
    last = plan.surface.n_faces - 1
    feet = np.array([plan.foothold(k, plan.n_slots) for k in range(plan.model.n_legs)])
    return bool((plan.surface.face_at(feet) == last).all())


def _approach(backend: Backend, T, Q, normal):
    """(T, n) every leg's approach angle to the normal under its foot [rad]."""
    R = T[:, :3, :3]
    approach = np.empty(Q.shape[:2])
    for k in range(Q.shape[1]):
        approach[:, k] = backend.leg_approach(k, Q[:, k], np.einsum("tji,tj->ti", R, normal[:, k]))[0]
    return approach


def _trajectory(model: SpiderModel, plan: GaitPlan, samples, joints, rates: JointRates, approach, stretched: Stretch,
                loads: InertialLoads, pad, options: StaticsOptions, backend: Backend) -> Trajectory:
    """The trajectory's derived arrays (feet, approach angles, poses) and the statics of every tick."""
    T, Q = joints.T_world_body, joints.q
    ticks, n = Q.shape[:2]
    R = T[:, :3, :3]
    frames = backend.robot_frames(Q)
    feet = np.einsum("tij,tkj->tki", R, frames[..., :3, 3]) + T[:, None, :3, 3]
    normal = samples.normal
    angles = kernel("zyz")(R.transpose(0, 2, 1).reshape(ticks, 9))["angles"]
    pose = np.concatenate([T[:, :3, 3], angles], axis=1)
    contact = samples.phase <= Phase.DETACH.code
    statics, other, static = _statics(model, T, Q, contact, samples, pad, options, backend, loads)
    return Trajectory(
        samples.t, T, pose, Q, contact, feet, approach, samples.phase.copy(), normal, samples.surface.copy(),
        joints.status, *statics, plan.surface, model, pad if pad is not None else Pad.default(), plan,
        statics=options, other_load_factor=other, qd=rates.qd, qdd=rates.qdd, stretch=stretched,
        inertia=loads, static_load_factor=static, angle_steps=_angle_steps(model, samples.t, joints, rates),
    )


def _angle_steps(model: SpiderModel, t, joints, rates: JointRates) -> NDArray[np.bool_]:
    """(T, n) the ticks where a leg's joints step (:attr:`Trajectory.angle_steps`), announced once."""
    steps = rates.rough.copy()
    for i, k in joints.steps:
        steps[i, k] = True
    if steps.any():
        i0, k0 = np.argwhere(steps)[0]
        warnings.warn(f"at {int(steps.any(axis=1).sum())} tick(s) a leg's joints step instead of following a time law "
                      f"(an approach angle fallen back to the nearest reachable one, a detach's extra angle, or a step onto "
                      f"another IK branch; the first of {model.leg_names[k0]} at t = {t[i0]:.2f} s): their rates there "
                      f"are the plan's (Trajectory.angle_steps)", SpiderSymWarning, stacklevel=4)
    return steps


def _statics(model, T, Q, contact, samples, pad, options: StaticsOptions, backend, loads: InertialLoads) -> tuple:
    """Every tick's contact forces, torques, utilisation, load factor, centre of mass and binding limit of the
    distribution the options name first, with the motion's inertial loads (the dynamic load factor); every tick's
    load factor of the other distribution (dynamic too); and the first distribution's static load factor (gravity
    alone). The last two are ``None`` where the options ask for neither (``other=False``: a probe walk)."""
    points = np.nan_to_num(samples.contact)
    solver = options.solver(model, pad, backend)
    r = solver.solve_series(T, Q, contact, points, samples.normal, inertia=loads)
    first = (r.forces, r.torques, r.utilisation, r.load_factor, r.com, r.binding)
    if not options.other:
        return first, None, None
    static = solver.solve_series(T, Q, contact, points, samples.normal).load_factor
    other = "passive" if options.distribution == "minimax" else "minimax"
    o = options.solver(model, pad, backend, other).solve_series(T, Q, contact, points, samples.normal, inertia=loads)
    return first, o.load_factor, static
