"""Beyond one plane: cylinders and terrain profiles, walked with every tick checked."""

import json
import math
import warnings

import numpy as np
import pytest
from gait_checks import check_contact_sets, check_kinematics, check_statics

from spidersym import SpiderModel, ValidationError
from spidersym.cli import main
from spidersym.gait import GaitError, GaitParams, ProfilePath, simulate
from spidersym.surfaces import Cylinder, Plane, Terrain, contact_rotation, load_surface, surface_from_json

MODEL = SpiderModel.default()
#: Wider joint limits: corners of 30..60 deg, which the default model's limits do not allow.
WIDE = SpiderModel(joint_limits=((-0.8, 0.8), (-1.2, 1.8), (-2.8, 0.2), (-2.3, 0.9)))


# ---------------------------------------------------------------- geometry, by hand
def test_corner_geometry():
    t = Terrain.corner(0.3)  # floor z = 0 up to x = 0.3, then the wall x = 0.3 (normal -x)
    x = np.array([[0.0, 0.1, 0.05], [0.25, 0.0, 0.2], [0.35, 0.0, -0.1], [1.0, 0.0, 1.0]])
    np.testing.assert_allclose(t.nearest(x), [[0, 0.1, 0], [0.3, 0, 0.2], [0.3, 0, 0], [0.3, 0, 1.0]], atol=1e-15)
    np.testing.assert_allclose(t.normal_at(x[:2]), [[0, 0, 1], [-1, 0, 0]], atol=1e-15)
    np.testing.assert_allclose(t.signed_distance(x), [0.05, 0.05, -math.hypot(0.05, 0.1), -0.7], atol=1e-15)
    assert t.face_at(x).tolist() == [0, 1, 1, 1]
    assert t.turns[0] == pytest.approx(math.pi / 2)  # concave


def test_convex_edge_is_rounded():
    t = Terrain.ledge(0.3, 0.2)  # the wall's top edge at (0.3, 0.2): convex
    assert t.turns.tolist() == pytest.approx([math.pi / 2, -math.pi / 2])
    p = np.array([0.3 - 0.03, 0.0, 0.2 + 0.04])  # beyond the edge, outside both faces' slabs
    np.testing.assert_allclose(t.nearest(p), [0.3, 0.0, 0.2], atol=1e-15)
    np.testing.assert_allclose(t.normal_at(p), [-0.6, 0.0, 0.8], atol=1e-15)
    assert t.signed_distance(p) == pytest.approx(0.05)


def test_cylinder_geometry_and_contact_frame():
    c = Cylinder.pole(0.1)  # vertical, through the origin; the climbing side faces -x
    np.testing.assert_allclose(c.side, [-1, 0, 0], atol=1e-15)
    x = np.array([[-0.3, 0.0, 0.5], [0.0, 0.2, -1.0]])
    np.testing.assert_allclose(c.nearest(x), [[-0.1, 0, 0.5], [0, 0.1, -1.0]], atol=1e-15)
    np.testing.assert_allclose(c.signed_distance(x), [0.2, 0.1], atol=1e-15)
    R = c.frame_at(x[:1])[0]  # on the climbing side: z out, x up the pole (uphill)
    np.testing.assert_allclose(R, [[0, 0, -1], [0, 1, 0], [1, 0, 0]], atol=1e-12)
    np.testing.assert_allclose(contact_rotation(np.array([-1.0, 0, 0])), Plane.incline(math.pi / 2).rotation, atol=1e-12)


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: Cylinder.pole(0.0), r"radius must be > 0"),
        (lambda: Cylinder.pole(-0.1), r"radius must be > 0"),
        (lambda: Cylinder.pole(0.1, math.radians(100)), r"axis slope must be in \[0, 90\] deg"),
        (lambda: Terrain.corner(0.0), "ahead of the robot"),
        (lambda: Terrain.corner(-0.2), "ahead of the robot"),
        (lambda: Terrain.corner(0.3, math.radians(185)), r"corner angle must be in \[1, 179\] deg"),
        (lambda: Terrain(((0, 0), (0, 0))), "zero length"),
        (lambda: Terrain(((0, 0), (1, 0), (0, 0.001))), r"turns by .* at most 179 deg"),
        (lambda: Terrain(((0, 0), (1, 0), (1, 1), (0.5, -1), (3, -1))), "cross each other"),
        (lambda: surface_from_json({"type": "pyramid"}), "unknown terrain type 'pyramid'"),
        (lambda: surface_from_json({"type": "cylinder"}), r"needs \['radius'\]"),
        (lambda: surface_from_json({"type": "corner", "distance": 0.3, "height": 2}), r"unknown key\(s\) \['height'\]"),
        (lambda: surface_from_json({"type": "corner", "distance": "far"}), "must be a number"),
    ],
)
def test_bad_terrain_is_a_clear_error(make, message):
    with pytest.raises(ValidationError, match=message):
        make()


def test_terrain_files(tmp_path):
    f = tmp_path / "t.json"
    f.write_text(json.dumps({"type": "terrain", "profile": [[-2, 0], [0.3, 0], [0.3, 0.25], [2, 0.25]]}))
    t = load_surface(f)
    assert isinstance(t, Terrain) and t.n_faces == 3
    assert t == surface_from_json(t.describe() | {"type": "terrain"})
    f.write_bytes(b"\xff\xfe")
    with pytest.raises(ValidationError, match="not UTF-8"):
        load_surface(f)
    f.write_text("{")
    with pytest.raises(ValidationError, match="not valid JSON"):
        load_surface(f)
    with pytest.raises(ValidationError, match="does not exist"):
        load_surface(tmp_path / "none.json")


@pytest.mark.parametrize("angle", [90.0, 30.0, -25.0], ids=["wall", "incline", "drop"])
def test_the_body_pitches_across_an_edge_along_a_curvature_continuous_blend(angle):
    """Across an edge the body's pitch is ``phi F(u / L)`` of the distance ``u`` into the blend, ``F`` the integral of
    a curvature that ramps up over the first tenth (as ``3 y^2 - 2 y^3``), stays, and ramps down over the last; the
    blend's length ``L`` puts its ends where the arc of the fillet (or, at a convex edge, of the height) would touch
    the offsets: checked against that geometry integrated here by ``scipy.integrate.quad``; its pitch rate and pitch
    acceleration continuous across its ends; never nearer than the height to the faces."""
    from scipy.integrate import quad

    phi, h = math.radians(angle), 0.04
    ter = Terrain(((-2.0, 0.0), (0.5, 0.0), (0.5 + 3.0 * math.cos(phi), 3.0 * math.sin(phi))))
    r = 0.09 if angle > 0 else h
    path = ProfilePath(ter, 0.01, h, 100.0, fillet=0.09)
    (s0, s1), = path.edges()

    def curvature(x):  # (in units of its plateau)
        y = min(x, 1.0 - x) / 0.1
        return 1.0 if y >= 1.0 else 3 * y**2 - 2 * y**3

    total = quad(curvature, 0.0, 1.0, points=[0.1, 0.9], epsabs=1e-15)[0]
    smooth = lambda x: quad(curvature, 0.0, x, points=[p for p in (0.1, 0.9) if p < x], epsabs=1e-15)[0] / total  # noqa: E731
    along = quad(lambda x: math.cos(phi * smooth(x)), 0.0, 1.0, points=[0.1, 0.9], epsabs=1e-14)[0]
    across = quad(lambda x: math.sin(phi * smooth(x)), 0.0, 1.0, points=[0.1, 0.9], epsabs=1e-14)[0]
    # the blend's chord (along, across) x L joins the offsets' tangent points, each r tan(|phi| / 2) from their corner
    L = r * math.tan(abs(phi) / 2) * (1 + math.cos(phi)) / along
    assert s1 - s0 == pytest.approx(L, rel=1e-12)
    assert across * L == pytest.approx(r * math.tan(abs(phi) / 2) * math.sin(phi), rel=1e-12, abs=1e-15)
    u = np.linspace(s0, s1, 101)
    T = path.poses((u - path.start) / path.speed)
    pitch = np.arctan2(T[:, 2, 0], T[:, 0, 0])
    np.testing.assert_allclose(pitch, [phi * smooth(x) for x in (u - s0) / L], atol=1e-12)
    # pitch rate and acceleration in time (central differences) continuous across both ends: no step at the blend
    dt = 1e-3
    for end in (s0, s1):
        tc = (end - path.start) / path.speed + np.array([-2, -1, 0, 1, 2]) * dt
        Tt = path.poses(tc)
        p = np.unwrap(np.arctan2(Tt[:, 2, 0], Tt[:, 0, 0]))
        rate = np.diff(p) / dt  # (4,): two either side of the end (an arc's pitch rate steps by 0.11-0.25 rad/s here)
        assert abs(rate[1] - rate[2]) < 1e-4 and np.abs(np.diff(rate) / dt).max() < 0.1  # (rad/s, rad/s^2)
    d = ter.signed_distance(path.poses((np.linspace(s0 - 0.05, s1 + 0.05, 2001) - path.start) / path.speed)[:, :3, 3])
    assert d.min() >= h - 1e-12
    # its ends on the offsets, each r tan(|phi| / 2) from their corner (the offset lines' intersection, found here)
    d1, d2 = np.array([1.0, 0.0]), np.array([math.cos(phi), math.sin(phi)])
    a1, a2 = np.array([0.5, h]), np.array([0.5, 0.0]) + h * np.array([-math.sin(phi), math.cos(phi)])
    u1 = np.linalg.solve(np.column_stack([d1, -d2]), a2 - a1)[0]
    corner = a1 + u1 * d1
    ends = path.at(np.array([s0, s1]))[0]
    np.testing.assert_allclose(ends, [corner - r * math.tan(abs(phi) / 2) * d1, corner + r * math.tan(abs(phi) / 2) * d2],
                               atol=1e-12)
    # outside the arc's circle, and within 3.3 % of its radius of it (the module's figure)
    (p0,), (t0,) = path.at(np.array([s0]))
    centre = p0 + math.copysign(r, phi) * np.array([-t0[1], t0[0]])
    gap = np.linalg.norm(path.at(np.linspace(s0, s1, 401))[0] - centre, axis=1) / r - 1.0
    assert gap.min() >= -1e-9 and gap.max() <= 0.033


def test_the_body_pitches_across_a_corner_along_its_blend():
    t = Terrain.corner(0.5)
    h = 0.04
    path = ProfilePath(t, 0.01, h, 100.0, fillet=0.09)
    (s0, s1), = path.edges()
    s = np.linspace(0.0, s1 + 0.3, 400)
    T = path.poses((s - path.start) / path.speed)
    pitch = np.degrees(np.arctan2(T[:, 2, 0], T[:, 0, 0]))  # the body's x axis from the floor towards the wall
    assert np.all(np.diff(pitch) >= -1e-9) and pitch[0] == 0.0 and pitch[-1] == pytest.approx(90.0)
    inside = (s > s0 + 1e-9) & (s < s1 - 1e-9)
    assert np.all((pitch[inside] > 0) & (pitch[inside] < 90))
    d = t.signed_distance(T[:, :3, 3])
    assert d.min() >= h - 1e-12  # never nearer than its height to a face
    away = (s < s0 - 1e-9) | (s > s1 + 0.1)
    np.testing.assert_allclose(d[away], h, atol=1e-12)  # off the arc, at its height along the local normal
    np.testing.assert_allclose(np.einsum("ti,ti->t", T[away, :3, 2], t.normal_at(T[away, :3, 3])), 1.0, atol=1e-12)


# ---------------------------------------------------------------- walks, every tick checked
def _walk(model, terrain, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # (a joint-space swing is announced; tested in test_gait)
        traj = simulate(model, terrain=terrain, dt=0.02, **kwargs)
    check_kinematics(traj)
    check_contact_sets(traj)
    check_statics(traj)
    return traj


@pytest.mark.parametrize("slope", [90.0, 0.0], ids=["vertical-pole", "horizontal-branch"])
def test_a_pole_climb(slope):
    pole = Cylinder.pole(0.15, math.radians(slope))
    traj = _walk(MODEL, pole, cycles=2)
    d = traj.T_world_body[-1, :3, 3] - traj.T_world_body[0, :3, 3]
    np.testing.assert_allclose(d, 2 * 0.03 * pole.a, atol=1e-9)  # up the axis, a stride per cycle
    feet = traj.foot[traj.contact]
    radial = feet - (feet @ pole.a)[:, None] * pole.a
    np.testing.assert_allclose(traj.normal[traj.contact], radial / np.linalg.norm(radial, axis=1)[:, None], atol=1e-9)


def test_a_corner_climb_ends_with_every_foot_on_the_last_face():
    corner = Terrain.corner(0.6, math.radians(10))
    traj = _walk(MODEL, corner, gait="tetrapod")
    assert traj.surface_id[0].tolist() == [0] * 8 and traj.surface_id[-1].tolist() == [1] * 8
    assert set(traj.surface_id[traj.contact].tolist()) == {0, 1}  # feet on both faces at once on the way


def test_a_steep_corner_with_wider_joint_limits():
    # (the geometry of the crossing: walked at the gait's own timing, not slowed for the joints' rate limits)
    traj = _walk(WIDE, Terrain.corner(0.6, math.radians(45)), rate_limited=False)
    assert traj.surface_id[-1].tolist() == [1] * 8
    body_z = traj.T_world_body[-1, :3, 2]
    np.testing.assert_allclose(body_z, [-math.sin(math.radians(45)), 0, math.cos(math.radians(45))], atol=1e-9)


def test_a_transition_the_model_cannot_make_is_a_clear_error(tmp_path, capsys):
    # a design that cannot cross: its feet lift off only past 85 deg
    # (the schedule's gait fails at the wall, the planner finds no first transfer: the failure is found fast)
    why = "cannot be reached inside the joint limits.*cannot detach past the lift-off angle"
    with pytest.raises(GaitError, match=why):
        simulate(MODEL, terrain=Terrain.corner(0.6), dt=0.02, params=GaitParams(liftoff_beta=math.radians(85)))
    out = tmp_path / "run"
    assert main(["simulate", "--terrain", "corner", "--corner-distance", "0.6", "--liftoff-deg", "85", "--dt", "0.02",
                 "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("spidersym: error:") and "cannot detach past the lift-off angle" in err and not out.exists()
    assert err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.parametrize(
    "args, message",
    [
        (["--terrain", "corner", "--corner-distance", "0.1"], "behind or under the robot"),
        (["--terrain", "corner", "--corner-distance", "-1"], "ahead of the robot"),
        (["--terrain", "cylinder"], "needs --radius"),
        (["--terrain", "cylinder", "--radius", "0"], "radius must be > 0"),
        (["--terrain", "corner", "--slope-deg", "30"], "not both"),
        (["--radius", "0.1"], "apply with --terrain"),
        (["--terrain", "cylinder", "--radius", "0.15", "--turn-deg", "10"], "walks along it"),
    ],
)
def test_bad_terrain_options(args, message, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", *args, "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("spidersym: error:") and message in err and "Traceback" not in err
    assert not out.exists()


def test_terrain_outputs(tmp_path):
    out = tmp_path / "pole"
    assert main(["simulate", "--terrain", "cylinder", "--radius", "0.15", "--cycles", "1", "--dt", "0.02", "--out", str(out),
                 "--quiet"]) == 0
    data = np.load(out / "trajectory.npz")
    assert data["surface"].shape == data["contact"].shape and data["normal"].shape == data["foot"].shape
    s = json.loads((out / "summary.json").read_text())
    assert s["terrain"] == {"type": "Cylinder", "point": [0.0, 0.0, 0.0], "axis": pytest.approx([0.0, 0.0, 1.0], abs=1e-15),
                            "radius": 0.15}
    assert s["gait"] == "tetrapod" and s["slope_deg"] is None


def test_a_plane_from_a_terrain_file_walks_like_the_incline(tmp_path):
    f = tmp_path / "wall.json"
    f.write_text(json.dumps({"type": "plane", "slope_deg": 90}))
    a = simulate(MODEL, terrain=load_surface(f), cycles=1, dt=0.02)
    b = simulate(MODEL, slope=math.pi / 2, cycles=1, dt=0.02)
    np.testing.assert_array_equal(a.q, b.q)


def test_the_gait_params_corner_radius_is_validated():
    with pytest.raises(ValidationError, match="corner_radius must be > 0"):
        GaitParams(corner_radius=0.0)


def test_a_swing_whose_angle_must_move_both_ways_follows_a_law_in_each_part():
    """Over a 15 deg drop the rear legs' planned approach angle is out of reach twice in a swing: just after lift-off
    it must be lower, before landing higher. Each part follows its own time law (meeting at rest in the reached gap
    between them), so the joints do not step there (they did, tick by tick, at 139 ticks of this walk with one law
    for the whole swing). (Not audited here by check_kinematics: one foothold of this walk is the convex edge itself,
    the rule's projection of a point above it, where the faces' normals disagree.)"""
    drop = Terrain(((-2.0, 0.0), (0.3, 0.0), (2.2319, -0.5176)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # (its joint-space swings are announced)
        traj = simulate(MODEL, terrain=drop, dt=0.02)
    check_contact_sets(traj)
    assert traj.plan.schedule.name == "tetrapod" and traj.surface_id[-1].tolist() == [1] * 8
    assert not traj.angle_steps.any()
