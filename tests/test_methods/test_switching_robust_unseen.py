"""switching-robust on fresh sweep paths it once failed (tuning seeds below 100 000 and the
many-waypoint seeds 200-219 of issue 30), one mechanism per test, each on one path.
"""

import numpy as np
import pytest
from test_switching_robust_sweep_cases import solved_and_verified, sweep_problem

from toppbench.methods import MethodOptions, Status, get_method
from toppbench.methods.phase_plane.integrator import StopKind, engine_for
from toppbench.methods.phase_plane.switching_points import MvcAnalysis, PointKind
from toppbench.methods.phase_plane.velocity_cap import velocity_cap
from toppbench.problem_file import problem_from_mapping
from toppbench.verify import verify


# z1-s90000 (s = 0.545), ur5-s90016 (s = 0.518): the MVC has a V at a singular point whose steep
# side rises by more than 5 % within one grid interval, so the grid's drop test took the
# interval for a discontinuity (rigid robots have none) and never looked for its singular point.
# The grid node taken as a "discontinuity point" is no switching point: on z1 the forward arc
# from it hit the MVC at once and no later point yielded a braking arc; on ur5 it crossed the MVC
# and the assembled profile broke shoulder_lift_joint by 1 %.
@pytest.mark.parametrize(("robot", "seed", "s_v"), [("z1", 90000, 0.545), ("ur5", 90016, 0.518)])
def test_the_steep_side_of_a_singular_v_is_its_singular_point_not_a_drop(robot, seed, s_v):
    problem = sweep_problem(robot, seed)
    integrator, _ = engine_for(problem, MethodOptions())
    points = MvcAnalysis(problem, 2000, 1e-6, table=integrator.table).switching_points()
    assert [p.kind for p in points if p.kind == "discontinuity"] == []  # rigid: the MVC is continuous
    assert any(p.kind == "singular" and abs(p.s - s_v) < 5e-4 for p in points)
    solved_and_verified(problem)


def switching_points(problem):
    integrator, _ = engine_for(problem, MethodOptions())
    return integrator.table, MvcAnalysis(problem, 2000, 1e-6, table=integrator.table).switching_points()


# ur5-s210 with 40 waypoints: the grid interval [0.3585, 0.359] holds a singular point (s* =
# 0.358535) and, beside it, the waypoint 14/39 where Δ turns from + to −. The tangent search
# beside s* took Δ's root, 9e-8 before the waypoint (Δ's central differences smear its kink);
# the forward arc from there hit the MVC at once and no later point yielded a braking arc.
def test_a_waypoint_beside_a_singular_point_is_the_tangent_point():
    problem = sweep_problem("ur5", 210, waypoints=40)
    table, points = switching_points(problem)
    waypoint = float(table.breakpoints[np.argmin(np.abs(table.breakpoints - 14 / 39))])
    assert any(p.kind == "singular" and waypoint - 5e-4 < p.s < waypoint for p in points)
    assert any(p.kind == "tangent" and p.s == waypoint for p in points)
    solved_and_verified(problem)


# ur5-s205 with 40 waypoints: between 0.5550 and 0.5565 the MVC falls from a narrow peak by 40 %
# within a grid interval; the drop test took it for a discontinuity (which only Coulomb friction
# changing sign makes) and its grid node for a switching point. The forward arc from that node
# ran outside joint 0's limit from its first step (L > U all along, the row already past its
# limit at the start, so no crossing was seen) and ended far above the MVC, where no switching
# point yields a braking arc; on ur5-s204 with 20 waypoints such an arc broke a limit by 190 %.
@pytest.mark.parametrize(("seed", "waypoints"), [(205, 40), (204, 20)])
def test_without_coulomb_friction_no_steep_stretch_of_the_mvc_is_a_discontinuity(seed, waypoints):
    problem = sweep_problem("ur5", seed, waypoints=waypoints)
    _, points = switching_points(problem)
    assert [p.s for p in points if p.kind == "discontinuity"] == []
    solved_and_verified(problem)


# ur5-s95089: in the grid interval [0.968, 0.9685] Δ turns + → − at 0.96803, jumps back to +
# at 0.96809 (the MVC's bounding pair of rows changes, a kink of the MVC) and turns again at
# 0.96831. The grid sees one turn and its root finding finds the first; the forward arc from it
# reached the MVC at the kink, and the switching point it needs, the third, was no candidate.
def test_the_turn_the_grid_misses_after_a_forward_stop_is_found_on_a_finer_scan():
    problem = sweep_problem("ur5", 95089)
    _, points = switching_points(problem)
    tangents = [p.s for p in points if p.kind == "tangent" and 0.968 <= p.s <= 0.9685]
    assert len(tangents) == 1 and tangents[0] < 0.96809
    solution = get_method("switching-robust").solve(problem, MethodOptions())
    assert solution.status is Status.OK, solution.message
    assert verify(problem, solution).success
    used = solution.details["switching_points"][-1]
    assert used["kind"] == "tangent" and 0.96805 < used["reached_mvc_at"] < used["s"] < 0.9684


# talos_arm (example-robot-data, URDF torque limits), 5 random waypoints of seed 5001: the presolve
# passes it (the MVC stays above 0.38), but the fastest motion through the singular point s* =
# 0.1445 on the MVC slows down along arm_left_2_joint's bound (s̈ < 0 at every speed below 0.5
# there) and comes to rest at s = 0.42985. Next to rest t' = 1/ṡ grows without bound; the steps
# shrank to nothing before one carried ṡ² below 0, and the method said `failed: step size
# underflow`. No motion is faster than that branch: the problem is infeasible there (casadi at
# N = 1000 and 2000 and toppra at N = 8000 say so too, issue 30).
def test_a_fastest_branch_that_comes_to_rest_is_infeasible_with_where():
    import example_robot_data

    urdf = example_robot_data.load("talos_arm").urdf
    problem = problem_from_mapping({"robot": {"urdf": urdf},
                                    "path": {"random": {"seed": 5001, "waypoints": 5, "range_fraction": 0.5}}}, "/")
    integrator, feasibility = engine_for(problem, MethodOptions())
    assert feasibility.feasible  # the method's own finding, not the presolve's
    start = 0.144491, float(MvcAnalysis(problem, 2000, 1e-6, table=integrator.table).at(0.144491)[0])
    branch = integrator.branch(start, 1, start_tolerance=1e-7)
    assert branch.stop.kind == "stall" and abs(branch.stop.s - 0.42985) < 1e-4, branch.stop
    solution = get_method("switching-robust").solve(problem, MethodOptions())
    assert solution.status is Status.INFEASIBLE, solution.message
    record = solution.details["infeasible"]
    assert record["obstruction"] == "path" and abs(record["s"] - 0.42985) < 1e-4
    assert record["limits"] == ["arm_left_2_joint"]


# ur10-s200043 (held out once, looked at since: now a tuning case): left of the singular point s* =
# 0.550663 of shoulder_pan_joint the MVC runs along that joint's own limiting curve (Δ within 1e-3
# of 0 for 1e-5), and Δ turns from + to − 1.41e-6 before s*, inside the margin of two singular
# steps that the grid's tangent search keeps around s*. The braking arc from s*'s start (1e-6
# before it, where Δ < 0) stops on the MVC at its start; the switching point is that turn, and
# the profile passes s* just under the MVC.
def test_a_turn_of_delta_within_the_singular_margin_is_a_switching_point():
    problem = sweep_problem("ur10", 200043)
    integrator, _ = engine_for(problem, MethodOptions())
    analysis = MvcAnalysis(problem, 2000, 1e-6, table=integrator.table)
    singular = next(p for p in analysis.switching_points()
                    if p.kind is PointKind.SINGULAR and abs(p.s - 0.550663) < 1e-5)
    braking = integrator.branch(singular.backward_start, -1, start_tolerance=1e-7)
    assert braking.stop is not None and braking.stop.kind is StopKind.MVC
    assert braking.stop.s >= singular.backward_start[0] - 1e-12  # stopped where it started
    turns = analysis.turns_next_to(singular)
    assert [p.kind for p in turns] == [PointKind.TANGENT]
    assert 1e-6 < singular.s - turns[0].s < 2e-6
    solution = get_method("switching-robust").solve(problem, MethodOptions())
    assert solution.status is Status.OK, solution.message
    assert verify(problem, solution).success
    assert any(p["kind"] == "tangent" and p["s"] == turns[0].s for p in solution.details["switching_points"])


# panda-s240038 with URDF velocity limits and acceleration limits of 0.7 (the sweep file's
# numbers; held out once, a tuning case since): the slide along the velocity cap ends at the cap's
# kink at s = 0.839339 (panda_joint1 hands the cap to panda_joint3, which falls faster than the arm
# can brake). The joint that sets the cap at that last knot is either one, and the interval took
# its end slope from panda_joint3: its cubic Hermite rose 6.5e-5 above the cap, so the braking arc
# from the cap's switching point 0.840104, which meets the cap at 0.839297, was 1.9e-7 off the
# profile there and not taken for a meet ("no switching point yields a braking arc").
def test_a_cap_slide_ending_at_a_kink_of_the_cap_stays_on_the_cap():
    problem = sweep_problem("panda", 240038, velocity_limit="urdf",
                            acceleration_limit=[41.86, 21.82, 42.96, 60.88, 234.7, 158.4, 1257.0])
    solved_and_verified(problem)
    profile = get_method("switching-robust").solve(problem, MethodOptions()).profile
    s, b = profile.s, profile.path_velocity**2
    # The cubic Hermite of b = ṡ² at the middle of each interval (slopes b' = 2 s̈ at its ends).
    middle = 0.5 * (b[:-1] + b[1:]) + np.diff(s) * (profile.path_acceleration_start - profile.path_acceleration_end) / 4
    near = (s[:-1] > 0.8385) & (s[1:] < 0.8394)
    cap = velocity_cap(problem, 0.5 * (s[:-1] + s[1:])[near])
    assert near.sum() >= 5
    assert np.all(np.sqrt(middle[near]) <= cap * (1.0 + 1e-9))
