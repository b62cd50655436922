"""A sweep varies the gait's support window and lift-off angle as conditions."""

import math

import pytest

from spidersym.sweep import SpecError, load_spec, tasks
from spidersym.sweep.evaluate import evaluate


def test_the_window_is_a_condition_with_the_paper_default():
    spec = load_spec({"model": {"len_f": [0.06]}})
    assert spec.conditions["window_lo_deg"] == (25.0,) and spec.conditions["window_hi_deg"] == (35.0,)
    assert spec.conditions["liftoff_deg"] == (70.0,)


def test_rows_of_two_windows_hold_their_support_angles_inside_them():
    spec = load_spec({"model": {"len_f": [0.06]}, "conditions": {"slope_deg": [30], "window_hi_deg": [35, 31],
                                                                  "dt": [0.05], "cycles": [1]}})
    rows = [evaluate(t) for t in tasks(spec)]
    assert [r["window_hi_deg"] for r in rows] == [35, 31] and all(r["status"] == "ok" for r in rows)
    # the smallest support angle is the row's figure; the walk reaches 30 deg (the touch-down) in both
    assert all(25 - 1e-9 <= r["min_approach_deg"] <= 30 + 1e-6 for r in rows)


def test_a_row_walks_with_its_window(monkeypatch):
    """The window a row names is the one the walk's gait parameters carry."""
    import spidersym.sweep.evaluate as ev

    seen = []
    real = ev.simulate

    def spy(model, **kwargs):
        seen.append(kwargs["params"])
        return real(model, **kwargs)

    monkeypatch.setattr(ev, "simulate", spy)
    spec = load_spec({"model": {"len_f": [0.06]}, "conditions": {"window_lo_deg": [28], "window_hi_deg": [31],
                                                                  "liftoff_deg": [72], "dt": [0.05], "cycles": [1]}})
    (row,) = [evaluate(t) for t in tasks(spec)]
    assert row["status"] == "ok" and len(seen) == 1
    p = seen[0]
    assert p.window == pytest.approx((math.radians(28), math.radians(31)), rel=1e-12)
    assert p.liftoff_beta == pytest.approx(math.radians(72), rel=1e-12)
    assert row["min_liftoff_approach_deg"] > 72


@pytest.mark.parametrize("conditions, words", [
    ({"window_lo_deg": [36]}, ["window_lo_deg = 36", "window_hi_deg = 35", "0 < low < high < 90 deg"]),
    ({"liftoff_deg": [30]}, ["liftoff_deg = 30", "liftoff_beta must be in (35, 90) deg"]),
    ({"window_hi_deg": [95]}, ["window_hi_deg", "95", "<= 90 deg"]),
    ({"window_lo_deg": [0]}, ["window_lo_deg", "> 0 and <= 90 deg"]),
    ({"window_hi_deg": [90], "liftoff_deg": [89]}, ["window_hi_deg = 90", "0 < low < high < 90 deg"]),
])
def test_a_bad_window_in_a_spec_is_a_clear_error(conditions, words):
    with pytest.raises(SpecError) as info:
        load_spec({"model": {"len_f": [0.06]}, "conditions": conditions})
    for word in words:
        assert word in str(info.value), (word, str(info.value))
