"""The method protocol and the registry of methods."""

from __future__ import annotations

import hashlib
import numbers
import pathlib
import re
import sys
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Protocol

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


REGISTRY: dict[str, Callable[[], Method]] = {}

METHOD_NAME = re.compile(r"[a-z0-9][a-z0-9.+-]{0,63}")
"""A method name: it is a key of every result row and part of file names, so lower case (file
systems that ignore case), no ``_`` (it separates the parts of a profile's file name), no path
separator, no space or control character, at most 64 characters."""


class RegistrationError(ValueError):
    """A method cannot be registered under this name (invalid, or taken by another method)."""


def check_method_name(name: object) -> str:
    """``name`` if it matches :data:`METHOD_NAME`, else a one-line :class:`RegistrationError`."""
    if not isinstance(name, str) or METHOD_NAME.fullmatch(name) is None:
        raise RegistrationError(f"method name {name!r} is not valid: expected 1 to 64 characters of a-z, 0-9, "
                                "'.', '+', '-', starting with a letter or digit")
    return name


def _origin(factory: Callable[[], Method]) -> tuple[str, str]:
    """The class's name and its module's source (a hash of the file's bytes, else the module's
    name): the same source imported under two module names is the same method."""
    module_name = getattr(factory, "__module__", "")
    file = getattr(sys.modules.get(module_name), "__file__", None)
    try:
        source = hashlib.sha256(pathlib.Path(file).read_bytes()).hexdigest() if file else module_name
    except OSError:
        source = module_name
    return (getattr(factory, "__qualname__", repr(factory)), source)


def register(name: str) -> Callable[[Callable[[], Method]], Callable[[], Method]]:
    """Class decorator adding a method factory to the registry under ``name``.

    Raises
    ------
    RegistrationError
        ``name`` does not match :data:`METHOD_NAME`, or another method has it (a plugin can
        add methods, never replace one: rows and references under a built-in name must come
        from the built-in method). The same class registered again (its module imported
        again, or the same source file imported under another module name) is accepted.
    """
    check_method_name(name)

    def decorate(factory: Callable[[], Method]) -> Callable[[], Method]:
        old = REGISTRY.get(name)
        if old is not None and _origin(old) != _origin(factory):
            raise RegistrationError(f"method name {name!r} is already registered by {old.__module__}; "
                                    "a plugin cannot replace a method: give yours another name")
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
