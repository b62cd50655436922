"""Contact kinematics: contact IK on random poses and slopes, its inverse, robot IK."""

import numpy as np
import pytest
from conftest import TOL_IK

from spidersym import ContactError, JointLimitError, UnreachableError, ValidationError
from spidersym.kinematics import Branch, body_from_contacts, contact_frame
from spidersym.pose import make_transform, rot_y, so3_exp
from spidersym.surfaces import Plane


def stance_pose(model, sigma, rng=None, shift=0.0, tilt=0.0):
    """Body parallel to the incline of slope sigma at the nominal height, optionally perturbed;
    returns (T_world_body, feet (8, 3) on the plane, the plane)."""
    plane = Plane.incline(sigma)
    R = rot_y(-sigma)
    height = -model.leg_fk(0, model.nominal)[2, 3]
    T0 = make_transform(R, plane.n * height)
    feet = np.array([(T0 @ model.leg_fk(k, model.nominal))[:3, 3] for k in range(8)])
    if rng is None:
        return T0, feet, plane
    T = make_transform(so3_exp(rng.normal(size=3) * tilt) @ R, T0[:3, 3] + rng.normal(size=3) * shift)
    return T, feet, plane


@pytest.mark.parametrize("sigma_deg", [0, 30, 45, 90, 135, 180])
def test_contact_ik_on_slopes(model, leg, rng, sigma_deg):
    for _ in range(10):
        T, feet, plane = stance_pose(model, np.radians(sigma_deg), rng, shift=0.005, tilt=np.radians(2))
        beta = rng.uniform(np.radians(25), np.radians(35))
        sol = model.contact_ik(leg, T, feet[leg], beta, plane.n)
        T_foot = T @ model.leg_fk(leg, sol.q)
        np.testing.assert_allclose(T_foot[:3, 3], feet[leg], atol=TOL_IK)
        assert model.approach_angle(leg, sol.q, T, plane.n) == pytest.approx(beta, abs=TOL_IK)
        # the spherical angles turn frame 4 onto the contact frame
        T7 = contact_frame(feet[leg], plane.n)
        R47 = T_foot[:3, :3].T @ T7[:3, :3]
        from spidersym.pose import zyz_to_matrix

        np.testing.assert_allclose(zyz_to_matrix(*sol.spherical), R47, atol=1e-10)
        # direct contact kinematics inverts it
        np.testing.assert_allclose(model.contact_fk(leg, sol.q, sol.spherical, T7), T, atol=1e-10)


def test_contact_ik_random_poses_and_normals(model, rng):
    done = 0
    for _ in range(400):
        leg = int(rng.integers(8))
        T = make_transform(so3_exp(rng.normal(size=3)), rng.normal(size=3))
        q = rng.uniform(model.lower, model.upper)
        foot = (T @ model.leg_fk(leg, q))[:3, 3]
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        beta = rng.uniform(-1.0, 1.0)
        for branch in Branch:
            try:
                sol = model.contact_ik(leg, T, foot, beta, n, branch=branch)
            except UnreachableError:
                continue
            Tf = T @ model.leg_fk(leg, sol.q)
            np.testing.assert_allclose(Tf[:3, 3], foot, atol=TOL_IK)
            assert np.arcsin(-Tf[:3, 0] @ n) == pytest.approx(beta, abs=TOL_IK)
            np.testing.assert_allclose(model.contact_fk(leg, sol.q, sol.spherical, contact_frame(foot, n)), T, atol=1e-9)
            done += 1
    assert done > 300


def test_body_from_contacts_consistency(model, rng):
    T, feet, plane = stance_pose(model, np.radians(60), rng, shift=0.005, tilt=0.03)
    stance = {}
    for leg in ("R1", "R3", "L2", "L4"):
        k = model.leg_index(leg)
        sol = model.contact_ik(leg, T, feet[k], np.radians(30), plane.n)
        stance[leg] = (sol.q, sol.spherical, contact_frame(feet[k], plane.n))
    est = body_from_contacts(model, stance)
    assert est.consistent and est.position_spread < 1e-10 and set(est.per_leg) == {"R1", "R3", "L2", "L4"}
    np.testing.assert_allclose(est.T_world_body, T, atol=1e-10)
    q, sph, T7 = stance["L2"]
    stance["L2"] = (q + np.array([0, 0.01, 0, 0]), sph, T7)
    est = body_from_contacts(model, stance)
    assert not est.consistent and est.position_spread > 1e-4
    with pytest.raises(ContactError, match="disagree on the body pose"):
        body_from_contacts(model, stance, raise_on_mismatch=True)


def test_robot_ik_nominal_stance(model):
    T, feet, plane = stance_pose(model, np.radians(90))
    contacts = {model.leg_names[k]: feet[k] for k in range(8)}
    Q = model.robot_ik(T, contacts, beta=np.radians(30), normal=plane.n)
    assert Q.shape == (8, 4)
    np.testing.assert_allclose(Q, model.nominal_robot_q(), atol=1e-12)


def test_robot_ik_subset_and_swing(model):
    T, feet, plane = stance_pose(model, 0.0)
    swing = np.radians([0, 60, -100, 0])
    Q = model.robot_ik(T, {"R1": feet[7], "L2": feet[1]}, swing_q=swing)
    np.testing.assert_allclose(Q[[0, 2, 3, 4, 5, 6]], np.tile(swing, (6, 1)))
    np.testing.assert_allclose((T @ model.leg_fk(7, Q[7]))[:3, 3], feet[7], atol=TOL_IK)


def test_robot_ik_reports_each_failing_leg(model):
    T, feet, plane = stance_pose(model, 0.0)
    far = feet.copy()
    far[0] += (0.3, 0, 0)
    far[3] += (0, 0.3, 0)
    with pytest.raises(UnreachableError, match=r"2 leg\(s\) \[L1, L4\].*leg L1:.*leg L4:"):
        model.robot_ik(T, {k: far[k] for k in range(8)})
    # reachable but outside the limits: the metatarsus pointing 30 deg away from the floor needs theta4 = 87 deg
    beta = np.radians(-30.0)
    with pytest.raises(JointLimitError, match=r"leg R2: .* none inside the joint limits"):
        model.robot_ik(T, {"R2": feet[6]}, beta=beta)
    Q = model.robot_ik(T, {"R2": feet[6]}, beta=beta, check_limits=False)
    np.testing.assert_allclose((T @ model.leg_fk(6, Q[6]))[:3, 3], feet[6], atol=TOL_IK)
    assert not model.within_limits(Q[6])


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"normal": (0, 0, 0)}, "normal must be a unit vector"),
        ({"normal": (0, 0, 1.5)}, "norm 1.5"),
        ({"beta": np.nan}, "beta must be finite"),
        ({"p_world": (0.1, 0.0)}, r"p_world must have shape \(3,\)"),
        ({"T_world_body": np.eye(3)}, "6-vector .* or a 4x4 transform"),
        ({"T_world_body": np.diag([1.0, 2.0, 1.0, 1.0])}, "rotation matrix"),
        ({"branch": 0}, "branch must be a spidersym.kinematics.Branch"),
    ],
)
def test_contact_bad_input(model, kwargs, message):
    T, feet, plane = stance_pose(model, 0.0)
    args = {"T_world_body": T, "p_world": feet[0], "beta": 0.5, "normal": plane.n} | kwargs
    with pytest.raises(ValidationError, match=message):
        model.contact_ik(0, args.pop("T_world_body"), args.pop("p_world"), args.pop("beta"), args.pop("normal"), **args)


def test_contact_unknown_leg(model):
    T, feet, _ = stance_pose(model, 0.0)
    with pytest.raises(ValidationError, match="unknown leg 'X1'"):
        model.contact_ik("X1", T, feet[0], 0.5)
