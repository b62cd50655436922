"""Joint rates and accelerations of a walk: from the time laws, continuous, within the model's limits, and equal to
the central differences of the joints to second order in the tick."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from spidersym import SpiderModel, SpiderSymWarning, ValidationError
from spidersym.gait import simulate
from spidersym.gait.paths.base import TimeLaw
from spidersym.gait.plan import bump, smooth
from spidersym.gait.swing import true_runs
from spidersym.statics import InertialLoads
from spidersym.surfaces import Cylinder

MODEL = SpiderModel()


def _walk(dt, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return simulate(MODEL, dt=dt, **({"slope": np.radians(30), "cycles": 1} | kw))


@pytest.fixture(scope="module")
def pair():
    a = _walk(0.01)
    return a, _walk(0.005, params=a.plan.params, rate_limited=False)  # (the same timing, half the tick)


def test_model_rate_limits_and_their_errors():
    assert MODEL.velocity_limits == pytest.approx((np.pi / 3 / 0.10,) * 4)  # 0.10 s per 60 deg
    assert MODEL.acceleration_limits_per_leg.shape == (8, 4)
    back = SpiderModel.from_dict(MODEL.to_dict())
    assert back == MODEL
    per_leg = SpiderModel(velocity_limits=np.full((8, 4), 5.0))
    assert per_leg.velocity_limits_per_leg[3, 2] == 5.0
    with pytest.raises(ValidationError, match=r"velocity_limits must be finite and > 0 rad/s.*-1\.0"):
        SpiderModel(velocity_limits=(1.0, 2.0, 3.0, -1.0))
    with pytest.raises(ValidationError, match=r"acceleration_limits must have shape \(4,\) or \(8, 4\)"):
        SpiderModel(acceleration_limits=(1.0, 2.0))


def test_profiles_are_c2_at_their_ends():
    # value, rate and acceleration vanish at both ends: the profile leaves them as h^3 (10 h^3 and 64 h^3)
    for h in (1e-2, 1e-3):
        assert smooth(np.array([h]))[0] == pytest.approx(10 * h**3, rel=20 * h)
        assert 1.0 - smooth(np.array([1.0 - h]))[0] == pytest.approx(10 * h**3, rel=20 * h)
        assert bump(np.array([h]))[0] == pytest.approx(64 * h**3, rel=4 * h)
        assert bump(np.array([1.0 - h]))[0] == pytest.approx(64 * h**3, rel=4 * h)
    assert bump(np.array([0.5]))[0] == 1.0 and smooth(np.array([-1.0, 2.0])).tolist() == [0.0, 1.0]
    law = TimeLaw(np.array([0.05, 0.02, 0.1]), 12.0)
    jumps = []
    for n in (60001, 120001):
        t = np.linspace(0.0, 12.0, n)
        d = law(t)
        assert d[0] == 0.0 and d[-1] == pytest.approx(0.17) and np.all(np.diff(d) >= -1e-15)
        a = np.gradient(np.gradient(d, t), t)
        jumps.append(np.abs(np.diff(a)).max())
    assert jumps[1] == pytest.approx(jumps[0] / 2, rel=0.05)  # the acceleration continuous: its steps shrink with h
    # at the constant speed's place outside the ramps, at rest at every knot
    v = law.speed
    np.testing.assert_allclose(law(np.array([1.0, 3.0])), v * np.array([1.0, 3.0]), rtol=1e-12)
    knot = 0.05 / v
    h = 1e-4
    assert abs(law(np.array([knot + h]))[0] - law(np.array([knot - h]))[0]) < 1e-9


def test_rates_match_central_differences_to_second_order(pair):
    a, b = pair
    assert np.isclose(a.t[-1], b.t[-1])
    errs = []
    for tr in (a, b):
        dt = tr.t[1] - tr.t[0]  # (the run's own tick: its duration over a whole number of ticks)
        cd = (tr.q[2:] - tr.q[:-2]) / (2 * dt)
        errs.append(np.abs(cd - tr.qd[1:-1]).max(axis=2))
    ea, eb = errs[0], errs[1][1::2][: len(errs[0])]
    same = (a.phase[:-2] == a.phase[2:]) & (a.phase[1:-1] == a.phase[:-2])  # a phase all through the stencil
    sel = same & (ea > 1e-7)
    ratio = ea[sel] / np.maximum(eb[sel], 1e-15)
    assert np.median(ratio) == pytest.approx(4.0, rel=0.1)  # O(dt^2): halve the tick, the error falls 4-fold
    assert np.quantile(ratio, 0.9) > 3.0


def test_joints_move_as_their_rates_say_on_every_tick(pair):
    # no step anywhere inside a phase (a swing angle past its reach, a detach from a joint held at its limit): the
    # joints' own central differences agree with qd at every such tick, the disagreement shrinks with the tick, and
    # their second differences stay within the acceleration limits
    worst = []
    for tr in pair:
        dt = tr.t[1] - tr.t[0]
        same = (tr.phase[:-2] == tr.phase[2:]) & (tr.phase[1:-1] == tr.phase[:-2])
        cd = (tr.q[2:] - tr.q[:-2]) / (2 * dt)
        sd = (tr.q[2:] - 2 * tr.q[1:-1] + tr.q[:-2]) / dt**2
        worst.append(np.abs(cd - tr.qd[1:-1]).max(axis=2)[same].max())
        assert (np.abs(sd) <= 1.1 * MODEL.acceleration_limits_per_leg)[same].all()
    assert worst[0] < 0.5  # rad/s (a one-tick angle step gave 1.7)
    assert worst[1] < 0.5 * worst[0]


def test_rates_are_within_their_limits_on_every_tick(pair):
    assert pair[0].stretch.stretched  # the default slot is too quick for a micro servo's detach
    assert pair[0].plan.params.transition > 0.2 and pair[0].plan.params.slot_time > 1.0
    for tr in pair:
        assert (np.abs(tr.qd) <= MODEL.velocity_limits_per_leg * (1 + 1e-9)).all()
        assert (np.abs(tr.qdd) <= MODEL.acceleration_limits_per_leg * (1 + 1e-9)).all()
        for k in range(MODEL.n_legs):  # stance feet still exact
            for i, j in true_runs(tr.contact[:, k]):
                assert np.abs(tr.foot[i : j + 1, k] - tr.foot[i, k]).max() <= 1e-12


@pytest.mark.parametrize("model, kw", [(MODEL, {"gait": "wave"}), (MODEL, {"gait": "ripple"}),
                                       (SpiderModel(n_legs=6), {"gait": "tripod"}),
                                       (MODEL, {"terrain": Cylinder.pole(0.15, np.radians(90.0)), "slope": 0.0})],
                         ids=["wave", "ripple", "tripod", "pole"])
def test_other_gaits_and_surfaces_stay_within_limits(model, kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tr = simulate(model, dt=0.02, **({"slope": np.radians(30), "cycles": 1} | kw))
    assert (np.abs(tr.qd) <= model.velocity_limits_per_leg * (1 + 1e-9)).all()
    assert (np.abs(tr.qdd) <= model.acceleration_limits_per_leg * (1 + 1e-9)).all()
    for k in range(model.n_legs):
        for i, j in true_runs(tr.contact[:, k]):
            assert np.abs(tr.foot[i : j + 1, k] - tr.foot[i, k]).max() <= 1e-12


def test_accelerations_are_continuous_where_the_motion_is_planned(pair):
    # inside every phase a joint's rate changes by no more than its acceleration limit x tick, and the jumps shrink
    # with the tick
    jumps = []
    for tr in pair:
        dt = tr.t[1] - tr.t[0]
        dq = np.abs(np.diff(tr.qd, axis=0))
        same = tr.phase[1:] == tr.phase[:-1]
        lim = MODEL.acceleration_limits_per_leg[None] * dt
        assert np.quantile((dq / lim)[same], 0.999) <= 1.0
        jumps.append(np.quantile(dq[same], 0.99))
    assert jumps[1] < 0.6 * jumps[0]


def test_inertial_loads_sum_of_masses_times_acceleration(pair):
    tr = pair[0]
    loads = tr.inertia
    assert isinstance(loads, InertialLoads) and loads.force.shape == (len(tr.t), 3)
    # a slow walk: its inertial forces are a small part of the weight, and the dynamic load factor near the static one
    weight = MODEL.mass * 9.81
    assert np.abs(loads.force).max() < 0.2 * weight
    assert abs(tr.load_factor.min() - tr.static_load_factor.min()) < 0.1 * tr.static_load_factor.min()
    # the body's share: its mass times the second difference of its path
    c = tr.T_world_body[:, :3, 3]
    dt = tr.t[1] - tr.t[0]
    a_body = (c[2:] - 2 * c[1:-1] + c[:-2]) / dt**2
    legs = loads.force[1:-1] + MODEL.body_mass * a_body  # what remains: the legs' links
    assert np.abs(legs).max() < 0.2 * weight


def test_saved_and_loaded(tmp_path, pair):
    import spidersym
    from spidersym.gait.outputs import write_outputs

    tr = pair[0]
    write_outputs(tr, tmp_path / "run", figures=False)
    back = spidersym.load(tmp_path / "run")
    np.testing.assert_array_equal(back.qd, tr.qd)
    np.testing.assert_array_equal(back.qdd, tr.qdd)
    assert back.stretch == tr.stretch


def test_soft_excess_is_a_c2_upper_bound_of_the_plain_excess():
    from spidersym.gait.swing_angle import soft_excess

    BAND = np.radians(0.25)
    g = np.linspace(-3 * BAND, 3 * BAND, 60001)
    f, d1, d2 = soft_excess(g, BAND)
    assert (f >= np.maximum(g, 0.0) - 1e-18).all()
    assert (f[g <= -BAND] == 0.0).all() and np.array_equal(f[g >= BAND], g[g >= BAND])
    h = g[1] - g[0]  # its derivatives are the finite differences of its values, and continuous
    np.testing.assert_allclose(np.gradient(f, h)[1:-1], d1[1:-1], atol=1e-6)
    np.testing.assert_allclose(np.gradient(d1, h)[2:-2], d2[2:-2], atol=2e-3 / BAND)
    assert np.abs(np.diff(d2)).max() < 1e-3 / BAND


def test_a_detach_from_a_joint_at_its_limit_keeps_it_there():
    from spidersym.gait.held_angle import _joints, candidate_of, pinned_beta

    rng = np.random.default_rng(3)
    be = MODEL.backend
    q = np.array([0.1, 0.7, -1.7, 0.45])
    p = be.leg_fk(0, q[None])[0, :3, 3]
    n = np.array([0.0, 0.0, 1.0])
    beta0 = be.leg_approach(0, q[None], n[None])[0][0]
    cand = candidate_of(be, 0, p, beta0, n, q)
    np.testing.assert_allclose(_joints(be, 0, p[None], np.array([beta0]), n[None], cand)[0], q, atol=1e-9)
    for limit in (0.40, 0.50):  # the angle that puts theta4 at a value near it, found from a guess beside it
        b = pinned_beta(be, 0, p[None], n[None], np.array([beta0 + rng.normal(0, 0.01)]), cand, 3, limit)[0]
        assert _joints(be, 0, p[None], np.array([b]), n[None], cand)[0, 3] == pytest.approx(limit, abs=1e-12)


def test_a_walk_left_over_its_rate_limits_says_so(monkeypatch):
    import importlib

    walk = importlib.import_module("spidersym.gait.walk")  # (the module: spidersym.gait.walk is the function)
    from spidersym.gait.outputs import summary

    monkeypatch.setattr(walk, "MAX_STRETCHES", 0)  # (no stretch: the default slot is too quick for the detach)
    with pytest.warns(SpiderSymWarning, match=r"exceed their rate limits at \d+ tick\(s\) \(the most \d\.\d\d times"):
        tr = simulate(MODEL, slope=np.radians(30), cycles=1, dt=0.02)
    assert not summary(tr).rates.within_limits


def test_a_coarse_walk_detaches_from_a_joint_past_its_limit_without_a_step():
    # at a 0.1 s tick the body moves far enough in one tick that a detach's first angle would put theta4 past its
    # limit: the detach is held at that limit instead of turning by an extra angle (a step)
    with warnings.catch_warnings():
        warnings.simplefilter("error", category=SpiderSymWarning)
        tr = simulate(MODEL, cycles=1, dt=0.1)
    assert tr.angle_steps is not None and not tr.angle_steps.any()


def test_a_held_detach_whose_angle_is_lost_says_where_it_steps(monkeypatch):
    import spidersym.gait.run_plan as walker

    real, lost = walker.held_path, []

    def lossy(*args):  # (the first held detach loses its angle from its fourth tick on)
        held = real(*args)
        if not lost:
            lost.append(len(held))
            held[3:] = np.nan
        return held

    monkeypatch.setattr(walker, "held_path", lossy)
    with pytest.warns(SpiderSymWarning, match="joints step instead of following a time law"):
        tr = simulate(MODEL, slope=np.radians(30), cycles=1, dt=0.01, rate_limited=False)
    assert lost and lost[0] > 3
    detach = tr.phase == 1
    assert tr.angle_steps[detach].sum() >= lost[0] - 3  # (every tick of it from the loss on)
    assert not tr.angle_steps[~detach].any()
