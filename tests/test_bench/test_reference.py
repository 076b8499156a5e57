"""Reference optima: extrapolation, the confirmation rule and a suite's choice of candidates."""

import math

import numpy as np
import pytest

from toppbench.cli import main
from toppbench.reference import AGREEMENT, CANDIDATES, PRECISION, ReferenceTable, decide, extrapolate, reference_tasks
from toppbench.reference_rules import CANDIDATE_SETS, FULL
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
    file.write_text('name = "two"\n[references]\ncandidates = ["switching_robust", "closed_form"]\n'
                    + POINT_MASS + METHODS)
    suite = load_suite(str(file))
    assert suite.reference_candidates == ("closed_form", "switching_robust")  # canonical order
    assert reference_tasks(suite.problems, suite.reference_candidates)[0]["candidates"] == ["closed_form",
                                                                                           "switching_robust"]
    default = tmp_path / "all.toml"
    default.write_text(POINT_MASS + METHODS)
    assert load_suite(str(default)).reference_candidates == FULL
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
        ('[references]\nfamilies = ["toppra"]\n', "references.families: unknown key (valid keys: candidates, set)"),
        ('[references]\ncandidates = []\n', "references.candidates: expected a list of candidate names (valid: "
                                            + ", ".join(CANDIDATES)),
        ('[references]\ncandidates = ["toppra"]\n', "references.candidates: unknown candidate 'toppra' (valid: "
                                                    + ", ".join(CANDIDATES)),
        ('[references]\ncandidates = ["casadi_extrapolated", "casadi_extrapolated"]\n',
         "references.candidates: 'casadi_extrapolated' is listed twice"),
        ('[references]\ncandidates = ["switching", "switching_robust"]\n',
         "references.candidates: a reference needs candidates of two method families"),
        ('[references]\nset = "quick"\n', "references.set: unknown candidate set 'quick' (valid: full, fast)"),
        ('[references]\nset = "fast"\ncandidates = ["closed_form", "switching"]\n',
         "references: give either candidates or set, not both"),
    ],
)
def test_malformed_references_table_is_one_line_naming_the_field(tmp_path, capsys, table, expected):
    file = tmp_path / "bad.toml"
    file.write_text(table + POINT_MASS + METHODS)
    assert main(["reference", "--suite", str(file), "--results", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(file) in err[0] and expected in err[0], err


TWO_LINES = POINT_MASS + POINT_MASS.replace('"line"', '"line2"').replace("0.5]]", "0.25]]")
CHEAP = "closed_form,switching_robust"


def test_reference_sample_takes_the_first_problems_and_candidates_override_the_suite(tmp_path, capsys):
    file = tmp_path / "lines.toml"
    file.write_text('name = "lines"\n' + TWO_LINES + METHODS)
    results = tmp_path / "r"
    assert main(["reference", "--suite", str(file), "--results", str(results), "--jobs", "1", "--sample", "1",
                 "--candidates", CHEAP]) == 0
    table = ReferenceTable(results / "lines" / "reference.csv")
    assert list(table.rows) == ["line"]  # only the first problem
    row = table.rows["line"]
    assert row["source"] == "closed_form+switching" and str(row["toppra_extrapolated"]) == ""  # not computed
    assert "1 computed" in capsys.readouterr().out
    # A larger sample resumes: only the new problem is computed.
    assert main(["reference", "--suite", str(file), "--results", str(results), "--jobs", "1", "--sample", "2",
                 "--candidates", CHEAP]) == 0
    assert "1 computed" in capsys.readouterr().out
    assert list(ReferenceTable(results / "lines" / "reference.csv").rows) == ["line", "line2"]


def test_reference_rerun_of_one_problem_keeps_the_others(tmp_path, capsys):
    file = tmp_path / "lines.toml"
    file.write_text('name = "lines"\n' + TWO_LINES + METHODS)
    results = tmp_path / "r"
    assert main(["reference", "--suite", str(file), "--results", str(results), "--jobs", "1",
                 "--candidates", CHEAP]) == 0
    csv_file = results / "lines" / "reference.csv"
    before = ReferenceTable(csv_file).rows
    first_line = csv_file.read_text().splitlines()[1]
    capsys.readouterr()
    assert main(["reference", "--suite", str(file), "--results", str(results), "--jobs", "1", "--candidates", CHEAP,
                 "--rerun", "--only-problem", "line2"]) == 0
    assert "1 computed" in capsys.readouterr().out
    after = ReferenceTable(csv_file).rows
    assert list(after) == ["line", "line2"] and csv_file.read_text().splitlines()[1] == first_line  # untouched
    assert after["line2"]["reference_duration"] == before["line2"]["reference_duration"]  # the same rule again
    assert not (results / "lines" / "reference.csv.partial").exists()


@pytest.mark.parametrize(
    "arguments, expected",
    [
        (["--only-problem", "nope"], "--only-problem: 'nope' is not in suite lines"),
        (["--sample", "0"], "--sample: expected an integer >= 1, got '0'"),
        (["--sample", "two"], "--sample: expected an integer >= 1, got 'two'"),
        (["--sample", "3"], "--sample: expected at most 2 (the problems of suite lines), got 3"),
        (["--candidates", "toppra"], "--candidates: unknown candidate 'toppra' (valid: " + ", ".join(CANDIDATES)),
        (["--candidates", ","], "--candidates: expected a list of candidate names"),
        (["--candidates", "switching,switching_robust"],
         "--candidates: a reference needs candidates of two method families"),
        (["--candidates", "closed_form,closed_form"], "--candidates: 'closed_form' is listed twice"),
    ],
)
def test_bad_sample_or_candidates_is_one_line_and_exit_2(tmp_path, capsys, arguments, expected):
    file = tmp_path / "lines.toml"
    file.write_text('name = "lines"\n' + TWO_LINES + METHODS)
    assert main(["reference", "--suite", str(file), "--results", str(tmp_path / "r"), *arguments]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and expected in err[0], err
    assert not (tmp_path / "r" / "lines" / "reference.csv").exists()  # nothing computed


def _reference(value, confirmed, source, spread, **candidates):
    return {"reference_duration": value, "confirmed": str(confirmed), "source": source, "spread": spread,
            **{name: candidates.get(name, "") for name in CANDIDATES}}


def test_gap_checks_count_a_pass_only_against_a_confirmed_reference():
    import pandas as pd

    from toppbench.reference import gap_checks, summarize

    references = {
        # switching + casadi 4e-7 apart: the answer at the old switching value passes (|gap| = spread/2).
        "a": _reference(1.0 + 2e-7, True, "switching+casadi", 4e-7, switching_robust=1.0,
                        casadi_extrapolated=1.0 + 4e-7),
        # the answer moved 1e-6 below the reference: |gap| > spread 4e-7, no pass.
        "b": _reference(2.0, True, "switching+casadi", 4e-7, switching_robust=2.0 - 4e-7,
                        casadi_extrapolated=2.0 + 4e-7),
        # unconfirmed: the answer equals the recorded value, and still no pass.
        "c": _reference(3.0, False, "", 0.5, switching_robust=3.0),
        # toppra + casadi confirm it (to 1e-5 only); the answer lies at the reference but is rejected: no pass.
        "d": _reference(4.0, True, "toppra+casadi", 5e-6, toppra_extrapolated=4.0 - 1e-5,
                        casadi_extrapolated=4.0 + 1e-5),
        # confirmed without the switching family: the answer 2e-6 above it passes; its independent gap is to the
        # farther of the two families.
        "e": _reference(5.0, True, "toppra+casadi", 6e-6, toppra_extrapolated=5.0 - 1.5e-5,
                        casadi_extrapolated=5.0 + 1.5e-5),
        # no result row for the method: not verified.
        "f": _reference(6.0, True, "switching+casadi", 1e-7, switching_robust=6.0, casadi_extrapolated=6.0 + 6e-7),
    }
    results = pd.DataFrame([
        {"problem": "a", "method": "switching-robust", "repeat": 0, "verified": True, "duration": 1.0},
        {"problem": "b", "method": "switching-robust", "repeat": 0, "verified": True, "duration": 2.0 * (1 - 1e-6)},
        {"problem": "c", "method": "switching-robust", "repeat": 0, "verified": True, "duration": 3.0},
        {"problem": "d", "method": "switching-robust", "repeat": 0, "verified": False, "duration": 4.0},
        {"problem": "e", "method": "switching-robust", "repeat": 0, "verified": True, "duration": 5.0 + 1e-5},
        {"problem": "f", "method": "toppra", "repeat": 0, "verified": True, "duration": 6.0},
    ])
    checks = {c.problem: c for c in gap_checks(results, references, "switching-robust")}
    assert list(checks) == list("abcdef")
    assert checks["a"].within and checks["a"].gap == pytest.approx(-2e-7, rel=1e-6)
    assert checks["a"].independent_gap == pytest.approx(4e-7, rel=1e-6)  # to casadi, the other family
    assert not checks["b"].within and checks["b"].gap == pytest.approx(-1e-6, rel=1e-6)
    assert not checks["c"].within and math.isnan(checks["c"].gap)
    assert not checks["d"].within and not checks["d"].verified
    assert checks["e"].within and checks["e"].gap == pytest.approx(2e-6, rel=1e-6)  # 2e-6 <= spread 6e-6
    assert checks["e"].independent_gap == pytest.approx(2.5e-5 / 5.0, rel=1e-6)  # to toppra, the farther family
    assert not checks["f"].verified and not checks["f"].within
    summary = summarize(list(checks.values()))
    assert (summary.referenced, summary.confirmed, summary.precise, summary.with_switching) == (6, 5, 3, 3)
    assert (summary.verified, summary.within) == (3, 2)
    assert summary.max_gap == pytest.approx(2e-6, rel=1e-6)
    assert summary.max_spread == pytest.approx(6e-6)
    assert summary.max_independent_gap == pytest.approx(5e-6, rel=1e-6)


def test_the_sweep_summary_script_counts_a_folder(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    import pandas as pd

    from toppbench.reference import COLUMNS as REFERENCE_COLUMNS
    from toppbench.results import COLUMNS

    folder = tmp_path / "sweep-x"
    folder.mkdir()
    rows = [{"problem": p, "method": "switching-robust", "grid": "", "repeat": 0, "verified": True, "duration": d}
            for p, d in (("a", 1.0), ("b", 2.0 * (1 - 1e-6)))]
    pd.DataFrame(rows, columns=list(COLUMNS)).to_csv(folder / "results.csv", index=False)
    references = [{"problem": "a", **_reference(1.0 + 2e-7, True, "switching+casadi", 4e-7, switching_robust=1.0,
                                                casadi_extrapolated=1.0 + 4e-7)},
                  {"problem": "b", **_reference(2.0, True, "switching+casadi", 4e-7, switching_robust=2.0 - 4e-7,
                                                casadi_extrapolated=2.0 + 4e-7)}]
    pd.DataFrame(references, columns=list(REFERENCE_COLUMNS)).to_csv(folder / "reference.csv", index=False)
    script = Path(__file__).resolve().parents[2] / "results" / "sweeps" / "reference_summary.py"
    out = subprocess.run([sys.executable, str(script), "--folder", str(tmp_path), "--details"], capture_output=True,
                         text=True, check=True).stdout
    # referenced, confirmed, to 1e-6, incl. switching, verified, within; max |gap|, spread, independent gap
    assert "| `sweep-x` | 2 | 2 | 2 | 2 | 2 | 1 | 1.0e-06 | 4.0e-07 | 1.2e-06 |" in out, out
    assert "`sweep-x` b: gap -1.00e-06, |gap| > spread 4.00e-07" in out


def test_the_fast_set_confirms_the_point_mass_and_records_the_cpu_time(tmp_path):
    # switching-robust against the casadi transcription at moderate N (casadi-highs: no viscous friction).
    chosen = tmp_path / "chosen.toml"
    chosen.write_text('name = "fast"\n[references]\nset = "fast"\n' + POINT_MASS + METHODS)
    assert load_suite(str(chosen)).reference_candidates == CANDIDATE_SETS["fast"] == ("switching_robust",
                                                                                     "casadi_moderate")
    file = tmp_path / "fast.toml"  # the same set by name on the command line
    file.write_text('name = "fast"\n' + POINT_MASS + METHODS)
    assert main(["reference", "--suite", str(file), "--results", str(tmp_path / "r"), "--jobs", "1",
                 "--candidates", "fast"]) == 0
    row = ReferenceTable(tmp_path / "r" / "fast" / "reference.csv").rows["line"]
    assert str(row["confirmed"]) == "True" and row["source"] == "switching+casadi"
    feasible = float(row["switching_robust"])
    assert abs(float(row["casadi_moderate"]) - feasible) <= PRECISION * feasible
    assert all(str(row[name]) == "" for name in ("closed_form", "toppra_extrapolated", "casadi_extrapolated"))
    assert float(row["cpu_seconds"]) > 0.0
    header = (tmp_path / "r" / "fast" / "reference.csv").read_text().splitlines()[0].split(",")
    assert header[-2:] == ["casadi_moderate", "cpu_seconds"]


def test_a_table_without_the_new_columns_is_read_and_upgraded(tmp_path):
    from toppbench.reference import COLUMNS

    file = tmp_path / "reference.csv"
    older = COLUMNS[:COLUMNS.index("problem_hash") + 1]
    file.write_text(",".join(older) + "\nline,1.0,True,switching+casadi,1e-07,,,1.0,,1.0000001,,abc\n")
    table = ReferenceTable(file)
    assert table.duration("line") == 1.0 and table.has("line", "abc")
    table.put({"problem": "other", "reference_duration": 2.0, "confirmed": True, "casadi_moderate": 2.0,
               "cpu_seconds": 1.5})
    lines = file.read_text().splitlines()
    assert lines[0] == ",".join(COLUMNS) and lines[1].endswith(",abc,,") and lines[2].endswith(",2.0,1.5")


def test_an_unconfirmed_row_says_where_the_extrapolation_lies_against_the_feasible_duration():
    # Below the verified (feasible) switching-robust duration: it may lie above T*; above it: the
    # extrapolation is off. Neither confirms a reference.
    below = decide("p", {"switching_robust": 1.0, "casadi_moderate": 1.0 - 3e-5})
    assert not below["confirmed"] and below["reference_duration"] == 1.0
    assert "casadi_moderate -3.0e-05 from the verified feasible T: switching-robust may lie above T*" in below["note"]
    above = decide("p", {"switching_robust": 1.0, "casadi_moderate": 1.0 + 3e-5})
    assert not above["confirmed"] and "+3.0e-05" in above["note"] and "the extrapolation is off" in above["note"]
    # Two grid families agreeing above the verified feasible T: both off (T* <= feasible T).
    raised = decide("p", {"switching_robust": 1.0, "toppra_extrapolated": 1.0 + 1.8e-5,
                          "casadi_moderate": 1.0 + 1.9e-5})
    assert not raised["confirmed"] and "above the verified feasible T (T* <= feasible T)" in raised["note"]
    lowered = decide("p", {"switching_robust": 1.0, "toppra_extrapolated": 1.0 - 1.8e-5,
                           "casadi_moderate": 1.0 - 1.9e-5})
    assert lowered["confirmed"] and lowered["source"] == "toppra+casadi"  # below it: T* may lie there
    within = decide("p", {"switching_robust": 1.0, "casadi_moderate": 1.0 - 4e-6})
    assert within["confirmed"] and within["source"] == "switching+casadi" and "1e-05 only" in within["note"]


def test_every_sweep_asks_for_the_fast_set():
    import tomllib

    from toppbench.sweep import SweepOptions, sweep_suite

    rigid = tomllib.loads(sweep_suite(SweepOptions(("planar_2r",), 1))[1])
    assert rigid["references"] == {"set": "fast"}
    drives = tomllib.loads(sweep_suite(SweepOptions(("planar_2r",), 1, drives=True))[1])
    assert drives["references"] == {"set": "fast"}  # Ipopt at N = 400, 800 with viscous friction


def _point_mass(waypoints, **robot):
    from toppbench.problem_file import problem_from_mapping

    return problem_from_mapping({"name": "p", "robot": {"name": "point_mass", **robot},
                                 "path": {"waypoints": waypoints}})


def _without(rule_name, **change):
    """GRID_RULES with one rule's fields replaced (to show what the real rule fixes)."""
    import dataclasses

    from toppbench.reference_rules import GRID_RULES

    return {**GRID_RULES, rule_name: dataclasses.replace(GRID_RULES[rule_name], **change)}


def test_the_graded_path_is_the_same_path_reparametrised():
    from toppbench.graded_path import GradedPath, graded_problem
    from toppbench.robots.path import SplinePath

    path = SplinePath(np.array([[0.0, 1.0], [0.4, -0.2], [1.1, 0.3], [0.7, 0.9]]))
    graded = GradedPath(path, 0.99)
    u = np.linspace(0.0, 1.0, 101)
    s, slope, _ = graded.position(u)
    assert s[0] == 0.0 and s[-1] == 1.0 and np.all(np.diff(s) > 0.0) and slope[0] == pytest.approx(0.01)
    np.testing.assert_allclose(graded.q(u), path.q(s), rtol=0, atol=1e-15)
    step = 1e-6  # derivatives against central differences of q(σ(u))
    np.testing.assert_allclose(graded.dq_ds(u[1:-1]), (graded.q(u[1:-1] + step) - graded.q(u[1:-1] - step))
                               / (2 * step), rtol=0, atol=1e-7)
    np.testing.assert_allclose(graded.d2q_ds2(u[1:-1]), (graded.dq_ds(u[1:-1] + step)
                                                        - graded.dq_ds(u[1:-1] - step)) / (2 * step),
                               rtol=0, atol=1e-5)
    with pytest.raises(ValueError, match="grading"):
        GradedPath(path, 1.0)
    # Stops are put on gridpoints of every grid a multiple of 400 (here with the grading too).
    stopping = GradedPath(path, 0.99, stops=(0.3, 2.0 / 3.0), grid=400)
    s = stopping.position(np.linspace(0.0, 1.0, 801))[0]
    assert s[0] == 0.0 and s[-1] == 1.0 and np.all(np.diff(s) > 0.0)
    assert np.min(np.abs(s - 0.3)) < 1e-15 and np.min(np.abs(s - 2.0 / 3.0)) < 1e-15
    with pytest.raises(ValueError, match="nearer than one interval"):
        GradedPath(path, 0.0, stops=(0.5, 0.5001), grid=400)
    moving = graded_problem(_point_mass([[-0.5], [0.5]]), 0.5)
    assert moving.start_path_speed == 0.0 and isinstance(moving.path, GradedPath)


def test_with_a_velocity_limit_the_grid_is_graded_towards_the_ends(monkeypatch):
    # A point mass on a line with force and velocity limits: T* = L/v + v/a (accelerate, cruise,
    # brake), the acceleration phases 1e-3 of the path: shorter than a grid interval at N = 400.
    import toppbench.reference as reference
    from toppbench.reference import candidates, closed_form

    acceleration = 4.0 / closed_form(_point_mass([[-0.5], [0.5]])) ** 2  # T = 2 sqrt(L/a), L = 1
    limit = math.sqrt(2e-3 * acceleration)
    problem = _point_mass([[-0.5], [0.5]], velocity_limit=[limit])
    exact = 1.0 / limit + limit / acceleration
    graded = candidates(problem, ["casadi_moderate"])["casadi_moderate"]
    assert abs(graded - exact) <= PRECISION * exact
    monkeypatch.setattr(reference, "GRID_RULES", _without("casadi_moderate", velocity_grading=0.0))
    uniform = candidates(problem, ["casadi_moderate"])["casadi_moderate"]
    assert abs(uniform - exact) > AGREEMENT * exact  # the uniform grid misses the acceleration layers


def test_at_a_stop_the_transcription_is_extrapolated_at_first_order(monkeypatch):
    # A point mass that stops half way (a repeated waypoint): two rest-to-rest motions of 0.5 each.
    import toppbench.reference as reference
    from toppbench.reference import candidates, closed_form, inner_stops

    acceleration = 4.0 / closed_form(_point_mass([[-0.5], [0.5]])) ** 2
    problem = _point_mass([[-0.5], [0.0], [0.0], [0.5]])
    assert list(inner_stops(problem)) == [0.5] and inner_stops(_point_mass([[-0.5], [0.5]])).size == 0
    exact = 2 * 2.0 * math.sqrt(0.5 / acceleration)
    assert abs(candidates(problem, ["casadi_moderate"])["casadi_moderate"] - exact) <= PRECISION * exact
    # A stop at s = 2/3, off every grid N = 400, 800, 1600: the reparametrisation puts it on one.
    # Legs of 0.8 and 0.2: T* = 2 sqrt(0.8/a) + 2 sqrt(0.2/a) = 1.2.
    off_grid = _point_mass([[-0.5], [0.1], [0.3], [0.3], [0.5]])
    assert abs(candidates(off_grid, ["casadi_moderate"])["casadi_moderate"] - 1.2) <= PRECISION * 1.2
    monkeypatch.setattr(reference, "GRID_RULES", _without("casadi_moderate", orders_at_stops=None))
    second_order = candidates(problem, ["casadi_moderate"])["casadi_moderate"]
    assert abs(second_order - exact) > AGREEMENT * exact  # the (2, 3) rule is off at a stop


def test_a_crashing_candidate_costs_only_itself_and_the_tie_breaker_stands_in(monkeypatch):
    # switching-robust raising (as its ZeroDivisionError did on talos_arm-s7000000): the row keeps
    # casadi_moderate, says why switching_robust is missing, and the third family confirms it.
    import toppbench.reference as reference

    real = reference._duration

    def crashing(problem, method, *args, **kwargs):
        if method == "switching-robust":
            raise ZeroDivisionError("float division by zero")
        return real(problem, method, *args, **kwargs)

    monkeypatch.setattr(reference, "_duration", crashing)
    task = reference_tasks([load_problem_of(POINT_MASS)], ("switching_robust", "casadi_moderate"))[0]
    row = reference.reference_row(task)
    assert "switching_robust failed: ZeroDivisionError: float division by zero" in row["note"]
    assert row["switching_robust"] is None and row["casadi_moderate"] is not None
    assert row["toppra_extrapolated"] is not None  # the tie-breaker, computed since no two agreed
    assert row["confirmed"] and row["source"] == "toppra+casadi"


def test_the_tie_breaker_decides_between_two_families_that_disagree(monkeypatch):
    import toppbench.reference as reference

    real = reference._grid_candidate

    def off(problem, rule):  # a casadi extrapolation 1e-4 off
        value = real(problem, rule)
        return value * (1 + 1e-4) if rule.method == "casadi-highs" else value

    monkeypatch.setattr(reference, "_grid_candidate", off)
    task = reference_tasks([load_problem_of(POINT_MASS)], ("switching_robust", "casadi_moderate"))[0]
    row = reference.reference_row(task)
    assert row["confirmed"] and row["source"] == "switching+toppra" and row["toppra_extrapolated"] is not None
    monkeypatch.setattr(reference, "_grid_candidate", real)
    agreeing = reference.reference_row(task)  # two families agree: no third one is computed
    assert agreeing["confirmed"] and agreeing["toppra_extrapolated"] is None


def load_problem_of(text):
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as folder:
        file = Path(folder) / "one.toml"
        file.write_text('name = "one"\n' + text + METHODS)
        return load_suite(str(file)).problems[0]
