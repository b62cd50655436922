"""The gait's support window and lift-off angle: one value of its parameters, read by the body solver, the
footholds, the summary and the figures; given on the command line."""

import json
import math

import numpy as np
import pytest
from gait_checks import check_kinematics  # noqa: E402

from spidersym import SpiderModel, ValidationError
from spidersym.cli import main
from spidersym.gait import GaitParams, Phase, simulate
from spidersym.gait.outputs.figures import figure_data

ERROR = "spidersym: error:"


def support_angles(traj):
    return np.degrees(traj.approach[traj.phase == Phase.SUPPORT.code])


def liftoff_angles(traj):
    out = []
    for k in range(traj.model.n_legs):
        det = traj.phase[:, k] == Phase.DETACH.code
        out += np.degrees(traj.approach[np.flatnonzero(det[:-1] & ~det[1:]), k]).tolist()
    return np.array(out)


@pytest.fixture(scope="module")
def model():
    return SpiderModel()


@pytest.fixture(scope="module")
def paper(model):
    return simulate(model, slope=math.radians(30), cycles=1, dt=0.05)


def test_the_paper_window_is_the_default():
    p = GaitParams()
    assert np.allclose(np.degrees(p.window), (25.0, 35.0)) and math.isclose(math.degrees(p.liftoff_beta), 70.0)
    assert math.isclose(math.degrees(p.support_beta), 30.0) and math.isclose(math.degrees(p.detach_beta), 72.0)
    # the touch-downs tried: 30 deg, then whole degrees out from it, then 0.1 deg inside the window's edges
    expected = [30, 29, 31, 28, 32, 27, 33, 26, 34, 25.1, 34.9]
    np.testing.assert_allclose(np.degrees(p.landing_betas), expected, atol=1e-9)


@pytest.mark.parametrize("window, support, expected", [
    ((28.0, 32.0), None, [30, 29, 31, 28.1, 31.9]),
    ((40.0, 50.5), None, [45.25, 44.25, 46.25, 43.25, 47.25, 42.25, 48.25, 41.25, 49.25, 40.25, 50.25, 40.1, 50.4]),
    ((25.0, 35.0), 27.0, [27, 26, 28, 25.1, 29, 30, 31, 32, 33, 34, 34.9]),
    ((29.95, 30.05), None, [30]),
])
def test_the_landing_angles_follow_the_window(window, support, expected):
    p = GaitParams(window=tuple(np.radians(window)), support_beta=None if support is None else math.radians(support))
    betas = np.degrees(p.landing_betas)
    np.testing.assert_allclose(betas, expected, atol=1e-9)
    assert np.all((betas >= window[0]) & (betas <= window[1]))


def test_a_narrower_window_holds_every_support_angle_inside_it(model, paper):
    assert support_angles(paper).max() > 31.5  # (the paper's window lets the body solver go past 31 deg here)
    p = GaitParams(window=(math.radians(28), math.radians(31)))
    traj = simulate(model, slope=math.radians(30), cycles=1, dt=0.05, params=p)
    beta = support_angles(traj)
    assert beta.min() >= 28 - 1e-9 and beta.max() <= 31 + 1e-9
    check_kinematics(traj, window_deg=(28.0, 31.0))
    plan = traj.plan
    landed = [plan.landing_beta(k, b) for k in range(model.n_legs) for b in range(1, plan.n_slots + 1)
              if k in plan.schedule.moving(b - 1)]
    assert landed and all(math.radians(28.1) - 1e-12 <= b <= math.radians(30.9) + 1e-12 for b in landed)
    d = figure_data(traj)
    assert np.allclose(d.window_deg, (28.0, 31.0)) and math.isclose(d.liftoff_deg, 70.0)


def test_a_higher_liftoff_angle_is_passed_before_every_liftoff(model, paper):
    assert liftoff_angles(paper).min() < 76  # (the paper's ramp to 72 deg)
    traj = simulate(model, slope=math.radians(30), cycles=1, dt=0.05, params=GaitParams(liftoff_beta=math.radians(76)))
    lift = liftoff_angles(traj)
    assert len(lift) and lift.min() > 76
    check_kinematics(traj, liftoff_deg=76.0)


@pytest.mark.parametrize("kwargs, message", [
    (dict(window=(math.radians(35), math.radians(25))), "window must satisfy 0 < low < high < 90 deg"),
    (dict(window=(0.0, math.radians(35))), "window must satisfy 0 < low < high < 90 deg"),
    (dict(window=(math.radians(25), math.radians(95))), "window must satisfy 0 < low < high < 90 deg"),
    (dict(window=(0.4,)), "window must be two angles"),
    (dict(window="wide"), "window must be two angles"),
    (dict(liftoff_beta=math.radians(30)), "liftoff_beta must be in (35, 90) deg"),
    (dict(window=(math.radians(40), math.radians(50)), support_beta=math.radians(30)), "support_beta must be inside the window"),
    (dict(liftoff_beta=math.radians(80), detach_beta=math.radians(75)), "detach_beta must be in (80, 90) deg"),
])
def test_a_bad_window_is_a_validation_error(kwargs, message):
    with pytest.raises(ValidationError, match=message.replace("(", r"\(").replace(")", r"\)")):
        GaitParams(**kwargs)


def test_another_window_moves_the_touchdown_and_detach_defaults():
    p = GaitParams(window=(math.radians(40), math.radians(50)), liftoff_beta=math.radians(89))
    assert math.isclose(math.degrees(p.support_beta), 45.0) and math.isclose(math.degrees(p.detach_beta), 89.5)


@pytest.mark.parametrize("argv, message", [
    (("--window-deg", "35", "25"), "--window-deg LO HI must satisfy 0 < LO < HI < 90, got 35 25"),
    (("--window-deg", "0", "30"), "--window-deg LO HI must satisfy 0 < LO < HI < 90, got 0 30"),
    (("--window-deg", "25", "90"), "--window-deg LO HI must satisfy 0 < LO < HI < 90, got 25 90"),
    (("--window-deg", "25", "nan"), "--window-deg LO HI must satisfy 0 < LO < HI < 90, got 25 nan"),
    (("--liftoff-deg", "30"), "--liftoff-deg must be above the window's HI (35) and below 90, got 30"),
    (("--window-deg", "20", "50", "--liftoff-deg", "45"), "--liftoff-deg must be above the window's HI (50) and below 90, got 45"),
])
def test_a_bad_window_on_the_command_line_is_one_line_and_exit_2(tmp_path, capsys, argv, message):
    code = main(["simulate", "--out", str(tmp_path / "run"), "--quiet", *argv])
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and err == f"{ERROR} {message}\n"
    assert not (tmp_path / "run").exists()


def test_the_window_on_the_command_line(tmp_path, capsys):
    out_dir = tmp_path / "run"
    code = main(["simulate", "--out", str(out_dir), "--quiet", "--no-figures", "--dt", "0.05", "--cycles", "1",
                 "--window-deg", "28", "31", "--liftoff-deg", "72"])
    out = capsys.readouterr().out
    assert code == 0
    s = json.loads((out_dir / "summary.json").read_text())
    assert np.allclose(s["support_window_deg"], (28.0, 31.0)) and math.isclose(s["liftoff_deg"], 72.0)
    lo, hi = s["support_approach_deg"]
    assert 28 - 1e-9 <= lo <= hi <= 31 + 1e-9 and s["liftoff_approach_deg_min"] > 72
    assert f"support approach {lo:.2f}..{hi:.2f} deg" in out
