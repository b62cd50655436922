"""A newcomer's second tour, the solver: reachable targets are found from afar, a failure says what binds, and
``--pose`` means one pose in every subcommand."""

import json
import re

import numpy as np
import pytest

from spidersym import Plane, SpiderModel
from spidersym.cli import build_parser, main
from spidersym.kinematics import nominal_stance
from spidersym.optimize import Stance, Status, solve_body_pose
from spidersym.pose import difference, pose_to_transform

MODEL = SpiderModel.default()
LO, HI = np.radians(25.0), np.radians(35.0)  # the paper's support window


def rotation(v: np.ndarray) -> np.ndarray:
    """Rodrigues: the rotation by the rotation vector ``v`` [rad]."""
    th = np.linalg.norm(v)
    k = v / th
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K


def reachable_target(rng: np.random.Generator):
    """A target the stance reaches by construction: random joints inside the limits (many at a limit), a body
    pose up to 0.6 rad and 3 cm from the nominal one on a random incline, the feet where the forward kinematics
    puts them, and each foot's normal chosen so that its approach angle ``asin(-a . n)`` (a the metatarsus'
    direction, P4 to foot) is a random angle inside the window. Returns the target, the stance, the nominal pose
    (the start) and the joints that prove it reachable."""
    while True:
        Q = np.clip(MODEL.nominal_robot_q() + rng.uniform(-1.5, 1.5, (MODEL.n_legs, 4)), MODEL.lower + 2e-3, MODEL.upper - 2e-3)
        plane = Plane.incline(np.radians(rng.choice([0.0, 30.0, 60.0, 90.0])))
        T0, _ = nominal_stance(MODEL, plane)
        T = np.eye(4)
        T[:3, :3] = T0[:3, :3] @ rotation(rng.uniform(-0.6, 0.6, 3))
        T[:3, 3] = T0[:3, 3] + rng.uniform(-0.03, 0.03, 3)
        points = MODEL.backend.robot_points(Q)  # (n, 4, 3): hip, knee, P4, foot in the body frame
        feet = points[:, 3] @ T[:3, :3].T + T[:3, 3]
        a = (points[:, 3] - points[:, 2]) @ T[:3, :3].T
        a /= np.linalg.norm(a, axis=1, keepdims=True)
        u = plane.n - (a @ plane.n)[:, None] * a
        if np.min(np.linalg.norm(u, axis=1)) < 1e-3:
            continue
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        beta = rng.uniform(LO + 1e-3, HI - 1e-3, MODEL.n_legs)
        n = -np.sin(beta)[:, None] * a + np.cos(beta)[:, None] * u
        np.testing.assert_allclose(np.arcsin(-np.einsum("ij,ij->i", a, n)), beta, atol=1e-12)
        stance = Stance.of(dict(zip(MODEL.leg_names, feet)), dict(zip(MODEL.leg_names, n)))
        return T, stance, T0, Q


def test_every_random_reachable_target_is_found_from_the_nominal_start():
    """60 targets reachable by construction, each solved from the nominal pose of its incline (as the CLI does):
    every one optimal, at the target, every foot on its point, the joints and approach angles inside."""
    rng = np.random.default_rng(24)
    missed = []
    for i in range(60):
        T, stance, T0, _ = reachable_target(rng)
        r = solve_body_pose(MODEL, T, stance, q0=MODEL.nominal_robot_q(), T0=T0)
        if r.status is not Status.OPTIMAL:
            missed.append((i, r.status.value, r.reason))
            continue
        assert np.max(np.abs(difference(T, r.T_world_body))) <= 1e-7
        feet = MODEL.backend.robot_fk(r.q) @ r.T_world_body[:3, :3].T + r.T_world_body[:3, 3]
        np.testing.assert_allclose(feet, stance.points, atol=1e-9)
        assert MODEL.within_limits(r.q).all()
        assert np.all((r.approach >= LO - 1e-9) & (r.approach <= HI + 1e-9))
    assert not missed, f"{len(missed)} of 60 reachable targets missed: {missed[:3]}"


def test_the_newcomers_example_is_optimal_at_its_target(capsys):
    """``solve --pose 0 0 0.041 0 0 0 --frame world --slope-deg 30`` (the body level over a 30 deg incline): its
    rear legs end straight at their knee limit, and the target is met exactly."""
    assert main(["solve", "--pose", "0", "0", "0.041", "0", "0", "0", "--frame", "world", "--slope-deg", "30",
                 "--format", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["status"] == "optimal"
    np.testing.assert_allclose(pose_to_transform(data["pose"]), pose_to_transform([0, 0, 0.041, 0, 0, 0]), atol=1e-9)
    assert data["residuals"]["target_position"] <= 1e-9 and data["residuals"]["target_orientation"] <= 1e-9
    assert {"L4.theta3 upper", "R4.theta3 upper"} <= set(data["active"])


def _inside_anywhere(leg: int, T: np.ndarray, p: np.ndarray, normal: np.ndarray) -> tuple[bool, bool]:
    """Whether leg ``leg`` at body pose ``T`` reaches ``p`` at any of 2001 angles across the window (any
    candidate), and whether inside its joint limits."""
    betas = np.linspace(LO, HI, 2001)
    c = MODEL.backend.contact_ik_candidates(leg, T, np.broadcast_to(p, (len(betas), 3)), betas,
                                            np.broadcast_to(normal, (len(betas), 3)))
    return bool(c.valid.any()), bool(c.inside.any())


@pytest.mark.parametrize("pose", [[0.08, 0, 0.04, 0, 0, 0], [0, 0, 0.3, 0, 0, 0], [0, 0.04, 0.04, 0, 0, 0], [0, 0, 0.04, 0, 0, 0.6]])
def test_an_unreachable_target_says_what_binds_and_it_does(pose):
    """An unreachable target's reason names, leg by leg, the reach or the joint limit that binds at the target;
    checked on a finer grid of angles than the solver's: each named leg fails there, each other leg holds."""
    plane = Plane.incline(np.radians(30.0))
    T0, feet = nominal_stance(MODEL, plane)
    T = plane.frame() @ pose_to_transform(pose)
    r = solve_body_pose(MODEL, T, dict(zip(MODEL.leg_names, feet)), substrate=plane, q0=MODEL.nominal_robot_q(), T0=T0)
    assert r.status is Status.TARGET_UNREACHABLE
    assert r.reason.startswith("at the target, at every approach angle of the 25-35 deg window")
    far = re.search(r"window: ((?:[LR]\d, )*[LR]\d) cannot reach", r.reason)
    far = set(far.group(1).split(", ")) if far else set()
    limited = set(re.findall(r"([LR]\d)\.theta\d is [\d.e+-]+ deg past its (?:lower|upper) limit", r.reason))
    assert far or limited
    for k, name in enumerate(MODEL.leg_names):
        reach, inside = _inside_anywhere(k, T, feet[k], plane.n)
        assert reach == (name not in far), name
        assert inside == (name not in far | limited), name


def test_pose_means_one_pose_in_solve_and_statics(capsys):
    """``--pose`` has the same frame and slope defaults in both subcommands, says so in its help, and the
    default (the substrate frame of the 30 deg incline) is the world pose the test computes: x uphill, z along
    the normal ``(-sin 30, 0, cos 30)``."""
    parser = build_parser()
    pose = ["--pose", "0.01", "0", "0.045", "0", "0", "0"]
    solve, statics = parser.parse_args(["solve", *pose]), parser.parse_args(["statics", *pose])
    assert (solve.frame, solve.slope_deg) == (statics.frame, statics.slope_deg) == ("substrate", 30.0)
    for command in ("solve", "statics"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        text = " ".join(capsys.readouterr().out.split())
        assert "in the substrate frame by default" in text and "(default: 30.0)" in text
    s = np.radians(30.0)
    R = np.array([[np.cos(s), 0, -np.sin(s)], [0, 1, 0], [np.sin(s), 0, np.cos(s)]])  # columns: uphill, y, normal
    world = np.eye(4)
    world[:3, :3], world[:3, 3] = R, R @ [0.01, 0, 0.045]
    world_pose = [str(v) for v in (*world[:3, 3], 0.0, -s, 0.0)]  # ZYZ (0, -30 deg, 0) is that rotation
    np.testing.assert_allclose(pose_to_transform([float(v) for v in world_pose]), world, atol=1e-12)
    assert main(["solve", *pose, "--format", "json"]) == 0
    default = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(pose_to_transform(default["pose"]), world, atol=1e-9)
    assert main(["statics", *pose, "--format", "json"]) == 0
    a = json.loads(capsys.readouterr().out)
    assert main(["statics", "--pose", *world_pose, "--frame", "world", "--format", "json"]) == 0
    b = json.loads(capsys.readouterr().out)
    assert a["load_factor"] == pytest.approx(b["load_factor"], rel=1e-9)
