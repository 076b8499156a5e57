"""toppra-cpp: the C++ toppra library through toppbench's binding, against Python toppra."""

import shutil
import sys

import numpy as np
import pinocchio as pin
import pytest

from suite_problems import pendulum, suite_problem
from toppbench.methods import MethodOptions, Status, get_method
from toppbench.methods.toppra_cpp import binding_missing, binding_problem
from toppbench.robots import PathProblem, SplinePath, with_drives
from toppbench.robots.catalog import load_model
from toppbench.verify import verify, verify_delivered

# make install builds the binding wherever a C++ compiler and CMake are: there it must import.
if shutil.which("c++") is None or shutil.which("cmake") is None:
    pytest.skip("no C++ compiler or CMake: the C++ toppra binding is not built here", allow_module_level=True)



def test_the_binding_is_built():
    assert binding_missing() == ""


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_the_model_built_in_cpp_has_pinocchios_dynamics(name):
    model = load_model(name)
    robot = with_drives(name, model, armature=np.full(model.nv, 0.05))
    prob = PathProblem(name, robot, SplinePath(np.zeros((2, model.nv)) + [[0.0], [1.0]]))
    instance = binding_problem(prob, np.linspace(0.0, 1.0, 11), True)
    data = robot.model.createData()
    rng = np.random.default_rng(0)
    for _ in range(3):
        q, v, a = rng.normal(size=(3, model.nv))
        expected = pin.rnea(robot.model, data, q, v, a)
        assert np.max(np.abs(instance.rnea(q, v, a) - expected)) <= 1e-12 * max(1.0, np.max(np.abs(expected)))


@pytest.mark.parametrize("name", ["ur5-s0-rigid", "panda-s0-rigid", "z1-s0-urdf_velocity"])
def test_answers_equal_toppras_to_its_round_off(name):
    prob = suite_problem(name)
    options = MethodOptions(grid=400)
    cpp, toppra = (get_method(m).solve(prob, options) for m in ("toppra-cpp", "toppra"))
    assert cpp.status is Status.OK and toppra.status is Status.OK, (cpp.message, toppra.message)
    speed = toppra.profile.path_velocity
    assert np.max(np.abs(cpp.profile.path_velocity - speed)) <= 1e-5 * np.max(speed)
    ours, theirs = verify(prob, cpp), verify(prob, toppra)
    assert abs(ours.duration - theirs.duration) <= 1e-6 * theirs.duration
    assert ours.success == theirs.success


def test_coulomb_friction_and_armature_as_toppra_takes_them():
    prob = pendulum(armature=[0.2], coulomb_friction=[0.3])
    cpp, toppra = (get_method(m).solve(prob, MethodOptions(grid=1000)) for m in ("toppra-cpp", "toppra"))
    verdict = verify(prob, cpp)
    assert verdict.success, verdict.reason
    assert abs(verdict.duration - verify(prob, toppra).duration) <= 1e-6 * verdict.duration


def test_what_cpp_toppra_hands_its_user_is_judged_too():
    prob = suite_problem("ur5-s0-rigid")
    solution = get_method("toppra-cpp").solve(prob, MethodOptions(grid=1000))
    profile, delivered = verify(prob, solution), verify_delivered(prob, solution.delivered)
    assert delivered.success, delivered.reason
    assert abs(delivered.duration - profile.duration) <= 1e-9 * profile.duration


def test_viscous_friction_is_unsupported():
    solution = get_method("toppra-cpp").solve(pendulum(viscous_friction=[0.5]), MethodOptions(grid=100))
    assert solution.status is Status.UNSUPPORTED and "viscous friction" in solution.message


def test_without_the_binding_the_method_says_unsupported(monkeypatch):
    monkeypatch.setitem(sys.modules, "toppbench_toppra_cpp", None)  # the import now fails
    solution = get_method("toppra-cpp").solve(pendulum(), MethodOptions(grid=100))
    assert solution.status is Status.UNSUPPORTED and solution.profile is None
    assert "binding toppbench_toppra_cpp is not importable" in solution.message and "make install" in solution.message
