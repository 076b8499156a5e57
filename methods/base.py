"""The method protocol and the registry of methods."""

from __future__ import annotations

import numbers
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, Mapping, Protocol

from toppbench.methods import compilation

if TYPE_CHECKING:
    from toppbench.methods.solution import Solution
    from toppbench.robots.problem import PathProblem


MAX_GRID = 20_000
"""Largest grid (intervals in s) a grid method accepts: casadi's NLP grows with it (579 MB peak
for ur5 at 5 000 intervals), and an unbounded grid exhausts the machine."""


@dataclass(frozen=True)
class MethodOptions:
    """Options common to every method, plus method-specific ``extra`` settings.

    Parameters
    ----------
    grid
        Number of intervals in s for grid methods, 2 to :data:`MAX_GRID`; ignored by integration
        methods.
    verbose
        Let the solver print its own log.
    extra
        Method-specific options by name.
    """

    grid: int | None = None
    verbose: bool = False
    extra: Mapping[str, Any] | None = None

    def __post_init__(self) -> None:
        if self.grid is not None and (isinstance(self.grid, bool) or not isinstance(self.grid, numbers.Integral)
                                      or not 2 <= self.grid <= MAX_GRID):
            raise ValueError(f"grid: expected an integer from 2 to {MAX_GRID}, got {self.grid!r}")

    def get(self, name: str, default: Any) -> Any:
        return default if self.extra is None else self.extra.get(name, default)


class Method(Protocol):
    """A TOPP method: ``solve(problem, options) -> Solution``."""

    name: str
    uses_grid: bool

    def solve(self, problem: PathProblem, options: MethodOptions) -> Solution: ...


def warm_up(method: Method) -> float:
    """Let ``method`` compile or load its compiled code once (its optional ``warm_up() -> float``);
    CPU seconds spent, 0 for a method without one. Reported apart from setup and solve times."""
    hook = getattr(method, "warm_up", None)
    return float(hook()) if callable(hook) else 0.0


def solve_without_jit(method: Method, problem: PathProblem, options: MethodOptions) -> tuple[Solution, float]:
    """``method.solve(problem, options)`` with no one-time JIT work inside the answer's times.

    numba compiles a kernel (or loads it from its disk cache) on its first call with each
    argument type, inside whatever solve first needs it; compiling only what a solve needs
    keeps a first solve short, but its setup and solve times would carry that work. So a call
    that compiled or loaded any kernel is repeated, now compiled (the methods are
    deterministic), and the repeat's answer and times are returned.

    Returns
    -------
    solution
        The method's answer, timed without JIT work.
    compile_s
        CPU seconds of the one-time work: the first call's CPU time beyond the repeat's (0 when
        nothing was compiled or loaded).
    """
    compilation.listen()  # a plugin's numba kernels count too, once numba is imported
    versions, compiles = compilation.kernel_versions(), compilation.compile_count()
    start = time.process_time()
    solution = method.solve(problem, options)
    first = time.process_time() - start
    if compilation.kernel_versions() == versions and compilation.compile_count() == compiles:
        return solution, 0.0
    start = time.process_time()
    solution = method.solve(problem, options)
    return solution, max(first - (time.process_time() - start), 0.0)


REGISTRY: dict[str, Callable[[], Method]] = {}


def register(name: str) -> Callable[[Callable[[], Method]], Callable[[], Method]]:
    """Class decorator adding a method factory to the registry under ``name``."""

    def decorate(factory: Callable[[], Method]) -> Callable[[], Method]:
        REGISTRY[name] = factory
        return factory

    return decorate


def method_names() -> list[str]:
    import toppbench.methods  # noqa: F401  (importing the package registers every built-in method)

    return sorted(REGISTRY)


def get_method(name: str) -> Method:
    """The method registered as ``name``.

    Raises
    ------
    KeyError
        With the valid names, if there is none.
    """
    names = method_names()
    if name not in REGISTRY:
        raise KeyError(f"unknown method {name!r}; valid methods: {', '.join(names)}")
    return REGISTRY[name]()
