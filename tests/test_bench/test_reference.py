"""Reference optima: extrapolation and the confirmation rule."""

import math

import pytest

from toppbench.reference import decide, extrapolate


def test_richardson_removes_first_and_second_order_terms():
    exact, c, d = 1.25, 0.7, -3.0
    grids = (1000, 2000, 4000)
    values = [exact + c / n + d / n**2 for n in grids]
    assert extrapolate(grids, values) == pytest.approx(exact, rel=1e-13)
    with pytest.raises(ValueError):
        extrapolate((1000, 3000, 4000), values)


def test_two_families_must_agree():
    # The two switching methods share their integrator: together they confirm nothing.
    row = decide("p", {"switching": 1.0, "switching_robust": 1.0 + 1e-9, "toppra_extrapolated": 1.001})
    assert row["confirmed"] is False and "no two method families" in row["note"]
    row = decide("p", {"switching_robust": 1.0, "toppra_extrapolated": 1.0 + 4e-6, "casadi_extrapolated": 1.1})
    assert row["confirmed"] is True and row["source"] == "switching+toppra"
    assert row["reference_duration"] == pytest.approx(1.0 + 2e-6)  # the mean: no method is its own reference
    assert row["spread"] == pytest.approx(4e-6, rel=1e-4)


def test_closed_form_is_the_value_when_confirmed():
    row = decide("p", {"closed_form": 2.0, "switching_robust": 2.0 + 1e-8, "casadi_extrapolated": 2.0 + 1e-5})
    assert row["confirmed"] and row["reference_duration"] == 2.0
    assert row["source"] == "closed_form+switching+casadi"
    lonely = decide("p", {"closed_form": 2.0})
    assert not lonely["confirmed"] and lonely["reference_duration"] == 2.0 and math.isnan(lonely["spread"])
