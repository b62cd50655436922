"""Free-flight IK: round trips, branch order, boundary cases and errors."""

import numpy as np
import pytest
from conftest import TOL_IK, random_q
from hypothesis import given, settings
from hypothesis import strategies as st

from spidersym import SpiderModel, UnreachableError, ValidationError
from spidersym.kinematics import Branch

MODEL = SpiderModel.default()


def facing_pitch(model, leg, p, a):
    """Pitch of approach vector a in the leg plane facing p (independent of the IK code)."""
    t0 = model.mount_angles[leg]
    p0 = np.array([np.cos(t0) * p[..., 0] + np.sin(t0) * p[..., 1] - model.len_hip, -np.sin(t0) * p[..., 0] + np.cos(t0) * p[..., 1]])
    yaw = t0 + np.arctan2(p0[1], p0[0])
    radial = np.cos(yaw) * a[..., 0] + np.sin(yaw) * a[..., 1]
    return np.arctan2(a[..., 2], radial)


def angdiff(a, b):
    return np.abs((a - b + np.pi) % (2 * np.pi) - np.pi)


def test_round_trip_thousands_of_targets(model, leg, rng):
    q_gen = np.vstack([random_q(model, rng, 2000), rng.uniform(-np.pi, np.pi, (1000, 4))])
    T = model.leg_fk(leg, q_gen)
    p, a = T[:, :3, 3], T[:, :3, 0]
    phi = facing_pitch(model, leg, p, a)
    q, valid = model.leg_ik_branches(leg, p, phi)
    assert q.shape == (3000, 4, 4) and valid.all()
    T_back = model.leg_fk(leg, q.reshape(-1, 4)).reshape(3000, 4, 4, 4)
    np.testing.assert_allclose(T_back[..., :3, 3], np.broadcast_to(p[:, None], (3000, 4, 3)), atol=TOL_IK, rtol=0)
    np.testing.assert_allclose(T_back[..., :3, 0], np.broadcast_to(a[:, None], (3000, 4, 3)), atol=TOL_IK, rtol=0)
    assert np.all((q > -np.pi) & (q <= np.pi))
    # the generating joints are among the solutions (mod 2 pi), away from the knee singularity
    regular = np.abs(np.sin(q_gen[:, 2])) > 1e-4
    found = np.any(np.all(angdiff(q, q_gen[:, None, :]) < 1e-7, axis=-1), axis=-1)
    assert found[regular].all()


def test_nominal_posture_is_branch_zero(model, leg):
    T = model.leg_fk(leg, model.nominal)
    sols = model.leg_ik(leg, T[:3, 3], np.radians(-30))
    assert sols.shape == (4, 4)
    np.testing.assert_allclose(sols[Branch.FACING_KNEE_UP.index], model.nominal, atol=1e-12)
    # knee up: the knee is above the hip-ankle line for every "up" branch, below for "down"
    for j, sol in enumerate(sols):
        hip, knee, ankle, _ = model.leg_points(leg, sol)
        t = np.dot(knee - hip, ankle - hip) / np.dot(ankle - hip, ankle - hip)
        above = knee[2] > hip[2] + t * (ankle[2] - hip[2])
        assert above == (j in (0, 2))


def test_within_limits_filter(model):
    T = model.leg_fk(0, model.nominal)
    sols = model.leg_ik(0, T[:3, 3], np.radians(-30), within_limits=True)
    assert len(sols) >= 1 and model.within_limits(sols).all()
    np.testing.assert_allclose(sols[0], model.nominal, atol=1e-12)


def test_folded_branch_keeps_the_approach_vector(model):
    T = model.leg_fk(3, model.nominal)
    sols = model.leg_ik(3, T[:3, 3], np.radians(-30))
    for s in sols[2:]:
        np.testing.assert_allclose(s[0], np.pi)
        np.testing.assert_allclose(model.leg_fk(3, s)[:3, 0], T[:3, 0], atol=TOL_IK)


def test_beta_target_on_level_floor(model, leg):
    T = model.leg_fk(leg, model.nominal)
    by_beta = model.leg_ik(leg, T[:3, 3], beta=np.radians(30))
    by_phi = model.leg_ik(leg, T[:3, 3], np.radians(-30))
    np.testing.assert_allclose(by_beta, by_phi, atol=1e-12)


def test_beta_target_with_tilted_normal(model, rng):
    for _ in range(50):
        n = rng.normal(size=3)
        n[2] = abs(n[2]) + 1.0
        n /= np.linalg.norm(n)
        beta = rng.uniform(np.radians(10), np.radians(60))
        T = model.leg_fk(1, model.nominal)
        try:
            sols = model.leg_ik(1, T[:3, 3], beta=beta, normal_body=n)
        except UnreachableError:
            continue
        for s in sols:
            a = model.leg_fk(1, s)[:3, 0]
            assert np.arcsin(-a @ n) == pytest.approx(beta, abs=TOL_IK)


def test_stretched_knee_gives_one_solution_per_side(model, leg):
    q = np.array([0.1, 0.3, 0.0, -0.2])
    T = model.leg_fk(leg, q)
    phi = facing_pitch(model, leg, T[:3, 3], T[:3, 0])
    sols = model.leg_ik(leg, T[:3, 3], phi)
    assert sols.shape == (2, 4) and np.isfinite(sols).all()
    for s in sols:
        np.testing.assert_allclose(model.leg_fk(leg, s)[:3, 3], T[:3, 3], atol=TOL_IK)
    np.testing.assert_allclose(sols[0], q, atol=1e-7)


def test_folded_knee(model):
    q = np.array([0.0, 0.4, np.pi, 0.3])  # tibia folded back onto the femur (geometry only)
    T = model.leg_fk(0, q)
    phi = facing_pitch(model, 0, T[:3, 3], T[:3, 0])
    sols = model.leg_ik(0, T[:3, 3], phi)
    assert sols.shape == (2, 4) and np.isfinite(sols).all()
    for s in sols:
        np.testing.assert_allclose(model.leg_fk(0, s)[:3, 0], T[:3, 0], atol=TOL_IK)
        np.testing.assert_allclose(model.leg_fk(0, s)[:3, 3], T[:3, 3], atol=TOL_IK)


def test_rounding_just_outside_the_annulus_is_accepted(model):
    # ankle exactly at full stretch, pushed out by a relative 1e-14
    hip = model.leg_points(0, model.nominal)[0]
    u = np.array([np.cos(model.mount_angles[0]), np.sin(model.mount_angles[0]), 0.0])
    p = hip + u * (model.len_f + model.len_t) * (1 + 1e-14) + u * model.len_m
    sols = model.leg_ik(0, p, 0.0)
    assert np.isfinite(sols).all()
    np.testing.assert_allclose(model.leg_fk(0, sols[0])[:3, 3], p, atol=1e-12)


def test_unreachable_reports_the_distance(model):
    hip = model.leg_points(2, model.nominal)[0]
    u = np.array([np.cos(model.mount_angles[2]), np.sin(model.mount_angles[2]), 0.0])
    p = hip + u * (0.12 + 0.05 + 0.03)  # ankle 0.15 m out; annulus ends at 0.12 m
    with pytest.raises(UnreachableError, match=r"leg L3: .*0\.03 m outside the reachable annulus \[0, 0\.12\] m") as info:
        model.leg_ik(2, p, 0.0)
    assert info.value.distance == pytest.approx(0.03, abs=1e-12)
    assert info.value.leg == "L3"
    q, valid = model.leg_ik_branches(2, p, 0.0)
    assert not valid.any() and np.isfinite(q).all()
    # the nearest stretched configuration points at the target
    np.testing.assert_allclose(model.leg_points(2, q[0])[2] - hip, u * 0.12, atol=1e-12)


def test_unreachable_inside_the_annulus():
    model = SpiderModel(len_f=0.08, len_t=0.04, nominal_q=(0, 0.5, -1.0, 0.2))
    hip = model.leg_points(0, model.nominal)[0]
    with pytest.raises(UnreachableError, match="outside the reachable annulus \\[0.04, 0.12\\]") as info:
        model.leg_ik(0, hip + (0.0, 0.0, -0.05 - 0.01), -np.pi / 2)  # ankle 0.01 m from the hip
    assert info.value.distance == pytest.approx(0.03)


def test_target_on_the_yaw_axis(model, leg):
    hip = model.leg_points(leg, model.nominal)[0]
    p = hip + np.array([0.0, 0.0, -0.09])
    sols = model.leg_ik(leg, p, -1.2)
    assert sols[0, 0] == 0.0 and sols[-1, 0] == pytest.approx(np.pi)
    for s in sols:
        np.testing.assert_allclose(model.leg_fk(leg, s)[:3, 3], p, atol=TOL_IK)
    # phi is measured in the mount direction's leg plane
    a = model.leg_fk(leg, sols[0])[:3, 0]
    t0 = model.mount_angles[leg]
    assert np.arctan2(a[2], a[0] * np.cos(t0) + a[1] * np.sin(t0)) == pytest.approx(-1.2)


@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        ({"p_body": [0.1, 0.0], "phi": 0.0}, ValidationError, r"p_body must have shape \(3,\)"),
        ({"p_body": [0.1, np.nan, 0.0], "phi": 0.0}, ValidationError, "p_body must be finite"),
        ({"p_body": [0.1, 0.0, 0.0], "phi": np.inf}, ValidationError, "phi must be finite"),
        ({"p_body": [0.1, 0.0, 0.0]}, ValidationError, "exactly one of phi"),
        ({"p_body": [0.1, 0.0, 0.0], "phi": 0.0, "beta": 0.1}, ValidationError, "exactly one of phi"),
        ({"p_body": [0.15, 0.06, -0.04], "beta": 0.5, "normal_body": [0, 0, 0]}, ValidationError, "normal_body must be a unit vector"),
        ({"p_body": [0.15, 0.06, -0.04], "beta": 0.5, "normal_body": [0, 0, 2]}, ValidationError, "norm 2"),
        ({"p_body": [0.15, 0.06, -0.04], "beta": 1.2, "normal_body": [0.0, 1.0, 0.0]}, UnreachableError, "approach angle"),
    ],
)
def test_bad_input(model, kwargs, error, message):
    with pytest.raises(error, match=message):
        model.leg_ik("L1", **kwargs)


def test_unknown_leg(model):
    with pytest.raises(ValueError, match="unknown leg 'L9'"):
        model.leg_ik("L9", [0.1, 0, 0], 0.0)


@settings(max_examples=300, deadline=None)
@given(
    leg=st.integers(0, 7),
    q=st.tuples(*(st.floats(lo, hi) for lo, hi in MODEL.joint_limits)),
)
def test_property_round_trip(leg, q):
    q = np.array(q)
    T = MODEL.leg_fk(leg, q)
    phi = facing_pitch(MODEL, leg, T[:3, 3], T[:3, 0])
    sols = MODEL.leg_ik(leg, T[:3, 3], phi)
    assert 1 <= len(sols) <= 4
    back = MODEL.leg_fk(leg, sols)
    np.testing.assert_allclose(back[:, :3, 3], np.broadcast_to(T[:3, 3], (len(sols), 3)), atol=TOL_IK)
    np.testing.assert_allclose(back[:, :3, 0], np.broadcast_to(T[:3, 0], (len(sols), 3)), atol=TOL_IK)
