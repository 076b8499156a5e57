"""Sweep suites: every option is written, validated and reproducible; sweeps get confirmed references."""

import math
import sys

import numpy as np
import pytest

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

from toppbench.cli import main
from toppbench.problem_file import ProblemError
from toppbench.reference import ReferenceTable
from toppbench.report import with_references, write_report
from toppbench.results import load_rows
from toppbench.runner import run_suite
from toppbench.suite import load_suite
from toppbench.sweep import (
    MAX_PATHS,
    MAX_WAYPOINTS,
    PathKind,
    SweepOptions,
    VelocityLimit,
    path_waypoints,
    reference_acceleration,
    sweep_suite,
)


def _problems(text):
    return tomllib.loads(text)["problems"]


def test_a_tiny_sweep_has_confirmed_references_gaps_and_feasible_gaps(tmp_path):
    name, text, skipped = sweep_suite(SweepOptions(("planar_2r",), 1, seed=0))
    file = tmp_path / f"{name}.toml"
    file.write_text(text)
    suite = load_suite(str(file))
    run_suite(suite, tmp_path / "results", jobs=1, only_method="toppra", progress=False)
    directory = tmp_path / "results" / suite.name
    references = ReferenceTable(directory / "reference.csv")
    problem = suite.problems[0].name
    assert references.duration(problem) is not None, references.rows[problem]
    rows = with_references(load_rows(directory / "results.csv"), references)
    assert sorted(rows["grid"]) == ["100", "1000"]
    assert all(math.isfinite(g) for g in rows["gap"])
    assert all(math.isfinite(g) and g >= -1e-3 for g in rows["feasible_gap"])
    report = write_report(suite, tmp_path / "results").read_text()
    assert "1 of 1 problems have a confirmed reference" in report
    assert "## Which method when" in report.split("## Methods")[0]


def test_the_header_gives_the_command_that_writes_the_same_file_again(tmp_path, capsys):
    options = SweepOptions(("planar_2r", "ur5"), 2, seed=3, drives=True, velocity_limit=VelocityLimit.URDF,
                           acceleration_fraction=0.7, path_kind=PathKind.REPEAT)
    name, text, _ = sweep_suite(options)
    assert name == "sweep-planar_2r-ur5-2-drives-urdf_velocity-acceleration0.7-repeat"
    first = text.splitlines()[0]
    assert first == ("# Written by `toppbench sweep --robots planar_2r,ur5 --paths 2 --seed 3 --drives "
                     "--velocity-limit urdf --acceleration-limit 0.7 --path repeat`.")
    command = first.split("`")[1].split()[2:]
    out = tmp_path / "again.toml"
    assert main([*("sweep", *command), "--out", str(out)]) == 0
    assert out.read_text() == text  # deterministic: the same seeds give the same file
    suite = load_suite(str(out))
    assert suite.name == name
    assert [p.name for p in suite.problems] == [f"{robot}-s{k}-drives-urdf_velocity-acceleration0.7-repeat"
                                                for k in (3, 4) for robot in ("planar_2r", "ur5")]  # interleaved


def test_limits_in_the_robot_tables():
    options = SweepOptions(("ur5",), 1, drives=True, velocity_limit=VelocityLimit.URDF, acceleration_fraction=0.5)
    robot = _problems(sweep_suite(options)[1])[0]["robot"]
    assert robot["velocity_limit"] == "urdf"
    assert robot["armature"] == 0.05 and robot["viscous_friction"] == 0.5
    np.testing.assert_allclose(robot["acceleration_limit"], 0.5 * reference_acceleration("ur5"), rtol=1e-3)
    rigid = _problems(sweep_suite(SweepOptions(("ur5",), 1))[1])[0]["robot"]
    assert rigid == {"name": "ur5"}


def test_a_repeated_waypoint_is_listed_twice_in_a_row_inside_the_path():
    lower, upper = -np.ones(3), np.ones(3)
    for seed in range(20):
        waypoints = path_waypoints(lower, upper, seed, PathKind.REPEAT)
        assert waypoints.shape == (6, 3)
        same = [k for k in range(5) if np.array_equal(waypoints[k], waypoints[k + 1])]
        assert len(same) == 1 and 1 <= same[0] <= 3  # never the first or the last waypoint
    listed = _problems(sweep_suite(SweepOptions(("ur5",), 2, path_kind=PathKind.REPEAT))[1])
    for problem in listed:
        rows = problem["path"]["waypoints"]
        assert len(rows) == 6 and any(rows[k] == rows[k + 1] for k in range(5))


@pytest.mark.parametrize("kind", [PathKind.OUT_AND_BACK, PathKind.OUT_AND_BACK_MOVING])
def test_out_and_back_moves_one_joint_out_and_back(kind):
    for problem in _problems(sweep_suite(SweepOptions(("ur5",), 3, path_kind=kind))[1]):
        waypoints = np.array(problem["path"]["waypoints"])
        assert waypoints.shape == (3, 6)
        returns = np.flatnonzero(waypoints[0] == waypoints[2])
        if kind is PathKind.OUT_AND_BACK:  # the others stay: the path stops at its middle
            assert np.all(waypoints == waypoints[0], axis=0).sum() == 5
            moving = np.flatnonzero(np.any(waypoints != waypoints[0], axis=0))
            assert moving.size == 1 and moving[0] in returns
        else:
            assert returns.size == 1 and waypoints[1, returns[0]] != waypoints[0, returns[0]]


@pytest.mark.parametrize("arguments, message", [
    (["--paths", str(MAX_PATHS + 1)], f"argument --paths: expected an integer from 1 to {MAX_PATHS}"),
    (["--paths", "0"], "argument --paths: expected an integer from 1 to"),
    (["--path", "loop"], "argument --path: invalid choice: 'loop' (choose from 'random', 'repeat', 'out-and-back'"),
    (["--velocity-limit", "datasheet"],
     "argument --velocity-limit: invalid choice: 'datasheet' (choose from 'none', 'urdf')"),
    (["--acceleration-limit", "1.5"], "argument --acceleration-limit: expected a fraction in (0, 1], got '1.5'"),
    (["--acceleration-limit", "nan"], "argument --acceleration-limit: expected a fraction in (0, 1]"),
    (["--robots", "ur5,ur5"], "--robots: a robot is listed twice"),
    (["--waypoints", str(MAX_WAYPOINTS + 1)], f"argument --waypoints: expected an integer from 2 to {MAX_WAYPOINTS}"),
    (["--waypoints", "1"], "argument --waypoints: expected an integer from 2 to"),
    (["--waypoints", "2", "--path", "repeat"], "--waypoints: expected 3 to"),
    (["--waypoints", "7", "--path", "out-and-back"], "--waypoints: out-and-back paths have 3 waypoints"),
    (["--robots", "ur6"], "--robots: unknown robot 'ur6' (valid names: "),
])
def test_bad_options_are_one_line_naming_the_option_exit_2(tmp_path, capsys, arguments, message):
    base = {"--robots": "ur5", "--paths": "1"}
    for key, value in zip(arguments[::2], arguments[1::2]):
        base[key] = value
    argv = ["sweep", *[item for pair in base.items() for item in pair], "--out", str(tmp_path / "s.toml")]
    assert main(argv) == 2
    error = capsys.readouterr().err
    assert message in error and error.count("\n") == 1, error
    assert not (tmp_path / "s.toml").exists()


def test_options_are_checked_in_the_library_too():
    with pytest.raises(ProblemError, match="--acceleration-limit"):
        SweepOptions(("ur5",), 1, acceleration_fraction=0.0)
    with pytest.raises(ProblemError, match="--paths"):
        SweepOptions(("ur5",), MAX_PATHS + 1)


def test_the_reference_acceleration_is_the_torque_limit_over_the_joint_inertia_at_the_centre():
    import pinocchio as pin

    from toppbench.robots.catalog import load_model

    model = load_model("ur5")
    centre = (model.lowerPositionLimit + model.upperPositionLimit) / 2.0
    mass = pin.crba(model, model.createData(), centre)
    np.testing.assert_allclose(reference_acceleration("ur5"), model.effortLimit / np.diag(mass), rtol=1e-12)


def test_a_robot_whose_paths_keep_failing_is_an_error_not_an_endless_loop(monkeypatch):
    import toppbench.sweep as sweep

    real = sweep.problem_from_mapping

    def no_path_fits(spec, *args, **kwargs):
        if "name" in spec:  # the per-path check; the robot check has no name
            raise ProblemError("path.waypoints: the spline through them leaves the joint limits")
        return real(spec, *args, **kwargs)

    monkeypatch.setattr(sweep, "problem_from_mapping", no_path_fits)
    with pytest.raises(ProblemError, match=r"--path: only 0 of 2 out-and-back paths of ur5 are valid after 41 seeds"):
        sweep_suite(SweepOptions(("ur5",), 2, path_kind=PathKind.OUT_AND_BACK))


def test_waypoints_option_draws_that_many_and_names_and_rewrites_the_sweep(tmp_path):
    options = SweepOptions(("ur5",), 2, seed=200, waypoints=20)
    name, text, _ = sweep_suite(options)
    assert name == "sweep-ur5-2-20waypoints"
    first = text.splitlines()[0]
    assert first == "# Written by `toppbench sweep --robots ur5 --paths 2 --seed 200 --waypoints 20`."
    problems = _problems(text)
    assert [p["path"]["random"]["waypoints"] for p in problems] == [20, 20]
    assert all(p["name"].endswith("-20waypoints") for p in problems)
    out = tmp_path / "again.toml"
    assert main(["sweep", *first.split("`")[1].split()[2:], "--out", str(out)]) == 0
    assert out.read_text() == text
    assert load_suite(str(out)).problems[0].spec["path"]["random"]["waypoints"] == 20
    repeat = _problems(sweep_suite(SweepOptions(("ur5",), 1, waypoints=8, path_kind=PathKind.REPEAT))[1])
    assert len(repeat[0]["path"]["waypoints"]) == 9
    default = SweepOptions(("ur5",), 1)  # the default writes the same file as before the option
    assert "waypoints" not in default.tag and "--waypoints" not in default.command
