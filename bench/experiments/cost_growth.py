"""How switching-robust's CPU grows with the path and the robot, against toppra N=1000.

``python -m toppbench.experiments.cost_growth [--rounds 5] [--waypoints 5,20,100] [--baxter]``
solves seeded random paths (seed 0, torque limits only, half the joint range) on UR5 and
panda with 5, 20 and 100 waypoints, and 5-waypoint paths on planar_2r (2 DOF), UR5 (6),
panda (7) and, with ``--baxter``, example-robot-data's baxter URDF (19 DOF, both arms, head
and grippers), with toppra N=1000 and switching-robust interleaved in one process
(``time.process_time`` around setup + solve, after a warm-up), and prints one Markdown row per
case: median CPU of each, the ratio of medians, switching-robust's verified torque
violation, and where its time goes.

Phases (exclusive CPU, measured in extra rounds by wrapping the engine's entry points from
outside, no change to the engine): ``table`` (PathTable.build: Pinocchio samples and the
Chebyshev fit), ``feasibility`` (the presolve on the table), ``branches``
(CompiledIntegrator.branch), ``switching points`` (MvcAnalysis.iter_switching_points, which
computes the MVC grid and the switch functions), ``self-check`` (assembly.smooth_self_check),
``finish`` (the rest of assembly.finish: the profile's time law, the determining joints),
``profile cuts`` (KnotProfile.cut/curve/add, KnotCurve.cut); ``other`` is the rest of the
solve (the method's own Python between these: braking arcs, joins, bookkeeping). A phase
entry point that this checkout lacks is skipped. Run it with OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from toppbench.methods.base import MethodOptions, get_method, warm_up
from toppbench.problem_file import problem_from_mapping
from toppbench.verify import verify

MAX_ROUNDS = 1000
MAX_WAYPOINTS = 1000
PHASES = ("table", "feasibility", "branches", "switching points", "self-check", "finish", "profile cuts")


class PhaseClock:
    """Exclusive CPU per phase: time in a phase entered inside another counts for the inner one only."""

    def __init__(self) -> None:
        self.totals = dict.fromkeys(PHASES, 0.0)
        self._stack: list[list[Any]] = []  # [phase, start, time of inner phases]

    def enter(self, phase: str) -> None:
        self._stack.append([phase, time.process_time(), 0.0])

    def leave(self) -> None:
        phase, start, inner = self._stack.pop()
        spent = time.process_time() - start
        self.totals[phase] += spent - inner
        if self._stack:
            self._stack[-1][2] += spent

    def wrap(self, phase: str, function: Callable) -> Callable:
        def timed(*args, **kwargs):
            self.enter(phase)
            try:
                return function(*args, **kwargs)
            finally:
                self.leave()
        return timed

    def wrap_generator(self, phase: str, function: Callable) -> Callable:
        def timed(*args, **kwargs) -> Iterator:
            generator = function(*args, **kwargs)
            while True:
                self.enter(phase)
                try:
                    item = next(generator)
                except StopIteration:
                    return
                finally:
                    self.leave()
                yield item
        return timed


def _patch(clock: PhaseClock) -> list[tuple[Any, str, Any]]:
    """Wrap the engine's phase entry points; returns what to restore."""
    from toppbench.methods import switching_robust
    from toppbench.methods.phase_plane import assembly, integrator, switching_points, table

    patches: list[tuple[Any, str, Any]] = []

    def patch(owner: Any, name: str, phase: str, generator: bool = False, classmethod_: bool = False) -> None:
        original = owner.__dict__.get(name) if isinstance(owner, type) else getattr(owner, name, None)
        if original is None:
            return
        function = original.__func__ if classmethod_ else original
        timed = (clock.wrap_generator if generator else clock.wrap)(phase, function)
        setattr(owner, name, classmethod(timed) if classmethod_ else timed)
        patches.append((owner, name, original))

    patch(table.PathTable, "build", "table", classmethod_=True)
    patch(integrator, "check_feasibility", "feasibility")
    patch(integrator.CompiledIntegrator, "branch", "branches")
    patch(switching_points.MvcAnalysis, "iter_switching_points", "switching points", generator=True)
    patch(assembly, "smooth_self_check", "self-check")
    for module in (assembly, switching_robust):  # imported by name into the method's module
        patch(module, "finish", "finish")
    for name in ("cut", "curve", "add"):
        patch(assembly.KnotProfile, name, "profile cuts")
    patch(integrator.KnotCurve, "cut", "profile cuts")
    return patches


def phases(problem, rounds: int) -> tuple[dict[str, float], float]:
    """Mean exclusive CPU per phase over ``rounds`` solves, and the mean total CPU per solve."""
    solver = get_method("switching-robust")
    clock = PhaseClock()
    patches = _patch(clock)
    try:
        start = time.process_time()
        for _ in range(rounds):
            solver.solve(problem, MethodOptions())
        total = (time.process_time() - start) / rounds
    finally:
        for owner, name, original in reversed(patches):
            setattr(owner, name, original)
    return {phase: value / rounds for phase, value in clock.totals.items()}, total


def baxter_urdf() -> Path | None:
    """example-robot-data's baxter URDF in this environment, if installed."""
    for candidate in sorted(Path(sys.prefix).glob(
            "lib/python*/site-packages/cmeel.prefix/share/example-robot-data/robots/baxter_description/urdf/baxter.urdf")):
        return candidate
    return None


def cases(waypoints: list[int], baxter: bool) -> list[tuple[str, dict]]:
    def random(robot: dict, count: int) -> dict:
        return {"robot": robot, "path": {"random": {"seed": 0, "waypoints": count}}}
    out = [(f"{name} {count} wp", random({"name": name}, count)) for name in ("ur5", "panda") for count in waypoints]
    out.append(("planar_2r 5 wp", random({"name": "planar_2r"}, 5)))
    if baxter:
        urdf = baxter_urdf()
        if urdf is None:
            print("baxter: example-robot-data's baxter URDF is not installed in this environment", file=sys.stderr)
        else:
            # a tenth of the joint range: at half (seeds 0, 1) and a fifth (seed 0) gravity on the
            # outstretched arms exceeds the 50 N·m shoulder limits (both methods: infeasible)
            out.append(("baxter 5 wp (range 0.1)", {"robot": {"urdf": str(urdf)},
                        "path": {"random": {"seed": 0, "waypoints": 5, "range_fraction": 0.1}}}))
    return out


def row(label: str, mapping: dict, rounds: int) -> str:
    problem = problem_from_mapping(mapping)
    methods = {"toppra": (get_method("toppra"), MethodOptions(grid=1000)),
               "switching-robust": (get_method("switching-robust"), MethodOptions())}
    times: dict[str, list[float]] = {name: [] for name in methods}
    answers = {}
    for name, (solver, options) in methods.items():
        warm_up(solver)
        answers[name] = solver.solve(problem, options)  # first-call costs are not the method's
    for _ in range(rounds):
        for name, (solver, options) in methods.items():
            start = time.process_time()
            solver.solve(problem, options)
            times[name].append(time.process_time() - start)
    toppra, robust = (statistics.median(times[name]) for name in methods)
    answer = answers["switching-robust"]
    check = verify(problem, answer) if answer.profile is not None else None
    violation = f"{check.max_torque_violation:.1e}" if check is not None else "–"
    split, total = phases(problem, max(2, rounds // 2))
    other = max(total - sum(split.values()), 0.0)
    parts = ", ".join(f"{phase} {value * 1e3:.1f}" for phase, value in [*split.items(), ("other", other)])
    return (f"| {label} | {problem.dof} | {toppra * 1e3:.1f} | {robust * 1e3:.1f} | {robust / toppra:.2f} | "
            f"{answer.status.value}, {'verified' if check is not None and check.success else 'NOT verified'} "
            f"({violation}) | {parts} |")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m toppbench.experiments.cost_growth", description=__doc__)
    parser.add_argument("--rounds", type=int, default=5, help=f"interleaved solves per method (1..{MAX_ROUNDS})")
    parser.add_argument("--waypoints", default="5,20,100", help="comma-separated path lengths for UR5 and panda")
    parser.add_argument("--baxter", action="store_true", help="add example-robot-data's 19-DOF baxter")
    args = parser.parse_args(argv)
    if not 1 <= args.rounds <= MAX_ROUNDS:
        print(f"--rounds: expected an integer in 1..{MAX_ROUNDS}, got {args.rounds}", file=sys.stderr)
        return 2
    try:
        waypoints = [int(w) for w in args.waypoints.split(",")]
    except ValueError:
        waypoints = []
    if not waypoints or not all(2 <= w <= MAX_WAYPOINTS for w in waypoints):
        print(f"--waypoints: expected comma-separated integers in 2..{MAX_WAYPOINTS}, got {args.waypoints!r}",
              file=sys.stderr)
        return 2
    print("| case | DOF | toppra N=1000 (ms) | switching-robust (ms) | ratio | answer (torque violation) "
          "| switching-robust phases (ms) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for label, mapping in cases(waypoints, args.baxter):
        print(row(label, mapping, args.rounds), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
