"""The ``toppbench`` command line."""

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from toppbench.cli import main

PROBLEMS = Path(__file__).resolve().parents[2] / "bench" / "problems"


def run(capsys, *argv):
    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_solve_prints_one_json_record_and_writes_the_trajectory(tmp_path, capsys):
    out = tmp_path / "traj.csv"
    code, stdout, _ = run(capsys, "solve", str(PROBLEMS / "pendulum.toml"), "--method", "switching",
                          "--out", str(out), "--dt", "0.002")
    assert code == 0
    record = json.loads(stdout)
    assert set(record) >= {"problem", "method", "grid", "status", "duration", "max_torque_violation",
                           "boundary_error", "setup_s", "solve_s", "message"}
    assert record["status"] == "ok" and record["verified"] is True and record["grid"] is None
    assert record["max_torque_violation"] <= 1e-6
    frame = pd.read_csv(out)
    assert list(frame.columns) == ["t", "s", "sd", "sdd", "q_hinge", "dq_hinge", "ddq_hinge", "tau_hinge"]
    assert frame["t"].iloc[0] == 0.0 and frame["t"].iloc[-1] == pytest.approx(record["duration"], rel=1e-9)
    assert np.diff(frame["t"]).max() <= 0.002 + 1e-12
    assert frame["s"].iloc[-1] == pytest.approx(1.0) and frame["sd"].iloc[-1] == pytest.approx(0.0, abs=1e-9)
    assert np.abs(frame["tau_hinge"]).max() <= 8.0 * (1 + 1e-6)


def test_solve_a_user_urdf(tmp_path, capsys):
    for name in ("two_link.urdf", "two_link.toml"):
        shutil.copy(PROBLEMS / name, tmp_path / name)
    out = tmp_path / "arm.csv"
    code, stdout, _ = run(capsys, "solve", str(tmp_path / "two_link.toml"), "--method", "switching", "--out", str(out))
    record = json.loads(stdout)
    assert code == 0 and record["verified"], record
    columns = pd.read_csv(out, nrows=1).columns
    assert [c for c in columns if c.startswith("tau_")] == ["tau_shoulder", "tau_elbow"]


def test_a_method_failure_exits_1_with_the_reason(capsys):
    code, stdout, _ = run(capsys, "solve", str(PROBLEMS / "planar_2r_mvc.toml"), "--method", "switching")
    record = json.loads(stdout)
    assert code == 1 and record["status"] == "failed" and not record["verified"]
    assert "maximum-velocity curve at s=0.42" in record["message"]
    assert record["duration"] is None


def test_unknown_method_is_one_line_with_the_choices(capsys):
    code, stdout, stderr = run(capsys, "solve", str(PROBLEMS / "pendulum.toml"), "--method", "magic")
    assert code == 2 and stdout == ""
    lines = stderr.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("toppbench: error: --method: unknown method 'magic' (valid methods: casadi, ")
    for name in ("switching", "switching-robust", "toppra", "toppra-viscous"):
        assert name in lines[0]


def test_bad_option_values_exit_2(capsys):
    for argv in (["--grid", "1"], ["--dt", "0"], ["--dt", "abc"]):
        code, _, stderr = run(capsys, "solve", str(PROBLEMS / "pendulum.toml"), "--method", "switching", *argv)
        assert code == 2 and len(stderr.strip().splitlines()) == 1


def test_check_reports_feasibility_with_where(tmp_path, capsys):
    code, stdout, _ = run(capsys, "check", str(PROBLEMS / "pendulum.toml"))
    assert code == 0 and json.loads(stdout)["feasible"] is True
    # Gravity above the limit at horizontal (2.45 against 2.0) is balanced by s̈: still feasible.
    weak = tmp_path / "weak.toml"
    weak.write_text('[robot]\nname = "pendulum"\ntorque_limit = [2.0]\n[path]\nwaypoints = [[0.0], [2.0]]\n')
    code, stdout, _ = run(capsys, "check", str(weak))
    assert code == 0 and json.loads(stdout)["feasible"] is True
    turn = tmp_path / "turn.toml"
    turn.write_text('[robot]\nname = "pendulum"\ntorque_limit = [2.0]\n'
                    '[path]\nwaypoints = [[2.5], [1.5707963267948966], [2.5]]\n')
    code, stdout, _ = run(capsys, "check", str(turn))
    record = json.loads(stdout)
    assert code == 1 and record["feasible"] is False and record["obstruction"] == "path"
    assert record["s"] == pytest.approx(0.5) and record["limits"] == ["hinge"]
    # Coulomb friction counts: 9 against a limit of 8 at the bottom, where gravity is 0.
    sticky = tmp_path / "sticky.toml"
    sticky.write_text('[robot]\nname = "pendulum"\ncoulomb_friction = 9.0\n[path]\nwaypoints = [[0.0], [1.0]]\n')
    code, stdout, _ = run(capsys, "check", str(sticky))
    assert code == 1 and json.loads(stdout)["obstruction"] == "start"


def test_list_robots_and_methods(capsys):
    code, stdout, _ = run(capsys, "list", "robots")
    assert code == 0
    rows = {line.split()[0]: line.split()[1] for line in stdout.strip().splitlines()[1:]}
    assert rows["panda"] == "7" and rows["ur5"] == "6" and rows["point_mass"] == "1"
    assert "[150, 150, 150, 28, 28, 28]" in stdout
    code, stdout, _ = run(capsys, "list", "methods")
    assert code == 0 and "switching" in stdout


DISAGREEING_METHODS = '''
from dataclasses import replace

import numpy as np

from toppbench.methods.base import get_method, register
from toppbench.methods.solution import PhaseProfile, Solution, Status


@register("test-modest")
class Modest:
    """switching's answer, called failed."""

    name, uses_grid = "test-modest", False

    def solve(self, problem, options):
        return replace(get_method("switching").solve(problem, options), status=Status.FAILED, message="not sure")


@register("test-boastful")
class Boastful:
    """switching's answer twice as fast, called ok."""

    name, uses_grid = "test-boastful", False

    def solve(self, problem, options):
        profile = get_method("switching").solve(problem, options).profile
        law = profile.time_law()
        return Solution(Status.OK, profile=PhaseProfile(law.s, 2.0 * law.path_velocity))
'''


@pytest.mark.parametrize("method, code, agree_text", [("test-modest", 0, "says failed but the verifier accepts"),
                                                      ("test-boastful", 1, "says ok but the verifier rejects")])
def test_a_status_the_verifier_contradicts_is_said_plainly(tmp_path, capsys, method, code, agree_text):
    plugin = tmp_path / "disagreeing.py"
    plugin.write_text(DISAGREEING_METHODS)
    exit_code, stdout, stderr = run(capsys, "solve", str(PROBLEMS / "pendulum.toml"), "--method", method,
                                    "--plugin", str(plugin))
    record = json.loads(stdout)
    assert exit_code == code and record["verified"] is (code == 0)  # the verifier's verdict decides
    assert record["verdicts_agree"] is False
    notes = [line for line in stderr.splitlines() if agree_text in line]
    assert len(notes) == 1 and method in notes[0]


def test_agreeing_verdicts_print_no_note(capsys):
    code, stdout, stderr = run(capsys, "solve", str(PROBLEMS / "planar_2r_mvc.toml"), "--method", "switching")
    assert code == 1 and json.loads(stdout)["verdicts_agree"] is True  # failed, and not verified
    assert "verifier" not in stderr


HEAVY_MODULES = ("pandas", "matplotlib", "casadi", "pinocchio", "numba", "toppra", "scipy")


def test_help_imports_no_heavy_library():
    import subprocess
    import sys

    check = ("import sys\nfrom toppbench.cli import main\ncode = main(['--help'])\n"
             f"print(sorted(m for m in {HEAVY_MODULES!r} if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", check], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "usage: toppbench" in done.stdout and done.stdout.strip().splitlines()[-1] == "[]"


def test_list_robots_prints_aligned_columns(capsys):
    code, stdout, _ = run(capsys, "list", "robots")
    lines = stdout.rstrip("\n").splitlines()
    header = ["name", "dof", "continuous", "torque_limit", "velocity_limit", "source", "description"]
    assert code == 0 and lines[0].split() == header
    # Every column starts where its header does.
    starts = {word: lines[0].index(word) for word in header[1:]}
    for line in lines[1:]:
        for word in ("torque_limit", "velocity_limit"):
            assert line[starts[word] - 2:starts[word]] == "  " and line[starts[word]] == "["
        for word in ("source", "description"):
            assert line[starts[word] - 2:starts[word]] == "  " and line[starts[word]] != " "
        assert line[starts["dof"] - 1] == " " and line[starts["dof"] + 2] != " "  # dof right-aligned under its header
