import math

import numpy as np
import pytest

from spidersym import GROUP_A, GROUP_B, LEG_NAMES, SpiderModel, UnknownLegError, ValidationError

DEG = math.pi / 180


def test_defaults_are_the_conventions(model):
    assert (model.len_hip, model.len_f, model.len_t, model.len_m) == (0.050, 0.060, 0.060, 0.050)
    assert model.mass == 0.5
    np.testing.assert_allclose(np.degrees(model.mount_angles_array), 22.5 + 45 * np.arange(8))
    np.testing.assert_allclose(np.degrees(model.lower), [-30, -60, -150, -120])
    np.testing.assert_allclose(np.degrees(model.upper), [30, 90, 0, 30])
    np.testing.assert_allclose(np.degrees(model.nominal), [0, 30, -80, 20])
    assert model.leg_names == ("L1", "L2", "L3", "L4", "R4", "R3", "R2", "R1")
    assert set(GROUP_A) | set(GROUP_B) == set(LEG_NAMES) and not set(GROUP_A) & set(GROUP_B)


def test_nominal_posture_figures(model):
    # CONVENTIONS.md: phi = -30 deg, body height 0.04096 m, foot 0.1839 m from the centre.
    T = model.leg_fk("L1", model.nominal)
    assert T[2, 3] == pytest.approx(-0.04096, abs=5e-6)
    assert math.hypot(T[0, 3], T[1, 3]) == pytest.approx(0.1839, abs=1e-4)  # exactly 0.18383 m
    assert math.degrees(math.atan2(T[2, 0], math.hypot(T[0, 0], T[1, 0]))) == pytest.approx(-30)


def test_leg_lookup(model):
    assert model.leg_index("L1") == 0 and model.leg_index("R1") == 7 and model.leg_index("r4") == 4
    assert model.leg_index(np.int64(3)) == 3
    assert model.leg_name(5) == "R3"
    for bad in ("L5", "", 8, -1, 2.0, None, True):
        with pytest.raises(UnknownLegError):
            model.leg_index(bad)
    with pytest.raises(UnknownLegError, match="valid names are L1, L2"):
        model.leg_fk("X9", model.nominal)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"len_f": 0.0}, "len_f must be a positive"),
        ({"len_t": -0.01}, "len_t must be a positive"),
        ({"len_m": float("nan")}, "len_m"),
        ({"len_hip": float("inf")}, "len_hip"),
        ({"mass": 0}, "mass"),
        ({"len_f": "6 cm"}, "len_f must be a number"),
        ({"joint_limits": ((0.5, -0.5), (0, 1), (-1, 0), (-1, 0.5))}, "lower 0.5 rad must be below upper -0.5"),
        ({"joint_limits": ((-4, 1), (0, 1), (-1, 0), (-1, 0.5))}, r"within \[-pi, pi\]"),
        ({"joint_limits": ((-1, 1), (0, 1))}, r"shape \(4, 2\)"),
        ({"nominal_q": (0.0, 2.0, -1.0, 0.0)}, "nominal_q theta2 = 2.0 rad lies outside"),
        ({"nominal_q": (0.0, 0.5, -1.0)}, r"shape \(4,\)"),
        ({"nominal_q": (0.0, float("nan"), -1.0, 0.0)}, "finite"),
        ({"mount_angles": (0.0,) * 7}, "n_legs must be an even integer in 4..32, got 7"),
        ({"mount_angles": (0.0,) * 6, "n_legs": 8}, r"shape \(8,\)"),
        ({"mount_angles": (0.0,) * 8}, "hips 0 mm apart"),
        ({"n_legs": 5}, "n_legs must be an even integer"),
        ({"n_legs": 34}, "n_legs must be an even integer in 4..32"),
        ({"body_mass_fraction": 1.5}, r"body_mass_fraction must be in \[0, 1\]"),
        ({"torque_limits": (0.2, 0.2, 0.0, 0.2)}, "torque_limits must be finite and > 0"),
        ({"leg_names": ("a",) * 8}, "distinct"),
    ],
)
def test_bad_fields_raise(kwargs, message):
    with pytest.raises(ValidationError, match=message):
        SpiderModel(**kwargs)


def test_errors_are_value_errors():
    with pytest.raises(ValueError):
        SpiderModel(len_f=-1.0)


def test_frozen(model):
    with pytest.raises(AttributeError):
        model.len_f = 0.1


def test_json_round_trip(model, tmp_path):
    path = tmp_path / "m.json"
    other = SpiderModel(len_f=0.07, mass=0.8)
    path.write_text(other.to_json())
    assert SpiderModel.from_json(path) == other
    assert SpiderModel.from_dict(model.to_dict()) == model


def test_from_dict_rejects_unknown_fields_and_files(tmp_path):
    with pytest.raises(ValidationError, match="unknown model field.*'len_x'"):
        SpiderModel.from_dict({"len_x": 1.0})
    with pytest.raises(ValidationError, match="cannot read model file"):
        SpiderModel.from_json(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ValidationError, match="not valid JSON"):
        SpiderModel.from_json(bad)


@pytest.mark.parametrize(
    "q, message",
    [
        (np.zeros(3), r"shape \(4,\) or \(\.\.\., 4\)"),
        (np.zeros((2, 5)), r"shape \(4,\) or \(\.\.\., 4\)"),
        (np.array([0.0, np.nan, 0, 0]), "finite; entry \\(1,\\) is nan"),
        (np.array([[0.0, 0, 0, 0], [0, 0, np.inf, 0]]), "finite; entry \\(1, 2\\) is inf"),
        ("abcd", "numeric"),
    ],
)
def test_bad_joint_arrays_raise(model, q, message):
    with pytest.raises(ValidationError, match=message):
        model.leg_fk(0, q)


def test_robot_fk_shape_checked(model):
    with pytest.raises(ValidationError, match=r"\(8, 4\)"):
        model.robot_fk(np.zeros((7, 4)))


def test_limits_helpers(model):
    q = model.nominal
    assert model.within_limits(q)
    assert not model.within_limits(q + np.array([0, 0, 1.5, 0]))  # theta3 above 0
    margin = model.limit_margin(q)
    np.testing.assert_allclose(margin, np.radians([30, 60, 70, 10]))
