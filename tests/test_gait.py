"""The gait simulator over whole trajectories: every tick's kinematics and statics, every gait, the outputs."""

import json
import math

import numpy as np
import pytest
from gait_checks import check_contact_sets, check_kinematics, check_statics  # noqa: E402

from spidersym import SpiderModel, SpiderSymWarning, ValidationError
from spidersym.cli import main
from spidersym.gait import GAITS, GaitError, GaitParams, Phase, schedule, simulate
from spidersym.gait.outputs import OUTPUTS, summary, write_outputs
from spidersym.gait.swing import follow_branches
from spidersym.statics import Pad, StaticsOptions
from spidersym.surfaces import Cylinder, Terrain  # noqa: F401

MODEL = SpiderModel.default()
#: Longer legs with wider joint limits: they take a 45 deg corner, but not a 90 deg one.
WIDE_LONG = SpiderModel(len_f=0.08, len_t=0.08, len_m=0.06, joint_limits=((-0.8, 0.8), (-1.2, 1.8), (-2.8, 0.2), (-2.3, 0.9)))
SLOPES = [0, 45, 90, 180]


@pytest.fixture(scope="module", params=SLOPES, ids=[f"{s}deg" for s in SLOPES])
def walk(request):
    return simulate(MODEL, slope=math.radians(request.param), cycles=2, dt=0.02)


def test_every_tick_of_every_slope(walk):
    check_kinematics(walk)
    check_contact_sets(walk)
    check_statics(walk)
    assert set(walk.solver_status) == {"optimal"}
    lifts = sum(len(np.flatnonzero((walk.phase[:-1, k] == 1) & (walk.phase[1:, k] != 1))) for k in range(8))
    assert lifts == 2 * 2 * 4  # two cycles, two groups, four legs


def test_body_advances_every_cycle_parallel_to_the_surface(walk):
    s = summary(walk)
    assert all(adv > 0.9 * 0.03 for adv in s.advance_per_cycle_m)
    heights = (walk.T_world_body[:, :3, 3] - np.array(walk.surface.point)) @ walk.surface.n
    np.testing.assert_allclose(heights, heights[0], atol=1e-9)
    np.testing.assert_allclose(walk.T_world_body[:, :3, 2] @ walk.surface.n, 1.0, atol=1e-12)
    assert s.contact_sets_follow_the_schedule


def test_the_default_pads_hold_on_every_slope(walk):
    s = summary(walk).statics
    assert s.holds and s.slip_events == () and s.max_torque_utilisation < 1.0
    if abs(walk.surface.n[2] - 1.0) < 1e-12:  # a level floor with friction: the pads never bind, a motor does
        assert not s.min_load_factor_unlimited and s.binding.limit.startswith("theta")
        pads_only = simulate(MODEL, cycles=1, statics=StaticsOptions(limits=("pads",)))
        assert summary(pads_only).statics.min_load_factor_unlimited  # (and with the pads alone, nothing does)


def test_weak_pads_slip_and_say_which_foot_and_limit():
    traj = simulate(MODEL, slope=math.radians(180), cycles=1, dt=0.02, pad=Pad(0.5, 2.0, 0.3))
    events = traj.slip_events()
    assert events and events[0]["min_load_factor"] < 1
    assert events[0]["binding"]["limit"] == "pull_off" and events[0]["binding"]["leg"] in MODEL.leg_names
    statics = summary(traj).statics
    assert [e.to_dict() for e in statics.slip_events] == events and not statics.holds


@pytest.mark.parametrize("gait, feet_down", [("wave", 7), ("ripple", 6)])
def test_wave_and_ripple_gaits(gait, feet_down):
    traj = simulate(MODEL, slope=math.radians(30), cycles=1, dt=0.02, gait=gait)
    check_kinematics(traj)
    check_contact_sets(traj)
    check_statics(traj)
    assert traj.contact.sum(axis=1).min() == feet_down
    sched = schedule(gait, 8)
    for slot in sched.slots:  # ripple moves two legs that are not neighbours
        for a in slot:
            for b in slot:
                assert a == b or (a - b) % 8 not in (1, 7)


def test_a_hexapod_walks_its_tripod(tmp_path):
    hexapod = SpiderModel(n_legs=6)
    model_file = tmp_path / "hexapod.json"
    model_file.write_text(hexapod.to_json())
    out = tmp_path / "hex"
    assert main(["simulate", "--model", str(model_file), "--cycles", "1", "--dt", "0.02", "--out", str(out), "--quiet"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["gait"] == "tripod" and s["n_legs"] == 6 and s["contact_sets_follow_the_schedule"]
    traj = simulate(hexapod, slope=math.radians(45), cycles=1, dt=0.02)
    check_kinematics(traj)
    check_contact_sets(traj)
    assert traj.contact.sum(axis=1).min() == 3


def test_a_model_with_its_own_leg_names_walks():
    named = SpiderModel(leg_names=("a", "b", "c", "d", "e", "f", "g", "h"))
    traj = simulate(named, slope=math.radians(30), cycles=1, dt=0.02)
    check_contact_sets(traj)
    assert summary(traj).statics.peak_torque["theta2"].leg in named.leg_names


def test_any_direction_a_target_point_and_waypoints():
    traj = simulate(MODEL, slope=math.radians(30), direction=math.radians(135), cycles=1, dt=0.02)
    local = traj.surface.rotation.T @ (traj.pose[-1, :3] - traj.pose[0, :3])
    assert math.degrees(math.atan2(local[1], local[0])) == pytest.approx(135, abs=1e-6)
    traj = simulate(MODEL, slope=math.radians(90), target=(0.04, -0.02), dt=0.02)
    local = traj.surface.rotation.T @ (traj.pose[-1, :3] - traj.pose[0, :3])
    np.testing.assert_allclose(local[:2], (0.04, -0.02), atol=1e-9)
    traj = simulate(MODEL, slope=math.radians(30), waypoints=[(0.03, 0.0), (0.03, 0.03)], dt=0.02)
    check_kinematics(traj)
    local = traj.surface.rotation.T @ (traj.pose[-1, :3] - traj.pose[0, :3])
    np.testing.assert_allclose(local[:2], (0.03, 0.03), atol=1e-9)


def test_turning_in_place():
    traj = simulate(MODEL, slope=math.radians(30), cycles=2, dt=0.02, turn=math.radians(20), params=GaitParams(stride=0.0))
    check_kinematics(traj)
    x0, x1 = traj.T_world_body[0, :3, 0], traj.T_world_body[-1, :3, 0]
    assert math.degrees(math.atan2(np.cross(x0, x1) @ traj.surface.n, x0 @ x1)) == pytest.approx(20, abs=1e-6)
    np.testing.assert_allclose(traj.T_world_body[-1, :3, 3], traj.T_world_body[0, :3, 3], atol=1e-12)


def test_swing_legs_are_re_solved_where_the_body_leaves_its_plan():
    """A body too high to reach at some ticks: there the swing legs are solved for the body where it is."""
    traj = simulate(MODEL, slope=0.3, cycles=1, dt=0.02, params=GaitParams(height=0.056))
    off = [i for i, s in enumerate(traj.solver_status) if s == "target_unreachable"]
    assert off, "the case must leave the plan"
    samples = traj.plan.sample(traj.t)
    for i in off:
        for k in np.flatnonzero(traj.phase[i] >= Phase.RETURN.code):
            np.testing.assert_allclose(traj.foot[i, k], samples.swing[i, k], atol=1e-9)
    check_kinematics(traj)


def test_swing_runs_follow_the_nearest_branch_tick_by_tick(rng):
    cand = rng.normal(size=(30, 4, 4))
    ok = rng.random((30, 4)) > 0.2
    ok[:, 0] = True
    start = rng.normal(size=4)
    got = follow_branches(cand, ok, start)
    prev = start
    for t in range(30):  # independent: the rule tick by tick
        dist = [np.abs((cand[t, b] - prev + np.pi) % (2 * np.pi) - np.pi).max() if ok[t, b] else np.inf for b in range(4)]
        prev = cand[t, int(np.argmin(dist))]
        np.testing.assert_array_equal(got[t], prev)


def test_a_swing_out_of_reach_runs_in_joint_space_clear_of_the_surface():
    """A lift the legs cannot follow (20 cm for 6 cm legs): the swing runs in joint space, announced once, and
    every knee, P4 and foot of a swing leg stays on the free side of the substrate."""
    with pytest.warns(SpiderSymWarning) as caught:
        traj = simulate(MODEL, slope=0.3, cycles=1, dt=0.02, params=GaitParams(lift=0.2))
    said = [str(w.message) for w in caught]
    assert any("ran in joint space" in m for m in said)
    check_kinematics(traj)
    # its approach angle out of reach follows a time law in each part of the swing that needs it moved one way: the
    # joints do not step (they did, tick by tick, before the swings' laws were split by the way they move the angle;
    # a walk that steps says so once: tests/test_rates.py)
    steps = traj.angle_steps
    assert not steps.any() and not any("joints step" in m for m in said)
    swing = traj.phase >= Phase.RETURN.code
    pts = np.einsum("tij,tkpj->tkpi", traj.T_world_body[:, :3, :3], traj.model.backend.robot_points(traj.q)[:, :, 1:])
    pts += traj.T_world_body[:, None, None, :3, 3]
    assert (traj.surface.signed_distance(pts[swing]) >= -1e-9).all()


def test_a_swing_out_of_reach_in_joint_space_too_is_a_gait_error(monkeypatch):
    import spidersym.gait.run_plan as walker

    monkeypatch.setattr(walker, "joint_swing", lambda *args: None)  # (no joint-space swing found either)
    with pytest.raises(GaitError, match="swing path of"):
        simulate(MODEL, slope=0.3, cycles=1, dt=0.02, params=GaitParams(lift=0.2))


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"params": GaitParams(stride=0.2)}, "cannot be reached inside the joint limits"),
        ({"params": GaitParams(stride=0.06)}, "detaching leg"),
    ],
)
def test_every_gait_error(kwargs, message):
    run = {"model": MODEL, "dt": 0.02} | ({"slope": 0.3, "cycles": 1} if "terrain" not in kwargs else {}) | kwargs
    with pytest.raises(GaitError, match=message):
        simulate(run.pop("model"), **run)


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: GaitParams(slot_time=0.0), "slot_time must be > 0"),
        (lambda: GaitParams(transition=1.5), "must be shorter than a slot"),
        (lambda: GaitParams(attach_fraction=1.0), r"attach_fraction must be in \(0, 1\)"),
        (lambda: GaitParams(stride=np.nan), "stride must be finite"),
        (lambda: GaitParams(drag=0.005, drag_time=0.0), "both zero or both positive"),
        (lambda: GaitParams(detach_beta=np.radians(95)), "detach_beta must be in"),
        (lambda: simulate(MODEL, slope=4.0), r"slope must be in \[0, pi\]"),
        (lambda: simulate(MODEL, dt=0.0), r"dt must be in \[1e-4, 0.1\]"),
        (lambda: simulate(MODEL, cycles=0), "cycles must be an integer >= 1"),
        (lambda: simulate(MODEL, cycles=2.5), "cycles must be an integer"),
        (lambda: simulate(MODEL, target=(0.0, 0.0)), "target must differ"),
        (lambda: simulate(MODEL, gait="gallop"), "unknown gait 'gallop'"),
        (lambda: simulate(MODEL, gait="tripod"), "needs 6 legs"),
        (lambda: simulate(MODEL, cycles=1_000_000), "over the cap"),
        (lambda: simulate(MODEL, target=(0.1, 0.0), waypoints=[(0.1, 0.1)]), "not both"),
    ],
)
def test_bad_parameters(make, message):
    with pytest.raises(ValidationError, match=message):
        make()


def test_every_gait_name_has_a_schedule():
    for name in GAITS:
        n = {"tripod": 6}.get(name, 8)
        s = schedule(name, n)
        assert sorted(k for slot in s.slots for k in slot) == list(range(n))


def test_outputs_and_cli(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", "--slope-deg", "45", "--cycles", "1", "--dt", "0.02", "--out", str(out), "--quiet"]) == 0
    assert "min load factor" in capsys.readouterr().out
    assert {p.name for p in out.iterdir()} == {".spidersym-run", *OUTPUTS} - {"animation.gif"}
    data = np.load(out / "trajectory.npz")
    n = len(data["t"])
    shapes = {"T_world_body": (n, 4, 4), "pose": (n, 6), "q": (n, 8, 4), "contact": (n, 8), "foot": (n, 8, 3), "approach": (n, 8),
              "phase": (n, 8), "normal": (n, 8, 3), "surface": (n, 8), "force": (n, 8, 3), "torque": (n, 8, 4),
              "utilisation": (n, 8), "load_factor": (n,), "com": (n, 3)}
    for key, shape in shapes.items():
        assert data[key].shape == shape, key
    assert json.loads(str(data["model"])) == MODEL.to_dict()
    s = json.loads((out / "summary.json").read_text())
    assert s["gait"] == "tetrapod" and s["statics"]["holds"] and s["max_foot_slip_m"] < 1e-9
    # the same folder again, with an animation: replaced whole; then without: the old animation is gone
    assert main(["simulate", "--slope-deg", "30", "--cycles", "1", "--dt", "0.05", "--out", str(out), "--quiet", "--animate"]) == 0
    gif = (out / "animation.gif").read_bytes()
    assert gif[:6] in (b"GIF87a", b"GIF89a") and gif.count(b"\x21\xf9\x04") > 5  # a graphic control block per frame
    assert main(["simulate", "--slope-deg", "30", "--cycles", "1", "--dt", "0.05", "--out", str(out), "--quiet"]) == 0
    assert not (out / "animation.gif").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no staging folder left behind


def test_write_outputs_refuses_a_folder_of_other_files(tmp_path):
    traj = simulate(MODEL, slope=0.3, cycles=1, dt=0.05)
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(ValidationError, match="holds other files"):
        write_outputs(traj, tmp_path)
    assert (tmp_path / "notes.txt").read_text() == "mine"


@pytest.mark.parametrize("slope", [90.0, 135.0])
def test_the_posture_for_holding_on_holds_more_than_the_nominal(slope, walked):
    """Issue 11: on a wall and at 135 deg the chosen posture's worst tick must exceed the nominal posture's."""
    nominal = walked(slope=math.radians(slope), cycles=1, dt=0.02)
    hold = walked(slope=math.radians(slope), cycles=1, dt=0.02, posture="hold")
    assert hold.load_factor.min() > nominal.load_factor.min()
    assert hold.posture.nominal_min_load_factor == pytest.approx(nominal.load_factor.min(), rel=1e-9)
    assert hold.posture.height >= 0.5 * MODEL.nominal_height - 1e-12  # (the search's floor)
    check_kinematics(hold)
    with pytest.raises(ValidationError, match="posture must be one of nominal, hold"):
        simulate(MODEL, posture="crouch")


def test_the_summary_names_the_feet_tied_with_the_binding_one():
    """At 30 deg with the pads alone the supporting tetrapod's four feet tie (the minimax spreads the load evenly): the
    first in stance order binds, the other three are named with it; each tied foot's utilisation within 1e-9 of the
    binding one's."""
    traj = simulate(MODEL, slope=math.radians(30), cycles=1, statics=StaticsOptions(limits=("pads",)))
    st = summary(traj).statics
    i, bind = st.min_load_factor_tick, st.binding
    # (the worst tick's group: B, L1 L3 R4 R2, since the statics carry the motion's inertial loads)
    assert (bind.leg, bind.limit) == traj.binding[i] == ("L1", "shear")
    assert bind.tied_with == ("L3", "R4", "R2")
    u = traj.utilisation[i]
    top = u[MODEL.leg_index("L1")]
    for leg in ("L1", *bind.tied_with):
        assert traj.contact[i, MODEL.leg_index(leg)] and u[MODEL.leg_index(leg)] == pytest.approx(top, rel=1e-9)
    others = [k for k in np.flatnonzero(traj.contact[i]) if MODEL.leg_names[k] not in ("L1", *bind.tied_with)]
    assert all(u[k] < top * (1 - 1e-9) for k in others)
