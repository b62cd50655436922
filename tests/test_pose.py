import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spidersym import ValidationError
from spidersym.pose import (
    as_transform,
    difference,
    invert,
    matrix_to_zyz,
    pose_to_transform,
    retract,
    rot_y,
    rot_z,
    so3_exp,
    so3_log,
    transform_to_pose,
    zyz_to_matrix,
)
from spidersym.surfaces import Plane, plane_rotation

angles = st.floats(-np.pi, np.pi)


@settings(max_examples=200, deadline=None)
@given(phi=angles, theta=st.floats(1e-6, np.pi - 1e-6), psi=angles)
def test_zyz_round_trip(phi, theta, psi):
    R = zyz_to_matrix(phi, theta, psi)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)
    back = matrix_to_zyz(R)
    np.testing.assert_allclose(zyz_to_matrix(*back), R, atol=1e-12)
    assert 0 <= back[1] <= np.pi


def test_level_body_theta_zero():
    # ZYZ is singular at theta_B = 0: the conversion puts the whole yaw in phi_B
    R = zyz_to_matrix(0.4, 0.0, 0.3)
    np.testing.assert_allclose(matrix_to_zyz(R), [0.7, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(matrix_to_zyz(zyz_to_matrix(0.4, np.pi, 0.3)), [0.1, np.pi, 0.0], atol=1e-12)
    pose = np.array([0.1, -0.2, 0.05, 0.7, 0.0, 0.0])
    np.testing.assert_allclose(transform_to_pose(pose_to_transform(pose)), pose, atol=1e-15)
    np.testing.assert_allclose(pose_to_transform(pose)[:3, :3], rot_z(0.7), atol=1e-15)


def test_as_transform_accepts_both():
    T = pose_to_transform([1, 2, 3, 0.1, 0.2, 0.3])
    np.testing.assert_array_equal(as_transform(T), T)
    np.testing.assert_array_equal(as_transform([1, 2, 3, 0.1, 0.2, 0.3]), T)
    np.testing.assert_allclose(invert(T) @ T, np.eye(4), atol=1e-15)
    for bad, msg in [
        (np.zeros(5), "6-vector"),
        (np.diag([2.0, 1.0, 1.0, 1.0]), "rotation matrix"),
        (np.eye(4) * 2, "last row"),
        (np.vstack([np.eye(4)[:3], [0, 0, 1, 1]]), "last row"),
        ([0, 0, np.nan, 0, 0, 0], "finite"),
    ]:
        with pytest.raises(ValidationError, match=msg):
            as_transform(bad)


@settings(max_examples=200, deadline=None)
@given(w=st.lists(st.floats(-3.1, 3.1), min_size=3, max_size=3))
def test_so3_exp_log(w):
    w = np.array(w)
    if np.linalg.norm(w) >= np.pi - 1e-3:
        return
    np.testing.assert_allclose(so3_log(so3_exp(w)), w, atol=1e-9)


def test_so3_log_near_pi():
    R = rot_y(np.pi)
    w = so3_log(R)
    np.testing.assert_allclose(so3_exp(w), R, atol=1e-12)
    assert np.linalg.norm(w) == pytest.approx(np.pi)


def test_retract_difference():
    T = pose_to_transform([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    xi = np.array([0.01, -0.02, 0.03, 0.1, -0.2, 0.05])
    np.testing.assert_allclose(difference(retract(T, xi), T), xi, atol=1e-12)


def test_incline_planes():
    for sigma in np.radians([0, 30, 45, 90, 135, 180]):
        p = Plane.incline(sigma)
        np.testing.assert_allclose(p.n, [-np.sin(sigma), 0, np.cos(sigma)], atol=1e-15)
        np.testing.assert_allclose(p.uphill, [np.cos(sigma), 0, np.sin(sigma)], atol=1e-15)
        np.testing.assert_allclose(p.rotation, rot_y(-sigma), atol=1e-15)
    with pytest.raises(ValidationError, match=r"slope sigma must be in \[0, pi\]"):
        Plane.incline(3.5)
    with pytest.raises(ValidationError, match="normal must be a unit vector"):
        Plane((0, 0, 0), (0, 0, 2))
    R = plane_rotation((0.0, 1.0, 0.0))  # parallel to y_W: fallback x axis
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-15)
    np.testing.assert_allclose(R[:, 2], [0, 1, 0])
    assert np.linalg.det(R) == pytest.approx(1.0)


def test_plane_distance_and_projection():
    p = Plane.incline(np.radians(30))
    x = np.array([[0.3, 0.1, 0.5], [0.0, 0.0, 1.0]])
    proj = p.project(x)
    np.testing.assert_allclose(p.signed_distance(proj), 0.0, atol=1e-15)
    np.testing.assert_allclose(p.signed_distance(x), x @ p.n)
