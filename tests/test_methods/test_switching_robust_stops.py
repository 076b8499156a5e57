"""switching-robust on paths that stop in the middle (dq/ds = 0 on every joint at once).

The references are independent of the method: closed forms for a point mass under an
acceleration limit (at a stop the joint is at rest, so the motion is a chain of rest-to-rest
moves of 2·sqrt(L/a) each), the CasADi transcription for an arm with torque limits, and the
speed at a stop from Pinocchio's inverse dynamics.
"""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from oracle_solves import solve_switching_robust
from toppbench.methods import MethodOptions, Status, get_method
from toppbench.methods.phase_plane.stops import path_stops
from toppbench.methods.phase_plane.table import PathTable
from toppbench.problem_file import problem_from_mapping
from toppbench.verify import verify

ROBUST = get_method("switching-robust")
ACCELERATION = 4.0


def point_mass(waypoints, acceleration=ACCELERATION):
    """A unit point mass whose loose torque limit never binds: only the acceleration limit does."""
    return problem_from_mapping({"robot": {"name": "point_mass", "acceleration_limit": [acceleration],
                                           "torque_limit": [1e3]},
                                 "path": {"waypoints": [[w] for w in waypoints]}})


def accepted(problem, solution):
    assert solution.status is Status.OK, solution.message
    verdict = verify(problem, solution)
    assert verdict.success, verdict.reason
    return verdict


def stops_used(solution):
    return [point for point in solution.details["switching_points"] if point["kind"] == "stop"]


def rest_to_rest(lengths, acceleration=ACCELERATION):
    """Duration of consecutive rest-to-rest moves of the given lengths under |q̈| <= a."""
    return sum(2.0 * math.sqrt(abs(length) / acceleration) for length in lengths)


@pytest.mark.parametrize("waypoints", [[0.0, 0.5, 0.0], [0.0, 0.5, 0.5, 0.0], [0.2, -0.6, 0.2]],
                         ids=["parabola", "repeated", "backwards"])
def test_out_and_back_under_an_acceleration_limit_takes_four_sqrt_d_over_a(waypoints):
    problem = point_mass(waypoints)
    d = abs(waypoints[1] - waypoints[0])
    solution = ROBUST.solve(problem, MethodOptions())
    verdict = accepted(problem, solution)
    exact = 4.0 * math.sqrt(d / ACCELERATION)
    assert abs(verdict.duration - exact) <= 1e-6 * exact
    assert verdict.max_acceleration_violation <= 1e-7
    # The turn-around is a stop at s = 1/2, passed at the speed where q̈ = q'' ṡ² = -a (q'' = -8 d).
    (stop,) = stops_used(solution)
    assert abs(stop["s"] - 0.5) <= 1e-12
    assert abs(stop["path_velocity"] - math.sqrt(ACCELERATION / (8.0 * d))) <= 1e-9


def test_stops_between_the_knots_and_a_stop_passed_through():
    # A spline that turns around twice, neither time at a knot: three rest-to-rest moves.
    problem = point_mass([0.0, 0.3, 0.5, 0.2, 0.0])
    path = problem.path
    tangent = lambda s: float(path.dq_ds(np.array([s]))[0, 0])  # noqa: E731
    turns = [brentq(tangent, 0.3, 0.6, xtol=1e-15), brentq(tangent, 0.8, 0.999, xtol=1e-15)]
    q = [0.0] + [float(path.q(np.array([s]))[0, 0]) for s in turns] + [0.0]
    solution = ROBUST.solve(problem, MethodOptions())
    verdict = accepted(problem, solution)
    exact = rest_to_rest(np.diff(q))
    assert abs(verdict.duration - exact) <= 1e-6 * exact
    assert np.allclose([p["s"] for p in stops_used(solution)], turns, atol=1e-10)
    # A repeated waypoint on the way (0 -> 0.3, rest, -> 0.8): the joint stops there.
    problem = point_mass([0.0, 0.3, 0.3, 0.8])
    verdict = accepted(problem, ROBUST.solve(problem, MethodOptions()))
    exact = rest_to_rest([0.3, 0.5])
    assert abs(verdict.duration - exact) <= 1e-6 * exact


def test_stops_are_found_exactly_and_only_where_every_joint_is_at_rest():
    def stops(spec):
        problem = problem_from_mapping(spec)
        return path_stops(PathTable.build(problem), problem.path)

    # One joint out and back, the other fixed: a stop at 1/2.
    assert np.array_equal(stops({"robot": {"name": "planar_2r"},
                                 "path": {"waypoints": [[0.0, 0.5], [1.0, 0.5], [0.0, 0.5]]}}), [0.5])
    # Both out and back, but turning at different s: no stop.
    assert stops({"robot": {"name": "planar_2r"},
                  "path": {"waypoints": [[0.0, 0.5], [1.0, 0.0], [0.0, 0.4], [0.2, 0.0]]}}).size == 0
    assert stops({"robot": {"name": "ur5"}, "path": {"random": {"seed": 0}}}).size == 0


def casadi_extrapolated(problem, grids=(1000, 2000, 4000)):
    """CasADi (second-order transcription, verified feasible, so never below the optimum) at N,
    2N, 4N, Richardson-extrapolated with the order measured from the three."""
    durations = []
    for grid in grids:
        solution = get_method("casadi").solve(problem, MethodOptions(grid=grid))
        assert verify(problem, solution).success
        durations.append(solution.duration)
    t1, t2, t3 = durations
    ratio = (t1 - t2) / (t2 - t3)
    assert 3.0 <= ratio <= 5.0, f"not converging at second order: {durations}"
    return t3 - (t2 - t3) / (ratio - 1.0), t3


def test_one_joint_out_and_back_on_an_arm_with_torque_limits():
    problem = problem_from_mapping({"robot": {"name": "planar_2r"},
                                    "path": {"waypoints": [[0.0, 0.5], [1.0, 0.5], [0.0, 0.5]]}})
    solution = ROBUST.solve(problem, MethodOptions())
    verdict = accepted(problem, solution)
    assert verdict.max_torque_violation <= 1e-7
    assert [p["s"] for p in stops_used(solution)] == [0.5]
    reference, finest = casadi_extrapolated(problem)
    assert verdict.duration <= finest * (1 + 1e-9)
    assert abs(verdict.duration - reference) <= 1e-6 * reference


def test_shoulder_out_and_back_on_a_six_dof_arm_against_gravity():
    problem = problem_from_mapping({"robot": {"name": "ur5"}, "path": {"waypoints": [
        [0.0, -1.0, 1.0, 0.0, 0.5, 0.0], [0.0, -0.3, 1.0, 0.0, 0.5, 0.0], [0.0, -1.0, 1.0, 0.0, 0.5, 0.0]]}})
    solution = ROBUST.solve(problem, MethodOptions())
    verdict = accepted(problem, solution)
    assert verdict.max_torque_violation <= 1e-7
    assert len(stops_used(solution)) == 1
    casadi = get_method("casadi").solve(problem, MethodOptions(grid=2000))
    assert verify(problem, casadi).success
    # The feasible transcription is an upper bound, within 1e-6 at N = 2000.
    assert 0.0 <= casadi.duration - verdict.duration <= 1e-6 * verdict.duration


def test_repeated_waypoint_on_an_arm_passes_the_stop_at_the_slower_side():
    # d²q/ds² jumps at the stop: the speed there is bounded by the torques of both sides,
    # here from Pinocchio: at rest in joint space τ = g(q) + M(q) q''(s*±) ṡ².
    problem = problem_from_mapping({"robot": {"name": "planar_2r"}, "path": {"waypoints": [
        [0.0, 0.5], [1.0, 0.0], [1.0, 0.0], [0.2, 1.0]]}})
    solution = ROBUST.solve(problem, MethodOptions())
    verdict = accepted(problem, solution)
    assert verdict.max_torque_violation <= 1e-7
    (stop,) = stops_used(solution)
    assert stop["s"] == 0.5
    robot, path = problem.robot, problem.path
    q, zero = path.q(np.array([0.5]))[0], np.zeros(2)
    gravity = robot.inverse_dynamics(q[None], zero[None], zero[None])[0]
    bounds = []
    for side in (-1.0, 1.0):
        curvature = path.d2q_ds2(np.array([0.5 + side * 1e-12]))[0]
        per_unit = robot.inverse_dynamics(q[None], zero[None], curvature[None])[0] - gravity
        for j in range(2):
            # |g_j + per_unit_j b| <= τ_j: the largest b >= 0.
            if per_unit[j] != 0.0:
                bounds.append((np.sign(per_unit[j]) * robot.torque_limit[j] - gravity[j]) / per_unit[j])
    expected = math.sqrt(min(bounds))
    assert abs(stop["path_velocity"] - expected) <= 1e-9 * expected


def test_a_stop_at_an_end_of_the_path_is_a_failure_that_names_it():
    solution = ROBUST.solve(point_mass([0.0, 0.0, 0.5]), MethodOptions())
    assert solution.status is Status.FAILED
    assert "stops" in solution.message and "s=0" in solution.message


@pytest.mark.parametrize("waypoints", [[0.0, 0.5, 0.0], [0.0, 0.5, 0.5, 0.0]], ids=["parabola", "repeated"])
def test_out_and_back_with_velocity_and_acceleration_limits_is_two_trapezoids(waypoints):
    d, velocity = 0.5, 0.8
    problem = problem_from_mapping({"robot": {"name": "point_mass", "acceleration_limit": [ACCELERATION],
                                              "velocity_limit": [velocity], "torque_limit": [1e3]},
                                    "path": {"waypoints": [[w] for w in waypoints]}})
    verdict = accepted(problem, ROBUST.solve(problem, MethodOptions()))
    assert d > velocity**2 / ACCELERATION  # each half reaches the cap: a trapezoid
    exact = 2.0 * (d / velocity + velocity / ACCELERATION)
    assert abs(verdict.duration - exact) <= 1e-6 * exact


def test_the_scipy_engine_fails_on_a_stop_naming_it():
    # The SciPy oracle does not handle stops: a failure, never a wrong `ok`.
    solution = solve_switching_robust(point_mass([0.0, 0.5, 0.0]))
    assert solution.status is Status.FAILED and solution.details["engine"] == "numpy"
    assert "stops" in solution.message and "s=0.5" in solution.message


@pytest.mark.parametrize(("waypoints", "velocity"), [([0.0, 0.4, 0.4, -0.1], 0.8), ([0.0, 0.2, 0.2, -0.4], 0.5)],
                         ids=["shorter-first", "longer-second"])
def test_velocity_cap_ridden_into_a_stop_whose_speed_the_far_side_sets(waypoints, velocity):
    # Both halves reach the cap; the stop's speed comes from the second half (the larger
    # d²q/ds²), so the braking arc from the stop rises steeply right next to it before it meets
    # the cap slide. The slide's knots used to be 5e-5 apart up to 1e-6 from the stop, where the
    # cap grows like 1/d: its Hermite dipped below zero there and the arc "met" it off the
    # profile ("no switching point … yields a braking arc that meets the profile"); the sweep
    # with every limit type failed 18 of 50 repeat paths so.
    problem = problem_from_mapping({"robot": {"name": "point_mass", "acceleration_limit": [ACCELERATION],
                                              "velocity_limit": [velocity], "torque_limit": [1e3]},
                                    "path": {"waypoints": [[w] for w in waypoints]}})
    verdict = accepted(problem, ROBUST.solve(problem, MethodOptions()))
    lengths = [abs(waypoints[1] - waypoints[0]), abs(waypoints[3] - waypoints[2])]
    assert min(lengths) > velocity**2 / ACCELERATION  # each half is a trapezoid
    exact = sum(length / velocity + velocity / ACCELERATION for length in lengths)
    assert abs(verdict.duration - exact) <= 1e-6 * exact
    assert verdict.max_acceleration_violation <= 1e-7 and verdict.max_velocity_violation <= 1e-7


def test_wrist_out_and_back_of_a_few_degrees_runs_on_the_compiled_engine():
    # panda-s10-out_and_back of results/sweeps/sweep-ur5-panda-50-out_and_back.toml: the last
    # joint goes 0.186 rad out and back. Its inertia terms (inverse dynamics less gravity) are
    # ~5e-3 against a gravity torque of ~20 N·m, and their round-off (~1e-14) missed a 1e-12
    # test relative to their own size: the table was never built, and the SciPy engine, which
    # cannot pass a stop, answered `failed`.
    problem = problem_from_mapping({"robot": {"name": "panda"}, "path": {"waypoints": [
        [1.321174, -0.515299, 0.951603, -2.097228, 0.037099, 1.181208, 0.547695],
        [1.321174, -0.515299, 0.951603, -2.097228, 0.037099, 1.181208, 0.733891],
        [1.321174, -0.515299, 0.951603, -2.097228, 0.037099, 1.181208, 0.547695]]}})
    solution = ROBUST.solve(problem, MethodOptions())
    verdict = accepted(problem, solution)
    assert solution.details["engine"] == "compiled"
    assert verdict.max_torque_violation <= 1e-7
    assert [p["s"] for p in stops_used(solution)] == [0.5]
    casadi = get_method("casadi").solve(problem, MethodOptions(grid=2000))
    assert verify(problem, casadi).success
    # The feasible transcription is an upper bound, within 1e-6 at N = 2000.
    assert 0.0 <= casadi.duration - verdict.duration <= 1e-6 * verdict.duration
