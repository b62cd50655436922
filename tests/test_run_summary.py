"""The typed run summary: its ``to_dict()`` is ``summary.json`` key for key and value for value, as the summary was
written before it was typed (that dict's code kept here as the reference), and it cannot be changed."""

import dataclasses
import json
import math

import numpy as np
import pytest

from spidersym import SpiderModel
from spidersym.gait.outputs import RunSummary, summary
from spidersym.gait.outputs.clearance import leg_clearance
from spidersym.gait.schedule import Phase
from spidersym.gait.swing import true_runs
from spidersym.gait.trajectory import Trajectory
from spidersym.statics import DirectionalPad, Pad, StaticsOptions
from spidersym.surfaces import Plane
from spidersym.sweep.columns import METRICS, figures

MODEL = SpiderModel.default()

RUNS = {
    "30deg": dict(slope=math.radians(30)),
    "90deg-directional-pads": dict(slope=math.radians(90), pad=DirectionalPad.default()),
    "hold-posture": dict(slope=math.radians(90), posture="hold"),
    "floor-pads-only": dict(slope=0.0, statics=StaticsOptions(limits=("pads",))),
}


@pytest.fixture(scope="module", params=list(RUNS), ids=list(RUNS))
def run(request, walked):
    return request.param, walked(cycles=1, dt=0.02, **RUNS[request.param])


def test_to_dict_is_the_summary_json_of_before(run):
    name, traj = run
    typed = summary(traj)
    assert isinstance(typed, RunSummary)
    old = _old_summary(traj)
    assert json.dumps(typed.to_dict(), indent=2) == json.dumps(old, indent=2)  # (the same bytes in summary.json)
    assert list(typed.to_dict()) == [f.name for f in dataclasses.fields(RunSummary)] == list(old)
    if name == "floor-pads-only":  # nothing limits the load factor: None in the JSON, inf as a number
        assert typed.statics.min_load_factor is None and typed.statics.load_factor == math.inf
    else:
        assert typed.statics.load_factor == old["statics"]["min_load_factor"]
    assert typed.posture.kind == ("hold" if name == "hold-posture" else "nominal")


def test_the_summary_cannot_be_changed(run):
    s = summary(run[1])
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.ticks = 0
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.statics.holds = False
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.posture.height_m = 0.0


def test_the_sweep_figures_are_the_summary_fields_the_rows_held_before(run):
    """The figure columns read from the typed summary equal those the sweep read from the dict, key by key."""
    s = _old_summary(run[1])
    st, support, liftoff = s["statics"], s["support_approach_deg"], s["liftoff_approach_deg_min"]
    load = math.inf if st["min_load_factor_unlimited"] else st["min_load_factor"]
    before = {
        "speed_mps": s["mean_speed_m_s"],
        "min_joint_margin_deg": math.degrees(s["min_joint_limit_margin_rad"]),
        "min_approach_deg": math.nan if support is None else support[0],
        "min_liftoff_approach_deg": math.nan if liftoff is None else liftoff,
        "min_leg_clearance_m": s["min_leg_clearance_m"],
        "min_load_factor": math.nan if load is None else load,
        "peak_torque_nm": st["peak_torque_nm"],
        "max_torque_utilisation": st["max_torque_utilisation"],
        "max_legs_in_air": float(max(len(slot) for slot in s["gait_schedule"])),
        "free_gait": float(s["gait"].startswith("free gait")),
    }
    now = figures(summary(run[1]))
    assert list(now) == list(METRICS) == list(before)
    np.testing.assert_array_equal(list(now.values()), list(before.values()))


def _finite(x: float) -> float | None:
    return None if math.isinf(x) or math.isnan(x) else float(x)


def _statics(traj: Trajectory) -> dict:
    model = traj.model
    lf, i = traj.min_load_factor
    peak = {}
    for j in range(4):
        tau = np.abs(traj.torque[:, :, j])  # (ties within 1e-9: the first tick, then leg)
        t, k = np.unravel_index(int(np.argmax(tau >= tau.max() * (1.0 - 1e-9))), tau.shape)
        peak[f"theta{j + 1}"] = {"torque_nm": float(traj.torque[t, k, j]), "leg": model.leg_names[k], "tick": int(t),
                                 "t_s": float(traj.t[t]), "limit_nm": float(model.torque_limits_per_leg[k, j])}
    u = traj.utilisation
    t_u, k_u = np.unravel_index(int(np.argmax(u)), u.shape)
    pads = traj.pads
    opts = traj.statics
    other = traj.other_load_factor
    other_min = float(other.min()) if other is not None and len(other) else None
    return {
        "limits": list(opts.limits) if opts else None, "cone": opts.cone if opts else None,
        "distribution": opts.distribution if opts else None,
        "other_distribution": None if opts is None else ("passive" if opts.distribution == "minimax" else "minimax"),
        "other_min_load_factor": None if other_min is None else _finite(other_min),
        "holds_without_force_control": None if opts is None or other_min is None else bool(
            (other_min if opts.distribution == "minimax" else lf) >= 1.0),
        "min_load_factor": _finite(lf), "min_load_factor_unlimited": math.isinf(lf), "min_load_factor_tick": i,
        "min_load_factor_t_s": float(traj.t[i]), "binding": traj.binding_at(i),
        "holds": bool(lf >= 1.0), "peak_torque": peak,
        "peak_torque_nm": float(np.abs(traj.torque).max()),
        "max_torque_utilisation": float((np.abs(traj.torque) / model.torque_limits_per_leg).max()),
        "max_utilisation": _finite(float(u.max())), "max_utilisation_leg": model.leg_names[k_u], "max_utilisation_t_s": float(traj.t[t_u]),
        "pad": _pad(pads) if isinstance(pads, (Pad, DirectionalPad)) else {model.leg_name(k): _pad(v) for k, v in pads.items()},
        "slip_events": traj.slip_events(),
    }


def _pad(pad: Pad | DirectionalPad) -> dict:
    """A pad's figures, with its kind."""
    return {"kind": "isotropic" if isinstance(pad, Pad) else "directional", **vars(pad)}


def _old_summary(traj: Trajectory) -> dict:
    """summary.json as it was written before the summary was typed (the dict built key by key)."""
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
    return {
        "gait": plan.schedule.name,
        "gait_schedule": [[model.leg_names[k] for k in slot] for slot in plan.schedule.slots],
        "n_legs": model.n_legs,
        "surface": type(traj.surface).__name__,
        "terrain": traj.surface.describe(),
        "slope_deg": math.degrees(math.acos(max(-1.0, min(1.0, float(traj.surface.normal[2]))))) if plane else None,
        "faces_under_feet_at_end": [int(f) for f in traj.surface_id[-1]],
        "posture": _posture(traj),
        "duration_s": traj.duration,
        "ticks": int(len(traj.t)),
        "distance_travelled_m": float(np.linalg.norm(end - start)),
        "advance_per_cycle_m": per_cycle,
        "mean_speed_m_s": traj.speed(),
        "support_window_deg": [math.degrees(v) for v in plan.params.window],
        "liftoff_deg": math.degrees(plan.params.liftoff_beta),
        "support_approach_deg": [float(beta_support.min()), float(beta_support.max())] if beta_support.size else None,
        "liftoff_approach_deg_min": float(min(lift)) if lift else None,
        "min_joint_limit_margin_rad": float(model.limit_margin(traj.q).min()),
        "min_leg_clearance_m": float(leg_clearance(traj).min()),
        "max_foot_slip_m": slip,
        "contact_sets_follow_the_schedule": all(frozenset(np.flatnonzero(row)) in expected for row in traj.contact),
        "body_solver_status": {s: traj.solver_status.count(s) for s in sorted(set(traj.solver_status))},
        "statics": _statics(traj),
        "phase_codes": {p.name.lower(): p.code for p in Phase},
        "rates": _rates(traj),
    }


def _rates(traj: Trajectory) -> dict:
    """The rates part (new with the joints' rate limits): each joint's peak over legs and ticks, by hand."""
    m = traj.model
    out = {}
    shares = []
    for key, values, limit in (("peak_rate_rad_s", traj.qd, m.velocity_limits), ("peak_acceleration_rad_s2", traj.qdd,
                                                                                 m.acceleration_limits)):
        part = {}
        for j in range(4):
            top, t, k = min((-abs(float(values[t, k, j])), t, k) for t in range(len(traj.t)) for k in range(m.n_legs))
            best = (-top, t, k)  # (the largest, the first tick and leg of a tie)
            part[f"theta{j + 1}"] = {"value": float(values[t, k, j]), "leg": m.leg_names[k], "t_s": float(traj.t[t]),
                                     "limit": float(limit[j]), "share": best[0] / float(limit[j])}
            shares.append(best[0] / float(limit[j]))
        out[key] = part
    dyn, static = float(traj.load_factor.min()), float(traj.static_load_factor.min())
    finite = lambda v: None if not math.isfinite(v) else v  # noqa: E731
    out.update(max_share=max(shares), within_limits=max(shares) <= 1.0,
               stretch={"transition": traj.stretch.transition, "swing": traj.stretch.swing},
               dynamic_min_load_factor=finite(dyn), static_min_load_factor=finite(static),
               dynamic_minus_static=None if finite(dyn) is None or finite(static) is None else dyn - static,
               angle_steps=int(np.count_nonzero(traj.angle_steps.any(axis=1))))  # (a field added since)
    return out


def _posture(traj: Trajectory) -> dict:
    """The body's posture: nominal, or the one chosen to hold on with its probes' worst load factors."""
    p = traj.posture
    if p is None:
        return {"kind": "nominal", "height_m": traj.plan.path.height, "offset_m": list(traj.plan.params.body_offset),
                "tilt_deg": [math.degrees(v) for v in traj.plan.params.body_tilt]}
    return {"kind": "hold", "height_m": p.height, "offset_m": list(p.offset), "tilt_deg": [math.degrees(v) for v in p.tilt],
            "min_load_factor": p.min_load_factor, "nominal_min_load_factor": p.nominal_min_load_factor, "probes": p.probes,
            "search_s": p.search_s}
