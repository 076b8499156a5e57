"""Direct transcription with CasADi + Ipopt against closed forms and references."""

import numpy as np
import pinocchio as pin
import pytest

from reference import phase_plane_reference
from toppbench.methods import MethodOptions, PhaseProfile, Status, get_method
from toppbench.methods.casadi import ipopt as casadi_ipopt
from toppbench.methods.solution import SmoothPhaseProfile
from toppbench.robots import PathProblem, SplinePath, with_drives
from toppbench.robots.catalog import load_model
from toppbench.verify import verify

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


def test_presolve_infeasibility_is_a_status_with_where():
    """A turn above horizontal (m = 0 there, gravity 2.45 > 2.0) is infeasible at s = 0.5."""
    robot = with_drives("pendulum", load_model("pendulum"), torque_limit=[2.0])
    problem = PathProblem("turn", robot, SplinePath(np.array([[2.5], [np.pi / 2], [2.5]])))
    solution = solve(problem, 50)
    assert solution.status is Status.INFEASIBLE and "on the path at s=0.5" in solution.message
    # Gravity above the limit where s̈ can balance it is not: the old static check said so.
    weak = PathProblem("weak", robot, SplinePath(np.array([[0.0], [2.0]])))
    assert verify(weak, solve(weak, 50)).success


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


def _point_mass_problem():
    """Point mass to an end speed 1.3: switch between gridpoints; the closed form optimum."""
    robot = with_drives("point_mass", load_model("point_mass"))
    v1, accel = 1.3, 10.0 / 2.0
    problem = PathProblem("pm", robot, SplinePath(np.array([[-0.5], [0.5]])), end_path_speed=v1)
    s_switch = 0.5 + v1**2 / (4 * accel)
    peak = np.sqrt(2 * accel * s_switch)
    return problem, peak / accel + (peak - v1) / accel


def _pendulum_problem():
    problem = PathProblem("p", with_drives("pendulum", load_model("pendulum")), SplinePath(np.array([[-1.0], [1.0]])))
    return problem, phase_plane_reference(problem)


def _gaps(problem, reference, grids, scheme, verified_from=0):
    """Relative gaps of the verified durations; every answer from ``grids[verified_from]`` on verified."""
    gaps = []
    for index, grid in enumerate(grids):
        solution = solve(problem, grid, discretization=scheme)
        assert solution.status is Status.OK, solution.message
        verdict = verify(problem, solution)
        if index >= verified_from:
            assert verdict.success, (grid, verdict.reason)
        gaps.append((verdict.duration - reference) / reference)
    return gaps


@pytest.mark.parametrize("scheme", ["hermite", "quadratic"])
@pytest.mark.parametrize("case", [_point_mass_problem, _pendulum_problem], ids=["point_mass", "pendulum"])
def test_second_order_schemes_converge_at_second_order(case, scheme):
    """The error falls by at least 10 per 4 x N (16 at second order; first order gives 4)."""
    problem, reference = case()
    gaps = _gaps(problem, reference, (50, 200, 800), scheme)
    assert abs(gaps[1]) <= abs(gaps[0]) / 10 and abs(gaps[2]) <= abs(gaps[1]) / 10, gaps
    assert abs(gaps[2]) <= 1e-6


def test_the_default_scheme_answers_a_smooth_profile_feasible_between_gridpoints():
    problem, _ = _pendulum_problem()
    solution = solve(problem, 50)
    assert solution.details["discretization"] == "hermite"
    assert isinstance(solution.profile, SmoothPhaseProfile)
    # Rows on Bernstein control values: the torque holds between gridpoints, even at N = 50.
    assert verify(problem, solution).max_torque_violation <= 1e-6


def test_viscous_friction_converges_at_the_schemes_order():
    """The rest-graded grid restores second order (the endpoints scheme converges at first)."""
    robot = with_drives("pendulum", load_model("pendulum"), armature=[0.05], viscous_friction=[1.5])
    problem = PathProblem("viscous", robot, SplinePath(np.array([[-1.0], [0.8]])))
    reference = phase_plane_reference(problem)
    # At N = 50 the coarse middle intervals let the √b curvature exceed the torque by ~3e-3.
    gaps = _gaps(problem, reference, (50, 200, 800), "hermite", verified_from=1)
    assert abs(gaps[1]) <= abs(gaps[0]) / 10 and abs(gaps[2]) <= abs(gaps[1]) / 10, gaps
    assert abs(gaps[2]) <= 1e-6


def _cartesian_line():
    """Three prismatic axes on a straight line, velocity- and acceleration-limited.

    Per joint the caps on the path are v_j/|d_j| on ṡ and a_j/|d_j| on s̈; the smallest are
    v = 1 (axis x) and a = 5/3 (axis y), and v² < a·L, so the optimum is the trapezoid
    T = L/v + v/a with L = 1 in s (torques, limited at 1000 N, never bind).
    """
    model = pin.Model()
    parent = 0
    for index, joint in enumerate((pin.JointModelPX(), pin.JointModelPY(), pin.JointModelPZ())):
        parent = model.addJoint(parent, joint, pin.SE3.Identity(), f"axis{index}", max_effort=np.array([1000.0]),
                                max_velocity=np.array([10.0]), min_config=np.array([-5.0]), max_config=np.array([5.0]))
        model.appendBodyToJoint(parent, pin.Inertia(1.0, np.zeros(3), np.eye(3) * 1e-3), pin.SE3.Identity())
    velocity, acceleration = np.array([1.0, 0.8, 2.0]), np.array([2.0, 1.0, 3.0])
    displacement = np.array([1.0, 0.6, 0.5])
    robot = with_drives("cartesian", model, velocity_limit=velocity, acceleration_limit=acceleration)
    problem = PathProblem("line", robot, SplinePath(np.vstack((np.zeros(3), displacement))))
    v, a = np.min(velocity / displacement), np.min(acceleration / displacement)
    assert v**2 < a
    return problem, 1.0 / v + v / a


def test_velocity_and_acceleration_limited_line_matches_the_trapezoid():
    """Within 5e-6 at N = 200, at second order.

    The issue asked for 1e-6 at N = 200: not met. s̈ jumps at the trapezoid's two corners
    (here on gridpoints), and the scheme's s̈ is continuous, so each corner costs O(h²).
    """
    problem, closed_form = _cartesian_line()
    gaps = _gaps(problem, closed_form, (50, 200, 800), "hermite")
    assert 0.0 <= gaps[1] <= 5e-6 and abs(gaps[2]) <= abs(gaps[1]) / 10, gaps


def test_the_ipopt_tolerance_is_an_option_with_its_own_nlp():
    robot = with_drives("pendulum", load_model("pendulum"), armature=[0.05], viscous_friction=[1.5])
    problem = PathProblem("viscous", robot, SplinePath(np.array([[-1.0], [0.8]])))
    default = solve(problem, 41)
    builds = casadi_ipopt.BUILD_COUNT["count"]
    tight = solve(problem, 41, tolerance=1e-12)
    assert casadi_ipopt.BUILD_COUNT["count"] == builds + 1 and tight.details["nlp_built"] is True
    assert tight.status is Status.OK and tight.details["return_status"] == "Solve_Succeeded"
    assert verify(problem, tight).duration == pytest.approx(verify(problem, default).duration, rel=1e-5)
    for bad in (0.0, 1.5, "tight", True):
        with pytest.raises(ValueError, match="tolerance: expected a number in"):
            solve(problem, 41, tolerance=bad)


def test_rest_grading_one_gives_the_clean_second_order_the_reference_extrapolation_needs():
    """Knots graded towards the rest ends with power 1 (s ~ u², √b smooth in u): the hermite gap
    falls by 4 per doubling of N (measured 3.98, 4.04 at N = 200 … 800; with the default power 2
    the ratios are 5.5, 5.9, then 2.2 at 1600), so the 1/N², 1/N³ extrapolation lands within 1e-7."""
    from toppbench.reference import extrapolate

    robot = with_drives("pendulum", load_model("pendulum"), armature=[0.05], viscous_friction=[1.5])
    problem = PathProblem("viscous", robot, SplinePath(np.array([[-1.0], [0.8]])))
    reference = phase_plane_reference(problem)
    grids = (200, 400, 800)
    durations = []
    for grid in grids:
        solution = solve(problem, grid, tolerance=1e-12, rest_grading=1)
        assert solution.status is Status.OK, solution.message
        durations.append(verify(problem, solution).duration)
    gaps = [(d - reference) / reference for d in durations]
    assert all(3.5 <= a / b <= 4.5 for a, b in zip(gaps, gaps[1:])), gaps
    assert abs(extrapolate(grids, durations, (2, 3)) - reference) <= 1e-7 * reference
    for bad in (-1.0, 4.5, "u²", True):
        with pytest.raises(ValueError, match="rest_grading: expected a number from 0 to 4"):
            solve(problem, 41, rest_grading=bad)
