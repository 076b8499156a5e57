"""Issue 24, items 1, 4 and 9: whatever a method returns, the verifier judges what it samples,
garbage becomes one ``error`` row with a one-line reason, and every row reads back as written.

The misbehaving methods are test-only plugins (``toy_hostile_methods``).
"""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import toy_hostile_methods  # noqa: F401  (registers the hostile test-only methods here too)
from toppbench import load_problem, solve
from toppbench.cli import main
from toppbench.folder import FolderError
from toppbench.methods.solution import PhaseProfile, Solution, Status
from toppbench.results import ResultsFile, load_rows, one_line
from toppbench.returns import checked_solution
from toppbench.runner import run_suite
from toppbench.suite import load_suite
from toppbench.verify import verify
from toy_hostile_methods import HOSTILE_TEXT, LateMutation

TESTS = Path(__file__).resolve().parents[1]
POINT_MASS = {"robot": {"name": "point_mass"}, "path": {"waypoints": [[-0.5], [0.5]]}}
POINT_MASS_TOML = 'robot = { name = "point_mass" }\npath = { waypoints = [[-0.5], [0.5]] }\n'


@pytest.fixture(scope="module")
def point_mass():
    return load_problem(POINT_MASS)


# --- item 1: the verifier judges what it samples --------------------------------------------

def test_a_profile_turned_backwards_after_its_constructor_is_rejected(point_mass):
    profile = PhaseProfile([0.0, 0.5, 1.0], [0.0, 10.0, 0.0])
    profile.s.setflags(write=True)
    profile.s[1] = -10.0
    verdict = verify(point_mass, profile)
    assert not verdict.success
    assert "strictly increasing" in verdict.reason


def test_a_look_alike_profile_is_not_judged_by_its_own_time_law(point_mass):
    verdict = verify(point_mass, toy_hostile_methods.DuckProfile(point_mass))
    assert not verdict.success
    assert "expected a PhaseProfile or SmoothPhaseProfile, got DuckProfile" in verdict.reason


def test_a_subclass_claiming_a_faster_time_law_gets_the_verifiers_duration(point_mass):
    result = solve(point_mass, "test-liar-law")
    honest = verify(point_mass, PhaseProfile([0.0, 0.5, 1.0], [0.0, 1.0, 0.0]))
    assert result.duration == honest.duration == pytest.approx(2.0)


def test_changing_the_arrays_after_returning_changes_nothing_judged(point_mass):
    result = solve(point_mass, "test-late-mutation")
    assert result.verified
    kept = LateMutation.kept[-1]
    kept.path_velocity[1] = 1e3  # the method's own array, after its answer was judged
    assert result.solution.profile.path_velocity[1] == 1.0
    assert result.trajectory.duration == pytest.approx(result.duration)


def test_solve_command_does_not_accept_a_backwards_motion(tmp_path, capsys):
    file = tmp_path / "point.toml"
    file.write_text(POINT_MASS_TOML)
    code = main(["solve", str(file), "--method", "test-backwards", "--plugin", "toy_hostile_methods"])
    record = json.loads(capsys.readouterr().out)
    assert code != 0 and record["verified"] is False and record["status"] == "error"
    assert "strictly increasing" in record["message"]


# --- item 9: garbage returns are error rows with one line of reason ------------------------

GARBAGE = {
    "test-status-string": "invalid return: status: expected a Status (e.g. Status.OK), got str 'ok'",
    "test-dict-profile": "invalid return: profile: expected a PhaseProfile or SmoothPhaseProfile, got dict",
    "test-none": "invalid return: expected a Solution, got NoneType None",
    "test-not-solution": "invalid return: expected a Solution, got dict",
    "test-bad-switch-point": "invalid return: details.switching_points[0].s: expected a finite number from 0 to 1",
    "test-bad-iterations": "invalid return: details.iterations: expected an integer >= 0 or None, got str 'many'",
    "test-bad-details": "invalid return: details: expected a mapping, got list [1, 2]",
    "test-solve-list": "invalid return: solve_s: expected CPU seconds (a number), got list [1.0, 2.0]",
    "test-setup-nan": "invalid return: setup_s: expected finite CPU seconds >= 0, got nan",
    "test-message-type": "invalid return: message: expected a string, got list",
    "test-backwards": "invalid return: phase profile s must be strictly increasing",
    "test-duck-profile": "invalid return: profile: expected a PhaseProfile or SmoothPhaseProfile, got DuckProfile",
}


@pytest.mark.parametrize("method, expected", sorted(GARBAGE.items()))
def test_a_garbage_return_is_an_error_result_with_one_line(point_mass, method, expected):
    result = solve(point_mass, method)
    assert result.status is Status.ERROR and not result.verified
    assert result.solution.message.startswith(expected), result.solution.message
    assert "\n" not in result.solution.message and result.solution.profile is None
    json.dumps(result.record())  # the record prints


def test_a_well_formed_return_comes_back_as_an_equal_copy(point_mass):
    profile = PhaseProfile([0.0, 0.5, 1.0], [0.0, 1.0, 0.0])
    original = Solution(Status.OK, "fine", profile, np.float64(0.5), 2, {"iterations": np.int64(3), "other": "kept"})
    checked = checked_solution(original)
    assert checked.status is Status.OK and checked.message == "fine"
    assert checked.profile is not profile and np.array_equal(checked.profile.s, profile.s)
    assert (checked.setup_s, checked.solve_s) == (0.5, 2.0) and type(checked.solve_s) is float
    assert checked.details == {"iterations": 3, "other": "kept"}


def test_garbage_returns_cost_their_rows_in_a_run_not_the_worker(tmp_path):
    methods = sorted(GARBAGE) + ["test-hostile-message", "toppra"]
    text = f'name = "hostile"\ntimeout = 120\n[[problems]]\nname = "point"\n{POINT_MASS_TOML}'
    text += "".join(f'[[methods]]\nname = "{name}"\n' + ("grids = [50]\n" if name == "toppra" else "")
                    for name in methods)
    (tmp_path / "hostile.toml").write_text(text)
    suite = load_suite(str(tmp_path / "hostile.toml"))
    rows = load_rows(run_suite(suite, tmp_path / "r", jobs=1, plugins=["toy_hostile_methods"], progress=False,
                               compute_references=False))
    assert sorted(rows["method"]) == sorted(methods)  # ordered at the end, and read back
    by_method = {row.method: row for row in rows.itertuples()}
    for method, expected in GARBAGE.items():
        assert by_method[method].status == "error", method
        assert by_method[method].message.startswith(expected), by_method[method].message
    hostile = by_method["test-hostile-message"]
    assert hostile.message == one_line(HOSTILE_TEXT) and hostile.status == "failed"
    assert by_method["toppra"].verified
    assert not rows["message"].str.contains("worker died").any()
    # A second run resumes from the rows in order, and the report reads them.
    run_suite(suite, tmp_path / "r", jobs=1, plugins=["toy_hostile_methods"], progress=False,
              compute_references=False)
    assert len(load_rows(tmp_path / "r" / "hostile" / "results.csv")) == len(methods)
    from toppbench.report import write_report

    assert Path(write_report(suite, tmp_path / "r")).is_file()


# --- item 4: every row reads back the same ---------------------------------------------------

HOSTILE_STRINGS = [
    HOSTILE_TEXT, "\r", "\n", "\r\n", "a\rb", "\x00", "nul\x00end", '"', '""', ",", '","', " lead and trail ",
    "NA", "nan", "None", "True", "", "-", "1e5", "0.10", "ünïcødé ∑ṡ", "tab\there", "\u2028\u2029\x85", "back\\slash",
    "\\r literal", "=cmd|' /C calc'!A0", "#comment", "'quoted'",
]


def _row(problem, message, **numbers):
    return {"problem": problem, "robot": "r", "dof": 1, "path": "p", "variant": "v", "method": "m", "grid": "",
            "repeat": 0, "status": "failed", "verified": False, "message": message, "verifier_message": message,
            "feasible_message": message, **numbers}


def test_hostile_text_reads_back_as_written_after_append_and_reorder(tmp_path):
    file = tmp_path / "results.csv"
    store = ResultsFile(file)
    problems = [f"p{i}" for i in range(len(HOSTILE_STRINGS))]
    for problem, text in zip(problems, HOSTILE_STRINGS):
        store.append(_row(problem, text, solve_s=0.1, duration=math.inf))
    assert len(file.read_text().splitlines()) == len(HOSTILE_STRINGS) + 1  # one line per row
    store.reorder(reversed([(p, "m", "", 0) for p in problems]))  # the end-of-run rewrite
    rows = load_rows(file)
    assert list(rows["problem"]) == problems[::-1]
    for text, row in zip(HOSTILE_STRINGS[::-1], rows.itertuples()):
        expected = one_line(text)
        assert (row.message, row.verifier_message, row.feasible_message) == (expected,) * 3
        if text.isprintable():
            assert row.message == text
    assert ResultsFile(file).keys == {(p, "m", "", 0) for p in problems}


def test_one_line_is_idempotent_and_printable():
    for text in HOSTILE_STRINGS:
        line = one_line(text)
        assert line.isprintable() and one_line(line) == line


def test_a_row_with_a_list_for_a_number_is_refused_before_it_is_written(tmp_path):
    store = ResultsFile(tmp_path / "results.csv")
    with pytest.raises(ValueError, match=r"solve_s: expected a number, got list \[1.0, 2.0\]"):
        store.append(_row("p", "", solve_s=[1.0, 2.0]))
    assert load_rows(tmp_path / "results.csv").empty


def test_a_results_file_with_text_in_a_number_column_is_refused_in_one_line(tmp_path, capsys):
    file = tmp_path / "results.csv"
    ResultsFile(file).append(_row("p", "", solve_s=1.0))
    text = file.read_text().replace(",1.0,", ',"[1.0, 2.0]",', 1)
    file.write_text(text)
    with pytest.raises(FolderError, match=r"line 2: solve_s is not a number \('\[1.0, 2.0\]'\)"):
        load_rows(file)


def test_report_on_a_hostile_folder_exits_with_one_line(tmp_path, capsys):
    suite = tmp_path / "mini.toml"
    suite.write_text(f'name = "mini"\n[[problems]]\nname = "point"\n{POINT_MASS_TOML}[[methods]]\nname = "toppra"\n')
    folder = tmp_path / "r" / "mini"
    ResultsFile(folder / "results.csv").append(_row("point", "x", solve_s=1.0))
    results = folder / "results.csv"
    results.write_text(results.read_text().replace(",1.0,", ',"[1.0, 2.0]",', 1))
    code = subprocess.run([sys.executable, "-m", "toppbench.cli", "report", "--suite", str(suite), "--results",
                           str(tmp_path / "r")], capture_output=True, text=True, timeout=300)
    assert code.returncode == 2, code.stderr
    assert len(code.stderr.strip().splitlines()) == 1 and "solve_s is not a number" in code.stderr
