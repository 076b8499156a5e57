"""CPU benchmarks of each method's solve (run by `make bench-cpu`, not by `make test`).

The same 6-DOF and 7-DOF default-suite paths for every method; the comparison that matters is
the ratio to toppra N=1000 measured in the same run (printed by bench.experiments.cpu_ratios).
"""

import pytest

from toppbench.case import problem_of
from toppbench.methods.base import MethodOptions, get_method, warm_up
from toppbench.suite import load_suite

PROBLEMS = ("ur5-s0-rigid", "panda-s0-rigid")
CASES = [("toppra", 100), ("toppra", 1000), ("toppra-viscous", 1000), ("casadi", 100), ("casadi", 1000),
         ("switching-robust", None),
         # the peers (issue 27): Drake's Toppra and the C++ toppra library through toppbench's binding
         ("drake-toppra", 100), ("drake-toppra", 1000), ("toppra-cpp", 100), ("toppra-cpp", 1000)]
# The paper's method on a problem it solves (no MVC contact), against toppra-viscous.
SWITCHING_PROBLEMS = ("two_link_urdf", "pendulum_viscous")
SWITCHING_CASES = [("toppra-viscous", 1000), ("switching", None), ("switching-robust", None)]
# Rounds per case: the median of 7 stays put when one or two rounds are slowed by the machine
# (with 3, two slow rounds of ur5-s0-rigid moved its median by 60 %).
ROUNDS = 7
_SUITE = {p.name: p for p in load_suite("default").problems}


def _problem(name):
    entry = _SUITE[name]
    return problem_of({"problem": name, "spec": entry.spec, "base_dir": entry.base_dir})


@pytest.mark.parametrize("problem_name", PROBLEMS)
@pytest.mark.parametrize("method, grid", CASES, ids=[f"{m}-{g}" if g else m for m, g in CASES])
def test_solve_cpu(benchmark, problem_name, method, grid):
    _measure(benchmark, problem_name, method, grid)


@pytest.mark.parametrize("problem_name", SWITCHING_PROBLEMS)
@pytest.mark.parametrize("method, grid", SWITCHING_CASES, ids=[f"{m}-{g}" if g else m for m, g in SWITCHING_CASES])
def test_switching_cpu(benchmark, problem_name, method, grid):
    _measure(benchmark, problem_name, method, grid)


def _measure(benchmark, problem_name, method, grid):
    problem = _problem(problem_name)
    solver = get_method(method)
    options = MethodOptions(grid=grid)
    compile_s = warm_up(solver)  # one-time JIT compilation, reported apart
    solver.solve(problem, options)  # warm: NLP built, libraries loaded
    benchmark.extra_info.update({"problem": problem_name, "method": method, "grid": grid, "compile_s": compile_s})
    # Setup + solve, as the targets compare them (the runner reports them apart).
    solution = benchmark.pedantic(solver.solve, args=(problem, options), rounds=ROUNDS, iterations=1)
    assert solution.profile is not None


# casadi's second-order transcription (issue 17): Ipopt and the HiGHS and ipqp variants, on the same paths,
# and on a 7-DOF path with joint velocity and acceleration limits (with toppra beside them).
CASADI_CASES = [("casadi", 200), ("casadi", 1000), ("casadi-highs", 200), ("casadi-highs", 1000),
                ("casadi-ipqp", 200), ("casadi-ipqp", 1000)]
LIMITED = {"robot": {"name": "panda", "velocity_limit": "urdf", "acceleration_limit": [4.0] * 7},
           "path": {"random": {"seed": 0}}}


@pytest.mark.parametrize("problem_name", PROBLEMS)
@pytest.mark.parametrize("method, grid", CASADI_CASES, ids=[f"{m}-{g}" for m, g in CASADI_CASES])
def test_casadi_solve_cpu(benchmark, problem_name, method, grid):
    test_solve_cpu(benchmark, problem_name, method, grid)


@pytest.mark.parametrize("method, grid", CASADI_CASES + [("toppra", 1000)],
                         ids=[f"{m}-{g}" for m, g in CASADI_CASES + [("toppra", 1000)]])
def test_casadi_solve_cpu_with_kinematic_limits(benchmark, method, grid):
    from toppbench.problem_file import problem_from_mapping

    problem = problem_from_mapping(LIMITED)
    solver = get_method(method)
    options = MethodOptions(grid=grid)
    solver.solve(problem, options)  # warm: NLP built, libraries loaded
    benchmark.extra_info.update({"problem": "panda-random0-velocity+acceleration", "method": method, "grid": grid})
    solution = benchmark.pedantic(solver.solve, args=(problem, options), rounds=ROUNDS, iterations=1)
    assert solution.profile is not None
