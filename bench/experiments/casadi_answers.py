"""The CasADi LP methods' answers on the default suite, verified, as one CSV (and a comparison).

``python -m toppbench.experiments.casadi_answers --out FILE [--grid 1000]`` solves every
problem of the default suite with ``casadi-ipqp`` and ``casadi-highs`` at N = ``grid``, verifies
each answer and writes one row per (problem, method): status, verdict, ``repr`` of the
duration and the verified torque violation. ``--compare BEFORE AFTER`` prints every row whose
status or verdict differs and the largest duration difference of rows verified in both; exit
code 1 when a row that verified before no longer does. Run it with OMP_NUM_THREADS=1
OPENBLAS_NUM_THREADS=1; it imports only ``toppbench.*`` (runs with another checkout's
environment too).
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

from toppbench.case import problem_of
from toppbench.methods.base import MethodOptions, get_method
from toppbench.suite import load_suite
from toppbench.verify import verify

METHODS = ("casadi-ipqp", "casadi-highs")
FIELDS = ("problem", "method", "status", "verified", "duration", "torque_violation")
MAX_GRID = 100_000


def answers(grid: int) -> list[dict[str, str]]:
    rows = []
    for entry in sorted(load_suite("default").problems, key=lambda p: p.name):
        problem = problem_of({"problem": entry.name, "spec": dict(entry.spec), "base_dir": entry.base_dir})
        for method in METHODS:
            solution = get_method(method).solve(problem, MethodOptions(grid=grid))
            check = verify(problem, solution) if solution.profile is not None else None
            rows.append({"problem": entry.name, "method": method, "status": solution.status.value,
                         "verified": str(bool(check and check.success)),
                         "duration": repr(solution.duration), "torque_violation":
                         repr(check.max_torque_violation) if check else ""})
            print(*rows[-1].values(), flush=True)
    return rows


def compare(before: Path, after: Path) -> int:
    def read(path: Path) -> dict[tuple[str, str], dict[str, str]]:
        with path.open() as handle:
            return {(r["problem"], r["method"]): r for r in csv.DictReader(handle)}
    old, new = read(before), read(after)
    worst, lost = 0.0, 0
    for key in sorted(set(old) | set(new)):
        a, b = old.get(key), new.get(key)
        if a is None or b is None or (a["status"], a["verified"]) != (b["status"], b["verified"]):
            print("differs:", key, a and (a["status"], a["verified"]), b and (b["status"], b["verified"]))
            lost += int(a is not None and a["verified"] == "True" and (b is None or b["verified"] != "True"))
        elif a["verified"] == "True":
            worst = max(worst, abs(float(a["duration"]) - float(b["duration"])))
    print(f"largest duration difference among rows verified in both: {worst:.3g} s; rows no longer verified: {lost}")
    return 1 if lost else 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m toppbench.experiments.casadi_answers", description=__doc__)
    parser.add_argument("--out", type=Path)
    parser.add_argument("--grid", type=int, default=1000, help=f"N (1..{MAX_GRID}, default 1000)")
    parser.add_argument("--compare", nargs=2, type=Path, metavar=("BEFORE", "AFTER"))
    args = parser.parse_args(argv)
    if args.compare:
        return compare(*args.compare)
    if args.out is None:
        print("--out: required (or --compare BEFORE AFTER)", file=sys.stderr)
        return 2
    if not 1 <= args.grid <= MAX_GRID:
        print(f"--grid: expected an integer in 1..{MAX_GRID}, got {args.grid}", file=sys.stderr)
        return 2
    rows = answers(args.grid)
    with args.out.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, FIELDS)
        writer.writeheader()
        writer.writerows(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
