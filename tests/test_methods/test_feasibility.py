"""The presolve: infeasible only where the phase plane has no room, and it says where."""

import numpy as np
import pytest
from scipy.optimize import brentq

from toppbench.cli import main
from toppbench.methods import MethodOptions, Status, get_method
from toppbench.methods.phase_plane.feasibility import Obstruction, check_feasibility
from toppbench.problem_file import problem_from_mapping
from toppbench.robots import PathProblem, SplinePath, with_drives
from toppbench.robots.catalog import load_model
from toppbench.verify import verify

HORIZONTAL = float(np.pi / 2)
PRESOLVING = ("switching", "switching-robust", "casadi")


def pendulum(waypoints, boundary=None, **robot):
    spec = {"robot": {"name": "pendulum", **robot}, "path": {"waypoints": [[q] for q in waypoints]}}
    return problem_from_mapping({**spec, "boundary": boundary or {}})


def test_gravity_above_the_limit_at_rest_is_not_infeasible():
    """The issue's case: joint1 holds 3.14 x its limit at rest, yet every method finds a verified motion."""
    problem = problem_from_mapping({"robot": {"name": "planar_2r", "torque_limit": [3.0, 1.0]},
                                    "path": {"waypoints": [[-1.0, 0.5], [1.0, -0.5]]}})
    at_rest = np.abs(problem.robot.gravity(problem.path.q(np.array([0.0]))[0])) / problem.torque_limit
    assert at_rest[0] > 3.0
    assert check_feasibility(problem).feasible
    for name in PRESOLVING + ("toppra",):
        solution = get_method(name).solve(problem, MethodOptions(grid=100))
        verdict = verify(problem, solution)
        assert verdict.success, f"{name}: {solution.status} {solution.message} {verdict.reason}"


def test_a_pendulum_that_must_turn_back_above_horizontal_is_infeasible_there():
    """Down from 2.5 rad to horizontal and back up: at the turn m(s) = 0 and τ = n ṡ² + r >= r > τmax."""
    problem = pendulum([2.5, HORIZONTAL, 2.5], torque_limit=[2.0])
    turn = problem.path_dynamics(np.array([0.5]))
    assert turn.inertia[0, 0] == pytest.approx(0.0, abs=1e-12)
    assert turn.quadratic[0, 0] > 0.0 and turn.gravity[0, 0] > 2.0  # both push the same way, past the limit
    result = check_feasibility(problem)
    assert not result.feasible and result.obstruction is Obstruction.PATH
    assert result.s == pytest.approx(0.5, abs=1e-12) and result.limits == ("hinge",)
    assert "on the path at s=0.5" in result.reason()
    for name in PRESOLVING:
        solution = get_method(name).solve(problem, MethodOptions(grid=50))
        assert solution.status is Status.INFEASIBLE and "on the path at s=0.5" in solution.message, name
        assert solution.details["infeasible"]["obstruction"] == "path"


def test_a_turn_between_the_samples_is_found_at_its_zero_of_inertia():
    problem = pendulum([2.5, HORIZONTAL, 2.2, 2.9], torque_limit=[2.0])
    turn = brentq(lambda s: problem.path.dq_ds(np.array([s]))[0, 0], 0.2, 0.5, xtol=1e-15)
    assert problem.path.q(np.array([turn]))[0, 0] < 1.8  # still above horizontal there, where gravity is > 2
    result = check_feasibility(problem)
    assert result.obstruction is Obstruction.PATH and result.s == pytest.approx(turn, abs=1e-9)
    assert turn * 2000 % 1 > 1e-3  # not one of the uniform samples


def test_start_and_end_at_rest_need_the_right_sign_of_acceleration():
    # Horizontal, at rest, about to rise: gravity 2.45 against 2.0 allows only braking (s̈ < 0).
    leave = check_feasibility(pendulum([HORIZONTAL, 2.5], torque_limit=[2.0]))
    assert leave.obstruction is Obstruction.START and leave.s == 0.0 and leave.limits == ("hinge",)
    assert "cannot leave rest" in leave.reason()
    arrive = check_feasibility(pendulum([2.5, HORIZONTAL], torque_limit=[2.0]))
    assert arrive.obstruction is Obstruction.END and arrive.s == 1.0 and "cannot arrive at rest" in arrive.reason()
    # The same states the other way round are fine: gravity helps (falling away, arriving from below).
    assert check_feasibility(pendulum([HORIZONTAL, 0.0], torque_limit=[2.0])).feasible
    assert check_feasibility(pendulum([0.0, HORIZONTAL], torque_limit=[2.0])).feasible


def test_coulomb_friction_counts_when_leaving_rest():
    """At the bottom gravity is 0, but Coulomb friction 9 against a limit of 8 keeps the arm still."""
    result = check_feasibility(pendulum([0.0, 1.0], coulomb_friction=[9.0]))
    assert result.obstruction is Obstruction.START and "cannot leave rest" in result.reason()
    # Already moving, a deceleration can carry it past the friction.
    assert check_feasibility(pendulum([0.0, 1.0], {"start_path_speed": 1.0}, coulomb_friction=[9.0])).feasible


def test_kinematic_rows_are_checked_with_the_torques():
    # Leaving horizontal downwards needs s̈ >= 0.45/|m| for the torque, an acceleration limit forbids it.
    problem = pendulum([HORIZONTAL, 0.0], torque_limit=[2.0], acceleration_limit=[0.1])
    result = check_feasibility(problem)
    assert result.obstruction is Obstruction.START and set(result.limits) == {"hinge", "hinge (acceleration)"}
    fast = problem_from_mapping({"robot": {"name": "planar_2r", "velocity_limit": [1.0, 1.0]},
                                 "path": {"waypoints": [[0.0, 0.0], [1.0, 1.0]]},
                                 "boundary": {"start_path_speed": 2.0}})
    result = check_feasibility(fast)
    assert result.obstruction is Obstruction.START and "joint1 (velocity)" in result.limits
    assert "above the maximum-velocity curve" in result.reason()


def test_a_start_speed_of_1e300_is_bad_input_not_an_overflow(tmp_path, capsys):
    file = tmp_path / "fast.toml"
    file.write_text('[robot]\nname = "pendulum"\n[path]\nwaypoints = [[-0.5], [0.5]]\n'
                    '[boundary]\nstart_path_speed = 1e300\n')
    for name in ("switching", "switching-robust", "toppra", "casadi"):
        assert main(["solve", str(file), "--method", name]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 4
    assert all("boundary.start_path_speed: expected a path speed <= 1e+06" in line for line in lines)
    with pytest.raises(ValueError, match="start_path_speed must be a number from 0 to 1e"):
        PathProblem("fast", with_drives("pm", load_model("point_mass")), SplinePath(np.array([[0.0], [0.5]])),
                    start_path_speed=1e300)


@pytest.mark.parametrize("name", ["switching", "switching-robust", "toppra"])
def test_the_largest_start_speed_is_infeasible_not_an_error(name):
    problem = pendulum([-1.0, 1.0], {"start_path_speed": 1e6})
    solution = get_method(name).solve(problem, MethodOptions(grid=100))
    assert solution.status is Status.INFEASIBLE, solution.message
    assert "s=0" in solution.message


@pytest.mark.parametrize("name", ["switching", "switching-robust"])
def test_boundary_speeds_too_high_to_brake_or_reach_are_infeasible_with_where(name):
    too_fast = get_method(name).solve(pendulum([-1.0, 1.0], {"start_path_speed": 100.0}), MethodOptions())
    assert too_fast.status is Status.INFEASIBLE
    assert "at the start at s=0" in too_fast.message and "braking curve" in too_fast.message
    unreachable = get_method(name).solve(pendulum([-1.0, 1.0], {"end_path_speed": 100.0}), MethodOptions())
    assert unreachable.status is Status.INFEASIBLE
    assert "at the end at s=1" in unreachable.message and "fastest arrival" in unreachable.message
    # The bound it names is the real one, by toppra: a start 1 % below it is solved and verified,
    # 1 % above it is not controllable.
    bound = float(too_fast.message.split("at most ")[1].split()[0])
    below = pendulum([-1.0, 1.0], {"start_path_speed": 0.99 * bound})
    assert verify(below, get_method("toppra").solve(below, MethodOptions(grid=400))).success
    above = pendulum([-1.0, 1.0], {"start_path_speed": 1.01 * bound})
    assert get_method("toppra").solve(above, MethodOptions(grid=400)).status is Status.INFEASIBLE


@pytest.mark.parametrize("name", ["toppra", "toppra-viscous"])
def test_toppra_says_where_its_controllable_sets_run_empty(name):
    solution = get_method(name).solve(pendulum([2.5, HORIZONTAL, 2.5], torque_limit=[2.0]), MethodOptions(grid=100))
    assert solution.status is Status.INFEASIBLE
    s = float(solution.message.split("no controllable path speed at s=")[1].split()[0])
    assert 0.5 <= s < 1.0  # swept backward from the end, it runs empty at or after the turn


@pytest.mark.parametrize("waypoints, limit", [([2.5, HORIZONTAL, 2.5], 2.0), ([2.5, HORIZONTAL, 2.2, 2.9], 2.0),
                                              ([HORIZONTAL, 2.5], 2.0), ([2.5, HORIZONTAL], 2.0), ([0.0, 1.0], 5.0)])
def test_the_presolve_on_the_engine_table_agrees_with_the_exact_one(waypoints, limit):
    """The switching methods pass their PathTable instead of a second batch of Pinocchio calls:
    the same verdict, place (to the table's accuracy) and limits as the exact presolve."""
    from toppbench.methods.phase_plane.table import PathTable

    problem = pendulum(waypoints, torque_limit=[limit])
    exact = check_feasibility(problem)
    table = check_feasibility(problem, constraints=PathTable.build(problem).path_constraints)
    assert (table.feasible, table.obstruction, table.limits) == (exact.feasible, exact.obstruction, exact.limits)
    assert table.s == pytest.approx(exact.s, abs=1e-9, nan_ok=True)
    # The compiled presolve on the table (bisection and crawl test in numba) is the NumPy one on it.
    compiled = check_feasibility(problem, table=PathTable.build(problem))
    assert compiled == table


@pytest.mark.parametrize("mapping", [
    {"robot": {"name": "ur5"}, "path": {"random": {"seed": 0}}},
    {"robot": {"name": "panda", "coulomb_friction": 0.3, "viscous_friction": 0.5, "velocity_limit": 1.0},
     "path": {"random": {"seed": 2}}},
    {"robot": {"name": "planar_2r", "torque_limit": [3.0, 1.0]}, "path": {"waypoints": [[-1.0, 0.5], [1.0, -0.5]]}},
], ids=["ur5", "panda-friction-velocity", "planar_2r"])
def test_compiled_crawl_gaps_are_the_numpy_margins(mapping):
    """kernels.crawl_gaps against feasibility._margins on the engine's rows, at several speeds."""
    from toppbench.methods.phase_plane.feasibility import _margins
    from toppbench.methods.phase_plane.kernels.mvc import crawl_gaps
    from toppbench.methods.phase_plane.table import PathTable

    problem = problem_from_mapping(mapping)
    rows = PathTable.build(problem).path_constraints(np.linspace(0.0, 1.0, 301))
    limit = problem.constraint_limit
    for speed in (0.0, 1e-6, 0.3, 3.0, 1e200):
        speeds = np.full(rows.s.size, speed)
        expected = _margins(rows, limit, speeds)[0]
        got = crawl_gaps(rows.inertia, rows.quadratic, rows.viscous, rows.gravity, rows.coulomb, limit, speeds)
        assert np.array_equal(got, expected)


@pytest.mark.parametrize("mapping", [
    {"robot": {"name": "ur5", "torque_limit": [20.0, 20.0, 20.0, 5.0, 5.0, 5.0]}, "path": {"random": {"seed": 0}}},
    {"robot": {"name": "panda", "coulomb_friction": 0.3, "viscous_friction": 0.5, "velocity_limit": 1.0},
     "path": {"random": {"seed": 2}}},
    {"robot": {"name": "planar_2r", "torque_limit": [3.0, 1.0]}, "path": {"waypoints": [[-1.0, 0.5], [1.0, -0.5]]}},
    {"robot": {"name": "pendulum", "torque_limit": [2.0]}, "path": {"waypoints": [[2.5], [HORIZONTAL], [2.5]]}},
], ids=["ur5-tight", "panda-friction-velocity", "planar_2r", "pendulum"])
def test_the_compiled_boundary_screen_is_the_numpy_boundary_check(mapping):
    """feasibility._boundary_admissible (the compiled screen the engine's presolve runs first)
    says admissible exactly where _boundary returns no reason, at every point of a grid taken as
    a start and as an end, at rest and moving; both verdicts occur."""
    from toppbench.methods.phase_plane.feasibility import _boundary, _boundary_admissible, _point, _zero_small_inertia
    from toppbench.methods.phase_plane.table import PathTable

    problem = problem_from_mapping(mapping)
    d = _zero_small_inertia(PathTable.build(problem).path_constraints(np.linspace(0.0, 1.0, 201)))
    limit = problem.constraint_limit
    seen = set()
    for i in range(d.s.size):
        point = _point(d, i)
        for speed in (0.0, 1e-6, 0.5, 3.0, 1e200):
            for where in (Obstruction.START, Obstruction.END):
                expected = _boundary(problem, point, speed, where) is None
                assert _boundary_admissible(point, limit, speed, where) == expected, (i, speed, where)
                seen.add(expected)
    assert seen == {True, False}


def _least_torque_by_search(problem, s, joint, speeds, rows_held):
    """min |τ_joint| over a grid of ṡ and every s̈ that keeps the rows ``rows_held`` within their limits."""
    d = problem.path_constraints(np.array([s]))
    limit = problem.constraint_limit
    best = np.inf
    sdd = np.linspace(-400.0, 400.0, 400_001)[:, None]
    for speed in speeds:
        rows = d.inertia * sdd + d.quadratic * speed**2 + d.viscous * speed + d.gravity + d.coulomb  # (S, rows)
        held = np.all(np.abs(rows[:, rows_held]) <= limit[rows_held], axis=1)
        if np.any(held):
            best = min(best, float(np.min(np.abs(rows[held, joint]))))
    return best


def test_the_infeasibility_message_names_the_torque_the_joint_lacks():
    """Issue 29: the message says which joint lacks how much torque, against which load, and its
    limit, in N·m (N for a prismatic joint); the figure is Pinocchio's gravity torque there."""
    turn = pendulum([2.5, HORIZONTAL, 2.5], torque_limit=[2.0])
    result = check_feasibility(turn)
    gravity = abs(float(turn.robot.gravity(turn.path.q(np.array([0.5]))[0])[0]))
    assert gravity > 2.0
    assert result.shortfall is not None and result.shortfall.needed == pytest.approx(gravity, rel=1e-9)
    assert result.shortfall.limit == 2.0 and result.shortfall.unit == "N·m"
    clause = f"hinge needs ≥ {gravity:.3g} N·m to hold against gravity ({gravity:.3g} N·m) at s = 0.5, limit 2 N·m"
    assert clause in result.reason()
    assert result.as_record()["torque_needed"]["needed"] == pytest.approx(gravity, rel=1e-9)
    for name in PRESOLVING:
        solution = get_method(name).solve(turn, MethodOptions(grid=50))
        assert solution.status is Status.INFEASIBLE and clause in solution.message, (name, solution.message)
        assert solution.details["infeasible"]["torque_needed"]["joint"] == "hinge"
    # Leaving rest at horizontal, upwards: the same gravity torque, at the start.
    leave = check_feasibility(pendulum([HORIZONTAL, 2.5], torque_limit=[2.0]))
    assert f"cannot leave rest: hinge needs ≥ {gravity:.3g} N·m to hold against gravity" in leave.reason()
    assert "at s = 0, limit 2 N·m" in leave.reason()
    # A prismatic joint held by Coulomb friction: a force, overcome.
    slider = problem_from_mapping({"robot": {"name": "point_mass", "coulomb_friction": [20.0]},
                                   "path": {"waypoints": [[0.0], [0.5]]}})
    assert ("slider needs ≥ 20 N to overcome Coulomb friction (20 N) at s = 0, limit 10 N"
            in check_feasibility(slider).reason())


def test_the_torque_named_is_the_least_any_admissible_motion_needs():
    """Where another limit bounds s̈ (a joint acceleration limit at rest; the other joint on the
    path) the figure is the least |τ| over every s̈ (and ṡ) the other limits leave: a search over
    a fine grid of them finds nothing below it and comes within 1e-3 of it."""
    at_rest = pendulum([HORIZONTAL, 0.0], torque_limit=[2.0], acceleration_limit=[0.1])
    result = check_feasibility(at_rest)
    shortfall = result.shortfall
    assert shortfall is not None and shortfall.within == ("hinge (acceleration)",) and shortfall.path_velocity == 0.0
    assert "with s̈ = " in result.reason() and "the bound of hinge (acceleration)" in result.reason()
    found = _least_torque_by_search(at_rest, 0.0, 0, [0.0], [1])
    assert shortfall.needed <= found * (1 + 1e-12) and found == pytest.approx(shortfall.needed, rel=1e-3)

    pair = problem_from_mapping({"robot": {"name": "planar_2r", "torque_limit": [7.58, 0.747]}, "path": {
        "waypoints": [[-1.111, 2.063], [0.076, -0.982], [-1.628, -0.074], [-0.619, 0.615]]}})
    result = check_feasibility(pair)
    assert result.obstruction is Obstruction.PATH and set(result.limits) == {"joint1", "joint2"}
    shortfall = result.shortfall
    assert shortfall is not None and shortfall.joint == "joint1" and shortfall.within == ("joint2",)
    speeds = np.concatenate(([0.0], np.geomspace(1e-3, 30.0, 60)))
    found = _least_torque_by_search(pair, result.s, 0, speeds, [1])
    assert shortfall.needed <= found * (1 + 1e-9) and found == pytest.approx(shortfall.needed, rel=1e-3)
    assert shortfall.needed > 7.58
