"""The statics warm-started: the exact QP solver from a guessed active set (C and its NumPy twin) against the cold
start and a KKT certificate; a solver called pose after pose along a walk against a fresh (cold) solver per pose and
against ``solve_series`` on either backend."""

import math

import numpy as np
import pytest
from test_statics import G, kkt_check, random_cases, random_qp, random_stance

from spidersym import Plane, ValidationError
from spidersym.backends import NumpyBackend
from spidersym.backends.accelerators import accelerators
from spidersym.gait import simulate
from spidersym.stance import Stance
from spidersym.statics import EPS, ContactForceSolver, Pad, PadRows, StaticsOptions, build_programs


@pytest.fixture
def cbackend(model):
    if model.backend.kind != "c":
        pytest.skip("the C backend is not available here")
    return model.backend


def test_qp_warm_start_equals_the_cold_start(model, cbackend, rng):
    """On random QPs: the cold start's own active set is accepted as a guess and gives the cold answer; a random guess
    (a subset of the rows, the true active set perturbed) gives the cold answer too, accepted or not; C and the NumPy
    twin agree on the answer, the active set and whether the guess held; None exactly where the cold start has none."""
    twin = NumpyBackend(model)
    accepted_random = feasible = 0
    for i in range(300):
        C, b, meq, d = random_qp(rng, feasible=i % 4 != 3)
        cold = accelerators(cbackend).qp_identity(C, b, d, meq)
        xc, active, warm = accelerators(cbackend).qp_identity_warm(C, b, d, meq, [])
        assert not warm and (xc is None) == (cold is None)
        xn, active_n, warm_n = accelerators(twin).qp_identity_warm(C, b, d, meq, [])
        assert active_n == active and not warm_n
        if cold is None:
            assert xn is None and active == []
            assert accelerators(cbackend).qp_identity_warm(C, b, d, meq, list(range(min(meq, C.shape[1]))))[0] is None
            continue
        feasible += 1
        np.testing.assert_array_equal(xc, cold)  # no guess: the cold method itself
        scale = max(1.0, np.abs(cold).max())
        x2, active2, warm2 = accelerators(cbackend).qp_identity_warm(C, b, d, meq, active)
        assert warm2 and sorted(active2) == sorted(active)
        np.testing.assert_allclose(x2, cold, atol=1e-9 * scale)
        kkt_check(C, b, d, meq, x2)
        y2, _, wy2 = accelerators(twin).qp_identity_warm(C, b, d, meq, active)
        assert wy2 and np.allclose(y2, x2, atol=1e-10 * scale)
        guess = [j for j in range(len(C)) if rng.random() < 0.5][: C.shape[1]]
        x3, active3, warm3 = accelerators(cbackend).qp_identity_warm(C, b, d, meq, guess)
        np.testing.assert_allclose(x3, cold, atol=1e-9 * scale)
        y3, active3n, wy3 = accelerators(twin).qp_identity_warm(C, b, d, meq, guess)
        assert wy3 == warm3 and sorted(active3n) == sorted(active3)
        np.testing.assert_allclose(y3, x3, atol=1e-10 * scale)
        accepted_random += warm3
    assert 0 < accepted_random < feasible  # (the random guesses are sometimes the optimum's, mostly reach the fallback)


def test_a_guess_that_a_new_row_violates_starts_the_dual_method(model, cbackend, rng):
    """The optimum's active set of a QP, then the same QP with one more row that the optimum violates (a cone's cut):
    the guess is no longer the optimum (not ``warm``) but the dual method starts from it; the answer is the cold one
    (1e-9) and a KKT point, on C and on the NumPy twin alike, and infeasibility is still found."""
    from spidersym.backends.numpy.qp_identity import _guess

    twin = NumpyBackend(model)
    started = infeasible = 0
    for i in range(200):
        C, b, meq, d = random_qp(rng)
        x, active, _ = accelerators(cbackend).qp_identity_warm(C, b, d, meq, [])
        if x is None or not active:
            continue
        row = rng.normal(size=C.shape[1])
        row /= np.linalg.norm(row)
        C2 = np.vstack([C, row])
        b2 = np.append(b, row @ x + (rng.uniform(0.1, 1.0) if i % 5 else 1e3))  # (x violates it; 1e3 may be infeasible)
        if sum(j < meq for j in active) < meq:
            continue  # (a dependent equality left out of the set: no dual start, the next test's case)
        assert _guess(C2, b2, d, meq, active)[0] == 2  # (the dual start is taken: the twin says so, the C mirrors it)
        cold = accelerators(cbackend).qp_identity(C2, b2, d, meq)
        for backend in (cbackend, twin):
            x2, active2, warm = accelerators(backend).qp_identity_warm(C2, b2, d, meq, active)
            assert not warm
            if cold is None:
                assert x2 is None and active2 == []
                continue
            np.testing.assert_allclose(x2, cold, atol=1e-9 * max(1.0, np.abs(cold).max()))
            kkt_check(C2, b2, d, meq, x2)
        started += cold is not None
        infeasible += cold is None
    assert started > 50 and infeasible > 0


def test_a_guess_that_leaves_out_an_equality_is_no_dual_start(model, cbackend, rng):
    """An equality met at a guess only because it lies in the span of two held inequalities (left out of the guess)
    would fail once the dual method drops one of them: such a guess is not a dual start, and the answer is the cold
    one, on C and the NumPy twin."""
    twin = NumpyBackend(model)
    for _ in range(400):
        r1, r2 = (v / np.linalg.norm(v) for v in rng.normal(size=(2, 3)))
        e = (r1 + r2) / np.linalg.norm(r1 + r2)
        extra = rng.normal(size=(2, 3))
        extra /= np.linalg.norm(extra, axis=1, keepdims=True)
        C = np.vstack([e, r1, r2, extra])
        b = C @ rng.normal(size=3) - np.concatenate([[0.0, 0.0, 0.0], np.abs(rng.normal(size=2))])
        d = 3.0 * rng.normal(size=3)
        cold = accelerators(cbackend).qp_identity(C, b, d, 1)
        for backend in (cbackend, twin):
            x, _, warm = accelerators(backend).qp_identity_warm(C, b, d, 1, [1, 2])
            assert (x is None) == (cold is None)
            if cold is not None:
                np.testing.assert_allclose(x, cold, atol=1e-9 * max(1.0, np.abs(cold).max()))
                kkt_check(C, b, d, 1, x)


def test_qp_warm_start_bad_guesses(model, cbackend):
    """A guess with a row out of range or repeated falls back to the cold start; one longer than nv is an error."""
    C = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    d, b = np.array([3.0, -2.0, 1.0]), np.array([1.0, 1.0, 0.5])
    for backend in (cbackend, NumpyBackend(model)):
        for guess in ([7], [2, 2], [-1, 0]):
            x, _, warm = accelerators(backend).qp_identity_warm(C, b, d, 2, guess)
            assert not warm
            np.testing.assert_allclose(x, [1.0, 0.5, 1.0], atol=1e-12)
    for backend in (cbackend, NumpyBackend(model)):  # (the same error from both)
        with pytest.raises(ValidationError, match="at most nv = 3"):
            accelerators(backend).qp_identity_warm(C, b, d, 2, [0, 1, 2, 0])


def test_a_guess_with_an_inactive_row_is_refused(model, cbackend):
    """A guess holding an inequality that the optimum leaves slack is not taken (held, its multiplier is negative):
    the cold answer, the guess refused, no active set."""
    C = np.array([[1.0, 0.0], [0.0, 1.0]])
    d, b = np.array([2.0, 0.0]), np.array([1.0, -1.0])  # min |x|^2/2 - d.x, x0 >= 1, x1 >= -1: x = (2, 0), none active
    for backend in (cbackend, NumpyBackend(model)):
        x, active, warm = accelerators(backend).qp_identity_warm(C, b, d, 0, [0])  # held, x0 = 1: multiplier 1 - 2 = -1
        assert not warm and list(active) == []
        np.testing.assert_allclose(x, [2.0, 0.0], atol=1e-12)


def test_contact_qp_warm_from_a_neighbouring_stance(model, cbackend, rng):
    """The statics' QP of a stance warm-started from its neighbour's (a slightly moved centre of mass): the cold
    answer to 1e-9, a KKT point; the guess mostly holds."""
    held = 0
    for _ in range(40):
        case = random_stance(model, rng, tilted=True)
        if case is None:
            continue
        T, Q, stance, legs, normals = case
        order = np.argsort(legs)
        pts, frames = stance.points[order], stance.frames[order]
        g = len(legs)
        caps = np.full(g, 2.0), np.full(g, 10.0), np.full(g, 0.3)
        com = T[:3, 3] + rng.normal(0.0, 0.005, 3)
        rows = PadRows.of([Pad(*c) for c in zip(*caps)], frames[None], None, None, "pyramid")
        qp1 = build_programs(pts[None], com[None], model.mass * G, rows)
        qp2 = build_programs(pts[None], (com + rng.normal(0.0, 1e-4, 3))[None], model.mass * G, rows)
        C1, b1, C2, b2, d = qp1.C[0], qp1.b[0], qp2.C[0], qp2.b[0], qp1.d(EPS)
        _, active, _ = accelerators(cbackend).qp_identity_warm(C1, b1, d, 6, [])
        cold = accelerators(cbackend).qp_identity(C2, b2, d, 6)
        x, _, warm = accelerators(cbackend).qp_identity_warm(C2, b2, d, 6, active)
        if cold is None:
            assert x is None
            continue
        np.testing.assert_allclose(x, cold, atol=1e-9 * max(1.0, np.abs(cold).max()))
        kkt_check(C2, b2, d, 6, x, tol=1e-8)  # (the check itself cancels d ~ 1/eps: 1e-10 rounding)
        held += warm
    assert held >= 10


def assert_binds(model, binding, utilisation, reference, motors=None, motors_ref=None):
    """``binding`` names a most utilised limit of ``reference`` (pads ``(n,)``, and motors ``(n, 4)`` where they count;
    which of the tied ones: the tie rule's own tests), or is None as nothing binds there."""
    top = max(reference.max(), -np.inf if motors_ref is None else motors_ref.max())
    assert (binding is None) == (not np.isfinite(reference).all() or top <= 1e-12)
    if binding is not None:
        k = model.leg_index(binding[0])
        mine = motors[k, int(binding[1][-1]) - 1] if binding[1].startswith("theta") else utilisation[k]
        assert mine == pytest.approx(top, rel=1e-10)


def assert_same_statics(a, b, W):
    np.testing.assert_allclose(a.forces, b.forces, atol=1e-9 * W)
    np.testing.assert_allclose(a.normal, b.normal, atol=1e-9 * W)
    np.testing.assert_allclose(a.shear, b.shear, atol=1e-9 * W)
    finite = np.isfinite(b.utilisation)
    assert np.array_equal(np.isfinite(a.utilisation), finite)
    np.testing.assert_allclose(a.utilisation[finite], b.utilisation[finite], rtol=1e-10, atol=1e-9)
    assert (a.load_factor == b.load_factor) if math.isinf(b.load_factor) or b.load_factor == 0 else \
        a.load_factor == pytest.approx(b.load_factor, rel=1e-10)
    assert a.balanced == b.balanced and a.holds == b.holds
    np.testing.assert_allclose(a.com, b.com, atol=1e-12)
    np.testing.assert_allclose(a.torques, b.torques, atol=1e-9)
    np.testing.assert_allclose(a.contact_torques, b.contact_torques, atol=1e-9)
    np.testing.assert_allclose(a.torque_utilisation, b.torque_utilisation, atol=1e-8)
    assert a.stance == b.stance


@pytest.mark.parametrize("slope_deg", [90, 135])
def test_pose_after_pose_equals_cold_and_the_series(model, cbackend, slope_deg):
    """Along a walk, one solver called pose after pose (warm) equals a fresh solver per pose (cold), the C series
    (each tick warm from the one before) and the NumPy backend's series."""
    traj = simulate(model, slope=math.radians(slope_deg), cycles=1)
    stances = traj.stances()
    W = model.mass * 9.81
    warm = ContactForceSolver(model)
    series = warm.solve_series(traj.T_world_body, traj.q, traj.contact, traj.foot, traj.normal)
    numpy_series = ContactForceSolver(model, backend=NumpyBackend(model)).solve_series(
        traj.T_world_body, traj.q, traj.contact, traj.foot, traj.normal)
    for name in ("forces", "normal", "shear", "contact_torques", "torques", "com"):
        np.testing.assert_allclose(getattr(series, name), getattr(numpy_series, name), atol=1e-9 * W, err_msg=name)
    np.testing.assert_allclose(series.load_factor, numpy_series.load_factor, rtol=1e-10)
    np.testing.assert_allclose(series.utilisation, numpy_series.utilisation, rtol=1e-10, atol=1e-9)
    assert np.array_equal(series.balanced, numpy_series.balanced)
    for t in range(len(traj.t)):
        assert_binds(model, series.binding[t], series.utilisation[t], numpy_series.utilisation[t],
                     series.torque_utilisation[t], numpy_series.torque_utilisation[t])
    assert series.binding == numpy_series.binding  # (feet tied to rounding: the first in stance order, on both)
    for t in range(0, len(traj.t)):
        r = warm.solve(traj.T_world_body[t], traj.q[t], stances[t], checked=False)
        if t % 7 == 0:
            assert_same_statics(r, ContactForceSolver(model).solve(traj.T_world_body[t], traj.q[t], stances[t]), W)
        np.testing.assert_allclose(r.forces, series.forces[t], atol=1e-9 * W)
        assert r.load_factor == pytest.approx(series.load_factor[t], rel=1e-10)
        assert_binds(model, r.binding, r.utilisation, series.utilisation[t], r.torque_utilisation,
                     series.torque_utilisation[t])
        np.testing.assert_allclose(r.torques, series.torques[t], atol=1e-9)


@pytest.mark.parametrize("backend_kind", ["c", "numpy"])
def test_feet_tied_to_rounding_name_the_first_stance_foot(model, cbackend, backend_kind):
    """On the 30 deg incline with the pads alone (the inscribed pyramid) the supporting tetrapod's four feet tie (to
    1e-15): the binding foot is the first of them in stance order (leg index), the walk's own statics, the series and
    one pose alike, on either backend."""
    pads_only = StaticsOptions(limits=("pads",), cone="pyramid")
    # (the timing as given: tick 20 is in the first swing, the tetrapod A supporting)
    traj = simulate(model, slope=math.radians(30), cycles=1, statics=pads_only, rate_limited=False)
    backend = cbackend if backend_kind == "c" else NumpyBackend(model)
    series = pads_only.solver(model, None, backend).solve_series(traj.T_world_body, traj.q, traj.contact, traj.foot,
                                                                    traj.normal)
    tied = 0
    for t in range(len(traj.t)):
        u = series.utilisation[t]
        if series.binding[t] is None:
            continue
        legs = np.flatnonzero(traj.contact[t])
        top = u[legs].max()
        first = next(k for k in legs if u[k] >= top * (1 - 1e-9))
        assert series.binding[t][0] == model.leg_names[first], t
        assert traj.binding[t][0] == series.binding[t][0], t
        tied += int((u[legs] >= top * (1 - 1e-9)).sum() > 1)
    assert tied > len(traj.t) // 2  # (the ties are exercised: most ticks here have them)
    stance = Stance.on(Plane.incline(math.radians(30)), {model.leg_names[k]: traj.foot[20, k] for k in np.flatnonzero(traj.contact[20])})
    one = pads_only.solver(model, None, backend).solve(traj.T_world_body[20], traj.q[20], stance)
    assert one.binding == series.binding[20] == ("L2", "shear")


def test_the_compiled_cone_batch_is_its_reference(model, cbackend, rng):
    """``spidersym_qp_cone_batch`` against :func:`spidersym.backends.cone.cone_refined` over the same QP solver, on the
    programs of random stances with their exact cones: the same solutions (1e-10), feasibility, solves, carried active
    set and cut directions; a shape mismatch is one clear error."""
    from spidersym.backends.cone import cone_refined
    from spidersym.statics.pad_rows import CUT_TOL

    done = 0
    for _, (T, _, stance, legs, _), (_, pads) in random_cases(model, rng):
        order = np.argsort(legs)
        frames = stance.frames[order]
        rows = PadRows.of([pads[k] for k in sorted(legs)], np.stack([frames, frames]), None, None, "exact")
        com = T[:3, 3]
        prog = build_programs(np.stack([stance.points[order]] * 2) + np.array([[[0.0, 0.0, 0.0]], [[1e-4, 0.0, 0.0]]]),
                              np.stack([com, com]), model.mass * G, rows)
        cones = rows.cones(prog.W)
        d = prog.d(EPS)
        ref_warm, ref_dirs = [], np.zeros((cones.shape[1], 2))
        ref = cone_refined(lambda C, b, d_, meq, guess: accelerators(cbackend).qp_identity_warm(C, b, d_, meq, guess)[:2],
                           prog.C, prog.b, d, 6, cones, CUT_TOL, ref_warm, ref_dirs)
        c_warm, c_dirs = [], np.zeros((cones.shape[1], 2))
        out = accelerators(cbackend).qp_cone_batch(prog.C, prog.b, d, 6, cones, CUT_TOL, c_warm, c_dirs)
        assert np.array_equal(out.ok, ref.ok) and np.array_equal(out.rounds, ref.rounds)
        np.testing.assert_allclose(out.x[out.ok], ref.x[ref.ok], atol=1e-10)
        np.testing.assert_allclose(c_dirs, ref_dirs, atol=1e-12)
        assert sorted(c_warm) == sorted(ref_warm)
        # a second call, warm from the first's active set and cuts, as a series' next set of ticks is
        again = accelerators(cbackend).qp_cone_batch(prog.C[::-1], prog.b[::-1], d, 6, cones[::-1], CUT_TOL, c_warm, c_dirs)
        ref2 = cone_refined(lambda C, b, d_, meq, guess: accelerators(cbackend).qp_identity_warm(C, b, d_, meq, guess)[:2],
                            prog.C[::-1], prog.b[::-1], d, 6, cones[::-1], CUT_TOL, ref_warm, ref_dirs)
        assert np.array_equal(again.rounds, ref2.rounds)
        # (a degenerate optimum's set may hold either of two rows that the C and its reference, their cuts equal to
        # rounding, tie on: one swapped at most)
        assert len(set(c_warm) ^ set(ref_warm)) <= 2 and len(c_warm) == len(ref_warm)
        np.testing.assert_allclose(c_dirs, ref_dirs, atol=1e-9)
        np.testing.assert_allclose(again.x[again.ok], ref2.x[ref2.ok], atol=1e-10)
        done += 1
        if done == 20:
            break
    assert done == 20
    with pytest.raises(ValidationError, match="cones must have shape"):
        accelerators(cbackend).qp_cone_batch(prog.C, prog.b, d, 6, cones[:, :, :2], CUT_TOL, [], np.zeros((cones.shape[1], 2)))
