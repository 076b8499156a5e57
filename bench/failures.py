"""A method that raises costs its own answer: the ``error`` solution that replaces it."""

from __future__ import annotations

import sys
import traceback
from pathlib import Path as FilePath

from toppbench.methods.solution import Solution, Status

# In a checkout this is the repository (methods/x.py), installed it is site-packages (toppbench/...).
_CODE_ROOT = FilePath(__file__).resolve().parents[1]


def source_location(file: str) -> str:
    """``file`` relative to the code root or the ``sys.path`` entry holding it, never absolute.

    Result rows are committed, and an absolute path would name the machine that wrote them.
    """
    path = FilePath(file)
    roots = [_CODE_ROOT, *(FilePath(entry) for entry in sys.path if entry and FilePath(entry).is_absolute())]
    best = None
    for root in roots:
        try:
            relative = path.relative_to(root)
        except ValueError:
            continue
        if best is None or len(relative.parts) < len(best.parts):
            best = relative
    return (best if best is not None else FilePath(path.name)).as_posix()


def crash_solution(error: BaseException) -> Solution:
    """``error`` status, with the exception and where it was raised (``Type: message (file:line)``)."""
    last = traceback.extract_tb(error.__traceback__)[-1]
    return Solution(Status.ERROR, f"{type(error).__name__}: {error} ({source_location(last.filename)}:{last.lineno})")
