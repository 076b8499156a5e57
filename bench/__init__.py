"""toppbench: time-optimal path parameterization methods on the same problems, judged by one verifier.

The public API (see docs/api.md): :func:`load_problem`, :func:`solve`, the
:class:`Result` it returns and its :class:`Trajectory`, :func:`verify`, and :func:`register`
with :class:`MethodOptions`, :class:`Solution`, :class:`PhaseProfile` and :class:`Status` for
writing a method of your own.
"""

from toppbench.api import DEFAULT_GRID, Result, Trajectory, example_problem, load_problem, solve
from toppbench.plugins import import_plugin
from toppbench.problem_file import ProblemError
from toppbench.run_identity import toppbench_version
from toppbench.verify import DEFAULT_TOLERANCES, Tolerances, Verification, verify
from toppbench.methods.base import MethodOptions, method_names, register
from toppbench.methods.solution import PhaseProfile, Solution, Status
from toppbench.robots.problem import PathProblem

__version__ = toppbench_version()

__all__ = [
    "DEFAULT_GRID",
    "DEFAULT_TOLERANCES",
    "MethodOptions",
    "PathProblem",
    "PhaseProfile",
    "ProblemError",
    "Result",
    "Solution",
    "Status",
    "Tolerances",
    "Trajectory",
    "Verification",
    "__version__",
    "example_problem",
    "import_plugin",
    "load_problem",
    "method_names",
    "register",
    "solve",
    "verify",
]
