"""toppra's path-parameter scale (issue 14): small, fast and slow moves as exact as moderate ones.

The moves are toppra's own hard cases: its robustness problem ``small_joint_2`` (a 1e-5
out-and-back move of one joint of three, accelerations 1e4) and toppra issue #26 (a 1.55e-3
diagonal move, accelerations 1e3–1e4), plus a slow move whose path speed stays below 1e-2. The
robot is a gravity-free Cartesian gantry (three prismatic axes of 1 kg each), so the acceleration
limits alone bind and the optima are closed forms.
"""

import numpy as np
import pinocchio as pin
import pytest

from toppbench.methods import MethodOptions, Status, get_method, toppra_method
from toppbench.robots import PathProblem, SplinePath, with_drives
from toppbench.verify import verify

METHODS = ("toppra", "toppra-viscous")


def gantry() -> pin.Model:
    """Three stacked prismatic axes x, y, z, 1 kg each, no gravity; ±1e6 N, range ±1 m."""
    model = pin.Model()
    model.gravity = pin.Motion.Zero()
    parent = 0
    for index, joint in enumerate((pin.JointModelPX(), pin.JointModelPY(), pin.JointModelPZ())):
        parent = model.addJoint(parent, joint, pin.SE3.Identity(), f"axis{index}", max_effort=np.array([1e6]),
                                max_velocity=np.array([1e3]), min_config=np.array([-1.0]), max_config=np.array([1.0]))
        model.appendBodyToJoint(parent, pin.Inertia(1.0, np.zeros(3), np.eye(3) * 1e-3), pin.SE3.Identity())
    return model


def gantry_problem(waypoints, **drives) -> PathProblem:
    robot = with_drives("gantry", gantry(), **drives)
    return PathProblem("gantry", robot, SplinePath(np.array(waypoints, dtype=float)))


def solve(method, prob, grid):
    solution = get_method(method).solve(prob, MethodOptions(grid=grid))
    assert solution.status is Status.OK, (method, grid, solution.message)
    verdict = verify(prob, solution)
    assert verdict.success, (method, grid, verdict.reason)
    return solution, verdict


def out_and_back(distance: float, acceleration: float) -> PathProblem:
    """Axis y out by ``distance`` and back (the parabola through three waypoints), x and z still."""
    return gantry_problem([[0.0, 0.0, 0.0], [0.0, distance, 0.0], [0.0, 0.0, 0.0]],
                          acceleration_limit=[acceleration] * 3)


@pytest.mark.parametrize("method", METHODS)
def test_small_out_and_back_move_is_solved_at_first_order(method):
    distance, acceleration = 1e-5, 1e4
    prob = out_and_back(distance, acceleration)
    # Each leg is a rest-to-rest bang-bang over the distance: 2 sqrt(d / a), twice.
    closed_form = 4.0 * np.sqrt(distance / acceleration)
    gaps = {}
    for grid in (100, 1000):
        solution, verdict = solve(method, prob, grid)
        gaps[grid] = (verdict.duration - closed_form) / closed_form
        # The optimum needs ṡ ≈ 1.1e4 per our s, beyond toppra's box at σ = s: it rescaled.
        assert solution.details["path_scale"] < 1.0
        assert np.max(solution.profile.path_velocity) > 1e4
    # The interpolation scheme is conservative and first order in 1/N.
    assert 0.0 <= gaps[1000] <= 2e-3 and gaps[1000] < gaps[100] / 5


@pytest.mark.parametrize("method", METHODS)
def test_fast_diagonal_move_is_exact(method):
    length, acceleration = 1.55e-3, np.array([1e3, 3e3, 1e4])
    prob = gantry_problem([[0.0, 0.0, 0.0], [length] * 3], acceleration_limit=acceleration)
    # A straight line: every axis moves by `length`, the weakest axis sets s̈ = a_min / length.
    closed_form = 2.0 * np.sqrt(length / acceleration.min())
    solution, verdict = solve(method, prob, 1000)
    assert np.max(solution.profile.path_velocity) > 100.0  # well past MAXSD, which toppra's solver never reads
    # Constant s̈ per phase: the grid holds the optimum up to the switch interval.
    assert abs(verdict.duration - closed_form) / closed_form <= 1e-6


@pytest.mark.parametrize("method", METHODS)
def test_slow_long_move_is_as_exact_as_a_moderate_one(method):
    acceleration = 1e-4
    prob = gantry_problem([[-0.5, 0.0, 0.0], [0.5, 0.0, 0.0]], acceleration_limit=[acceleration] * 3)
    closed_form = 2.0 * np.sqrt(1.0 / acceleration)
    for grid in (100, 1000):
        solution, verdict = solve(method, prob, grid)
        assert np.max(solution.profile.path_velocity) < 1e-2
        # Unscaled, toppra's TINY steps would cost 2e-3 of the duration here.
        assert abs(verdict.duration - closed_form) / closed_form <= 1e-6


@pytest.mark.parametrize("method", METHODS)
def test_the_answer_does_not_depend_on_the_problem_units(method):
    # Time runs k times faster when the torque limit grows by k² and viscous friction by k
    # (M q̈ + K q̇, no gravity): the optimum is T/k, and ṡ grows by k — across toppra's box.
    def problem(k):
        return gantry_problem([[0.0, -0.25, 0.0], [0.0, 0.25, 0.25]],
                              torque_limit=[20.0 * k**2] * 3,
                              viscous_friction=[0.0 if method == "toppra" else 3.0 * k] * 3)

    base = solve(method, problem(1.0), 200)[1].duration
    for k in (2.0**-6, 2.0**14):
        solution, verdict = solve(method, problem(k), 200)
        assert solution.details["path_scale"] != 1.0
        # toppra's own round-off (TINY per stage, about 1e-7 of this duration at σ = s) is what
        # remains; unscaled, k = 2^14 sits on the solver box and k = 2^-6 loses 1e-4.
        assert verdict.duration * k == pytest.approx(base, rel=1e-6)


@pytest.mark.parametrize("method", METHODS)
def test_an_answer_on_the_solver_box_is_failed_not_optimal(method, monkeypatch):
    monkeypatch.setattr(toppra_method, "MAX_SCALE_ATTEMPTS", 1)  # no rescaling: σ = s
    prob = gantry_problem([[-0.5, 0.0, 0.0], [0.5, 0.0, 0.0]], acceleration_limit=[1e12] * 3, torque_limit=[1e15] * 3)
    solution = get_method(method).solve(prob, MethodOptions(grid=100))
    assert solution.status is Status.FAILED and "seidel box" in solution.message
    assert np.max(solution.profile.path_velocity) == pytest.approx(1e4, rel=1e-6)  # σ̇² on the box 1e8
    assert verify(prob, solution).success  # feasible, only not optimal
    monkeypatch.undo()
    solution, verdict = solve(method, prob, 100)
    assert solution.details["path_scale"] < 1.0
    assert verdict.duration == pytest.approx(2.0 * np.sqrt(1.0 / 1e12), rel=1e-6)
