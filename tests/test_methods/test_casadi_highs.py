"""casadi-highs and casadi-ipqp: the same transcription as casadi, as a linear program (HiGHS, ipqp)."""

import numpy as np
import pytest

from toppbench.methods import MethodOptions, Status, get_method
from toppbench.problem_file import problem_from_mapping
from toppbench.robots import PathProblem, SplinePath, with_drives
from toppbench.robots.catalog import load_model
from toppbench.verify import verify

PROBLEMS = {
    "planar_2r": {"robot": {"name": "planar_2r"}, "path": {"random": {"seed": 1}}},
    "planar_2r_velocity": {"robot": {"name": "planar_2r", "velocity_limit": [2.0, 3.0]},
                           "path": {"random": {"seed": 1}}},
    "ur5": {"robot": {"name": "ur5"}, "path": {"random": {"seed": 0}}},
}


@pytest.mark.parametrize("method", ["casadi-highs", "casadi-ipqp"])
@pytest.mark.parametrize("scheme", ["hermite", "quadratic"])
@pytest.mark.parametrize("name", sorted(PROBLEMS))
def test_same_optimum_as_ipopt_on_the_same_transcription(name, scheme, method):
    problem = problem_from_mapping(PROBLEMS[name])
    options = MethodOptions(grid=100, extra={"discretization": scheme})
    lp = get_method(method).solve(problem, options)
    nlp = get_method("casadi").solve(problem, options)
    assert lp.status is Status.OK and nlp.status is Status.OK, (lp.message, nlp.message)
    assert lp.details["discretization"] == scheme
    assert abs(lp.duration - nlp.duration) / nlp.duration <= 1e-6
    # Same gridpoints, same knot speeds (Ipopt's interior point stops 1e-10 short of the vertex).
    assert np.array_equal(lp.profile.s, nlp.profile.s)
    assert np.max(np.abs(lp.profile.path_velocity - nlp.profile.path_velocity)) <= 1e-5
    if scheme == "hermite":  # the quadratic scheme exceeds the UR5's torque by 2e-3 at N = 100
        assert verify(problem, lp).success


@pytest.mark.parametrize("method", ["casadi-highs", "casadi-ipqp"])
def test_viscous_friction_is_unsupported(method):
    robot = with_drives("pendulum", load_model("pendulum"), viscous_friction=[1.0])
    problem = PathProblem("v", robot, SplinePath(np.array([[-1.0], [0.8]])))
    solution = get_method(method).solve(problem, MethodOptions(grid=50))
    assert solution.status is Status.UNSUPPORTED and "casadi (Ipopt)" in solution.message


def test_dynamic_infeasibility_is_a_status():
    robot = with_drives("point_mass", load_model("point_mass"))
    problem = PathProblem("fast", robot, SplinePath(np.array([[-0.5], [0.5]])), start_path_speed=5.0)
    solution = get_method("casadi-highs").solve(problem, MethodOptions(grid=50))
    assert solution.status is Status.INFEASIBLE and solution.profile is None
    # ipqp has no infeasibility certificate: it runs out of iterations, and HiGHS decides.
    solution = get_method("casadi-ipqp").solve(problem, MethodOptions(grid=50))
    assert solution.status is Status.INFEASIBLE and solution.profile is None and solution.details["fallback"]
