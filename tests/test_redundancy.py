"""The held-pose QP in the stance legs' redundant DOF, its generated-C kernels, and the tracker."""

import numpy as np
import pytest
from conftest import TOL_C, requires_cc

from spidersym import Plane, SpiderModel, ValidationError
from spidersym.fast import NumpyKinematics, beta_room
from spidersym.optimize import BodyPoseTracker, QPWorkspace, Status, solve_body_pose
from spidersym.optimize.problem import BodyPoseProblem, engine
from spidersym.optimize.redundancy import reduced_qp, self_motion_tangents
from spidersym.pose import difference, make_transform, retract

MODEL = SpiderModel.default()


def stance(sigma):
    plane = Plane.incline(sigma)
    T = make_transform(plane.rotation, plane.n * MODEL.nominal_height)
    feet = np.array([(T @ MODEL.leg_fk(k, MODEL.nominal))[:3, 3] for k in range(8)])
    return plane, T, feet


def contact_q(legs, T, feet, beta, n):
    out = [MODEL.contact_ik(k, T, feet[i], float(b), n) for i, (k, b) in enumerate(zip(legs, beta))]
    return np.array([o.q for o in out])


@pytest.mark.parametrize("sigma", np.radians([0, 40, 90, 150]))
def test_tangent_is_the_derivative_of_the_contact_ik(sigma):
    plane, T0, feet = stance(sigma)
    T = retract(T0, [0.004, -0.003, 0.002, 0.01, -0.02, 0.03])
    legs = np.arange(8)
    beta = np.radians(np.linspace(26, 34, 8))
    q = contact_q(legs, T, feet, beta, plane.n)
    kin = NumpyKinematics(MODEL)
    beta_fk, tangent = self_motion_tangents(kin, legs, q, plane.n @ T[:3, :3])
    np.testing.assert_allclose(beta_fk, beta, atol=1e-12)
    h = 1e-6  # independent: central differences of the closed-form contact IK in beta
    fd = (contact_q(legs, T, feet, beta + h, plane.n) - contact_q(legs, T, feet, beta - h, plane.n)) / (2 * h)
    np.testing.assert_allclose(tangent, fd, atol=1e-6 * np.abs(fd).max())
    # foot fixed: the tangent is in the null space of the foot Jacobian
    J = np.array([MODEL.leg_jacobian(k, q[i]) for i, k in enumerate(legs)])
    assert np.abs(np.einsum("kij,kj->ki", J, tangent)).max() < 1e-12


def test_box_is_the_rows_intersection(rng):
    plane, T0, feet = stance(0.3)
    problem = BodyPoseProblem.create(MODEL, T0, {k: feet[k] for k in range(8)}, substrate=plane)
    for _ in range(20):
        q = rng.uniform(MODEL.lower - 0.05, MODEL.upper + 0.05, (8, 4))
        q[rng.random((8, 4)) < 0.2] = MODEL.lower[0]  # some joints on a limit
        tangent = rng.normal(size=(8, 4)) * rng.choice([1.0, 1e-14], size=(8, 4), p=[0.8, 0.2])
        beta = rng.uniform(np.radians(24), np.radians(36), 8)
        trust = 0.3
        margin = 1e-7
        room = beta_room(MODEL, q, tangent, margin, trust)
        p, c, lb, ub = reduced_qp(problem, beta, tangent, room)
        assert np.all(lb <= 0) and np.all(ub >= 0) and np.isfinite(lb).all() and np.isfinite(ub).all()
        # independent: sample deltas and test the constraint rows one by one
        for k in range(8):
            for d in np.linspace(lb[k] - 0.05, ub[k] + 0.05, 41):
                lo_w = min(np.radians(25) + 1e-12 - beta[k], 0.0)
                hi_w = max(np.radians(35) - 1e-12 - beta[k], 0.0)
                rows_ok = lo_w <= d <= hi_w
                for j in range(4):
                    lo = min(max(MODEL.lower[j] + margin - q[k, j], -trust), 0.0)
                    hi = max(min(MODEL.upper[j] - margin - q[k, j], trust), 0.0)
                    rows_ok &= bool(lo <= tangent[k, j] * d <= hi)
                inside = lb[k] <= d <= ub[k]
                if abs(d - lb[k]) > 1e-9 and abs(d - ub[k]) > 1e-9:  # (rounding at the bounds themselves)
                    assert rows_ok == inside, (k, d, lb[k], ub[k])


def random_case(rng):
    sigma = np.radians(rng.choice([0, 30, 45, 90, 135, 180]))
    plane, T0, feet = stance(sigma)
    legs = sorted(rng.choice(8, size=int(rng.integers(4, 9)), replace=False).tolist())
    xi = np.concatenate([rng.uniform(-0.02, 0.02, 3), rng.uniform(-np.radians(6), np.radians(6), 3)])
    return plane, {k: feet[k] for k in legs}, retract(T0, xi)


@pytest.mark.parametrize("case", range(16))
def test_reduced_qp_finds_the_full_qps_optimum(case):
    rng = np.random.default_rng(700 + case)
    plane, contacts, target = random_case(rng)
    fast = solve_body_pose(MODEL, target, contacts, substrate=plane, q0=MODEL.nominal_robot_q())
    full = solve_body_pose(MODEL, target, contacts, substrate=plane, q0=MODEL.nominal_robot_q(), reduced=False)
    assert fast.status is full.status
    np.testing.assert_allclose(fast.T_world_body, full.T_world_body, atol=1e-9)
    np.testing.assert_allclose(fast.q, full.q, atol=1e-6)
    stance_legs = list(fast.problem.stance)
    np.testing.assert_allclose(fast.approach[stance_legs], full.approach[stance_legs], atol=1e-6)
    if fast.status is Status.OPTIMAL:
        assert fast.residuals["foot"] < 1e-9 and fast.residuals["joint_limits"] == 0.0
        assert fast.residuals["approach_window"] == 0.0


def test_cases_with_active_limits_are_covered():
    active = 0
    for case in range(16):
        rng = np.random.default_rng(700 + case)
        plane, contacts, target = random_case(rng)
        r = solve_body_pose(MODEL, target, contacts, substrate=plane, q0=MODEL.nominal_robot_q())
        active += any("theta" in a for a in r.active) and r.status is Status.OPTIMAL
    assert active >= 3  # the comparison above is not only of unconstrained optima


def test_tracker_follows_a_moving_target_like_repeated_solves():
    plane, T0, feet = stance(np.radians(30))
    contacts = {k: feet[k] for k in (7, 5, 1, 3)}  # group A
    first = solve_body_pose(MODEL, T0, contacts, substrate=plane)
    tracker = BodyPoseTracker(MODEL, contacts, substrate=plane, q0=first.q, T0=first.T_world_body)
    q, T = first.q, first.T_world_body
    for i in range(1, 60):
        target = retract(T0, [0.0004 * i, 0.0001 * i, 0.0, 0.0, 0.0, 0.0005 * i])
        a = tracker.solve(target)
        b = solve_body_pose(MODEL, target, contacts, substrate=plane, q0=q, T0=T, reduced=False)
        assert a.status is Status.OPTIMAL and b.status is Status.OPTIMAL
        assert np.max(np.abs(difference(target, a.T_world_body))) == 0.0
        np.testing.assert_allclose(a.q[[7, 5, 1, 3]], b.q[[7, 5, 1, 3]], atol=1e-6)
        assert a.residuals["foot"] < 1e-9 and a.residuals["joint_limits"] == 0.0
        q, T = b.q, b.T_world_body
    assert tracker.counts["tracked"] >= 58


def test_tracker_falls_back_and_validates():
    plane, T0, feet = stance(0.0)
    contacts = {k: feet[k] for k in range(8)}
    tracker = BodyPoseTracker(MODEL, contacts, substrate=plane)
    r = tracker.solve(T0)  # no start: a full solve
    assert r.status is Status.OPTIMAL and tracker.counts["full"] == 1
    far = tracker.solve(retract(T0, [0.08, 0, 0, 0, 0, 0]))  # out of reach: the full solver's status
    assert far.status is Status.TARGET_UNREACHABLE
    with pytest.raises(ValidationError, match="target"):
        tracker.solve(np.full((4, 4), np.nan))
    with pytest.raises(ValidationError):
        BodyPoseTracker(MODEL, {0: feet[0]}, substrate=plane)  # fewer than 3 stance legs


@pytest.mark.parametrize("solver", ["osqp", "daqp", "quadprog"])
def test_workspace_and_other_backends_agree_on_the_held_qp(solver):
    import qpsolvers

    if solver not in qpsolvers.available_solvers:
        pytest.skip(f"{solver} is not installed")
    for seed in range(40):
        plane, contacts, target = random_case(np.random.default_rng(seed))
        q0 = MODEL.nominal_robot_q()
        a = solve_body_pose(MODEL, target, contacts, substrate=plane, q0=q0, workspace=QPWorkspace())
        if a.status is Status.OPTIMAL and any("theta" in x for x in a.active):
            break
    b = solve_body_pose(MODEL, target, contacts, substrate=plane, q0=q0, solver=solver)
    assert b.status is Status.OPTIMAL
    np.testing.assert_allclose(a.q, b.q, atol=1e-7)


@requires_cc
@pytest.mark.parametrize("sigma", np.radians([0, 60, 120]))
def test_stance_kernels_match_numpy(sigma, rng):
    plane, T0, feet = stance(sigma)
    ck, nk = engine(MODEL), NumpyKinematics(MODEL)
    if ck.backend != "c":
        pytest.skip("no C compiler")
    for _ in range(10):
        T = retract(T0, np.concatenate([rng.uniform(-0.01, 0.01, 3), rng.uniform(-0.05, 0.05, 3)]))
        legs = rng.choice(8, size=8, replace=False)
        beta = rng.uniform(np.radians(20), np.radians(40), 8)
        ref = MODEL.nominal_robot_q()[legs] + rng.normal(size=(8, 4)) * 0.1
        a = ck.stance_legs(legs, T, feet[legs], beta, plane.n, ref, 0.3, 1e-7, 0.3)
        b = nk.stance_legs(legs, T, feet[legs], beta, plane.n, ref, 0.3, 1e-7, 0.3)
        np.testing.assert_array_equal(a.ok, b.ok)
        for x, y in zip(a, b):
            np.testing.assert_allclose(np.asarray(x, float), np.asarray(y, float), atol=TOL_C * 1e3, rtol=TOL_C)
        p_body = rng.uniform(-0.2, 0.2, (50, 3))
        n_body = plane.n @ T[:3, :3]
        phi_c, ok_c = ck.pitch(int(legs[0]), p_body, beta[0], n_body)
        phi_n, ok_n = nk.pitch(int(legs[0]), p_body, beta[0], n_body)
        np.testing.assert_array_equal(ok_c, ok_n)
        np.testing.assert_allclose(phi_c[ok_c], phi_n[ok_n], atol=TOL_C)


def test_zero_approach_weight_keeps_the_start():
    """Without the approach objective only the step regularisation is left: the held QP stays put."""
    from spidersym.optimize import Weights

    plane, T0, feet = stance(np.radians(30))
    contacts = {k: feet[k] for k in range(8)}
    first = solve_body_pose(MODEL, T0, contacts, substrate=plane, beta_opt=np.radians(27))
    np.testing.assert_allclose(first.approach, np.radians(27), atol=1e-6)
    target = retract(T0, [0.002, 0.0, 0.0, 0.0, 0.0, 0.01])
    warm = {"q0": first.q, "T0": first.T_world_body}
    r = solve_body_pose(MODEL, target, contacts, substrate=plane, weights=Weights(approach=0.0), **warm)
    assert r.status is Status.OPTIMAL and r.iterations == 1
    assert r.residuals["foot"] < 1e-9 and r.residuals["joint_limits"] == 0.0
    np.testing.assert_allclose(r.approach, first.approach, atol=1e-9)  # the start's, not pulled to 30 deg
    pulled = solve_body_pose(MODEL, target, contacts, substrate=plane, **warm)
    np.testing.assert_allclose(pulled.approach, np.radians(30), atol=1e-6)
