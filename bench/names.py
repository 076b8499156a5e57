"""Names that become resume keys and file names: suite, problem and method names.

A name is a key of ``results.csv`` and part of paths under ``--results``, so it must survive a
round trip through CSV unchanged and must not lead out of the results folder.
"""

from __future__ import annotations

import re
import unicodedata
from typing import Any

from toppbench.problem_file import ProblemError

MAX_NAME_LENGTH = 200
_UNSAFE_FILE_CHARACTERS = re.compile(r"[^A-Za-z0-9._+=-]")


def check_name(value: Any, field: str) -> str:
    """``value`` if it is a usable name, else a :class:`ProblemError` naming ``field``.

    Usable: a non-empty string of at most ``MAX_NAME_LENGTH`` characters, without control
    characters (a newline would split its CSV row), path separators, or the names ``.`` and
    ``..`` (either would put files outside the results folder).
    """
    if not isinstance(value, str) or not value:
        raise ProblemError(f"{field}: expected a non-empty string, got {value!r}")
    if len(value) > MAX_NAME_LENGTH:
        raise ProblemError(f"{field}: expected at most {MAX_NAME_LENGTH} characters, got {len(value)}")
    for character in value:
        if unicodedata.category(character).startswith("C"):
            raise ProblemError(f"{field}: {value!r} contains the control character {character!r}")
        if character in "/\\":
            raise ProblemError(f"{field}: {value!r} contains the path separator {character!r}")
    if value in (".", ".."):
        raise ProblemError(f"{field}: {value!r} is not a usable name")
    return value


def file_stem(name: str) -> str:
    """``name`` as a file-name stem: every character outside ``[A-Za-z0-9._+=-]`` becomes ``_``
    (and a leading dot too, so the file is neither hidden nor ``..``)."""
    stem = _UNSAFE_FILE_CHARACTERS.sub("_", name)
    return "_" + stem[1:] if stem.startswith(".") else stem or "_"
