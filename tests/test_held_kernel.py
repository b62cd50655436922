"""The separable held QP and the C backend's compiled held solve (``spidersym_held_solve``) against the Python one."""

import functools
import threading
from dataclasses import dataclass

import numpy as np
import pytest
from conftest import requires_cc

from spidersym import CodegenError, Plane, SpiderModel, ValidationError
from spidersym.backends import NumpyBackend
from spidersym.backends.accelerators import accelerators
from spidersym.kinematics import nominal_stance
from spidersym.optimize import BodyPoseProblem, BodyPoseTracker, Status, solve_body_pose
from spidersym.optimize.held import HALVINGS, SINGULAR, held_state, solve_held
from spidersym.optimize.qp import build_held_qp
from spidersym.optimize.sqp import CONVERGED_STEP
from spidersym.optimize.start import WARM_JOINT_STEP, at_target
from spidersym.optimize.terms import (
    ApproachAngle,
    ApproachWindow,
    BodyTarget,
    Box,
    ContactConstraint,
    JointLimits,
    Limit,
    StepRegularizer,
    SwingPosture,
    TrustRegion,
    default_limits,
    default_terms,
)
from spidersym.optimize.terms.separable import Separable, combine
from spidersym.pose import compose, retract
from spidersym.stance import Stance

MODEL = SpiderModel.default()
HEXAPOD = SpiderModel(n_legs=6)


class Opaque(Limit):
    """A held piece of its own that bounds nothing: a problem with it is not separable, so its held solve stays in
    Python, with the same pieces otherwise."""

    def constraint(self, lin):
        return None

    def held_box(self, state):
        return Box(np.full(len(state.beta), -np.inf), np.full(len(state.beta), np.inf))


def limits_of(config):
    """The limits of a configuration (``None``: the defaults, with the surfaces' clearance)."""
    return None if config["limits"] is None else list(config["limits"])


def python_limits(config):
    base = limits_of(config)
    return [*(default_limits() if base is None else base), Opaque()]


def kernel_of(problem):
    """The C backend's held solve of a held problem, with the tracker's constants."""
    st = problem.stance
    return accelerators(problem.backend).held_kernel(st.legs, st.points, st.normals, problem.swing_rest,
                                                     problem.separable.packed(), max_jump=WARM_JOINT_STEP,
                                                     singular=SINGULAR, halvings=HALVINGS,
                                                     converged_step=CONVERGED_STEP)


def on_the_tetrapod(limits=None):
    """The tetrapod's model, nominal pose, optimum there, held problem and compiled held solve."""
    model, stance, T0 = cases()["tetrapod"]
    first = solve_body_pose(model, T0, stance, q0=model.nominal_robot_q(), limits=limits)
    problem = BodyPoseProblem.create(model, T0, stance, q0=first.q, limits=limits).held()
    return model, T0, first, problem, kernel_of(problem)


def walk(model, stance, T0, n, rng, step=(5e-4, 3e-3)):
    xi, out = np.zeros(6), []
    for _ in range(n):
        xi = xi + np.concatenate([rng.normal(0, step[0], 3), rng.normal(0, step[1], 3)])
        out.append(retract(T0, xi))
    return out


def two_planes():
    floor, wall = Plane.floor(), Plane((0.2, 0.0, 0.0), (-1.0, 0.0, 0.0))
    T0, feet = nominal_stance(MODEL, floor)
    T = compose(T0[:3, :3], T0[:3, 3] + [0.055, 0, 0])
    front = {k: np.array([0.2, (T @ MODEL.leg_fk(k, MODEL.nominal))[1, 3], 0.05]) for k in (7, 0)}
    return Stance.on(floor, {k: feet[k] + [0.055, 0, 0] for k in (2, 5)}) + Stance.on(wall, front, surface_id=1), T


@functools.cache
def cases():
    plane = Plane.incline(np.radians(30))
    T0, feet = nominal_stance(MODEL, plane)
    hT0, hfeet = nominal_stance(HEXAPOD, plane)
    st2, T2 = two_planes()
    return {
        "8 legs": (MODEL, Stance.on(plane, dict(enumerate(feet))), T0),
        "tetrapod": (MODEL, Stance.on(plane, {k: feet[k] for k in (7, 5, 1, 3)}), T0),
        "tripod": (HEXAPOD, Stance.on(plane, {k: hfeet[k] for k in (0, 2, 4)}), hT0),
        "two planes": (MODEL, st2, T2),
    }


DEFAULT = {"terms": None, "limits": None, "max_iter": 50}
_PLAIN = (ContactConstraint(), JointLimits(), ApproachWindow(), TrustRegion())
CONFIGS = {
    "default terms": DEFAULT,
    # an optimum far outside the usual window, without it: long steps, halvings, singular self-motions
    "far optimum": {"terms": (BodyTarget(), ApproachAngle(beta_opt=1.3), StepRegularizer(), SwingPosture()),
                    "limits": (ContactConstraint(), JointLimits(), TrustRegion()), "max_iter": 50},
    "small trust region": {"terms": None, "limits": (ContactConstraint(), JointLimits(), ApproachWindow(),
                                                     TrustRegion(joints=0.002)), "max_iter": 50},
    "no limits of the angles": {"terms": (BodyTarget(), ApproachAngle(beta_opt=-0.4), StepRegularizer(weight=0.3),
                                          SwingPosture()), "limits": (ContactConstraint(), TrustRegion()), "max_iter": 50},
    "no curvature": {"terms": (BodyTarget(), SwingPosture()), "limits": _PLAIN, "max_iter": 50},
    "two windows, two margins": {"terms": None, "limits": (*_PLAIN, ApproachWindow(np.radians(27), np.radians(40)),
                                                           JointLimits(margin=1e-4)), "max_iter": 50},
    "one QP": {**DEFAULT, "max_iter": 1},
    "two QPs, far optimum": {"terms": (BodyTarget(), ApproachAngle(beta_opt=1.0), SwingPosture()),
                             "limits": (ContactConstraint(), JointLimits(), TrustRegion()), "max_iter": 2},
}


def compare(model, stance, T0, targets, config=DEFAULT):
    """Both trackers along ``targets``, tick for tick bitwise the same; the QP counts of the compiled ticks and the
    compiled tracker's counts."""
    first = solve_body_pose(model, T0, stance, q0=model.nominal_robot_q())
    assert first.status is Status.OPTIMAL
    run = dict(q0=first.q, T0=first.T_world_body, terms=config["terms"], max_iter=config["max_iter"])
    compiled = BodyPoseTracker(model, stance, limits=limits_of(config), **run)
    python = BodyPoseTracker(model, stance, limits=python_limits(config), **run)
    assert compiled.problem.separable is not None and python.problem.separable is None
    iterations = []  # of the compiled ticks
    for T in targets:
        before = compiled.counts["compiled"]
        a, b = compiled.solve(T), python.solve(T)
        assert a.status is b.status and a.iterations == b.iterations and a.reason == b.reason
        np.testing.assert_array_equal(a.q, b.q)
        np.testing.assert_array_equal(a.approach, b.approach)
        np.testing.assert_array_equal(a.T_world_body, b.T_world_body)
        if compiled.counts["compiled"] > before:
            iterations.append(a.iterations)
    assert python.counts["compiled"] == 0
    assert {k: compiled.counts[k] for k in ("tracked", "full")} == {k: python.counts[k] for k in ("tracked", "full")}
    return iterations, compiled.counts


@requires_cc
@pytest.mark.parametrize("name", ["8 legs", "tetrapod", "tripod", "two planes"])
def test_the_compiled_held_solve_is_the_python_one(name, rng):
    """Tick for tick the same joints, angles, statuses and QP counts as the held solve in Python, along a random
    walk of the target."""
    model, stance, T0 = cases()[name]
    iterations, counts = compare(model, stance, T0, walk(model, stance, T0, 200, rng))
    assert len(iterations) > 50


@requires_cc
@pytest.mark.parametrize("config", list(CONFIGS))
def test_the_compiled_held_solve_is_the_python_one_for_other_terms(config, rng):
    """Random targets on the two planes and on the tetrapod's incline, for terms and limits that make the held
    solve's rarer steps happen (halvings, singular self-motions, the QP cap, no curvature, no window)."""
    compiled = 0
    for name in ("two planes", "tetrapod"):
        iterations, _ = compare(*cases()[name], random_targets(cases()[name][2], rng), CONFIGS[config])
        compiled += len(iterations)
    # (far optimum: the solves end at the optimum on the joint limits, where most ticks need the nudged starts the
    # kernel leaves to Python; before the solver's restart at the target many ended short of it, off the limits)
    assert compiled >= (2 if config == "far optimum" else 5)


def random_targets(T0, rng, n=40):
    xi = np.concatenate([rng.uniform(-3e-3, 3e-3, (n, 3)), rng.uniform(-0.03, 0.03, (n, 3))], axis=1)
    return [retract(T0, x) for x in xi]


@requires_cc
def test_compiled_ticks_of_many_qps_and_of_the_cap_were_compared():
    """The configurations above do reach the rare steps (on the two planes): ticks of many QPs, of the QP cap."""
    model, stance, T0 = cases()["two planes"]
    targets = random_targets(T0, np.random.default_rng(5))
    many, _ = compare(model, stance, T0, targets, CONFIGS["small trust region"])
    capped, _ = compare(model, stance, T0, targets, CONFIGS["two QPs, far optimum"])
    far, _ = compare(model, stance, T0, targets, CONFIGS["far optimum"])
    assert max(many) >= 10 and capped.count(2) > 5 and max(far) == 50  # (50: the default cap; 10 QPs against 1-2 usual)


@requires_cc
def test_a_tick_that_needs_the_fallback_angle_is_compiled_and_the_same():
    """The extrapolated angle is a joint jump too far for one leg; the last angle is not: the compiled start falls
    back per leg as at_target does."""
    # (no window to clip the extrapolation)
    model, T0, first, problem, kernel = on_the_tetrapod([ContactConstraint(), JointLimits(), TrustRegion()])
    st = problem.stance
    beta = first.approach[st.legs]
    before = beta.copy()
    before[0] -= 1.0  # leg 0 extrapolated 1 rad on: its joints jump beyond WARM_JOINT_STEP
    out = kernel(T0, first.q, beta, before, st.candidates, 50)
    assert out is not None
    guess = problem.admissible_beta(2 * beta - before)
    legs = problem.backend.stance_legs(st.legs, st.candidates, T0, st.points, guess, st.normals, first.q[st.rows],
                                       WARM_JOINT_STEP, problem.joint_margin, np.inf, SINGULAR)
    assert not legs.ok[0] and legs.ok[1:].all()  # (the fallback is needed, for leg 0 alone)
    state = at_target(problem, first.q, problem.admissible_beta(2 * beta - before), st.candidates, fallback=beta)
    Q, b, iterations = solve_held(problem, state.q, st.candidates, start=state)
    np.testing.assert_array_equal(out[0], Q)
    np.testing.assert_array_equal(out[1][st.legs], b)
    assert out[2] == iterations
    assert kernel(T0, first.q, beta, None, st.candidates, 50) is not None


@requires_cc
def test_the_compiled_held_solve_hands_back_what_it_does_not_solve():
    """A start it cannot make (joints beyond the warm step from the last ones) is None, for the Python path; a
    tracker from those joints solves as the Python path does."""
    model, T0, first, problem, kernel = on_the_tetrapod()
    st = problem.stance
    beta = first.approach[st.legs]
    Q, approach, iterations = kernel(T0, first.q, beta, None, st.candidates, 50)
    np.testing.assert_allclose(Q, first.q, atol=1e-9)  # (the start is the optimum: one QP that keeps it)
    np.testing.assert_allclose(approach, first.approach, atol=1e-9)  # (NaN where the result has it: the swing legs)
    assert iterations == 1 and np.isnan(approach).sum() == model.n_legs - len(st)
    far = first.q.copy()  # one joint of the first stance leg beyond the warm step, inside its limits
    k = int(st.legs[0])
    j = int(np.argmax(np.maximum(model.upper - far[k], far[k] - model.lower)))
    far[k, j] += 1.2 * WARM_JOINT_STEP * (1.0 if model.upper[j] - far[k, j] > far[k, j] - model.lower[j] else -1.0)
    assert model.within_limits(far).all()
    assert kernel(T0, far, beta, None, st.candidates, 50) is None
    assert kernel(T0, far, beta, beta, st.candidates, 50) is None  # (the fallback angle is no nearer)
    stance = problem.stance.stance
    compiled = BodyPoseTracker(model, stance, q0=far, T0=first.T_world_body)
    python = BodyPoseTracker(model, stance, q0=far, T0=first.T_world_body, limits=python_limits(DEFAULT))
    a, b = compiled.solve(T0), python.solve(T0)  # (from q0's own angles, not those given the kernel above)
    assert a.status is b.status is Status.OPTIMAL and a.iterations == b.iterations
    assert {k: compiled.counts[k] for k in ("tracked", "full")} == {k: python.counts[k] for k in ("tracked", "full")}
    np.testing.assert_array_equal(a.q, b.q)


@requires_cc
def test_two_threads_share_one_compiled_held_solve(rng):
    model, stance, T0 = cases()["8 legs"]
    first = solve_body_pose(model, T0, stance, q0=model.nominal_robot_q())
    problem = BodyPoseProblem.create(model, T0, stance, q0=first.q).held()
    st = problem.stance
    kernel = kernel_of(problem)
    targets = walk(model, stance, T0, 200, rng, step=(1e-4, 5e-4))
    beta = first.approach[st.legs]

    def run():
        return [kernel(T, first.q, beta, None, st.candidates, 50) for T in targets]

    alone = run()
    results = [None, None]
    threads = [threading.Thread(target=lambda i=i: results.__setitem__(i, run())) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for got in results:
        for x, y in zip(got, alone):
            assert (x is None) == (y is None)
            if x is not None:
                np.testing.assert_array_equal(x[0], y[0])
                np.testing.assert_array_equal(x[1], y[1])


def test_only_separable_pieces_are_combined_and_only_the_c_backend_compiles():
    plane = Plane.incline(np.radians(30))
    T0, feet = nominal_stance(MODEL, plane)
    feet = dict(enumerate(feet))
    problem = BodyPoseProblem.create(MODEL, T0, feet, substrate=plane)
    assert problem.separable is not None
    assert BodyPoseProblem.create(MODEL, T0, feet, substrate=plane, limits=[*default_limits(), Opaque()]).separable is None
    numpy = BodyPoseTracker(MODEL, feet, substrate=plane, backend=NumpyBackend(MODEL))
    assert accelerators(NumpyBackend(MODEL)).held_kernel(np.arange(8), np.zeros((8, 3)), np.zeros((8, 3)), np.zeros((8, 4)),
                                           Separable().packed(), max_jump=0.5, singular=1e-9, halvings=8,
                                           converged_step=1e-10) is None
    first = numpy.solve(T0)
    numpy.solve(retract(T0, [1e-4, 0, 0, 0, 0, 0]))
    assert first.status is Status.OPTIMAL and numpy.counts["compiled"] == 0 and numpy.counts["tracked"] == 1


def test_combined_pieces_are_the_sum_of_the_pieces():
    a, b = Separable(beta_weight=1.0, beta_ref=0.5), Separable(beta_weight=3.0, beta_ref=0.1, joint_weight=2e-3)
    c = combine([a, b, Separable(joint_step=0.3), Separable(joint_step=0.2, joint_margin=1e-7),
                 Separable(joint_margin=1e-6, window_low=0.4, window_high=0.6), Separable(window_low=0.45)])
    assert c.beta_weight == 4.0 and c.beta_ref == pytest.approx((0.5 + 3 * 0.1) / 4, abs=1e-15)
    assert (c.joint_weight, c.joint_step, c.joint_margin, c.window_low, c.window_high) == (2e-3, 0.2, 1e-6, 0.45, 0.6)
    assert combine([a]) == a and combine([]) == Separable()
    # w1 (x - r1)^2 + w2 (x - r2)^2 - (w1 + w2)(x - r)^2 does not depend on x
    x = np.linspace(-1, 1, 5)
    gap = 1.0 * (x - 0.5) ** 2 + 3.0 * (x - 0.1) ** 2 - c.beta_weight * (x - c.beta_ref) ** 2
    np.testing.assert_allclose(gap, gap[0], atol=1e-14)


def test_the_built_in_held_pieces_are_their_written_out_forms():
    """The held QP of the default terms against each piece written out here (beta towards 30 deg, the step
    regulariser, the trust region, the window eps inside, the joint-limit room)."""
    plane = Plane.incline(np.radians(30))
    T0, feet = nominal_stance(MODEL, plane)
    feet = dict(enumerate(feet))
    problem = BodyPoseProblem.create(MODEL, retract(T0, [0.002, 0, 0, 0, 0, 0.01]), feet, substrate=plane).held()
    first = solve_body_pose(MODEL, problem.T_target, feet, substrate=plane)
    state = held_state(problem, first.q[problem.stance.rows])._replace(trust=0.5)
    qp = build_held_qp(problem, state)
    terms = {type(t): t for t in default_terms()}
    limits = {type(lim): lim for lim in default_limits()}
    t, beta = state.tangent, state.beta
    w, opt, wq = terms[ApproachAngle].weight, terms[ApproachAngle].beta_opt, terms[StepRegularizer].weight
    np.testing.assert_allclose(qp.H, 2 * w + 2 * wq * (t ** 2).sum(axis=1), rtol=1e-15)
    np.testing.assert_allclose(qp.c, 2 * w * (beta - opt), rtol=1e-15)
    win = limits[ApproachWindow]
    step = limits[TrustRegion].joints * 0.5 / np.abs(t).max(axis=1)
    room = state.room(limits[JointLimits].margin)
    lb = np.max([np.minimum(win.low + win.eps - beta, 0), -step, room[:, 0]], axis=0)
    ub = np.min([np.maximum(win.high - win.eps - beta, 0), step, room[:, 1]], axis=0)
    np.testing.assert_array_equal(qp.lb, lb)
    np.testing.assert_array_equal(qp.ub, ub)
    box = limits[ApproachWindow].held_box(state)
    assert isinstance(box, Box) and np.all(box.lb <= 0) and np.all(box.ub >= 0)


@dataclass(frozen=True)
class WindowedAim(ApproachAngle):
    """A term that states bounds: not a term's kind of piece."""

    def held_separable(self):
        return Separable(beta_weight=self.weight, beta_ref=self.beta_opt, window_low=0.5)


@dataclass(frozen=True)
class WeightedWindow(ApproachWindow):
    """A limit that states a weight: not a limit's kind of piece."""

    def held_separable(self):
        return Separable(window_low=self.low, window_high=self.high, beta_weight=1.0)


def test_mistaken_separable_pieces_and_empty_windows_are_refused():
    plane = Plane.incline(np.radians(30))
    T0, feet = nominal_stance(MODEL, plane)
    feet = dict(enumerate(feet))
    with pytest.raises(ValidationError, match="WindowedAim.held_separable.*bounds belong to a Limit"):
        BodyPoseProblem.create(MODEL, T0, feet, substrate=plane, terms=[*default_terms(), WindowedAim()])
    with pytest.raises(ValidationError, match="WeightedWindow.held_separable.*objective belongs to a Term"):
        BodyPoseProblem.create(MODEL, T0, feet, substrate=plane, limits=[*default_limits(), WeightedWindow()])
    apart = [ContactConstraint(), ApproachWindow(np.radians(20), np.radians(25)), ApproachWindow(np.radians(30), np.radians(35))]
    with pytest.raises(ValidationError, match="do not overlap"):
        BodyPoseProblem.create(MODEL, T0, feet, substrate=plane, terms=[BodyTarget()], limits=apart)


@requires_cc
def test_the_trackers_max_iter_is_checked_when_set():
    model, stance, T0 = cases()["tetrapod"]
    tracker = BodyPoseTracker(model, stance, backend=NumpyBackend(model))
    with pytest.raises(ValidationError, match="max_iter"):
        tracker.max_iter = 0
    tracker.max_iter = 3
    assert tracker.max_iter == 3


@requires_cc
def test_the_compiled_held_solve_refuses_what_python_refuses():
    model, T0, first, problem, kernel = on_the_tetrapod()
    st = problem.stance
    beta = first.approach[st.legs]
    with pytest.raises(ValidationError):  # (a NaN angle is an input error in C as in Python, not an edge of the window)
        kernel(T0, first.q, np.where(np.arange(len(beta)) == 1, np.nan, beta), None, st.candidates, 50)
    twice = accelerators(problem.backend).held_kernel(np.repeat(st.legs[:2], 2), np.repeat(st.points[:2], 2, axis=0),
                                        np.repeat(st.normals[:2], 2, axis=0), problem.swing_rest, problem.separable.packed(),
                                        max_jump=WARM_JOINT_STEP, singular=SINGULAR, halvings=HALVINGS,
                                        converged_step=CONVERGED_STEP)
    with pytest.raises(CodegenError, match="bad argument"):  # (a stance leg given twice)
        twice(T0, first.q, np.repeat(beta[:2], 2), None, np.zeros(4, dtype=np.intc), 50)
    with pytest.raises(ValidationError, match="shape"):
        kernel(T0[:3], first.q, beta, None, st.candidates, 50)
    strided = np.repeat(st.candidates, 2)[::2]  # (not contiguous: copied)
    np.testing.assert_array_equal(kernel(T0, first.q, beta, None, strided, 50)[0], kernel(T0, first.q, beta, None, st.candidates, 50)[0])


@requires_cc
def test_the_extrapolated_angle_is_clipped_into_the_window_as_in_python():
    model, T0, first, problem, kernel = on_the_tetrapod()
    st = problem.stance
    beta = first.approach[st.legs]
    for step, clipped in ((0.2, True), (-0.2, True), (0.05, False)):  # (beyond the 25-35 deg window, and inside it)
        assert (problem.admissible_beta(beta + step) != beta + step).all() == clipped
        out = kernel(T0, first.q, beta, beta - step, st.candidates, 50)
        state = at_target(problem, first.q, problem.admissible_beta(beta + step), st.candidates, fallback=beta)
        Q, b, iterations = solve_held(problem, state.q, st.candidates, start=state)
        np.testing.assert_array_equal(out[0], Q)
        np.testing.assert_array_equal(out[1][st.legs], b)
        assert out[2] == iterations
