"""What the CLI prints: JSON as UTF-8 text, and a word on stderr when `solve --out` has nothing to write."""

import io
import json

import pytest

from toppbench.cli import main, print_json

# Infeasible at the start: gravity at -1 rad needs more than the 1 N·m this limit allows to leave rest.
INFEASIBLE = '[robot]\nname = "pendulum"\ntorque_limit = [1.0]\n[path]\nwaypoints = [[-1.0], [-1.5]]\n'


def run(capsys, *argv):
    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.fixture
def infeasible(tmp_path):
    file = tmp_path / "infeasible.toml"
    file.write_text(INFEASIBLE)
    return file


def test_check_prints_non_ascii_as_it_is(infeasible, capsys):
    code, stdout, _ = run(capsys, "check", str(infeasible))
    record = json.loads(stdout)
    assert code == 1 and record["feasible"] is False and "s̈" in record["message"]
    assert "s̈" in stdout and "\\u" not in stdout


def test_solve_prints_non_ascii_as_it_is(infeasible, capsys):
    code, stdout, _ = run(capsys, "solve", str(infeasible), "--method", "switching-robust")
    record = json.loads(stdout)
    assert code == 1 and record["status"] == "infeasible" and "s̈" in record["message"]
    assert "s̈" in stdout and "\\u" not in stdout


def test_a_stdout_that_cannot_show_it_gets_valid_escaped_json(monkeypatch):
    ascii_out = io.TextIOWrapper(io.BytesIO(), encoding="ascii")
    monkeypatch.setattr("sys.stdout", ascii_out)
    print_json({"message": "s̈ <= 0"})
    ascii_out.flush()
    text = ascii_out.buffer.getvalue().decode("ascii")
    assert json.loads(text) == {"message": "s̈ <= 0"} and "\\u0308" in text


def test_solve_out_for_a_method_without_an_answer_says_so(infeasible, tmp_path, capsys):
    out = tmp_path / "traj.csv"
    code, stdout, stderr = run(capsys, "solve", str(infeasible), "--method", "switching-robust", "--out", str(out))
    assert code == 1 and json.loads(stdout)["status"] == "infeasible"  # not accepted: exit code 1, as documented
    assert not out.exists()
    said = [line for line in stderr.splitlines() if "--out" in line]
    assert said == [f"toppbench: --out: {out} not written: switching-robust says infeasible and gave no profile"]
