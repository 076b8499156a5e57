"""A method's committed sweep rows against the sweeps' reference optima (issue 18's gap target).

For every folder ``NAME/`` here with both ``results.csv`` and ``reference.csv``: how many of the
referenced paths have a confirmed reference (and to 1e-6), how many of those the method answers
verified with |gap| ≤ spread, the largest |gap| and spread, and the largest gap to the
reference's non-switching family (see :class:`toppbench.reference.GapCheck`). A gap against an
unconfirmed reference is never a pass. Run from the repository root after re-running a sweep::

    .venv/bin/python results/sweeps/reference_summary.py            # switching-robust
    .venv/bin/python results/sweeps/reference_summary.py --method switching --details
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
    args = parser.parse_args()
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


if __name__ == "__main__":
    main()
