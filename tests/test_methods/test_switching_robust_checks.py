"""switching-robust's own checks against the verifier: right at s̈ jumps, and its `ok` ⇔ accepted."""

import numpy as np
import pytest

from reference import gantry_model
from toppbench.methods import MethodOptions, Status, get_method
from toppbench.robots import PathProblem, SplinePath, with_drives
from toppbench.verify import verify

GRAVITY = 9.81


def gantry_line(masses, limits, rise, run):
    """A lift (z, under gravity) carrying a slide (x) on the straight line to (rise, run), and the
    closed-form rest-to-rest optimum: constant s̈ on both branches, the switch where they meet.
    Returns the problem, the optimal duration, s at the switch and the joint determining each branch."""
    robot = with_drives("gantry", gantry_model(*masses, limits))
    problem = PathProblem("gantry", robot, SplinePath(np.array([[0.0, 0.0], [rise, run]])))
    total = masses[0] + masses[1]
    lift_up, lift_down = (limits[0] - total * GRAVITY) / (total * abs(rise)), (limits[0] + total * GRAVITY) / (total * abs(rise))
    if rise < 0:
        lift_up, lift_down = lift_down, lift_up
    slide = limits[1] / (masses[1] * abs(run))
    accelerate, decelerate = min(lift_up, slide), min(lift_down, slide)
    s_switch = decelerate / (accelerate + decelerate)
    duration = np.sqrt(2 * s_switch / accelerate) + np.sqrt(2 * (1 - s_switch) / decelerate)
    joints = ["lift" if lift_up < slide else "slide", "lift" if lift_down < slide else "slide"]
    return problem, duration, s_switch, joints


# Accelerating and braking limited by different joints (the lift carries gravity: the
# determining joint changes at the switch), or by one joint (lift, lift and slide, slide at
# s = 0.5): with the SciPy engine each of these but the first was called `failed` at the
# switch, an s̈ spike on the few-ulp interval between the two branches' end knots.
CASES = [((2.0, 1.0), (40.0, 5.0), 0.5, 0.5),
         ((2.2405399916753885, 0.9390811235187306), (37.560640432406245, 19.52228494579543), -0.4031975539662487,
          0.3825874018309031),
         ((2.9130785520934386, 1.5622171560308624), (78.95120018412739, 11.809688266244073), 0.4119180859737739,
          0.14669427495396264),
         ((2.9995075707129955, 0.7154554195215284), (98.55980293096874, 17.861609517058852), -0.8939406502831564,
          0.6294638402702127),
         ((2.729277676112893, 1.377744409836362), (101.51710037739558, 15.918986173678695), -0.9393079846750576,
          0.7362685860900612)]


@pytest.mark.parametrize("engine", ["compiled", "numpy"])
@pytest.mark.parametrize("masses, limits, rise, run", CASES)
def test_bang_bang_with_a_determining_joint_change_is_ok_and_exact(engine, masses, limits, rise, run):
    problem, expected, s_switch, expected_joints = gantry_line(masses, limits, rise, run)
    solution = get_method("switching-robust").solve(problem, MethodOptions(extra={"engine": engine}))
    assert solution.status is Status.OK, solution.message
    verdict = verify(problem, solution)
    assert verdict.success, verdict.reason
    assert verdict.duration == pytest.approx(expected, rel=1e-9)
    joints = [row["joint"] for row in solution.details["determining_joint"]]
    assert [joints[0], joints[-1]] == expected_joints
    faithful = get_method("switching").solve(problem, MethodOptions())
    assert faithful.status is Status.OK
    assert solution.duration == pytest.approx(faithful.duration, rel=1e-9)
