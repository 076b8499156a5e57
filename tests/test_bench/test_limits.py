"""Every size a user controls is bounded: a one-line error naming it, or a bounded algorithm."""

import json
from pathlib import Path

import pytest

from suite_files import PENDULUM
from toppbench.cli import main
from toppbench.methods.base import MAX_GRID, MethodOptions
from toppbench.trajectory import MAX_ROWS

PROBLEMS = Path(__file__).resolve().parents[2] / "bench" / "problems"


def test_the_grid_is_bounded_in_options_cli_and_suites(tmp_path, capsys):
    assert MethodOptions(grid=MAX_GRID).grid == MAX_GRID
    with pytest.raises(ValueError, match=f"grid: expected an integer from 2 to {MAX_GRID}, got 10000000"):
        MethodOptions(grid=10_000_000)
    assert main(["solve", str(PROBLEMS / "pendulum.toml"), "--method", "toppra", "--grid", "10000000"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--grid" in err[0] and f"from 2 to {MAX_GRID}" in err[0]
    suite = tmp_path / "big.toml"
    suite.write_text('[[problems]]\nname = "a"\n' + PENDULUM
                     + '[[methods]]\nname = "toppra"\ngrids = [100, 10000000]\n')
    assert main(["run", "--suite", str(suite), "--results", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"methods[0].grids: expected an integer <= {MAX_GRID}" in err[0]
    assert not (tmp_path / "r").exists() or not any((tmp_path / "r").rglob("*.csv"))


def test_a_tiny_dt_is_refused_naming_dt_and_the_result_is_kept(tmp_path, capsys):
    out = tmp_path / "traj.csv"
    code = main(["solve", str(PROBLEMS / "pendulum.toml"), "--method", "toppra", "--out", str(out), "--dt", "1e-9"])
    captured = capsys.readouterr()
    assert code == 2 and not out.exists()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("toppbench: error: --dt: 1e-09 s gives")
    assert f"at most {MAX_ROWS}" in err[0]
    record = json.loads(captured.out)
    assert record["verified"] is True and "trajectory_rows" not in record


def test_a_very_slow_motion_is_verified_on_capped_samples(tmp_path, capsys):
    """torque_limit = 1e-10 N: a 283 000 s motion. It used to need 283 million samples (15.7 GB)."""
    file = tmp_path / "weak.toml"
    file.write_text('[robot]\nname = "point_mass"\ntorque_limit = [1e-10]\n[path]\nwaypoints = [[-0.5], [0.5]]\n')
    assert main(["solve", str(file), "--method", "toppra", "--grid", "20"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["duration"] > 2e5 and record["verified"] is True
    assert record["verifier_samples_capped"] is True and record["verifier_samples"] == 1_000_000 + 21
