"""A method's committed sweep rows against the sweeps' reference optima (issue 18's gap target).

For every folder ``NAME/`` here with both ``results.csv`` and ``reference.csv``: how many of the
referenced paths have a confirmed reference (and to 1e-6), how many of those the method answers
verified with |gap| ≤ spread, the largest |gap| and spread, and the largest gap to the
reference's non-switching family (see :class:`toppbench.reference.GapCheck`). A gap against an
unconfirmed reference is never a pass. Run from the repository root after re-running a sweep::

    .venv/bin/python results/sweeps/reference_summary.py            # switching-robust
    .venv/bin/python results/sweeps/reference_summary.py --method switching --details
    .venv/bin/python results/sweeps/reference_summary.py --coverage    # confirmed of the feasible, CPU per path

``--coverage`` counts, per folder, the referenced paths that are feasible (some method's answer
in ``results.csv`` is verified, or the reference's switching candidate is: a verified answer is
a feasible motion; a path no method verifies is left out of the denominator), how many of those
have a confirmed reference, and the reference CPU per path (``cpu_seconds``: median, worst, sum).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from toppbench.reference import gap_checks, read_rows, summarize
from toppbench.results import load_rows

HERE = Path(__file__).resolve().parent


def _e(value: float) -> str:
    return "–" if not math.isfinite(value) else f"{value:.1e}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--method", default="switching-robust")
    parser.add_argument("--folder", type=Path, default=HERE, help="the sweeps' results folder (default: this one)")
    parser.add_argument("--details", action="store_true", help="list every referenced path that does not pass")
    parser.add_argument("--coverage", action="store_true", help="confirmed references of the feasible paths, CPU")
    parser.add_argument("--only", action="append", help="only this folder name (repeatable)")
    args = parser.parse_args()
    if args.coverage:
        coverage(args.folder, args.only)
        return
    print(f"{args.method} against the sweep references\n")
    print("| sweep | referenced | confirmed | to 1e-6 | source incl. switching | verified | \\|gap\\| ≤ spread "
          "| max \\|gap\\| | max spread | max independent gap |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    misses = []
    for folder in sorted(p for p in args.folder.iterdir() if (p / "reference.csv").is_file()):
        if not (folder / "results.csv").is_file():
            continue
        checks = gap_checks(load_rows(folder / "results.csv"), read_rows(folder / "reference.csv"), args.method)
        s = summarize(checks)
        print(f"| `{folder.name}` | {s.referenced} | {s.confirmed} | {s.precise} | {s.with_switching} | {s.verified} "
              f"| {s.within} | {_e(s.max_gap)} | {_e(s.max_spread)} | {_e(s.max_independent_gap)} |")
        misses += [(folder.name, c) for c in checks if not c.within]
    if args.details and misses:
        print("\nNot passing:\n")
        for name, c in misses:
            why = ("reference unconfirmed" if not c.confirmed else "not verified" if not c.verified
                   else f"gap {c.gap:+.2e}, |gap| > spread {c.spread:.2e}")
            print(f"- `{name}` {c.problem}: {why}")


def coverage(root: Path, only: list[str] | None) -> None:
    """The ``--coverage`` table (see the module docstring)."""
    import numpy as np

    print("| sweep | referenced | feasible | confirmed of feasible | to 1e-6 | CPU-s per path median / worst | CPU-s sum |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for folder in sorted(p for p in root.iterdir() if (p / "reference.csv").is_file()):
        if only and folder.name not in only:
            continue
        references = read_rows(folder / "reference.csv")
        verified: set[str] = set()
        if (folder / "results.csv").is_file():
            rows = load_rows(folder / "results.csv")
            verified = {str(p) for p in rows[rows["verified"].astype(str) == "True"]["problem"]}
        feasible = [name for name, row in references.items()
                    if name in verified or math.isfinite(_number(row.get("switching_robust")))]
        confirmed = [name for name in feasible if str(references[name].get("confirmed")) == "True"]
        precise = [name for name in confirmed if _number(references[name].get("spread")) <= 1e-6]
        cpu = np.array([_number(row.get("cpu_seconds")) for row in references.values()])
        cpu = cpu[np.isfinite(cpu)]
        share = f"{len(confirmed)} ({100 * len(confirmed) / len(feasible):.1f} %)" if feasible else "0"
        costs = f"{np.median(cpu):.2f} / {cpu.max():.1f} | {cpu.sum():.0f}" if cpu.size else "– | –"
        print(f"| `{folder.name}` | {len(references)} | {len(feasible)} | {share} | {len(precise)} | {costs} |")


def _number(value: object) -> float:
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.nan


if __name__ == "__main__":
    main()
