"""Statics: contact forces and load factor against an independent LP, hand cases, torques by virtual work, the
equilibrium, the QP solvers (C, its NumPy twin, qpsolvers backends, a KKT certificate), the approach factor, bad
inputs and the CLI."""

import json
import math
import warnings

import numpy as np
import pytest
import qpsolvers
from conftest import TOL_FD
from scipy.optimize import linprog, lsq_linear

from spidersym import ContactError, Plane, SolverError, SpiderModel, ValidationError
from spidersym.backends import NumpyBackend
from spidersym.backends.accelerators import accelerators
from spidersym.cli import main
from spidersym.kinematics import nominal_stance, robot_ik
from spidersym.optimize import Status, solve_body_pose
from spidersym.pose import retract, so3_exp
from spidersym.stance import Stance
from spidersym.statics import EPS, Pad, PadRows, approach_factor, build_programs
from spidersym.statics import solve_contact_forces as _solve
from spidersym.surfaces import contact_rotation

#: These tests check the documented option of a fixed inscribed pyramid with the pads alone (the exact cone, the
#: motors, directional pads and the passive split are checked in test_statics_truth.py).
PYRAMID = {"cone": "pyramid", "limits": ("pads",)}


def solve_contact_forces(*args, **kw):
    return _solve(*args, **{**PYRAMID, **kw})


def pyramid_gauge(f, frame, pull, shear, mu, facets=8):
    """The solver's gauge of the inscribed pyramid, for one force f (1, 3) in frame (1, 3, 3)."""
    rows = PadRows.of([Pad(float(pull[0]), float(shear[0]), float(mu[0]))], frame[None], None, None, "pyramid", facets)
    return rows.gauges(f[None], np.zeros(1))[0]


MODEL_HEIGHT = SpiderModel.default().nominal_height

#: Gravity of the conventions [m/s^2] and the tetrapod R1, R3, L2, L4 by index.
G = np.array([0.0, 0.0, -9.81])
TETRAPOD = (7, 5, 1, 3)
C8 = math.cos(math.pi / 8)


# ---------------------------------------------------------------- independent computations
def skew(r):
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def links(model, leg, q, T):
    """(masses, world midpoints) of a leg's femur (hip-knee), tibia (knee-P4) and metatarsus (P4-foot)."""
    hip, knee, p4, foot = model.leg_points(leg, q) @ T[:3, :3].T + T[:3, 3]
    return model.link_masses, ((hip + knee) / 2, (knee + p4) / 2, (p4 + foot) / 2)


def centre_of_mass(model, T, Q):
    """The body's mass at its origin plus every link's at its midpoint, over the total mass [m]."""
    acc = model.body_mass * T[:3, 3]
    for k in range(model.n_legs):
        masses, mids = links(model, k, Q[k], T)
        acc = acc + sum(m * c for m, c in zip(masses, mids))
    return acc / model.mass


def foot_world(model, leg, q, T):
    return T[:3, :3] @ model.leg_fk(leg, q)[:3, 3] + T[:3, 3]


def central_jacobian(fun, q, h=1e-6):
    """d fun / d q by central differences, fun returning an array (or a scalar)."""
    cols = []
    for j in range(len(q)):
        dq = np.zeros(len(q))
        dq[j] = h
        cols.append((np.asarray(fun(q + dq)) - np.asarray(fun(q - dq))) / (2 * h))
    return np.stack(cols, axis=-1)


def approach_deg(model, leg, q, T, normal):
    """The approach angle of a foot [deg]: asin(-a . n), a the foot's approach vector (x of frame 4)."""
    a = T[:3, :3] @ model.leg_fk(leg, q)[:3, 0]
    return math.degrees(math.asin(-a @ normal))


def lp_load_factor(points, frames, caps, com, weight, facets, factor):
    """max lambda s.t. sum f_i + lambda W = 0, sum (p_i - c) x f_i = 0, and each f_i in the pyramid
    n.f >= -P, u_k . (t1.f, t2.f) <= factor (S + mu n.f) (u_k at 2 pi k / facets), by HiGHS.

    Returns (lambda, f (g, 3)); lambda = inf where the LP is unbounded."""
    g = len(points)
    nv = 3 * g + 1
    A_eq = np.zeros((6, nv))
    for i in range(g):
        A_eq[:3, 3 * i : 3 * i + 3] = np.eye(3)
        A_eq[3:, 3 * i : 3 * i + 3] = skew(points[i] - com)
    A_eq[:3, -1] = weight
    ang = 2 * np.pi * np.arange(facets) / facets
    u = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    A_ub = np.zeros((g * (facets + 1), nv))
    b_ub = np.zeros(g * (facets + 1))
    for i, (P, S, mu) in enumerate(caps):
        t1, t2, n = frames[i][:, 0], frames[i][:, 1], frames[i][:, 2]
        r0 = i * (facets + 1)
        A_ub[r0, 3 * i : 3 * i + 3], b_ub[r0] = -n, P
        A_ub[r0 + 1 : r0 + 1 + facets, 3 * i : 3 * i + 3] = u[:, :1] * t1 + u[:, 1:] * t2 - factor * mu * n
        b_ub[r0 + 1 : r0 + 1 + facets] = factor * S
    c = np.zeros(nv)
    c[-1] = -1.0
    res = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=np.zeros(6), bounds=[(None, None)] * (3 * g) + [(0, None)],
                  method="highs", options={"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10})
    if res.status == 3:
        return math.inf, None
    assert res.status == 0, res.message
    return -res.fun, res.x[:-1].reshape(g, 3)


def gauge(pull, excess, P, S, tol):
    """max(0, pull / P, excess / S), a zero capacity exceeded by at most tol [N] (rounding) counting as met."""
    a = pull / P if P > 0 else (math.inf if pull > tol else 0.0)
    b = excess / S if S > 0 else (math.inf if excess > tol else 0.0)
    return max(0.0, a, b)


def pyramid_utilisation(f, frame, P, S, mu, facets=8, tol=0.0):
    """The gauge of the inscribed pyramid, written out: max(0, -N/P, max_k (u_k.T - c mu N) / (c S))."""
    N = f @ frame[:, 2]
    T = np.array([f @ frame[:, 0], f @ frame[:, 1]])
    c = math.cos(math.pi / facets)
    ang = 2 * np.pi * np.arange(facets) / facets
    excess = max(math.cos(a) * T[0] + math.sin(a) * T[1] for a in ang) - c * mu * N
    return gauge(-N, excess / c, P, S, tol / c)


def cone_utilisation(N, T, P, S, mu, tol=0.0):
    """The gauge of the exact pad set N >= -P, |T| <= S + mu N."""
    return gauge(-N, T - mu * N, P, S, tol)


def random_cases(model, rng, attempts: int = 40):
    """``(attempt, random_stance(...), random_pads(...))`` of each of ``attempts`` tries whose pose solve is optimal (a
    rough, tilted surface every other try)."""
    for attempt in range(attempts):
        case = random_stance(model, rng, tilted=attempt % 2 == 1)
        if case is not None:
            yield attempt, case, random_pads(model, rng, case[3])


def random_stance(model, rng, *, tilted=False):
    """A random stance near nominal: slope 0-180 deg, 4 to 8 of the nominal feet, the body pose solved near a
    perturbed target; with ``tilted`` each foot's normal turned by a random rotation (about 16 deg rms, a rough surface). Returns
    (T, Q, stance, legs (g,) in the stance's order, normals (g, 3)), or None where the pose solve is not optimal."""
    sigma = float(rng.choice([0.0, math.pi / 2, math.pi])) if rng.random() < 0.15 else rng.uniform(0.0, math.pi)
    plane = Plane.incline(sigma)
    T0, feet = nominal_stance(model, plane)
    legs = [int(k) for k in rng.permutation(8)[: int(rng.integers(4, 9))]]
    xi = np.concatenate([rng.normal(0.0, 0.004, 3), rng.normal(0.0, 0.03, 3)])
    res = solve_body_pose(model, retract(T0, xi), {k: feet[k] for k in legs}, substrate=plane, q0=model.nominal_robot_q())
    if res.status is not Status.OPTIMAL:
        return None
    normals = np.tile(plane.n, (len(legs), 1))
    if tilted:
        normals = np.array([so3_exp(rng.normal(size=3) * math.radians(10)) @ n for n in normals])
        normals = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    keys = [model.leg_names[k] if rng.random() < 0.5 else k for k in legs]  # by name or by index, shuffled
    stance = Stance.of({key: feet[k] for key, k in zip(keys, legs)}, {key: n for key, n in zip(keys, normals)})
    return res.T_world_body, res.q, stance, legs, normals


def random_pads(model, rng, legs):
    """One pad for all, or one per foot (by name); capacities sometimes exactly zero."""
    def pad():
        zero = rng.random(3) < 0.15
        return Pad(0.0 if zero[0] else rng.uniform(0.1, 4.0), 0.0 if zero[1] else rng.uniform(0.1, 12.0),
                   0.0 if zero[2] else rng.uniform(0.05, 0.9))

    if rng.random() < 0.3:
        p = pad()
        return p, {k: p for k in legs}
    pads = {k: pad() for k in legs}
    return {model.leg_names[k]: p for k, p in pads.items()}, pads


@pytest.fixture(params=["c", "numpy"])
def backend(request, model):
    if request.param == "numpy":
        return NumpyBackend(model)
    if model.backend.kind != "c":
        pytest.skip("the C backend is not available here")
    return model.backend


def tetrapod(model, sigma, pad=None, legs=TETRAPOD, **kw):
    plane = Plane.incline(sigma)
    T, feet = nominal_stance(model, plane)
    stance = Stance.on(plane, {k: feet[k] for k in legs})
    return solve_contact_forces(model, T, model.nominal_robot_q(), stance, pad=pad, **kw), feet, T


# ---------------------------------------------------------------- 1. against an independent LP
def test_load_factor_equals_an_independent_lp_and_is_bracketed_by_the_cone(model, rng):
    """The package's load factor (K = 8 inscribed pyramid, regularised QP) against HiGHS on the LP written here.

    Tolerance: the QP minimises s + eps/2 (|phi|^2 + s^2) (phi = f / W), so at its optimum s_qp <= s* + eps/2
    (|phi*|^2 + s*^2) for any LP optimum phi* (here HiGHS's, phi* = f_lp / (lambda W)), and the forces it returns
    have a gauge between s* and s_qp: 0 <= 1/lf - 1/lambda <= eps/2 (|phi*|^2 + s*^2), plus 1e-9 of rounding.

    Bracket: the K-facet polygon u_k.T <= cos(pi/K) r has its vertices on the circle of radius r, so
    K8 inside the cone inside the circumscribed 256-gon (u.T <= r): lf <= upper; and the K8 polygon contains its
    inscribed circle (radius cos(pi/8) r), which contains the 256-gon inscribed in it: lower <= lf. (The K8
    polygon is NOT inside the inscribed 256-gon: its vertices lie on facet normals of that one, where it reaches
    only cos(pi/256) r; so lf may exceed the inscribed 256-facet value.)"""
    weight = model.mass * G
    W = float(np.linalg.norm(weight))
    numpy_backend = NumpyBackend(model)
    done, kinds = 0, set()
    for attempt in range(90):
        case = random_stance(model, rng, tilted=attempt % 3 == 2)
        if case is None:
            continue
        T, Q, stance, legs, normals = case
        pad_arg, pads = random_pads(model, rng, legs)
        r = solve_contact_forces(model, T, Q, stance, pad=pad_arg)
        points = np.array([foot_world(model, k, Q[k], T) for k in legs])  # = the stance points within 1e-6 m
        np.testing.assert_allclose(points, stance.points, atol=1e-6)
        points = stance.points
        frames = contact_rotation(normals)  # each leg's own frame, in this test's leg order
        com = centre_of_mass(model, T, Q)
        np.testing.assert_allclose(r.com, com, atol=1e-12)
        caps = [(pads[k].pull_off, pads[k].shear, pads[k].friction) for k in legs]
        lam, f_lp = lp_load_factor(points, frames, caps, com, weight, 8, C8)
        if math.isinf(lam):
            assert r.load_factor == math.inf and r.holds and r.binding is None, (attempt, r.load_factor)
            kinds.add("unlimited")
        elif lam <= 1e-12:
            assert r.load_factor == 0.0 and not r.balanced and not r.holds, (attempt, r.load_factor)
            kinds.add("nothing holds")
        else:
            s_lp, s = 1.0 / lam, 1.0 / r.load_factor
            phi = f_lp / (lam * W)
            bound = EPS / 2 * (float(np.sum(phi**2)) + s_lp**2)
            assert -1e-9 * s_lp <= s - s_lp <= bound + 1e-9 * s_lp, (attempt, s, s_lp, bound)
            # and the 1e-6 asked for (the bound exceeds it only for lambda >~ 100; for eps small enough the
            # regularised solution is an LP optimum, so measured differences are rounding, ~1e-10)
            assert r.load_factor == pytest.approx(lam, rel=1e-6)
            kinds.add("holds" if lam >= 1 else "slips")
        lower, _ = lp_load_factor(points, frames, caps, com, weight, 256, C8 * math.cos(math.pi / 256))
        upper, _ = lp_load_factor(points, frames, caps, com, weight, 256, 1.0)
        assert lower * (1 - 1e-7) - 1e-12 <= r.load_factor <= upper * (1 + 1e-7), (attempt, lower, r.load_factor, upper)
        if attempt % 5 == 0:  # the NumPy twin gives the same statics
            rn = solve_contact_forces(model, T, Q, stance, pad=pad_arg, backend=numpy_backend)
            assert rn.load_factor == pytest.approx(r.load_factor, rel=1e-9) or rn.load_factor == r.load_factor
            np.testing.assert_allclose(rn.forces, r.forces, atol=1e-8 * W)
        done += 1
        if done == 60:
            break
    assert done >= 50
    assert {"unlimited", "holds", "slips"} <= kinds, kinds


def test_pyramid_gauge_is_inscribed_in_the_exact_pad(rng):
    """The 8-facet gauge is never below the exact cone's (Pad.utilisation, itself the formula written here), equals
    it for tangential forces along the polygon's vertices (pi/8 + k pi/4) and is (|T| - c mu N) / (c S), c = cos(pi/8),
    along its facet normals (k pi/4)."""
    frame = contact_rotation(np.array([0.0, 0.0, 1.0]))
    for _ in range(300):
        pad = Pad(rng.uniform(0.1, 3), rng.uniform(0.1, 10), rng.uniform(0, 1))
        N, Tm, ang = rng.normal() * 3, abs(rng.normal()) * 5, rng.uniform(0, 2 * np.pi)
        f = N * frame[:, 2] + Tm * (math.cos(ang) * frame[:, 0] + math.sin(ang) * frame[:, 1])
        exact = cone_utilisation(N, Tm, pad.pull_off, pad.shear, pad.friction)
        assert float(pad.utilisation(N, Tm)) == pytest.approx(exact, rel=1e-12, abs=1e-15)
        args = (np.array([pad.pull_off]), np.array([pad.shear]), np.array([pad.friction]))
        gauge = float(pyramid_gauge(f[None], frame[None], *args)[0])
        assert gauge >= exact - 1e-12
        assert gauge == pytest.approx(pyramid_utilisation(f, frame, pad.pull_off, pad.shear, pad.friction), rel=1e-12, abs=1e-15)
        vertex = math.pi / 8 + math.pi / 4 * rng.integers(8)  # max_k u_k.T = cos(pi/8) |T| there
        f = N * frame[:, 2] + Tm * (math.cos(vertex) * frame[:, 0] + math.sin(vertex) * frame[:, 1])
        assert float(pyramid_gauge(f[None], frame[None], *args)[0]) == pytest.approx(exact, rel=1e-12, abs=1e-15)
        facet = math.pi / 4 * rng.integers(8)  # max_k u_k.T = |T| there
        f = N * frame[:, 2] + Tm * (math.cos(facet) * frame[:, 0] + math.sin(facet) * frame[:, 1])
        expected = max(0.0, -N / pad.pull_off, (Tm - C8 * pad.friction * N) / (C8 * pad.shear))
        assert float(pyramid_gauge(f[None], frame[None], *args)[0]) == pytest.approx(expected, rel=1e-12, abs=1e-15)


# ---------------------------------------------------------------- 2. hand cases
def test_ceiling_tetrapod_pulls_a_quarter_weight_each(model, backend):
    """On a ceiling, four feet symmetric about the centre of mass each pull m g / 4; the pull-off binds at
    load factor 4 P / (m g)."""
    pad = Pad(2.0, 10.0, 0.3)
    r, feet, T = tetrapod(model, math.pi, pad, backend=backend)
    W = model.mass * 9.81
    com = centre_of_mass(model, T, model.nominal_robot_q())
    np.testing.assert_allclose(com[:2], 0.0, atol=1e-12)  # on the axis through the feet's centroid
    np.testing.assert_allclose(feet[list(TETRAPOD), :2].mean(axis=0), 0.0, atol=1e-12)
    np.testing.assert_allclose(r.normal[list(TETRAPOD)], -W / 4, atol=1e-9)
    np.testing.assert_allclose(r.shear[list(TETRAPOD)], 0.0, atol=1e-9)
    np.testing.assert_allclose(r.forces[list(TETRAPOD)], np.tile([0.0, 0.0, W / 4], (4, 1)), atol=1e-9)  # the ceiling holds it up
    swing = [k for k in range(8) if k not in TETRAPOD]
    assert np.all(r.forces[swing] == 0.0) and np.all(r.normal[swing] == 0.0)
    assert r.load_factor == pytest.approx(4 * pad.pull_off / W, rel=1e-9)
    assert r.holds and r.binding[1] == "pull_off" and r.binding[0] in ("R1", "R3", "L2", "L4")
    assert set(r.stance) == {"R1", "R3", "L2", "L4"}


def test_wall_upper_feet_pull_lower_feet_press(model, backend):
    """On a wall the weight's moment about the wall is held by a couple: the feet above the centre of mass pull,
    the feet below press."""
    r, feet, T = tetrapod(model, math.pi / 2, backend=backend)
    z = feet[list(TETRAPOD), 2]
    com = centre_of_mass(model, T, model.nominal_robot_q())
    assert (z > com[2] + 0.01).sum() == 2 and (z < com[2] - 0.01).sum() == 2  # two above, two below
    N = r.normal[list(TETRAPOD)]
    assert np.all(N[z > com[2]] < -1e-3) and np.all(N[z < com[2]] > 1e-3), (z, N)
    assert N.sum() == pytest.approx(0.0, abs=1e-9)  # gravity has no normal component on a wall


def test_weak_pull_off_on_a_ceiling_slips_at_pull_off(model, backend):
    pad = Pad(1.0, 10.0, 0.3)
    r, _, _ = tetrapod(model, math.pi, pad, backend=backend)
    assert r.load_factor == pytest.approx(4 * pad.pull_off / (model.mass * 9.81), rel=1e-9) and r.load_factor < 1
    assert not r.holds and r.balanced and r.binding[1] == "pull_off"


def test_frictionless_wall_slips_at_shear(model, backend):
    """A wall, no friction, isotropic weak pads: each foot carries m g / 4 uphill, along a facet normal of the
    8-facet pyramid (the contact frame's x is uphill), so the load factor is 4 cos(pi/8) S / (m g)."""
    pad = Pad(1.0, 1.0, 0.0)
    r, _, _ = tetrapod(model, math.pi / 2, pad, backend=backend)
    assert r.load_factor == pytest.approx(4 * C8 * pad.shear / (model.mass * 9.81), rel=1e-9) and r.load_factor < 1
    assert not r.holds and r.binding[1] == "shear"
    np.testing.assert_allclose(r.utilisation[list(TETRAPOD)], 1 / r.load_factor, rtol=1e-9)  # all four at the limit


def test_friction_binds_on_an_incline(model, backend):
    """A 30 deg incline, friction 0.5 (cos(pi/8) 0.5 < tan 30 deg: friction alone cannot hold) and a small shear:
    the binding foot's tangential capacity is mostly friction. On a plane sum N = W cos(sigma), so summing the
    uphill facet u_0.T_i <= c (mu N_i + s S) over the four feet gives s >= (W sin - c mu W cos) / (4 c S), attained
    (each foot at its limit, lateral components free to balance the yaw moment)."""
    sigma, W = math.radians(30), model.mass * 9.81
    for shear, holds in ((0.5, True), (0.05, False)):
        pad = Pad(10.0, shear, 0.5)
        r, _, _ = tetrapod(model, sigma, pad, backend=backend)
        expected = 4 * C8 * shear / (W * (math.sin(sigma) - C8 * pad.friction * math.cos(sigma)))
        assert r.load_factor == pytest.approx(expected, rel=1e-9) and r.holds == holds
        assert r.binding[1] == "friction"
        k = model.leg_index(r.binding[0])
        assert pad.friction * r.normal[k] > shear / r.load_factor  # mu N > s S at the binding foot


def test_friction_alone_unlimited_or_nothing(model, backend):
    """Pads with no pull-off and no shear, only friction: a shallow incline (tan 10 deg < cos(pi/8) 0.5) holds at
    any load (unlimited, nothing binds); a steep one (tan 40 deg > 0.5) holds at none (load factor 0)."""
    pad = Pad(0.0, 0.0, 0.5)
    r, _, _ = tetrapod(model, math.radians(10), pad, backend=backend)
    assert r.load_factor == math.inf and r.holds and r.binding is None and r.balanced
    np.testing.assert_allclose(r.utilisation[list(TETRAPOD)], 0.0, atol=0)
    r, _, _ = tetrapod(model, math.radians(40), pad, backend=backend)
    assert r.load_factor == 0.0 and not r.holds and not r.balanced and r.binding is None


def test_frictionless_floor_holds_by_pressing(model, backend):
    """Pads with no capacity at all on a level floor: the weight is purely normal, pressing holds it at any load
    (a regression: rounding of a zero capacity used to give a load factor of 0)."""
    r, _, _ = tetrapod(model, 0.0, Pad(0.0, 0.0, 0.0), backend=backend)
    assert r.load_factor == math.inf and r.holds and r.balanced
    np.testing.assert_allclose(r.normal[list(TETRAPOD)], model.mass * 9.81 / 4, atol=1e-9)


def test_facing_feet_are_not_squeezed_without_bound(model, backend):
    """Feet on facing surfaces (a chimney: normals horizontal, towards the body) with friction hold at any load;
    the forces stay those of the weight, not a squeeze the size of 1/eps (a regression)."""
    plane = Plane.floor()
    T, feet = nominal_stance(model, plane)
    normals = {}
    for k in TETRAPOD:
        v = -feet[k] * np.array([1.0, 1.0, 0.0])
        normals[k] = v / np.linalg.norm(v)
    stance = Stance.of({k: feet[k] for k in TETRAPOD}, normals)
    W = model.mass * 9.81
    r = solve_contact_forces(model, T, model.nominal_robot_q(), stance, pad=Pad(2.0, 10.0, 0.3), backend=backend)
    assert r.load_factor == math.inf and r.binding is None
    assert np.abs(r.forces).max() < W
    r = solve_contact_forces(model, T, model.nominal_robot_q(), stance, pad=Pad(0.0, 0.0, 0.0), backend=backend)
    assert r.load_factor == 0.0 and not r.balanced  # frictionless vertical walls hold nothing


# ---------------------------------------------------------------- 3. torques by virtual work
def test_torques_against_virtual_work(model, rng, backend):
    """contact_torques = J^T f with J the world foot Jacobian by central differences; the motors' torques
    balance contact and gravity: tau + J^T f + dU/dq = 0, U = sum_k m_k g . c_k over the leg's links."""
    checked = 0
    while checked < 3:
        case = random_stance(model, rng)
        if case is None:
            continue
        T, Q, stance, legs, _ = case
        r = solve_contact_forces(model, T, Q, stance, backend=backend)
        if not r.balanced:
            continue
        for k in range(model.n_legs):
            J = central_jacobian(lambda q, k=k, T=T: foot_world(model, k, q, T), Q[k])
            jtf = J.T @ r.forces[k]
            np.testing.assert_allclose(r.contact_torques[k], jtf, atol=TOL_FD * max(1e-3, np.abs(jtf).max()))

            def work(q, k=k, T=T):
                masses, mids = links(model, k, q, T)
                return sum(m * G @ c for m, c in zip(masses, mids))

            dU = central_jacobian(work, Q[k])
            residual = r.torques[k] + jtf + dU
            np.testing.assert_allclose(residual, 0.0, atol=TOL_FD * max(1e-3, np.abs(dU).max(), np.abs(jtf).max()))
            if k not in legs:
                assert np.all(r.contact_torques[k] == 0.0)
        np.testing.assert_allclose(r.torque_utilisation, np.abs(r.torques) / np.array(model.torque_limits), rtol=1e-15)
        assert r.peak_torque == np.abs(r.torques).max()
        checked += 1


# ---------------------------------------------------------------- 4. equilibrium
def test_equilibrium_and_utilisation(model, rng, backend):
    """Force and moment balance about the reported centre of mass to 1e-9 N and N m; normal and shear are the
    force's components; utilisation is the inscribed pyramid's gauge (written here), never below the exact cone's;
    held pads within 1 + 1e-9; max utilisation = 1 / load factor."""
    weight = model.mass * G
    W = model.mass * 9.81
    done = 0
    for _, (T, Q, stance, legs, normals), (pad_arg, pads) in random_cases(model, rng):
        r = solve_contact_forces(model, T, Q, stance, pad=pad_arg, backend=backend)
        swing = [k for k in range(8) if k not in legs]
        assert np.all(r.forces[swing] == 0.0) and np.all(r.utilisation[swing] == 0.0)
        if not r.balanced:
            assert r.load_factor == 0.0 and not r.holds
            continue
        f = r.forces[legs]
        np.testing.assert_allclose(f.sum(axis=0) + weight, 0.0, atol=1e-9)
        np.testing.assert_allclose(np.cross(stance.points - r.com, f).sum(axis=0), 0.0, atol=1e-9)
        frames = contact_rotation(normals)
        for i, k in enumerate(legs):
            N = f[i] @ normals[i]
            assert r.normal[k] == pytest.approx(N, abs=1e-12)
            assert r.shear[k] == pytest.approx(np.linalg.norm(f[i] - N * normals[i]), abs=1e-12)
            p = pads[k]
            tol = 1e-9 * max(W, np.abs(f).max())  # a zero capacity met to the solver's rounding
            mine = pyramid_utilisation(f[i], frames[i], p.pull_off, p.shear, p.friction, tol=tol)
            assert math.isfinite(mine)
            assert r.utilisation[k] == pytest.approx(mine, rel=1e-9, abs=1e-9)
            assert r.utilisation[k] >= cone_utilisation(N, r.shear[k], p.pull_off, p.shear, p.friction, tol) - 1e-9
        largest = r.utilisation[legs].max()
        if math.isinf(r.load_factor):
            assert largest <= 1e-12 and r.binding is None
        else:
            assert largest == pytest.approx(1.0 / r.load_factor, rel=1e-12)
            # the binding foot: the first in stance order within 1e-9 (relative) of the most utilised
            tied = [k for k in sorted(legs) if r.utilisation[k] >= largest * (1 - 1e-9)]
            assert model.leg_index(r.binding[0]) == tied[0]
        assert r.holds == (r.load_factor >= 1.0)
        if r.holds:
            assert np.all(r.utilisation <= 1 + 1e-9)
        done += 1
    assert done >= 25


def test_stance_order_and_leg_names_do_not_matter(model, rng):
    """The same feet listed in another order, by names instead of indices, on per-foot normals: the same statics."""
    plane = Plane.incline(math.radians(70))
    T, feet = nominal_stance(model, plane)
    legs = [0, 2, 3, 5, 6]
    normals = {k: so3_exp(rng.normal(size=3) * 0.2) @ plane.n for k in legs}
    pads = {k: Pad(rng.uniform(0.5, 3), rng.uniform(1, 10), rng.uniform(0, 0.8)) for k in legs}
    a = solve_contact_forces(model, T, model.nominal_robot_q(), Stance.of({k: feet[k] for k in legs}, normals), pad=pads)
    order = [5, 0, 6, 3, 2]
    names = {model.leg_names[k]: feet[k] for k in order}
    b = solve_contact_forces(model, T, model.nominal_robot_q(),
                             Stance.of(names, {model.leg_names[k]: normals[k] for k in order}),
                             pad={model.leg_names[k]: pads[k] for k in order})
    np.testing.assert_allclose(b.forces, a.forces, atol=1e-12)
    assert b.load_factor == pytest.approx(a.load_factor, rel=1e-12) and b.binding == a.binding
    for k in legs:  # the normals are each foot's own
        assert a.normal[k] == pytest.approx(a.forces[k] @ normals[k] / np.linalg.norm(normals[k]), abs=1e-12)


# ---------------------------------------------------------------- 5. solvers agree
@pytest.mark.parametrize("solver", ["daqp", "osqp"])
def test_qpsolvers_backends_agree_with_the_exact_solver(model, rng, solver):
    """DAQP (an exact active-set method) matches the distribution; OSQP (ADMM) matches the load factor where it
    converges (the objective is flat in the forces to eps = 1e-6, so ADMM's forces are only near the optimum,
    and it may stop at its iteration limit: then no distribution is returned, see the report)."""
    if solver not in qpsolvers.available_solvers:
        pytest.skip(f"qpsolvers has no {solver} here")
    W = model.mass * 9.81
    compared = total = 0
    while total < 12:
        case = random_stance(model, rng)
        if case is None:
            continue
        T, Q, stance, legs, _ = case
        exact = solve_contact_forces(model, T, Q, stance)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            other = solve_contact_forces(model, T, Q, stance, solver=solver)
        total += 1
        if solver == "osqp" and exact.balanced and not other.balanced:
            continue  # OSQP stopped at its iteration limit
        assert other.balanced == exact.balanced
        if math.isinf(exact.load_factor):
            assert other.load_factor == math.inf
        else:
            assert other.load_factor == pytest.approx(exact.load_factor, rel=1e-7)
        np.testing.assert_allclose(other.forces.sum(axis=0), -model.mass * G, atol=1e-9)
        if solver == "daqp":
            np.testing.assert_allclose(other.forces, exact.forces, atol=1e-7 * W)
            np.testing.assert_allclose(other.torques, exact.torques, atol=1e-7 * W)
        compared += 1
    assert compared >= total // 2


def random_qp(rng, feasible=True):
    nv = int(rng.integers(2, 12))
    meq = int(rng.integers(1, min(6, nv) + 1))
    nin = int(rng.integers(0, 3 * nv))
    C = rng.normal(size=(meq + nin, nv))
    C /= np.linalg.norm(C, axis=1, keepdims=True)
    x0 = rng.normal(size=nv)
    b = C @ x0 - np.concatenate([np.zeros(meq), np.abs(rng.normal(size=nin)) * rng.choice([0.0, 1.0], nin)])
    if not feasible:  # Farkas: a row that is minus a positive combination of inequalities, asking for more
        w = np.abs(rng.normal(size=max(nin, 1)))
        if nin == 0:
            C = np.vstack([C, -C[:1]])
            b = np.concatenate([b, [-b[0] + 0.5]])
            return C, b, meq, rng.normal(size=nv) * 3  # (a·x = b0 and -a·x >= -b0 + 0.5: none)
        v = -(w @ C[meq:])
        scale = np.linalg.norm(v)
        C = np.vstack([C, v / scale])
        b = np.concatenate([b, [(-(w @ b[meq:]) + 0.5) / scale]])
    return C, b, meq, rng.normal(size=nv) * 3


def kkt_check(C, b, d, meq, x, tol=1e-7):
    """x is the minimiser of 1/2 |x|^2 - d.x s.t. C[:meq] x = b, C[meq:] x >= b: primal feasibility, and on the
    active set A, x = the KKT solution d + A^T (A A^T)^-1 (b_A - A d), with multipliers >= 0 on the inequalities."""
    slack = C @ x - b
    np.testing.assert_allclose(slack[:meq], 0.0, atol=1e-12 * max(1.0, np.abs(x).max()))  # met to rounding
    assert slack[meq:].min(initial=0.0) >= -1e-9
    active = np.concatenate([np.arange(meq), meq + np.flatnonzero(slack[meq:] < 1e-8)])
    A = C[active]
    if len(active) <= len(x) and np.linalg.matrix_rank(A) == len(active):  # the KKT solve on the active set
        lam = np.linalg.solve(A @ A.T, b[active] - A @ d)
        np.testing.assert_allclose(x, d + A.T @ lam, atol=tol * max(1.0, np.abs(x).max()))
        assert lam[meq:].min(initial=0.0) >= -tol
    # in general (a degenerate active set too): multipliers, >= 0 on the inequalities, with x - d = A^T lam
    lower = np.concatenate([np.full(meq, -np.inf), np.zeros(len(active) - meq)])
    fit = lsq_linear(A.T, x - d, bounds=(lower, np.inf), method="bvls", tol=1e-14)
    np.testing.assert_allclose(A.T @ fit.x, x - d, atol=tol * max(1.0, np.abs(x - d).max()))


def test_c_qp_identity_against_its_numpy_twin_and_kkt(model, rng):
    """The C solver and the NumPy twin on random QPs: the same answer, a KKT point (feasible ones), None exactly
    where HiGHS finds the constraints infeasible."""
    if model.backend.kind != "c":
        pytest.skip("the C backend is not available here")
    twin = NumpyBackend(model)
    seen = {True: 0, False: 0}
    for i in range(300):
        C, b, meq, d = random_qp(rng, feasible=i % 4 != 3)
        xc = accelerators(model.backend).qp_identity(C, b, d, meq)
        xn = accelerators(twin).qp_identity(C, b, d, meq)
        lp = linprog(np.zeros(C.shape[1]), A_ub=-C[meq:] if len(C) > meq else None, b_ub=-b[meq:] if len(C) > meq else None,
                     A_eq=C[:meq], b_eq=b[:meq], bounds=[(None, None)] * C.shape[1], method="highs")
        feasible = lp.status == 0
        assert lp.status in (0, 2)
        assert (xc is not None) == feasible and (xn is not None) == feasible, (i, lp.status)
        seen[feasible] += 1
        if feasible:
            np.testing.assert_allclose(xc, xn, atol=1e-10 * max(1.0, np.abs(xn).max()))  # twins: the same steps
            kkt_check(C, b, d, meq, xc)
    assert seen[True] > 150 and seen[False] > 50


def test_qp_identity_dependent_equalities_and_the_contact_qp(model, backend, rng):
    """A repeated equality row is met (or, contradicting, infeasible); the statics' own QP gives a KKT point."""
    C = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    d = np.array([3.0, -2.0, 1.0])
    x = accelerators(backend).qp_identity(C, np.array([1.0, 1.0, 0.5]), d, 2)
    np.testing.assert_allclose(x, [1.0, 0.5, 1.0], atol=1e-12)  # x0 = 1 (equality), x1 >= 0.5 active, x2 = d2
    assert accelerators(backend).qp_identity(C, np.array([1.0, 2.0, 0.5]), d, 2) is None
    plane = Plane.incline(math.radians(120))
    T, feet = nominal_stance(model, plane)
    g = len(TETRAPOD)
    com = centre_of_mass(model, T, model.nominal_robot_q())
    rows = PadRows.of([Pad(2.0, 10.0, 0.3)] * g, np.tile(plane.rotation, (1, g, 1, 1)), None, None, "pyramid")
    qp = build_programs(feet[list(TETRAPOD)][None], com[None], model.mass * G, rows)
    x = accelerators(backend).qp_identity(qp.C[0], qp.b[0], qp.d(EPS), 6)
    kkt_check(qp.C[0], qp.b[0], qp.d(EPS), 6, x, tol=1e-9)


# ---------------------------------------------------------------- 6. the approach factor
def test_approach_factor_values():
    def expected(deg):
        x = (deg - 30.0) / 40.0
        return math.cos(math.pi / 2 * x) ** 2 if abs(x) < 1 else 0.0

    for deg, value in ((30, 1.0), (50, 0.5), (70, 0.0), (-10, 0.0), (10, 0.5), (90, 0.0), (-40, 0.0)):
        assert float(approach_factor(math.radians(deg))) == pytest.approx(value, abs=1e-15)
        assert float(approach_factor(math.radians(deg))) == pytest.approx(expected(deg), abs=1e-15)
    betas = np.radians(np.linspace(-30, 90, 49))
    np.testing.assert_allclose(approach_factor(betas), [expected(b) for b in np.degrees(betas)], atol=1e-15)
    pull, shear = Pad(2.0, 8.0, 0.3, approach_factor=True).capacities(math.radians(50))
    assert float(pull) == pytest.approx(1.0) and float(shear) == pytest.approx(4.0)
    assert Pad(2.0, 8.0, 0.3).capacities(math.radians(50)) == (2.0, 8.0)  # off by default


@pytest.mark.parametrize("beta_deg", [30, 50])
def test_approach_factor_scales_the_load_factor(model, beta_deg):
    """All feet at approach angle beta: the factor k scales pull-off and shear, hence the whole pad set
    ({N >= -kP, u.T <= c(kS + mu N)} = k x the set), hence the load factor by k; k = 1 at 30 deg."""
    plane = Plane.incline(math.radians(60))
    T, feet = nominal_stance(model, plane)
    contacts = {k: feet[k] for k in TETRAPOD}
    Q = robot_ik(model, T, contacts, beta=math.radians(beta_deg), normal=plane.n)
    for k in TETRAPOD:
        assert approach_deg(model, k, Q[k], T, plane.n) == pytest.approx(beta_deg, abs=1e-9)
    k_expected = math.cos(math.pi / 2 * (beta_deg - 30) / 40) ** 2
    stance = Stance.on(plane, contacts)
    off = solve_contact_forces(model, T, Q, stance, pad=Pad(2.0, 10.0, 0.3))
    on = solve_contact_forces(model, T, Q, stance, pad=Pad(2.0, 10.0, 0.3, approach_factor=True))
    # each solve within eps/2 |phi|^2 / s of its LP (test 1): far below 1e-6 here
    assert on.load_factor == pytest.approx(k_expected * off.load_factor, rel=1e-6)


# ---------------------------------------------------------------- 7. bad inputs
@pytest.fixture
def floor_case(model):
    plane = Plane.floor()
    T, feet = nominal_stance(model, plane)
    return T, model.nominal_robot_q(), plane, feet


def test_bad_inputs(model, floor_case):
    T, Q, plane, feet = floor_case
    stance = Stance.on(plane, {k: feet[k] for k in TETRAPOD})
    with pytest.raises(ValidationError, match="at least 3"):
        solve_contact_forces(model, T, Q, Stance.on(plane, {0: feet[0], 4: feet[4]}))
    bad = Q.copy()
    bad[2, 1] = np.nan
    with pytest.raises(ValidationError, match="q"):
        solve_contact_forces(model, T, bad, stance)
    for args in ((-1, 1, 0), (1, -1, 0), (1, 1, -0.1), (math.nan, 1, 0)):
        with pytest.raises(ValidationError, match="Pad"):
            Pad(*args)
    with pytest.raises(ContactError, match="from its contact point"):
        solve_contact_forces(model, retract(T, [0.002, 0, 0, 0, 0, 0]), Q, stance)
    with pytest.raises(SolverError, match="not available"):
        solve_contact_forces(model, T, Q, stance, solver="no-such-solver")
    for facets in (2, 0, True, 8.0):
        with pytest.raises(ValidationError, match="facets"):
            solve_contact_forces(model, T, Q, stance, facets=facets)
    with pytest.raises(ValidationError, match="gravity"):
        solve_contact_forces(model, T, Q, stance, gravity=(0.0, 0.0, 0.0))
    with pytest.raises(ValidationError, match="pad"):
        solve_contact_forces(model, T, Q, stance, pad={"L1": (1.0, 1.0, 0.0)})
    with pytest.raises(ValidationError, match="substrate"):
        solve_contact_forces(model, T, Q, {k: feet[k] for k in TETRAPOD})


# ---------------------------------------------------------------- 8. the CLI
def test_cli_statics_ceiling_json(model, capsys):
    code = main(["statics", "--slope-deg", "180", "--legs", "R1,R3,L2,L4", "--format", "json", "--limits", "pads"])
    out = capsys.readouterr().out
    assert code == 0
    data = json.loads(out)
    W = 0.5 * 9.81
    assert set(data["feet"]) == {"R1", "R3", "L2", "L4"}
    for foot in data["feet"].values():
        assert foot["normal_n"] == pytest.approx(-W / 4, abs=1e-9)
        assert foot["shear_n"] == pytest.approx(0.0, abs=1e-9)
    assert data["load_factor"] == pytest.approx(4 * Pad.default().pull_off / W, rel=1e-9)
    assert data["holds"] and not data["unlimited"] and data["binding"]["limit"] == "pull_off"
    assert data["mass_kg"] == 0.5


def test_cli_statics_bad_leg(capsys):
    code = main(["statics", "--slope-deg", "180", "--legs", "R1,R3,L2,X9", "--format", "json"])
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("spidersym: error: ") and "X9" in lines[0]
    assert captured.out == ""


def test_a_body_pose_result_gives_the_statics_of_its_pose(model):
    """``BodyPoseResult.forces`` (default pad) and ``statics(pad=...)``: the forces balance the weight, and a
    weaker pad scales the load factor down by its factor (both capacities halved, friction kept: exactly half
    where pull-off binds)."""
    plane = Plane.incline(np.radians(180))
    T, feet = nominal_stance(model, plane)
    stance = Stance.on(plane, {k: feet[k] for k in (7, 5, 1, 3)})
    result = solve_body_pose(model, T, stance, q0=model.nominal_robot_q(), T0=T)
    f = result.forces
    np.testing.assert_allclose(f.forces.sum(axis=0), [0.0, 0.0, model.mass * 9.81], atol=1e-9)
    weak = result.statics(pad=Pad.default().scaled(0.5))
    assert f.binding[1] == "pull_off"
    assert weak.load_factor == pytest.approx(0.5 * f.load_factor, rel=1e-6)


def test_the_pad_options_reach_the_pads(tmp_path, capsys):
    """``--pad-pull-off/--pad-shear`` at half the default pad's (friction kept): where pull-off binds (a wall), the
    load factor halves exactly, in ``statics`` and in every tick of ``simulate``."""
    def statics(*pad):
        assert main(["statics", "--slope-deg", "90", "--legs", "R1,R3,L2,L4", "--format", "json", "--limits", "pads",
                     *pad]) == 0
        return json.loads(capsys.readouterr().out)

    full, half = statics(), statics("--pad-pull-off", "1", "--pad-shear", "5")
    assert full["binding"]["limit"] == "pull_off"
    assert half["load_factor"] == pytest.approx(0.5 * full["load_factor"], rel=1e-6)
    runs = {}
    for name, pad in (("full", ()), ("half", ("--pad-pull-off", "1", "--pad-shear", "5"))):
        out = tmp_path / name
        assert main(["simulate", "--slope-deg", "90", "--cycles", "1", "--dt", "0.05", "--out", str(out), "--quiet",
                     "--no-figures", "--limits", "pads", *pad]) == 0
        runs[name] = np.load(out / "trajectory.npz")["load_factor"]
    np.testing.assert_allclose(runs["half"], 0.5 * runs["full"], rtol=1e-6)


def test_statics_of_a_pose_given_in_the_substrate_frame(capsys):
    """``--pose ... --frame substrate``: the body 5 mm higher over the wall than nominal holds less (the moment arm
    of gravity grows); a pose out of reach is exit 3 with one line."""
    args = ["statics", "--slope-deg", "90", "--legs", "R1,R3,L2,L4", "--format", "json", "--frame", "substrate",
            "--limits", "pads"]
    h = MODEL_HEIGHT
    assert main([*args, "--pose", "0", "0", str(h), "0", "0", "0"]) == 0
    nominal = json.loads(capsys.readouterr().out)["load_factor"]
    assert main([*args, "--pose", "0", "0", str(h + 0.005), "0", "0", "0"]) == 0
    higher = json.loads(capsys.readouterr().out)["load_factor"]
    assert higher < nominal
    assert main([*args, "--pose", "0", "0", "0.5", "0", "0", "0"]) == 3
    err = capsys.readouterr().err
    assert err.startswith("spidersym: error:") and "out of reach" in err
