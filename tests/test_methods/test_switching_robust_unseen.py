"""switching-robust on fresh sweep paths it once failed (tuning seeds below 100 000 and the
many-waypoint seeds 200-219 of issue 30), one mechanism per test, each on one path.
"""

import numpy as np
import pytest

from toppbench.methods import MethodOptions, Status, get_method
from toppbench.methods.integration import engine_for
from toppbench.methods.switching_robust import MvcAnalysis
from toppbench.problem_file import problem_from_mapping
from toppbench.verify import verify


def sweep_problem(robot: str, seed: int, waypoints: int = 5):
    """The sweep's entry ``{robot}-s{seed}`` (``toppbench sweep ... --waypoints W``)."""
    return problem_from_mapping({"robot": {"name": robot},
                                 "path": {"random": {"seed": seed, "waypoints": waypoints, "range_fraction": 0.5}}},
                                ".", default_name=f"{robot}-s{seed}")


def solved_and_verified(problem):
    solution = get_method("switching-robust").solve(problem, MethodOptions())
    assert solution.status is Status.OK, solution.message
    verdict = verify(problem, solution)
    assert verdict.success, verdict.reason
    return solution


# z1-s90000 (s = 0.545), ur5-s90016 (s = 0.518): the MVC has a V at a singular point whose steep
# side rises by more than 5 % within one grid interval, so the grid's drop test took the
# interval for a discontinuity (rigid robots have none) and never looked for its singular point.
# The grid node taken as a "discontinuity point" is no switching point: on z1 the forward arc
# from it hit the MVC at once and no later point yielded a braking arc; on ur5 it crossed the MVC
# and the assembled profile broke shoulder_lift_joint by 1 %.
@pytest.mark.parametrize(("robot", "seed", "s_v"), [("z1", 90000, 0.545), ("ur5", 90016, 0.518)])
def test_the_steep_side_of_a_singular_v_is_its_singular_point_not_a_drop(robot, seed, s_v):
    problem = sweep_problem(robot, seed)
    integrator, _, _ = engine_for(problem, MethodOptions())
    points = MvcAnalysis(problem, 2000, 1e-6, table=integrator.table).switching_points()
    assert [p.kind for p in points if p.kind == "discontinuity"] == []  # rigid: the MVC is continuous
    assert any(p.kind == "singular" and abs(p.s - s_v) < 5e-4 for p in points)
    solved_and_verified(problem)
