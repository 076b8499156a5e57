"""Solving one case where it runs (a worker process): problem rebuild, solve, verify, row.

A task is a plain dict so it pickles to any executor; the problem travels as its validated
mapping and is rebuilt (and cached) in the worker.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from toppbench.failures import crash_solution
from toppbench.feasible import feasible_duration, relative_gap
from toppbench.methods.base import MethodOptions, get_method
from toppbench.problem_file import problem_from_mapping
from toppbench.profile_store import PROFILE_KEY, profile_record
from toppbench.returns import checked_solution
from toppbench.suite import Case, grid_label
from toppbench.verify import DEFAULT_TOLERANCES, verify

_PROBLEMS: dict[tuple[str, str], Any] = {}


def task_of(case: Case, reference: float | None) -> dict[str, Any]:
    p = case.problem
    return {
        "kind": "case",
        "problem": p.name,
        "spec": dict(p.spec),
        "base_dir": p.base_dir,
        "robot": p.robot,
        "path": p.path_label,
        "variant": p.variant,
        "method": case.method,
        "grid": case.grid,
        "repeat": case.repeat,
        "options": dict(case.options),
        "reference": reference,
    }


def problem_of(task: Mapping[str, Any]):
    key = (task["problem"], repr(sorted(task["spec"].items())))
    if key not in _PROBLEMS:
        _PROBLEMS[key] = problem_from_mapping(task["spec"], task["base_dir"], default_name=task["problem"])
    return _PROBLEMS[key]


def base_row(task: Mapping[str, Any], dof: int | None = None) -> dict[str, Any]:
    return {
        "problem": task["problem"],
        "robot": task["robot"],
        "dof": dof,
        "path": task["path"],
        "variant": task["variant"],
        "method": task["method"],
        "grid": grid_label(task["grid"]),
        "repeat": task["repeat"],
        "reference_duration": task.get("reference"),
    }


def solve_case(task: Mapping[str, Any]) -> dict[str, Any]:
    """Solve and verify one case; a method exception becomes an ``error`` row.

    Beside the verdict, the row carries the answer's feasible duration (the smallest uniform
    slow-down the verifier accepts, :mod:`toppbench.feasible`) and, under
    :data:`toppbench.profile_store.PROFILE_KEY`, the profile's knots for the runner to store.
    """
    problem = problem_of(task)
    method = get_method(task["method"])
    options = MethodOptions(grid=task["grid"], extra=task["options"])
    try:
        solution = checked_solution(method.solve(problem, options))
    except Exception as error:  # one row, not the run
        solution = crash_solution(error)
    verdict = verify(problem, solution, DEFAULT_TOLERANCES)
    reference = task.get("reference")
    duration = verdict.duration if solution.profile is not None else math.nan
    gap = relative_gap(duration, reference)
    feasible = feasible_duration(problem, solution.profile, DEFAULT_TOLERANCES, verdict=verdict)
    details = solution.details or {}
    return {
        **base_row(task, problem.dof),
        "status": solution.status.value,
        "verified": bool(verdict.success),
        "duration": duration,
        "gap": gap,
        "max_torque_violation": verdict.max_torque_violation,
        "boundary_error": verdict.boundary_error,
        "setup_s": solution.setup_s,
        "solve_s": solution.solve_s,
        "iterations": details.get("iterations"),
        "switch_count": details.get("switch_count"),
        "message": solution.message,
        "verifier_message": verdict.reason,
        "max_velocity_violation": verdict.max_velocity_violation,
        "max_acceleration_violation": verdict.max_acceleration_violation,
        "feasible_duration": feasible.duration,
        "feasible_gap": relative_gap(feasible.duration, reference),
        "feasible_slowdown": feasible.slowdown,
        "feasible_message": feasible.message,
        PROFILE_KEY: profile_record(solution),
    }
