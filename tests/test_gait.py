"""Gait simulator: the issue's acceptance checks over whole trajectories."""

import json
import math

import numpy as np
import pytest

from spidersym import GROUP_A, GROUP_B, SpiderModel, ValidationError
from spidersym.cli import main
from spidersym.gait import E_ARCUATA, AdhesionModel, GaitParams, Phase, simulate, summary, write_outputs

MODEL = SpiderModel.default()
SLOPES = [0, 45, 90, 180]


@pytest.fixture(scope="module", params=SLOPES, ids=[f"{s}deg" for s in SLOPES])
def walk(request):
    return simulate(MODEL, slope=math.radians(request.param), cycles=2, dt=0.02)


def contact_runs(traj, k):
    """Runs of contact of leg k, found independently of the package's helper."""
    runs, start = [], None
    for i, c in enumerate(traj.contact[:, k]):
        if c and start is None:
            start = i
        if not c and start is not None:
            runs.append((start, i - 1))
            start = None
    if start is not None:
        runs.append((start, len(traj.t) - 1))
    return runs


def test_stance_feet_do_not_move(walk):
    for k in range(8):
        for i, j in contact_runs(walk, k):
            seg = walk.foot[i : j + 1, k]
            assert np.max(np.linalg.norm(seg - seg[0], axis=1)) <= 1e-9


def test_feet_are_the_fk_of_the_joints(walk):
    for i in range(0, len(walk.t), 7):
        T = walk.T_world_body[i]
        for k in range(8):
            np.testing.assert_allclose((T @ MODEL.leg_fk(k, walk.q[i, k]))[:3, 3], walk.foot[i, k], atol=1e-12)


def test_joints_within_limits_and_contacts_on_the_substrate(walk):
    assert MODEL.within_limits(walk.q).all()
    d = (walk.foot - np.array(walk.plane.point)) @ walk.plane.n
    assert np.all(np.abs(d[walk.contact]) < 1e-9)
    assert np.all(d[~walk.contact] > -1e-9)  # swing feet never go through the substrate


def test_approach_angles(walk):
    support = walk.phase == Phase.SUPPORT.code
    beta = np.degrees(walk.approach[support])
    assert beta.min() >= 25 - 1e-9 and beta.max() <= 35 + 1e-9
    lifts = 0
    for k in range(8):
        det = walk.phase[:, k] == Phase.DETACH.code
        for i in np.flatnonzero(det[:-1] & ~det[1:]):  # the last tick before lift-off
            assert np.degrees(walk.approach[i, k]) > 70
            lifts += 1
    assert lifts == 2 * 2 * 4  # two fundamental steps, two groups, four legs


def test_contact_sets_are_a_tetrapod_or_all_eight(walk):
    a = {MODEL.leg_index(n) for n in GROUP_A}
    b = {MODEL.leg_index(n) for n in GROUP_B}
    seen = set()
    for row in walk.contact:
        s = frozenset(np.flatnonzero(row))
        assert s in (frozenset(a), frozenset(b), frozenset(range(8)))
        seen.add(s)
    assert len(seen) == 3


def test_body_advances_every_cycle_and_holds_on(walk):
    s = summary(walk)
    assert all(adv > 0.9 * 0.03 for adv in s["advance_per_cycle_m"])
    # parallel to the substrate at the set height
    heights = (walk.T_world_body[:, :3, 3] - np.array(walk.plane.point)) @ walk.plane.n
    np.testing.assert_allclose(heights, heights[0], atol=1e-9)
    np.testing.assert_allclose(walk.T_world_body[:, :3, 2] @ walk.plane.n, 1.0, atol=1e-12)
    m = s["min_adhesion_margin"]
    assert m is None or m >= 1.0
    assert s["slip_events"] == []
    assert set(walk.solver_status) == {"optimal"}


def test_any_direction_and_a_target_point():
    traj = simulate(MODEL, slope=math.radians(30), direction=math.radians(135), cycles=1, dt=0.02)
    move = traj.pose[-1, :3] - traj.pose[0, :3]
    R = traj.plane.rotation
    local = R.T @ move
    assert math.degrees(math.atan2(local[1], local[0])) == pytest.approx(135, abs=1e-6)
    target = (0.04, -0.02)
    traj = simulate(MODEL, slope=math.radians(90), target=target, dt=0.02)
    R = traj.plane.rotation
    local = R.T @ (traj.pose[-1, :3] - traj.pose[0, :3])
    np.testing.assert_allclose(local[:2], target, atol=1e-9)


def test_tiny_safety_factor_reports_a_slip():
    traj = simulate(MODEL, slope=math.radians(90), cycles=1, dt=0.02, safety_factor=0.5)
    events = traj.slip_events()
    assert events and events[0]["min_margin"] < 1
    assert set(events[0]["legs_in_contact"]) <= set(MODEL.leg_names)
    assert summary(traj)["slip_events"] == events


def test_adhesion_model_figures():
    a = AdhesionModel(mass=0.5)
    assert a.foot_peak == pytest.approx(160 * 0.5 * 9.81 / 8)
    f = a.foot_force(np.radians([30, 25, 35, 70, 0]))
    assert f[0] == pytest.approx(a.foot_peak) and f[1] == pytest.approx(f[2]) and f[1] > 0.85 * a.foot_peak
    assert f[3] < 1e-3 * a.foot_peak and f[4] < 0.05 * a.foot_peak
    # E. arcuata: 38.12 nN x 624,000 setules = 2.38e-2 N; over 15.1 mg x g it is ~160
    assert 38.12e-9 * 624_000 == pytest.approx(E_ARCUATA.total_force, rel=2e-3)
    assert E_ARCUATA.safety_factor == pytest.approx(160, rel=0.01)
    pull, shear = a.demand((0.0, 0.0, -1.0))  # ceiling
    assert pull == pytest.approx(0.5 * 9.81) and shear == pytest.approx(0.0, abs=1e-12)
    assert a.margin(np.radians([30] * 4), (0, 0, 1)) == math.inf


def test_outputs_and_cli(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", "--slope-deg", "45", "--cycles", "1", "--dt", "0.02", "--out", str(out), "--quiet"]) == 0
    assert {p.name for p in out.iterdir()} == {"trajectory.npz", "summary.json", "gait.png", "angles.png", "adhesion.png"}
    data = np.load(out / "trajectory.npz")
    n = len(data["t"])
    shapes = {"T_world_body": (n, 4, 4), "pose": (n, 6), "q": (n, 8, 4), "contact": (n, 8), "foot": (n, 8, 3),
              "approach": (n, 8), "phase": (n, 8), "adhesion_margin": (n,)}
    for key, shape in shapes.items():
        assert data[key].shape == shape, key
    assert json.loads(str(data["model"])) == MODEL.to_dict()
    s = json.loads((out / "summary.json").read_text())
    for key in ("distance_travelled_m", "mean_speed_m_s", "min_adhesion_margin", "support_approach_deg",
                "min_joint_limit_margin_rad", "min_leg_clearance_m", "max_foot_slip_m", "slip_events"):
        assert key in s
    assert s["min_leg_clearance_m"] > 0.005
    capsys.readouterr()
    # bad options: a clear error and no output folder
    for argv, message in (
        (["--slope-deg", "190"], "--slope-deg must be in 0..180"),
        (["--cycles", "-2"], "--cycles must be >= 1"),
        (["--dt", "0"], "dt must be in (0, 0.1]"),
    ):
        target = tmp_path / "never"
        assert main(["simulate", "--out", str(target), "--quiet", *argv]) == 2
        assert message in capsys.readouterr().err and not target.exists()
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["simulate", "--out", str(f), "--quiet", "--cycles", "1"]) == 2
    assert "is a file" in capsys.readouterr().err and f.read_text() == "x"
    assert not list(tmp_path.glob(".never-*"))


def test_bad_parameters():
    with pytest.raises(ValidationError, match="transition"):
        GaitParams(transition=1.5)
    with pytest.raises(ValidationError, match="slope must be in"):
        simulate(MODEL, slope=-0.1)
    with pytest.raises(ValidationError, match="cycles must be an integer >= 1"):
        simulate(MODEL, cycles=0)
    with pytest.raises(ValueError, match="is a file"):
        traj = simulate(MODEL, cycles=1, dt=0.05)
        import tempfile
        from pathlib import Path

        with tempfile.NamedTemporaryFile() as fh:
            write_outputs(traj, Path(fh.name))


def test_a_larger_model_walks_with_scaled_footholds():
    big = SpiderModel(len_hip=0.075, len_f=0.09, len_t=0.09, len_m=0.075, mass=1.2)
    traj = simulate(big, slope=math.radians(90), cycles=1, dt=0.05)
    s = summary(traj)
    assert traj.plan.stance_radius == pytest.approx(1.5 * 0.05 + 0.923 * 1.5 * (0.183830 - 0.05), rel=1e-4)
    assert big.within_limits(traj.q).all() and s["max_foot_slip_m"] <= 1e-9
    assert s["liftoff_approach_deg_min"] > 70 and s["advance_per_cycle_m"][0] > 0.029


def test_swing_runs_follow_the_nearest_branch_tick_by_tick(walk):
    """The swing joints, resolved per run from batched IK, equal the per-tick rule (the IK solution
    inside the limits closest to the previous tick's joints) computed independently by the public IK."""
    checked = 0
    for i in range(1, len(walk.t)):
        T = walk.T_world_body[i]
        for k in range(8):
            if walk.phase[i, k] < Phase.RETURN.code:
                continue
            target, beta = walk.plan.swing(k, walk.t[i])
            p_body = T[:3, :3].T @ (target - T[:3, 3])
            sols = MODEL.leg_ik(k, p_body, beta=beta, normal_body=T[:3, :3].T @ walk.plane.n, within_limits=True)
            gap = np.abs((sols - walk.q[i - 1, k] + np.pi) % (2 * np.pi) - np.pi).max(axis=1)
            np.testing.assert_allclose(walk.q[i, k], sols[int(np.argmin(gap))], atol=1e-12)
            checked += 1
    assert checked > 100


@pytest.mark.parametrize("half_steps, fraction, direction, slope", [(2, 1.0, 0.0, 0.5), (6, 0.4, 1.1, 3.0)])
def test_plan_sampled_at_once_equals_the_plan_time_by_time(half_steps, fraction, direction, slope):
    from spidersym import Plane
    from spidersym.gait.plan import GaitPlan

    def plan():
        return GaitPlan(MODEL, Plane.incline(slope), direction, half_steps, GaitParams(), last_stride_fraction=fraction)

    one, at_once = plan(), plan()
    times = np.concatenate([np.linspace(0, one.duration, 301), np.arange(0, one.duration + 1e-9, 0.01)])
    s = at_once.sample(times)
    for i, t in enumerate(times):
        np.testing.assert_allclose(s.body[i], one.body(t), atol=1e-15)
        for k in range(8):
            phase = one.phase(t, k)
            assert s.phase[i, k] == phase.code
            assert s.landing[i, k] == one.landing(k, t)
            if phase in (Phase.SUPPORT, Phase.DETACH):
                np.testing.assert_allclose(s.contact[i, k], one.contact_point(k, t), atol=1e-15)
                assert np.isnan(s.swing[i, k]).all()
            else:
                p, beta = one.swing(k, t)
                np.testing.assert_allclose(s.swing[i, k], p, atol=1e-15)
                assert s.swing_beta[i, k] == pytest.approx(beta, abs=1e-15)
        if (s.phase[i] == Phase.DETACH.code).any():
            assert one.detach_beta(t, 0.4) == pytest.approx(0.4 + (one.params.detach_beta - 0.4) * s.detach_ramp[i], abs=1e-15)


@pytest.mark.parametrize("slope, stride", [(0.0, 0.03), (1.57, 0.045), (3.14, 0.02)])
def test_landing_angle_is_the_first_window_angle_the_leg_reaches(slope, stride):
    """The batched landing angles against the public free-flight IK, candidate by candidate."""
    from spidersym import Plane, SpiderSymError
    from spidersym.gait.plan import GaitPlan
    from spidersym.kinematics.ik import leg_ik

    plan = GaitPlan(MODEL, Plane.incline(slope), 0.7, 6, GaitParams(stride=stride))
    offsets = np.radians([0, -1, 1, -2, 2, -3, 3, -4, 4, -4.9, 4.9])
    for leg in range(8):
        for b in range(1, 7):
            T = plan.body(min(b * plan.half, plan.duration))
            p_body = T[:3, :3].T @ (plan.foothold(leg, b) - T[:3, 3])
            n_body = T[:3, :3].T @ plan.plane.n
            expected = None
            for beta in plan.params.support_beta + offsets:
                try:
                    if len(leg_ik(MODEL, leg, p_body, beta=float(beta), normal_body=n_body, within_limits=True)):
                        expected = float(beta)
                        break
                except SpiderSymError:
                    continue
            assert expected is not None
            assert plan.landing_beta(leg, b) == pytest.approx(expected, abs=1e-15)
