"""Reference optima: extrapolation, the confirmation rule and a suite's choice of candidates."""

import math

import pytest

from toppbench.cli import main
from toppbench.reference import (AGREEMENT, CANDIDATES, PRECISION, ReferenceTable, decide, extrapolate,
                                 reference_tasks)
from toppbench.suite import load_suite

POINT_MASS = '[[problems]]\nname = "line"\nrobot = { name = "point_mass" }\npath = { waypoints = [[-0.5], [0.5]] }\n'
METHODS = '[[methods]]\nname = "switching"\n'


def test_richardson_removes_first_and_second_order_terms():
    exact, c, d = 1.25, 0.7, -3.0
    grids = (1000, 2000, 4000)
    values = [exact + c / n + d / n**2 for n in grids]
    assert extrapolate(grids, values, (1, 2)) == pytest.approx(exact, rel=1e-13)
    with pytest.raises(ValueError):
        extrapolate((1000, 3000, 4000), values, (1, 2))
    with pytest.raises(ValueError):  # three orders need four grids
        extrapolate(grids, values, (-1, 1, 2))


def test_richardson_removes_a_term_growing_with_n_and_the_second_order_rule():
    # toppra's round-off: a N; casadi's hermite scheme: c/N² + d/N³.
    exact = 0.9
    grids = (2000, 4000, 8000, 16000)
    values = [exact + 2e-10 * n + 0.3 / n - 40.0 / n**2 for n in grids]
    assert extrapolate(grids, values, (-1, 1, 2)) == pytest.approx(exact, rel=1e-12)
    assert abs(extrapolate(grids[1:], values[1:], (1, 2)) - exact) > 1e-6  # the old rule is off
    grids = (1000, 2000, 4000)
    values = [exact + 5.0 / n**2 + 700.0 / n**3 for n in grids]
    assert extrapolate(grids, values, (2, 3)) == pytest.approx(exact, rel=1e-13)


def test_two_families_must_agree():
    # The two switching methods share their integrator: together they confirm nothing.
    row = decide("p", {"switching": 1.0, "switching_robust": 1.0 + 1e-9, "toppra_extrapolated": 1.001})
    assert row["confirmed"] is False and "no two method families" in row["note"]
    row = decide("p", {"switching_robust": 1.0, "toppra_extrapolated": 1.0 + 4e-6, "casadi_extrapolated": 1.1})
    assert row["confirmed"] is True and row["source"] == "switching+toppra"
    assert row["reference_duration"] == pytest.approx(1.0 + 2e-6)  # the mean: no method is its own reference
    assert row["spread"] == pytest.approx(4e-6, rel=1e-4)
    assert f"confirmed to {AGREEMENT:g} only" in row["note"]


def test_the_tightest_agreement_makes_the_value():
    # Two families within PRECISION: a third one 5e-6 away neither moves the value nor widens the spread.
    row = decide("p", {"switching_robust": 1.0, "toppra_extrapolated": 1.0 + 5e-6, "casadi_extrapolated": 1.0 + 4e-7})
    assert row["confirmed"] and row["source"] == "switching+casadi" and row["note"] == ""
    assert row["reference_duration"] == pytest.approx(1.0 + 2e-7, rel=1e-12)
    assert row["spread"] == pytest.approx(4e-7, rel=1e-6) and row["spread"] <= PRECISION


def test_closed_form_is_the_value_when_confirmed():
    row = decide("p", {"closed_form": 2.0, "switching_robust": 2.0 + 1e-8, "casadi_extrapolated": 2.0 + 1e-5})
    assert row["confirmed"] and row["reference_duration"] == 2.0
    assert row["source"] == "closed_form+switching"  # casadi lies 5e-6 away: outside the 1e-6 group
    lonely = decide("p", {"closed_form": 2.0})
    assert not lonely["confirmed"] and lonely["reference_duration"] == 2.0 and math.isnan(lonely["spread"])


def test_a_suite_chooses_its_reference_candidates(tmp_path):
    file = tmp_path / "two.toml"
    file.write_text('name = "two"\n[references]\ncandidates = ["switching_robust", "closed_form"]\n' + POINT_MASS + METHODS)
    suite = load_suite(str(file))
    assert suite.reference_candidates == ("closed_form", "switching_robust")  # canonical order
    assert reference_tasks(suite.problems, suite.reference_candidates)[0]["candidates"] == ["closed_form",
                                                                                           "switching_robust"]
    default = tmp_path / "all.toml"
    default.write_text(POINT_MASS + METHODS)
    assert load_suite(str(default)).reference_candidates == CANDIDATES
    # Computed end to end: only the chosen candidates, and they confirm the reference.
    assert main(["reference", "--suite", str(file), "--results", str(tmp_path / "r"), "--jobs", "1"]) == 0
    row = ReferenceTable(tmp_path / "r" / "two" / "reference.csv").rows["line"]
    assert row["source"] == "closed_form+switching" and str(row["confirmed"]) == "True"
    assert all(str(row[name]) == "" for name in ("switching", "toppra_extrapolated", "casadi_extrapolated"))
    assert row["reference_duration"] == row["closed_form"]


@pytest.mark.parametrize(
    "table, expected",
    [
        ('references = 3\n', "references: expected a table"),
        ('[references]\nfamilies = ["toppra"]\n', "references.families: unknown key (valid keys: candidates)"),
        ('[references]\ncandidates = []\n', "references.candidates: expected a list of candidate names (valid: "
                                            + ", ".join(CANDIDATES)),
        ('[references]\ncandidates = ["toppra"]\n', "references.candidates: unknown candidate 'toppra' (valid: "
                                                    + ", ".join(CANDIDATES)),
        ('[references]\ncandidates = ["casadi_extrapolated", "casadi_extrapolated"]\n',
         "references.candidates: 'casadi_extrapolated' is listed twice"),
        ('[references]\ncandidates = ["switching", "switching_robust"]\n',
         "references.candidates: a reference needs candidates of two method families"),
    ],
)
def test_malformed_references_table_is_one_line_naming_the_field(tmp_path, capsys, table, expected):
    file = tmp_path / "bad.toml"
    file.write_text(table + POINT_MASS + METHODS)
    assert main(["reference", "--suite", str(file), "--results", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(file) in err[0] and expected in err[0], err
