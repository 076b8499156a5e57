"""switching-robust on velocity caps that cross the torque MVC and on acceleration limits (issue 18)."""

import numpy as np
import pytest

from toppbench.methods import MethodOptions, Status, get_method
from toppbench.methods.phase_plane.mvc import maximum_velocity_curve
from toppbench.methods.phase_plane.rows import RowCoefficients
from toppbench.methods.phase_plane.velocity_cap import velocity_cap
from toppbench.problem_file import problem_from_mapping
from toppbench.reference import extrapolate
from toppbench.verify import verify


def _planar(seed: int, velocity_limit) -> dict:
    return {"robot": {"name": "planar_2r", "velocity_limit": velocity_limit},
            "path": {"random": {"seed": seed, "waypoints": 5, "range_fraction": 0.5}}}


def _solve_verified(problem):
    solution = get_method("switching-robust").solve(problem, MethodOptions())
    verdict = verify(problem, solution)
    assert solution.status is Status.OK and verdict.success, (solution.message, verdict.reason)
    return solution, verdict


def test_velocity_cap_crossing_the_torque_mvc_six_times_matches_a_fine_grid_reference():
    problem = problem_from_mapping(_planar(0, [1.5, 2.5]))
    s = np.linspace(0.0, 1.0, 20001)
    torque_mvc = maximum_velocity_curve(RowCoefficients.of(problem.path_dynamics(s)), problem.torque_limit)
    side = np.sign(velocity_cap(problem, s) - torque_mvc)
    assert np.count_nonzero(side[1:] != side[:-1]) >= 4
    solution, verdict = _solve_verified(problem)
    kinds = [point["kind"] for point in solution.details["switching_points"]]
    # The cap is entered and left several times, and a braking arc ends on it.
    assert kinds.count("velocity cap (enter)") >= 3 and "velocity cap (leave)" in kinds and "velocity cap" in kinds
    assert verdict.max_velocity_violation <= 1e-9 and verdict.max_torque_violation <= 1e-7
    grids = (4000, 8000, 16000)
    reference = extrapolate(grids, [get_method("toppra").solve(problem, MethodOptions(grid=n)).duration for n in grids])
    # The reference is good to a few 1e-6 here, not to 1e-6: toppra does not converge like
    # c/N + d/N² on this path (successive differences fall by 1.73, not 2; extrapolating from
    # 5000/10000/20000 moves it by 1.6e-6 relative). Measured gap: 4.0e-6.
    assert abs(verdict.duration - reference) / reference <= 6e-6, (verdict.duration, reference)


@pytest.mark.parametrize("seed", [11])
def test_a_kink_of_the_cap_followed_by_a_stretch_it_falls_too_fast_to_ride(seed):
    # Past the kink (the joint that sets the cap changes) the cap falls faster than the arm can
    # brake for 1e-4 in s, less than the switching-point grid's spacing.
    solution, _ = _solve_verified(problem_from_mapping(_planar(seed, [1.5, 2.5])))
    assert "velocity cap" in [point["kind"] for point in solution.details["switching_points"]]


def test_urdf_velocity_limits_on_a_seven_dof_arm():
    problem = problem_from_mapping({"robot": {"name": "panda", "velocity_limit": "urdf"},
                                    "path": {"random": {"seed": 0, "waypoints": 5, "range_fraction": 0.5}}})
    solution, verdict = _solve_verified(problem)
    assert "velocity cap" in [point["kind"] for point in solution.details["switching_points"]]
    assert verdict.max_velocity_violation <= 1e-9


@pytest.mark.parametrize("velocity_limit", [None, "urdf"])
def test_acceleration_limits_on_a_six_dof_arm_are_held_to_1e_7(velocity_limit):
    robot = {"name": "ur5", "acceleration_limit": [5.0] * 6}
    if velocity_limit is not None:
        robot["velocity_limit"] = velocity_limit
    problem = problem_from_mapping({"robot": robot,
                                    "path": {"random": {"seed": 14, "waypoints": 5, "range_fraction": 0.5}}})
    solution, verdict = _solve_verified(problem)
    assert any(row["joint"].endswith("(acceleration)") for row in solution.details["determining_joint"])
    assert verdict.max_acceleration_violation <= 1e-7
    # Ten times denser in time than the verifier's default: the narrow stretches (next to a
    # rest at s = 1, across a waypoint) are sampled too.
    dense = verify(problem, solution, max_step=1e-4)
    assert dense.success
    assert dense.max_acceleration_violation <= 1e-7 and dense.max_torque_violation <= 1e-7
    assert dense.max_velocity_violation <= 1e-9


@pytest.mark.parametrize("robot, seed", [("ur10", 1), ("z1", 3)])
def test_a_switching_point_at_a_waypoint_kink_of_the_mvc(robot, seed):
    # With acceleration limits the MVC has a kink at a waypoint (s = 0.5), where the arcs switch
    # from braking to accelerating: found 5e-8 beside it, the braking arc held the wrong joint
    # there (ur10: 2.2e-7 over the limit) or met nothing (z1: failed).
    problem = problem_from_mapping({"robot": {"name": robot, "acceleration_limit": [5.0] * 6, "velocity_limit": "urdf"},
                                    "path": {"random": {"seed": seed, "waypoints": 5, "range_fraction": 0.5}}})
    solution, verdict = _solve_verified(problem)
    assert any(point["s"] == 0.5 for point in solution.details["switching_points"])
    assert verdict.max_acceleration_violation <= 1e-7
