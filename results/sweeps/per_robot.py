"""One method's sweep rows per robot, as a markdown table (the catalog-arms sweep of issue 28).

Per robot: DOF, verified cases, median and largest solve CPU (over all its cases), the worst
torque violation over the verified answers, and the statuses of the rest. Run from the
repository root::

    .venv/bin/python results/sweeps/per_robot.py results/sweeps/NAME/results.csv
"""

from __future__ import annotations

import argparse

import pandas as pd


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", help="a sweep's results.csv")
    parser.add_argument("--method", default="switching-robust")
    args = parser.parse_args()
    rows = pd.read_csv(args.results)
    rows = rows[rows["method"] == args.method]
    print("| robot | DOF | verified | median solve CPU s (all cases) | max solve CPU s | worst torque violation "
          "| not verified |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for robot, group in rows.groupby("robot", sort=True):
        verified = group[group["verified"]]
        worst = f"{verified['max_torque_violation'].max():.1e}" if len(verified) else "-"
        failed = group[~group["verified"]]["status"].value_counts().sort_index()
        rest = ", ".join(f"{status} {count}" for status, count in failed.items()) or "-"
        print(f"| {robot} | {group['dof'].iloc[0]} | {len(verified)}/{len(group)} | {group['solve_s'].median():.4f} "
              f"| {group['solve_s'].max():.3f} | {worst} | {rest} |")


if __name__ == "__main__":
    main()
