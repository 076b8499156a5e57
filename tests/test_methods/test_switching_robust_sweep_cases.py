"""switching-robust on paths of the UR5 + panda sweeps (rigid, drives, velocity + acceleration
limits, repeated waypoints) that it once failed, each next to a singular point.

In the first test both forward branches run into a zero-inertia point of the determining joint
(its coefficient of s̈ changes sign) with that joint at its limit and s̈ finite: a singular point
the branch passes through. The step onto the event used to integrate s̈ = 0/0 there, land far off, hold the joint at
the opposite limit and shrink the step to nothing ("step size underflow"). The problems are the
sweeps' own entries (results/sweeps/*.toml); the verifier judges the answer.
"""

import pytest

from toppbench.methods import MethodOptions, Status, get_method
from toppbench.problem_file import problem_from_mapping
from toppbench.verify import verify


def sweep_problem(robot: str, seed: int, waypoints: int = 5, **robot_options):
    """The sweep's entry ``{robot}-s{seed}`` (see the sweep file's [[problems]]; ``waypoints`` as
    ``toppbench sweep --waypoints``); ``robot_options`` as the drives sweep's (armature, viscous_friction)."""
    return problem_from_mapping({"robot": {"name": robot, **robot_options},
                                 "path": {"random": {"seed": seed, "waypoints": waypoints, "range_fraction": 0.5}}},
                                ".", default_name=f"{robot}-s{seed}")


def solved_and_verified(problem):
    """switching-robust's answer to ``problem``: ``ok`` and accepted by the verifier (its verdict)."""
    solution = get_method("switching-robust").solve(problem, MethodOptions())
    assert solution.status is Status.OK, solution.message
    verdict = verify(problem, solution)
    assert verdict.success, verdict.reason
    return verdict


# panda-s70, panda-s143: the forward branch through the singular point underflowed; ur5-s132:
# after it the row whose inertia had vanished "crossed its limit" inside the zero-inertia band
# (its s̈ term ~ 0) and ended the branch as if at the MVC; ur5-s55: the knot at such a point
# took its slope from that row (0/0) and the self-check rejected a profile the verifier accepts.
@pytest.mark.parametrize(("robot", "seed"), [("panda", 70), ("panda", 143), ("ur5", 132), ("ur5", 55)])
def test_branch_through_zero_inertia_point_is_verified(robot, seed):
    problem = sweep_problem(robot, seed)
    solved_and_verified(problem)


def casadi_bound(problem, solution, spread):
    """The CasADi transcription at N = 1000, verified feasible: above the optimum by at most its
    discretisation error, ``spread`` relative (on panda-s383 N = 1000, 2000, 4000 give 1.28e-5,
    4.2e-6, 1.7e-6 above the answer, converging on it; ur5-s103 7.3e-6, ur5-s409 7.0e-6 at 1000)."""
    casadi = get_method("casadi").solve(problem, MethodOptions(grid=1000))
    assert verify(problem, casadi).success
    assert 0.0 <= casadi.duration - solution.duration <= spread * solution.duration


# ur5-s201: at the singular point s* = 0.3198 of joint 0, joint 1 is within 4.4e-6 of its limit.
# The arcs started on the limiting-slope line (first order), where joint 0's own s̈ (0/0 in x) is
# off the curve's by ~ds̈/ds·x, and the straight bridge between the starts (s̈ = s̈* on it) broke
# joint 1 by 3.4e-6 at the braking arc's start; the accelerating arc is bounded by joint 1 there.
def test_singular_point_next_to_a_nearly_active_row_holds_every_limit():
    problem = sweep_problem("ur5", 201)
    solution = get_method("switching-robust").solve(problem, MethodOptions())
    assert solution.status is Status.OK, solution.message
    for max_step in (None, 1e-5):
        verdict = verify(problem, solution) if max_step is None else verify(problem, solution, max_step=max_step)
        assert verdict.success, verdict.reason
        assert verdict.max_torque_violation <= 1e-7


# panda-s383: the forward branch rides joint 6 at its limit into a zero of its inertia on the MVC;
# just before it, joint 3 "reached its limit" judged with joint 6's s̈ (0/0 noise there) and took
# over with s̈ = +0.47 instead of -1.77: the profile exceeded joint 1 by 25 %. ur5-s103: the
# forward branch stops on the MVC exactly where the final branch passes it (a singular point;
# tested with the trough cases below).
@pytest.mark.parametrize(("robot", "seed"), [("panda", 383)])
def test_no_hand_over_on_the_noise_next_to_a_zero_inertia_point(robot, seed):
    problem = sweep_problem(robot, seed)
    verdict = solved_and_verified(problem)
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
    verdict = solved_and_verified(problem)
    assert verdict.max_torque_violation <= 1e-7
    casadi_bound(problem, verdict, spread)


DRIVES = {"armature": 0.05, "viscous_friction": 0.5}
# ur5-s47 of results/sweeps/sweep-ur5-panda-50-repeat.toml: the fourth waypoint repeated (the path stops there).
REPEAT_WAYPOINTS = [[1.519287, 1.593848, -0.109389, -2.489869, 2.933317, -1.126259],
                    [-1.882872, 2.247867, 0.0413, -2.015394, 1.573715, 1.840836],
                    [0.338217, 2.021541, 0.348305, -0.416641, -1.191733, 1.347283],
                    [2.526938, -1.925049, 0.346193, -2.755175, 0.320872, -2.435157],
                    [2.526938, -1.925049, 0.346193, -2.755175, 0.320872, -2.435157],
                    [1.605904, 2.854166, 1.398382, 1.386675, 1.45182, 1.238119]]


def _repeat_problem():
    return problem_from_mapping({"robot": {"name": "ur5"}, "path": {"waypoints": REPEAT_WAYPOINTS}}, ".",
                                default_name="ur5-s47-repeat")


# Each once ended "no switching point after it yields a braking arc that meets the profile":
# - ur5-s5, ur5-s90, ur5-s47-repeat: the grid interval that held the turn of Δ also held a
#   singular point, and only the singular point was tried; Δ jumps there but keeps its sign, the
#   turn is a tangent point beside it (before it on ur5-s5 and ur5-s47-repeat, after it on ur5-s90);
# - panda-s118: two joints' inertia vanish in one grid interval, only the first was a candidate;
# - ur5-s103 (with the final branch), ur5-s401 (with a braking arc): the forward branch and one
#   from the other side reach the MVC at one point, a trough of the MVC at a singular point;
# - panda-s166, ur5-s55 with drives: as above, and the interval that ends at the event next to
#   the zero of the determining row's inertia took its end s̈ from that row (noise there), which
#   the self-check rejected; on ur5-s507 (of the 2000-path sweep, sweep-ur5-panda-1000.toml) that
#   noise set off the event itself, and the other row's s̈ there broke a third row;
# - panda-s6 with URDF velocity and 0.7 × acceleration limits: the MVC dips in a V at a singular
#   point narrower than the grid's spacing, Δ turns from + to − there and is + again at the next
#   grid node, so no grid interval showed a turn.
VELOCITY_ACCELERATION = {"velocity_limit": "urdf",
                         "acceleration_limit": [41.86, 21.82, 42.96, 60.88, 234.7, 158.4, 1257.0]}
CASES = [("ur5-s5", lambda: sweep_problem("ur5", 5)), ("ur5-s90", lambda: sweep_problem("ur5", 90)),
         ("ur5-s47-repeat", _repeat_problem), ("panda-s118", lambda: sweep_problem("panda", 118)),
         ("ur5-s103", lambda: sweep_problem("ur5", 103)), ("ur5-s401", lambda: sweep_problem("ur5", 401)),
         ("panda-s166", lambda: sweep_problem("panda", 166)),
         ("ur5-s55-drives", lambda: sweep_problem("ur5", 55, **DRIVES)),
         ("ur5-s507", lambda: sweep_problem("ur5", 507)),
         ("panda-s6-urdf_velocity-acceleration0.7", lambda: sweep_problem("panda", 6, **VELOCITY_ACCELERATION))]


@pytest.mark.parametrize("build", [build for _, build in CASES], ids=[name for name, _ in CASES])
def test_switching_point_beside_or_at_a_singular_point_is_verified_and_optimal(build):
    problem = build()
    verdict = solved_and_verified(problem)
    # toppra at N = 1000 and 2000 converges like c/N here (toppra-viscous with viscous friction,
    # whose bound on it is conservative): its grid error at N = 1000 is about T(1000) − T(2000)
    # twice over, and the exact optimum is at its extrapolation 2 T(2000) − T(1000). Measured:
    # within 0.1 × (T(1000) − T(2000)) of it on every case here.
    reference = get_method("toppra-viscous" if problem.robot.has_viscous_friction else "toppra")
    coarse, fine = (reference.solve(problem, MethodOptions(grid=n)).duration for n in (1000, 2000))
    grid_error = coarse - fine
    assert grid_error > 0.0
    assert verdict.duration <= coarse  # the grid error of N = 1000, or better
    assert abs(verdict.duration - (2.0 * fine - coarse)) <= 0.25 * grid_error, (verdict.duration, coarse, fine)


# ur5-s963 (held-out sweep, sweep-ur5-panda-1000): the braking arc from the singular point at
# s = 0.5796 runs on joint 1; joint 0's bound crosses it at s = 0.456861 and crosses back 0.00195
# further on, inside the next step. The row just left started that step exactly at its limit
# (g = 0), so its crossing back was placed at the step's start, a zero-length segment, and the
# arc stopped as if on the MVC (ṡ 0.548, the MVC is 0.95 there): no switching point met the profile.
def test_bounds_crossing_twice_in_one_step_hand_over_twice():
    problem = sweep_problem("ur5", 963)
    verdict = solved_and_verified(problem)
    assert verdict.max_torque_violation <= 1e-7
    from toppbench.methods.phase_plane.integrator import BACKWARD, EventKind, engine_for
    from toppbench.methods.phase_plane.switching_points import MvcAnalysis

    integrator, _ = engine_for(problem, MethodOptions())
    analysis = MvcAnalysis(problem, 2000, 1e-6, table=integrator.table)
    point = next(p for p in analysis.switching_points() if abs(p.s - 0.5796) < 1e-3)
    arc = integrator.branch(point.backward_start, BACKWARD, start_tolerance=1e-7)
    hand_overs = [(event.joint, round(event.s, 3)) for event in arc.events if event.kind is EventKind.CONSTRAINT]
    assert hand_overs[:2] == [(0, 0.457), (1, 0.455)]
