"""Problem files (TOML) and their validation.

A problem is a mapping (from a file, or inline in a suite) with the tables ``robot``, ``path``
and optionally ``boundary``; see docs/problems.md for the format. Every mistake raises
:class:`ProblemError` with one line naming the field and what was expected.
"""

from __future__ import annotations

import math
import re
import sys
from collections.abc import Mapping
from pathlib import Path as FilePath
from typing import Any

import numpy as np

from toppbench.robots.catalog import load_model, robot_names
from toppbench.robots.path import SplinePath, random_waypoints
from toppbench.robots.problem import MAX_PATH_SPEED, PathProblem
from toppbench.robots.robot import Robot, with_drives
from toppbench.robots.urdf import load_urdf_model

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib


class ProblemError(ValueError):
    """A problem description is invalid; the message is one line naming the field."""


TOP_KEYS = ("boundary", "name", "path", "robot")
ROBOT_KEYS = (
    "acceleration_limit",
    "armature",
    "coulomb_friction",
    "gear_ratio",
    "name",
    "rotor_inertia",
    "torque_limit",
    "urdf",
    "velocity_limit",
    "viscous_friction",
)
PATH_KEYS = ("random", "waypoints")
RANDOM_KEYS = ("range_fraction", "seed", "waypoints")
BOUNDARY_KEYS = ("end_path_speed", "start_path_speed")
PATH_CHECK_SAMPLES = 2001
MAX_WAYPOINTS = 1000
"""Most waypoints a path may have (listed or random): every method's cost grows with the spline's pieces."""
MASS_CHECK_SAMPLES = 11
PROBLEMS_DIR = FilePath(__file__).resolve().parent / "problems"
"""The built-in example problems (package data): ``<name>.toml``, loadable by name."""
_PROBLEM_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]*")
MIN_PATH_SPAN = 1e-9
"""Least range (rad or m) some joint must move over the waypoints: a shorter path's
derivatives and the path speeds that traverse it leave the range the methods compute in."""
# Bounds on the drive and limit figures a problem gives (SI units): wide beyond any real arm,
# narrow enough that their products (armature = ratio² × rotor inertia, ṡ bounded by
# velocity / |dq/ds|) stay in the floating-point range the methods and the verifier compute in.
MAX_TORQUE_LIMIT = 1e9
MAX_GEAR_RATIO = 1e4
MAX_ROTOR_INERTIA = 1e3
MAX_ARMATURE = 1e6
MAX_FRICTION = 1e9
VELOCITY_LIMIT_RANGE = (1e-3, 1e6)
ACCELERATION_LIMIT_RANGE = (1e-3, 1e9)
MASS_CONDITION = 1e-12
"""Smallest accepted ratio of the mass matrix's smallest to largest eigenvalue along the path."""
SINGULAR = 1e-15
"""Below this ratio the smallest eigenvalue is zero to round-off: a joint that moves no inertia."""


def _check_keys(table: Mapping[str, Any], allowed: tuple[str, ...], where: str) -> None:
    for key in sorted(table):
        if key not in allowed:
            raise ProblemError(f"{where}{key}: unknown key (valid keys: {', '.join(allowed)})")


def _table(value: Any, field: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ProblemError(f"{field}: expected a table")
    return value


def _number(value: Any, field: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ProblemError(f"{field}: expected a number, got {value!r}")
    try:
        number = float(value)
    except OverflowError:  # TOML integers have no size limit in Python; a float does
        raise ProblemError(f"{field}: expected a finite number, got an integer of {len(str(abs(value)))} digits "
                           "(too large for a float)") from None
    if not math.isfinite(number):
        raise ProblemError(f"{field}: expected a finite number, got {value}")
    return number


def _integer(value: Any, field: str, minimum: int, maximum: int | None = None) -> int:
    if (isinstance(value, bool) or not isinstance(value, int) or value < minimum
            or (maximum is not None and value > maximum)):
        expected = f">= {minimum}" if maximum is None else f"from {minimum} to {maximum}"
        shown = repr(value) if len(repr(value)) <= 40 else f"an integer of {len(str(abs(value)))} digits"
        raise ProblemError(f"{field}: expected an integer {expected}, got {shown}")
    return int(value)


def _vector(value: Any, field: str, length: int, minimum: float | None = None, strict: bool = False,
            maximum: float | None = None, broadcast: bool = True) -> np.ndarray:
    """A per-joint vector of ``length`` finite numbers from ``minimum`` (excluded if ``strict``)
    to ``maximum``; with ``broadcast`` a single number applies to every joint."""
    if isinstance(value, (int, float)) and not isinstance(value, bool) and not broadcast and length > 1:
        raise ProblemError(f"{field}: expected a list of {length} joint values (one per joint), "
                           f"got the number {value!r}")
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        values = [value] * length
    elif isinstance(value, list):
        values = value
    else:
        raise ProblemError(f"{field}: expected a list of {length} numbers, got {value!r}")
    if len(values) != length:
        raise ProblemError(f"{field}: expected {length} values (one per joint), got {len(values)}")
    array = np.array([_number(v, f"{field}[{i}]") for i, v in enumerate(values)])
    if minimum is not None:
        bad = array <= minimum if strict else array < minimum
        if np.any(bad):
            i = int(np.argmax(bad))
            relation = ">" if strict else ">="
            raise ProblemError(f"{field}[{i}]: expected a value {relation} {minimum:g}, got {array[i]:g}")
    if maximum is not None and np.any(array > maximum):
        i = int(np.argmax(array > maximum))
        raise ProblemError(f"{field}[{i}]: expected a value <= {maximum:g}, got {array[i]:g}")
    return array


def _robot(table: Mapping[str, Any], base_dir: FilePath) -> Robot:
    _check_keys(table, ROBOT_KEYS, "robot.")
    has_name, has_urdf = "name" in table, "urdf" in table
    if has_name == has_urdf:
        raise ProblemError("robot: give exactly one of 'name' (a catalog robot) or 'urdf' (a file)")
    if has_name:
        name = table["name"]
        if not isinstance(name, str) or name not in robot_names():
            raise ProblemError(f"robot.name: unknown robot {name!r} (valid names: {', '.join(robot_names())})")
        model = load_model(name)
    else:
        urdf = table["urdf"]
        if not isinstance(urdf, str):
            raise ProblemError("robot.urdf: expected a file path string")
        urdf_path = (base_dir / urdf).resolve()
        if not urdf_path.is_file():
            raise ProblemError(f"robot.urdf: file not found: {urdf_path}")
        try:
            model = load_urdf_model(urdf_path)
        except ValueError as error:
            raise ProblemError(f"robot.urdf: {error}") from error
        name = urdf_path.stem
    n = model.nv
    if n == 0:
        raise ProblemError("robot: the model has no moving joint")
    joint_names = [str(model.names[i]) for i in range(1, model.njoints)]
    if "torque_limit" in table:
        torque_limit = _vector(table["torque_limit"], "robot.torque_limit", n, minimum=0.0, strict=True,
                               maximum=MAX_TORQUE_LIMIT)
    else:
        torque_limit = np.asarray(model.effortLimit, dtype=float).copy()
        bad = ~np.isfinite(torque_limit) | (torque_limit <= 0.0)
        if np.any(bad):
            joint = joint_names[int(np.argmax(bad))]
            raise ProblemError(f"robot.torque_limit: the model gives no positive effort limit for joint {joint}; "
                               "set torque_limit")
    if "armature" in table and ("gear_ratio" in table or "rotor_inertia" in table):
        raise ProblemError("robot.armature: give either armature or gear_ratio with rotor_inertia, not both")
    if ("gear_ratio" in table) != ("rotor_inertia" in table):
        raise ProblemError("robot.gear_ratio: gear_ratio and rotor_inertia go together "
                           "(armature = ratio² × rotor inertia)")
    if "gear_ratio" in table:
        ratio = _vector(table["gear_ratio"], "robot.gear_ratio", n, minimum=0.0, strict=True, maximum=MAX_GEAR_RATIO)
        rotor = _vector(table["rotor_inertia"], "robot.rotor_inertia", n, minimum=0.0, maximum=MAX_ROTOR_INERTIA)
        armature = ratio**2 * rotor
        if np.any(armature > MAX_ARMATURE):
            j = int(np.argmax(armature > MAX_ARMATURE))
            raise ProblemError(f"robot.gear_ratio[{j}]: the armature gear_ratio² × rotor_inertia = {armature[j]:g} is "
                               f"above {MAX_ARMATURE:g} kg·m²")
    else:
        armature = _vector(table.get("armature", 0.0), "robot.armature", n, minimum=0.0, maximum=MAX_ARMATURE)
    viscous = _vector(table.get("viscous_friction", 0.0), "robot.viscous_friction", n, minimum=0.0,
                      maximum=MAX_FRICTION)
    coulomb = _vector(table.get("coulomb_friction", 0.0), "robot.coulomb_friction", n, minimum=0.0,
                      maximum=MAX_FRICTION)
    velocity = None
    if "velocity_limit" in table:
        if table["velocity_limit"] == "urdf":
            velocity = np.asarray(model.velocityLimit, dtype=float).copy()
            bad = ~np.isfinite(velocity) | (velocity <= 0.0)
            if np.any(bad):
                joint = joint_names[int(np.argmax(bad))]
                raise ProblemError(f"robot.velocity_limit: the model gives no positive velocity limit "
                                   f"for joint {joint}")
        else:
            velocity = _vector(table["velocity_limit"], "robot.velocity_limit", n, minimum=VELOCITY_LIMIT_RANGE[0],
                               maximum=VELOCITY_LIMIT_RANGE[1])
    acceleration = None
    if "acceleration_limit" in table:
        acceleration = _vector(table["acceleration_limit"], "robot.acceleration_limit", n,
                               minimum=ACCELERATION_LIMIT_RANGE[0], maximum=ACCELERATION_LIMIT_RANGE[1])
    return with_drives(name, model, torque_limit, armature, viscous, coulomb, velocity, acceleration)


def _waypoints(table: Mapping[str, Any], robot: Robot) -> np.ndarray:
    _check_keys(table, PATH_KEYS, "path.")
    if ("waypoints" in table) == ("random" in table):
        raise ProblemError("path: give exactly one of 'waypoints' (a list of joint vectors) "
                           "or 'random' (a seeded random path)")
    n = robot.dof
    lower, upper = robot.lower_position_limit, robot.upper_position_limit
    if "waypoints" in table:
        rows = table["waypoints"]
        if not isinstance(rows, list) or not 2 <= len(rows) <= MAX_WAYPOINTS:
            count = len(rows) if isinstance(rows, list) else 0
            raise ProblemError(f"path.waypoints: expected 2 to {MAX_WAYPOINTS} waypoints, got {count}")
        # A waypoint is a list of joint values: a flat list of numbers on a robot of several
        # joints is refused, never read as waypoints with every joint equal.
        if n > 1 and all(isinstance(row, (int, float)) and not isinstance(row, bool) for row in rows):
            raise ProblemError(f"path.waypoints: expected a list of waypoints, each a list of {n} joint values "
                               f"(shape (k, {n})), got a flat list of {len(rows)} numbers")
        waypoints = np.array([_vector(row, f"path.waypoints[{k}]", n, broadcast=False) for k, row in enumerate(rows)])
    else:
        spec = _table(table["random"], "path.random")
        _check_keys(spec, RANDOM_KEYS, "path.random.")
        if "seed" not in spec:
            raise ProblemError("path.random.seed: required (an integer >= 0), so the path is reproducible")
        seed = _integer(spec["seed"], "path.random.seed", 0)
        count = _integer(spec.get("waypoints", 5), "path.random.waypoints", 2, MAX_WAYPOINTS)
        fraction = _number(spec.get("range_fraction", 0.5), "path.random.range_fraction")
        if not 0.0 < fraction <= 1.0:
            raise ProblemError(f"path.random.range_fraction: expected a value in (0, 1], got {fraction:g}")
        low, high = robot.path_range  # the joint limits; [-π, π] on a continuous joint
        if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
            raise ProblemError("path.random: the robot has no finite joint limits to draw waypoints in")
        waypoints = random_waypoints(low, high, seed, count, fraction)
    for k, row in enumerate(waypoints):
        outside = (row < lower) | (row > upper)
        if np.any(outside):
            j = int(np.argmax(outside))
            raise ProblemError(
                f"path.waypoints[{k}][{j}]: {row[j]:g} is outside the joint limits "
                f"[{lower[j]:g}, {upper[j]:g}] of {robot.joint_names[j]}"
            )
    span = float(np.max(np.max(waypoints, axis=0) - np.min(waypoints, axis=0)))
    if span == 0.0:
        raise ProblemError("path.waypoints: all waypoints are equal (a zero-length path)")
    if span < MIN_PATH_SPAN:
        raise ProblemError(f"path.waypoints: no joint moves more than {span:.3g} over the waypoints; a path must "
                           f"move some joint by at least {MIN_PATH_SPAN:g} (rad or m)")
    return waypoints


def _check_path(path: SplinePath, robot: Robot) -> None:
    s = np.linspace(0.0, 1.0, PATH_CHECK_SAMPLES)
    q = path.q(s)
    lower, upper = robot.lower_position_limit, robot.upper_position_limit
    outside = (q < lower - 1e-12) | (q > upper + 1e-12)
    if np.any(outside):
        i, j = np.unravel_index(int(np.argmax(outside)), outside.shape)
        raise ProblemError(
            f"path.waypoints: the spline through them leaves the joint limits of {robot.joint_names[j]} "
            f"at s={s[i]:.4g} (q={q[i, j]:.4g}, limits [{lower[j]:g}, {upper[j]:g}])"
        )


def _check_mass(path: SplinePath, robot: Robot, field: str) -> None:
    """The mass matrix (armature included) must be positive definite along the path: a joint that
    moves no inertia has no defined acceleration, and every method would divide by zero."""
    for q in path.q(np.linspace(0.0, 1.0, MASS_CHECK_SAMPLES)):
        mass = robot.mass_matrix(q)
        at = f"at q={np.round(q, 4).tolist()}"
        if not np.all(np.isfinite(mass)):
            raise ProblemError(f"{field}: the mass matrix is not finite {at} (check the links' masses and inertias)")
        eigenvalues = np.linalg.eigvalsh(mass)
        joint = robot.joint_names[int(np.argmin(np.diag(mass)))]
        if not eigenvalues[0] > SINGULAR * eigenvalues[-1]:  # zero to round-off
            raise ProblemError(
                f"{field}: the mass matrix is singular {at} (smallest eigenvalue {eigenvalues[0]:.3g}; joint "
                f"{joint} moves the least inertia): give its links mass and inertia, or an armature")
        if eigenvalues[0] <= MASS_CONDITION * eigenvalues[-1]:
            heaviest = robot.joint_names[int(np.argmax(np.diag(mass)))]
            raise ProblemError(
                f"{field}: the mass matrix is ill-conditioned {at} (eigenvalues from {eigenvalues[0]:.3g} to "
                f"{eigenvalues[-1]:.3g}, a ratio below {MASS_CONDITION:g}): joint {heaviest} moves far more inertia "
                f"than joint {joint}; bring the links' masses and inertias (and armatures) closer together")


def problem_from_mapping(spec: Mapping[str, Any], base_dir: FilePath | str = ".",
                         default_name: str = "problem") -> PathProblem:
    """Build a :class:`PathProblem` from a parsed problem description.

    Raises
    ------
    ProblemError
        One line naming the first invalid field and what was expected.
    """
    spec = _table(spec, "problem")
    _check_keys(spec, TOP_KEYS, "")
    name = spec.get("name", default_name)
    if not isinstance(name, str) or not name:
        raise ProblemError("name: expected a non-empty string")
    if "robot" not in spec:
        raise ProblemError("robot: required table (with 'name' or 'urdf')")
    if "path" not in spec:
        raise ProblemError("path: required table (with 'waypoints' or 'random')")
    robot = _robot(_table(spec["robot"], "robot"), FilePath(base_dir))
    path = SplinePath(_waypoints(_table(spec["path"], "path"), robot))
    _check_path(path, robot)
    _check_mass(path, robot, "robot.urdf" if "urdf" in spec["robot"] else "robot")
    boundary = _table(spec.get("boundary", {}), "boundary")
    _check_keys(boundary, BOUNDARY_KEYS, "boundary.")
    speeds = {}
    for key in BOUNDARY_KEYS:
        value = _number(boundary.get(key, 0.0), f"boundary.{key}")
        if value < 0.0:
            raise ProblemError(f"boundary.{key}: expected a path speed >= 0, got {value:g}")
        if value > MAX_PATH_SPEED:
            raise ProblemError(f"boundary.{key}: expected a path speed <= {MAX_PATH_SPEED:g} (1/s: the whole path "
                               f"in a microsecond), got {value:g}")
        speeds[key] = value
    return PathProblem(name, robot, path, **speeds)


def read_problem_file(file: str | FilePath) -> tuple[dict[str, Any], FilePath]:
    """Parse a TOML problem file: (mapping, directory for relative paths)."""
    file = FilePath(file)
    if not file.is_file():
        raise ProblemError(f"{file}: file not found")
    try:
        with file.open("rb") as handle:
            spec = tomllib.load(handle)
    except tomllib.TOMLDecodeError as error:
        raise ProblemError(f"{file}: not valid TOML: {error}") from error
    except UnicodeDecodeError as error:
        raise ProblemError(f"{file}: not UTF-8 text (byte {error.object[error.start]:#04x} at offset "
                           f"{error.start}); TOML files are UTF-8") from None
    return spec, file.resolve().parent


def builtin_problem_names() -> list[str]:
    """The names of the built-in example problems, sorted (``toppbench list problems``)."""
    return sorted(file.stem for file in PROBLEMS_DIR.glob("*.toml"))


def _builtin_file(name: str) -> FilePath | None:
    file = PROBLEMS_DIR / f"{name}.toml"
    return file if isinstance(name, str) and _PROBLEM_NAME.fullmatch(name) and file.is_file() else None


def builtin_problem_file(name: str) -> FilePath:
    """The file of the built-in example problem ``name``.

    Raises
    ------
    ProblemError
        Naming the built-in problems, if there is none called ``name``.
    """
    file = _builtin_file(name)
    if file is None:
        raise ProblemError(f"{name}: unknown built-in problem "
                           f"(built-in problems: {', '.join(builtin_problem_names())})")
    return file


def builtin_problem_description(name: str) -> str:
    """The comment that opens a built-in problem's file, on one line."""
    lines = []
    for line in builtin_problem_file(name).read_text(encoding="utf-8").splitlines():
        if not line.startswith("#"):
            break
        lines.append(line.lstrip("#").strip())
    return " ".join(lines)


def problem_source(source: str | FilePath) -> FilePath:
    """A problem file: ``source`` itself when it is a file, else the built-in problem of that name.

    Raises
    ------
    ProblemError
        One line naming the built-in problems, when ``source`` is neither.
    """
    file = FilePath(source)
    if file.is_file():
        return file
    builtin = _builtin_file(str(source))
    if builtin is not None:
        return builtin
    raise ProblemError(f"{source}: no such problem file, nor a built-in problem (built-in problems: "
                       f"{', '.join(builtin_problem_names())})")


def load_problem(file: str | FilePath) -> PathProblem:
    """Read, validate and build the problem in a TOML file, or a built-in problem by name.

    The name defaults to the file stem. A ``file`` that does not exist but is the name of a
    built-in example problem (:func:`builtin_problem_names`) loads that one.

    Raises
    ------
    ProblemError
        ``"<file>: <field>: <what was expected>"``, one line.
    """
    file = problem_source(file)
    spec, base_dir = read_problem_file(file)
    try:
        return problem_from_mapping(spec, base_dir, default_name=file.stem)
    except ProblemError as error:
        raise ProblemError(f"{file}: {error}") from error
