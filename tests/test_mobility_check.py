import numpy as np

from spidersym.mobility_check import constraint_jacobian, model_check, numeric_mobility


def test_generic_poses_match_kutzbach(model):
    report = model_check(model, seed=3)
    assert [c.g for c in report.generic] == list(range(1, 9))
    for c in report.generic:
        assert c.kutzbach == 6 + c.g
        assert c.agree, c


def test_singular_configurations_are_found(model):
    report = model_check(model, seed=1)
    by = {(c.g, c.description): c for c in report.singular}
    # eight fully stretched legs: 8 one-dimensional defects against the body's 6 DOF -> +2
    assert by[(8, "every stance leg fully stretched")].numeric == 16
    assert by[(4, "one stance leg fully stretched (theta3 = theta4 = 0)")].agree
    assert any(not c.agree for c in report.singular)


def test_constraint_jacobian_against_finite_differences(model, rng):
    from spidersym.pose import make_transform, so3_exp, so3_log, zyz_to_matrix

    T = make_transform(so3_exp(rng.normal(size=3) * 0.3), rng.normal(size=3) * 0.02)
    q = rng.uniform(model.lower, model.upper, (1, 4))
    sph = rng.uniform([-3, 0.3, -3], [3, 2.8, 3], (1, 3))
    J = constraint_jacobian(model, T, [2], q, sph)

    def frame7(x):
        Tb = make_transform(so3_exp(x[3:6]) @ T[:3, :3], T[:3, 3] + x[:3])
        T4 = Tb @ model.leg_fk(2, q[0] + x[6:10])  # (the forward kinematics: another path than the kernel's)
        return T4[:3, 3], T4[:3, :3] @ zyz_to_matrix(*(sph[0] + x[10:13]))

    h = 1e-6
    p0, R0 = frame7(np.zeros(13))
    for k in range(13):
        dx = np.zeros(13)
        dx[k] = h
        p1, R1 = frame7(dx)
        fd = np.concatenate([(p1 - p0) / h, so3_log(R1 @ R0.T) / h])
        np.testing.assert_allclose(J[:, k], fd, atol=1e-5)
    assert numeric_mobility(J) == 7
