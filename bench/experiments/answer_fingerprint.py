"""The switching methods' answers as one CSV, and a comparison of two such files.

``python -m toppbench.experiments.answer_fingerprint --out FILE [--sweeps N]`` solves every
problem of the default suite with ``switching`` and ``switching-robust``, and the first ``N``
problems (default 0) of each committed sweep (``results/sweeps/*.toml``) with
``switching-robust``, verifies each answer, and writes one row per (suite, problem, method):
status, verifier verdict and ``repr`` of the duration (every bit of it).

``python -m toppbench.experiments.answer_fingerprint --compare BEFORE AFTER`` checks that two
such files hold the same rows with the same statuses and verdicts and prints the largest
relative duration difference; exit code 1 when anything differs or that difference exceeds
1e-12 ("answers must not move" when code is restructured), 0 otherwise.

Run it with OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1. It imports only ``toppbench.*``, so the
file also runs as a plain script with another checkout's environment (the answers before a
change).
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path as FilePath

from toppbench.case import problem_of
from toppbench.failures import crash_solution
from toppbench.methods.base import MethodOptions, get_method, warm_up
from toppbench.problem_file import ProblemError
from toppbench.suite import SUITES_DIR, load_suite
from toppbench.verify import DEFAULT_TOLERANCES, verify

SUITE_METHODS = ("switching", "switching-robust")
SWEEP_METHODS = ("switching-robust",)
SWEEPS_DIR = SUITES_DIR.parent.parent / "results" / "sweeps"
"""The committed sweeps of a source checkout (absent from an installed wheel)."""
MAX_SWEEP_PROBLEMS = 100_000
TOLERANCE = 1e-12
"""Largest relative duration difference that still counts as the same answer."""
FIELDS = ("suite", "problem", "method", "status", "verified", "duration")


@dataclass(frozen=True)
class Answer:
    """One method's answer to one problem, as the fingerprint records it."""

    suite: str
    problem: str
    method: str
    status: str
    verified: bool
    duration: float

    @property
    def key(self) -> tuple[str, str, str]:
        return (self.suite, self.problem, self.method)


def _answers(suite_file: str, methods: Sequence[str], limit: int | None) -> Iterator[Answer]:
    """Each answer of ``methods`` on the first ``limit`` problems (None: all) of a suite."""
    suite = load_suite(suite_file)
    names = [p.name for p in suite.problems[:limit]]
    for case in suite.cases(only_method=set(methods), only_problem=set(names)):
        if case.repeat:
            continue
        entry = case.problem
        problem = problem_of({"problem": entry.name, "spec": dict(entry.spec), "base_dir": entry.base_dir})
        method = get_method(case.method)
        try:
            solution = method.solve(problem, MethodOptions(grid=case.grid, extra=case.options))
        except Exception as error:  # an answer too: the same crash before and after
            solution = crash_solution(error)
        verdict = verify(problem, solution, DEFAULT_TOLERANCES)
        duration = solution.duration
        yield Answer(suite.name, entry.name, case.method, solution.status.value, bool(verdict.success),
                     math.nan if duration is None else float(duration))


def fingerprint(out: FilePath, sweeps: int, sweeps_dir: FilePath) -> int:
    """Write the answers to ``out``; the number of rows."""
    for name in SUITE_METHODS:
        warm_up(get_method(name))
    sources: list[tuple[str, Sequence[str], int | None]] = [("default", SUITE_METHODS, None)]
    if sweeps:
        files = sorted(sweeps_dir.glob("*.toml"))
        if not files:
            raise ProblemError(f"--sweeps: no sweep files (*.toml) in {sweeps_dir}")
        sources += [(str(file), SWEEP_METHODS, sweeps) for file in files]
    count = 0
    with open(out, "w", newline="") as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(FIELDS)
        for suite_file, methods, limit in sources:
            for answer in _answers(suite_file, methods, limit):
                writer.writerow([answer.suite, answer.problem, answer.method, answer.status,
                                 str(answer.verified), repr(answer.duration)])
                count += 1
    return count


def read_answers(file: FilePath) -> dict[tuple[str, str, str], Answer]:
    """The rows of a fingerprint file by (suite, problem, method)."""
    with open(file, newline="") as handle:
        reader = csv.DictReader(handle)
        if tuple(reader.fieldnames or ()) != FIELDS:
            raise ProblemError(f"{file}: not an answer fingerprint (expected the columns {', '.join(FIELDS)})")
        try:
            answers = [Answer(r["suite"], r["problem"], r["method"], r["status"], r["verified"] == "True",
                              float(r["duration"])) for r in reader]
        except (TypeError, ValueError) as error:
            raise ProblemError(f"{file}: line {reader.line_num}: not an answer fingerprint row ({error})") from None
    return {a.key: a for a in answers}


def relative_difference(before: float, after: float) -> float:
    """|after - before| / |before|; 0 when both are non-finite alike, inf when only one is finite."""
    if not (math.isfinite(before) and math.isfinite(after)):
        return 0.0 if repr(before) == repr(after) else math.inf
    if before == after:
        return 0.0
    return abs(after - before) / abs(before) if before else math.inf


def compare(before_file: FilePath, after_file: FilePath) -> list[str]:
    """Every difference between two fingerprints, one line each (empty: the same answers)."""
    before, after = read_answers(before_file), read_answers(after_file)
    problems = [f"only in {before_file}: {' / '.join(k)}" for k in sorted(set(before) - set(after))]
    problems += [f"only in {after_file}: {' / '.join(k)}" for k in sorted(set(after) - set(before))]
    largest, where = 0.0, None
    for key in sorted(set(before) & set(after)):
        a, b = before[key], after[key]
        label = " / ".join(key)
        if a.status != b.status:
            problems.append(f"{label}: status {a.status} -> {b.status}")
        if a.verified != b.verified:
            problems.append(f"{label}: verified {a.verified} -> {b.verified}")
        difference = relative_difference(a.duration, b.duration)
        if difference > largest:
            largest, where = difference, label
        if difference > TOLERANCE:
            problems.append(f"{label}: duration {a.duration!r} -> {b.duration!r} (relative {difference:.3g})")
    shared = len(set(before) & set(after))
    print(f"{shared} rows in both; largest relative duration difference {largest:.3g}"
          + (f" ({where})" if where else "") + f"; tolerance {TOLERANCE:g}")
    return problems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m toppbench.experiments.answer_fingerprint",
                                     description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--out", type=FilePath, help="write the fingerprint CSV here")
    mode.add_argument("--compare", type=FilePath, nargs=2, metavar=("BEFORE", "AFTER"),
                      help="compare two fingerprint files")
    parser.add_argument("--sweeps", type=int, default=0,
                        help=f"first N problems of each committed sweep (0..{MAX_SWEEP_PROBLEMS}, default 0)")
    parser.add_argument("--sweeps-dir", type=FilePath, default=SWEEPS_DIR,
                        help=f"folder of the sweep files (default {SWEEPS_DIR})")
    args = parser.parse_args(argv)
    if not 0 <= args.sweeps <= MAX_SWEEP_PROBLEMS:
        print(f"--sweeps: expected an integer in 0..{MAX_SWEEP_PROBLEMS}, got {args.sweeps}", file=sys.stderr)
        return 2
    try:
        if args.compare:
            for file in args.compare:
                if not file.is_file():
                    raise ProblemError(f"--compare: no such file {file}")
            differences = compare(*args.compare)
            for line in differences:
                print(line)
            return 1 if differences else 0
        start = time.process_time()
        count = fingerprint(args.out, args.sweeps, args.sweeps_dir)
    except ProblemError as error:
        print(error, file=sys.stderr)
        return 2
    print(f"{count} answers written to {args.out} ({time.process_time() - start:.1f} CPU s in this process)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
