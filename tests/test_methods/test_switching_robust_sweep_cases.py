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
