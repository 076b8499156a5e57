"""Benchmark suites (TOML): problems and method × grid combinations.

A suite file::

    name = "quick"                      # optional, default: the file stem
    repeats = 1                         # optional: solves per case (timing repeats)
    timeout = 120                       # optional: seconds per case
    [[problems]]                        # inline, with the problem-file fields
    name = "pendulum_swing"
    robot = { name = "pendulum" }
    path = { waypoints = [[-1.0], [1.0]] }
    [[problems]]
    file = "../problems/two_link.toml"  # or a problem file, relative to the suite
    [[generate]]                        # or robot × seeded random paths × drive variants
    robots = ["ur5", "panda"]
    paths = 2                           # seeds seed, seed+1, ...
    seed = 0
    waypoints = 5
    range_fraction = 0.5
    variants = ["rigid", "drives"]      # names from [variants]
    [variants.drives]                   # robot-table fields added to the generated problems
    armature = 0.1
    viscous_friction = 0.5
    [[methods]]
    name = "toppra"
    grids = [100, 1000]                 # grid methods; integration methods take none
    options = { discretization = "interpolation" }
    [references]                        # optional: the candidates of the reference optima
    candidates = ["switching_robust", "toppra_extrapolated"]   # default: set "full"
    # or: set = "fast"                  # a named set (toppbench.reference_rules.CANDIDATE_SETS)

Every problem is validated when the suite is loaded; mistakes raise
:class:`toppbench.problem_file.ProblemError` naming the suite file and the field.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path as FilePath
from typing import Any

from toppbench.methods.base import MAX_GRID, OptionError, checked_options, get_method, method_names
from toppbench.names import check_name
from toppbench.problem_file import ProblemError, problem_from_mapping, read_problem_file
from toppbench.reference_rules import FULL, candidate_set, check_reference_candidates
from toppbench.spec_hash import problem_hash

SUITES_DIR = FilePath(__file__).resolve().parent / "suites"
MAX_REPEATS = 100
"""Most timing repeats of a case: each is a full solve."""
MAX_PATHS = 10_000
"""Most random paths a generator table may ask for, per robot and variant."""
SUITE_KEYS = ("generate", "methods", "name", "problems", "references", "repeats", "timeout", "variants")
GENERATE_KEYS = ("paths", "range_fraction", "robots", "seed", "variants", "waypoints")
METHOD_KEYS = ("grids", "name", "options")
REFERENCE_KEYS = ("candidates", "set")
RIGID = "rigid"
MAX_TIMEOUT = 86400.0  # seconds per case: a day


@dataclass(frozen=True)
class ProblemEntry:
    """A suite problem as a validated mapping, rebuilt in each worker.

    ``variant`` names the drive variant ('rigid' when the robot has no drive terms).
    """

    name: str
    spec: Mapping[str, Any]
    base_dir: str
    robot: str
    path_label: str
    variant: str

    @cached_property
    def spec_hash(self) -> str:
        """:func:`toppbench.spec_hash.problem_hash` of this problem: what its rows and its
        reference record, so a changed problem under the same name is solved again."""
        return problem_hash(self.spec, self.base_dir)


@dataclass(frozen=True)
class MethodEntry:
    name: str
    grids: tuple[int | None, ...]
    options: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Case:
    """One (problem, method, grid, repeat) to solve; ``key`` identifies its result row."""

    problem: ProblemEntry
    method: str
    grid: int | None
    repeat: int
    options: Mapping[str, Any]

    @property
    def key(self) -> tuple[str, str, str, int]:
        return (self.problem.name, self.method, grid_label(self.grid), self.repeat)


def grid_label(grid: int | None) -> str:
    return "" if grid is None else str(int(grid))


@dataclass(frozen=True)
class Suite:
    name: str
    file: str
    problems: tuple[ProblemEntry, ...]
    methods: tuple[MethodEntry, ...]
    repeats: int = 1
    timeout: float = 120.0
    reference_candidates: tuple[str, ...] = FULL

    def cases(self, only_method: Collection[str] | str | None = None,
              only_problem: Collection[str] | str | None = None) -> list[Case]:
        """Every case in a stable order: problems as listed, then methods, grids, repeats.

        ``only_method`` / ``only_problem``: a name or a collection of names to keep (None: all).
        """
        methods = {only_method} if isinstance(only_method, str) else only_method
        problems = {only_problem} if isinstance(only_problem, str) else only_problem
        out = []
        for problem in self.problems:
            if problems is not None and problem.name not in problems:
                continue
            for method in self.methods:
                if methods is not None and method.name not in methods:
                    continue
                for grid in method.grids:
                    for repeat in range(self.repeats):
                        out.append(Case(problem, method.name, grid, repeat, dict(method.options)))
        return out


def _fail(file: FilePath, message: str) -> ProblemError:
    return ProblemError(f"{file}: {message}")


def _keys(table: Mapping[str, Any], allowed: tuple[str, ...], where: str, file: FilePath) -> None:
    for key in sorted(table):
        if key not in allowed:
            raise _fail(file, f"{where}{key}: unknown key (valid keys: {', '.join(allowed)})")


def _positive_int(value: Any, where: str, file: FilePath, minimum: int = 1, maximum: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise _fail(file, f"{where}: expected an integer >= {minimum}, got {value!r}")
    if maximum is not None and value > maximum:
        raise _fail(file, f"{where}: expected an integer <= {maximum}, got {value!r}")
    return value


def _grid(value: Any, where: str, file: FilePath) -> int:
    grid = _positive_int(value, where, file, minimum=2)
    if grid > MAX_GRID:
        raise _fail(file, f"{where}: expected an integer <= {MAX_GRID} (the largest grid), got {grid}")
    return grid


def _list(spec: Mapping[str, Any], key: str, file: FilePath, what: str) -> list:
    value = spec.get(key, [])
    if not isinstance(value, list):
        raise _fail(file, f"{key}: expected a list of {what} (e.g. [[{key}]] tables), got {value!r}")
    return value


def check_timeout(value: Any, field: str) -> float:
    """Seconds per case: a finite number in (0, MAX_TIMEOUT] (suite files and --timeout alike)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value <= MAX_TIMEOUT:
        raise ProblemError(f"{field}: expected seconds > 0 and <= {MAX_TIMEOUT:g}, got {value!r}")
    return float(value)


def _reference_candidates(spec: Mapping[str, Any], file: FilePath) -> tuple[str, ...]:
    """The ``[references]`` table: which candidates the reference optima are computed from."""
    table = spec.get("references", {})
    if not isinstance(table, Mapping):
        raise _fail(file, "references: expected a table (e.g. [references] with candidates = [...])")
    _keys(table, REFERENCE_KEYS, "references.", file)
    if "candidates" in table and "set" in table:
        raise _fail(file, "references: give either candidates or set, not both")
    try:
        if "set" in table:
            return candidate_set(table["set"], "references.set")
        if "candidates" not in table:
            return FULL
        return check_reference_candidates(table["candidates"], "references.candidates")
    except ProblemError as error:
        raise _fail(file, str(error)) from None


def _read(file: FilePath) -> tuple[dict[str, Any], FilePath]:
    try:
        return read_problem_file(file)
    except UnicodeDecodeError as error:
        raise ProblemError(f"{file}: not UTF-8 text (byte {error.start})") from None


def _problem(spec: Mapping[str, Any], base_dir: FilePath, file: FilePath, where: str, default_name: str,
             path_label: str, variant: str) -> ProblemEntry:
    try:
        name = check_name(spec.get("name", default_name), "name")  # a resume key and part of file names
        problem = problem_from_mapping(spec, base_dir, default_name=default_name)
    except ProblemError as error:
        raise _fail(file, f"{where}: {error}") from error
    robot_table = spec.get("robot", {})
    has_drives = problem.robot.has_viscous_friction or problem.robot.has_coulomb_friction or bool(
        (problem.robot.armature != 0.0).any()
    )
    robot = robot_table.get("name") or FilePath(str(robot_table.get("urdf", "urdf"))).stem
    return ProblemEntry(name, dict(spec), str(base_dir), robot, path_label,
                        variant if variant else ("drives" if has_drives else RIGID))


def load_suite(name_or_file: str) -> Suite:
    """A suite by name (``bench/suites/<name>.toml``) or by file path.

    Raises
    ------
    ProblemError
        The file and the first invalid field, in one line.
    """
    file = FilePath(name_or_file)
    if not file.suffix:
        file = SUITES_DIR / f"{name_or_file}.toml"
        if not file.is_file():
            known = ", ".join(sorted(p.stem for p in SUITES_DIR.glob("*.toml")))
            raise ProblemError(f"--suite: unknown suite {name_or_file!r} "
                               f"(built-in suites: {known}; or give a .toml file)")
    spec, base_dir = _read(file)
    _keys(spec, SUITE_KEYS, "", file)
    try:
        name = check_name(spec.get("name", file.stem), "name")  # the results folder's name
        timeout = check_timeout(spec.get("timeout", 120.0), "timeout")
    except ProblemError as error:
        raise _fail(file, str(error)) from None
    repeats = _positive_int(spec.get("repeats", 1), "repeats", file, maximum=MAX_REPEATS)
    reference_candidates = _reference_candidates(spec, file)
    variants = spec.get("variants", {})
    if not isinstance(variants, Mapping) or not all(isinstance(v, Mapping) for v in variants.values()):
        raise _fail(file, "variants: expected a table of named robot-field tables (e.g. [variants.drives])")
    problems: list[ProblemEntry] = []
    for index, entry in enumerate(_list(spec, "problems", file, "problem tables")):
        where = f"problems[{index}]"
        if not isinstance(entry, Mapping):
            raise _fail(file, f"{where}: expected a table")
        if "file" in entry:
            if set(entry) - {"file"}:
                raise _fail(file, f"{where}: a problem given by 'file' takes no other keys")
            problem_file = (base_dir / str(entry["file"])).resolve()
            inner, inner_dir = _read(problem_file)
            problems.append(_problem(inner, inner_dir, file, where, problem_file.stem, "file", ""))
        else:
            problems.append(_problem(entry, base_dir, file, where, f"problem{index}", "inline", ""))
    for index, entry in enumerate(_list(spec, "generate", file, "generator tables")):
        where = f"generate[{index}]"
        if not isinstance(entry, Mapping):
            raise _fail(file, f"{where}: expected a table")
        _keys(entry, GENERATE_KEYS, f"{where}.", file)
        robots = entry.get("robots")
        if not isinstance(robots, list) or not robots:
            raise _fail(file, f"{where}.robots: expected a list of catalog robot names")
        paths = _positive_int(entry.get("paths", 1), f"{where}.paths", file, maximum=MAX_PATHS)
        seed = _positive_int(entry.get("seed", 0), f"{where}.seed", file, minimum=0)
        count = _positive_int(entry.get("waypoints", 5), f"{where}.waypoints", file, minimum=2)
        fraction = entry.get("range_fraction", 0.5)
        variant_names = entry.get("variants", [RIGID])
        if not isinstance(variant_names, list) or not variant_names:
            raise _fail(file, f"{where}.variants: expected a list of variant names")
        for variant in variant_names:
            if variant != RIGID and variant not in variants:
                valid = ", ".join([RIGID, *sorted(variants)])
                raise _fail(file, f"{where}.variants: unknown variant {variant!r} (valid: {valid})")
        for robot in robots:
            for k in range(paths):
                for variant in variant_names:
                    robot_table = {"name": robot, **(dict(variants[variant]) if variant != RIGID else {})}
                    problem_name = f"{robot}-s{seed + k}-{variant}"
                    problem_spec = {
                        "name": problem_name,
                        "robot": robot_table,
                        "path": {"random": {"seed": seed + k, "waypoints": count, "range_fraction": fraction}},
                    }
                    problems.append(_problem(problem_spec, base_dir, file, f"{where} ({problem_name})",
                                             problem_name, f"random seed {seed + k}", variant))
    seen: set[str] = set()
    for problem in problems:
        if problem.name in seen:
            raise _fail(file, f"problems: the name {problem.name!r} is used twice")
        seen.add(problem.name)
    methods: list[MethodEntry] = []
    for index, entry in enumerate(_list(spec, "methods", file, "method tables")):
        where = f"methods[{index}]"
        if not isinstance(entry, Mapping) or "name" not in entry:
            raise _fail(file, f"{where}: expected a table with a 'name'")
        _keys(entry, METHOD_KEYS, f"{where}.", file)
        if entry["name"] not in method_names():
            raise _fail(file, f"{where}.name: unknown method {entry['name']!r} "
                              f"(valid methods: {', '.join(method_names())})")
        if any(m.name == entry["name"] for m in methods):  # one key per case: merge the grids instead
            raise _fail(file, f"{where}.name: method {entry['name']!r} is listed twice "
                              "(give all its grids in one entry)")
        method = get_method(entry["name"])
        if method.uses_grid:
            grids = entry.get("grids", [100])
            if not isinstance(grids, list) or not grids:
                raise _fail(file, f"{where}.grids: expected a list of integers >= 2")
            grids = tuple(_grid(g, f"{where}.grids", file) for g in grids)
            twice = sorted({g for g in grids if grids.count(g) > 1})
            if twice:
                raise _fail(file, f"{where}.grids: {twice[0]} is listed twice")
        else:
            if "grids" in entry:
                raise _fail(file, f"{where}.grids: {entry['name']} is an integration method and takes no grid")
            grids = (None,)
        options = entry.get("options", {})
        if not isinstance(options, Mapping):
            raise _fail(file, f"{where}.options: expected a table")
        try:
            options = checked_options(method, options)
        except OptionError as error:
            raise _fail(file, f"{where}.options.{error}") from None
        methods.append(MethodEntry(entry["name"], grids, dict(options)))
    if not problems:
        raise _fail(file, "problems: the suite has no problem (give [[problems]] or [[generate]])")
    if not methods:
        raise _fail(file, "methods: the suite has no method (give [[methods]])")
    return Suite(name, str(file), tuple(problems), tuple(methods), repeats, timeout, reference_candidates)
