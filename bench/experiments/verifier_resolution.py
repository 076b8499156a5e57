"""The verifier's own resolution on a torque violation: how far it moves when only the sampling moves.

The verifier judges an answer on a uniform time grid (the finer of 1 ms and 4000 samples) plus
every knot of the profile. Solving each problem of the ``guard`` suite once per method and
verifying the same answer on a few other grids (4001 samples / 0.999 ms, 8000 / 0.5 ms,
2000 / 2 ms) shows how much of a measured violation is the verifier's sampling, not the answer:
the regression guard's limits (``toppbench.guard``) must not be finer than that.

Run (about a minute on the project's 2-core machine)::

    OMP_NUM_THREADS=1 .venv/bin/python -m toppbench.experiments.verifier_resolution

Prints one line per (problem, method): the violation on each grid, its spread (largest minus
smallest) and that spread relative to the violation; then the largest of each.
"""

from __future__ import annotations

from toppbench.api import solve
from toppbench.case import problem_of
from toppbench.suite import load_suite
from toppbench.verify import verify

METHODS = (("switching-robust", None), ("casadi", 100), ("toppra-viscous", 1000))
GRIDS = ((4000, 1e-3), (4001, 0.999e-3), (8000, 0.5e-3), (2000, 2e-3))
"""(min_samples, max_step) of each time grid; the first is the verifier's default."""


def main() -> int:
    largest, largest_relative = 0.0, 0.0
    for entry in load_suite("guard").problems:
        problem = problem_of({"problem": entry.name, "spec": entry.spec, "base_dir": entry.base_dir})
        for method, grid in METHODS:
            result = solve(problem, method, grid=grid)
            if not result.verified:
                continue
            values = [verify(problem, result.solution, min_samples=samples, max_step=step).max_torque_violation
                      for samples, step in GRIDS]
            spread = max(values) - min(values)
            relative = spread / max(values) if max(values) > 0.0 else 0.0
            largest, largest_relative = max(largest, spread), max(largest_relative, relative)
            print(f"{entry.name:16} {method:17} {' '.join(f'{v:.3e}' for v in values)}  spread {spread:.2e} "
                  f"({relative:.1%})", flush=True)
    print(f"largest spread {largest:.2e}, largest relative spread {largest_relative:.1%}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
