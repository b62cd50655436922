"""Forward kinematics against an independent plain-NumPy DH product."""

import numpy as np
import pytest
from conftest import TOL_FD, TOL_FK, random_q


def dh(theta, d, a, alpha):
    """Standard DH A = Rz(theta) Tz(d) Tx(a) Rx(alpha), written out independently."""
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d], [0, 0, 0, 1]])


def reference_fk(model, leg, q):
    rows = [
        (model.mount_angles[leg], 0, model.len_hip, 0),
        (q[0], 0, 0, np.pi / 2),
        (q[1], 0, model.len_f, 0),
        (q[2], 0, model.len_t, 0),
        (q[3], 0, model.len_m, 0),
    ]
    T = np.eye(4)
    frames = []
    for row in rows:
        T = T @ dh(*row)
        frames.append(T)
    return T, frames


def test_leg_fk_matches_dh_product(model, leg, rng):
    qs = np.vstack([random_q(model, rng, 200), rng.uniform(-np.pi, np.pi, (200, 4))])
    batch = model.leg_fk(leg, qs)
    assert batch.shape == (400, 4, 4)
    for q, T in zip(qs, batch):
        ref, _ = reference_fk(model, leg, q)
        np.testing.assert_allclose(T, ref, atol=TOL_FK, rtol=0)
        np.testing.assert_allclose(model.leg_fk(leg, q), T, atol=0, rtol=0)


def test_rotation_is_proper(model, leg, rng):
    R = model.leg_fk(leg, random_q(model, rng, 500))[:, :3, :3]
    np.testing.assert_allclose(R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-14)


def test_broadcasting_shapes(model, rng):
    q = random_q(model, rng, 12).reshape(3, 4, 4)
    T = model.leg_fk(2, q)
    assert T.shape == (3, 4, 4, 4)
    np.testing.assert_allclose(T[1, 2], model.leg_fk(2, q[1, 2]), atol=0)
    Q = random_q(model, rng, 8)
    feet = model.robot_fk(Q)
    assert feet.shape == (8, 4, 4)
    for k in range(8):
        np.testing.assert_allclose(feet[k], model.leg_fk(k, Q[k]), atol=0)
    assert model.robot_fk(np.stack([Q, Q])).shape == (2, 8, 4, 4)


def test_leg_points_are_the_dh_origins(model, leg, rng):
    q = random_q(model, rng, 1)[0]
    _, frames = reference_fk(model, leg, q)
    pts = model.leg_points(leg, q)
    np.testing.assert_allclose(pts, [frames[i][:3, 3] for i in (0, 2, 3, 4)], atol=TOL_FK)
    # segment lengths are the model's
    np.testing.assert_allclose(np.linalg.norm(np.diff(pts, axis=0), axis=1), [model.len_f, model.len_t, model.len_m])


def test_approach_vector_and_pitch(model, leg, rng):
    # x4 = cos(phi) x1 + sin(phi) z_B with phi = theta2 + theta3 + theta4 (CONVENTIONS)
    q = random_q(model, rng, 50)
    a = model.leg_fk(leg, q)[:, :3, 0]
    phi = q[:, 1:].sum(axis=1)
    yaw = model.mount_angles[leg] + q[:, 0]
    expected = np.stack([np.cos(phi) * np.cos(yaw), np.cos(phi) * np.sin(yaw), np.sin(phi)], axis=1)
    np.testing.assert_allclose(a, expected, atol=TOL_FK)


@pytest.mark.parametrize("which", ["position", "approach"])
def test_jacobian_matches_finite_differences(model, leg, rng, which):
    h = 1e-6
    for q in random_q(model, rng, 20):
        J = model.leg_jacobian(leg, q) if which == "position" else model.approach_jacobian(leg, q)
        col = 3 if which == "position" else 0
        fd = np.empty((3, 4))
        for j in range(4):
            dq = np.zeros(4)
            dq[j] = h
            fd[:, j] = (model.leg_fk(leg, q + dq)[:3, col] - model.leg_fk(leg, q - dq)[:3, col]) / (2 * h)
        np.testing.assert_allclose(J, fd, atol=TOL_FD * max(1.0, np.abs(fd).max()))
