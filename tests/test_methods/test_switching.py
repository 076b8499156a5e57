"""The faithful switching method against independent references."""

import dataclasses
import math

import numpy as np
import pytest

from oracle_solves import solve_switching, switching_loop
from reference import acceleration_bounds, gantry_model, phase_plane_reference
from toppbench.api import load_problem
from toppbench.methods import MethodOptions, Status, get_method
from toppbench.methods.phase_plane.integrator import BranchEvent, EventKind, StopKind
from toppbench.methods.switching import SwitchingMethod
from toppbench.robots import PathProblem, SplinePath, with_drives
from toppbench.robots.catalog import load_model
from toppbench.verify import verify

SWITCHING = get_method("switching")
# The constant-s̈ time law errs by O(knot spacing); the 1e-6 torque target needs a knot
# budget above the default one on the steeper of these problems.
PRECISE = MethodOptions(extra={"max_profile_knots": 4_000_000})


def solve(problem, options=PRECISE):
    return SWITCHING.solve(problem, options)


def assert_accepted(problem, solution, reference, gap=1e-6):
    assert solution.status is Status.OK, solution.message
    verdict = verify(problem, solution)
    assert verdict.success, verdict.reason
    assert verdict.max_torque_violation <= 1e-6
    assert abs(verdict.duration - reference) / reference <= gap
    # The dense profile reproduces the integrated duration.
    assert abs(solution.details["time_law_duration"] - solution.details["integrated_duration"]) <= 1e-7
    return verdict


@pytest.mark.parametrize("armature", [0.0, 0.5])
def test_point_mass_matches_closed_form(armature):
    robot = with_drives("point_mass", load_model("point_mass"), armature=[armature])
    problem = PathProblem("pm", robot, SplinePath(np.array([[-0.6], [0.4]])))
    # Bang-bang over L = 1 m with a = F / (m + armature): T = 2 sqrt(L / a).
    expected = 2.0 * np.sqrt(1.0 / (10.0 / (2.0 + armature)))
    solution = solve(problem)
    assert_accepted(problem, solution, expected)
    assert solution.details["switching_point"]["s"] == pytest.approx(0.5, abs=1e-9)


def test_pendulum_under_gravity_matches_phase_plane_reference():
    robot = with_drives("pendulum", load_model("pendulum"))
    problem = PathProblem("pendulum", robot, SplinePath(np.array([[-1.2], [1.0]])))
    assert_accepted(problem, solve(problem), phase_plane_reference(problem))


def test_determining_joint_changes_at_the_switching_point():
    # Accelerating upward is limited by the lift (it also carries gravity); decelerating is
    # limited by the slide. Straight path, so s̈ is constant on each branch: closed form.
    masses, limits, rise, run = (2.0, 1.0), (40.0, 5.0), 0.5, 0.5
    robot = with_drives("gantry", gantry_model(*masses, limits))
    problem = PathProblem("gantry", robot, SplinePath(np.array([[0.0, 0.0], [rise, run]])))
    gravity = (masses[0] + masses[1]) * 9.81
    accelerate = min((limits[0] - gravity) / ((masses[0] + masses[1]) * rise), limits[1] / (masses[1] * run))
    decelerate = min((limits[0] + gravity) / ((masses[0] + masses[1]) * rise), limits[1] / (masses[1] * run))
    s_switch = decelerate / (accelerate + decelerate)
    expected = np.sqrt(2 * s_switch / accelerate) + np.sqrt(2 * (1 - s_switch) / decelerate)
    solution = solve(problem)
    assert_accepted(problem, solution, expected)
    joints = [row["joint"] for row in solution.details["determining_joint"]]
    assert joints == ["lift", "slide"]
    assert solution.details["switching_point"]["s"] == pytest.approx(s_switch, abs=1e-9)
    assert expected == pytest.approx(phase_plane_reference(problem), rel=1e-9)  # the reference agrees


@pytest.mark.parametrize("robot_name, waypoints", [("pendulum", [[-1.0], [0.8]]), ("point_mass", [[-0.5], [0.5]])])
def test_viscous_friction_matches_phase_plane_reference(robot_name, waypoints):
    robot = with_drives(robot_name, load_model(robot_name), armature=[0.05], viscous_friction=[1.5])
    problem = PathProblem("viscous", robot, SplinePath(np.array(waypoints)))
    no_friction = PathProblem("dry", with_drives(robot_name, load_model(robot_name), armature=[0.05]), problem.path)
    verdict = assert_accepted(problem, solve(problem), phase_plane_reference(problem))
    # Friction resists acceleration more than it helps braking here: the motion is slower.
    assert verdict.duration > solve(no_friction).duration


def test_reaching_the_maximum_velocity_curve_fails_with_where():
    robot = with_drives("planar_2r", load_model("planar_2r"))
    problem = PathProblem("mvc", robot, SplinePath(np.array([[-1.0, 0.0], [0.0, 2.0], [1.0, 0.0]])))
    solution = solve(problem)
    assert solution.status is Status.FAILED
    assert solution.profile is None
    assert "maximum-velocity curve at s=" in solution.message
    # Independently: at the reported point the admissible interval of s̈ has (just) closed.
    s = float(solution.message.split("s=")[1].split()[0])
    sd = float(solution.message.split("path speed ")[1].rstrip(")"))
    lower, upper = acceleration_bounds(problem, s, sd)
    assert abs(upper - lower) <= 1e-6 * max(1.0, abs(upper))
    lower, upper = acceleration_bounds(problem, s, sd * 1.001)
    assert lower > upper  # slightly faster has no admissible acceleration at all


def test_gravity_above_a_limit_is_not_infeasible_where_acceleration_balances_it():
    """Through horizontal with 2.0 against 2.45 N·m of gravity: the old static check said infeasible."""
    robot = with_drives("pendulum", load_model("pendulum"), torque_limit=[2.0])
    problem = PathProblem("weak", robot, SplinePath(np.array([[0.0], [2.0]])))
    solution = solve(problem)
    assert solution.status is Status.OK, solution.message
    assert verify(problem, solution).success


def test_profile_error_estimate_is_honest_and_first_order():
    # The constant-s̈ profile of the SciPy oracle engine (the compiled one emits Hermite profiles).
    robot = with_drives("pendulum", load_model("pendulum"), armature=[0.05], viscous_friction=[1.5])
    problem = PathProblem("viscous", robot, SplinePath(np.array([[-1.0], [0.8]])))
    violations = []
    for knots in (100_000, 400_000):
        solution = solve_switching(problem, MethodOptions(extra={"max_profile_knots": knots}))
        verdict = verify(problem, solution)
        estimate = solution.details["profile_error_estimate"]
        assert verdict.max_torque_violation <= 1.5 * estimate
        assert verdict.max_torque_violation >= 0.5 * estimate  # and not a loose bound either
        violations.append(verdict.max_torque_violation)
    assert violations[1] == pytest.approx(violations[0] / 4, rel=0.2)  # four times the knots


class _StandInBranch:
    """The few attributes of a branch result the method reads after integrating (test double)."""

    def __init__(self, stop, s_range, events, speed_at_end):
        self.stop, self.s_range, self.events = stop, s_range, events
        self._speed_at_end = speed_at_end
        self.segments = [object()]
        self.curve = None

    def speed_at(self, s):
        return self._speed_at_end


class _StandInStop:
    kind = StopKind.MVC

    def __str__(self):
        return "reached the maximum-velocity curve at s=0.5"


class _StandInIntegrator:
    """Backward branch stopped on the MVC; forward branch ran to s = 1 without meeting it."""

    def __init__(self, fastest_speed_at_end):
        self.fastest_speed_at_end = fastest_speed_at_end

    def branch(self, start, direction, **_):
        if start[0] == 1.0:
            return _StandInBranch(_StandInStop(), (0.5, 1.0), [], math.nan)
        return _StandInBranch(None, (0.0, 1.0), [BranchEvent(EventKind.END, 1.0, self.fastest_speed_at_end)],
                              self.fastest_speed_at_end)


@pytest.mark.parametrize("loop", ["compiled", "oracle"])
def test_backward_branch_stopped_and_forward_not_meeting_is_a_status(loop):
    # The branch where the backward curve stopped on the MVC and the forward one reached s = 1
    # without meeting it once raised NameError (math was not imported); it is a status.
    problem = dataclasses.replace(load_problem({"name": "stand-in", "robot": {"name": "planar_2r"},
                                                "path": {"waypoints": [[0.0, 0.0], [0.3, 0.2]]}}),
                                  end_path_speed=2.0)
    def run(integrator):
        if loop == "oracle":
            return switching_loop(problem, integrator, MethodOptions())
        return SwitchingMethod()._solve_compiled(problem, integrator)

    unreachable = run(_StandInIntegrator(1.0))
    assert unreachable.status is Status.INFEASIBLE and "end path speed 2" in unreachable.message
    stopped = run(_StandInIntegrator(3.0))
    assert stopped.status is Status.FAILED and "without meeting" in stopped.message
