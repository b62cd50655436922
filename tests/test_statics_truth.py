"""The statics against independent references written here: the exact cone against Clarabel's conic solver, the
motors and directional pads against HiGHS (linprog), the passive split against a direct solve of the stiffness
equations; equilibrium and every limit on every returned distribution; the hand cases the issue names."""

import math

import clarabel
import numpy as np
import pytest
from scipy import sparse
from scipy.optimize import linprog
from test_statics import TETRAPOD, G, random_cases, skew

from spidersym import Plane, SpiderModel, ValidationError
from spidersym.backends import NumpyBackend
from spidersym.cli import main
from spidersym.gait import simulate
from spidersym.kinematics import nominal_stance
from spidersym.stance import Stance
from spidersym.statics import EPS, ContactForceSolver, DirectionalPad, Pad, StaticsOptions, solve_contact_forces
from spidersym.surfaces import contact_rotation


def kinematics(model, T, Q):
    """World foot Jacobians (n, 3, 4), gravity torques (n, 4) [N m] and the centre of mass (3,), by the backend's
    kinematics (the program under test is not used)."""
    R = T[:3, :3]
    Jb, tau, com_b = model.backend.robots_statics(Q[None], (R.T @ G)[None])
    return np.einsum("ab,kbj->kaj", R, Jb[0]), tau[0], R @ com_b[0] + T[:3, 3]


def reference(model, T, Q, legs, points, normals, pads, motors=True, distal=None, inertia=None):
    """max lambda s.t. sum f + lambda M g = 0, sum (p - c) x f = 0, each f_i in its pad's exact set, and
    |J^T f + lambda tau_g| <= tau_max for every joint (swing legs: f = 0): an SOCP solved by Clarabel. With
    ``inertia = (F, M_o, tau)`` (a force [N], its moment about the world origin [N m], joint torques (n, 4) [N m])
    every load is scaled: ``lambda (M g + F)``, ``lambda (M_o - c x F)`` about c, ``lambda (tau_g + tau)``.

    Returns lambda (inf where unbounded)."""
    J, tau, com = kinematics(model, T, Q)
    F_in, M_in = np.zeros(3), np.zeros(3)
    if inertia is not None:
        F_in, M_in = inertia[0], inertia[1] - np.cross(com, inertia[0])
        tau = tau + inertia[2]
    g, n = len(legs), model.n_legs
    nv = 3 * g + 1
    rows, rhs, cones = [], [], []

    def add(A, b, cone):
        rows.append(np.atleast_2d(A))
        rhs.append(np.atleast_1d(b))
        cones.append(cone)

    eq = np.zeros((6, nv))
    for i in range(g):
        eq[:3, 3 * i:3 * i + 3] = np.eye(3)
        eq[3:, 3 * i:3 * i + 3] = skew(points[i] - com)
    eq[:3, -1] = model.mass * G + F_in
    eq[3:, -1] = M_in
    add(eq, np.zeros(6), clarabel.ZeroConeT(6))
    for i, pad in enumerate(pads):  # s = b - A z in the cone
        F = contact_rotation(normals[i])
        t1, t2, nn = F[:, 0], F[:, 1], F[:, 2]
        if isinstance(pad, Pad):
            A = np.zeros((1, nv))
            A[0, 3 * i:3 * i + 3] = -nn  # P + n.f >= 0
            add(A, pad.pull_off, clarabel.NonnegativeConeT(1))
            A = np.zeros((3, nv))
            A[0, 3 * i:3 * i + 3], A[1, 3 * i:3 * i + 3], A[2, 3 * i:3 * i + 3] = -pad.friction * nn, -t1, -t2
            add(A, [pad.shear, 0.0, 0.0], clarabel.SecondOrderConeT(3))
        else:
            d = distal[i] - (distal[i] @ nn) * nn
            d /= np.linalg.norm(d)
            e = np.cross(nn, d)
            ta = math.tan(pad.alpha)
            A = np.zeros((5, nv))
            A[0, 3 * i:3 * i + 3] = -(nn + ta * d)  # N + tan(a) T_d >= 0
            A[1, 3 * i:3 * i + 3] = d  # f_max - T_d >= 0
            A[2, 3 * i:3 * i + 3] = -(d + pad.friction * nn)  # T_d + mu N >= 0
            A[3, 3 * i:3 * i + 3] = -(pad.lateral_friction * (nn + ta * d) - e)
            A[4, 3 * i:3 * i + 3] = -(pad.lateral_friction * (nn + ta * d) + e)
            add(A, [0.0, pad.f_max, 0.0, 0.0, 0.0], clarabel.NonnegativeConeT(5))
    if motors:
        lim = model.torque_limits_per_leg
        for k in range(n):
            A = np.zeros((4, nv))
            if k in legs:
                i = list(legs).index(k)
                A[:, 3 * i:3 * i + 3] = J[k].T
            A[:, -1] = tau[k]
            add(A, lim[k], clarabel.NonnegativeConeT(4))  # tau_max - (J^T f + lambda tau_g) >= 0
            add(-A, lim[k], clarabel.NonnegativeConeT(4))
    A = np.zeros((1, nv))
    A[0, -1] = -1.0
    add(A, 0.0, clarabel.NonnegativeConeT(1))
    q = np.zeros(nv)
    q[-1] = -1.0
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-12
    settings.max_iter = 400
    solver = clarabel.DefaultSolver(sparse.csc_matrix((nv, nv)), q, sparse.csc_matrix(np.vstack(rows)),
                                    np.concatenate(rhs), cones, settings)
    sol = solver.solve()
    status = str(sol.status)
    if "DualInfeasible" in status:
        return math.inf
    assert "Solved" in status, status
    return -sol.obj_val


def assert_physical(model, T, Q, r, W):
    """Equilibrium of the returned forces and every counted limit within 1 / load factor."""
    _, _, com = kinematics(model, T, Q)
    assert r.balanced
    np.testing.assert_allclose(r.forces.sum(axis=0), -model.mass * G, atol=1e-9 * W)
    feet = model.backend.robot_fk(Q)[:, :3] @ T[:3, :3].T + T[:3, 3]
    moment = sum(np.cross(feet[k] - com, r.forces[k]) for k in range(model.n_legs))
    np.testing.assert_allclose(moment, 0.0, atol=1e-9 * W * 0.3)
    if math.isfinite(r.load_factor) and r.load_factor > 0:
        s = 1.0 / r.load_factor
        if "motors" in r.limits:
            assert r.torque_utilisation.max() <= s * (1 + 1e-9)
        if "pads" in r.limits:
            assert np.max(r.utilisation) <= s * (1 + 1e-9)


@pytest.mark.parametrize("motors", [True, False])
def test_exact_cone_and_motors_against_a_conic_solver(model, rng, motors):
    """On random stances and pads (tilted surfaces, zero capacities): the load factor equals Clarabel's SOCP to
    1e-9 relative (or the regulariser's bound, where larger; both backends), the forces balance and stay inside every
    pad and motor at 1 / load factor."""
    W = model.mass * 9.81
    limits = ("pads", "motors") if motors else ("pads",)
    kinds, done = set(), 0
    twin = NumpyBackend(model)
    for attempt, (T, Q, stance, legs, _), (pad_arg, pads) in random_cases(model, rng):
        r = solve_contact_forces(model, T, Q, stance, pad=pad_arg, limits=limits)
        order = np.argsort(legs)
        lam = reference(model, T, Q, sorted(legs), stance.points[order], stance.normals[order],
                        [pads[k] for k in sorted(legs)], motors=motors)
        if math.isinf(lam):
            assert r.load_factor == math.inf, (attempt, r.load_factor)
            kinds.add("unlimited")
        elif lam <= 1e-9:
            assert r.load_factor <= 1e-6, (attempt, r.load_factor, lam)
            kinds.add("nothing")
        else:
            # 1e-9 relative, or the regulariser's own bound where that is larger (eps/2 (|phi|^2 + s^2), phi = f / W:
            # above 1e-9 only where the load factor is large)
            s, s_ref = 1.0 / r.load_factor, 1.0 / lam
            bound = EPS / 2 * (float(np.sum((r.forces / W) ** 2)) + s**2)
            assert -1e-9 * s_ref <= s - s_ref <= max(bound, 1e-9 * s_ref), (attempt, r.load_factor, lam, bound)
            assert_physical(model, T, Q, r, W)
            kinds.add("holds" if lam >= 1 else "slips")
        if attempt % 6 == 0:
            rn = solve_contact_forces(model, T, Q, stance, pad=pad_arg, limits=limits, backend=twin)
            assert rn.load_factor == pytest.approx(r.load_factor, rel=1e-9) or rn.load_factor == r.load_factor
        done += 1
        if done == 30:
            break
    assert done >= 25
    assert {"holds", "slips"} <= kinds, kinds


def test_directional_pads_against_linprog(model, rng):
    """A directional pad's set is polyhedral: the load factor with the motors equals HiGHS on the same constraints
    written here, on the incline's nominal stances (the leg's own distal direction), to 1e-9 relative."""
    W = model.mass * 9.81
    checked = 0
    for sigma_deg in (0, 30, 60, 90, 120, 150, 180):
        plane = Plane.incline(math.radians(sigma_deg))
        T, feet = nominal_stance(model, plane)
        Q = model.nominal_robot_q()
        for legs in (TETRAPOD, tuple(range(8))):
            pad = DirectionalPad(rng.uniform(2, 12), math.radians(rng.uniform(5, 35)), rng.uniform(0.1, 0.6),
                                 rng.uniform(0.1, 0.6))
            stance = Stance.on(plane, {k: feet[k] for k in legs})
            r = solve_contact_forces(model, T, Q, stance, pad=pad)
            ls = sorted(legs)
            hips = model.len_hip * np.stack([np.cos(model.mount_angles_array), np.sin(model.mount_angles_array),
                                             np.zeros(8)], axis=1) @ T[:3, :3].T + T[:3, 3]
            lam = lp_directional(model, T, Q, ls, feet[ls], [plane.n] * len(ls), pad, feet[ls] - hips[ls])
            assert r.load_factor == pytest.approx(lam, rel=1e-9), (sigma_deg, legs, r.load_factor, lam)
            assert_physical(model, T, Q, r, W)
            checked += 1
    assert checked == 14


def lp_directional(model, T, Q, legs, points, normals, pad, distal):
    """max lambda by HiGHS: the balance, the frictional-adhesion rows and the motors, written out."""
    J, tau, com = kinematics(model, T, Q)
    g, nv = len(legs), 3 * len(legs) + 1
    A_eq = np.zeros((6, nv))
    for i in range(g):
        A_eq[:3, 3 * i:3 * i + 3] = np.eye(3)
        A_eq[3:, 3 * i:3 * i + 3] = skew(points[i] - com)
    A_eq[:3, -1] = model.mass * G
    A, b = [], []
    ta = math.tan(pad.alpha)
    for i in range(g):
        nn = normals[i]
        d = distal[i] - (distal[i] @ nn) * nn
        d /= np.linalg.norm(d)
        e = np.cross(nn, d)
        for row, lim in ((-(nn + ta * d), 0.0), (d, pad.f_max), (-(d + pad.friction * nn), 0.0),
                         (e - pad.lateral_friction * (nn + ta * d), 0.0), (-e - pad.lateral_friction * (nn + ta * d), 0.0)):
            a = np.zeros(nv)
            a[3 * i:3 * i + 3] = row
            A.append(a)
            b.append(lim)
    for k in range(model.n_legs):
        for j in range(4):
            a = np.zeros(nv)
            if k in legs:
                a[3 * legs.index(k):3 * legs.index(k) + 3] = J[k][:, j]
            a[-1] = tau[k, j]
            A += [a, -a]
            b += [model.torque_limits_per_leg[k, j]] * 2
    res = linprog(-np.eye(nv)[-1], A_ub=np.array(A), b_ub=b, A_eq=A_eq, b_eq=np.zeros(6),
                  bounds=[(None, None)] * (3 * g) + [(0, None)], method="highs",
                  options={"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10})
    assert res.status == 0, res.message
    return -res.fun


def test_passive_split_against_the_stiffness_equations(model, rng):
    """The passive forces equal a direct solve of the whole elastic system written here (unknowns: every stance
    leg's joint deflection, the body's small motion, the foot forces), with unequal joint stiffnesses."""
    stiff = SpiderModel(joint_stiffness=rng.uniform(1.0, 20.0, (8, 4)))
    done = 0
    for _, (T, Q, stance, legs, _), (pad_arg, pads) in random_cases(stiff, rng):
        r = solve_contact_forces(stiff, T, Q, stance, pad=pad_arg, distribution="passive")
        ls = sorted(legs)
        J, tau, com = kinematics(stiff, T, Q)
        g = len(ls)
        K = stiff.joint_stiffness_per_leg
        n_dq, n_f = 4 * g, 3 * g
        size = n_dq + 6 + n_f
        M, rhs = np.zeros((size, size)), np.zeros(size)
        by_leg = {stiff.leg_index(k): p for k, p in zip(stance.legs, stance.points)}
        for i, k in enumerate(ls):
            dq, f = slice(4 * i, 4 * i + 4), slice(n_dq + 6 + 3 * i, n_dq + 9 + 3 * i)
            M[dq, dq] = np.diag(K[k])  # K dq - J^T f = tau_g
            M[dq, f] = -J[k].T
            rhs[dq] = tau[k]
            rows = slice(n_dq + 6 + 3 * i, n_dq + 9 + 3 * i)  # J dq + v + w x r = 0
            M[rows, dq] = J[k]
            M[rows, n_dq:n_dq + 3] = np.eye(3)
            M[rows, n_dq + 3:n_dq + 6] = -skew(by_leg[k] - com)
            M[n_dq:n_dq + 3, f] = np.eye(3)  # sum f = -M g
            M[n_dq + 3:n_dq + 6, f] = skew(by_leg[k] - com)  # sum r x f = 0
        rhs[n_dq:n_dq + 3] = -stiff.mass * G
        x = np.linalg.solve(M, rhs)
        f = x[n_dq + 6:].reshape(g, 3)
        np.testing.assert_allclose(r.forces[ls], f, atol=1e-9 * stiff.mass * 9.81)
        assert r.distribution == "passive" and r.balanced
        # its load factor: 1 / the largest utilisation of the direct solve's forces (each pad's exact gauge, written
        # here) and of its torques -(J^T f + tau_g) against the limits
        gauges = []
        for i, k in enumerate(ls):
            p = pads[k]
            n = stance.normals[list(stance.legs).index(next(x for x in stance.legs if stiff.leg_index(x) == k))]
            N = float(f[i] @ n)
            Tm = float(np.linalg.norm(f[i] - N * n))
            pull = -N / p.pull_off if N < 0 and p.pull_off > 0 else (math.inf if N < -1e-9 else 0.0)
            fr = (Tm - p.friction * N) / p.shear if p.shear > 0 else (math.inf if Tm - p.friction * N > 1e-9 else 0.0)
            gauges.append(max(0.0, pull, fr))
        tau = -tau.copy()
        for i, k in enumerate(ls):
            tau[k] -= J[k].T @ f[i]
        worst = max(max(gauges), float((np.abs(tau) / stiff.torque_limits_per_leg).max()))
        if math.isfinite(worst):
            assert r.load_factor == pytest.approx(1.0 / worst, rel=1e-9)
        else:
            assert r.load_factor == 0.0
        done += 1
        if done == 12:
            break
    assert done >= 10


def test_friction_alone_holds_a_16_degree_floor(model):
    """Pad(0, 0, 0.3) on a 16 deg floor (tan 16 deg < 0.3): the exact cone holds it at any scale with the pads alone,
    the motors then limit it (finite, and it holds); the inscribed pyramid reports that nothing holds."""
    plane = Plane.incline(math.radians(16))
    T, feet = nominal_stance(model, plane)
    stance = Stance.on(plane, {k: feet[k] for k in TETRAPOD})
    Q = model.nominal_robot_q()
    pad = Pad(0.0, 0.0, 0.3)
    exact = solve_contact_forces(model, T, Q, stance, pad=pad, limits=("pads",))
    assert exact.load_factor == math.inf and exact.holds
    motors = solve_contact_forces(model, T, Q, stance, pad=pad)
    assert math.isfinite(motors.load_factor) and motors.holds and motors.binding[1].startswith("theta")
    pyramid = solve_contact_forces(model, T, Q, stance, pad=pad, limits=("pads",), cone="pyramid")
    assert pyramid.load_factor == 0.0 and not pyramid.holds


def test_directional_pads_cannot_hang_a_tetrapod_from_a_ceiling(model):
    """The default pad made directional, with the motors: a tetrapod under a 135 deg and a 180 deg surface holds
    less than its weight (spiders hang by opposing legs pulling; four feet pulling inward are not enough here), where
    the isotropic pad holds it."""
    for sigma in (135, 180):
        plane = Plane.incline(math.radians(sigma))
        T, feet = nominal_stance(model, plane)
        stance = Stance.on(plane, {k: feet[k] for k in TETRAPOD})
        Q = model.nominal_robot_q()
        d = solve_contact_forces(model, T, Q, stance, pad=DirectionalPad.default())
        i = solve_contact_forces(model, T, Q, stance)
        assert d.load_factor < 1.0 < i.load_factor, (sigma, d.load_factor, i.load_factor)


def test_a_gait_reports_both_distributions_and_the_motor_that_binds(model):
    """The 30 deg walk: the minimax load factor is never below the passive one (minimax is the best split), the
    motors bind somewhere, and the series solves equal one-pose solves."""
    traj = simulate(model, slope=math.radians(30), cycles=1)
    assert traj.statics == StaticsOptions()
    assert (traj.load_factor >= traj.other_load_factor * (1 - 1e-9)).all()
    assert any(b is not None and b[1].startswith("theta") for b in traj.binding)
    solver = ContactForceSolver(model, distribution="passive")
    stances = traj.stances()
    static = solver.solve_series(traj.T_world_body, traj.q, traj.contact, traj.foot, traj.normal)
    loads = traj.inertia
    for t in (0, 40, 90):
        r = solver.solve(traj.T_world_body[t], traj.q[t], stances[t])
        assert r.load_factor == pytest.approx(static.load_factor[t], rel=1e-9)
        # the walk's minimax figure is the dynamic one: Clarabel's SOCP of gravity and the tick's inertial loads
        legs = np.flatnonzero(traj.contact[t])
        lam = reference(model, traj.T_world_body[t], traj.q[t], legs, traj.foot[t, legs], traj.normal[t, legs],
                        [Pad.default()] * len(legs),
                        inertia=(loads.force[t], loads.moment[t], loads.joint_torques[t]))
        assert traj.load_factor[t] == pytest.approx(lam, rel=1e-8), t
    assert abs(traj.load_factor[40] / traj.static_load_factor[40] - 1.0) > 1e-3  # (the inertial loads count there)


def test_bad_statics_settings(model):
    plane = Plane.incline(0.0)
    T, feet = nominal_stance(model, plane)
    stance = Stance.on(plane, {k: feet[k] for k in TETRAPOD})
    Q = model.nominal_robot_q()
    for kw, match in ((dict(limits=("pads", "wheels")), "limits"), (dict(cone="round"), "cone"),
                      (dict(distribution="even"), "distribution"), (dict(pad={"L1": Pad.default()}), "R1")):
        with pytest.raises(ValidationError, match=match):
            solve_contact_forces(model, T, Q, stance, **kw)
    with pytest.raises(ValidationError, match="alpha"):
        DirectionalPad(10.0, math.radians(95), 0.3, 0.3)
    with pytest.raises(ValidationError, match="torque_limits"):
        SpiderModel(torque_limits=np.ones((3, 4)))


def test_cli_directional_pad_and_limits(capsys):
    """``--pad directional`` and ``--limits``: the JSON names the limits, and counting the motors never raises the
    load factor."""
    args = ["statics", "--slope-deg", "90", "--legs", "R1,R3,L2,L4", "--format", "json", "--pad", "directional"]
    assert main(args) == 0
    import json

    both = json.loads(capsys.readouterr().out)
    assert main([*args, "--limits", "pads"]) == 0
    pads = json.loads(capsys.readouterr().out)
    assert both["limits"] == ["pads", "motors"] and pads["limits"] == ["pads"]
    assert both["load_factor"] <= pads["load_factor"] * (1 + 1e-12)
    assert main([*args, "--pad-pull-off", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("spidersym: error:") and "pull-off" in err[0]


@pytest.mark.parametrize("slope_deg", [0, 90, 135])  # (90 and 135: the walks test_gait asks of too)
def test_the_posture_search_predicts_its_run_and_never_loses(model, slope_deg, walked):
    """``posture="hold"``: the figure the search reports is the run's own worst tick, exactly; it is never below the
    nominal posture's run; the chosen tilt keeps the body plate's rim above its half-thickness."""
    nominal = walked(slope=math.radians(slope_deg), cycles=1, dt=0.02)
    hold = walked(slope=math.radians(slope_deg), cycles=1, dt=0.02, posture="hold")
    p = hold.posture
    assert p.min_load_factor == hold.load_factor.min()
    assert p.nominal_min_load_factor == pytest.approx(nominal.load_factor.min(), rel=1e-12)
    assert hold.load_factor.min() >= nominal.load_factor.min()
    tilt = math.acos(math.cos(p.tilt[0]) * math.cos(p.tilt[1]))
    assert p.height - model.len_hip * math.sin(tilt) >= 0.005 - 1e-12
    assert hold.plan.params.body_tilt == p.tilt and 0 < p.probes <= 60


def test_a_directional_pad_names_the_row_it_breaks_and_needs_a_direction_across_the_normal(model):
    """Passive forces on a floor push some directional pad against its grain with too little normal force: the load
    factor is 0 and the binding limit names that row (not "shear"); a fixed direction along the normal is refused."""
    plane = Plane.incline(0.0)
    T, feet = nominal_stance(model, plane)
    stance = Stance.on(plane, {k: feet[k] for k in TETRAPOD})
    r = solve_contact_forces(model, T, model.nominal_robot_q(), stance, pad=DirectionalPad.default(), distribution="passive")
    assert r.load_factor == 0.0 and r.binding[1] in ("adhesion", "friction", "lateral_friction")
    with pytest.raises(ValidationError, match="no distal direction"):
        solve_contact_forces(model, T, model.nominal_robot_q(), stance, pad=DirectionalPad(10.0, 0.2, 0.3, 0.3, (0.0, 0.0, 1.0)))


def test_per_leg_torque_limits_walk_and_export(model, tmp_path):
    """Torque limits of shape (n_legs, 4): one weak leg binds the statics at a lower load factor, and the URDF carries
    each leg's own efforts back."""
    from spidersym.export import model_from_urdf, to_urdf

    limits = np.full((8, 4), 0.25)
    limits[model.leg_index("L2")] = 0.05
    weak = SpiderModel(torque_limits=limits)
    plane = Plane.incline(math.radians(30))
    T, feet = nominal_stance(weak, plane)
    stance = Stance.on(plane, {k: feet[k] for k in TETRAPOD})
    r = solve_contact_forces(weak, T, weak.nominal_robot_q(), stance)
    full = solve_contact_forces(model, T, model.nominal_robot_q(), stance)
    assert r.load_factor < full.load_factor and r.binding[0] == "L2" and r.binding[1].startswith("theta")
    path = tmp_path / "weak.urdf"
    path.write_text(to_urdf(weak))
    back = model_from_urdf(path.read_text())
    np.testing.assert_array_equal(back.torque_limits_per_leg, limits)
