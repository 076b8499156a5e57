"""toppbench: time-optimal path parameterization methods on the same problems, judged by one verifier.

The public API (see docs/api.md): :func:`load_problem`, :func:`solve`, the
:class:`Result` it returns and its :class:`Trajectory`, :func:`verify`, and :func:`register`
with :class:`MethodOptions`, :class:`Solution`, :class:`PhaseProfile` and :class:`Status` for
writing a method of your own.

The names are imported on first use (PEP 562), so that ``import toppbench.cli`` (and
``toppbench --help``) does not pay for NumPy, SciPy and Pinocchio before it needs them.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

_EXPORTS = {
    "DEFAULT_GRID": "toppbench.api",
    "Result": "toppbench.api",
    "Trajectory": "toppbench.api",
    "example_problem": "toppbench.api",
    "load_problem": "toppbench.api",
    "solve": "toppbench.api",
    "import_plugin": "toppbench.plugins",
    "ProblemError": "toppbench.problem_file",
    "DEFAULT_TOLERANCES": "toppbench.verify",
    "Tolerances": "toppbench.verify",
    "Verification": "toppbench.verify",
    "verify": "toppbench.verify",
    "MethodOptions": "toppbench.methods.base",
    "method_names": "toppbench.methods.base",
    "register": "toppbench.methods.base",
    "PhaseProfile": "toppbench.methods.solution",
    "Solution": "toppbench.methods.solution",
    "Status": "toppbench.methods.solution",
    "PathProblem": "toppbench.robots.problem",
}

__all__ = sorted([*_EXPORTS, "__version__"])

if TYPE_CHECKING:  # static tools see the names where they are defined; `X as X` marks a re-export
    from toppbench.api import DEFAULT_GRID as DEFAULT_GRID
    from toppbench.api import Result as Result
    from toppbench.api import Trajectory as Trajectory
    from toppbench.api import example_problem as example_problem
    from toppbench.api import load_problem as load_problem
    from toppbench.api import solve as solve
    from toppbench.methods.base import MethodOptions as MethodOptions
    from toppbench.methods.base import method_names as method_names
    from toppbench.methods.base import register as register
    from toppbench.methods.solution import PhaseProfile as PhaseProfile
    from toppbench.methods.solution import Solution as Solution
    from toppbench.methods.solution import Status as Status
    from toppbench.plugins import import_plugin as import_plugin
    from toppbench.problem_file import ProblemError as ProblemError
    from toppbench.robots.problem import PathProblem as PathProblem
    from toppbench.verify import DEFAULT_TOLERANCES as DEFAULT_TOLERANCES
    from toppbench.verify import Tolerances as Tolerances
    from toppbench.verify import Verification as Verification
    from toppbench.verify import verify as verify

    __version__: str


def __getattr__(name: str) -> Any:
    if name == "__version__":
        from toppbench.run_identity import toppbench_version

        value: Any = toppbench_version()
    elif name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
    else:
        raise AttributeError(f"module 'toppbench' has no attribute {name!r}")
    globals()[name] = value  # once: later lookups find it without this hook
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
