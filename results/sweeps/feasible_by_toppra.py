"""Independent feasibility of the rows switching-robust did not verify: toppra at N=2000
(toppra-viscous N=1000 with drives), verified by the verifier.

usage: python results/sweeps/feasible_by_toppra.py SUITE RESULTS_CSV PART PARTS > out
(PART of PARTS: the sorted names split round-robin, one process per part). One line per
problem: name, method, N, status, verified (None: not ok), CPU s, message.
"""

from __future__ import annotations

import csv
import sys
import time
import tomllib

from toppbench.methods import MethodOptions, get_method
from toppbench.problem_file import problem_from_mapping
from toppbench.verify import verify

suite, results, part, parts = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
names = sorted(r["problem"] for r in csv.DictReader(open(results)) if r["verified"] != "True")[part::parts]
entries = {e["name"]: e for e in tomllib.load(open(suite, "rb"))["problems"]}
for name in names:
    problem = problem_from_mapping(entries[name], ".", default_name=name)
    method, grid = ("toppra-viscous", 1000) if name.endswith("-drives") else ("toppra", 2000)
    start = time.process_time()
    try:
        solution = get_method(method).solve(problem, MethodOptions(grid=grid))
        verdict = verify(problem, solution) if solution.status.value == "ok" else None
        print(name, method, grid, solution.status.value, None if verdict is None else verdict.success,
              f"{time.process_time() - start:.2f}", solution.message[:100].replace(" ", "_"), flush=True)
    except Exception as error:  # noqa: BLE001
        print(name, method, grid, "EXC", None, f"{time.process_time() - start:.2f}",
              repr(error)[:100].replace(" ", "_"), flush=True)
