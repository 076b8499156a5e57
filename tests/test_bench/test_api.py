"""The public API (toppbench.load_problem, solve, Result, Trajectory), --plugin and the examples of docs/api.md."""

import json
import re
import sys

import numpy as np
import pandas as pd
import pytest

import toppbench
from readme import doc_block, doc_text
from suite_files import write_suite
from toppbench.api import declared_velocity_note, velocity_limit_note
from toppbench.cli import main
from toppbench.plugins import import_plugin
from toppbench.results import COLUMNS


def run(capsys, *argv):
    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.fixture(scope="module")
def pendulum():
    return toppbench.load_problem(toppbench.example_problem("pendulum"))


@pytest.fixture(scope="module")
def pendulum_toppra(pendulum):
    return toppbench.solve(pendulum, "toppra", grid=200)


def test_docs_api_example_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    exec(compile(doc_block("api", "api.md"), "docs/api.md (example: api)", "exec"), {})
    printed = capsys.readouterr().out.splitlines()
    assert printed[0].startswith("ok True ")
    frame = pd.read_csv(tmp_path / "ur5_line.csv")
    assert list(frame.columns[:4]) == ["t", "s", "sd", "sdd"] and len(frame.columns) == 4 + 4 * 6
    assert frame["s"].iloc[0] == 0.0 and frame["s"].iloc[-1] == pytest.approx(1.0)
    assert [line.split()[0] for line in printed[2:]] == ["switching", "switching-robust", "toppra"]


def test_trajectory_is_toppra_like_and_matches_the_verifier(pendulum_toppra):
    result = pendulum_toppra
    assert result.verified and result.grid == 200
    traj = result.trajectory
    assert traj.duration == pytest.approx(result.duration, rel=1e-12)
    assert traj(0.0).shape == (1,) and traj([0.0, 0.1, traj.duration]).shape == (3, 1)
    t = np.linspace(0.0, traj.duration, 41)
    sample = traj.eval(t)
    assert np.array_equal(traj(t), sample.q) and np.array_equal(traj(t, 1), sample.dq)
    assert np.array_equal(traj(t, 2), sample.ddq) and np.array_equal(traj.torque(t), sample.tau)
    # The path is the straight swing -1 → 1 rad, from rest to rest.
    assert traj(0.0)[0] == pytest.approx(-1.0) and traj(traj.duration)[0] == pytest.approx(1.0)
    assert traj(0.0, 1)[0] == pytest.approx(0.0, abs=1e-12)
    assert traj(traj.duration, 1)[0] == pytest.approx(0.0, abs=1e-12)
    # q̇ is the time derivative of q (central differences inside the motion).
    h = 1e-6
    mid = traj.duration / 3
    assert traj(mid, 1)[0] == pytest.approx((traj(mid + h)[0] - traj(mid - h)[0]) / (2 * h), rel=1e-5)
    assert np.max(np.abs(traj.torque(t))) <= 8.0 * (1 + 1e-3)
    with pytest.raises(ValueError, match="order"):
        traj(0.1, 3)


def test_trajectory_csv_is_the_solve_out_csv(pendulum_toppra, tmp_path, capsys):
    api_file, cli_file = tmp_path / "api.csv", tmp_path / "cli.csv"
    rows = pendulum_toppra.trajectory.to_csv(api_file, dt=0.005)
    code, stdout, _ = run(capsys, "solve", str(toppbench.example_problem("pendulum")), "--method", "toppra",
                          "--grid", "200", "--out", str(cli_file), "--dt", "0.005")
    assert code == 0 and json.loads(stdout)["trajectory_rows"] == rows
    assert api_file.read_text() == cli_file.read_text()


def test_load_problem_from_a_mapping_and_its_errors():
    problem = toppbench.load_problem({"robot": {"name": "pendulum"}, "path": {"waypoints": [[-1.0], [1.0]]}},
                                     name="swing")
    assert problem.name == "swing" and problem.dof == 1
    with pytest.raises(toppbench.ProblemError, match=r"robot\.name: unknown robot 'nope' \(valid names: "):
        toppbench.load_problem({"robot": {"name": "nope"}, "path": {"waypoints": [[0.0], [1.0]]}})


def test_solve_rejects_unknown_methods_and_bad_grids(pendulum):
    with pytest.raises(ValueError, match=r"method: unknown method 'magic' \(valid methods: casadi, "):
        toppbench.solve(pendulum, "magic")
    with pytest.raises(ValueError, match="grid: expected an integer from 2 to 20000"):
        toppbench.solve(pendulum, "toppra", grid=1)
    assert toppbench.solve(pendulum, "switching", grid=1).grid is None  # integration methods take none


def test_a_crashing_method_is_an_error_result(pendulum):
    import toy_methods  # noqa: F401  (registers test-raise)

    result = toppbench.solve(pendulum, "test-raise")
    assert result.status is toppbench.Status.ERROR and not result.verified and result.trajectory is None
    assert "RuntimeError: planted failure" in result.solution.message
    # Where it was raised, without an absolute path (rows are committed): the test module's own name.
    assert re.search(r"\(toy_methods\.py:\d+\)$", result.solution.message), result.solution.message


def _write_plugin(tmp_path):
    file = tmp_path / "my_methods.py"
    file.write_text(doc_block("plugin", "api.md"))
    return file


def test_docs_plugin_from_a_file_with_solve(tmp_path, capsys, pendulum):
    file = _write_plugin(tmp_path)
    code, stdout, _ = run(capsys, "solve", str(toppbench.example_problem("pendulum")), "--method", "toppra-slowed",
                          "--grid", "200", "--plugin", str(file))
    record = json.loads(stdout)
    assert code == 0 and record["verified"] and record["status"] == "ok"
    toppra = toppbench.solve(pendulum, "toppra", grid=200)
    assert record["duration"] == pytest.approx(toppra.duration / 0.9, rel=1e-9)


def test_docs_plugin_as_a_module_name_and_in_the_runner(tmp_path, monkeypatch):
    file = _write_plugin(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "my_methods", raising=False)  # an earlier test imported its own copy
    module = import_plugin("my_methods")
    assert "toppra-slowed" in toppbench.method_names() and module.__file__ == str(file)
    assert import_plugin(str(file)) is module  # the same file by path is not imported twice


def test_run_plugin_by_relative_file_path(tmp_path, monkeypatch, capsys):
    _write_plugin(tmp_path)
    suite = write_suite(tmp_path, ['name = "toppra-slowed"\ngrids = [50]'], problems=1)
    monkeypatch.chdir(tmp_path)
    code, stdout, _ = run(capsys, "run", "--suite", str(suite), "--plugin", "my_methods.py", "--results", "results",
                          "--jobs", "1", "--no-references")
    assert code == 0 and stdout.startswith("results: ")
    rows = pd.read_csv(tmp_path / "results" / "mini" / "results.csv")
    assert list(rows["method"]) == ["toppra-slowed"] and bool(rows["verified"].iloc[0])


def test_a_missing_plugin_is_one_line_exit_2(tmp_path, capsys):
    for spec in ("no_such_module_xyz", str(tmp_path / "missing.py")):
        code, stdout, stderr = run(capsys, "solve", str(toppbench.example_problem("pendulum")), "--method", "toppra",
                                   "--plugin", spec)
        assert code == 2 and stdout == "" and len(stderr.strip().splitlines()) == 1
        assert stderr.startswith(f"toppbench: error: --plugin: cannot import {spec!r}")
    broken = tmp_path / "broken.py"
    broken.write_text("raise RuntimeError('broken plugin')\n")
    code, _, stderr = run(capsys, "solve", str(toppbench.example_problem("pendulum")), "--method", "toppra",
                          "--plugin", str(broken))
    assert code == 2 and "RuntimeError: broken plugin" in stderr and len(stderr.strip().splitlines()) == 1


def test_solve_json_has_every_violation_and_the_default_grid(capsys):
    code, stdout, _ = run(capsys, "solve", str(toppbench.example_problem("pendulum")), "--method", "toppra")
    record = json.loads(stdout)
    assert code == 0 and record["grid"] == toppbench.DEFAULT_GRID == 1000
    for key in ("max_torque_violation", "max_velocity_violation", "max_acceleration_violation"):
        assert record[key] is not None and 0.0 <= record[key] <= 1e-3


FAST_METHOD = """
from toppbench import PhaseProfile, Solution, Status, register


@register("test-too-fast")
class TooFast:
    name = "test-too-fast"
    uses_grid = False

    def solve(self, problem, options):
        return Solution(Status.OK, profile=PhaseProfile([0.0, 0.5, 1.0], [0.0, 10.0, 0.0]))
"""


def test_solve_json_reports_the_velocity_and_acceleration_violations(tmp_path, capsys):
    plugin = tmp_path / "too_fast.py"
    plugin.write_text(FAST_METHOD)
    problem = tmp_path / "limited.toml"
    problem.write_text('[robot]\nname = "pendulum"\nvelocity_limit = [3.0]\nacceleration_limit = [5.0]\n'
                       '[path]\nwaypoints = [[-1.0], [1.0]]\n')
    code, stdout, _ = run(capsys, "solve", str(problem), "--method", "test-too-fast", "--plugin", str(plugin))
    record = json.loads(stdout)
    assert code == 1 and record["status"] == "ok" and not record["verified"]
    # q = -1 + 2 s: the peak ṡ = 10 gives |q̇| = 20 (limit 3), s̈ = ±100 gives |q̈| = 200 (limit 5).
    assert record["max_velocity_violation"] == pytest.approx((20.0 - 3.0) / 3.0, rel=1e-3)
    assert record["max_acceleration_violation"] == pytest.approx((200.0 - 5.0) / 5.0, rel=1e-9)
    assert "velocity violation" in record["verifier"] and "acceleration violation" in record["verifier"]


def test_docs_solve_fields_are_the_records_keys(pendulum_toppra):
    text = doc_text("cli.md")
    match = re.search(r"`solve` prints one JSON object — `([^`]*)` —", text)
    assert match, "docs/cli.md: the solve JSON field list"
    fields = [name.strip() for name in match.group(1).replace("\n", " ").split(",")]
    assert fields == list(pendulum_toppra.record())


def test_docs_result_schema_is_the_csv_schema():
    text = doc_text("benchmark.md")
    match = re.search(r"Result rows have a fixed schema: `([^`]*)`", text)
    assert match, "docs/benchmark.md: the result schema"
    assert [name.strip() for name in match.group(1).replace("\n", " ").split(",")] == list(COLUMNS)


def test_unapplied_model_velocity_limits_get_one_note(pendulum, pendulum_toppra, tmp_path, capsys):
    # The pendulum model declares 10 rad/s; its time-optimal swing reaches about 14.8 rad/s.
    note = velocity_limit_note(pendulum_toppra)
    assert note and "joint hinge" in note and 'velocity_limit = "urdf"' in note
    code, _, stderr = run(capsys, "solve", str(toppbench.example_problem("pendulum")), "--method", "toppra",
                          "--grid", "200")
    assert code == 0 and stderr.strip().splitlines() == [f"toppbench: {note}"]
    code, _, stderr = run(capsys, "check", str(toppbench.example_problem("pendulum")))
    assert code == 0 and len(stderr.strip().splitlines()) == 1 and "declares joint velocity limits [10]" in stderr
    # Applied, the limits bind and there is nothing to note.
    applied = tmp_path / "applied.toml"
    applied.write_text('[robot]\nname = "pendulum"\nvelocity_limit = "urdf"\n[path]\nwaypoints = [[-1.0], [1.0]]\n')
    result = toppbench.solve(toppbench.load_problem(applied), "toppra", grid=200)
    assert result.verified and velocity_limit_note(result) is None and declared_velocity_note(result.problem) is None
    code, _, stderr = run(capsys, "check", str(applied))
    assert code == 0 and stderr == ""


def test_a_slow_answer_within_the_model_limits_gets_no_note(pendulum):
    slow = toppbench.load_problem({"robot": {"name": "pendulum"}, "path": {"waypoints": [[-0.1], [0.1]]}})
    result = toppbench.solve(slow, "toppra", grid=200)
    assert result.verified and np.max(np.abs(result.trajectory.eval(np.linspace(0, result.duration, 200)).dq)) < 10.0
    assert velocity_limit_note(result) is None


TWO_SOLVES = """
import json, toppbench
problem = toppbench.load_problem(toppbench.example_problem("pendulum"))
for _ in range(2):
    print(json.dumps(toppbench.solve(problem, "switching-robust").record()))
"""


def test_one_time_jit_work_is_reported_apart_and_only_once_per_process():
    # A fresh process: its first solve compiles or loads the engine's kernels, and that work is
    # in compile_s, not in setup_s/solve_s; the same solve again in the process has none.
    import subprocess

    done = subprocess.run([sys.executable, "-c", TWO_SOLVES], capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    first, second = (json.loads(line) for line in done.stdout.splitlines())
    assert first["compile_s"] > 0.0 and second["compile_s"] == 0.0
    assert first["verified"] and first["duration"] == second["duration"]  # bitwise: the repeat is the same solve


def test_cli_solve_reports_compile_s(capsys):
    code, stdout, _ = run(capsys, "solve", str(toppbench.example_problem("pendulum")), "--method", "toppra",
                          "--grid", "50")
    record = json.loads(stdout)
    assert code == 0 and record["compile_s"] == 0.0  # toppra compiles nothing
