"""The figures of a walk as a :class:`~spidersym.gait.outputs.run_summary.RunSummary` (SI units; angles in degrees
where the field's name says so; ``summary(traj).to_dict()`` is ``summary.json``)."""

from __future__ import annotations

import math

import numpy as np

from ...defaults import TIE
from ...statics import DirectionalPad, Pad
from ...surfaces import Plane
from ..schedule import Phase
from ..swing import true_runs
from ..trajectory import Trajectory
from .clearance import leg_clearance
from .run_summary import (
    Binding,
    PeakRate,
    PeakTorque,
    PostureSummary,
    RatesSummary,
    RunSummary,
    SlipEvent,
    StaticsSummary,
)

__all__ = ["summary"]


def _finite(x: float) -> float | None:
    return None if math.isinf(x) or math.isnan(x) else float(x)


def _statics(traj: Trajectory) -> StaticsSummary:
    model = traj.model
    lf, i = traj.min_load_factor
    peak = {}
    for j in range(4):
        tau = np.abs(traj.torque[:, :, j])  # (the first tick, then leg, within TIE of the largest: a symmetric tie
        t, k = np.unravel_index(int(np.argmax(tau >= tau.max(initial=0.0) * (1.0 - TIE))), tau.shape)  # is no rounding's)
        peak[f"theta{j + 1}"] = PeakTorque(torque_nm=float(traj.torque[t, k, j]), leg=model.leg_names[k], tick=int(t),
                                           t_s=float(traj.t[t]), limit_nm=float(model.torque_limits_per_leg[k, j]))
    u = traj.utilisation
    t_u, k_u = np.unravel_index(int(np.argmax(u)), u.shape)
    pads = traj.pads
    opts = traj.statics
    other = traj.other_load_factor
    other_min = float(other.min()) if other is not None and len(other) else None
    return StaticsSummary(
        limits=tuple(opts.limits) if opts else None, cone=opts.cone if opts else None,
        distribution=opts.distribution if opts else None,
        other_distribution=None if opts is None else ("passive" if opts.distribution == "minimax" else "minimax"),
        other_min_load_factor=None if other_min is None else _finite(other_min),
        holds_without_force_control=None if opts is None or other_min is None else bool(
            (other_min if opts.distribution == "minimax" else lf) >= 1.0),
        min_load_factor=_finite(lf), min_load_factor_unlimited=math.isinf(lf), min_load_factor_tick=i,
        min_load_factor_t_s=float(traj.t[i]), binding=Binding.of(traj.binding_at(i)),
        holds=bool(lf >= 1.0), peak_torque=peak,
        peak_torque_nm=float(np.abs(traj.torque).max()),
        max_torque_utilisation=float((np.abs(traj.torque) / model.torque_limits_per_leg).max()),
        max_utilisation=_finite(float(u.max())), max_utilisation_leg=model.leg_names[k_u], max_utilisation_t_s=float(traj.t[t_u]),
        pad=pads if isinstance(pads, (Pad, DirectionalPad)) else {model.leg_name(k): v for k, v in pads.items()},
        slip_events=tuple(SlipEvent.of(e) for e in traj.slip_events()),
    )


def summary(traj: Trajectory) -> RunSummary:
    """Figures of a walk: motion, approach angles, joint margins, clearance, contact sets, statics (``.to_dict()``:
    the JSON of ``summary.json``)."""
    model, plan = traj.model, traj.plan
    start, end = traj.pose[0, :3], traj.pose[-1, :3]
    support = traj.phase == Phase.SUPPORT.code
    beta_support = np.degrees(traj.approach[support])
    lift = []
    for k in range(model.n_legs):  # approach angle just before each lift-off (last tick of each detaching run)
        det = traj.phase[:, k] == Phase.DETACH.code
        lift += np.degrees(traj.approach[np.flatnonzero(det[:-1] & ~det[1:]), k]).tolist()
    slip = 0.0  # how far a foot moves while in contact
    for k in range(model.n_legs):
        for i, j in true_runs(traj.contact[:, k]):
            seg = traj.foot[i : j + 1, k]
            slip = max(slip, float(np.max(np.linalg.norm(seg - seg[0], axis=1))))
    cycle = plan.schedule.n_slots * plan.params.slot_time
    per_cycle = []
    for c in range(plan.n_slots // plan.schedule.n_slots):
        i0 = int(np.searchsorted(traj.t, c * cycle - 1e-9))
        i1 = min(int(np.searchsorted(traj.t, (c + 1) * cycle - 1e-9)), len(traj.t) - 1)
        per_cycle.append(float(np.linalg.norm(traj.pose[i1, :3] - traj.pose[i0, :3])))
    expected = {frozenset(range(model.n_legs))} | {frozenset(set(range(model.n_legs)) - set(s)) for s in plan.schedule.slots}
    plane = isinstance(traj.surface, Plane)
    return RunSummary(
        gait=plan.schedule.name,
        gait_schedule=tuple(tuple(model.leg_names[k] for k in slot) for slot in plan.schedule.slots),
        n_legs=model.n_legs,
        surface=type(traj.surface).__name__,
        terrain=traj.surface.describe(),
        slope_deg=math.degrees(math.acos(max(-1.0, min(1.0, float(traj.surface.normal[2]))))) if plane else None,
        faces_under_feet_at_end=tuple(int(f) for f in traj.surface_id[-1]),
        posture=_posture(traj),
        duration_s=traj.duration,
        ticks=int(len(traj.t)),
        distance_travelled_m=float(np.linalg.norm(end - start)),
        advance_per_cycle_m=tuple(per_cycle),
        mean_speed_m_s=traj.speed(),
        support_window_deg=(math.degrees(plan.params.window[0]), math.degrees(plan.params.window[1])),
        liftoff_deg=math.degrees(plan.params.liftoff_beta),
        support_approach_deg=(float(beta_support.min()), float(beta_support.max())) if beta_support.size else None,
        liftoff_approach_deg_min=float(min(lift)) if lift else None,
        min_joint_limit_margin_rad=float(model.limit_margin(traj.q).min()),
        min_leg_clearance_m=float(leg_clearance(traj).min()),
        max_foot_slip_m=slip,
        contact_sets_follow_the_schedule=all(frozenset(np.flatnonzero(row)) in expected for row in traj.contact),
        body_solver_status={s: traj.solver_status.count(s) for s in sorted(set(traj.solver_status))},
        statics=_statics(traj),
        phase_codes={p.name.lower(): p.code for p in Phase},
        rates=_rates(traj),
    )


def _peaks(traj: Trajectory, values, limits) -> dict[str, PeakRate]:
    """Each joint's peak: the tick and leg of its largest share of the limit (limits may differ by leg)."""
    out = {}
    for j in range(4):
        v = np.abs(values[:, :, j])
        t, k = np.unravel_index(int(np.argmax(v / limits[None, :, j])), v.shape)
        lim = float(limits[k, j])
        out[f"theta{j + 1}"] = PeakRate(float(values[t, k, j]), traj.model.leg_names[k], float(traj.t[t]), lim,
                                        float(v[t, k] / lim))
    return out


def _rates(traj: Trajectory) -> RatesSummary | None:
    """The joints' peak rates and accelerations against their limits, the stretch, the dynamic and static load
    factors (``None`` for a trajectory without rates)."""
    if traj.qd is None:
        return None
    model = traj.model
    rate = _peaks(traj, traj.qd, model.velocity_limits_per_leg)
    acc = _peaks(traj, traj.qdd, model.acceleration_limits_per_leg)
    share = max(p.share for p in (*rate.values(), *acc.values()))
    dyn = _finite(float(traj.load_factor.min())) if len(traj.t) else None
    static = None if traj.static_load_factor is None else _finite(float(traj.static_load_factor.min()))
    return RatesSummary(rate, acc, share, share <= 1.0, {"transition": traj.stretch.transition, "swing": traj.stretch.swing},
                        dyn, static, None if dyn is None or static is None else dyn - static,
                        None if traj.angle_steps is None else int(traj.angle_steps.any(axis=1).sum()))


def _posture(traj: Trajectory) -> PostureSummary:
    """The body's posture: nominal, or the one chosen to hold on with its probes' worst load factors."""
    p = traj.posture
    if p is None:
        return PostureSummary("nominal", traj.plan.path.height, tuple(traj.plan.params.body_offset),
                              tuple(math.degrees(v) for v in traj.plan.params.body_tilt))
    return PostureSummary("hold", p.height, tuple(p.offset), tuple(math.degrees(v) for v in p.tilt),
                          min_load_factor=p.min_load_factor, nominal_min_load_factor=p.nominal_min_load_factor,
                          probes=p.probes, search_s=p.search_s)
