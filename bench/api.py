"""The public Python API: load a problem, solve it with any registered method, verify, use the trajectory.

Everything here is re-exported by :mod:`toppbench`::

    import toppbench
    problem = toppbench.load_problem(toppbench.example_problem("pendulum"))
    result = toppbench.solve(problem, "toppra", grid=1000)
    if result.verified:
        q = result.trajectory(0.5 * result.duration)   # shape (n,)

A result counts only when :attr:`Result.verified` is true: the independent verifier
(:func:`toppbench.verify.verify`) accepted it, whatever status the method reported.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass
from os import PathLike, fspath
from pathlib import Path as FilePath
from typing import TYPE_CHECKING, Any

import numpy as np

from toppbench import problem_file
from toppbench.failures import crash_solution
from toppbench.methods.base import (
    MAX_GRID,
    MethodOptions,
    OptionError,
    checked_options,
    get_method,
    method_names,
    solve_without_jit,
)
from toppbench.methods.solution import Profile, Solution, Status
from toppbench.returns import checked_solution
from toppbench.robots.problem import PathProblem
from toppbench.verify import (
    DEFAULT_TOLERANCES,
    JointTrajectory,
    Tolerances,
    Verification,
    joint_trajectory,
    sample_count,
    verify,
)

if TYPE_CHECKING:
    import pandas as pd

DEFAULT_GRID = 1000
"""Grid intervals for grid methods unless told otherwise (see docs/cli.md: at N = 100 the grid
methods are verified on 2 % of the sweep's random paths, at N = 1000 on 98 %)."""


def example_problem(name: str) -> FilePath:
    """The file of a problem shipped with toppbench (``pendulum``, ``two_link``, ...).

    :func:`load_problem` takes the name itself too: ``load_problem("pendulum")``.

    Raises
    ------
    ValueError
        Naming the shipped problems, if there is none called ``name``.
    """
    return problem_file.builtin_problem_file(name)


def load_problem(source: str | PathLike[str] | Mapping[str, Any], base_dir: str | PathLike[str] = ".",
                 name: str = "problem") -> PathProblem:
    """A validated path problem from a TOML file or from a mapping with the same tables.

    Parameters
    ----------
    source
        A problem file path, the name of a built-in problem (``"pendulum"``; see
        ``toppbench list problems``), or a mapping like the parsed file (``robot``, ``path``,
        optionally ``boundary`` and ``name``).
    base_dir
        For a mapping: where a relative ``robot.urdf`` is looked up.
    name
        For a mapping without ``name``: the problem's name.

    Raises
    ------
    toppbench.problem_file.ProblemError
        One line naming the first invalid field and what was expected.
    """
    if isinstance(source, Mapping):
        return problem_file.problem_from_mapping(source, FilePath(base_dir), default_name=name)
    return problem_file.load_problem(fspath(source))


def _as_times(t: float | np.ndarray) -> tuple[np.ndarray, bool]:
    times = np.asarray(t, dtype=float)
    if not np.all(np.isfinite(times)):
        raise ValueError("trajectory times must be finite")
    return np.atleast_1d(times).ravel(), times.ndim == 0


class Trajectory:
    """The joint trajectory of a phase profile on its path: q(t), q̇(t), q̈(t), τ(t).

    The time law is the verifier's (ṡ² linear in s between profile samples, so s̈ is constant
    on each interval); torques come from the robot's inverse dynamics, friction included.
    Times outside ``[0, duration]`` are clipped to it.

    Parameters
    ----------
    problem
        The path problem the profile belongs to.
    profile
        The phase profile ṡ(s).

    Raises
    ------
    ValueError
        If the profile has no time law (it rests on a whole interval).
    """

    def __init__(self, problem: PathProblem, profile: Profile) -> None:
        self.problem = problem
        self.profile = profile
        self.law = profile.time_law()

    @property
    def duration(self) -> float:
        """Seconds from s = 0 to s = 1."""
        return self.law.duration

    @property
    def dof(self) -> int:
        return self.problem.dof

    def eval(self, t: float | np.ndarray) -> JointTrajectory:
        """Everything at times ``t``: s, ṡ, s̈ of shape (M,) and q, q̇, q̈, τ of shape (M, n).

        A scalar ``t`` gives M = 1.
        """
        times, _ = _as_times(t)
        return joint_trajectory(self.problem, self.law, np.clip(times, 0.0, self.duration))

    def __call__(self, t: float | np.ndarray, order: int = 0) -> np.ndarray:
        """Joint positions (``order`` 0), velocities (1) or accelerations (2) at ``t``.

        Returns
        -------
        Shape (n,) for a scalar ``t``, (M, n) for ``t`` of shape (M,).
        """
        if isinstance(order, (bool, np.bool_)) or not isinstance(order, numbers.Integral) or order not in (0, 1, 2):
            raise ValueError(f"order: expected the integer 0 (q), 1 (q̇) or 2 (q̈), got {order!r}")
        times, scalar = _as_times(t)
        sample = self.eval(times)
        values = (sample.q, sample.dq, sample.ddq)[order]
        return values[0] if scalar else values

    def torque(self, t: float | np.ndarray) -> np.ndarray:
        """Joint torques (forces) at ``t``: shape (n,) for a scalar ``t``, (M, n) otherwise."""
        times, scalar = _as_times(t)
        tau = self.eval(times).tau
        return tau[0] if scalar else tau

    def sample(self, dt: float = 1e-3) -> JointTrajectory:
        """Uniform in time at step ``dt`` from 0 to the duration, both ends included.

        Raises
        ------
        ValueError
            If ``dt`` is not a positive number of seconds, or (:class:`TooManyRows`) would give
            more than :data:`toppbench.trajectory.MAX_ROWS` samples.
        """
        from toppbench.trajectory import sample_trajectory

        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt: expected seconds > 0, got {dt!r}")
        return sample_trajectory(self.problem, self.profile, dt)

    def to_frame(self, dt: float = 1e-3) -> pd.DataFrame:
        """Columns ``t, s, sd, sdd``, then ``q_<joint>``, ``dq_<joint>``, ``ddq_<joint>``, ``tau_<joint>``."""
        from toppbench.trajectory import trajectory_frame  # pandas, only here

        return trajectory_frame(self.problem, self.sample(dt))

    def to_csv(self, file: str | PathLike[str], dt: float = 1e-3) -> int:
        """Write :meth:`to_frame` as CSV (no index column), in chunks; returns the number of rows.

        Raises
        ------
        ValueError
            As :meth:`sample`, or for a ``file`` that is not a path (e.g. a file descriptor),
            before anything is written.
        """
        from toppbench.trajectory import write_trajectory_csv

        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt: expected seconds > 0, got {dt!r}")
        return write_trajectory_csv(self.problem, self.profile, file, dt)


def _json_number(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


@dataclass(frozen=True)
class Result:
    """A method's answer to a problem with the verifier's verdict on it.

    Attributes
    ----------
    problem, method, grid
        What was solved, by which registered method, on how many intervals (None for
        integration methods).
    solution
        The method's own answer: status, message, profile, CPU seconds, details.
    verification
        The verifier's measurements; ``verification.success`` is the verdict.
    compile_s
        CPU seconds of one-time JIT work (numba compiling or loading the method's kernels) that
        this solve did first, apart from the solution's setup and solve times; 0 once this
        process has the kernels (see :func:`toppbench.methods.base.solve_without_jit`).
    """

    problem: PathProblem
    method: str
    grid: int | None
    solution: Solution
    verification: Verification
    compile_s: float = 0.0

    @property
    def verified(self) -> bool:
        return bool(self.verification.success)

    @property
    def status(self) -> Status:
        return self.solution.status

    @property
    def verdicts_agree(self) -> bool:
        """The method's own status and the verifier's verdict agree: ``ok`` ⇔ verified."""
        return (self.solution.status is Status.OK) == self.verified

    @property
    def duration(self) -> float:
        """The verifier's duration in seconds (NaN without a usable profile)."""
        return self.verification.duration

    @property
    def trajectory(self) -> Trajectory | None:
        """The joint trajectory of the answer, or None when there is no usable profile.

        Check :attr:`verified` before trusting it.
        """
        profile = self.solution.profile
        if profile is None:
            return None
        try:
            return Trajectory(self.problem, profile)
        except ValueError:
            return None

    def record(self) -> dict[str, Any]:
        """The flat record ``toppbench solve`` prints (JSON-ready: NaN becomes None)."""
        v = self.verification
        return {
            "problem": self.problem.name,
            "method": self.method,
            "grid": self.grid,
            "status": self.solution.status.value,
            "verified": self.verified,
            "verdicts_agree": self.verdicts_agree,
            "duration": _json_number(v.duration),
            "max_torque_violation": _json_number(v.max_torque_violation),
            "max_velocity_violation": _json_number(v.max_velocity_violation),
            "max_acceleration_violation": _json_number(v.max_acceleration_violation),
            "boundary_error": _json_number(v.boundary_error),
            "setup_s": self.solution.setup_s,
            "solve_s": self.solution.solve_s,
            "compile_s": self.compile_s,
            "message": self.solution.message,
            "verifier": v.reason,
            "verifier_samples": v.samples,
            "verifier_samples_capped": v.samples_capped,
        }


def solve(problem: PathProblem, method: str = "switching-robust", grid: int | None = DEFAULT_GRID,
          options: Mapping[str, Any] | None = None, tolerances: Tolerances = DEFAULT_TOLERANCES,
          verbose: bool = False) -> Result:
    """Solve ``problem`` with a registered method (built-in or plugin) and verify the answer.

    Parameters
    ----------
    problem
        From :func:`load_problem`.
    method
        A registered name (:func:`toppbench.methods.method_names`).
    grid
        Intervals in s for grid methods (default 1000); integration methods ignore it.
    options
        Method-specific options (as a suite's ``options`` table).
    tolerances
        What the verifier accepts.
    verbose
        Let the solver print its log.

    Raises
    ------
    ValueError
        For an unknown method (naming the registered ones), a grid outside 2 to
        :data:`toppbench.methods.base.MAX_GRID`, or options the method does not declare or
        values it does not take (naming the valid ones).

    Notes
    -----
    A method that raises costs its own answer, not the caller's program: the result has
    status ``error`` and the exception in its message. One-time JIT compilation is never inside
    the answer's setup and solve times: a first solve that compiled (or loaded) kernels is
    repeated, and the work is reported as :attr:`Result.compile_s`.
    """
    if method not in method_names():
        raise ValueError(f"method: unknown method {method!r} (valid methods: {', '.join(method_names())})")
    solver = get_method(method)
    if solver.uses_grid and (grid is None or isinstance(grid, (bool, np.bool_))
                             or not isinstance(grid, numbers.Integral) or not 2 <= grid <= MAX_GRID):
        raise ValueError(f"grid: expected an integer from 2 to {MAX_GRID} for the grid method {method}, got {grid!r}")
    used_grid = int(grid) if solver.uses_grid else None
    try:
        extra = checked_options(solver, options)
    except OptionError as error:  # the caller's input, not the method's failure
        raise ValueError(f"options: {error}") from None
    compile_s = 0.0
    try:
        solution, compile_s = solve_without_jit(solver, problem,
                                                MethodOptions(grid=used_grid, verbose=verbose, extra=extra))
        solution = checked_solution(solution)
    except Exception as error:  # a crashing method costs its own answer, not the caller's program
        solution = crash_solution(error)
    return Result(problem, method, used_grid, solution, verify(problem, solution, tolerances), compile_s)


def unapplied_velocity_limit(problem: PathProblem) -> np.ndarray | None:
    """The joint velocity limits the robot model (URDF) declares but the problem does not apply.

    Returns
    -------
    Shape (n,), or None when the problem applies velocity limits or the model declares no
    finite positive one for any joint (joints without one are +inf).
    """
    if problem.robot.velocity_limit is not None:
        return None
    declared = np.asarray(problem.robot.model.velocityLimit, dtype=float).copy()
    usable = np.isfinite(declared) & (declared > 0.0)
    if not np.any(usable):
        return None
    declared[~usable] = np.inf
    return declared


def velocity_limit_note(result: Result, tolerance: float = DEFAULT_TOLERANCES.torque_violation) -> str | None:
    """One line when the answer exceeds velocity limits the model declares but the problem ignores.

    The answer is sampled as the verifier samples it; ``tolerance`` is the accepted relative
    excess (the verifier's). None when there is nothing to say.
    """
    declared = unapplied_velocity_limit(result.problem)
    trajectory = result.trajectory
    if declared is None or trajectory is None:
        return None
    times = trajectory.law.uniform_times(count=sample_count(trajectory.duration))
    speed = np.max(np.abs(trajectory.eval(times).dq), axis=0)
    excess = (speed - declared) / declared
    joint = int(np.argmax(excess))
    if not excess[joint] > tolerance:
        return None
    name = result.problem.robot.joint_names[joint]
    return (f"note: the answer reaches |q̇| = {speed[joint]:.3g} on joint {name}, above the {declared[joint]:.3g} "
            "its robot model declares; this problem does not apply the model's velocity limits "
            "(add velocity_limit = \"urdf\" under [robot] to apply them)")


def verdict_note(result: Result) -> str | None:
    """One line when the method's status and the verifier's verdict disagree (None when they agree)."""
    if result.verdicts_agree:
        return None
    if result.verified:
        return (f"note: {result.method} says {result.status.value} but the verifier accepts its answer "
                "(the verifier's verdict decides the exit code)")
    reason = result.verification.reason or "rejected"
    return f"note: {result.method} says ok but the verifier rejects its answer: {reason}"


def declared_velocity_note(problem: PathProblem) -> str | None:
    """One line when the model declares velocity limits the problem does not apply (for ``check``)."""
    declared = unapplied_velocity_limit(problem)
    if declared is None:
        return None
    values = ", ".join("-" if not math.isfinite(v) else f"{v:g}" for v in declared)
    return (f"note: the robot model declares joint velocity limits [{values}] that this problem does not apply "
            "(add velocity_limit = \"urdf\" under [robot] to apply them)")
