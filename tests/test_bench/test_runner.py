"""The runner: crashes and hangs cost one row, killed runs resume without loss or duplicates."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import toy_methods  # noqa: F401  (registers the test-only methods here too)
from suite_files import PENDULUM, write_suite
from toppbench.cli import main
from toppbench.results import load_rows
from toppbench.runner import run_suite
from toppbench.suite import load_suite

TESTS = Path(__file__).resolve().parents[1]


def test_crashing_and_hanging_methods_cost_one_row_each(tmp_path):
    suite = load_suite(str(write_suite(tmp_path, [
        'name = "test-sleep"', 'name = "test-exit"', 'name = "test-segfault"', 'name = "test-raise"',
        'name = "toppra"\ngrids = [50]'])))
    file = run_suite(suite, tmp_path / "results", jobs=2, timeout=3.0, plugins=["toy_methods"],
                     progress=False, compute_references=False)
    rows = load_rows(file)
    assert len(rows) == 10 and not rows.duplicated(["problem", "method", "grid", "repeat"]).any()
    status = {(r.problem, r.method): r for r in rows.itertuples()}
    for problem in ("swing", "swing2"):
        assert status[(problem, "test-sleep")].status == "timeout"
        assert "within 3 s" in status[(problem, "test-sleep")].message
        assert status[(problem, "test-exit")].status == "error"
        assert "exit code 3" in status[(problem, "test-exit")].message
        assert status[(problem, "test-segfault")].status == "error"
        assert "signal 11" in status[(problem, "test-segfault")].message
        assert status[(problem, "test-raise")].status == "error"
        assert "RuntimeError: planted failure" in status[(problem, "test-raise")].message
        assert status[(problem, "toppra")].status == "ok" and status[(problem, "toppra")].verified
    # Rows are in the suite's case order, whatever order they finished in.
    assert list(rows["method"][:5]) == ["test-sleep", "test-exit", "test-segfault", "test-raise", "toppra"]


def test_killed_run_resumes_without_lost_or_duplicated_rows(tmp_path):
    suite_file = write_suite(tmp_path, ['name = "test-slow"\ngrids = [20, 30, 40, 50, 60, 70, 80, 90]'])
    results = tmp_path / "results"
    command = [sys.executable, "-m", "toppbench.cli", "run", "--suite", str(suite_file), "--results", str(results),
               "--plugin", "toy_methods", "--jobs", "2", "--no-references"]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")])}
    runner = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)
    csv_file = results / "mini" / "results.csv"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if csv_file.exists() and len(csv_file.read_text().splitlines()) >= 4:  # header + 3 rows
            break
        time.sleep(0.05)
    os.killpg(runner.pid, signal.SIGKILL)  # the runner and its workers, mid-run
    runner.wait()
    before = load_rows(csv_file)
    assert 3 <= len(before) < 16
    with csv_file.open("a") as handle:  # as if the kill had torn a line being written
        handle.write("swing,pendulum,1,inline,rigid,test-slow,20")
    subprocess.run(command, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=300)
    after = load_rows(csv_file)
    keys = list(zip(after["problem"], after["method"], after["grid"], after["repeat"]))
    assert len(keys) == len(set(keys)) == 16
    assert set(after["status"]) == {"ok"}
    # Rows finished before the kill were kept as they were, not solved again.
    kept = after.set_index(["problem", "grid"]).loc[list(zip(before["problem"], before["grid"])), "solve_s"]
    assert list(kept) == list(before["solve_s"])


def test_rerun_replaces_rows(tmp_path):
    suite = load_suite(str(write_suite(tmp_path, ['name = "toppra"\ngrids = [50]'])))
    file = run_suite(suite, tmp_path / "r", jobs=1, progress=False, compute_references=False)
    first = load_rows(file)
    assert len(first) == 2
    run_suite(suite, tmp_path / "r", jobs=1, rerun=True, only_problem="swing", progress=False, compute_references=False)
    again = load_rows(file)
    assert len(again) == 2 and list(again["problem"]) == ["swing", "swing2"]
    # The complete run's other row is kept as it was; swing's is replaced.
    assert again["solve_s"].iloc[1] == first["solve_s"].iloc[1]
    assert again["case_hash"].iloc[1] == first["case_hash"].iloc[1]


@pytest.mark.parametrize(
    "text, expected",
    [
        ('[[problems]]\nname = "a"\n' + PENDULUM + '[[methods]]\nname = "nope"\n',
         "methods[0].name: unknown method 'nope' (valid methods:"),
        ('[[problems]]\nname = "a"\n' + PENDULUM + '[[methods]]\nname = "toppra"\ngrids = [1]\n',
         "methods[0].grids: expected an integer >= 2, got 1"),
        ('[[problems]]\nname = "a"\n' + PENDULUM + '[[methods]]\nname = "switching"\ngrids = [100]\n',
         "methods[0].grids: switching is an integration method and takes no grid"),
        ('[[problems]]\nname = "a"\nrobot = { name = "ur55" }\npath = { waypoints = [[0.0], [1.0]] }\n'
         '[[methods]]\nname = "toppra"\n', "problems[0]: robot.name: unknown robot 'ur55'"),
        ('[[generate]]\nrobots = ["ur5"]\nvariants = ["heavy"]\n[[methods]]\nname = "toppra"\n',
         "generate[0].variants: unknown variant 'heavy' (valid: rigid)"),
        ('[[problems]]\nname = "a"\n' + PENDULUM, "methods: the suite has no method"),
        ('timeout = -1\n[[problems]]\nname = "a"\n' + PENDULUM + '[[methods]]\nname = "toppra"\n',
         "timeout: expected seconds > 0 and <= 86400, got -1"),
        ('jobs = 3\n', "jobs: unknown key (valid keys: generate, methods"),
    ],
)
def test_malformed_suite_is_one_line_with_the_file_and_field(tmp_path, capsys, text, expected):
    file = tmp_path / "bad.toml"
    file.write_text(text)
    assert main(["run", "--suite", str(file), "--results", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(file) in err[0] and expected in err[0], err


def test_unknown_suite_name_lists_the_built_in_ones(capsys):
    assert main(["run", "--suite", "nonesuch"]) == 2
    assert "built-in suites: default, guard, quick" in capsys.readouterr().err


def test_a_methods_first_compile_is_not_counted_in_its_cases_timeout(tmp_path):
    # A cold numba cache compiles for tens of CPU seconds before a method's first case in a
    # worker; that is the method's one-time cost (compile_s), not the case's: its timeout starts after.
    suite = load_suite(str(write_suite(tmp_path, ['name = "test-slow-warm-up"\ngrids = [50]'], problems=1)))
    file = run_suite(suite, tmp_path / "results", jobs=1, timeout=3.0, plugins=["toy_methods"],
                     progress=False, compute_references=False)
    rows = load_rows(file)
    assert list(rows["status"]) == ["ok"], list(rows["message"])
