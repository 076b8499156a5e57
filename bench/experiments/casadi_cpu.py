"""CPU of the CasADi LP methods against toppra N=1000, solves interleaved in one process.

``python -m toppbench.experiments.casadi_cpu [--rounds 11] [--methods casadi-ipqp,casadi-highs]``
solves ur5-s0-rigid and panda-s0-rigid of the default suite at N = 1000 with toppra and each
named method in turn (``time.process_time`` around setup + solve), ``rounds`` times after a
warm-up, and prints per method the median CPU, its setup and solve parts (the method's own
``setup_s``, ``solve_s``), the ratio of medians to toppra N=1000 and the duration of its
answer. Run it with OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1. It imports only ``toppbench.*``,
so it also runs with another checkout's environment (the figures before a change).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

from toppbench.case import problem_of
from toppbench.methods.base import MethodOptions, get_method, warm_up
from toppbench.suite import load_suite

PROBLEMS = ("ur5-s0-rigid", "panda-s0-rigid")
GRID = 1000
MAX_ROUNDS = 1000


def measure(name: str, methods: list[str], rounds: int) -> list[str]:
    """One line per method: median CPU, setup, solve, ratio to toppra N=1000, duration."""
    entry = {p.name: p for p in load_suite("default").problems}[name]
    problem = problem_of({"problem": name, "spec": dict(entry.spec), "base_dir": entry.base_dir})
    options = MethodOptions(grid=GRID)
    solvers = {method: get_method(method) for method in ["toppra", *methods]}
    runs: dict[str, list[tuple[float, float, float]]] = {method: [] for method in solvers}
    durations = {}
    for method, solver in solvers.items():
        warm_up(solver)
        durations[method] = solver.solve(problem, options).duration  # first-call costs are not the method's
    for _ in range(rounds):
        for method, solver in solvers.items():
            start = time.process_time()
            solution = solver.solve(problem, options)
            runs[method].append((time.process_time() - start, solution.setup_s, solution.solve_s))
    base = statistics.median(t for t, _, _ in runs["toppra"])
    lines = []
    for method, times in runs.items():
        total, setup, solve = (statistics.median(column) for column in zip(*times))
        lines.append(f"{name} {method} N={GRID}: {total * 1e3:.1f} ms (setup {setup * 1e3:.1f}, solve "
                     f"{solve * 1e3:.1f}), ratio to toppra {total / base:.2f}, duration {durations[method]!r}")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m toppbench.experiments.casadi_cpu", description=__doc__)
    parser.add_argument("--rounds", type=int, default=11, help=f"solves per method (1..{MAX_ROUNDS}, default 11)")
    parser.add_argument("--methods", default="casadi-ipqp,casadi-highs", help="comma-separated method names")
    args = parser.parse_args(argv)
    if not 1 <= args.rounds <= MAX_ROUNDS:
        print(f"--rounds: expected an integer in 1..{MAX_ROUNDS}, got {args.rounds}", file=sys.stderr)
        return 2
    methods = [m for m in args.methods.split(",") if m]
    try:
        for method in methods:
            get_method(method)
    except (KeyError, ValueError) as error:
        print(f"--methods: {error}", file=sys.stderr)
        return 2
    for name in PROBLEMS:
        print("\n".join(measure(name, methods, args.rounds)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
