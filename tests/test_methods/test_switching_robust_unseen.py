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


# The failures of the first fresh-seed judging of issue 30 (seeds >= 3 000 000, results/sweeps/
# sweep-asr_twodof-panda-pendulum-planar_2r-point_mass-ur10-ur5-z1-*): judging seeds once, tuning
# cases since (looked at, and fixed here). The sweep files' numbers:
UR10_ACCELERATION = [20.29, 21.67, 58.61, 2811.0, 6216.0, 71800.0]
PANDA_ACCELERATION = [41.86, 21.82, 42.96, 60.88, 234.7, 158.4, 1257.0]
ASR_TWODOF_ACCELERATION = [928.2, 4222.0]


# asr_twodof- and planar_2r-s3400038 with 20 waypoints (one path on two 2-dof arms): the path nearly
# stops at s = 0.8115487 (|dq/ds| ~ 2e-3 of its 108 elsewhere, no stop), and m_0 and m_1 vanish
# 1e-7 apart there, each at the bottom of a V of the MVC (on asr_twodof ṡ* = 1.46 and 0.93). The
# first one's bridge, a singular step (1e-6) on each side, held ṡ ≈ 1.46 over the second one's s*
# and the self-check found J1 207 % over: only the lower point is a switching point.
@pytest.mark.parametrize("robot", ["asr_twodof", "planar_2r"])
def test_of_singular_points_closer_than_the_singular_step_the_lowest_is_the_switching_point(robot):
    problem = sweep_problem(robot, 3400038, waypoints=20)
    integrator, _ = engine_for(problem, MethodOptions())
    analysis = MvcAnalysis(problem, 2000, 1e-6, table=integrator.table)
    near = [p for p in analysis.switching_points() if p.kind is PointKind.SINGULAR and abs(p.s - 0.8115487) < 1e-6]
    assert len(near) == 1
    step = analysis.singular_step
    # Both inertia terms cross zero within the step there, one s* each.
    k = int(np.searchsorted(analysis.s, near[0].s)) - 1
    roots = [analysis._singular_root(j, analysis.s[k], analysis.s[k + 1])
             for j in analysis.singular_joints(analysis.s[k], analysis.s[k + 1])]
    assert len(roots) == 2 and abs(roots[0] - roots[1]) < step
    solution = get_method("switching-robust").solve(problem, MethodOptions())
    assert solution.status is Status.OK, solution.message
    assert verify(problem, solution).success
    assert any(p["kind"] == "singular" and p["s"] == near[0].s for p in solution.details["switching_points"])


# ur10-s3500046 with 40 waypoints: the grid interval [0.8325, 0.833] holds shoulder_lift_joint's
# singular point s* = 0.8329080, with Δ > 0 at both nodes; inside it Δ turns from + to − at
# 0.8326553 and jumps back to + at s* (−0.91 → +15). The singular point was dropped (Δ does not
# turn + → − across it) and with it the tangent point beside it, the switching point the profile
# needs: no switching point after s = 0.829956 yielded a braking arc. (The loop's last fallback,
# MvcAnalysis.turns_beside_hidden, searches beside the singular points of such intervals.)
def test_a_tangent_point_beside_a_dropped_hidden_singular_point_is_a_candidate():
    problem = sweep_problem("ur10", 3500046, waypoints=40)
    integrator, _ = engine_for(problem, MethodOptions())
    analysis = MvcAnalysis(problem, 2000, 1e-6, table=integrator.table)
    points = analysis.switching_points()
    assert not any(0.8325 <= p.s <= 0.833 for p in points)
    beside = analysis.turns_beside_hidden(0.829956)
    tangents = [p.s for p in beside if p.kind is PointKind.TANGENT and 0.8325 <= p.s <= 0.833]
    assert len(tangents) == 1 and 0.83265 < tangents[0] < 0.83266
    solution = get_method("switching-robust").solve(problem, MethodOptions())
    assert solution.status is Status.OK, solution.message
    assert verify(problem, solution).success
    assert any(p["s"] == tangents[0] for p in solution.details["switching_points"])


# ur10-s3200004, URDF velocity limits and acceleration limits 0.7: on [0.152, 0.1575] the
# acceleration rows' MVC runs under the velocity cap; near 0.1578 the falling cap becomes the MVC
# again (a kink of the MVC), rideable from there (c c' above the lowest s̈). The forward arc
# reached the MVC at 0.15617, and the cap's entry, where braking arcs leave the MVC downwards,
# was no switching point (only a cap point with the cap bounding the MVC on both samples was).
def test_where_the_falling_cap_becomes_the_mvc_is_a_switching_point():
    problem = sweep_problem("ur10", 3200004, velocity_limit="urdf", acceleration_limit=UR10_ACCELERATION)
    _, points = switching_points(problem)
    entries = [p.s for p in points if p.kind is PointKind.VELOCITY_CAP and 0.1575 < p.s < 0.158]
    assert len(entries) == 1
    solution = get_method("switching-robust").solve(problem, MethodOptions())
    assert solution.status is Status.OK, solution.message
    assert verify(problem, solution).success
    assert any(p["kind"] == "velocity cap" and p["s"] == entries[0] for p in solution.details["switching_points"])


# panda-s3200022, URDF velocity + acceleration 0.7: a slide along the cap ends where the torque MVC
# drops below the cap (the s̈ interval at ṡ = c closes at the next sample). The exit was root-found
# on c c' − L only, which keeps its sign there, so the slide ended at the last sample before,
# s = 0.1697267, and the braking arc from the singular point at 0.1697613, which reaches the cap
# at 0.1697505, found no profile to meet.
def test_a_slide_ends_where_the_s_ddot_interval_on_the_cap_closes_not_a_sample_before():
    from toppbench.methods.phase_plane.velocity_cap import SlideEnd, ride_cap

    problem = sweep_problem("panda", 3200022, velocity_limit="urdf", acceleration_limit=PANDA_ACCELERATION)
    solution = get_method("switching-robust").solve(problem, MethodOptions())
    assert solution.status is Status.OK, solution.message
    assert verify(problem, solution).success
    enter = next(p for p in solution.details["switching_points"] if p["kind"] == "velocity cap (enter)")
    assert enter["s"] < 0.01  # the slide from the start's cap point
    integrator, _ = engine_for(problem, MethodOptions())
    final = integrator.branch((1.0, problem.end_path_speed), -1)
    _, kind, s_exit = ride_cap(problem, final, enter["s"], integrator.table.row_coefficients)
    assert kind is SlideEnd.BRAKE and 0.1697505 < s_exit < 0.1697767
    singular = next(p for p in solution.details["switching_points"] if p["kind"] == "singular")
    assert singular["reached_mvc_at"] == s_exit and abs(singular["s"] - 0.1697613) < 1e-6


# asr_twodof-s3200035, URDF velocity + acceleration 0.7: just before the cap's kink at s = 0.1529040
# (J2 hands the cap to J1) riding J2's cap needs J1's acceleration up to 936.8 > 928.2 (the cap
# rises faster than the arm can accelerate) on a stretch narrower than the slide's samples. The
# samples had a point just after each kink, none just before, and at the kink either joint sets
# the cap: the slide rode through, and the self-check found J1's acceleration 0.92 % over (right:
# the excess is real; the verifier's time grid does not sample that 2e-5 stretch). Now the slide
# leaves the cap before the kink and the profile is within the limits.
def test_a_slide_leaves_the_cap_where_it_rises_too_fast_just_before_a_kink():
    from toppbench.methods.phase_plane.velocity_cap import cap_kinks, with_cap_kinks

    problem = sweep_problem("asr_twodof", 3200035, velocity_limit="urdf", acceleration_limit=ASR_TWODOF_ACCELERATION)
    grid = np.linspace(0.1528, 0.153, 5)
    kink = cap_kinks(problem, grid)[2]
    assert abs(kink - 0.152904) < 1e-6
    samples = with_cap_kinks(problem, grid)
    assert np.any((samples < kink) & (samples > kink - 1e-11))
    solution = get_method("switching-robust").solve(problem, MethodOptions())
    assert solution.status is Status.OK, solution.message
    assert solution.details["self_check_excess"] <= 1e-3
    assert verify(problem, solution).success


# talos_arm-s7 (catalog robot, 5 random waypoints of seed 7; the committed catalog-arm sweep): the
# forward arc reaches the MVC at 0.0975, and the braking arc from the only switching point after it
# (the singular point at 0.3707) comes to rest at 0.1109 going back: every motion passes below a
# braking arc from a point on the MVC, so none passes 0.1109. The method said `failed` ("no
# switching point yields a braking arc"); casadi-highs and toppra at N = 2000 say infeasible
# (toppra: no controllable path speed at s = 0.1105).
def test_a_braking_arc_from_a_switching_point_that_comes_to_rest_is_infeasible_with_where():
    problem = sweep_problem("talos_arm", 7)
    solution = get_method("switching-robust").solve(problem, MethodOptions())
    assert solution.status is Status.INFEASIBLE, solution.message
    record = solution.details["infeasible"]
    assert record["obstruction"] == "path" and abs(record["s"] - 0.110877) < 1e-4
    assert record["limits"] == ["arm_left_2_joint"]


# talos_arm-s16 (and s5): on [0.828, 0.829] (s5: [0.5775, 0.595]) rest is inadmissible
# (arm_left_2_joint cannot hold the arm against gravity) though faster speeds are (ṡ in [0.18, 1.44]):
# the admissible set has a floor, and the MVC, the top of the speeds admissible up from rest, was 0
# there: Δ's s̈_mvc/ṡ_mvc divided by it inside the compiled kernel (ZeroDivisionError, an `error`
# row). The MVC is the top of the band above the floor now (Δ defined), and the problem is
# `infeasible` where a braking arc comes to rest.
@pytest.mark.parametrize(("seed", "s_floor"), [(5, 0.585), (16, 0.8285)])
def test_an_mvc_of_zero_where_the_admissible_speeds_have_a_floor_is_no_error(seed, s_floor):
    problem = sweep_problem("talos_arm", seed)
    integrator, feasibility = engine_for(problem, MethodOptions())
    assert feasibility.feasible  # the presolve finds some ṡ > 0 admissible everywhere
    analysis = MvcAnalysis(problem, 2000, 1e-6, table=integrator.table)
    assert not np.any(analysis.floor)
    assert 0.0 < analysis.speed_floor(s_floor) < float(analysis.at(s_floor)[0])
    assert np.all(np.isfinite(analysis.screened_switch_function()))
    solution = get_method("switching-robust").solve(problem, MethodOptions())
    assert solution.status is Status.INFEASIBLE, solution.message
    assert solution.details["infeasible"]["obstruction"] == "path"
