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


@pytest.mark.parametrize("grid", [1, 2, 40])
@pytest.mark.parametrize("scheme", ["hermite", "quadratic"])
@pytest.mark.parametrize("name", ["planar_2r_velocity", "ur5"])
def test_the_numeric_lp_is_the_jacobian_of_the_symbolic_rows(name, scheme, grid):
    """linear_program writes the LP in numpy: the same sparsity, matrix, row bounds and cost as
    the Jacobian of transcription.build's rows (what the LP methods built symbolically before)."""
    import casadi as ca
    import scipy.sparse as sparse

    from toppbench.methods.casadi import linear_program, transcription

    problem = problem_from_mapping(PROBLEMS[name])
    transcribed = transcription.transcribe(problem, grid, scheme)
    nlp = transcription.build(scheme, transcribed.shape[1], grid, False)
    zero = ca.DM.zeros(nlp["x"].numel())
    symbolic = ca.Function("lp", [nlp["p"]], [ca.jacobian(nlp["g"], nlp["x"]), ca.substitute(nlp["g"], nlp["x"], zero),
                                              ca.gradient(nlp["f"], nlp["x"])])
    jacobian, offset, gradient = symbolic(transcribed.p)
    pattern = jacobian.sparsity()
    expected = sparse.csc_matrix((np.array(jacobian.nonzeros()), pattern.row(), pattern.colind()), shape=jacobian.shape)
    lp = linear_program.linear_program(transcribed)
    assert lp.structure.shape == expected.shape
    assert lp.structure.column_starts.tolist() == expected.indptr.tolist()
    assert lp.structure.row_indices.tolist() == expected.indices.tolist()
    scale = np.max(np.abs(expected.data))
    assert np.max(np.abs(lp.values - expected.data)) <= 1e-12 * scale
    offset = np.asarray(offset, dtype=float).ravel()
    finite = np.isfinite(transcribed.lbg)
    assert np.array_equal(np.isfinite(lp.lower), finite)
    assert np.max(np.abs(lp.lower[finite] - (transcribed.lbg - offset)[finite])) <= 1e-12
    assert np.max(np.abs(lp.upper - (transcribed.ubg - offset))) <= 1e-12
    assert np.max(np.abs(lp.cost - np.asarray(gradient, dtype=float).ravel())) <= 1e-15


@pytest.mark.parametrize("method", ["casadi-highs", "casadi-ipqp"])
def test_the_presolve_says_where_when_the_lp_has_no_optimum(method):
    """The presolve runs after an LP without optimum: a turn above horizontal (gravity 2.45 > 2.0
    where m = 0) is infeasible at s = 0.5, and the answer says so."""
    robot = with_drives("pendulum", load_model("pendulum"), torque_limit=[2.0])
    problem = PathProblem("turn", robot, SplinePath(np.array([[2.5], [np.pi / 2], [2.5]])))
    solution = get_method(method).solve(problem, MethodOptions(grid=50))
    assert solution.status is Status.INFEASIBLE and "on the path at s=0.5" in solution.message
    assert solution.profile is None
