"""Discretization schemes and warm start, against the committed default-suite references.

Run: ``.venv/bin/python -m toppbench.experiments.schemes`` (about a minute on 2 cores).
Prints, per problem, method, scheme and N: the verified duration's gap to the reference and the
verified torque violation; then casadi's Ipopt iterations and solve CPU cold and warm-started
from toppra's profile.
"""

from __future__ import annotations

import os

for _variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_variable] = "1"  # as in the runner's workers; before numpy is imported

from pathlib import Path  # noqa: E402

from toppbench.case import problem_of  # noqa: E402
from toppbench.methods.base import MethodOptions, get_method  # noqa: E402
from toppbench.reference import ReferenceTable  # noqa: E402
from toppbench.suite import load_suite  # noqa: E402
from toppbench.verify import verify  # noqa: E402

PROBLEMS = ("pendulum_swing", "planar_2r-s0-rigid", "ur5-s0-rigid", "panda-s0-rigid", "panda-s0-drives")
SCHEMES = {"toppra": ("interpolation", "collocation"), "toppra-viscous": ("interpolation", "collocation"),
           "casadi": ("hermite", "quadratic", "endpoints", "midpoint")}


def main() -> None:
    suite = load_suite("default")
    references = ReferenceTable(Path("results") / "default" / "reference.csv")
    entries = {p.name: p for p in suite.problems}
    print("problem | method | scheme | N | gap | violation")
    for name in PROBLEMS:
        entry = entries[name]
        problem = problem_of({"problem": name, "spec": entry.spec, "base_dir": entry.base_dir})
        reference = references.duration(name)
        for method, schemes in SCHEMES.items():
            viscous = problem.robot.has_viscous_friction
            if (method == "toppra" and viscous) or (method == "toppra-viscous" and not viscous):
                continue  # toppra cannot model viscous friction; without it toppra-viscous is toppra
            for scheme in schemes:
                for grid in (100, 1000):
                    options = MethodOptions(grid=grid, extra={"discretization": scheme})
                    solution = get_method(method).solve(problem, options)
                    verdict = verify(problem, solution)
                    gap = (verdict.duration - reference) / reference if reference else float("nan")
                    print(f"{name} | {method} | {scheme} | {grid} | {gap:+.2e} | {verdict.max_torque_violation:.2e}")
    print()
    print("problem | N | cold iterations | cold solve s | warm iterations | warm solve s")
    for name in PROBLEMS:
        entry = entries[name]
        problem = problem_of({"problem": name, "spec": entry.spec, "base_dir": entry.base_dir})
        for grid in (100, 1000):
            cold = get_method("casadi").solve(problem, MethodOptions(grid=grid))
            start_from = "toppra-viscous" if problem.robot.has_viscous_friction else "toppra"
            guess = get_method(start_from).solve(problem, MethodOptions(grid=grid)).profile
            warm = get_method("casadi").solve(problem, MethodOptions(grid=grid, extra={"warm_start": guess}))
            print(f"{name} | {grid} | {cold.details['iterations']} | {cold.solve_s:.3f} | "
                  f"{warm.details['iterations']} | {warm.solve_s:.3f}")


if __name__ == "__main__":
    main()
