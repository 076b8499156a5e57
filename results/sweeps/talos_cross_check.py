"""talos_arm's 20 paths of the catalog-arms sweep: switching-robust, toppra (N = 1000) and casadi
(N = 100) side by side, status and verdict, to tell infeasible problems from method faults.
Run from the repository root (about a minute)::

    OMP_NUM_THREADS=1 .venv/bin/python results/sweeps/talos_cross_check.py
"""

from toppbench.api import solve
from toppbench.problem_file import problem_from_mapping


def main() -> None:
    for seed in range(20):
        problem = problem_from_mapping({"name": f"talos_arm-s{seed}", "robot": {"name": "talos_arm"},
                                        "path": {"random": {"seed": seed, "waypoints": 5, "range_fraction": 0.5}}})
        answers = [solve(problem, "switching-robust"), solve(problem, "toppra", grid=1000),
                   solve(problem, "casadi", grid=100)]
        print(f"talos_arm-s{seed}: " + " | ".join(f"{r.method} {r.status.value} verified={r.verified}" for r in answers))


if __name__ == "__main__":
    main()
