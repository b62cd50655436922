"""One test per erratum of docs/errata.md: the corrected form holds, the printed one does not."""

import numpy as np
import sympy as sp

from spidersym import symbolic
from spidersym.dh import FREE_FLIGHT_TABLE
from spidersym.pose import zyz_to_matrix
from spidersym.symbolic import LENGTHS, THETA


def test_1_metatarsus_pitch(model, rng):
    q = rng.uniform(model.lower, model.upper, (20, 4))
    a = model.leg_fk(0, q)[:, :3, 0]
    pitch = np.arcsin(a[:, 2])
    wrap = lambda x: (x + np.pi) % (2 * np.pi) - np.pi  # noqa: E731
    corrected = q[:, 1] + q[:, 2] + q[:, 3]
    printed = q[:, 0] + q[:, 1] + q[:, 2]
    # asin folds the pitch into [-pi/2, pi/2]: compare sines, which the fold keeps
    np.testing.assert_allclose(np.sin(pitch), np.sin(wrap(corrected)), atol=1e-12)
    assert not np.allclose(np.sin(pitch), np.sin(printed), atol=1e-3)


def test_2_direct_kinematics_product():
    A = [symbolic.dh_matrix(r) for r in FREE_FLIGHT_TABLE]
    corrected = A[0] * A[1] * A[2] * A[3] * A[4]
    printed = A[0] * A[1] * A[2] * A[3] * A[3]
    subs = dict(zip(THETA[:5], [0.3, 0.2, 0.5, -1.0, 0.4])) | dict(zip(LENGTHS, [0.05, 0.06, 0.06, 0.05]))
    T = symbolic.leg_transform().evalf(subs=subs)
    assert max(abs(float(x)) for x in (corrected.evalf(subs=subs) - T)) < 1e-14
    assert max(abs(float(x)) for x in (printed.evalf(subs=subs) - T)) > 1e-3


def paper_zyz(phi, theta, psi):
    """The body rotation as printed in the paper (IV-B-2), entry by entry."""
    c, s = np.cos, np.sin
    return np.array(
        [
            [c(phi) * c(theta) * c(psi) - s(phi) * s(psi), c(phi) * c(theta) * s(psi) - s(phi) * c(psi), c(phi) * s(theta)],
            [s(phi) * c(theta) * c(psi) + c(phi) * s(psi), s(phi) * c(theta) * s(psi) - c(phi) * c(psi), s(psi) * s(theta)],
            [-s(theta) * c(psi), s(theta) * s(psi), c(theta)],
        ]
    )


def test_3_4_5_zyz_matrix_entries(rng):
    phi, theta, psi = sp.symbols("phi theta psi")
    Rz = lambda a: sp.Matrix([[sp.cos(a), -sp.sin(a), 0], [sp.sin(a), sp.cos(a), 0], [0, 0, 1]])  # noqa: E731
    Ry = lambda a: sp.Matrix([[sp.cos(a), 0, sp.sin(a)], [0, 1, 0], [-sp.sin(a), 0, sp.cos(a)]])  # noqa: E731
    true = sp.lambdify((phi, theta, psi), Rz(phi) * Ry(theta) * Rz(psi))
    wrong = set()
    for angles in rng.uniform(-3, 3, (10, 3)):
        R = np.array(true(*angles), dtype=float)
        np.testing.assert_allclose(zyz_to_matrix(*angles), R, atol=1e-15)
        diff = np.abs(paper_zyz(*angles) - R) > 1e-9
        wrong |= {(int(i) + 1, int(j) + 1) for i, j in np.argwhere(diff)}
    assert wrong == {(1, 2), (2, 2), (2, 3)}
    # the corrected entries
    a = rng.uniform(-3, 3, 3)
    cp, sp_, ct, st, cs, ss = np.cos(a[0]), np.sin(a[0]), np.cos(a[1]), np.sin(a[1]), np.cos(a[2]), np.sin(a[2])
    R = zyz_to_matrix(*a)
    assert np.isclose(R[0, 1], -cp * ct * ss - sp_ * cs)
    assert np.isclose(R[1, 1], -sp_ * ct * ss + cp * cs)
    assert np.isclose(R[1, 2], sp_ * st)


def test_6_theta2_formula(model, rng):
    lf, lt = model.len_f, model.len_t
    for q in rng.uniform(model.lower, model.upper, (20, 4)):
        q[0] = 0.0
        hip, _, ankle, _ = model.leg_points(0, q)
        t0 = model.mount_angles[0]
        d = ankle - hip
        p4 = np.array([np.cos(t0) * d[0] + np.sin(t0) * d[1], -np.sin(t0) * d[0] + np.cos(t0) * d[1], d[2]])
        c3, s3 = np.cos(q[2]), np.sin(q[2])
        if p4[0] <= 0:  # the paper's form assumes the ankle in front of the hip (facing branch)
            continue
        rho = np.hypot(p4[0], p4[1])
        den = p4 @ p4
        c2 = ((lf + lt * c3) * rho + lt * s3 * p4[2]) / den
        s2 = ((lf + lt * c3) * p4[2] - lt * s3 * rho) / den
        assert np.isclose(c2, np.cos(q[1]), atol=1e-12) and np.isclose(s2, np.sin(q[1]), atol=1e-12)
        printed_c2 = (lf + lt * c3) * np.sqrt(max(p4[0] ** 2 + p4[1] ** 2 + lt * s3 * p4[2], 0.0)) / den
        assert not np.isclose(printed_c2, np.cos(q[1]), atol=1e-6)
