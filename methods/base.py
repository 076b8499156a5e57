"""The method protocol and the registry of methods."""

from __future__ import annotations

import enum
import hashlib
import math
import numbers
import pathlib
import re
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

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


class OptionKind(enum.Enum):
    """What kind of value a method option takes."""

    CHOICE = "choice"
    """One of the option's ``choices`` (a string)."""
    INTEGER = "integer"
    """An integer within the option's bounds."""
    NUMBER = "number"
    """A finite number within the option's bounds."""
    PROFILE = "profile"
    """A phase profile (an object with arrays ``s`` and ``path_velocity``); from Python only."""


class OptionError(ValueError):
    """A method option is unknown or has a bad value; the message is one line naming the
    option and the valid names or values."""


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


@dataclass(frozen=True)
class Option:
    """One option a method declares: its name, kind, default and valid values.

    Parameters
    ----------
    name
        The key in a suite's ``options`` table (or the API's ``options`` mapping).
    kind
        What it takes.
    default
        The value used when it is not given (None: the method's own choice).
    description
        One line for the user.
    choices
        For :attr:`OptionKind.CHOICE`: the valid names.
    minimum, maximum
        For numbers and integers: the closed bounds (None: unbounded on that side).
    above
        For numbers: a lower bound the value must exceed (exclusive), e.g. 0 for a tolerance.
    """

    name: str
    kind: OptionKind
    default: Any
    description: str
    choices: tuple[str, ...] = ()
    minimum: float | None = None
    maximum: float | None = None
    above: float | None = None

    def expected(self) -> str:
        """What the option takes, in words."""
        if self.kind is OptionKind.CHOICE:
            return f"one of {', '.join(repr(c) for c in self.choices)}"
        if self.kind is OptionKind.PROFILE:
            return "a phase profile (with arrays s and path_velocity)"
        low = (f"> {self.above:g}" if self.above is not None
               else (f">= {self.minimum:g}" if self.minimum is not None else ""))
        high = f"<= {self.maximum:g}" if self.maximum is not None else ""
        bounds = " and ".join(part for part in (low, high) if part)
        noun = "an integer" if self.kind is OptionKind.INTEGER else "a finite number"
        return f"{noun} {bounds}".strip()

    def check(self, value: Any) -> None:
        """Raise :class:`OptionError` unless ``value`` is valid for this option (None, the
        default, is valid when the default is None)."""
        if value is None and self.default is None:
            return
        if self.kind is OptionKind.CHOICE:
            good = isinstance(value, str) and value in self.choices
        elif self.kind is OptionKind.PROFILE:
            good = isinstance(getattr(value, "s", None), np.ndarray) and isinstance(
                getattr(value, "path_velocity", None), np.ndarray)
        else:
            integral = isinstance(value, numbers.Integral)
            good = not isinstance(value, (bool, np.bool_)) and isinstance(value, numbers.Real) and (
                integral or self.kind is OptionKind.NUMBER)
            if good:
                number = (float(value) if not integral or abs(int(value)) < 2**1000
                          else (math.inf if value > 0 else -math.inf))
                good = ((self.kind is OptionKind.INTEGER or math.isfinite(number))
                        and (self.minimum is None or number >= self.minimum)
                        and (self.maximum is None or number <= self.maximum)
                        and (self.above is None or number > self.above))
        if not good:
            raise OptionError(f"{self.name}: expected {self.expected()}, got {_shown(value)}")


def option_schema(method: Method) -> tuple[Option, ...] | None:
    """The options ``method`` declares (its ``option_schema``), or None when it declares none
    (a plugin without a schema: its options are passed on unchecked)."""
    schema = getattr(method, "option_schema", None)
    return None if schema is None else tuple(schema)


def checked_options(method: Method, options: Any) -> dict[str, Any]:
    """``options`` for ``method``, validated against its declared schema.

    Returns
    -------
    A new dict of the given options (defaults are not filled in: the method applies them).

    Raises
    ------
    OptionError
        One line: ``options`` is not a mapping of names, a key is not an option of the method
        (naming its valid options), or a value is not valid for its option (naming what is).
    """
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise OptionError(f"options: expected a table of option names and values, got {type(options).__name__} "
                          f"{_shown(options)}")
    for key in options:
        if not isinstance(key, str):
            raise OptionError(f"options: option names must be strings, got {_shown(key)}")
    schema = option_schema(method)
    if schema is None:
        return dict(options)
    declared = {option.name: option for option in schema}
    valid = ", ".join(sorted(declared)) if declared else "none: it takes no options"
    for key in sorted(options):
        if key not in declared:
            raise OptionError(f"{key}: unknown option of {method.name} (valid options: {valid})")
        declared[key].check(options[key])
    return dict(options)


class Method(Protocol):
    """A TOPP method: ``solve(problem, options) -> Solution``.

    ``option_schema`` (optional): the :class:`Option` entries the method reads from
    ``options.extra``; every built-in method declares one, and a suite or API call giving an
    option outside it (or a bad value) is refused before the method runs.
    """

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
    """Every registered method's name, sorted. The built-in methods are registered already:
    importing this module imports its package first, whose ``__init__`` imports each of them."""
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
