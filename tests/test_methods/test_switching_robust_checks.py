"""switching-robust's own checks against the verifier: right at s̈ jumps, and its `ok` ⇔ accepted."""

import dataclasses

import numpy as np
import pytest

from oracle_solves import solve_switching_robust
from reference import gantry_model
from toppbench.methods import MethodOptions, Status, get_method
from toppbench.methods.phase_plane.assembly import MAX_PROFILE_KNOTS, smooth_self_check, thin_curve
from toppbench.methods.phase_plane.integrator import KnotCurve
from toppbench.methods.phase_plane.table import PathTable
from toppbench.methods.solution import SmoothPhaseProfile
from toppbench.problem_file import problem_from_mapping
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
    lift_up = (limits[0] - total * GRAVITY) / (total * abs(rise))
    lift_down = (limits[0] + total * GRAVITY) / (total * abs(rise))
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
    solution = (get_method("switching-robust").solve(problem, MethodOptions()) if engine == "compiled"
                else solve_switching_robust(problem))
    assert solution.status is Status.OK, solution.message
    verdict = verify(problem, solution)
    assert verdict.success, verdict.reason
    assert verdict.duration == pytest.approx(expected, rel=1e-9)
    joints = [row["joint"] for row in solution.details["determining_joint"]]
    assert [joints[0], joints[-1]] == expected_joints
    faithful = get_method("switching").solve(problem, MethodOptions())
    assert faithful.status is Status.OK
    assert solution.duration == pytest.approx(faithful.duration, rel=1e-9)


def test_thinning_keeps_the_curve_and_its_slope_jumps():
    # b = 1 + s² + 0.1 sin(3 s) with exact slopes on 40 001 knots, and a jump of db/ds at s = 0.3
    # (b' + 1 after it): the thinned curve has at most 20 000 knots, keeps the jump knot with both
    # one-sided values, and its Hermite stays on the analytic curve.
    s = np.linspace(0.0, 1.0, 40_001)
    jump = 12_000  # s = 0.3

    def curve_b(x):
        return 1 + x**2 + 0.1 * np.sin(3 * x) + np.where(x > s[jump], x - s[jump], 0.0)

    def curve_slope(x, after):
        return 2 * x + 0.3 * np.cos(3 * x) + np.where((x > s[jump]) | ((x == s[jump]) & after), 1.0, 0.0)

    dense = KnotCurve(s, curve_b(s), curve_slope(s[:-1], True), curve_slope(s[1:], False))
    thinned = thin_curve(dense)
    assert thinned.s.size <= MAX_PROFILE_KNOTS
    k = int(np.flatnonzero(thinned.s == s[jump])[0])
    assert thinned.slope_end[k - 1] == pytest.approx(curve_slope(s[jump], False))
    assert thinned.slope_start[k] == pytest.approx(curve_slope(s[jump], True))
    x = np.linspace(0.0, 1.0, 100_003)
    assert np.max(np.abs(thinned.b_at(x) - curve_b(x))) <= 1e-10
    assert np.max(np.abs(thinned.slope_at(x[1:-1]) - dense.slope_at(x[1:-1]))) <= 1e-8


def test_velocity_capped_profiles_stay_within_the_knot_budget():
    # A UR5 path whose URDF velocity limits bind on a long slide (sampled densely): thinned to
    # at most 20 000 knots, still accepted and as tight as before.
    problem = problem_from_mapping({"robot": {"name": "ur5", "velocity_limit": "urdf"},
                                    "path": {"random": {"seed": 0, "waypoints": 5, "range_fraction": 0.5}}})
    solution = get_method("switching-robust").solve(problem, MethodOptions())
    assert solution.status is Status.OK, solution.message
    assert solution.details["profile_knots"] <= MAX_PROFILE_KNOTS
    assert any(p["kind"] == "velocity cap (enter)" for p in solution.details["switching_points"])
    verdict = verify(problem, solution)
    assert verdict.success and verdict.max_torque_violation <= 1e-7 and verdict.max_velocity_violation <= 1e-7


def test_the_self_check_sees_a_violation_between_knots_as_the_verifier_does():
    # Point mass, 10 N on 2 kg: |s̈| <= 5 on this unit line. One interval with s̈ = 0 at both
    # knots but b = ṡ² from 1 to 11: the Hermite's s̈ is 7.5 in the middle.
    problem = problem_from_mapping({"robot": {"name": "point_mass"}, "path": {"waypoints": [[-0.5], [0.5]]}})
    profile = SmoothPhaseProfile(np.array([0.0, 1.0]), np.sqrt([1.0, 11.0]), np.zeros(1), np.zeros(1))
    table = PathTable.build(problem)
    at_knots, _, _ = smooth_self_check(problem, profile, table)
    between, where, row = smooth_self_check(problem, profile, table, at_midpoints=True)
    assert at_knots == 0.0
    assert between == pytest.approx(0.5, rel=1e-9) and where == pytest.approx(0.5) and row == "slider"
    verdict = verify(problem, profile)
    assert verdict.max_torque_violation == pytest.approx(0.5, rel=1e-3)


@pytest.mark.parametrize("spec", [
    {"robot": {"name": "pendulum"}, "path": {"waypoints": [[-1.0], [1.0]]}},
    {"robot": {"name": "planar_2r"}, "path": {"waypoints": [[-1.0, 0.0], [0.0, 2.0], [1.0, 0.0]]}},
    {"robot": {"name": "planar_2r", "armature": 0.05, "viscous_friction": 0.5}, "path": {"random": {"seed": 1}}},
])
def test_no_verdict_on_a_tolerance_edge(spec):
    # Every torque limit moved by 1e-12 relative, both ways: the same status, the same verdict,
    # the duration within 1e-9 (the full study: toppbench.experiments.tolerance_edges).
    problem = problem_from_mapping(spec)
    outcomes = []
    for factor in (1.0, 1.0 - 1e-12, 1.0 + 1e-12):
        robot = dataclasses.replace(problem.robot, torque_limit=problem.robot.torque_limit * factor)
        moved = dataclasses.replace(problem, robot=robot)
        solution = get_method("switching-robust").solve(moved, MethodOptions())
        outcomes.append((solution.status, verify(moved, solution).success, solution.duration))
    assert outcomes[0][0] is Status.OK and outcomes[0][1]
    for status, verified, duration in outcomes[1:]:
        assert (status, verified) == outcomes[0][:2]
        assert duration == pytest.approx(outcomes[0][2], rel=1e-9)


@pytest.mark.parametrize("gap", [0.0, 1e-16, 3e-10, -1e-16])
def test_a_join_within_round_off_is_one_knot_with_both_one_sided_values(gap):
    # Accelerating at s̈ = 2 up to s = 0.5, braking at s̈ = −3 after it; the second curve starts
    # within round-off of where the first ends (its b equal to round-off too).
    before = KnotCurve(np.array([0.0, 0.25, 0.5]), np.array([0.0, 1.0, 2.0]), np.full(2, 4.0), np.full(2, 4.0))
    after = KnotCurve(np.array([0.5 + gap, 0.75, 1.0]),
                      np.array([2.0 * (1 + 1e-15), 0.5, 0.0]) + np.array([0, 1e-8, 0]),
                      np.full(2, -6.0), np.full(2, -6.0))
    joined = KnotCurve.join([before, after])
    assert np.all(np.diff(joined.s) > 0.0) and joined.s.size == 5
    k = int(np.flatnonzero(joined.s == 0.5)[0])
    assert joined.slope_end[k - 1] == 4.0 and joined.slope_start[k] == -6.0
    profile = joined.profile()
    assert np.max(np.abs(np.concatenate((profile.path_acceleration_start, profile.path_acceleration_end)))) <= 3.0


def _excess_numpy(table, limit, profile, at_midpoints):
    """kernels.knot_excess in NumPy on the table's points (kernels.table_points): the largest
    relative excess, where, which row, first in the kernel's order (point, side, row)."""
    from toppbench.methods.phase_plane.kernels.table import table_points

    s, sd = profile.s, profile.path_velocity
    start, end = profile.path_acceleration_start, profile.path_acceleration_end
    dof, moving = table.dof, table.moving_coefficient
    arguments = (table.breakpoints, table.mid, table.half, table.coefficients, moving, table.rows, dof)
    if at_midpoints:
        h = np.diff(s)
        b0, b1, m0, m1 = sd[:-1] ** 2, sd[1:] ** 2, 2.0 * start, 2.0 * end
        b = 0.5 * (b0 + b1) + h * (m0 - m1) / 8.0
        sdd = 0.5 * (1.5 * (b1 - b0) / h - 0.25 * (m0 + m1))
        where = s[:-1] + 0.5 * h
        point = table_points(*arguments, where)
        value = (point[:, 0] * sdd[:, None] + point[:, 1] * b[:, None] + point[:, 2] * np.sqrt(b)[:, None]
                 + point[:, 3] + point[:, 4])
        excess = np.where((h >= 1e-7)[:, None], np.abs(value) / limit - 1.0, -np.inf)
        i, j = np.unravel_index(np.argmax(excess), excess.shape)
        return excess[i, j], where[i], j
    point = table_points(*arguments, s)
    b = sd * sd
    values = []
    for side, sdd, inside in ((0, np.append(start, np.nan), np.append(0.5 * (s[:-1] + s[1:]), np.nan)),
                              (1, np.insert(end, 0, np.nan), np.insert(0.5 * (s[:-1] + s[1:]), 0, np.nan))):
        value = (point[:, 0] * sdd[:, None] + point[:, 1] * b[:, None] + point[:, 2] * np.sqrt(b)[:, None]
                 + point[:, 3] + point[:, 4])
        sign = np.sign(table_points(*arguments, np.nan_to_num(inside))[:, 5, :dof])
        friction = np.zeros_like(value, dtype=bool)
        friction[:, :dof] = moving[:dof] != 0.0
        value[:, :dof] = np.where(friction[:, :dof], value[:, :dof] + moving[:dof] * sign - point[:, 4, :dof],
                                  value[:, :dof])
        excess = np.abs(value) / limit - 1.0
        excess[-1 if side == 0 else 0] = -np.inf  # the ends have one side only
        values.append(excess)
    excess = np.stack(values, axis=1)  # (points, side, row): the kernel's order
    i, side, j = np.unravel_index(np.argmax(excess), excess.shape)
    return excess[i, side, j], s[i], j


@pytest.mark.parametrize("mapping", [
    {"robot": {"name": "ur5"}, "path": {"random": {"seed": 0}}},
    {"robot": {"name": "panda", "coulomb_friction": 0.3, "viscous_friction": 0.5}, "path": {"random": {"seed": 2}}},
], ids=["ur5-rigid", "panda-friction"])
def test_the_compiled_self_check_is_its_numpy_form_bitwise(mapping):
    """kernels.knot_excess (which sums dq/ds only where Coulomb friction needs its sign) against
    the same check in NumPy on kernels.table_points, at the knots and at the midpoints."""
    from toppbench.methods.phase_plane.kernels.excess import knot_excess

    problem = problem_from_mapping(mapping)
    solution = get_method("switching-robust").solve(problem, MethodOptions())
    assert solution.status is Status.OK, solution.message
    table = PathTable.build(problem)
    profile, limit = solution.profile, problem.constraint_limit
    for at_midpoints in (False, True):
        got = knot_excess(table.breakpoints, table.mid, table.half, table.coefficients, table.moving_coefficient,
                          table.rows, table.dof, limit, profile.s, profile.path_velocity,
                          profile.path_acceleration_start, profile.path_acceleration_end, at_midpoints)
        assert got == _excess_numpy(table, limit, profile, at_midpoints), at_midpoints
