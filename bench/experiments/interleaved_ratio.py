"""CPU of switching-robust against toppra N=1000, solves interleaved in one process.

``python -m toppbench.experiments.interleaved_ratio [--rounds 15]`` solves ur5-s0-rigid and
panda-s0-rigid of the default suite (setup + solve, ``time.process_time``) with both methods in
turn, ``rounds`` times each after a warm-up, and prints the minimum and median CPU of each and
their ratios. Interleaving puts both methods under the same load at the same moments: on a
shared machine the ratio moves far less than either time (``make bench-cpu`` times each case
in its own block of rounds). Run it with OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1.

``--sweep FILE --count N`` solves the first N problems of a sweep file instead (e.g.
``results/sweeps/sweep-ur5-panda-1000.toml``), and prints one line per problem and the median
and worst ratio of medians over them.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from typing import Any

from toppbench.case import problem_of
from toppbench.methods.base import MethodOptions, get_method, warm_up
from toppbench.suite import load_suite

PROBLEMS = ("ur5-s0-rigid", "panda-s0-rigid")
METHODS = (("toppra", 1000), ("switching-robust", None))
MAX_ROUNDS = 1000
MAX_COUNT = 10_000


def measure(name: str, rounds: int, entries: dict[str, Any] | None = None) -> dict[str, list[float]]:
    """CPU seconds of every round of each method on the problem ``name`` of ``entries`` (a suite's
    problems by name; default: the default suite's)."""
    entry = (entries if entries is not None else {p.name: p for p in load_suite("default").problems})[name]
    problem = problem_of({"problem": name, "spec": dict(entry.spec), "base_dir": entry.base_dir})
    runs: dict[str, tuple[Any, MethodOptions, list[float]]] = {}
    for method, grid in METHODS:
        solver = get_method(method)
        warm_up(solver)
        solver.solve(problem, MethodOptions(grid=grid))  # first-call costs are not the method's
        runs[method] = (solver, MethodOptions(grid=grid), [])
    for _ in range(rounds):
        for solver, options, times in runs.values():
            start = time.process_time()
            solver.solve(problem, options)
            times.append(time.process_time() - start)
    return {method: times for method, (_, _, times) in runs.items()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m toppbench.experiments.interleaved_ratio", description=__doc__)
    parser.add_argument("--rounds", type=int, default=15, help=f"solves per method (1..{MAX_ROUNDS}, default 15)")
    parser.add_argument("--sweep", default=None, help="a sweep file (.toml): its first --count problems instead")
    parser.add_argument("--count", type=int, default=20, help=f"problems of --sweep (1..{MAX_COUNT}, default 20)")
    args = parser.parse_args(argv)
    if not 1 <= args.rounds <= MAX_ROUNDS:
        print(f"--rounds: expected an integer in 1..{MAX_ROUNDS}, got {args.rounds}", file=sys.stderr)
        return 2
    if not 1 <= args.count <= MAX_COUNT:
        print(f"--count: expected an integer in 1..{MAX_COUNT}, got {args.count}", file=sys.stderr)
        return 2
    try:
        problems = load_suite(args.sweep if args.sweep is not None else "default").problems
    except (OSError, ValueError) as error:
        print(f"--sweep: {error}", file=sys.stderr)
        return 2
    names = [p.name for p in problems[: args.count]] if args.sweep is not None else list(PROBLEMS)
    entries = {p.name: p for p in problems}
    ratios = []
    for name in names:
        times = measure(name, args.rounds, entries)
        toppra, robust = times["toppra"], times["switching-robust"]
        ratios.append(statistics.median(robust) / statistics.median(toppra))
        print(f"{name}: toppra N=1000 min {min(toppra) * 1e3:.1f} ms, median {statistics.median(toppra) * 1e3:.1f} ms;"
              f" switching-robust min {min(robust) * 1e3:.1f} ms, median {statistics.median(robust) * 1e3:.1f} ms;"
              f" ratio of minima {min(robust) / min(toppra):.2f}, of medians {ratios[-1]:.2f}"
              f" ({args.rounds} rounds each)", flush=True)
    if len(ratios) > 1:
        print(f"ratio of medians over {len(ratios)} problems: median {statistics.median(ratios):.2f},"
              f" worst {max(ratios):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
