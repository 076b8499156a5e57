"""Problem files: the documented format, and one clear line for every mistake."""

import shutil
from pathlib import Path

import numpy as np
import pytest

from toppbench.cli import main
from toppbench.problem_file import ProblemError, load_problem, problem_from_mapping

PROBLEMS = Path(__file__).resolve().parents[2] / "bench" / "problems"


def write(tmp_path, text, name="problem.toml"):
    file = tmp_path / name
    file.write_text(text)
    return file


def test_catalog_robot_with_drives(tmp_path):
    problem = load_problem(write(tmp_path, """
[robot]
name = "planar_2r"
torque_limit = [25.0, 10.0]
armature = 0.1
viscous_friction = [0.5, 0.25]
coulomb_friction = [0.1, 0.05]
[path]
waypoints = [[0.0, 0.0], [0.5, 1.0], [1.0, 0.5]]
[boundary]
start_path_speed = 0.0
end_path_speed = 0.0
"""))
    assert problem.name == "problem"  # the file stem
    assert problem.robot.torque_limit.tolist() == [25.0, 10.0]
    assert problem.robot.armature.tolist() == [0.1, 0.1]  # a single number applies to every joint
    assert problem.robot.viscous_friction.tolist() == [0.5, 0.25]
    assert problem.robot.coulomb_friction.tolist() == [0.1, 0.05]


def test_defaults_come_from_the_model():
    problem = problem_from_mapping({"robot": {"name": "ur5"}, "path": {"random": {"seed": 1}}})
    assert problem.robot.torque_limit.tolist() == [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]
    assert np.all(problem.robot.armature == 0.0) and not problem.robot.has_viscous_friction
    assert problem.path.waypoints.shape == (5, 6)
    again = problem_from_mapping({"robot": {"name": "ur5"}, "path": {"random": {"seed": 1}}})
    assert np.array_equal(problem.path.waypoints, again.path.waypoints)


def test_user_urdf_relative_to_the_file(tmp_path):
    shutil.copy(PROBLEMS / "two_link.urdf", tmp_path / "arm.urdf")
    problem = load_problem(write(tmp_path, """
name = "mine"
[robot]
urdf = "arm.urdf"
gear_ratio = [50.0, 30.0]
rotor_inertia = [2.0e-6, 1.5e-6]
[path]
waypoints = [[-1.0, 0.5], [1.0, 0.2]]
"""))
    assert problem.name == "mine" and problem.robot.joint_names == ["shoulder", "elbow"]
    assert problem.robot.torque_limit.tolist() == [20.0, 8.0]  # the URDF effort limits
    assert problem.robot.armature == pytest.approx([50.0**2 * 2e-6, 30.0**2 * 1.5e-6])


ROBOT = '[robot]\nname = "planar_2r"\n'
PATH = "[path]\nwaypoints = [[0.0, 0.0], [1.0, 1.0]]\n"


@pytest.mark.parametrize(
    "text, expected",
    [
        ('[robot]\nname = "ur55"\n' + PATH,
         "robot.name: unknown robot 'ur55' (valid names: asr_twodof, bravo7_no_ee, kinova, panda"),
        (ROBOT + "torque_limit = [1.0, 2.0, 3.0]\n" + PATH,
         "robot.torque_limit: expected 2 values (one per joint), got 3"),
        (ROBOT + "torque_limit = [1.0, nan]\n" + PATH, "robot.torque_limit[1]: expected a finite number, got nan"),
        (ROBOT + "viscous_friction = [1.0, inf]\n" + PATH,
         "robot.viscous_friction[1]: expected a finite number, got inf"),
        (ROBOT + "torque_limit = [1.0, 0.0]\n" + PATH, "robot.torque_limit[1]: expected a value > 0, got 0"),
        (ROBOT + "armature = [-1.0, 0.0]\n" + PATH, "robot.armature[0]: expected a value >= 0, got -1"),
        (ROBOT + "[path]\nwaypoints = [[0.0, 0.0]]\n", "path.waypoints: expected 2 to 1000 waypoints, got 1"),
        (ROBOT + "[path]\nwaypoints = [[0.5, 0.5], [0.5, 0.5]]\n",
         "path.waypoints: all waypoints are equal (a zero-length path)"),
        (ROBOT + "[path]\nwaypoints = [[0.0, 0.0], [4.0, 0.0]]\n",
         "path.waypoints[1][0]: 4 is outside the joint limits [-3.14159, 3.14159] of joint1"),
        (ROBOT + "[path]\nwaypoints = [[0.0, 0.0], [1.0]]\n",
         "path.waypoints[1]: expected 2 values (one per joint), got 1"),
        ('[robot]\nurdf = "missing.urdf"\n' + PATH, "robot.urdf: file not found:"),
        (ROBOT + "torque_limt = [1.0, 2.0]\n" + PATH,
         "robot.torque_limt: unknown key (valid keys: acceleration_limit, armature, coulomb_friction"),
        ("nmae = 'x'\n" + ROBOT + PATH, "nmae: unknown key (valid keys: boundary, name, path, robot)"),
        (ROBOT + PATH + "[boundary]\nstart_speed = 1.0\n", "boundary.start_speed: unknown key"),
        (ROBOT + PATH + "[boundary]\nend_path_speed = -1.0\n",
         "boundary.end_path_speed: expected a path speed >= 0, got -1"),
        (ROBOT + "[path]\nrandom = { waypoints = 4 }\n", "path.random.seed: required"),
        (ROBOT + "[path]\nrandom = { seed = 1, range_fraction = 2.0 }\n",
         "path.random.range_fraction: expected a value in (0, 1], got 2"),
        (ROBOT + "[path]\nwaypoints = [[0.0, 0.0], [1.0, 1.0]]\nrandom = { seed = 1 }\n", "path: give exactly one of"),
        ('[robot]\nname = "ur5"\nurdf = "a.urdf"\n' + PATH, "robot: give exactly one of 'name'"),
        (ROBOT + "armature = [0.1, 0.1]\ngear_ratio = [10.0, 10.0]\nrotor_inertia = [1e-5, 1e-5]\n" + PATH,
         "robot.armature: give either armature or gear_ratio"),
        (ROBOT + 'torque_limit = "big"\n' + PATH, "robot.torque_limit: expected a list of 2 numbers, got 'big'"),
        (ROBOT, "path: required table"),
        ("[robot\n", "not valid TOML"),
        (ROBOT + "torque_limit = [1" + "0" * 400 + ", 1.0]\n" + PATH,
         "robot.torque_limit[0]: expected a finite number, got an integer of 401 digits (too large for a float)"),
        (ROBOT + "[path]\nrandom = { seed = 1, waypoints = 10000000 }\n",
         "path.random.waypoints: expected an integer from 2 to 1000, got 10000000"),
        (ROBOT + "[path]\nwaypoints = [" + "[0.0, 0.0], [0.5, 0.5], " * 501 + "]\n",
         "path.waypoints: expected 2 to 1000 waypoints, got 1002"),
    ],
)
def test_bad_input_is_one_line_naming_the_field(tmp_path, capsys, text, expected):
    file = write(tmp_path, text)
    with pytest.raises(ProblemError, match=None) as caught:
        load_problem(file)
    assert expected in str(caught.value)
    assert "\n" not in str(caught.value)
    # The command line says the same in one line on stderr, with exit code 2.
    assert main(["check", str(file)]) == 2
    assert main(["solve", str(file), "--method", "switching"]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 2 and all(expected in line for line in lines)
    assert captured.out == ""


def test_spline_overshooting_the_limits_is_rejected(tmp_path):
    with pytest.raises(ProblemError, match="the spline through them leaves the joint limits of joint1"):
        load_problem(write(tmp_path, ROBOT + "[path]\nwaypoints = [[3.0, 0.0], [0.0, 0.0], [3.1, 0.0], [0.0, 0.0]]\n"))


def test_non_utf8_bytes_are_one_line(tmp_path, capsys):
    file = tmp_path / "latin1.toml"
    file.write_bytes('name = "caf\u00e9"\n'.encode("latin-1") + (ROBOT + PATH).encode())
    with pytest.raises(ProblemError, match=r"not UTF-8 text \(byte 0xe9 at offset 11\)"):
        load_problem(file)
    assert main(["check", str(file)]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_a_zero_mass_urdf_is_rejected_naming_the_field(tmp_path, capsys):
    text = (PROBLEMS / "two_link.urdf").read_text()
    for mass in ('value="1.5"', 'value="0.8"'):
        text = text.replace(f"<mass {mass}/>", '<mass value="0.0"/>')
    text = text.replace('ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.001"',
                        'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"')
    text = text.replace('ixx="0.006" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.0005"',
                        'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"')
    assert text.count('<mass value="0.0"/>') == 2
    (tmp_path / "ghost.urdf").write_text(text)
    file = write(tmp_path, '[robot]\nurdf = "ghost.urdf"\n[path]\nwaypoints = [[-1.0, 0.5], [1.0, 0.2]]\n')
    with pytest.raises(ProblemError, match="robot.urdf: the mass matrix is singular"):
        load_problem(file)
    for argv in (["check", str(file)], ["solve", str(file), "--method", "switching-robust"],
                 ["solve", str(file), "--method", "casadi"]):
        assert main(argv) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 3 and all("robot.urdf: the mass matrix is singular" in line for line in lines)
    # An armature alone makes the same arm a valid (if weightless) robot.
    (tmp_path / "ok.toml").write_text('[robot]\nurdf = "ghost.urdf"\narmature = [0.01, 0.01]\n'
                                      '[path]\nwaypoints = [[-1.0, 0.5], [1.0, 0.2]]\n')
    assert load_problem(tmp_path / "ok.toml").robot.armature.tolist() == [0.01, 0.01]
