"""Names that become resume keys and file names: suite, problem and method names.

A name is a key of ``results.csv`` and part of paths under ``--results``, so it must survive a
round trip through CSV unchanged and must not lead out of the results folder.
"""

from __future__ import annotations

import hashlib
import re
import unicodedata
from typing import Any

from toppbench.problem_file import ProblemError

MAX_NAME_LENGTH = 200
_UNSAFE_FILE_CHARACTERS = re.compile(r"[^A-Za-z0-9._+=-]")
HASH_DIGITS = 10
_HASH_SUFFIX = re.compile(rf"-[0-9a-f]{{{HASH_DIGITS}}}$")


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
    """``name`` as a file-name stem, one stem per name (so two names never share a file).

    A name of the characters ``[A-Za-z0-9._+=-]`` only, not starting with a dot and not ending
    like a hash suffix, is its own stem (``ur5-s0-rigid``, ``pendulum_swing``). Any other name
    has each other character (and a leading dot) replaced by ``_`` and a hash of the name
    appended: ``swing 1`` becomes ``swing_1-<10 hex digits>`` while ``swing_1`` stays ``swing_1``.
    """
    stem = _UNSAFE_FILE_CHARACTERS.sub("_", name)
    stem = "_" + stem[1:] if stem.startswith(".") else stem
    if stem == name and stem and _HASH_SUFFIX.search(name) is None:
        return stem
    return f"{stem}-{hashlib.sha256(name.encode('utf-8', 'surrogatepass')).hexdigest()[:HASH_DIGITS]}"
