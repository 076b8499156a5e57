"""No verdict on a tolerance edge (issue 13): perturb every torque limit by ±1e-12 relative.

For each problem of a suite and each chosen method, solve the problem as given and with every
torque limit scaled by (1 − ε) and (1 + ε); a verdict on a tolerance edge shows up as a status
or a verifier verdict that changes, or a duration that moves by more than ``duration_tolerance``
(relative; the optimum itself moves by about ε/2 when a torque limit moves by ε). The profile
size of each answer (``details["profile_knots"]`` where the method reports it, else the number
of knots) is recorded too, against the 20 000-knot target of the phase-plane methods.

Run (on the default suite: about 4 minutes for switching-robust and toppra N=1000, 8 more for
casadi N=1000, measured on the project's loaded 2-core machine; results/tolerance_edges/README.md)::

    OMP_NUM_THREADS=1 .venv/bin/python -m toppbench.experiments.tolerance_edges \
        [--suite default] [--methods switching-robust,toppra:1000,casadi:1000] [--epsilon 1e-12] \
        [--only-problem NAME]

Prints one line per (problem, method) that changed and a summary table; the exit code is 1 when
anything changed, 0 otherwise.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from dataclasses import dataclass

from toppbench.api import solve
from toppbench.methods.base import MAX_GRID, method_names
from toppbench.problem_file import ProblemError, problem_from_mapping
from toppbench.robots.problem import PathProblem
from toppbench.suite import load_suite

DEFAULT_METHODS = "switching-robust,toppra:1000,casadi:1000"
KNOT_TARGET = 20_000


@dataclass(frozen=True)
class Outcome:
    """One solve: the method's status, the verifier's verdict and duration, the profile size."""

    status: str
    verified: bool
    duration: float
    knots: int


def scaled_limits(problem: PathProblem, factor: float) -> PathProblem:
    """The same problem with every torque limit multiplied by ``factor``."""
    robot = dataclasses.replace(problem.robot, torque_limit=problem.robot.torque_limit * factor)
    return dataclasses.replace(problem, robot=robot)


def outcome(problem: PathProblem, method: str, grid: int | None) -> Outcome:
    result = solve(problem, method, grid if grid is not None else 1000)
    solution = result.solution
    knots = int(solution.details.get("profile_knots", 0) or 0)
    if not knots and solution.profile is not None:
        knots = int(solution.profile.s.size)
    return Outcome(solution.status.value, result.verified, float(result.duration), knots)


def changes(base: Outcome, other: Outcome, duration_tolerance: float) -> list[str]:
    """What differs between two outcomes (empty when nothing does)."""
    out = []
    if base.status != other.status:
        out.append(f"status {base.status} -> {other.status}")
    if base.verified != other.verified:
        out.append(f"verified {base.verified} -> {other.verified}")
    both_finite = math.isfinite(base.duration) and math.isfinite(other.duration)
    if both_finite:
        moved = abs(other.duration - base.duration) / base.duration
        if moved > duration_tolerance:
            out.append(f"duration moved by {moved:.3g} relative")
    elif math.isfinite(base.duration) != math.isfinite(other.duration):
        out.append(f"duration {base.duration} -> {other.duration}")
    return out


def parse_methods(text: str) -> list[tuple[str, int | None]]:
    """``name[:grid],...`` as (name, grid) pairs; ValueError naming the bad item."""
    out = []
    for item in text.split(","):
        name, _, grid = item.strip().partition(":")
        if name not in method_names():
            raise ValueError(f"unknown method {name!r} (valid methods: {', '.join(method_names())})")
        if grid and not (grid.isdigit() and 2 <= int(grid) <= MAX_GRID):
            raise ValueError(f"grid of {name}: expected an integer from 2 to {MAX_GRID}, got {grid!r}")
        out.append((name, int(grid) if grid else None))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tolerance_edges", description=__doc__.splitlines()[0])
    parser.add_argument("--suite", default="default")
    parser.add_argument("--methods", default=DEFAULT_METHODS, help="name[:grid],... (default %(default)s)")
    parser.add_argument("--epsilon", type=float, default=1e-12, help="relative perturbation of every torque limit")
    parser.add_argument("--duration-tolerance", type=float, default=1e-9)
    parser.add_argument("--only-problem", action="append", default=None)
    args = parser.parse_args(argv)
    try:
        methods = parse_methods(args.methods)
        suite = load_suite(args.suite)
    except (ValueError, ProblemError) as error:
        parser.error(f"{error}")
    changed = 0
    largest_moves: dict[str, tuple[float, str]] = {}
    largest_knots: dict[str, tuple[int, str]] = {}
    for entry in suite.problems:
        if args.only_problem and entry.name not in args.only_problem:
            continue
        problem = problem_from_mapping(entry.spec, entry.base_dir, default_name=entry.name)
        for method, grid in methods:
            label = method + (f" N={grid}" if grid else "")
            base = outcome(problem, method, grid)
            largest_knots[label] = max(largest_knots.get(label, (0, "")), (base.knots, entry.name))
            for sign in (-1.0, 1.0):
                other = outcome(scaled_limits(problem, 1.0 + sign * args.epsilon), method, grid)
                if math.isfinite(base.duration) and math.isfinite(other.duration):
                    moved = abs(other.duration - base.duration) / base.duration
                    largest_moves[label] = max(largest_moves.get(label, (0.0, "")), (moved, entry.name))
                found = changes(base, other, args.duration_tolerance)
                if found:
                    changed += 1
                    print(f"{entry.name} / {label} / limits x(1{sign * args.epsilon:+g}): {'; '.join(found)} "
                          f"(base {base.status}, verified {base.verified}, T={base.duration:.15g})", flush=True)
    print(f"\n{changed} changed outcomes (suite {args.suite}, ε = {args.epsilon:g}, duration tolerance "
          f"{args.duration_tolerance:g})")
    print("| method | largest relative duration move (problem) | largest profile (knots, problem) |")
    print("| --- | --- | --- |")
    for label in sorted(largest_knots):
        moved, where = largest_moves.get(label, (math.nan, "-"))
        knots, knots_where = largest_knots[label]
        mark = "" if knots <= KNOT_TARGET or "switching" not in label else f" > {KNOT_TARGET}"
        print(f"| {label} | {moved:.3g} ({where}) | {knots}{mark} ({knots_where}) |")
    return 1 if changed else 0


if __name__ == "__main__":
    sys.exit(main())
