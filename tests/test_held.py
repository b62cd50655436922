"""The held QP (the body at its target): its tangents, its box, its closed form, and the tracker built on it."""

import numpy as np
import pytest
import qpsolvers

from spidersym import Plane, SpiderModel, ValidationError
from spidersym.backends import NumpyBackend, beta_room
from spidersym.kinematics import nominal_stance
from spidersym.optimize import BodyPoseProblem, BodyPoseTracker, HeldQP, Status, solve_body_pose, solve_held_qp
from spidersym.optimize.held import held_state
from spidersym.optimize.qp import build_held_qp
from spidersym.optimize.terms import ApproachAngle, Objective, Term, default_terms
from spidersym.pose import difference, retract

MODEL = SpiderModel.default()


def stance(sigma):
    plane = Plane.incline(sigma)
    T, feet = nominal_stance(MODEL, plane)
    return plane, T, feet


def contact_q(legs, T, feet, beta, n):
    return np.array([MODEL.contact_ik(k, T, feet[i], float(b), n, within_limits=False).q for i, (k, b) in enumerate(zip(legs, beta))])


@pytest.mark.parametrize("sigma", np.radians([0, 40, 90, 150]))
def test_tangent_is_the_derivative_of_the_contact_ik(sigma):
    plane, T0, feet = stance(sigma)
    T = retract(T0, [0.004, -0.003, 0.002, 0.01, -0.02, 0.03])
    legs = np.arange(8)
    beta = np.radians(np.linspace(26, 34, 8))
    q = contact_q(legs, T, feet, beta, plane.n)
    tangent, beta_fk, _ = NumpyBackend(MODEL).stance_tangents(legs, q, np.tile(plane.n @ T[:3, :3], (8, 1)))
    np.testing.assert_allclose(beta_fk, beta, atol=1e-12)
    h = 1e-6  # independent: central differences of the closed-form contact IK in beta
    fd = (contact_q(legs, T, feet, beta + h, plane.n) - contact_q(legs, T, feet, beta - h, plane.n)) / (2 * h)
    np.testing.assert_allclose(tangent, fd, atol=1e-6 * np.abs(fd).max())
    J = np.array([MODEL.leg_jacobian(k, q[i]) for i, k in enumerate(legs)])
    assert np.abs(np.einsum("kij,kj->ki", J, tangent)).max() < 1e-12  # the foot stays: the Jacobian's null space


def test_box_is_the_rows_intersection(rng):
    """The held box against its constraint rows, sampled one by one (independent of the box formula)."""
    for _ in range(20):
        q = rng.uniform(MODEL.lower - 0.05, MODEL.upper + 0.05, (8, 4))
        q[rng.random((8, 4)) < 0.2] = MODEL.lower[0]  # some joints on a limit
        tangent = rng.normal(size=(8, 4)) * rng.choice([1.0, 1e-14], size=(8, 4), p=[0.8, 0.2])
        margin, trust = 1e-7, 0.3
        room = beta_room(MODEL.lower, MODEL.upper, q, tangent, margin, trust)
        assert np.all(room[:, 0] <= 0) and np.all(room[:, 1] >= 0)
        for k in range(8):
            big = np.abs(tangent[k]) > 1e-12 * np.abs(tangent[k]).max()  # slower joints are taken not to move
            for d in np.linspace(max(room[k, 0], -3) - 0.05, min(room[k, 1], 3) + 0.05, 41):
                ok = all(min(max(MODEL.lower[j] + margin - q[k, j], -trust), 0.0) <= tangent[k, j] * d
                         <= max(min(MODEL.upper[j] - margin - q[k, j], trust), 0.0) for j in range(4) if big[j])
                if abs(d - room[k, 0]) > 1e-9 and abs(d - room[k, 1]) > 1e-9:
                    assert ok == (room[k, 0] <= d <= room[k, 1]), (k, d, room[k])


def test_the_separable_held_qp_in_closed_form_is_the_qp_solvers(rng):
    for _ in range(30):
        g = int(rng.integers(3, 9))
        H = rng.uniform(0.1, 3.0, g)
        c = rng.normal(size=g)
        lb, ub = -rng.uniform(0, 1, g), rng.uniform(0, 1, g)
        x = solve_held_qp(HeldQP(H, c, lb, ub))
        ref = qpsolvers.solve_qp(np.diag(H), c, lb=lb, ub=ub, solver="osqp", eps_abs=1e-12, eps_rel=1e-12, polishing=True)
        np.testing.assert_allclose(x, ref, atol=1e-8)
    assert solve_held_qp(HeldQP(np.zeros(2), np.array([1.0, 0.0]), np.array([-1.0, -1]), np.array([1.0, 1]))).tolist() == [-1.0, 0.0]
    assert solve_held_qp(HeldQP(np.zeros(1), np.array([1.0]), np.array([-np.inf]), np.array([1.0]))) is None  # unbounded


def random_case(rng):
    plane, T0, feet = stance(np.radians(rng.choice([0, 30, 45, 90, 135, 180])))
    legs = sorted(rng.choice(8, size=int(rng.integers(4, 9)), replace=False).tolist())
    xi = np.concatenate([rng.uniform(-0.02, 0.02, 3), rng.uniform(-np.radians(6), np.radians(6), 3)])
    return plane, {k: feet[k] for k in legs}, retract(T0, xi)


@pytest.mark.parametrize("case", range(16))
def test_the_held_qp_finds_the_full_qps_optimum(case):
    plane, contacts, target = random_case(np.random.default_rng(700 + case))
    fast = solve_body_pose(MODEL, target, contacts, substrate=plane, q0=MODEL.nominal_robot_q())
    full = solve_body_pose(MODEL, target, contacts, substrate=plane, q0=MODEL.nominal_robot_q(), reduced=False)
    assert fast.status is full.status
    np.testing.assert_allclose(fast.T_world_body, full.T_world_body, atol=1e-9)
    np.testing.assert_allclose(fast.q, full.q, atol=1e-6)
    legs = list(fast.problem.stance.index)
    np.testing.assert_allclose(fast.approach[legs], full.approach[legs], atol=1e-6)
    if fast.status is Status.OPTIMAL:
        assert fast.residuals["foot"] < 1e-9 and fast.residuals["joint_limits"] == 0.0 and fast.residuals["approach_window"] == 0.0


def test_cases_with_active_limits_are_covered():
    active = 0
    for case in range(16):
        plane, contacts, target = random_case(np.random.default_rng(700 + case))
        r = solve_body_pose(MODEL, target, contacts, substrate=plane, q0=MODEL.nominal_robot_q())
        active += any("theta" in a for a in r.active) and r.status is Status.OPTIMAL
    assert active >= 3  # the comparison above is not only of unconstrained optima


class Coupled(Term):
    """A held term with a full Hessian (couples two legs' approach angles): the held QP then goes to a QP solver."""

    weight = 1.0

    def objective(self, lin):
        return None

    def held_objective(self, state):
        g = len(state.beta)
        H = np.zeros((g, g))
        H[0, 1] = H[1, 0] = 0.5
        H[0, 0] = H[1, 1] = 1.0
        return Objective(H, np.zeros(g))

    def scaled(self, factor):
        return self


def test_a_coupled_held_qp_goes_to_a_qp_solver():
    plane, T0, feet = stance(np.radians(30))
    target = retract(T0, [0.002, 0.0, 0.0, 0.0, 0.0, 0.01])
    problem = BodyPoseProblem.create(MODEL, target, {k: feet[k] for k in range(8)}, substrate=plane, terms=[*default_terms(), Coupled()])
    Qs = contact_q(np.arange(8), target, feet, np.full(8, np.radians(30)), plane.n)
    qp = build_held_qp(problem.held(), held_state(problem.held(), Qs))
    assert not qp.separable and qp.H.shape == (8, 8)
    x = solve_held_qp(qp)
    ref = qpsolvers.solve_qp(qp.H, qp.c, lb=qp.lb, ub=qp.ub, solver="osqp", eps_abs=1e-10, eps_rel=1e-10, polishing=True)
    np.testing.assert_allclose(x, ref, atol=1e-6)


def test_tracker_follows_a_moving_target_like_repeated_solves():
    plane, T0, feet = stance(np.radians(30))
    contacts = {k: feet[k] for k in (7, 5, 1, 3)}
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


@pytest.mark.parametrize("solver", ["osqp", "daqp"])
def test_any_backend_reaches_the_held_optimum(solver):
    if solver not in qpsolvers.available_solvers:
        pytest.skip(f"{solver} is not installed (the test extra has it)")
    for seed in range(40):
        plane, contacts, target = random_case(np.random.default_rng(seed))
        a = solve_body_pose(MODEL, target, contacts, substrate=plane, q0=MODEL.nominal_robot_q())
        if a.status is Status.OPTIMAL and any("theta" in x for x in a.active):
            break
    b = solve_body_pose(MODEL, target, contacts, substrate=plane, q0=MODEL.nominal_robot_q(), solver=solver, reduced=False)
    assert b.status is Status.OPTIMAL
    np.testing.assert_allclose(a.q, b.q, atol=1e-6)


def test_zero_approach_weight_keeps_the_start():
    """Without the approach objective only the step regularisation is left: the held QP stays put."""
    plane, T0, feet = stance(np.radians(30))
    contacts = {k: feet[k] for k in range(8)}
    at27 = [t if not isinstance(t, ApproachAngle) else ApproachAngle(np.radians(27)) for t in default_terms()]
    first = solve_body_pose(MODEL, T0, contacts, substrate=plane, terms=at27)
    np.testing.assert_allclose(first.approach, np.radians(27), atol=1e-6)
    target = retract(T0, [0.002, 0.0, 0.0, 0.0, 0.0, 0.01])
    warm = {"q0": first.q, "T0": first.T_world_body}
    none = [t if not isinstance(t, ApproachAngle) else ApproachAngle(weight=0.0) for t in default_terms()]
    r = solve_body_pose(MODEL, target, contacts, substrate=plane, terms=none, **warm)
    assert r.status is Status.OPTIMAL and r.iterations == 1
    assert r.residuals["foot"] < 1e-9 and r.residuals["joint_limits"] == 0.0
    np.testing.assert_allclose(r.approach, first.approach, atol=1e-9)  # the start's, not pulled to 30 deg
    pulled = solve_body_pose(MODEL, target, contacts, substrate=plane, **warm)
    np.testing.assert_allclose(pulled.approach, np.radians(30), atol=1e-6)
