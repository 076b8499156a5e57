"""Sweep suites: many seeded random paths per robot (the TOPP-RA paper's protocol).

``toppbench sweep --robots ur5,panda --paths 500 --seed 0`` writes a suite file of ``paths``
random paths per robot (the robots' problems interleaved, so any prefix of the file is a
balanced sample). The options say which limits and which kind of path:

- ``--drives``: armature 0.05 and viscous friction 0.5 on every joint (:data:`DRIVES`).
- ``--velocity-limit urdf``: the joint velocity limits of the robot's model.
- ``--acceleration-limit F``: a joint acceleration limit of ``F`` times each joint's
  torque-limited acceleration at the centre of its range, ``τ_j / M_jj(q_centre)`` of the rigid
  robot (:func:`reference_acceleration`); written into the file as numbers.
- ``--path``: the kind of path (:class:`PathKind`): 5 random waypoints; the same with one
  interior waypoint listed twice in a row (a stop in the middle); or one joint going out and
  back (waypoints a, b, a) while the others stay fixed or move.
- ``--waypoints W``: W random waypoints instead of 5 (random and repeat paths; 2 … :data:`MAX_WAYPOINTS`):
  a path with many tight turns, as a planner may give, has many switching points.

Waypoints are drawn uniformly in the central half of each joint's range (``RANGE_FRACTION``)
with ``numpy.random.default_rng``. A seed whose path is invalid (the spline leaves the joint
limits between waypoints) is skipped (the next seed is taken), and the file says how many
were skipped, so every listed problem is valid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from pathlib import Path as FilePath
from typing import Any

import numpy as np

from toppbench.methods.base import get_method, method_names
from toppbench.problem_file import ProblemError, problem_from_mapping
from toppbench.reference_rules import DEFAULT_SWEEP_SET
from toppbench.robots.catalog import robot_names
from toppbench.robots.path import random_waypoints

DRIVES = {"armature": 0.05, "viscous_friction": 0.5}
# Waypoints in the central half of each joint's range, as in the default suite: drawn over the
# whole range, 90 % (ur5) to 93 % (panda) of the splines leave the limits between waypoints
# (measured with 1000 paths each), and skipping them would bias the sample to small motions.
RANGE_FRACTION = 0.5
RANDOM_WAYPOINTS = 5
MAX_WAYPOINTS = 100
"""Most random waypoints per path: every method's cost grows with the spline's pieces, and at 100
waypoints in the central half of the ranges most splines already leave the joint limits."""
GRIDS = (100, 1000)
MAX_PATHS = 5000
"""Most paths per robot: a sweep of this size already takes hours per method."""
MAX_SKIPPED_PER_PATH = 20
"""Seeds tried per wanted path before giving up (the kind of path rarely fits the limits)."""
DECIMALS = 6
"""Listed waypoints are rounded to this many decimals (radians or metres), so the file reads well."""
SIGNIFICANT = 4
"""Significant digits of a written acceleration limit."""


class PathKind(Enum):
    """The kind of path a sweep draws per seed."""

    RANDOM = "random"
    """A spline through 5 random waypoints (``path.random`` in the file)."""
    REPEAT = "repeat"
    """5 random waypoints with one interior waypoint listed twice in a row (a stop there)."""
    OUT_AND_BACK = "out-and-back"
    """One joint goes from a to b and back to a; the others stay at one random position."""
    OUT_AND_BACK_MOVING = "out-and-back-moving"
    """One joint goes from a to b and back to a; the others pass through 3 random positions."""


class VelocityLimit(Enum):
    """Where a sweep's joint velocity limits come from."""

    NONE = "none"
    URDF = "urdf"


@dataclass(frozen=True)
class SweepOptions:
    """What a sweep draws.

    Parameters
    ----------
    robots
        Catalog robot names.
    paths
        Paths per robot, 1 … :data:`MAX_PATHS`.
    seed
        First seed (seeds ``seed``, ``seed + 1``, … are tried in turn).
    drives
        Add :data:`DRIVES` to every robot.
    velocity_limit
        Joint velocity limits.
    acceleration_fraction
        Joint acceleration limit as a fraction of :func:`reference_acceleration`, in (0, 1];
        None for no acceleration limit.
    path_kind
        The kind of path.
    waypoints
        Random waypoints per path, 2 … :data:`MAX_WAYPOINTS` (3 or more for a repeat path, whose
        stop is at an interior waypoint); only random and repeat paths have this choice.
    """

    robots: tuple[str, ...]
    paths: int
    seed: int = 0
    drives: bool = False
    velocity_limit: VelocityLimit = VelocityLimit.NONE
    acceleration_fraction: float | None = None
    path_kind: PathKind = PathKind.RANDOM
    waypoints: int = RANDOM_WAYPOINTS

    def __post_init__(self) -> None:
        valid = robot_names()
        if not self.robots:
            raise ProblemError("--robots: give catalog robot names separated by commas")
        for robot in self.robots:
            if robot not in valid:
                raise ProblemError(f"--robots: unknown robot {robot!r} (valid names: {', '.join(valid)})")
        if len(set(self.robots)) != len(self.robots):
            raise ProblemError(f"--robots: a robot is listed twice ({','.join(self.robots)})")
        if not 1 <= self.paths <= MAX_PATHS:
            raise ProblemError(f"--paths: expected 1 to {MAX_PATHS} paths per robot, got {self.paths}")
        if self.seed < 0:
            raise ProblemError(f"--seed: expected an integer >= 0, got {self.seed}")
        fraction = self.acceleration_fraction
        if fraction is not None and not (math.isfinite(fraction) and 0.0 < fraction <= 1.0):
            raise ProblemError(f"--acceleration-limit: expected a fraction in (0, 1] of the torque-limited "
                               f"acceleration, got {fraction:g}")
        fewest = 3 if self.path_kind is PathKind.REPEAT else 2
        if not fewest <= self.waypoints <= MAX_WAYPOINTS:
            raise ProblemError(f"--waypoints: expected {fewest} to {MAX_WAYPOINTS} waypoints for "
                               f"{self.path_kind.value} paths, got {self.waypoints}")
        if (self.path_kind in (PathKind.OUT_AND_BACK, PathKind.OUT_AND_BACK_MOVING)
                and self.waypoints != RANDOM_WAYPOINTS):
            raise ProblemError(f"--waypoints: {self.path_kind.value} paths have 3 waypoints; "
                               f"--waypoints is for --path random or repeat")

    @property
    def tag(self) -> str:
        """The options as a name suffix ('' for rigid random paths with torque limits only)."""
        parts = []
        if self.waypoints != RANDOM_WAYPOINTS:
            parts.append(f"{self.waypoints}waypoints")
        if self.drives:
            parts.append("drives")
        if self.velocity_limit is VelocityLimit.URDF:
            parts.append("urdf_velocity")
        if self.acceleration_fraction is not None:
            parts.append(f"acceleration{self.acceleration_fraction:g}")
        if self.path_kind is not PathKind.RANDOM:
            parts.append(self.path_kind.value.replace("-", "_"))
        return "".join(f"-{part}" for part in parts)

    @property
    def name(self) -> str:
        """The suite name: robots, paths per robot and the options."""
        return f"sweep-{'-'.join(self.robots)}-{self.paths}{self.tag}"

    @property
    def command(self) -> str:
        """The ``toppbench sweep`` command that writes this suite."""
        words = [f"toppbench sweep --robots {','.join(self.robots)} --paths {self.paths} --seed {self.seed}"]
        if self.drives:
            words.append("--drives")
        if self.velocity_limit is not VelocityLimit.NONE:
            words.append(f"--velocity-limit {self.velocity_limit.value}")
        if self.acceleration_fraction is not None:
            words.append(f"--acceleration-limit {self.acceleration_fraction:g}")
        if self.path_kind is not PathKind.RANDOM:
            words.append(f"--path {self.path_kind.value}")
        if self.waypoints != RANDOM_WAYPOINTS:
            words.append(f"--waypoints {self.waypoints}")
        return " ".join(words)


def reference_acceleration(robot: str) -> np.ndarray:
    """Each joint's torque-limited acceleration at the centre of its range, ``τ_j / M_jj``.

    Of the rigid catalog robot (no drives, so the limit does not change with ``--drives``).

    Returns
    -------
    np.ndarray
        Shape (n,), rad/s² (or m/s²).
    """
    rigid = problem_from_mapping({"robot": {"name": robot},
                                  "path": {"random": {"seed": 0, "waypoints": 2,
                                                      "range_fraction": RANGE_FRACTION}}}).robot
    centre = (rigid.path_range[0] + rigid.path_range[1]) / 2.0
    return rigid.torque_limit / np.diag(rigid.mass_matrix(centre))


def _significant(value: float) -> float:
    return float(f"{value:.{SIGNIFICANT}g}")


def robot_table(robot: str, options: SweepOptions) -> dict[str, Any]:
    """The problem file's robot table for ``robot`` under ``options``."""
    table: dict[str, Any] = {"name": robot, **(DRIVES if options.drives else {})}
    if options.velocity_limit is VelocityLimit.URDF:
        table["velocity_limit"] = "urdf"
    if options.acceleration_fraction is not None:
        limit = options.acceleration_fraction * reference_acceleration(robot)
        table["acceleration_limit"] = [_significant(value) for value in limit]
    return table


def path_waypoints(lower: np.ndarray, upper: np.ndarray, seed: int, kind: PathKind,
                   count: int = RANDOM_WAYPOINTS) -> np.ndarray:
    """The listed waypoints of a ``kind`` path for one seed (not for :attr:`PathKind.RANDOM`).

    The random draws come from ``numpy.random.default_rng((seed, 1))`` for the choices (which
    waypoint repeats, which joint goes out and back) and the waypoints of
    :func:`~toppbench.robots.path.random_waypoints` with ``seed``; ``count`` random waypoints for
    REPEAT.

    Returns
    -------
    np.ndarray
        Shape (k, n): ``count + 1`` waypoints for REPEAT, 3 for the out-and-back kinds.
    """
    choice = np.random.default_rng((seed, 1))
    if kind is PathKind.REPEAT:
        waypoints = random_waypoints(lower, upper, seed, count, RANGE_FRACTION)
        repeated = int(choice.integers(1, count - 1))  # an interior waypoint: the stop is inside
        return np.insert(waypoints, repeated, waypoints[repeated], axis=0)
    if kind in (PathKind.OUT_AND_BACK, PathKind.OUT_AND_BACK_MOVING):
        waypoints = random_waypoints(lower, upper, seed, 3, RANGE_FRACTION)
        joint = int(choice.integers(0, lower.size))
        if kind is PathKind.OUT_AND_BACK:
            others = np.arange(lower.size) != joint
            waypoints[:, others] = waypoints[0, others]
        waypoints[2, joint] = waypoints[0, joint]
        return waypoints
    raise ValueError(f"path kind {kind.value!r} has no listed waypoints")


def _path_table(robot_limits: tuple[np.ndarray, np.ndarray], seed: int, kind: PathKind,
                count: int) -> dict[str, Any]:
    if kind is PathKind.RANDOM:
        return {"random": {"seed": seed, "waypoints": count, "range_fraction": RANGE_FRACTION}}
    waypoints = np.round(path_waypoints(*robot_limits, seed, kind, count), DECIMALS)
    return {"waypoints": [[float(value) for value in row] for row in waypoints]}


def _toml_value(value: Any) -> str:
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{key} = {_toml_value(item)}" for key, item in value.items()) + " }"
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(item) for item in value) + "]"
    if isinstance(value, str):
        return f'"{value}"'
    return repr(value)


def sweep_suite(options: SweepOptions) -> tuple[str, str, dict[str, int]]:
    """(suite name, TOML text, skipped seeds per robot).

    Raises
    ------
    ProblemError
        One line naming the option: a robot the options do not fit (e.g. no velocity limits in
        its model), or too few valid paths within ``MAX_SKIPPED_PER_PATH × paths`` seeds.
    """
    entries: dict[str, list[list[str]]] = {}
    skipped: dict[str, int] = {}
    for robot in options.robots:
        table = robot_table(robot, options)
        try:  # the robot table alone: an error here would skip every seed
            check = problem_from_mapping({"robot": table, "path": {"random": {"seed": 0, "waypoints": 2,
                                                                             "range_fraction": RANGE_FRACTION}}})
        except ProblemError as error:
            option = "--velocity-limit" if "velocity_limit" in str(error) else "--robots"
            raise ProblemError(f"{option}: robot {robot}: {error}") from None
        limits = check.robot.path_range
        entries[robot], skipped[robot], k = [], 0, options.seed
        while len(entries[robot]) < options.paths:
            if skipped[robot] > MAX_SKIPPED_PER_PATH * options.paths:
                raise ProblemError(f"--path: only {len(entries[robot])} of {options.paths} {options.path_kind.value} "
                                   f"paths of {robot} are valid after {k - options.seed} seeds")
            name = f"{robot}-s{k}{options.tag}"
            spec = {"name": name, "robot": table, "path": _path_table(limits, k, options.path_kind, options.waypoints)}
            try:
                problem_from_mapping(spec)
            except ProblemError:
                skipped[robot] += 1
                k += 1
                continue
            entries[robot].append(["[[problems]]", f'name = "{name}"', f"robot = {_toml_value(table)}",
                                   f"path = {_toml_value(spec['path'])}", ""])
            k += 1
    lines = [f"# Written by `{options.command}`.", f'name = "{options.name}"']
    if options.acceleration_fraction is not None:
        lines.append(f"# acceleration_limit = {options.acceleration_fraction:g} × τ_j / M_jj(centre of the joint "
                     f"ranges) of the rigid robot, {SIGNIFICANT} significant digits")
    lines += [f"# {robot}: {skipped[robot]} seeds skipped (path outside the joint limits)"
              for robot in sorted(options.robots)]
    lines += ["timeout = 120", ""]
    # Every family of sweep (rigid, drives, velocity-limited, stops) gets the cheap set: measured in
    # docs/benchmark.md, "References that scale".
    lines += ['[references]  # see docs/benchmark.md, "References that scale"', f'set = "{DEFAULT_SWEEP_SET}"', ""]
    for index in range(options.paths):  # interleaved: any prefix is a balanced sample
        for robot in options.robots:
            lines += entries[robot][index]
    for method in method_names():
        if method.startswith("test-"):
            continue
        lines += ["[[methods]]", f'name = "{method}"']
        if get_method(method).uses_grid:
            lines.append(f"grids = [{', '.join(str(g) for g in GRIDS)}]")
        lines.append("")
    return options.name, "\n".join(lines), skipped


def write_sweep(options: SweepOptions, out: str | None) -> FilePath:
    """Write the suite to ``out`` (default ``results/sweeps/<name>.toml``)."""
    name, text, _ = sweep_suite(options)
    file = FilePath(out) if out else FilePath("results") / "sweeps" / f"{name}.toml"
    file.parent.mkdir(parents=True, exist_ok=True)
    file.write_text(text)
    return file
