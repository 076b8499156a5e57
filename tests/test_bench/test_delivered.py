"""The verifier on what a library hands its user (Solution.delivered) and its delivered_* columns."""

import math

import numpy as np

from toppbench.case import delivered_columns
from toppbench.methods import MethodOptions, Solution, Status, get_method
from toppbench.methods.delivered import DeliveredTrajectory
from toppbench.results import COLUMNS
from toppbench.robots import PathProblem, SplinePath, with_drives
from toppbench.robots.catalog import load_model
from toppbench.verify import verify, verify_delivered


def pendulum():
    robot = with_drives("pendulum", load_model("pendulum"))
    return PathProblem("pendulum", robot, SplinePath(np.array([[-1.0], [1.0]])))


def joint_motion(problem, profile):
    """The profile's own time law mapped to joint space, as a library would deliver it."""
    law = profile.time_law()

    def sample(times):
        s, sd, sdd = law.sample(times)
        tangent = problem.path.dq_ds(s)
        return (problem.path.q(s), tangent * sd[:, None],
                tangent * sdd[:, None] + problem.path.d2q_ds2(s) * (sd**2)[:, None])

    return DeliveredTrajectory("test", lambda: (law.duration, sample))


def test_a_delivered_copy_of_the_profile_gets_the_profiles_verdict():
    prob = pendulum()
    solution = get_method("toppra").solve(prob, MethodOptions(grid=300))
    profile, delivered = verify(prob, solution), verify_delivered(prob, joint_motion(prob, solution.profile))
    assert delivered.success == profile.success and delivered.samples >= 4000
    assert abs(delivered.max_torque_violation - profile.max_torque_violation) <= 1e-6
    assert delivered.boundary_error <= 1e-12


def test_a_library_that_raises_or_returns_nan_fails_with_the_reason():
    prob = pendulum()

    def broken():
        raise RuntimeError("no spline")

    failed = verify_delivered(prob, DeliveredTrajectory("lib", broken))
    assert not failed.success and "lib raised RuntimeError: no spline" in failed.reason
    nan = DeliveredTrajectory("lib", lambda: (1.0, lambda t: tuple(np.full((t.size, 1), np.nan) for _ in range(3))))
    verdict = verify_delivered(prob, nan)
    assert not verdict.success and "q is not finite" in verdict.reason and math.isnan(verdict.max_torque_violation)


def test_columns_are_empty_for_a_method_that_delivers_nothing():
    assert {"delivered_verified", "delivered_max_torque_violation", "delivered_message"} <= set(COLUMNS)
    assert delivered_columns(pendulum(), Solution(Status.OK)) == {}


def test_toppras_compute_trajectory_spline_is_judged_apart_from_its_profile():
    prob = pendulum()
    solution = get_method("toppra").solve(prob, MethodOptions(grid=1000))
    assert solution.delivered is not None and solution.delivered.library == "toppra compute_trajectory()"
    columns = delivered_columns(prob, solution)
    assert isinstance(columns["delivered_verified"], bool)
    assert abs(columns["delivered_duration"] - verify(prob, solution).duration) <= 1e-6


def test_the_report_counts_delivered_trajectories_apart_from_profiles():
    import pandas as pd

    from toppbench.report import delivered_section

    base = {column: None for column in COLUMNS}
    rows = pd.DataFrame([
        {**base, "problem": "a", "method": "toppra", "grid": "100", "repeat": 0, "verified": True,
         "delivered_verified": "False", "delivered_max_torque_violation": 0.2,
         "delivered_max_velocity_violation": 0.0, "delivered_max_acceleration_violation": 0.0},
        {**base, "problem": "b", "method": "toppra", "grid": "100", "repeat": 0, "verified": True,
         "delivered_verified": "True", "delivered_max_torque_violation": 1e-4,
         "delivered_max_velocity_violation": 0.0, "delivered_max_acceleration_violation": 0.0},
        {**base, "problem": "a", "method": "switching", "grid": "", "repeat": 0, "verified": True,
         "delivered_verified": None},
    ])
    table = "\n".join(delivered_section(rows))
    assert "| toppra N=100 | 2 | 2 | 1 | 1 | 0.2 |" in table and "switching" not in table
    assert "No method in these rows delivers one." in "\n".join(delivered_section(rows.iloc[2:]))
