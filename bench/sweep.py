"""Sweep suites: many seeded random paths per robot (the TOPP-RA paper's protocol).

``toppbench sweep --robots ur5,panda --paths 1000 --seed 0 [--drives]`` writes a suite file of
``paths`` random splines per robot, each through 5 waypoints drawn uniformly inside the joint
limits (in the central half of each joint's range, see ``RANGE_FRACTION``). A seed whose spline
leaves the joint limits between waypoints is skipped (the next seed is taken), and the file
says how many were skipped, so every listed problem is valid.
"""

from __future__ import annotations

from pathlib import Path as FilePath
from typing import Sequence

from toppbench.problem_file import ProblemError, problem_from_mapping
from toppbench.methods.base import get_method, method_names
from toppbench.robots.catalog import robot_names

DRIVES = {"armature": 0.05, "viscous_friction": 0.5}
# Waypoints in the central half of each joint's range, as in the default suite: drawn over the
# whole range, 90 % (ur5) to 93 % (panda) of the splines leave the limits between waypoints
# (measured with 1000 paths each), and skipping them would bias the sample to small motions.
RANGE_FRACTION = 0.5
GRIDS = (100, 1000)


def sweep_suite(robots: Sequence[str], paths: int, seed: int = 0, drives: bool = False) -> tuple[str, str, dict]:
    """(suite name, TOML text, skipped seeds per robot)."""
    for robot in robots:
        if robot not in robot_names():
            raise ProblemError(f"--robots: unknown robot {robot!r} (valid names: {', '.join(robot_names())})")
    name = f"sweep-{'-'.join(robots)}-{paths}{'-drives' if drives else ''}"
    lines = [f'# Written by `toppbench sweep --robots {",".join(robots)} --paths {paths} --seed {seed}'
             f'{" --drives" if drives else ""}`.', f'name = "{name}"', "timeout = 120", ""]
    skipped: dict[str, int] = {}
    for robot in robots:
        found, k, skipped[robot] = 0, seed, 0
        while found < paths:
            robot_table = {"name": robot, **(DRIVES if drives else {})}
            spec = {"robot": robot_table, "path": {"random": {"seed": k, "waypoints": 5, "range_fraction": RANGE_FRACTION}}}
            try:
                problem_from_mapping(spec)
            except ProblemError:
                skipped[robot] += 1
                k += 1
                continue
            drive_text = "".join(f", {key} = {value}" for key, value in robot_table.items() if key != "name")
            lines += ["[[problems]]", f'name = "{robot}-s{k}{"-drives" if drives else ""}"',
                      f'robot = {{ name = "{robot}"{drive_text} }}',
                      f"path = {{ random = {{ seed = {k}, waypoints = 5, range_fraction = {RANGE_FRACTION} }} }}", ""]
            found += 1
            k += 1
        lines.insert(2, f"# {robot}: {skipped[robot]} seeds skipped (spline outside the joint limits)")
    for method in method_names():
        if method.startswith("test-"):
            continue
        lines += ["[[methods]]", f'name = "{method}"']
        if get_method(method).uses_grid:
            lines.append(f"grids = [{', '.join(str(g) for g in GRIDS)}]")
        lines.append("")
    return name, "\n".join(lines), skipped


def write_sweep(robots: Sequence[str], paths: int, seed: int, drives: bool, out: str | None) -> FilePath:
    name, text, _ = sweep_suite(robots, paths, seed, drives)
    file = FilePath(out) if out else FilePath("results") / "sweeps" / f"{name}.toml"
    file.parent.mkdir(parents=True, exist_ok=True)
    file.write_text(text)
    return file
