"""The ``toppbench`` command line: one console script, argparse subcommands."""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

from toppbench.plugins import import_plugin, is_file_spec

if TYPE_CHECKING:
    from toppbench.methods.solution import Solution

# Heavy libraries (NumPy, SciPy, Pinocchio, pandas, numba, CasADi, toppra, matplotlib) are imported
# only by the command that needs them: `toppbench --help` imports none, and each subcommand's
# options are added (with the defaults they name) only when that subcommand is used.

EXIT_OK, EXIT_NOT_ACCEPTED, EXIT_BAD_INPUT = 0, 1, 2
EXIT_SIGNAL = 128  # + the signal number, as a shell reports a process ended by a signal


class _Terminated(BaseException):
    """SIGTERM, raised in the main thread as Python raises KeyboardInterrupt for SIGINT."""


def _raise_terminated(signum, frame) -> None:
    raise _Terminated()


class InputError(Exception):
    """A user mistake on the command line: reported in one line, exit code 2."""


def import_plugins(specs: Sequence[str]) -> list[str]:
    """Import every ``--plugin`` (module name or .py file) so its methods are registered.

    Returns the plugins as worker processes should import them: files as absolute paths, so a
    worker started in another directory finds them too.
    """
    from toppbench.methods.base import RegistrationError

    for spec in specs:
        try:
            import_plugin(spec)
        except ImportError as error:
            raise InputError(f"--plugin: {error}") from None
        except RegistrationError as error:
            raise InputError(f"--plugin: {spec}: {error}") from None
        except Exception as error:  # the plugin's own code failed while importing
            raise InputError(f"--plugin: importing {spec!r} raised {type(error).__name__}: {error}") from None
    return [str(Path(spec).resolve()) if is_file_spec(spec) else spec for spec in specs]


def print_json(record: dict) -> None:
    """One JSON object on stdout, with its text as it is (s̈, N·m), not escaped to ASCII."""
    text = json.dumps(record, ensure_ascii=False)
    encoding = getattr(sys.stdout, "encoding", None) or "utf-8"
    try:
        text.encode(encoding)
    except (UnicodeEncodeError, LookupError):  # a stdout that cannot show it: escaped, still valid JSON
        text = json.dumps(record)
    print(text)


def _added_methods(suite, specs: Sequence[str]):
    """``suite`` with the ``--method NAME[:GRID,GRID...]`` methods added (a grid method without
    grids gets the suite default, [100])."""
    from dataclasses import replace

    from toppbench.methods.base import MAX_GRID, get_method, method_names
    from toppbench.suite import MethodEntry

    added: list[MethodEntry] = []
    for spec in specs:
        name, _, grid_text = spec.partition(":")
        if name not in method_names():
            raise InputError(f"--method: unknown method {name!r} (valid methods: {', '.join(method_names())}; "
                             "a plugin's methods need its --plugin)")
        if name in {m.name for m in (*suite.methods, *added)}:
            raise InputError(f"--method: {name!r} is already in suite {suite.name} (choose it with --only-method)")
        if not get_method(name).uses_grid:
            if grid_text:
                raise InputError(f"--method: {name} is an integration method and takes no grid, got {spec!r}")
            grids: tuple[int | None, ...] = (None,)
        else:
            try:
                grids = (tuple(_integer_at_least(2, MAX_GRID)(text.strip()) for text in grid_text.split(","))
                         if grid_text else (100,))
            except argparse.ArgumentTypeError as error:
                raise InputError(f"--method {spec}: grid: {error} (give NAME:GRID,GRID,...)") from None
            if len(set(grids)) != len(grids):
                raise InputError(f"--method {spec}: a grid is listed twice")
        added.append(MethodEntry(name, grids, {}))
    return replace(suite, methods=(*suite.methods, *added)) if added else suite


def _warn_unused_plugin_methods(plugins: Sequence[str], used: set[str]) -> None:
    """One line per plugin that registers methods this command will not solve."""
    from toppbench.plugins import imported

    for plugin in imported(plugins):
        unused = [name for name in plugin.methods if name not in used]
        if unused:
            print(f"toppbench: warning: plugin {plugin.name} registers {', '.join(unused)}, which this run does not "
                  f"solve (add a method to the run with --method NAME, or list it in the suite file)", file=sys.stderr)


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value) or value <= 0.0:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}")
    return value


def _integer_at_least(minimum: int, maximum: int | None = None):
    """An argparse type: an integer >= ``minimum`` (and <= ``maximum``), or a one-line error."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or value < minimum or (maximum is not None and value > maximum):
            expected = f">= {minimum}" if maximum is None else f"from {minimum} to {maximum}"
            raise argparse.ArgumentTypeError(f"expected an integer {expected}, got {text!r}")
        return value

    return parse


def _timeout(text: str) -> float:
    """Seconds per case, by the rule suite files follow (:func:`toppbench.suite.check_timeout`)."""
    from toppbench.problem_file import ProblemError
    from toppbench.suite import MAX_TIMEOUT, check_timeout

    try:
        return check_timeout(float(text), "--timeout")
    except (ValueError, ProblemError):  # not a number, or out of range
        raise argparse.ArgumentTypeError(f"expected seconds > 0 and <= {MAX_TIMEOUT:g}, got {text!r}") from None


def _fraction(text: str) -> float:
    """An argparse type: a number in (0, 1], or a one-line error."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and 0.0 < value <= 1.0):
        raise argparse.ArgumentTypeError(f"expected a fraction in (0, 1], got {text!r}")
    return value


_positive_int = _integer_at_least(1)


def command_solve(args: argparse.Namespace) -> int:
    from toppbench.api import solve, velocity_limit_note, verdict_note
    from toppbench.methods.base import method_names
    from toppbench.problem_file import load_problem
    from toppbench.verify import DEFAULT_TOLERANCES, Tolerances

    import_plugins(args.plugin)
    if args.method not in method_names():
        raise InputError(f"--method: unknown method {args.method!r} (valid methods: {', '.join(method_names())})")
    problem = load_problem(args.file)
    tolerances = Tolerances(torque_violation=args.tolerance, boundary_speed=DEFAULT_TOLERANCES.boundary_speed)
    result = solve(problem, args.method, args.grid, tolerances=tolerances, verbose=args.verbose)
    record = result.record()
    trajectory = result.trajectory
    unwritable = None
    if args.out and trajectory is not None:
        from toppbench.trajectory import TooManyRows  # pandas: only when writing

        try:
            record["trajectory_rows"] = trajectory.to_csv(args.out, dt=args.dt)
        except TooManyRows as error:
            print_json(record)  # the result is kept; only the trajectory is refused
            raise InputError(f"--dt: {error}; trajectory not written") from None
        except OSError as error:  # a folder, a missing folder, no permission: the record is still printed
            unwritable = f"--out: cannot write {args.out}: {error.strerror or error}"
            record["trajectory_error"] = unwritable
    elif args.out and result.solution.profile is not None:
        record["verifier"] = f"{record['verifier']}; trajectory not written: the profile has no time law".lstrip("; ")
        print(f"toppbench: --out: {args.out} not written: the profile of {result.method} has no time law",
              file=sys.stderr)
    elif args.out:  # the method gave no answer to write
        print(f"toppbench: --out: {args.out} not written: {result.method} says {result.status.value} and gave no "
              "profile", file=sys.stderr)
    for note in (velocity_limit_note(result, args.tolerance), verdict_note(result)):
        if note:
            print(f"toppbench: {note}", file=sys.stderr)
    if args.plot:
        record["plot"] = _solve_plot(problem, result.method, result.grid, result.solution, result.verified, args.plot)
    print_json(record)
    if unwritable:
        raise InputError(unwritable)
    return EXIT_OK if result.verified else EXIT_NOT_ACCEPTED


def _solve_plot(problem, method: str, grid: int | None, solution: Solution, verified: bool, file: str) -> str:
    """Draw one solve's phase plane and joint figure into ``file``; returns what was written."""
    if solution.profile is None:
        return f"not drawn: {method} gave no profile"
    from toppbench.plots import StoredAnswer, solve_figure
    from toppbench.profile_store import switching_points

    answer = StoredAnswer(method, "" if grid is None else str(grid), solution.profile,
                          switching_points(solution.details or {}), verified)
    solve_figure(problem, answer, file)
    return file


def command_check(args: argparse.Namespace) -> int:
    from toppbench.api import declared_velocity_note
    from toppbench.methods.phase_plane.feasibility import check_feasibility
    from toppbench.problem_file import load_problem

    problem = load_problem(args.file)
    note = declared_velocity_note(problem)
    if note:
        print(f"toppbench: {note}", file=sys.stderr)
    feasibility = check_feasibility(problem)
    record = {"problem": problem.name, "robot": problem.robot.name, "dof": problem.dof, "valid": True,
              **feasibility.as_record()}
    print_json(record)
    return EXIT_OK if feasibility.feasible else EXIT_NOT_ACCEPTED


def command_list(args: argparse.Namespace) -> int:
    if args.what == "robots":
        print(robot_table())
    elif args.what == "problems":
        from toppbench.problem_file import builtin_problem_description, builtin_problem_names

        names = builtin_problem_names()
        width = max(len(name) for name in names)
        for name in names:
            print(f"{name:<{width}}  {builtin_problem_description(name)}")
    else:
        from toppbench.methods.base import get_method, method_names

        for name in method_names():
            method = get_method(name)
            print(f"{name}  ({'grid' if method.uses_grid else 'integration'})")
    return EXIT_OK


def robot_table() -> str:
    """The catalog robots as aligned columns: name, dof, continuous joints, torque and velocity
    limits (inf: none in the URDF), source and description."""
    from toppbench.robots.catalog import describe

    def vector(values: list[float]) -> str:
        return "[" + ", ".join(f"{value:g}" for value in values) + "]"

    rows = [(row["name"], str(row["dof"]), str(row["continuous_joints"]), vector(row["torque_limit"]),
             vector(row["velocity_limit"]), row["source"], row["description"]) for row in describe()]
    header = ("name", "dof", "continuous", "torque_limit", "velocity_limit", "source", "description")
    widths = [max(len(cells[column]) for cells in [header, *rows]) for column in range(len(header))]
    lines = []
    for cells in [header, *rows]:
        *columns, last = cells
        aligned = [f"{cell:>{width}}" if index in (1, 2) else f"{cell:<{width}}"
                   for index, (cell, width) in enumerate(zip(columns, widths))]
        lines.append("  ".join([*aligned, last]).rstrip())
    return "\n".join(lines)


def _suite(args: argparse.Namespace):
    from toppbench.suite import load_suite

    return load_suite(args.suite)


def command_run(args: argparse.Namespace) -> int:
    from toppbench.runner import run_suite

    plugins = import_plugins(args.plugin)  # extra methods must be registered before the suite names them
    suite = _added_methods(_suite(args), args.method)
    for name in args.only_method or []:
        if name not in {m.name for m in suite.methods}:
            raise InputError(f"--only-method: {name!r} is not in suite {suite.name} "
                             f"(its methods: {', '.join(m.name for m in suite.methods)})")
    for name in args.only_problem or []:
        if name not in {p.name for p in suite.problems}:
            raise InputError(f"--only-problem: {name!r} is not in suite {suite.name}")
    _warn_unused_plugin_methods(plugins, {m.name for m in suite.methods
                                          if not args.only_method or m.name in args.only_method})
    start = time.monotonic()
    if args.scheduler is not None and args.executor != "dask":
        raise InputError("--scheduler: only with --executor dask")
    if args.executor == "dask":
        from toppbench.dask_executor import DaskMissing, _import_distributed

        try:
            _import_distributed()
        except DaskMissing as error:
            raise InputError(str(error)) from None
    file = run_suite(suite, args.results, jobs=args.jobs, rerun=args.rerun,
                     only_method=frozenset(args.only_method) if args.only_method else None,
                     only_problem=frozenset(args.only_problem) if args.only_problem else None, timeout=args.timeout,
                     plugins=plugins,
                     compute_references=not args.no_references, executor=args.executor, scheduler=args.scheduler)
    print(f"results: {file} ({time.monotonic() - start:.1f} s wall)")
    return EXIT_OK


def command_reference(args: argparse.Namespace) -> int:
    from toppbench.folder import locked_folder
    from toppbench.reference import PendingRerun, ReferenceTable, reference_tasks
    from toppbench.reference_rules import CANDIDATE_SETS, check_reference_candidates
    from toppbench.runner import results_dir, run_tasks

    import_plugins(args.plugin)
    suite = _suite(args)
    names = suite.reference_candidates
    if args.candidates in CANDIDATE_SETS:
        names = CANDIDATE_SETS[args.candidates]
    elif args.candidates is not None:
        names = check_reference_candidates([name.strip() for name in args.candidates.split(",") if name.strip()],
                                           "--candidates")
    problems = suite.problems
    if args.sample is not None:
        if args.sample > len(problems):
            raise InputError(f"--sample: expected at most {len(problems)} (the problems of suite {suite.name}), "
                             f"got {args.sample}")
        problems = problems[:args.sample]  # the suite's order: a sweep interleaves its robots
    only = frozenset(args.only_problem or [])
    for name in sorted(only):
        if name not in {p.name for p in suite.problems}:
            raise InputError(f"--only-problem: {name!r} is not in suite {suite.name}")
    if only:
        problems = [p for p in problems if p.name in only]
    with locked_folder(results_dir(suite, args.results)) as directory:
        file = directory / "reference.csv"
        table = ReferenceTable(file)
        pending = PendingRerun(file)
        if args.rerun:  # the chosen problems again, each row replaced in place; the others stay
            left = set(pending.start([p.name for p in problems]))
            missing = [p for p in problems if p.name in left]
        else:  # missing rows, and rows of a problem whose specification changed since
            missing = [p for p in problems if not table.has(p.name, p.spec_hash)]
        start = time.monotonic()

        def store(task: dict, row: dict) -> None:
            table.put({**row, "problem_hash": task["problem_hash"]})
            if args.rerun:
                pending.done(row["problem"])
            print(f"{row['problem']}: {row.get('reference_duration')} confirmed={row.get('confirmed')} "
                  f"{row.get('source') or row.get('note', '')}", flush=True)

        run_tasks(reference_tasks(missing, names), store, jobs=args.jobs, timeout=args.timeout)
    print(f"references: {file} ({len(missing)} computed, {time.monotonic() - start:.1f} s wall)")
    return EXIT_OK


def command_report(args: argparse.Namespace) -> int:
    from toppbench.report import write_report
    from toppbench.suite import load_suite
    from toppbench.which_method import write_summary

    import_plugins(args.plugin)  # a suite naming a plugin's method loads only with it
    names = args.suite or ["default"]
    twice = sorted({name for name in names if names.count(name) > 1})
    if twice:
        raise InputError(f"--suite: {', '.join(twice)} given more than once (each suite's rows count once)")
    suites = [load_suite(name) for name in names]
    for suite in suites:
        print(f"report: {write_report(suite, args.results)}")
    if args.which_method:
        words = ["toppbench report", *(f"--suite {name}" for name in names),
                 f"--results {args.results}", f"--which-method {args.which_method}"]
        print(f"which method when: {write_summary(suites, args.results, args.which_method, ' '.join(words))}")
    return EXIT_OK


def command_plot(args: argparse.Namespace) -> int:
    from toppbench.plots import PlotError, write_plots

    import_plugins(args.plugin)  # a suite naming a plugin's method loads only with it
    try:
        files = write_plots(_suite(args), args.results, problems=args.problem)
    except PlotError as error:
        raise InputError(str(error)) from None
    print(f"plots: {len(files)} files in {files[0].parent if files else '-'}")
    return EXIT_OK


def command_sweep(args: argparse.Namespace) -> int:
    from toppbench.sweep import PathKind, SweepOptions, VelocityLimit, write_sweep

    robots = tuple(name.strip() for name in args.robots.split(",") if name.strip())
    options = SweepOptions(robots, args.paths, args.seed, args.drives, VelocityLimit(args.velocity_limit),
                           args.acceleration_limit, PathKind(args.path), args.waypoints)
    try:
        file = write_sweep(options, args.out)
    except OSError as error:  # --out is a folder, or in a folder that cannot be created
        raise InputError(f"--out: cannot write {args.out or 'results/sweeps/'}: {error.strerror or error}") from None
    print(f"suite: {file} (run it with: toppbench run --suite {file} --executor dask)")
    return EXIT_OK


def command_guard(args: argparse.Namespace) -> int:
    from toppbench import guard

    rows = guard.measure(args.results, jobs=args.jobs)
    if args.update:
        old = guard.read_limits() if guard.THRESHOLDS.exists() else {}
        new = guard.limits_from(rows)
        guard.write_limits(new)
        lines = guard.changes(old, new)
        print("\n".join(lines) if lines else "no limit changed")
        print(f"limits: {guard.THRESHOLDS}")
        return EXIT_OK
    failures = guard.check(rows, guard.read_limits())
    if failures:
        print(guard.failure_table(failures))
        return EXIT_NOT_ACCEPTED
    print(f"guard: {len(rows)} cases within their limits")
    return EXIT_OK


class _VersionAction(argparse.Action):
    """``--version``: the version line, computed only when asked (it may call git)."""

    def __init__(self, option_strings, dest, **kwargs) -> None:
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        from toppbench.run_identity import version_line

        print(version_line())
        parser.exit(EXIT_OK)


class _Parser(argparse.ArgumentParser):
    """One-line errors; a subcommand's options may be added when it is first used (``options``),
    so that building the parser (and ``toppbench --help``) imports no heavy module."""

    def __init__(self, *args, options: Callable[[argparse.ArgumentParser], None] | None = None, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._add_options = options

    def _with_options(self) -> None:
        if self._add_options is not None:
            add, self._add_options = self._add_options, None
            add(self)

    def parse_known_args(self, args=None, namespace=None):
        self._with_options()
        return super().parse_known_args(args, namespace)

    def format_usage(self) -> str:
        self._with_options()
        return super().format_usage()

    def format_help(self) -> str:
        self._with_options()
        return super().format_help()

    def error(self, message: str) -> NoReturn:  # one line, exit code 2
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def _solve_options(solve: argparse.ArgumentParser) -> None:
    from toppbench.api import DEFAULT_GRID
    from toppbench.methods.base import MAX_GRID
    from toppbench.verify import DEFAULT_TOLERANCES

    solve.add_argument("file", help="problem file (TOML), or a built-in problem's name (see 'toppbench list problems')")
    solve.add_argument("--method", required=True, help="method name (see 'toppbench list methods')")
    solve.add_argument("--grid", type=_integer_at_least(2, MAX_GRID), default=DEFAULT_GRID,
                       help=f"grid intervals for grid methods (default {DEFAULT_GRID})")
    solve.add_argument("--out", help="write the trajectory to this CSV file")
    solve.add_argument("--dt", type=_positive_float, default=1e-3, help="CSV time step in seconds (default 0.001)")
    solve.add_argument("--tolerance", type=_positive_float, default=DEFAULT_TOLERANCES.torque_violation,
                       help="accepted relative torque violation (default 1e-3)")
    solve.add_argument("--verbose", action="store_true", help="let the solver print its log")
    solve.add_argument("--plugin", action="append", default=[],
                        help="import this module (name on PYTHONPATH, or a .py file) first: "
                        "its methods become --method choices")
    solve.add_argument("--plot", help="draw the phase plane and per-joint figure of this solve into this PNG file")


def _reference_options(reference: argparse.ArgumentParser) -> None:
    from toppbench.reference_rules import CANDIDATE_SETS, CANDIDATES

    _suite_options(reference, 900.0)
    reference.add_argument("--rerun", action="store_true",
                           help="recompute the chosen references (all, --sample's or --only-problem's), replacing "
                           "their rows and keeping the others; an interrupted rerun goes on where it stopped")
    reference.add_argument("--sample", type=_positive_int, metavar="K",
                           help="only the first K problems of the suite (a sweep's prefix is balanced over its robots)")
    reference.add_argument("--only-problem", action="append",
                           help="only this problem (repeat the option for several); with --rerun only these are "
                                "recomputed")
    reference.add_argument("--candidates", metavar="NAMES",
                           help="comma-separated candidates to compute, of two families or more, or a named set ("
                                + ", ".join(CANDIDATE_SETS) + "; default: the suite's [references], else set full): "
                                + ", ".join(CANDIDATES))
    reference.add_argument("--plugin", action="append", default=[],
                           help="import this module (name on PYTHONPATH, or a .py file) first: "
                           "a suite naming its methods needs it")


def _sweep_options(sweep: argparse.ArgumentParser) -> None:
    from toppbench.sweep import MAX_PATHS as MAX_SWEEP_PATHS
    from toppbench.sweep import MAX_WAYPOINTS as MAX_SWEEP_WAYPOINTS
    from toppbench.sweep import PathKind, VelocityLimit

    sweep.add_argument("--robots", required=True, help="catalog robots, comma separated (e.g. ur5,panda)")
    sweep.add_argument("--paths", type=_integer_at_least(1, MAX_SWEEP_PATHS), required=True,
                       help=f"random paths per robot (at most {MAX_SWEEP_PATHS})")
    sweep.add_argument("--seed", type=_integer_at_least(0), default=0, help="first seed (default 0)")
    sweep.add_argument("--drives", action="store_true", help="add armature 0.05 and viscous friction 0.5")
    sweep.add_argument("--velocity-limit", choices=[limit.value for limit in VelocityLimit],
                       default=VelocityLimit.NONE.value, help="joint velocity limits: none (default) or urdf")
    sweep.add_argument("--acceleration-limit", type=_fraction, default=None, metavar="FRACTION",
                       help="joint acceleration limit: this fraction, in (0, 1], of each joint's "
                            "torque-limited acceleration τ/M_jj at the centre of its range (default: none)")
    sweep.add_argument("--path", choices=[kind.value for kind in PathKind],
                       default=PathKind.RANDOM.value,
                       help="kind of path: random (5 waypoints, default), repeat (one listed twice: a stop), "
                            "out-and-back (one joint a→b→a, the others fixed), out-and-back-moving (the others move)")
    sweep.add_argument("--waypoints", type=_integer_at_least(2, MAX_SWEEP_WAYPOINTS), default=5,
                       help=f"random waypoints per path, random and repeat paths "
                       f"(default 5, at most {MAX_SWEEP_WAYPOINTS})")
    sweep.add_argument("--out", help="suite file to write (default: results/sweeps/<name>.toml)")


def _suite_options(command: argparse.ArgumentParser, timeout_default: float | None) -> None:
    command.add_argument("--suite", default="default",
                         help="suite name (bench/suites/) or .toml file (default: default)")
    command.add_argument("--results", default="results", help="results root directory (default: results)")
    command.add_argument("--jobs", type=_positive_int, default=2, help="worker processes (default 2)")
    command.add_argument("--timeout", type=_timeout, default=timeout_default, help="seconds per case")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="toppbench", description="Time-optimal path parameterization benchmark")
    parser.add_argument("--version", action=_VersionAction, help="print toppbench's version (and git commit) and exit")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    solve = commands.add_parser("solve", help="solve one problem file with one method and verify the answer",
                                options=_solve_options)
    solve.set_defaults(handler=command_solve)

    check = commands.add_parser("check", help="validate a problem file and check that a parameterization can exist")
    check.add_argument("file", help="problem file (TOML), or a built-in problem's name (see 'toppbench list problems')")
    check.set_defaults(handler=command_check)

    run = commands.add_parser("run", help="solve every case of a suite with every method and verify")
    _suite_options(run, None)
    run.add_argument("--rerun", action="store_true", help="solve cases again that already have a row")
    run.add_argument("--only-method", action="append", help="only this method (repeat the option for several)")
    run.add_argument("--only-problem", action="append", help="only this problem (repeat the option for several)")
    run.add_argument("--plugin", action="append", default=[],
                     help="import this module (name on PYTHONPATH, or a .py file) in the workers (extra methods)")
    run.add_argument("--method", action="append", default=[], metavar="NAME[:GRIDS]",
                     help="add this method to the suite's run (repeatable); a grid method takes its grids as "
                          "NAME:100,1000 (default 100)")
    run.add_argument("--no-references", action="store_true", help="do not compute missing reference optima first")
    run.add_argument("--executor", choices=("local", "dask"), default="local",
                     help="local process pool (default) or Dask (pip install 'toppbench[dask]')")
    run.add_argument("--scheduler", help="Dask scheduler address, e.g. tcp://host:8786 (default: a LocalCluster)")
    run.set_defaults(handler=command_run)

    reference = commands.add_parser("reference", help="compute the reference optima of a suite's problems",
                                    options=_reference_options)
    reference.set_defaults(handler=command_reference)

    report = commands.add_parser("report", help="write results/<suite>/README.md from the result rows")
    report.add_argument("--suite", action="append", default=None,
                        help="suite name or .toml file (repeat for several; default: default)")
    report.add_argument("--which-method", metavar="FILE", default=None,
                        help="also write the 'which method when' summary over every --suite to FILE (Markdown)")
    report.add_argument("--results", default="results")
    report.add_argument("--plugin", action="append", default=[],
                        help="import this module (name on PYTHONPATH, or a .py file) first: "
                        "a suite naming its methods needs it")
    report.set_defaults(handler=command_report)

    plot = commands.add_parser("plot", help="write the figures under results/<suite>/plots/")
    plot.add_argument("--suite", default="default")
    plot.add_argument("--results", default="results")
    plot.add_argument("--problem", action="append", default=None,
                      help="draw this problem's phase plane and joint figure "
                      "(repeatable; default: representative ones)")
    plot.add_argument("--plugin", action="append", default=[],
                      help="import this module (name on PYTHONPATH, or a .py file) first: "
                      "a suite naming its methods needs it")
    plot.set_defaults(handler=command_plot)

    sweep = commands.add_parser("sweep", help="write a suite of many seeded random paths per robot",
                                options=_sweep_options)
    sweep.set_defaults(handler=command_sweep)

    guard_command = commands.add_parser(
        "guard", help="run the guard suite against its committed limits (bench/suites/guard/thresholds.toml)")
    guard_command.add_argument("--update", action="store_true",
                               help="rewrite the limits from this run and print the changes")
    guard_command.add_argument("--results", default="results", help="results root directory (default: results)")
    guard_command.add_argument("--jobs", type=_positive_int, default=2)
    guard_command.set_defaults(handler=command_guard)

    listing = commands.add_parser("list", help="list catalog robots, methods or built-in problems")
    listing.add_argument("what", choices=("robots", "methods", "problems"))
    listing.set_defaults(handler=command_list)
    return parser


_USER_ERRORS = (("toppbench.problem_file", "ProblemError"), ("toppbench.folder", "FolderError"),
                ("toppbench.runner", "WorkerStartupError"))
"""Errors reported in one line with exit code 2 besides :class:`InputError`, by module: only the
modules a command imported can have raised theirs, so none is imported to catch it."""


def _user_errors() -> tuple[type[BaseException], ...]:
    errors: list[type[BaseException]] = [InputError]
    for module, name in _USER_ERRORS:
        if module in sys.modules:
            errors.append(getattr(sys.modules[module], name))
    return tuple(errors)


def main(argv: Sequence[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exit_request:  # argparse: --help, or a bad argument (one line, code 2)
        return int(exit_request.code or 0)
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _raise_terminated) if main_thread else None
    try:
        return args.handler(args)
    except Exception as error:
        if not isinstance(error, _user_errors()):
            raise
        print(f"toppbench: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (KeyboardInterrupt, _Terminated) as stop:
        number = signal.SIGINT if isinstance(stop, KeyboardInterrupt) else signal.SIGTERM
        if sys.stderr.isatty():  # after a progress bar's unfinished line
            print(file=sys.stderr)
        print(f"toppbench: stopped by {number.name}; rows already written are kept (run the same command again "
              "to resume)", file=sys.stderr)
        return EXIT_SIGNAL + number
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
