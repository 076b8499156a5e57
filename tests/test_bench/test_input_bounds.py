"""Issue 24, items 10, 11 and 12: model input, method options and API arguments that were
silently wrong or ended in a traceback get one line naming the field and what is valid."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from toppbench import load_problem, solve
from toppbench.cli import main
from toppbench.methods.base import OptionError, checked_options, get_method, method_names, option_schema
from toppbench.methods.solution import Status
from toppbench.problem_file import ProblemError
from toppbench.suite import load_suite

PROBLEMS = Path(__file__).resolve().parents[2] / "bench" / "problems"
TWO_LINK = (PROBLEMS / "two_link.urdf").read_text()
POINT_MASS = {"robot": {"name": "point_mass"}, "path": {"waypoints": [[-0.5], [0.5]]}}


def one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


# --- item 10: model input ----------------------------------------------------------------------

@pytest.mark.parametrize("old, new, expected", [
    ('mass value="1.5"', 'mass value="heavy"',
     "link 'upper_arm' <inertial/mass value>: expected a finite number, got 'heavy'"),
    ('ixx="0.02"', 'ixx="nan"', "link 'upper_arm' <inertial/inertia ixx>: expected a finite number, got 'nan'"),
    ('mass value="0.8"', 'mass value="1e12"',
     "link 'forearm' <inertial/mass value>: expected a mass from 0 to 1e+06 kg"),
    ('mass value="0.8"', 'mass value="-0.8"',
     "link 'forearm' <inertial/mass value>: expected a mass from 0 to 1e+06 kg"),
    ('izz="0.001"', 'izz="-1"', "link 'upper_arm' <inertial/inertia izz>: expected a principal moment >= 0"),
    ('origin xyz="0 0 -0.4"', 'origin xyz="0 0"', "joint 'elbow' <origin xyz>: expected 3 finite numbers, got '0 0'"),
    ('effort="8.0"', 'effort="lots"', "joint 'elbow' <limit effort>: expected a finite number, got 'lots'"),
])
def test_a_urdf_number_that_is_not_one_is_refused_by_check(tmp_path, capsys, old, new, expected):
    assert old in TWO_LINK
    (tmp_path / "arm.urdf").write_text(TWO_LINK.replace(old, new))
    (tmp_path / "arm.toml").write_text('robot = { urdf = "arm.urdf" }\n'
                                       'path = { waypoints = [[0.0, 0.0], [1.0, 1.0]] }\n')
    assert main(["check", str(tmp_path / "arm.toml")]) == 2
    line = one_error_line(capsys)
    assert "robot.urdf: " in line and expected in line, line


def test_the_shipped_urdf_still_loads(tmp_path):
    (tmp_path / "arm.urdf").write_text(TWO_LINK)
    problem = load_problem({"robot": {"urdf": "arm.urdf"}, "path": {"waypoints": [[0.0, 0.0], [1.0, 1.0]]}},
                           base_dir=tmp_path)
    assert problem.dof == 2


@pytest.mark.parametrize("robot, expected", [
    ({"gear_ratio": 1e200, "rotor_inertia": 1e-4}, "robot.gear_ratio[0]: expected a value <= 10000, got 1e+200"),
    ({"gear_ratio": 1e4, "rotor_inertia": 1e3},
     "robot.gear_ratio[0]: the armature gear_ratio² × rotor_inertia = 1e+11"),
    ({"armature": 1e300}, "robot.armature[0]: expected a value <= 1e+06"),
    ({"velocity_limit": 1e-300}, "robot.velocity_limit[0]: expected a value >= 0.001, got 1e-300"),
    ({"velocity_limit": 1e300}, "robot.velocity_limit[0]: expected a value <= 1e+06"),
    ({"acceleration_limit": 1e-300}, "robot.acceleration_limit[0]: expected a value >= 0.001"),
    ({"torque_limit": 1e300}, "robot.torque_limit[0]: expected a value <= 1e+09"),
    ({"viscous_friction": 1e300}, "robot.viscous_friction[0]: expected a value <= 1e+09"),
])
def test_drive_and_limit_figures_are_bounded(robot, expected):
    with pytest.raises(ProblemError) as error:
        load_problem({"robot": {"name": "planar_2r", **robot}, "path": {"waypoints": [[0.0, 0.0], [0.5, 0.5]]}})
    assert str(error.value).startswith(expected), error.value


def test_an_ill_conditioned_mass_matrix_gets_advice_that_fits(tmp_path):
    # One link a million times heavier than the bounds' worst case of the other: no link is
    # massless, so the advice is about the spread, not "give its links mass".
    heavy = TWO_LINK.replace('mass value="1.5"', 'mass value="1e6"').replace(
        'ixx="0.02" ixy="0" ixz="0" iyy="0.02"', 'ixx="1e6" ixy="0" ixz="0" iyy="1e6"').replace(
        'mass value="0.8"', 'mass value="1e-7"').replace(
        'ixx="0.006" ixy="0" ixz="0" iyy="0.006"', 'ixx="1e-9" ixy="0" ixz="0" iyy="1e-9"')
    (tmp_path / "arm.urdf").write_text(heavy)
    with pytest.raises(ProblemError) as error:
        load_problem({"robot": {"urdf": "arm.urdf"}, "path": {"waypoints": [[0.0, 0.0], [1.0, 1.0]]}},
                     base_dir=tmp_path)
    message = str(error.value)
    assert "ill-conditioned" in message and "give its links mass" not in message, message


def test_a_flat_waypoint_list_on_two_joints_is_refused_with_the_expected_shape():
    with pytest.raises(ProblemError, match=r"path.waypoints: expected a list of waypoints, each a list of 2 joint "
                                           r"values \(shape \(k, 2\)\), got a flat list of 3 numbers"):
        load_problem({"robot": {"name": "planar_2r"}, "path": {"waypoints": [0.0, 0.5, 1.0]}})
    with pytest.raises(ProblemError, match=r"path.waypoints\[1\]: expected a list of 2 joint values"):
        load_problem({"robot": {"name": "planar_2r"}, "path": {"waypoints": [[0.0, 0.5], 1.0]}})


def test_a_path_too_short_to_compute_is_refused_at_input():
    with pytest.raises(ProblemError, match=r"path.waypoints: no joint moves more than 4.94e-324 over the waypoints"):
        load_problem({"robot": {"name": "point_mass"}, "path": {"waypoints": [[0.0], [5e-324]]}})
    assert solve(load_problem({"robot": {"name": "point_mass"}, "path": {"waypoints": [[0.0], [1e-9]]}}),
                 "switching-robust").verified


# --- item 11: method options -------------------------------------------------------------------

def test_every_built_in_method_declares_its_options():
    # Test-only plugins registered by other test modules declare none: only built-ins here.
    built_in = [name for name in method_names() if type(get_method(name)).__module__.startswith("toppbench.methods.")]
    assert len(built_in) >= 7
    for name in built_in:
        schema = option_schema(get_method(name))
        assert schema is not None, name
        assert len({option.name for option in schema}) == len(schema)
        for option in schema:  # every default is valid for its own option
            option.check(option.default)


@pytest.mark.parametrize("method, options, expected", [
    # The SciPy engine is the tests' oracle, not an option of the method.
    ("switching-robust", {"engine": "numpy"}, "engine: unknown option of switching-robust (valid options: atol, "
                                              "mvc_grid, rtol, singular_step)"),
    ("switching-robust", {"egnine": "numpy"}, "egnine: unknown option of switching-robust (valid options: atol, "
                                              "mvc_grid, rtol, singular_step)"),
    ("casadi", {"discretisation": "midpoint"}, "discretisation: unknown option of casadi (valid options: "
                                               "discretization, rest_grading, tolerance, warm_start)"),
    ("toppra", {"discretization": "spline"}, "discretization: expected one of 'interpolation', 'collocation'"),
    ("toppra-viscous", {"max_iterations": 2.5}, "max_iterations: expected an integer >= 1 and <= 1000, got 2.5"),
    ("toppra-viscous", {"tolerance": math.nan}, "tolerance: expected a finite number > 0 and <= 1, got nan"),
    ("switching", {"mvc_grid": 100}, "mvc_grid: unknown option of switching"),
    ("switching-robust", {"mvc_grid": True}, "mvc_grid: expected an integer >= 10 and <= 1e+06, got True"),
    ("switching-robust", {"mvc_grid": 10**400}, "mvc_grid: expected an integer >= 10 and <= 1e+06"),
])
def test_unknown_options_and_bad_values_are_refused(method, options, expected):
    with pytest.raises(OptionError) as error:
        checked_options(get_method(method), options)
    assert str(error.value).startswith(expected), error.value


def test_a_suite_with_a_misspelled_or_bad_option_exits_2_naming_the_valid_ones(tmp_path, capsys):
    for table, expected in (('{ egnine = "numpy" }', "methods[0].options.egnine: unknown option of switching-robust"),
                            ('{ mvc_grid = "bogus" }', "methods[0].options.mvc_grid: expected an integer >= 10")):
        file = tmp_path / "s.toml"
        file.write_text('name = "s"\n[[problems]]\nname = "swing"\nrobot = { name = "pendulum" }\n'
                        f'path = {{ waypoints = [[-1.0], [1.0]] }}\n[[methods]]\nname = "switching-robust"\n'
                        f"options = {table}\n")
        assert main(["run", "--suite", str(file), "--results", str(tmp_path / "r")]) == 2
        assert expected in one_error_line(capsys)
        assert not (tmp_path / "r").exists()


def test_the_shipped_suites_options_are_valid():
    suites = sorted((Path(__file__).resolve().parents[2] / "bench" / "suites").glob("*.toml"))
    assert suites
    for file in suites:
        load_suite(str(file))


# --- item 12: API arguments ------------------------------------------------------------------

@pytest.fixture(scope="module")
def point_mass():
    return load_problem(POINT_MASS)


def test_options_that_are_not_a_table_are_the_callers_error(point_mass):
    with pytest.raises(ValueError, match=r"options: options: expected a table of option names and values, got list"):
        solve(point_mass, "toppra", options=[1, 2])
    with pytest.raises(ValueError, match=r"options: egnine: unknown option of switching-robust"):
        solve(point_mass, "switching-robust", options={"egnine": "numpy"})


def test_a_numpy_integer_grid_is_a_grid(point_mass):
    result = solve(point_mass, "toppra", grid=np.int64(100))
    assert result.verified and result.grid == 100 and type(result.grid) is int
    with pytest.raises(ValueError, match=r"grid: expected an integer from 2 to 20000"):
        solve(point_mass, "toppra", grid=np.int64(10**9))


def test_trajectory_order_must_be_an_integer(point_mass):
    trajectory = solve(point_mass, "switching-robust").trajectory
    assert np.array_equal(trajectory(0.1, order=np.int64(1)), trajectory(0.1, order=1))
    for order in (1.0, True, "1", 3):
        with pytest.raises(ValueError, match=r"order: expected the integer 0 \(q\), 1 \(q̇\) or 2 \(q̈\)"):
            trajectory(0.1, order=order)


def test_to_csv_refuses_a_file_descriptor_and_leaves_stdout_open(point_mass, tmp_path, monkeypatch):
    trajectory = solve(point_mass, "switching-robust").trajectory
    with pytest.raises(ValueError, match=r"file: expected a path \(str or os.PathLike\), got int 1"):
        trajectory.to_csv(1)
    sys.stdout.write("")  # still open
    sys.stdout.flush()
    assert trajectory.to_csv(tmp_path / "t.csv", dt=0.05) > 2


@pytest.mark.parametrize("speed, grid", [(1e5, 100), (1e5, 1000), (3e4, 1000)])
def test_toppra_solves_a_point_mass_coasting_at_a_high_boundary_speed(speed, grid):
    problem = load_problem({**POINT_MASS, "boundary": {"start_path_speed": speed, "end_path_speed": speed}})
    result = solve(problem, "toppra", grid=grid)
    assert result.status is Status.OK and result.verified, (result.solution.message, result.solution.details)
    assert result.duration == pytest.approx(1.0 / speed, rel=1e-6)


def test_a_non_numeric_reference_duration_is_refused_in_one_line_by_run_and_report(tmp_path, capsys):
    from toppbench.reference import COLUMNS

    suite = tmp_path / "mini.toml"
    suite.write_text('name = "mini"\n[[problems]]\nname = "swing"\nrobot = { name = "pendulum" }\n'
                     'path = { waypoints = [[-1.0], [1.0]] }\n[[methods]]\nname = "toppra"\ngrids = [50]\n')
    folder = tmp_path / "r" / "mini"
    folder.mkdir(parents=True)
    values = {"problem": "swing", "reference_duration": "fast", "confirmed": "True", "source": "switching"}
    (folder / "reference.csv").write_text(",".join(COLUMNS) + "\n"
                                          + ",".join(values.get(c, "") for c in COLUMNS) + "\n")
    for command in (["run", "--suite", str(suite), "--results", str(tmp_path / "r"), "--jobs", "1"],
                    ["report", "--suite", str(suite), "--results", str(tmp_path / "r")]):
        assert main(command) == 2
        line = one_error_line(capsys)
        assert "reference.csv: line 2: reference_duration is not a number ('fast')" in line, line
