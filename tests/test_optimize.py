"""Whole-body optimisation: targets, exact hard constraints, composed terms, stances on several surfaces, errors."""

import json
from dataclasses import dataclass

import numpy as np
import pytest
import qpsolvers

from spidersym import ContactError, Plane, SolverError, SpiderModel, ValidationError
from spidersym.cli import main
from spidersym.kinematics import nominal_stance
from spidersym.optimize import (
    BodyPoseProblem,
    BodyPoseTracker,
    QPWorkspace,
    Stance,
    Status,
    build_qp,
    linearize,
    solve_body_pose,
)
from spidersym.optimize.terms import (
    ApproachAngle,
    ApproachWindow,
    BodyTarget,
    JointLimits,
    Objective,
    StepRegularizer,
    SwingPosture,
    Term,
    TrustRegion,
    default_limits,
    default_terms,
)
from spidersym.pose import compose, difference, pose_to_transform, retract, transform_to_pose

MODEL = SpiderModel.default()
WINDOW = (np.radians(25), np.radians(35))


def stance(sigma, model=MODEL):
    plane = Plane.incline(sigma)
    T, feet = nominal_stance(model, plane)
    return plane, T, {k: feet[k] for k in range(model.n_legs)}


def check_hard(result, window=WINDOW):
    """Feet on their points (1e-9 m), approach angles to each foot's own surface inside the window, limits."""
    model = result.problem.model
    T, Q = result.T_world_body, result.q
    st = result.problem.stance
    for i, k in enumerate(st.index):
        foot = (T @ model.leg_fk(k, Q[k]))[:3, 3]
        assert np.linalg.norm(foot - st.points[i]) <= 1e-9
        beta = model.approach_angle(k, Q[k], T, st.normals[i])
        assert window[0] <= beta <= window[1]
        assert result.approach[k] == pytest.approx(beta, abs=1e-12)
    assert model.within_limits(Q).all()


@pytest.mark.parametrize("case", range(12))
def test_reachable_targets_randomised(case):
    rng = np.random.default_rng(100 + case)
    plane, T0, feet = stance(np.radians(rng.choice([0, 30, 45, 90, 135, 180])))
    legs = sorted(rng.choice(8, size=int(rng.integers(4, 9)), replace=False).tolist())
    xi = np.concatenate([rng.uniform(-0.01, 0.01, 3), rng.uniform(-np.radians(3), np.radians(3), 3)])
    target = retract(T0, xi)
    result = solve_body_pose(MODEL, target, {k: feet[k] for k in legs}, substrate=plane, q0=MODEL.nominal_robot_q())
    assert result.status is Status.OPTIMAL, (case, result.residuals)
    assert np.max(np.abs(difference(target, result.T_world_body))) <= 1e-6
    check_hard(result)
    assert np.isnan(result.approach[[k for k in range(8) if k not in legs]]).all()


def test_unreachable_target_returns_the_nearest_feasible_pose():
    plane, T0, feet = stance(0.0)
    result = solve_body_pose(MODEL, retract(T0, [0.08, 0.0, 0.0, 0.0, 0.0, 0.0]), feet, substrate=plane, q0=MODEL.nominal_robot_q())
    assert result.status is Status.TARGET_UNREACHABLE
    check_hard(result)
    assert result.active, "something must be in the way"
    assert result.T_world_body[0, 3] > T0[0, 3] + 0.01 and result.residuals["target_position"] < 0.08


def test_hard_component_is_held_exactly():
    plane, T0, feet = stance(np.radians(45))
    target = retract(T0, [0.0, 0.0, 0.1, 0.0, 0.0, 0.0])  # too high: unreachable
    result = solve_body_pose(MODEL, target, feet, substrate=plane, q0=MODEL.nominal_robot_q(), hard=("x", "y"))
    assert result.status is Status.TARGET_UNREACHABLE
    e = difference(target, result.T_world_body)
    assert abs(e[0]) < 1e-9 and abs(e[1]) < 1e-9 and "hard x" in result.active
    check_hard(result)


def test_infeasible_contacts_and_a_body_through_the_floor():
    plane, T0, feet = stance(0.0)
    spread = {k: plane.project(p * 3.0) for k, p in feet.items()}  # feet 0.55 m from the centre: no pose holds them
    result = solve_body_pose(MODEL, T0, spread, substrate=plane)
    assert result.status is Status.INFEASIBLE and "no body pose holds" in result.reason
    under = solve_body_pose(MODEL, pose_to_transform([0, 0, -0.04, 0, 0, 0]), feet, substrate=plane)
    assert under.status is Status.INFEASIBLE and "body origin would be -0.04" in under.reason


def test_pose_vector_equals_transform_and_the_window_is_a_limit():
    plane, T0, feet = stance(0.0)
    target = retract(T0, [0.005, 0.0, 0.002, 0.0, 0.0, 0.02])
    a = solve_body_pose(MODEL, transform_to_pose(target), feet, substrate=plane)
    b = solve_body_pose(MODEL, target, feet, substrate=plane)
    np.testing.assert_allclose(a.T_world_body, b.T_world_body, atol=1e-9)
    window = (np.radians(28), np.radians(32))
    terms = [t if not isinstance(t, ApproachAngle) else ApproachAngle(np.radians(31)) for t in default_terms()]
    limits = [lim if not isinstance(lim, ApproachWindow) else ApproachWindow(*window) for lim in default_limits()]
    c = solve_body_pose(MODEL, target, feet, substrate=plane, terms=terms, limits=limits)
    assert c.status is Status.OPTIMAL
    check_hard(c, window)
    np.testing.assert_allclose(c.approach, np.radians(31), atol=1e-6)  # inside the limits' room: at the optimum


def test_swing_legs_follow_targets_and_keep_their_branch():
    plane, T0, feet = stance(0.0)
    group_a = {k: feet[k] for k in (7, 5, 1, 3)}
    lifted = (T0 @ MODEL.leg_fk(0, np.radians([5, 40, -80, 10])))[:3, 3]
    result = solve_body_pose(MODEL, retract(T0, [0.005, 0, 0, 0, 0, 0]), group_a, substrate=plane, q0=MODEL.nominal_robot_q(),
                             swing_targets={"L1": lifted})
    assert result.status is Status.OPTIMAL
    assert np.linalg.norm((result.T_world_body @ MODEL.leg_fk(0, result.q[0]))[:3, 3] - lifted) < 1e-4
    assert np.all(result.q[:, 2] < 0)  # every knee stays up (no flips)
    check_hard(result)


def test_the_qp_is_the_sum_of_its_terms_and_any_backend_solves_it():
    plane, T0, feet = stance(0.0)
    problem = BodyPoseProblem.create(MODEL, retract(T0, [0.003, 0, 0, 0, 0, 0]), feet, substrate=plane)
    lin = linearize(problem, T0, MODEL.nominal_robot_q())
    qp = build_qp(problem, lin)
    n = 6 + 4 * 8
    assert isinstance(qp, qpsolvers.Problem) and qp.P.shape == (n, n)
    assert qp.A.shape == (3 * 8, n) and qp.G.shape == (2 * 8, n)
    P = np.zeros((n, n))
    for term in problem.terms:  # independent: the sum of the terms' pieces
        obj = term.objective(lin)
        if obj is not None:
            P += np.diag(obj.H) if obj.H.ndim == 1 else obj.H
    np.testing.assert_allclose(qp.P.toarray(), 0.5 * (P + P.T), atol=1e-12)
    for solver in ("osqp", "daqp"):
        if solver not in qpsolvers.available_solvers:
            continue
        sol = qpsolvers.solve_problem(qp, solver=solver, **({"eps_abs": 1e-9, "eps_rel": 1e-9} if solver == "osqp" else {}))
        assert sol.found
        np.testing.assert_allclose(qp.A @ sol.x, qp.b, atol=1e-7)  # linearised feet fixed
        assert sol.x[0] > 0.0025  # the body moves towards the target


@dataclass(frozen=True)
class LowBody(Term):
    """A test term, written outside the package: pull the body down along the world z axis (no held form; not
    secondary: it competes with the target instead of giving way to it)."""

    weight: float = 10.0  # [1/m]: against the target's 1e4 / m^2 the body settles 0.5 mm low
    held = False
    secondary = False

    def objective(self, lin):
        n = lin.n_vars
        c = np.zeros(n)
        c[2] = self.weight
        return Objective(np.zeros(n), c)


def test_a_new_term_composes_without_touching_the_solver():
    plane, T0, feet = stance(0.0)
    target = retract(T0, [0.0, 0.0, 0.01, 0.0, 0.0, 0.0])
    plain = solve_body_pose(MODEL, target, feet, substrate=plane, q0=MODEL.nominal_robot_q())
    low = solve_body_pose(MODEL, target, feet, substrate=plane, q0=MODEL.nominal_robot_q(), terms=[*default_terms(), LowBody()])
    assert plain.status is Status.OPTIMAL and low.status is Status.TARGET_UNREACHABLE
    drop = plain.T_world_body[2, 3] - low.T_world_body[2, 3]
    assert drop == pytest.approx(10.0 / (2 * 1e4), rel=0.05)  # the new objective traded against the target's
    check_hard(low)


def test_a_stance_on_two_planes_solves_exactly():
    """Two feet on the floor, two on a wall beside it: each approach angle against its own surface."""
    floor, wall = Plane.floor(), Plane((0.2, 0.0, 0.0), (-1.0, 0.0, 0.0))
    T0, feet = nominal_stance(MODEL, floor)
    T = compose(T0[:3, :3], T0[:3, 3] + [0.055, 0, 0])  # the body towards the wall, its front feet on it
    front = {}
    for k in (7, 0):  # R1, L1 onto the wall at the height of their knees
        p = (T @ MODEL.leg_fk(k, MODEL.nominal))[:3, 3]
        front[k] = np.array([0.2, p[1], 0.05])
    st = Stance.on(floor, {k: feet[k] + [0.055, 0, 0] for k in (2, 5)}) + Stance.on(wall, front, surface_id=1)
    result = solve_body_pose(MODEL, T, st, q0=MODEL.nominal_robot_q())
    assert result.status is Status.OPTIMAL, result.reason
    check_hard(result)
    beta_wall = MODEL.approach_angle(7, result.q[7], result.T_world_body, wall.n)
    beta_floor = MODEL.approach_angle(7, result.q[7], result.T_world_body, floor.n)
    assert WINDOW[0] <= beta_wall <= WINDOW[1] and not WINDOW[0] <= beta_floor <= WINDOW[1]


def test_a_hexapod_solves_like_the_spider():
    hexapod = SpiderModel(n_legs=6)
    plane, T0, feet = stance(np.radians(30), hexapod)
    tripod = {k: feet[k] for k in hexapod.groups[0]}
    result = solve_body_pose(hexapod, retract(T0, [0.004, 0.002, 0.0, 0.0, 0.02, 0.0]), tripod, substrate=plane,
                             q0=hexapod.nominal_robot_q())
    assert result.status is Status.OPTIMAL and result.q.shape == (6, 4)
    check_hard(result)


def test_a_stance_on_another_candidate_keeps_it():
    """Knee down (candidate 1) for two legs of a model whose knees bend both ways: the exact steps stay on it.
    (Those knees go below the floor: the surface clearance of the default limits would call it infeasible, as the
    next assertion shows; the kinematics alone, with the limits given, keep the candidates.)"""
    wide = SpiderModel(joint_limits=np.radians([[-30, 30], [-90, 90], [-150, 150], [-120, 120]]).tolist())
    plane, T0, feet = stance(0.0, wide)
    st = Stance.on(plane, feet, candidates={1: 1, 5: 1})
    clear = solve_body_pose(wide, retract(T0, [0.003, 0.0, 0.0, 0.0, 0.0, 0.0]), st)
    assert clear.status is Status.INFEASIBLE and "behind the surface" in clear.reason
    result = solve_body_pose(wide, retract(T0, [0.003, 0.0, 0.0, 0.0, 0.0, 0.0]), st, limits=default_limits())
    assert result.status is Status.OPTIMAL
    check_hard(result)
    legs = list(result.problem.stance.index)
    assert [int(result.candidates[legs.index(k)]) for k in (1, 5)] == [1, 1]
    assert result.q[1, 2] > 0 and result.q[5, 2] > 0 and result.q[0, 2] < 0  # knees down where asked, else up


@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        ({"target": np.full(6, np.nan)}, ValidationError, "target must be finite"),
        ({"contacts": {"L9": [0, 0, 0]}}, ValidationError, "unknown leg 'L9'"),
        ({"contacts": {0: [0.15, 0.06, 0.01], 1: [0.06, 0.15, 0], 2: [0, 0.2, 0]}}, ContactError, "off its surface"),
        ({"contacts": {0: [0.15, 0.06, 0.0], 1: [0.06, 0.15, 0.0]}}, ValidationError, "at least 3 are needed"),
        ({"hard": ("x", "pitch")}, ValidationError, "unknown hard component 'pitch'"),
        ({"terms": [ApproachAngle(1.0)]}, ValidationError, "must lie in the approach window"),
        ({"solver": "nosuchsolver"}, SolverError, "not available"),
        ({"q0": np.zeros((7, 4))}, ValidationError, r"q0 must have shape \(8, 4\)"),
        ({"terms": ["heavy"]}, ValidationError, "terms must be spidersym.optimize.terms.Term objects"),
        ({"contacts": [[0, 0, 0]]}, ValidationError, "stance must be a spidersym.stance.Stance or a mapping"),
        ({"max_iter": 0}, ValidationError, "max_iter must be an integer from 1 to 10,000, got 0"),
        ({"max_iter": 10**9}, ValidationError, "max_iter must be an integer from 1 to 10,000, got 1000000000"),
        ({"max_iter": 2.5}, ValidationError, "max_iter must be an integer"),
        ({"max_iter": True}, ValidationError, "max_iter must be an integer"),
        ({"target_tol": np.nan}, ValidationError, "target_tol must be a finite positive residual"),
        ({"target_tol": 0.0}, ValidationError, "target_tol must be a finite positive residual"),
    ],
)
def test_bad_input(kwargs, error, message):
    plane, T0, feet = stance(0.0)
    args = {"target": T0, "contacts": feet} | kwargs
    with pytest.raises(error, match=message):
        solve_body_pose(MODEL, args.pop("target"), args.pop("contacts"), substrate=plane, **args)


def test_a_tracker_refuses_a_bad_iteration_cap():
    plane, T0, feet = stance(0.0)
    with pytest.raises(ValidationError, match="max_iter must be an integer from 1 to 10,000, got -3"):
        BodyPoseTracker(MODEL, feet, substrate=plane, T0=T0, max_iter=-3)


def test_bad_terms():
    with pytest.raises(ValidationError, match="must satisfy -pi/2 < low < high"):
        ApproachWindow(0.6, 0.4)
    for make, message in ((lambda: StepRegularizer(-1), "StepRegularizer.weight must be >= 0"),
                          (lambda: TrustRegion(joints=0), "TrustRegion.joints must be > 0"),
                          (lambda: JointLimits(margin=np.nan), "must be finite"),
                          (lambda: BodyTarget(weights=(1, 1, 1)), r"shape \(6,\)"), (lambda: SwingPosture(-2), ">= 0")):
        with pytest.raises(ValidationError, match=message):
            make()
    with pytest.raises(ValidationError, match="normal must be a unit vector"):
        Plane((0, 0, 0), (0, 0, 2))


def test_result_serialises():
    plane, T0, feet = stance(np.radians(90))
    result = solve_body_pose(MODEL, T0, feet, substrate=plane)
    d = result.to_dict()
    assert d["status"] == "optimal" and set(d["q"]) == set(MODEL.leg_names) and set(d["candidates"]) == set(MODEL.leg_names)
    np.testing.assert_allclose(pose_to_transform(d["pose"]), result.T_world_body, atol=1e-12)
    json.dumps(d)


def test_cli_solve_exit_codes(capsys, tmp_path):
    assert main(["solve", "--pose", "0.005", "0", "0.042", "0", "0.02", "0", "--frame", "substrate", "--slope-deg", "30", "--format", "json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "optimal" and len(out["stance"]) == 8
    contacts = tmp_path / "c.json"
    plane, T0, feet = stance(0.0)
    contacts.write_text(json.dumps({MODEL.leg_names[k]: feet[k].tolist() for k in (7, 5, 1, 3)}))
    assert main(["solve", "--pose", *map(str, transform_to_pose(T0)), "--contacts", str(contacts), "--slope-deg", "0"]) == 0
    text = capsys.readouterr().out
    assert "status: optimal" in text and "R1   yes" in text and "L1   no" in text
    assert main(["solve", "--pose", "0.08", "0", "0.04", "0", "0", "0"]) == 3  # out of reach: the nearest pose
    assert "target_unreachable" in capsys.readouterr().out
    assert main(["solve", "--pose", "0", "0", "-0.04", "0", "0", "0"]) == 4  # through the floor: infeasible
    text = capsys.readouterr().out
    assert "infeasible" in text and "theta1" not in text  # no joints printed as if solved
    assert main(["solve", "--pose", "0", "0", "0", "0", "0", "0", "--slope-deg", "-5"]) == 2
    assert "--slope-deg must be in 0..180" in capsys.readouterr().err
    contacts.write_text('{"L1": [0, 0, 0.5]}')
    assert main(["solve", "--pose", "0", "0", "0.04", "0", "0", "0", "--contacts", str(contacts)]) == 2
    assert "off its surface" in capsys.readouterr().err


def test_the_linearisation_is_the_symbolic_programs_own(rng):
    """Its foot Jacobian and approach-angle gradient against central differences of the forward kinematics."""
    plane, T0, feet = stance(np.radians(40))
    problem = BodyPoseProblem.create(MODEL, T0, feet, substrate=plane)
    T = retract(T0, [0.003, -0.002, 0.001, 0.02, -0.03, 0.01])
    Q = rng.uniform(MODEL.lower, MODEL.upper, (8, 4))
    lin = linearize(problem, T, Q)

    def beta_and_feet(x):
        Tx = retract(T, x[:6])
        Qx = Q.copy()
        Qx[2] += x[6:]
        a = np.array([MODEL.approach_angle(k, Qx[k], Tx, plane.n) for k in range(8)])
        f = np.array([(Tx @ MODEL.leg_fk(k, Qx[k]))[:3, 3] for k in range(8)])
        return a, f

    h = 1e-6
    for j in range(10):
        e = np.zeros(10)
        e[j] = h
        (ap, fp), (am, fm) = beta_and_feet(e), beta_and_feet(-e)
        np.testing.assert_allclose(lin.J[2][:, j], (fp[2] - fm[2]) / (2 * h), atol=1e-7)
        np.testing.assert_allclose(lin.dbeta[2, j], (ap[2] - am[2]) / (2 * h), atol=1e-6)


def test_the_public_osqp_workspace_gives_the_same_solutions():
    plane, T0, feet = stance(np.radians(30))
    ws = QPWorkspace()
    r_a = r_b = None
    for i in range(5):
        target = retract(T0, [0.002 * i, 0.0, 0.0, 0.0, 0.0, 0.01 * i])
        warm_a = {} if r_a is None else {"q0": r_a.q, "T0": r_a.T_world_body}
        warm_b = {} if r_b is None else {"q0": r_b.q, "T0": r_b.T_world_body}
        r_a = solve_body_pose(MODEL, target, feet, substrate=plane, reduced=False, **warm_a)
        r_b = solve_body_pose(MODEL, target, feet, substrate=plane, workspace=ws, reduced=False, **warm_b)
        assert r_a.status is r_b.status is Status.OPTIMAL
        np.testing.assert_allclose(r_b.T_world_body, r_a.T_world_body, atol=1e-9)
        np.testing.assert_allclose(r_b.q, r_a.q, atol=1e-6)
        check_hard(r_b)
    assert ws.setups <= 2 and ws.solves >= 5  # the sparsity pattern settles after a solve or two
