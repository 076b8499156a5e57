"""switching-robust where the admissible path speeds have a floor (rest inadmissible, faster
speeds admissible: centripetal terms help the joints against gravity), on talos_arm
(example-robot-data, URDF torque limits): the fourth issue-30 round's mechanisms."""

from __future__ import annotations

import numpy as np
import pytest
from test_switching_robust_sweep_cases import solved_and_verified, sweep_problem

from toppbench.methods import MethodOptions, Status, get_method, switching_robust
from toppbench.methods.phase_plane.integrator import engine_for
from toppbench.methods.phase_plane.rows import acceleration_bounds
from toppbench.methods.phase_plane.switching_points import MvcAnalysis


def analysis_of(problem):
    integrator, feasibility = engine_for(problem, MethodOptions())
    assert feasibility.feasible
    return MvcAnalysis(problem, 2000, 1e-6, table=integrator.table)


def s_ddot_interval_open(analysis, s, path_velocity):
    lower, upper, _, _ = acceleration_bounds(analysis.table.row_coefficients(np.array([s])).at(0), analysis.limit,
                                             path_velocity)
    return lower <= upper


# A known MVC of 0 (no speed admissible) made Δ's s̈_mvc/ṡ_mvc a division by zero inside the
# compiled kernel: a ZeroDivisionError that ended the solve (`error` rows) and killed the worker of
# `toppbench reference` (talos_arm-s7000000). Δ is undefined there: NaN.
def test_delta_where_the_mvc_is_zero_is_nan_not_a_division_error():
    problem = sweep_problem("talos_arm", 4000043)
    analysis = analysis_of(problem)
    s = np.array([0.25, 0.2895])
    delta = analysis.table.switch_function(s, analysis.limit, 1e-7, np.array([0.0, 1.0]))
    assert np.isnan(delta[0]) and np.isfinite(delta[1])


# talos_arm-s4000043 (5 random waypoints; 7 such paths failed in the second issue-30 judging): on
# [0.2866, 0.2931] rest is inadmissible (arm_left_2_joint cannot hold the arm against gravity) and
# ṡ in [0.36, 1.726] is (at 0.2895). The MVC, the first closure of the s̈ interval going up from
# rest, was 0 there: forward branches "reached" it and no switching point was found. The MVC is
# the top of the band above the floor; toppra N = 2000 verifies the path at 2.09495 s.
def test_where_rest_is_inadmissible_the_mvc_is_the_top_of_the_band_above_the_floor():
    problem = sweep_problem("talos_arm", 4000043)
    analysis = analysis_of(problem)
    s = 0.2895
    floor, top = analysis.speed_floor(s), float(analysis.at(s)[0])
    assert 0.3 < floor < top
    assert not s_ddot_interval_open(analysis, s, 0.0)
    for speed in (floor * 1.001, 0.5 * (floor + top), top * 0.999):
        assert s_ddot_interval_open(analysis, s, speed)
    for speed in (floor * 0.999, top * 1.001):
        assert not s_ddot_interval_open(analysis, s, speed)
    assert not np.any(analysis.floor)
    verdict = solved_and_verified(problem)
    assert verdict.success


@pytest.mark.parametrize("seed", [4000070, 4000137])
def test_paths_over_a_floor_of_the_admissible_speeds_are_verified(seed):
    solved_and_verified(sweep_problem("talos_arm", seed))


# A forward branch from a point that bounds every motion (here: from (0.2875, 0.3), above the floor
# 0.23) that falls to the floor stops where its s̈ interval closes, as at the MVC; there it is at the
# floor, not the MVC: every slower motion is inadmissible there too (the method says `infeasible`).
def test_a_branch_stopped_at_the_floor_is_told_from_one_at_the_mvc():
    from toppbench.methods.phase_plane.integrator import FORWARD, StopKind

    problem = sweep_problem("talos_arm", 4000043)
    integrator, _ = engine_for(problem, MethodOptions())
    analysis = MvcAnalysis(problem, 2000, 1e-6, table=integrator.table)
    falling = integrator.branch((0.2875, 0.3), FORWARD).stop
    assert falling.kind is StopKind.MVC and falling.path_velocity < 0.5 * float(analysis.at(falling.s)[0])
    assert analysis.on_floor(falling.s, falling.path_velocity)
    rising = integrator.branch((0.2, 0.5), FORWARD).stop
    assert rising.kind is StopKind.MVC and not analysis.on_floor(rising.s, rising.path_velocity)


# xarm7-s4400026 (20 waypoints): Δ turns + → − at 0.80589, joint 3 hands the MVC to joint 0 at
# 0.80598 (a kink: Δ jumps back to +) and Δ turns again at 0.80606, all inside the grid interval
# [0.8055, 0.806] whose nodes are + and the next one. The grid's candidate, 0.80606, has its braking
# arc run into the MVC at 0.80595; the first turn, just before that, is the switching point.
# casadi-highs N = 2000 verifies the path at 8.99477 s.
def test_the_turn_just_before_where_a_braking_arc_meets_the_mvc_is_a_switching_point():
    problem = sweep_problem("xarm7", 4400026, waypoints=20)
    integrator, _ = engine_for(problem, MethodOptions())
    analysis = MvcAnalysis(problem, 2000, 1e-6, table=integrator.table)
    turns = [point.s for point in analysis.turns_before(0.80595)]
    assert any(abs(s - 0.80589) < 2e-5 for s in turns), turns
    solved_and_verified(problem)


# panda-s4500024 (40 waypoints): the final braking branch ends on the MVC at 0.9988427, inside the
# singular step after the singular point s* = 0.9988421 that the profile reaches before; the
# accelerating arc from s* + 1e-6 starts above the final branch and never meets it. The bridge
# through s* crosses the final branch: the profile takes it from there (casadi-highs N = 8000:
# 14.35425 s).
def test_a_singular_bridge_that_crosses_the_final_branch_joins_it():
    solved_and_verified(sweep_problem("panda", 4500024, waypoints=40))


# z1-s7200003 with URDF velocity limits and acceleration limits 0.7 (the catalog-arm sweep): the
# forward branch rides up to the velocity cap and stops where the s̈ interval closes, 3e-12 after
# the singular point s* = 0.1716239 whose V of the MVC (4e-4 deep) is narrower than its steps: it
# passed s* above ṡ*. The braking arc into that singular point is the one the profile needs
# (casadi and toppra N = 1000 verify the path at 2.5616 s).
def test_a_singular_point_passed_above_just_before_the_stop_is_a_switching_point():
    solved_and_verified(sweep_problem("z1", 7200003, velocity_limit="urdf",
                                      acceleration_limit=[83.65, 58.31, 69.69, 392.5, 936.3, 27580.0]))


# Whatever breaks down inside the search (a root finding's ZeroDivisionError, as in the compiled Δ
# before it gave NaN) is the method's own failure: an honest `failed`, no exception for the runner.
def test_a_breakdown_inside_the_search_is_failed_not_an_exception(monkeypatch):
    def broken(self):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setattr(switching_robust.RobustSolve, "run", broken)
    solution = get_method("switching-robust").solve(sweep_problem("ur5", 0), MethodOptions())
    assert solution.status is Status.FAILED
    assert "ZeroDivisionError" in solution.message


# talos_arm-s5800070-repeat (the per-family issue-30 judging's stop sweep, where 4 such paths that
# toppra N = 2000 verifies said `failed`: "no limit bounds the path speed there"): at the stop
# s = 0.25 arm_left_1_joint's gravity exceeds its limit, and b ṡ² offsets it: the admissible
# speeds at the stop are a band above a floor. The stop's ṡ* was the first closure going up
# from rest, 0, read as "unbounded"; it is the top of the band.
STOP_WITH_A_FLOOR = {"robot": {"name": "talos_arm"}, "path": {"waypoints": [
    [0.791238, 0.602737, -1.669598, 0.2259, 0.530351, 0.24144],
    [1.321548, 0.749716, -0.908997, 0.38785, -0.445812, -0.260043],
    [1.321548, 0.749716, -0.908997, 0.38785, -0.445812, -0.260043],
    [1.080061, 0.379686, -1.275152, 0.567338, 0.114829, 0.190902],
    [0.753946, -0.404845, -0.765137, 0.686994, -0.155193, 0.019888],
    [0.907426, -0.640544, -1.151939, 0.796915, 0.632233, 0.155794]]}}


def test_a_stop_where_rest_is_inadmissible_passes_at_the_top_of_its_band():
    from toppbench.methods.phase_plane.rows import RowCoefficients
    from toppbench.methods.phase_plane.stops import path_stops, stop_point
    from toppbench.problem_file import problem_from_mapping

    problem = problem_from_mapping(STOP_WITH_A_FLOOR, ".", default_name="talos_arm-s5800070-repeat")
    analysis = analysis_of(problem)
    (s_stop,) = path_stops(analysis.table, problem.path)
    at_stop = RowCoefficients.of(problem.path_dynamics(np.array([float(s_stop)])))
    assert np.all(at_stop.acceleration == 0.0)
    assert np.any(np.abs(at_stop.constant + at_stop.moving) > problem.constraint_limit)  # rest inadmissible
    point = stop_point(analysis.table, analysis.limit, float(s_stop), 1e-6)
    assert point is not None and 0.0 < point.path_velocity < np.inf
    solved_and_verified(problem)


def test_the_speed_band_agrees_with_dense_sampling():
    """:func:`speed_band` against the admissible set sampled on a fine grid (random quadratics)."""
    from toppbench.methods.phase_plane.stops import speed_band

    rng = np.random.default_rng(5800)
    speeds = np.linspace(0.0, 10.0, 200_001)
    checked = 0
    for _ in range(300):
        constant, linear, quadratic = rng.normal(size=(3, 4)) * np.array([[2.0], [1.0], [0.3]])
        holds = np.all(constant[:, None] + linear[:, None] * speeds + quadratic[:, None] * speeds**2 >= 0.0, axis=0)
        floor, top = speed_band(constant, linear, quadratic)
        if not holds.any():
            assert np.isnan(floor) or floor > 10.0
            continue
        first = int(np.argmax(holds))
        last = first + (int(np.argmin(holds[first:])) - 1 if not holds[first:].all() else holds[first:].size - 1)
        assert abs(floor - speeds[first]) <= 1e-4
        if last < speeds.size - 1:
            assert abs(top - speeds[last]) <= 1e-4
        else:
            assert top >= 10.0 - 1e-4
        checked += 1
    assert checked > 50
