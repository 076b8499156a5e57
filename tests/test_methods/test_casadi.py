"""Direct transcription with CasADi + Ipopt against closed forms and references."""

import numpy as np
import pytest

from toppbench.verify import verify
from toppbench.methods import MethodOptions, PhaseProfile, Status, get_method
from toppbench.methods import casadi_ipopt
from reference import phase_plane_reference
from toppbench.robots import PathProblem, SplinePath, with_drives
from toppbench.robots.catalog import load_model

CASADI = get_method("casadi")


def solve(problem, grid, **extra):
    return CASADI.solve(problem, MethodOptions(grid=grid, extra=extra))


@pytest.mark.parametrize("scheme", ["endpoints", "midpoint"])
def test_point_mass_matches_the_gridded_closed_form(scheme):
    """With an end speed the switch falls between gridpoints.

    The continuous optimum is x*(s) = min(2 a s, v1² + 2 a (1 - s)) (x = ṡ², a = F/m). Its
    values at the gridpoints are feasible for the grid problem (|a_i| <= a on every interval,
    torque independent of ṡ), and no grid profile can exceed x* anywhere, so the grid optimum
    is exactly the interpolant of x* at the gridpoints: its duration is the discretization
    error we expect, O(Δs²) from the one interval that holds the switch.
    """
    robot = with_drives("point_mass", load_model("point_mass"))
    v1 = 1.3
    problem = PathProblem("pm", robot, SplinePath(np.array([[-0.5], [0.5]])), end_path_speed=v1)
    accel = 10.0 / 2.0
    s_switch = 0.5 + v1**2 / (4 * accel)
    peak = np.sqrt(2 * accel * s_switch)
    closed_form = peak / accel + (peak - v1) / accel
    errors = []
    for grid in (50, 200, 800):
        s = np.linspace(0.0, 1.0, grid + 1)
        gridded = PhaseProfile(s, np.sqrt(np.minimum(2 * accel * s, v1**2 + 2 * accel * (1 - s)))).time_law().duration
        solution = solve(problem, grid, discretization=scheme)
        assert solution.status is Status.OK, solution.message
        verdict = verify(problem, solution)
        assert verdict.success and verdict.max_torque_violation <= 1e-6
        assert verdict.duration == pytest.approx(gridded, rel=1e-7)
        errors.append(verdict.duration - closed_form)
    assert 0.0 <= errors[2] < errors[1] < errors[0]
    assert errors[2] <= errors[1] / 4  # at least first order; O(Δs²) here


def test_endpoints_scheme_with_viscous_friction_converges_to_the_reference():
    robot = with_drives("pendulum", load_model("pendulum"), armature=[0.05], viscous_friction=[1.5])
    problem = PathProblem("viscous", robot, SplinePath(np.array([[-1.0], [0.8]])))
    reference = phase_plane_reference(problem)
    gaps = {}
    for grid in (50, 200, 800):
        solution = solve(problem, grid, discretization="endpoints")
        assert solution.status is Status.OK, solution.message
        verdict = verify(problem, solution)
        assert verdict.success and verdict.max_torque_violation <= 1e-6  # endpoints scheme: feasible at knots
        gaps[grid] = (verdict.duration - reference) / reference
    # Torques imposed at both ends of every interval make the answer conservative, by O(Δs):
    # the braking friction p ṡ is only credited at the slower end of each interval.
    assert 0.0 <= gaps[800] < gaps[200] < gaps[50]
    assert gaps[800] <= gaps[50] / 6 and gaps[800] <= 5e-3


def test_midpoint_scheme_trades_violation_for_gap():
    robot = with_drives("pendulum", load_model("pendulum"))
    problem = PathProblem("p", robot, SplinePath(np.array([[-1.0], [1.0]])))
    reference = phase_plane_reference(problem)
    endpoints = solve(problem, 200, discretization="endpoints")
    midpoint = solve(problem, 200, discretization="midpoint")
    e, m = verify(problem, endpoints), verify(problem, midpoint)
    assert abs(m.duration - reference) < abs(e.duration - reference)
    assert m.max_torque_violation > e.max_torque_violation


def test_static_infeasibility_is_a_status():
    robot = with_drives("pendulum", load_model("pendulum"), torque_limit=[2.0])
    problem = PathProblem("weak", robot, SplinePath(np.array([[0.0], [2.0]])))
    solution = solve(problem, 50)
    assert solution.status is Status.INFEASIBLE and "s=0.785" in solution.message


def test_dynamic_infeasibility_reported_by_ipopt():
    """Too fast at the start to brake to rest within the path: Ipopt proves it infeasible."""
    robot = with_drives("point_mass", load_model("point_mass"))
    problem = PathProblem("fast", robot, SplinePath(np.array([[-0.5], [0.5]])), start_path_speed=5.0)
    solution = solve(problem, 50)
    assert solution.status is Status.INFEASIBLE
    assert solution.details["return_status"] == "Infeasible_Problem_Detected"


def test_the_nlp_is_built_once_per_shape():
    robot = with_drives("planar_2r", load_model("planar_2r"))
    first = PathProblem("a", robot, SplinePath(np.array([[0.0, 0.0], [1.0, 0.5]])))
    second = PathProblem("b", robot, SplinePath(np.array([[0.2, -0.3], [-0.5, 1.0], [0.4, 0.4]])))
    solve(first, 37)
    builds = casadi_ipopt.BUILD_COUNT["count"]
    again = solve(second, 37)
    assert casadi_ipopt.BUILD_COUNT["count"] == builds and again.details["nlp_built"] is False
    assert again.status is Status.OK
    solve(second, 38)
    assert casadi_ipopt.BUILD_COUNT["count"] == builds + 1


def test_warm_start_from_another_profile():
    robot = with_drives("planar_2r", load_model("planar_2r"))
    problem = PathProblem("w", robot, SplinePath(np.array([[0.0, 0.0], [1.0, 0.5]])))
    cold = solve(problem, 100)
    warm = solve(problem, 100, warm_start=get_method("toppra").solve(problem, MethodOptions(grid=100)).profile)
    assert warm.status is Status.OK and warm.details["warm_start"] is True
    assert warm.duration == pytest.approx(cold.duration, rel=1e-6)
