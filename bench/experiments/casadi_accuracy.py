"""CPU at equal accuracy: the smallest N at which each method's verified |gap| reaches a target.

Run: ``.venv/bin/python -m toppbench.experiments.casadi_accuracy [problem ...]`` (default: the UR5
and panda paths of ``make bench-cpu``; a few minutes on 2 cores). For each problem and method
it solves on a ladder of N (each case solved twice, the second timed, so one-time builds stay
out), verifies, and prints per N the |gap| to the committed reference
(results/default/reference.csv), the solve CPU and setup + solve CPU; then, per target |gap|
(1e-3, 1e-5), the first N of the ladder that reaches it with a verified answer and its CPU.
"""

from __future__ import annotations

import os

for _variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_variable] = "1"  # as in the runner's workers; before numpy is imported

import sys  # noqa: E402
from pathlib import Path  # noqa: E402

from toppbench.case import problem_of  # noqa: E402
from toppbench.methods.base import MethodOptions, get_method  # noqa: E402
from toppbench.reference import ReferenceTable  # noqa: E402
from toppbench.suite import load_suite  # noqa: E402
from toppbench.verify import verify  # noqa: E402

PROBLEMS = ("ur5-s0-rigid", "panda-s0-rigid")
LADDERS = {
    "toppra": (250, 500, 1000, 2000, 4000, 8000, 16000),
    "casadi-highs": (50, 100, 200, 400, 800, 1600),
    "casadi": (50, 100, 200, 400, 800, 1600),
}
TARGETS = (1e-3, 1e-5)


def main(names: list[str]) -> None:
    entries = {p.name: p for p in load_suite("default").problems}
    references = ReferenceTable(Path("results") / "default" / "reference.csv")
    print("problem | method | N | verified | |gap| | solve CPU s | setup+solve CPU s")
    summary = []
    for name in names:
        entry = entries[name]
        problem = problem_of({"problem": name, "spec": entry.spec, "base_dir": entry.base_dir})
        reference = references.duration(name)
        if reference is None:
            raise SystemExit(f"{name}: no reference duration in results/default/reference.csv")
        for method, ladder in LADDERS.items():
            rows = []
            for grid in ladder:
                options = MethodOptions(grid=grid)
                get_method(method).solve(problem, options)  # builds and loads outside the timing
                solution = get_method(method).solve(problem, options)
                verdict = verify(problem, solution)
                gap = abs(verdict.duration - reference) / reference
                total = solution.setup_s + solution.solve_s
                rows.append((grid, verdict.success, gap, solution.solve_s, total))
                print(f"{name} | {method} | {grid} | {verdict.success} | {gap:.2e} | {solution.solve_s:.4f} "
                      f"| {total:.4f}",
                      flush=True)
            for target in TARGETS:
                hit = next((r for r in rows if r[1] and r[2] <= target), None)
                summary.append((name, method, target, hit))
    print()
    print("problem | method | target |gap| | first N reaching it | solve CPU s | setup+solve CPU s")
    for name, method, target, hit in summary:
        if hit is None:
            print(f"{name} | {method} | {target:g} | not reached (ladder up to N={LADDERS[method][-1]}) | – | –")
        else:
            print(f"{name} | {method} | {target:g} | {hit[0]} | {hit[3]:.4f} | {hit[4]:.4f}")


if __name__ == "__main__":
    main(sys.argv[1:] or list(PROBLEMS))
