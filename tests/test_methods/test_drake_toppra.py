"""drake-toppra: Drake's Toppra against toppra on the same problems, judged by the verifier."""

import sys

import numpy as np
import pinocchio as pin
import pytest

from suite_problems import pendulum, suite_problem
from toppbench.methods import MethodOptions, Status, get_method
from toppbench.robots import PathProblem, SplinePath, with_drives
from toppbench.robots.catalog import load_model
from toppbench.verify import verify, verify_delivered

pytest.importorskip("pydrake", reason="drake is installed by make install (the peers extra)")

from toppbench.methods.drake_toppra import drake_plant  # noqa: E402  (needs pydrake)


@pytest.mark.parametrize("name", ["ur5", "panda", "point_mass"])
def test_plant_from_the_model_has_pinocchios_dynamics_armature_included(name):
    model = load_model(name)
    robot = with_drives(name, model, armature=np.full(model.nv, 0.05))
    plant = drake_plant(PathProblem(name, robot, SplinePath(np.zeros((2, model.nv)) + [[0.0], [1.0]])))
    context = plant.CreateDefaultContext()
    data = robot.model.createData()
    rng = np.random.default_rng(0)
    for _ in range(3):
        q, v, a = rng.normal(size=(3, model.nv))
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        drake_tau = (plant.CalcMassMatrix(context) @ a + plant.CalcBiasTerm(context)
                     - plant.CalcGravityGeneralizedForces(context))
        pinocchio_tau = pin.rnea(robot.model, data, q, v, a)
        assert np.max(np.abs(drake_tau - pinocchio_tau)) <= 1e-12 * max(1.0, np.max(np.abs(pinocchio_tau)))


# Drake's interpolation scheme leaves out the constraint at the last gridpoint (it repeats the
# last stage's own), so on an arm whose torque binds there it differs from toppra towards the
# end (test below); the collocation schemes agree everywhere.
CASES = [("ur5-s0-rigid", "interpolation"), ("panda-s0-rigid", "collocation"), ("z1-s0-rigid", "collocation")]


@pytest.mark.parametrize("name, scheme", CASES)
def test_answers_equal_toppras_to_its_round_off(name, scheme):
    prob = suite_problem(name)
    options = MethodOptions(grid=400, extra={"discretization": scheme})
    drake, toppra = (get_method(m).solve(prob, options) for m in ("drake-toppra", "toppra"))
    assert drake.status is Status.OK and toppra.status is Status.OK, (drake.message, toppra.message)
    speed = toppra.profile.path_velocity
    assert np.max(np.abs(drake.profile.path_velocity - speed)) <= 1e-5 * np.max(speed)
    ours, theirs = verify(prob, drake), verify(prob, toppra)
    assert abs(ours.duration - theirs.duration) <= 1e-6 * theirs.duration
    assert ours.success == theirs.success
    assert abs(ours.max_torque_violation - theirs.max_torque_violation) <= 1e-4


def test_interpolation_differs_from_toppra_only_at_the_end():
    prob = suite_problem("z1-s0-rigid")
    drake, toppra = (get_method(m).solve(prob, MethodOptions(grid=200)) for m in ("drake-toppra", "toppra"))
    difference = np.abs(drake.profile.path_velocity - toppra.profile.path_velocity) / np.max(
        toppra.profile.path_velocity)
    # The missing end constraint reaches back through the controllable sets, fading on the way.
    assert np.max(difference[: difference.size // 2]) <= 1e-5
    assert np.max(difference[-10:]) > 1e-4


def test_reflected_rotor_inertia_is_honoured_and_verified():
    prob = pendulum(armature=[0.5])
    drake, toppra = (get_method(m).solve(prob, MethodOptions(grid=1000)) for m in ("drake-toppra", "toppra"))
    verdict = verify(prob, drake)
    assert verdict.success, verdict.reason
    assert abs(verdict.duration - verify(prob, toppra).duration) <= 1e-6 * verdict.duration
    # Without the armature the same path is faster: Drake did not drop it.
    rigid = verify(pendulum(), get_method("drake-toppra").solve(pendulum(), MethodOptions(grid=1000)))
    assert rigid.duration < verdict.duration * (1 - 1e-3)


def test_what_drake_hands_its_user_is_judged_too():
    prob = suite_problem("ur5-s0-rigid")
    solution = get_method("drake-toppra").solve(prob, MethodOptions(grid=1000))
    profile, delivered = verify(prob, solution), verify_delivered(prob, solution.delivered)
    assert delivered.success, delivered.reason
    # Drake's s(t) is the constant-acceleration law of its own profile: the same motion.
    assert abs(delivered.duration - profile.duration) <= 1e-9 * profile.duration
    assert abs(delivered.max_torque_violation - profile.max_torque_violation) <= 1e-6


@pytest.mark.parametrize("drives, words", [
    ({"viscous_friction": [0.5]}, "viscous friction"),
    ({"coulomb_friction": [0.5]}, "Coulomb friction"),
])
def test_drives_drake_cannot_model_are_unsupported(drives, words):
    solution = get_method("drake-toppra").solve(pendulum(**drives), MethodOptions(grid=100))
    assert solution.status is Status.UNSUPPORTED and solution.profile is None
    assert words in solution.message


def test_moving_ends_are_unsupported():
    prob = PathProblem("pendulum", pendulum().robot, pendulum().path, start_path_speed=0.5)
    solution = get_method("drake-toppra").solve(prob, MethodOptions(grid=100))
    assert solution.status is Status.UNSUPPORTED and "starts and ends at rest" in solution.message


def test_without_pydrake_the_method_says_unsupported(monkeypatch):
    monkeypatch.setitem(sys.modules, "pydrake.multibody.optimization", None)  # the import now fails
    solution = get_method("drake-toppra").solve(pendulum(), MethodOptions(grid=100))
    assert solution.status is Status.UNSUPPORTED
    assert "pydrake is not importable" in solution.message and "pip install" in solution.message
