"""Whole-body optimisation: reachable and unreachable targets, exact hard constraints, errors."""

import numpy as np
import pytest
import qpsolvers

from spidersym import ContactError, Plane, SolverError, SpiderModel, ValidationError
from spidersym.optimize import BodyPoseProblem, Status, Weights, build_qp, linearize, solve_body_pose
from spidersym.optimize.qp import N_VARS, TrustRegion
from spidersym.pose import difference, make_transform, pose_to_transform, retract, transform_to_pose

MODEL = SpiderModel.default()
HEIGHT = -MODEL.leg_fk(0, MODEL.nominal)[2, 3]


def stance(sigma):
    plane = Plane.incline(sigma)
    T = make_transform(plane.rotation, plane.n * HEIGHT)
    feet = {k: (T @ MODEL.leg_fk(k, MODEL.nominal))[:3, 3] for k in range(8)}
    return plane, T, feet


WINDOW = (np.radians(25), np.radians(35))


def check_hard(result, contacts, problem_window=WINDOW):
    T, Q = result.T_world_body, result.q
    for k, p in contacts.items():
        foot = (T @ MODEL.leg_fk(k, Q[k]))[:3, 3]
        assert np.linalg.norm(foot - p) <= 1e-9
        beta = MODEL.approach_angle(k, Q[k], T, result.problem.substrate.n)
        assert problem_window[0] <= beta <= problem_window[1]
        assert result.approach[k] == pytest.approx(beta, abs=1e-12)
    assert MODEL.within_limits(Q).all()


@pytest.mark.parametrize("case", range(12))
def test_reachable_targets_randomised(case):
    rng = np.random.default_rng(100 + case)
    sigma = np.radians(rng.choice([0, 30, 45, 90, 135, 180]))
    plane, T0, feet = stance(sigma)
    legs = sorted(rng.choice(8, size=int(rng.integers(4, 9)), replace=False).tolist())
    contacts = {k: feet[k] for k in legs}
    xi = np.concatenate([rng.uniform(-0.01, 0.01, 3), rng.uniform(-np.radians(3), np.radians(3), 3)])
    target = retract(T0, xi)
    result = solve_body_pose(MODEL, target, contacts, substrate=plane, q0=MODEL.nominal_robot_q())
    assert result.status is Status.OPTIMAL, (case, result.residuals)
    assert np.max(np.abs(difference(target, result.T_world_body))) <= 1e-6
    check_hard(result, contacts)
    # the redundant DOF goes to the optimum where the limits allow
    assert np.nanmax(np.abs(result.approach - np.radians(30))) < np.radians(5)
    assert np.isnan(result.approach[[k for k in range(8) if k not in legs]]).all()


def test_unreachable_target_returns_the_nearest_feasible_pose():
    plane, T0, feet = stance(0.0)
    target = retract(T0, [0.08, 0.0, 0.0, 0.0, 0.0, 0.0])
    result = solve_body_pose(MODEL, target, feet, substrate=plane, q0=MODEL.nominal_robot_q())
    assert result.status is Status.TARGET_UNREACHABLE
    check_hard(result, feet)
    assert result.active, "something must be in the way"
    # the body moved towards the target
    assert result.T_world_body[0, 3] > T0[0, 3] + 0.01
    assert result.residuals["target_position"] < 0.08


def test_hard_component_is_held_exactly():
    plane, T0, feet = stance(np.radians(45))
    target = retract(T0, [0.0, 0.0, 0.1, 0.0, 0.0, 0.0])  # too high: unreachable
    result = solve_body_pose(MODEL, target, feet, substrate=plane, q0=MODEL.nominal_robot_q(), hard=("x", "y"))
    assert result.status is Status.TARGET_UNREACHABLE
    e = difference(target, result.T_world_body)
    assert abs(e[0]) < 1e-9 and abs(e[1]) < 1e-9
    assert "hard x" in result.active
    check_hard(result, feet)


def test_infeasible_contacts():
    plane, T0, feet = stance(0.0)
    spread = {k: p * 3.0 for k, p in feet.items()}  # feet 0.55 m from the centre: no pose holds them
    spread = {k: plane.project(p) for k, p in spread.items()}
    result = solve_body_pose(MODEL, T0, spread, substrate=plane)
    assert result.status is Status.INFEASIBLE


def test_pose_vector_equals_transform_and_window_settable():
    plane, T0, feet = stance(0.0)
    target = retract(T0, [0.005, 0.0, 0.002, 0.0, 0.0, 0.02])
    a = solve_body_pose(MODEL, transform_to_pose(target), feet, substrate=plane)
    b = solve_body_pose(MODEL, target, feet, substrate=plane)
    np.testing.assert_allclose(a.T_world_body, b.T_world_body, atol=1e-9)
    window = (np.radians(28), np.radians(32))
    c = solve_body_pose(MODEL, target, feet, substrate=plane, beta_window=window, beta_opt=np.radians(31))
    assert c.status is Status.OPTIMAL
    check_hard(c, feet, window)


def test_swing_legs_follow_targets_and_keep_their_branch():
    plane, T0, feet = stance(0.0)
    group_a = {k: feet[k] for k in (7, 5, 1, 3)}  # R1 R3 L2 L4
    lifted = (T0 @ MODEL.leg_fk(0, np.radians([5, 40, -80, 10])))[:3, 3]
    result = solve_body_pose(MODEL, retract(T0, [0.005, 0, 0, 0, 0, 0]), group_a, substrate=plane,
                             q0=MODEL.nominal_robot_q(), swing_targets={"L1": lifted})
    assert result.status is Status.OPTIMAL
    foot = (result.T_world_body @ MODEL.leg_fk(0, result.q[0]))[:3, 3]
    assert np.linalg.norm(foot - lifted) < 1e-4
    assert np.all(result.q[:, 2] < 0)  # every knee stays up (no flips)
    check_hard(result, group_a)


def test_build_qp_is_inspectable_and_any_backend_solves_it():
    plane, T0, feet = stance(0.0)
    problem = BodyPoseProblem.create(MODEL, retract(T0, [0.003, 0, 0, 0, 0, 0]), feet, substrate=plane)
    lin = linearize(MODEL, T0, MODEL.nominal_robot_q(), plane.n)
    qp = build_qp(problem, T0, MODEL.nominal_robot_q(), lin, TrustRegion())
    assert isinstance(qp, qpsolvers.Problem) and qp.P.shape == (N_VARS, N_VARS)
    assert qp.A.shape == (3 * 8, N_VARS) and qp.G.shape == (2 * 8, N_VARS)
    sol = qpsolvers.solve_problem(qp, solver="osqp", eps_abs=1e-9, eps_rel=1e-9)
    assert sol.found
    np.testing.assert_allclose(qp.A @ sol.x, qp.b, atol=1e-7)  # linearised feet fixed
    assert sol.x[0] > 0.0025  # the body moves towards the target


@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        ({"target": np.full(6, np.nan)}, ValidationError, "target must be finite"),
        ({"contacts": {"L9": [0, 0, 0]}}, ValidationError, "unknown leg 'L9'"),
        ({"contacts": {0: [0.15, 0.06, 0.01], 1: [0.06, 0.15, 0], 2: [0, 0.2, 0]}}, ContactError, "off the substrate"),
        ({"contacts": {0: [0.15, 0.06, 0.0], 1: [0.06, 0.15, 0.0]}}, ValidationError, "at least 3 are needed"),
        ({"hard": ("x", "pitch")}, ValidationError, "unknown hard component 'pitch'"),
        ({"beta_window": (0.6, 0.4)}, ValidationError, "beta_window must satisfy"),
        ({"beta_opt": 1.0}, ValidationError, "must lie in beta_window"),
        ({"solver": "nosuchsolver"}, SolverError, "not available"),
        ({"q0": np.zeros((7, 4))}, ValidationError, r"q0 must have shape \(8, 4\)"),
        ({"weights": "heavy"}, ValidationError, "weights must be a spidersym.optimize.Weights"),
    ],
)
def test_bad_input(kwargs, error, message):
    plane, T0, feet = stance(0.0)
    args = {"target": T0, "contacts": feet} | kwargs
    with pytest.raises(error, match=message):
        solve_body_pose(MODEL, args.pop("target"), args.pop("contacts"), substrate=plane, **args)


def test_non_unit_normal_and_bad_weights():
    with pytest.raises(ValidationError, match="normal must be a unit vector"):
        Plane((0, 0, 0), (0, 0, 2))
    with pytest.raises(ValidationError, match="weights.approach must be >= 0"):
        Weights(approach=-1)
    with pytest.raises(ValidationError, match="substrate must be a spidersym.Plane"):
        solve_body_pose(MODEL, np.eye(4), {}, substrate=(0, 0, 1))


def test_result_serialises():
    plane, T0, feet = stance(np.radians(90))
    result = solve_body_pose(MODEL, T0, feet, substrate=plane)
    d = result.to_dict()
    assert d["status"] == "optimal" and set(d["q"]) == set(MODEL.leg_names)
    np.testing.assert_allclose(pose_to_transform(d["pose"]), result.T_world_body, atol=1e-12)


def test_cli_solve(capsys, tmp_path):
    import json

    from spidersym.cli import main

    assert main(["solve", "--pose", "0.005", "0", "0.042", "0", "0.02", "0", "--frame", "substrate", "--slope-deg", "30", "--format", "json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "optimal" and len(out["stance"]) == 8
    contacts = tmp_path / "c.json"
    plane, T0, feet = stance(0.0)
    contacts.write_text(json.dumps({MODEL.leg_names[k]: feet[k].tolist() for k in (7, 5, 1, 3)}))
    assert main(["solve", "--pose", *map(str, transform_to_pose(T0)), "--contacts", str(contacts)]) == 0
    text = capsys.readouterr().out
    assert "status: optimal" in text and "R1   yes" in text and "L1   no" in text
    assert main(["solve", "--pose", "0", "0", "0", "0", "0", "0", "--slope-deg", "-5"]) == 2
    assert "--slope-deg must be in 0..180" in capsys.readouterr().err
    contacts.write_text('{"L1": [0, 0, 0.5]}')
    assert main(["solve", "--pose", "0", "0", "0.04", "0", "0", "0", "--contacts", str(contacts)]) == 2
    assert "off the substrate" in capsys.readouterr().err


def test_approach_jacobian_of_the_linearisation_is_the_symbolic_one():
    # the solver's geometric d a / d q equals the SymPy-derived Jacobian
    Q = np.random.default_rng(5).uniform(MODEL.lower, MODEL.upper, (8, 4))
    lin = linearize(MODEL, np.eye(4), Q, np.array([0.0, 0.0, 1.0]))
    for k in range(8):
        np.testing.assert_allclose(lin.Ja[k][:, 6:], MODEL.approach_jacobian(k, Q[k]), atol=1e-12)
        np.testing.assert_allclose(lin.J[k][:, 6:], MODEL.leg_jacobian(k, Q[k]), atol=1e-12)


def test_workspace_gives_the_same_solutions():
    from spidersym.optimize import QPWorkspace

    plane, T0, feet = stance(np.radians(30))
    ws = QPWorkspace()
    r_a = r_b = None
    for i in range(5):
        target = retract(T0, [0.002 * i, 0.0, 0.0, 0.0, 0.0, 0.01 * i])
        warm_a = {} if r_a is None else {"q0": r_a.q, "T0": r_a.T_world_body}
        warm_b = {} if r_b is None else {"q0": r_b.q, "T0": r_b.T_world_body}
        r_a = solve_body_pose(MODEL, target, feet, substrate=plane, **warm_a)
        r_b = solve_body_pose(MODEL, target, feet, substrate=plane, workspace=ws, **warm_b)
        assert r_a.status is r_b.status is Status.OPTIMAL
        np.testing.assert_allclose(r_b.T_world_body, r_a.T_world_body, atol=1e-9)
        np.testing.assert_allclose(r_b.q, r_a.q, atol=1e-6)
        check_hard(r_b, feet)
    assert ws.setups <= 2 and ws.solves >= 5  # the sparsity pattern settles after a solve or two
