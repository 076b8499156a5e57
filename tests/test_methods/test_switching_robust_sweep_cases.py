"""switching-robust on random rigid paths of the 1000-path UR5 + panda sweep that it once failed.

Both forward branches run into a zero-inertia point of the determining joint (its coefficient of
s̈ changes sign) with that joint at its limit and s̈ finite: a singular point the branch passes
through. The step onto the event used to integrate s̈ = 0/0 there, land far off, hold the joint at
the opposite limit and shrink the step to nothing ("step size underflow"). The problems are the
sweep's own entries (results/sweeps/sweep-ur5-panda-500.toml); the verifier judges the answer.
"""

import pytest

from toppbench.methods import MethodOptions, Status, get_method
from toppbench.problem_file import problem_from_mapping
from toppbench.verify import verify


def sweep_problem(robot: str, seed: int):
    """The sweep's entry ``{robot}-s{seed}`` (see the sweep file's [[problems]])."""
    return problem_from_mapping({"robot": {"name": robot},
                                 "path": {"random": {"seed": seed, "waypoints": 5, "range_fraction": 0.5}}},
                                ".", default_name=f"{robot}-s{seed}")


# panda-s70, panda-s143: the forward branch through the singular point underflowed; ur5-s132:
# after it the row whose inertia had vanished "crossed its limit" inside the zero-inertia band
# (its s̈ term ~ 0) and ended the branch as if at the MVC; ur5-s55: the knot at such a point
# took its slope from that row (0/0) and the self-check rejected a profile the verifier accepts.
@pytest.mark.parametrize(("robot", "seed"), [("panda", 70), ("panda", 143), ("ur5", 132), ("ur5", 55)])
def test_branch_through_zero_inertia_point_is_verified(robot, seed):
    problem = sweep_problem(robot, seed)
    solution = get_method("switching-robust").solve(problem, MethodOptions())
    assert solution.status is Status.OK, solution.message
    verdict = verify(problem, solution)
    assert verdict.success, verdict.reason


def casadi_bound(problem, solution, spread):
    """The CasADi transcription at N = 1000, verified feasible: above the optimum by at most its
    discretisation error, ``spread`` relative (on panda-s383 N = 1000, 2000, 4000 give 1.28e-5,
    4.2e-6, 1.7e-6 above the answer, converging on it; ur5-s103 7.3e-6, ur5-s409 7.0e-6 at 1000)."""
    casadi = get_method("casadi").solve(problem, MethodOptions(grid=1000))
    assert verify(problem, casadi).success
    assert 0.0 <= casadi.duration - solution.duration <= spread * solution.duration


# panda-s383: the forward branch rides joint 6 at its limit into a zero of its inertia on the MVC;
# just before it, joint 3 "reached its limit" judged with joint 6's s̈ (0/0 noise there) and took
# over with s̈ = +0.47 instead of -1.77: the profile exceeded joint 1 by 25 %. ur5-s103: the
# forward branch stops on the MVC exactly where the final branch passes it (a singular point).
@pytest.mark.parametrize(("robot", "seed"), [("panda", 383), ("ur5", 103)])
def test_no_hand_over_on_the_noise_next_to_a_zero_inertia_point(robot, seed):
    problem = sweep_problem(robot, seed)
    solution = get_method("switching-robust").solve(problem, MethodOptions())
    assert solution.status is Status.OK, solution.message
    verdict = verify(problem, solution)
    assert verdict.success, verdict.reason
    assert verdict.max_torque_violation <= 1e-7
    casadi_bound(problem, verdict, 2e-5)


# ur5-s409: the step up to an event was accepted on the Dormand-Prince estimate alone, and the
# cubic on its halves exceeded the torque limit by 1.3e-7 (the profile control holds 2e-8).
# panda-s77 with drives: a braking arc running 2e-10 under the previous one "met" the profile
# where it had not (the event location crept along the flat side of g): the junction's b was
# off the arc's own trajectory, 1.1e-7 over the limit.
# CasADi's spread with drives (viscous friction, which toppra does not model) is wider: above the
# answer by 1.7e-5 at N = 1000 and 3.0e-5 at N = 2000 on panda-s77.
@pytest.mark.parametrize(("robot", "spread"), [({"name": "ur5"}, 2e-5),
                                               ({"name": "panda", "armature": 0.05, "viscous_friction": 0.5}, 5e-5)],
                         ids=["ur5-s409", "panda-s77-drives"])
def test_every_interval_holds_the_profile_tolerance(robot, spread):
    seed = 409 if robot["name"] == "ur5" else 77
    problem = problem_from_mapping({"robot": robot,
                                    "path": {"random": {"seed": seed, "waypoints": 5, "range_fraction": 0.5}}},
                                   ".", default_name=f"{robot['name']}-s{seed}")
    solution = get_method("switching-robust").solve(problem, MethodOptions())
    assert solution.status is Status.OK, solution.message
    verdict = verify(problem, solution)
    assert verdict.success, verdict.reason
    assert verdict.max_torque_violation <= 1e-7
    casadi_bound(problem, verdict, spread)
