"""Continuous (unbounded revolute) joints: paths in their angle, Pinocchio's (cos, sin) in one place.

The twin of kinova is its URDF with every ``continuous`` joint made ``revolute`` (their ±2π
``<limit>`` tags kept): Pinocchio then stores those joints as plain angles, so the twin's
dynamics and optimal times are an independent check of the (cos, sin) conversion.
"""

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from toppbench.api import solve
from toppbench.problem_file import ProblemError, problem_from_mapping
from toppbench.robots import with_drives
from toppbench.robots.catalog import load_model
from toppbench.robots.configuration import CONTINUOUS_PATH_RANGE
from toppbench.robots.urdf import load_urdf_model

# Joint 1 from 2.6 to 3.8 rad and joint 6 from -2.8 to -3.6 rad: both cross ±π, where the angle
# Pinocchio recovers from (cos, sin) wraps; the bounded joints stay inside their limits.
THROUGH_PI = [[2.6, 3.0, 3.0, 0.0, 3.0, -2.8], [3.2, 3.2, 2.8, 0.5, 3.1, -3.2], [3.8, 3.4, 2.6, 1.0, 3.2, -3.6]]


def _example_robot_urdf(name: str) -> Path:
    from example_robot_data import robots_loader

    loader = robots_loader.ROBOTS[name]
    urdf = Path(loader.path, loader.urdf_subpath, loader.urdf_filename)
    return Path(robots_loader.getModelPath(str(urdf))) / urdf


@pytest.fixture(scope="module")
def revolute_twin(tmp_path_factory) -> Path:
    text = _example_robot_urdf("kinova").read_text()
    assert text.count('type="continuous"') == 3
    twin = tmp_path_factory.mktemp("twin") / "kinova_revolute.urdf"
    twin.write_text(text.replace('type="continuous"', 'type="revolute"'))
    return twin


def test_no_continuous_joint_no_conversion():
    """Robots without continuous joints hand their q to Pinocchio untouched (bitwise the old answers)."""
    robot = with_drives("ur5", load_model("ur5"))
    q = np.random.default_rng(0).uniform(-1.0, 1.0, (4, 6))
    assert robot.configuration(q) is q and not robot.continuous_joints.any()
    assert np.array_equal(robot.lower_position_limit, load_model("ur5").lowerPositionLimit)


def test_continuous_joints_are_cos_sin_in_pinocchio():
    robot = with_drives("kinova", load_model("kinova"))
    assert robot.model.nq == 9 and robot.dof == 6
    assert robot.continuous_joints.tolist() == [True, False, False, True, False, True]
    q = np.array([3.5, 2.0, 3.0, -4.0, 3.0, 7.0])
    configuration = robot.configuration(q)
    assert configuration.shape == (9,) and np.allclose(np.linalg.norm(configuration[[0, 1]]), 1.0)
    assert configuration[[0, 1]].tolist() == [np.cos(3.5), np.sin(3.5)] and configuration[2] == 2.0
    assert np.array_equal(robot.configuration(np.stack((q, q))), np.stack((configuration, configuration)))
    assert np.isinf(robot.lower_position_limit[robot.continuous_joints]).all()
    lower, upper = robot.path_range
    assert np.array_equal(upper[robot.continuous_joints], np.full(3, CONTINUOUS_PATH_RANGE))
    assert np.array_equal(lower[~robot.continuous_joints], robot.lower_position_limit[~robot.continuous_joints])


def test_dynamics_equal_the_revolute_twin_and_repeat_every_turn(revolute_twin):
    rng = np.random.default_rng(3)
    armature, viscous = rng.uniform(0.01, 0.3, 6), rng.uniform(0.1, 1.0, 6)
    robot = with_drives("kinova", load_model("kinova"), armature=armature, viscous_friction=viscous)
    twin = with_drives("twin", load_urdf_model(revolute_twin), armature=armature, viscous_friction=viscous)
    assert twin.model.nq == twin.dof == 6 and not twin.continuous_joints.any()
    turn = 2.0 * np.pi * robot.continuous_joints
    q = rng.uniform(-4.0, 4.0, (20, 6)) + np.array([0.0, 3.0, 3.0, 0.0, 3.0, 0.0])
    qd, qdd = rng.normal(size=(2, 20, 6))
    tau = robot.inverse_dynamics(q, qd, qdd)
    scale = np.max(np.abs(tau))
    assert np.max(np.abs(tau - twin.inverse_dynamics(q, qd, qdd))) <= 1e-12 * scale
    assert np.max(np.abs(tau - robot.inverse_dynamics(q + turn, qd, qdd))) <= 1e-12 * scale
    assert np.array_equal(robot.rnea_batch(q, qd, qdd), np.array([robot.rnea(*state) for state in zip(q, qd, qdd)]))
    for qi in q[:5]:
        assert np.allclose(robot.mass_matrix(qi), twin.mass_matrix(qi), rtol=1e-12, atol=1e-14)
        assert np.allclose(robot.gravity(qi), twin.gravity(qi), rtol=1e-12, atol=1e-12)
        mass = pin.crba(robot.model, robot.model.createData(), robot.configuration(qi))
        assert np.allclose(np.triu(mass), np.triu(robot.mass_matrix(qi)), rtol=0.0, atol=0.0)


def test_random_paths_on_a_continuous_joint_are_drawn_in_plus_minus_pi():
    """[-π, π] is a continuous joint's range for random paths: the default fraction 0.5 draws in ±π/2."""
    accepted = 0
    for seed in range(10):
        try:
            problem = problem_from_mapping({"robot": {"name": "kinova"}, "path": {"random": {"seed": seed}}})
        except ProblemError as error:  # a spline may leave a bounded joint's limits, never a continuous one's
            assert "j2s6s200_joint_2" in str(error) or "j2s6s200_joint_3" in str(error) or "j2s6s200_joint_5" in str(
                error)
            continue
        accepted += 1
        waypoints = problem.path.waypoints
        continuous = problem.robot.continuous_joints
        assert np.all(np.abs(waypoints[:, continuous]) <= np.pi / 2)
        assert np.max(np.abs(waypoints[:, continuous])) > np.pi / 4
    assert accepted >= 3


def test_urdfs_with_continuous_joints_load_and_floating_joints_are_refused(tmp_path):
    tiago = load_urdf_model(_example_robot_urdf("tiago_no_hand"))  # two continuous wheels, refused before
    assert with_drives("tiago_no_hand", tiago).continuous_joints.sum() == 2
    planar = tmp_path / "planar.urdf"
    planar.write_text("""<robot name="p"><link name="base"/><link name="arm"><inertial><mass value="1"/>
        <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
        <joint name="slide" type="planar"><parent link="base"/><child link="arm"/></joint></robot>""")
    refused = r"^robot\.urdf: joint 'slide' is a JointModelPlanar \(nq=4, nv=3\)"
    with pytest.raises(ProblemError, match=refused) as error:
        problem_from_mapping({"robot": {"urdf": str(planar)}, "path": {"waypoints": [[0, 0, 0], [1, 0, 0]]}})
    assert "\n" not in str(error.value)


def _through_pi(robot: dict) -> dict:
    return {"name": "through-pi", "robot": robot, "path": {"waypoints": THROUGH_PI}}


RIGID_METHODS = ("switching-robust", "switching", "casadi", "toppra", "toppra-viscous")
DRIVE_METHODS = ("switching-robust", "casadi", "toppra-viscous")  # toppra: no viscous friction


@pytest.mark.parametrize(("drives", "method"), [(False, name) for name in RIGID_METHODS]
                         + [(True, name) for name in DRIVE_METHODS])
def test_a_path_through_pi_is_solved_and_verified_by_every_method(revolute_twin, drives, method):
    """Every method's answer on kinova through ±π passes the verifier, and equals its answer on the
    revolute twin (the same motion with plain angles) to round-off."""
    table = {"armature": 0.05, "viscous_friction": 0.5} if drives else {}
    problem = problem_from_mapping(_through_pi({"name": "kinova", **table}))
    assert problem.robot.continuous_joints.sum() == 3
    q = problem.path.q(np.linspace(0.0, 1.0, 101))
    assert q[0, 0] < np.pi < q[-1, 0] and q[-1, 5] < -np.pi < q[0, 5]
    result = solve(problem, method, grid=200)
    assert result.verified, (result.solution.message, result.verification.reason)
    twin = problem_from_mapping(_through_pi({"urdf": str(revolute_twin), **table}))
    twin_result = solve(twin, method, grid=200)
    assert twin_result.verified
    assert result.duration == pytest.approx(twin_result.duration, rel=1e-6)


def test_bravo7_needs_and_takes_a_torque_limit():
    """bravo7_no_ee's URDF gives its continuous joints no effort limit: the problem file says which joint
    needs one, and with one given (9 N·m, its other joints' URDF value) a path through ±π is verified."""
    waypoints = [[2.8, 1.0, 1.5, 0.0, 1.5, 3.0], [3.6, 1.2, 1.7, -0.5, 1.7, 3.8]]
    with pytest.raises(ProblemError, match=r"^robot\.torque_limit: the model gives no positive effort limit for "
                                           r"joint joint1; set torque_limit$"):
        problem_from_mapping({"robot": {"name": "bravo7_no_ee"}, "path": {"waypoints": waypoints}})
    problem = problem_from_mapping({"robot": {"name": "bravo7_no_ee", "torque_limit": 9.0},
                                    "path": {"waypoints": waypoints}})
    assert problem.robot.continuous_joints.sum() == 3
    result = solve(problem, "switching-robust")
    assert result.verified, (result.solution.message, result.verification.reason)


def test_methods_and_bench_reach_pinocchio_only_through_robots():
    """The (cos, sin) conversion is in one place only if nothing outside robots/ calls Pinocchio itself:
    no module of methods/ or bench/ imports it (they call Robot's dynamics)."""
    import ast

    root = Path(__file__).resolve().parents[2]
    importers = []
    for folder in ("methods", "bench"):
        for file in sorted((root / folder).rglob("*.py")):
            for node in ast.walk(ast.parse(file.read_text(), str(file))):
                names = ([alias.name for alias in node.names] if isinstance(node, ast.Import)
                         else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
                if any(name == "pinocchio" or name.startswith("pinocchio.") for name in names):
                    importers.append(str(file.relative_to(root)))
    assert importers == []
