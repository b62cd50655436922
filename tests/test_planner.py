"""The contact-sequence planner: a corner the tetrapod cannot cross, walked as a planned free gait and audited at every
tick; the plan replayed through the tracker; a design that cannot cross; the admissibility check recomputed."""

import json
import math
import warnings

import numpy as np
import pytest
from gait_checks import check_contact_sets, check_kinematics, check_statics

from spidersym import SpiderModel
from spidersym.cli import main
from spidersym.gait import GaitParams, simulate
from spidersym.gait.contact_plan import Checker, PlanningError, plan_contacts
from spidersym.gait.contact_plan.check import CLEARANCE
from spidersym.gait.run_plan import run_plan
from spidersym.pose import angle_difference
from spidersym.surfaces import Terrain

MODEL = SpiderModel.default()
CORNER = Terrain.corner(0.3, math.radians(30))


@pytest.fixture(scope="module", params=[30.0, 45.0, 60.0], ids=lambda a: f"{a:g} deg")
def corner_run(request):
    corner = Terrain.corner(0.3, math.radians(request.param))
    with warnings.catch_warnings():  # (a swing near the edge that runs in joint space is announced: not the test's)
        warnings.simplefilter("ignore")
        return corner, simulate(MODEL, terrain=corner, dt=0.05)


def test_a_corner_the_tetrapod_cannot_cross_is_walked_as_a_free_gait(corner_run):
    corner, traj = corner_run
    check_kinematics(traj)  # stance feet fixed, FK, limits, on the faces, window against each foot's face, lift-off
    check_contact_sets(traj)
    check_statics(traj)
    name = traj.plan.schedule.name
    assert name.startswith("free gait") and "the tetrapod cannot go on" in name
    assert traj.surface_id[0].tolist() == [0] * 8 and traj.surface_id[-1].tolist() == [1] * 8
    assert np.nanmin(traj.load_factor[1:-1]) >= 1.0
    feet = traj.contact.sum(axis=1)
    assert feet.min() >= 6  # at most two legs in the air
    # every stance foot at least the planner's edge margin from the crease, on either face
    contact_feet = traj.foot[traj.contact]
    assert np.linalg.norm(contact_feet[:, [0, 2]] - corner.points2[1], axis=1).min() >= 0.02 - 1e-9
    # the walk is slowed where its joints would exceed their rate limits, and then stays within them
    assert traj.stretch.stretched
    assert (np.abs(traj.qd) <= MODEL.velocity_limits_per_leg * (1 + 1e-9)).all()
    assert (np.abs(traj.qdd) <= MODEL.acceleration_limits_per_leg * (1 + 1e-9)).all()
    # and the joints themselves move within those rates from tick to tick (no step onto another IK branch), but
    # where the walk says they step (Trajectory.angle_steps)
    dt = traj.t[1] - traj.t[0]
    move = np.abs(angle_difference(traj.q[1:], traj.q[:-1]))
    fast = (move > 1.5 * MODEL.velocity_limits_per_leg * dt).any(axis=2)
    assert not (fast & ~traj.angle_steps[1:]).any()
    assert traj.angle_steps.sum() <= 0.002 * traj.angle_steps.size


def test_a_convex_drop_the_tetrapod_cannot_pass_is_walked_as_a_free_gait():
    """A floor onto a face 25 deg down (a convex edge): the tetrapod's detach ramps leave the reach, the planned free
    gait takes every foot onto the lower face, audited at every tick like the corners."""
    drop = math.radians(25)
    edge = Terrain([[-2.0, 0.0], [0.3, 0.0], [0.3 + 2 * math.cos(drop), -2 * math.sin(drop)]])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        traj = simulate(MODEL, terrain=edge, dt=0.05)
    check_kinematics(traj)
    check_contact_sets(traj)
    check_statics(traj)
    assert traj.plan.schedule.name.startswith("free gait") and "the tetrapod cannot go on" in traj.plan.schedule.name
    assert traj.surface_id[0].tolist() == [0] * 8 and traj.surface_id[-1].tolist() == [1] * 8
    assert np.nanmin(traj.load_factor[1:-1]) >= 1.0 and traj.contact.sum(axis=1).min() >= 6


def test_the_plan_replayed_through_the_tracker_is_the_run(corner_run):
    _, traj = corner_run
    plan = traj.plan.contact_plan.gait_plan()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        _, joints = run_plan(MODEL, plan, traj.t)
    np.testing.assert_array_equal(joints.q, traj.q)
    np.testing.assert_array_equal(joints.T_world_body, traj.T_world_body)
    # the plan written with the run (plan.json) is timed as the run was walked: its slots stretched like the run's
    data = traj.plan.contact_plan.to_dict()
    assert data["slot_time_s"] == traj.plan.params.slot_time > GaitParams().slot_time
    assert data["transfers"][-1]["touch_down_s"] == pytest.approx(traj.t[-1], abs=1e-9)
    # the plan's footholds are the run's: each support run stands on a planned foothold
    for k in range(MODEL.n_legs):
        planned = traj.plan.contact_plan.footholds()[k]
        stood = traj.foot[traj.contact[:, k], k]
        gap = np.linalg.norm(stood[:, None] - planned[None], axis=2).min(axis=1)
        assert gap.max() < 1e-9


def test_plan_json_is_written_with_the_run_and_alone(tmp_path, capsys):
    out = tmp_path / "plan"
    assert main(["simulate", "--terrain", "corner", "--corner-distance", "0.3", "--corner-angle-deg", "30",
                 "--plan-only", "--out", str(out), "--quiet"]) == 0
    data = json.loads((out / "plan.json").read_text())
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == ["plan.json"]  # (no walk)
    assert data["gait"].startswith("free gait") and len(data["transfers"]) == len(data["body_poses"]) - 1
    first = data["transfers"][0]
    assert set(first) >= {"legs", "footholds", "faces", "lift_off_s", "touch_down_s"}
    faces = [f for t in data["transfers"] for f in t["faces"].values()]
    assert faces[-1] == 1 and 0 in faces
    assert "plan.json" in capsys.readouterr().out


def test_a_design_that_cannot_cross_names_the_binding_constraint(tmp_path, capsys):
    # a lift-off angle the metatarsus cannot turn past on the floor: no foot ever detaches
    params = GaitParams(liftoff_beta=math.radians(86.0))
    with pytest.raises(PlanningError, match="cannot detach past the lift-off angle") as err:
        plan_contacts(MODEL, CORNER, params)
    binding = err.value.binding  # (the leg and the stage that bind, in one line)
    assert "cannot detach past the lift-off angle" in binding and binding.split()[0] in MODEL.leg_names
    assert "\n" not in str(err.value)
    out = tmp_path / "run"
    assert main(["simulate", "--terrain", "corner", "--corner-distance", "0.3", "--liftoff-deg", "86", "--plan-only",
                 "--out", str(out), "--quiet"]) == 2
    err_text = capsys.readouterr().err
    assert err_text.startswith("spidersym: error:") and "cannot detach" in err_text and not out.exists()


def test_a_start_stance_that_cannot_hold_is_named_as_such():
    # a body 20 cm up: no foot reaches its first foothold (the body plate clears the faces on every path)
    with pytest.raises(PlanningError, match="cannot hold its first foothold at the start") as err:
        plan_contacts(MODEL, Terrain.corner(0.3, math.radians(90)), GaitParams(height=0.2))
    assert err.value.binding == "start stance"


def _held_independently(model, surface, params, leg, body, point):
    """Whether ``leg`` holds ``point`` from ``body``, recomputed by the contact IK's candidates pitched out, the
    forward kinematics (the foot on the point), the limits, the approach angle and the knee/P4 distances."""
    normal = surface.normal_at(point)
    lo, hi = params.window
    for beta in params.landing_betas:
        cands = model.backend.contact_ik_candidates(leg, body, point, np.float64(beta), normal)
        for c in range(4):  # pitched out
            q = cands.q[c]
            if not cands.valid[c] or not np.isfinite(q).all() or not model.within_limits(q):
                continue
            foot = (body @ model.leg_fk(leg, q))[:3, 3]
            if np.linalg.norm(foot - point) > 1e-7:
                continue
            a = model.backend.leg_approach(leg, q, body[:3, :3].T @ normal)[0]
            if not lo - 1e-9 <= float(a) <= hi + 1e-9:
                continue
            pts = model.leg_points(leg, q)[1:3] @ body[:3, :3].T + body[:3, 3]
            if np.min(surface.signed_distance(pts)) >= CLEARANCE:
                return True
    return False


def test_the_admissibility_check_agrees_with_a_recomputation():
    params = GaitParams()
    corner = Terrain.corner(0.25, math.radians(60))
    checker = Checker(MODEL, MODEL.backend, corner, params)
    rng = np.random.default_rng(7)
    body = np.eye(4)
    body[:3, 3] = [0.12, 0.0, MODEL.nominal_height]
    agree = held = 0
    for _ in range(60):
        leg = int(rng.integers(MODEL.n_legs))
        a = MODEL.mount_angles_array[leg]
        guess = body[:3, 3] + 0.17 * np.array([math.cos(a), math.sin(a), 0.0]) + rng.uniform(-0.05, 0.05, 3)
        guess[0] += rng.uniform(0.0, 0.12)
        point = corner.nearest(guess)
        mine = bool(checker.held(leg, body[None], point[None])[0][0])
        agree += mine == _held_independently(MODEL, corner, params, leg, body, point)
        held += mine
    assert agree == 60 and 5 < held < 55  # (both answers occur)
