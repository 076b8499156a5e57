"""Joint velocity and acceleration limits in every method, the problem file and the verifier."""

import numpy as np
import pytest

from toppbench.methods import MethodOptions, PhaseProfile, Status, get_method
from toppbench.problem_file import ProblemError, problem_from_mapping
from toppbench.verify import verify

CAPPED = {"robot": {"name": "point_mass", "velocity_limit": [1.0], "acceleration_limit": [4.0]},
          "path": {"waypoints": [[-0.5], [0.5]]}}


def test_point_mass_with_a_velocity_cap_matches_the_closed_form():
    problem = problem_from_mapping(CAPPED)
    v, a, length = 1.0, 4.0, 1.0  # acceleration 4 < F/m = 5: the acceleration limit binds
    assert v**2 < a * length
    closed_form = length / v + v / a
    bounds = {"switching-robust": 1e-9, "casadi": 1e-6, "toppra": 1e-6}
    for method, tolerance in bounds.items():
        grids = (None,) if method == "switching-robust" else (100, 1000)
        for grid in grids:
            solution = get_method(method).solve(problem, MethodOptions(grid=grid))
            verdict = verify(problem, solution)
            assert verdict.success, (method, grid, verdict.reason)
            # The cap and the acceleration bound are constant: the grids hold the optimum up to
            # the intervals where the phases change, O(1/N²); the integration method is exact.
            allowed = tolerance if grid is None else 2.0 / grid**2 + 1e-6
            assert abs(verdict.duration - closed_form) / closed_form <= allowed, (method, grid, verdict.duration)
    assert get_method("switching").solve(problem, MethodOptions()).status is Status.UNSUPPORTED


def test_two_dof_arm_where_velocity_cap_and_torque_mvc_cross():
    problem = problem_from_mapping({"robot": {"name": "planar_2r", "velocity_limit": [2.0, 3.0]},
                                    "path": {"random": {"seed": 1}}})
    solution = get_method("switching-robust").solve(problem, MethodOptions())
    verdict = verify(problem, solution)
    assert solution.status is Status.OK and verdict.success, (solution.message, verdict.reason)
    kinds = {p["kind"] for p in solution.details["switching_points"]}
    assert "velocity cap (enter)" in kinds and kinds - {"velocity cap (enter)"}  # cap and torque MVC both bind
    t1, t2, t3 = (get_method("toppra").solve(problem, MethodOptions(grid=n)).duration for n in (4000, 8000, 16000))
    reference = (4 * (2 * t3 - t2) - (2 * t2 - t1)) / 3
    assert abs(verdict.duration - reference) / reference <= 1e-4
    assert verdict.max_velocity_violation <= 1e-5 and verdict.max_torque_violation <= 1e-5


def test_verifier_reports_each_limit_type_separately():
    problem = problem_from_mapping(CAPPED)
    # Bang-bang at the acceleration limit with no cruise: the peak speed sqrt(a L) = 2 > v = 1.
    s = np.linspace(0.0, 1.0, 201)
    too_fast = PhaseProfile(s, np.sqrt(2 * 4.0 * np.minimum(s, 1 - s)))
    verdict = verify(problem, too_fast)
    assert not verdict.success and "velocity violation" in verdict.reason
    assert verdict.max_velocity_violation == pytest.approx(1.0, rel=1e-3)  # |q̇| reaches 2 × the limit
    assert verdict.max_acceleration_violation <= 1e-9 and verdict.max_torque_violation <= 1e-9
    faster = PhaseProfile(s, np.sqrt(2 * 4.4 * np.minimum(s, 1 - s)))
    assert verify(problem, faster).max_acceleration_violation == pytest.approx(0.1, rel=1e-6)


def test_problem_file_limits():
    urdf = problem_from_mapping({"robot": {"name": "ur5", "velocity_limit": "urdf"}, "path": {"random": {"seed": 0}}})
    assert np.allclose(urdf.robot.velocity_limit, urdf.robot.model.velocityLimit)
    with pytest.raises(ProblemError, match="robot.velocity_limit\\[1\\]: expected a value >= 0.001, got 0"):
        problem_from_mapping({"robot": {"name": "planar_2r", "velocity_limit": [1.0, 0.0]},
                              "path": {"waypoints": [[0.0, 0.0], [1.0, 1.0]]}})
    with pytest.raises(ProblemError, match="robot.acceleration_limit: expected 2 values"):
        problem_from_mapping({"robot": {"name": "planar_2r", "acceleration_limit": [1.0, 2.0, 3.0]},
                              "path": {"waypoints": [[0.0, 0.0], [1.0, 1.0]]}})
