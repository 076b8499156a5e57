"""switching-robust: switching points on the MVC, against independent fine-grid references."""

import numpy as np
import pytest

from reference import gantry_model
from toppbench.methods import MethodOptions, Status, get_method
from toppbench.problem_file import problem_from_mapping
from toppbench.robots import PathProblem, SplinePath, with_drives
from toppbench.robots.catalog import load_model
from toppbench.verify import verify

ROBUST = get_method("switching-robust")


def fine_grid_reference(problem, method="toppra"):
    """toppra at N = 4000, 8000, 16000, Richardson-extrapolated for T(N) = T* + c/N + d/N²."""
    t1, t2, t3 = (get_method(method).solve(problem, MethodOptions(grid=n)).duration for n in (4000, 8000, 16000))
    first, second = 2 * t2 - t1, 2 * t3 - t2
    return (4 * second - first) / 3


def accepted(problem, solution):
    assert solution.status is Status.OK, solution.message
    verdict = verify(problem, solution)
    assert verdict.success, verdict.reason
    return verdict


def inertia_terms(problem, s):
    """m(s) = ID(q, 0, q') - ID(q, 0, 0), computed here from inverse dynamics only."""
    path, robot = problem.path, problem.robot
    q, tangent = path.q(s), path.dq_ds(s)
    zero = np.zeros_like(q)
    return robot.inverse_dynamics(q, zero, tangent) - robot.inverse_dynamics(q, zero, zero)


def test_where_the_faithful_method_fails_at_the_mvc_the_robust_one_succeeds():
    problem = problem_from_mapping({"robot": {"name": "planar_2r"},
                                    "path": {"waypoints": [[-1.0, 0.0], [0.0, 2.0], [1.0, 0.0]]}})
    faithful = get_method("switching").solve(problem, MethodOptions())
    assert faithful.status is Status.FAILED and "maximum-velocity curve" in faithful.message
    solution = ROBUST.solve(problem, MethodOptions())
    verdict = accepted(problem, solution)
    assert verdict.max_torque_violation <= 1e-4
    assert abs(verdict.duration - fine_grid_reference(problem)) / verdict.duration <= 1e-4
    assert solution.details["switching_points"], "the MVC contact needs a switching point"


def test_zero_inertia_switching_point():
    problem = problem_from_mapping({"robot": {"name": "planar_2r"}, "path": {"random": {"seed": 0}}})
    solution = ROBUST.solve(problem, MethodOptions())
    verdict = accepted(problem, solution)
    singular = [p for p in solution.details["switching_points"] if p["kind"] == "singular"]
    assert singular
    for point in singular:
        # Independently: some joint's inertia term m_j(s) changes sign across the point.
        m = inertia_terms(problem, np.array([point["s"] - 1e-4, point["s"] + 1e-4]))
        assert np.any(np.sign(m[0]) != np.sign(m[1]))
    assert abs(verdict.duration - fine_grid_reference(problem)) / verdict.duration <= 1e-4


def test_viscous_friction_with_mvc_contact():
    problem = problem_from_mapping({"robot": {"name": "planar_2r", "armature": 0.05, "viscous_friction": 0.5},
                                    "path": {"random": {"seed": 0}}})
    solution = ROBUST.solve(problem, MethodOptions())
    verdict = accepted(problem, solution)
    assert solution.details["switching_points"]
    # toppra-viscous bounds the friction conservatively: never faster, and close at a fine grid.
    conservative = get_method("toppra-viscous").solve(problem, MethodOptions(grid=4000))
    assert verify(problem, conservative).success
    assert verdict.duration <= conservative.duration * (1 + 1e-9)
    assert (conservative.duration - verdict.duration) / verdict.duration <= 2e-3
    # The exact-friction transcription converges to it from above.
    casadi = get_method("casadi").solve(problem, MethodOptions(grid=2000))
    assert 0.0 <= (casadi.duration - verdict.duration) / verdict.duration <= 1e-3


@pytest.mark.parametrize("robot, seed", [("ur5", 0), ("ur5", 1), ("ur5", 2), ("panda", 0), ("panda", 1), ("panda", 2)])
def test_random_paths_on_six_and_seven_dof_arms_are_accepted(robot, seed):
    problem = problem_from_mapping({"robot": {"name": robot}, "path": {"random": {"seed": seed}}})
    solution = ROBUST.solve(problem, MethodOptions())
    accepted(problem, solution)
    # Every recorded switching point lies on the final profile (superseded ones are dropped).
    law = solution.profile.time_law()
    for point in solution.details["switching_points"]:
        speed = np.interp(point["s"], law.s, law.path_velocity)
        assert speed == pytest.approx(point["path_velocity"], rel=1e-3, abs=1e-4)


def test_agrees_with_the_faithful_method_where_that_succeeds():
    gantry = PathProblem("gantry", with_drives("gantry", gantry_model(2.0, 1.0, (40.0, 5.0))),
                         SplinePath(np.array([[0.0, 0.0], [0.5, 0.5]])))
    pendulum = PathProblem("p", with_drives("pendulum", load_model("pendulum"), viscous_friction=[1.0]),
                           SplinePath(np.array([[-1.0], [1.0]])))
    for problem in (gantry, pendulum):
        faithful = get_method("switching").solve(problem, MethodOptions())
        robust = ROBUST.solve(problem, MethodOptions())
        assert faithful.status is Status.OK and robust.status is Status.OK
        assert robust.details["integrated_duration"] == pytest.approx(faithful.details["integrated_duration"], rel=1e-8)


def test_a_start_speed_above_the_mvc_is_infeasible():
    problem = problem_from_mapping({"robot": {"name": "planar_2r"}, "path": {"random": {"seed": 0}},
                                    "boundary": {"start_path_speed": 50.0}})
    solution = ROBUST.solve(problem, MethodOptions())
    assert solution.status is Status.INFEASIBLE and "above the maximum-velocity curve" in solution.message


@pytest.mark.parametrize("robot", ["planar_2r", "ur5"])
def test_coulomb_friction_kinks_are_judged_one_sided(robot):
    # Joints reverse along these paths: Coulomb friction flips sign there, an s̈ jump at a knot.
    # The self-check must judge each side with its own friction (not call a good profile bad).
    problem = problem_from_mapping({"robot": {"name": robot, "coulomb_friction": 0.3, "viscous_friction": 0.2,
                                              "armature": 0.05}, "path": {"random": {"seed": 1}}})
    tangent = problem.path.dq_ds(np.linspace(0.0, 1.0, 2001))
    assert np.any(np.diff(np.sign(tangent), axis=0) != 0)  # some joint does reverse
    solution = ROBUST.solve(problem, MethodOptions())
    verdict = accepted(problem, solution)
    assert verdict.max_torque_violation <= 1e-7
    assert solution.details["self_check_excess"] <= 1e-7


def test_switching_points_are_refined_lazily_and_in_order():
    """The solve's candidates: the full list's points in its order, each grid interval refined
    only when the points before it have been read, and once however often they are read."""
    from toppbench.methods.phase_plane.integrator import CompiledIntegrator, IntegrationSettings
    from toppbench.methods.phase_plane.switching_points import LazyList, MvcAnalysis

    problem = problem_from_mapping({"robot": {"name": "ur5"}, "path": {"random": {"seed": 0}}})
    integrator = CompiledIntegrator(problem, IntegrationSettings(rtol=1e-10, atol=1e-11))
    analysis = MvcAnalysis(problem, 2000, 1e-6, table=integrator.table)
    every = analysis.switching_points()
    assert len(every) >= 3 and [p.s for p in every] == sorted(p.s for p in every)
    refined = []
    singular_joints = analysis.singular_joints
    analysis.singular_joints = lambda a, b: refined.append(a) or singular_joints(a, b)
    lazy = LazyList(analysis.iter_switching_points())
    assert next(iter(lazy)) == every[0]
    assert 1 <= len(refined) <= 2  # the first point's interval, and the next one's
    assert list(lazy) == every and list(lazy) == every
    lazily = len(refined)
    refined.clear()
    analysis.switching_points()
    assert lazily == len(refined)  # read to the end twice, every interval refined once


def test_the_profile_built_piece_by_piece_is_the_join_of_its_pieces(monkeypatch):
    """KnotProfile.curve() extends its joined curve as pieces come and cuts go: at every call of
    a solve with several braking arcs it is bitwise KnotCurve.join of the pieces."""
    from toppbench.methods import switching_robust
    from toppbench.methods.phase_plane.integrator import KnotCurve

    incremental = switching_robust.KnotProfile.curve
    calls = []

    def checked(profile):
        got = incremental(profile)
        expected = KnotCurve.join([piece.curve for piece in profile.pieces])
        for name in ("s", "b", "slope_start", "slope_end"):
            assert np.array_equal(getattr(got, name), getattr(expected, name)), name
        calls.append(len(profile.pieces))
        return got

    monkeypatch.setattr(switching_robust.KnotProfile, "curve", checked)
    problem = problem_from_mapping({"robot": {"name": "ur5"}, "path": {"random": {"seed": 0}}})
    accepted(problem, ROBUST.solve(problem, MethodOptions(grid=None)))
    assert len(calls) >= 5 and max(calls) >= 5  # several arcs, each cutting the profile built so far
