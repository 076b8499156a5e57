"""Hashes of what a row was computed from, so a changed problem is never taken for the old one.

A result row is found again by (problem, method, grid, repeat); beside that key it records
:func:`case_hash`: the problem's full specification (:func:`problem_hash`: its validated
mapping and the content of a URDF it names), the method's options and grid, and the plugin
that registered the method. A row whose hash differs from its case's is stale: the case is
solved again and the row replaced. A reference row records :func:`problem_hash` likewise.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from pathlib import Path as FilePath
from typing import Any

HASH_DIGITS = 16


def _canonical(value: Any) -> Any:
    """``value`` with mappings sorted and floats written exactly (JSON's own text for floats
    loses nothing, but NaN and inf are not JSON)."""
    if isinstance(value, Mapping):
        return {str(key): _canonical(value[key]) for key in sorted(value, key=str)}
    if isinstance(value, (list, tuple)):
        return [_canonical(item) for item in value]
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    return repr(value)  # a TOML date or time


def _digest(value: Any) -> str:
    text = json.dumps(_canonical(value), sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode()).hexdigest()[:HASH_DIGITS]


def problem_hash(spec: Mapping[str, Any], base_dir: FilePath | str) -> str:
    """A hash of a problem's specification: the mapping (a suite's table or a problem file)
    and, when its robot is a URDF file, that file's bytes (its path is left out, so a results
    folder checked out elsewhere still matches)."""
    parts: dict[str, Any] = {"spec": spec}
    robot = spec.get("robot")
    if isinstance(robot, Mapping) and isinstance(robot.get("urdf"), str):
        urdf = FilePath(base_dir) / robot["urdf"]
        try:
            parts["urdf_sha256"] = hashlib.sha256(urdf.read_bytes()).hexdigest()
        except OSError:
            parts["urdf_sha256"] = None  # validation reports the missing file
    return _digest(parts)


def case_hash(problem: str, method: str, grid: int | None, options: Mapping[str, Any], plugin: str = "") -> str:
    """A hash of one case's inputs: ``problem`` (:func:`problem_hash`), the method's name,
    grid and options, and ``plugin`` (the label of the plugin that registered the method, ''
    for a built-in one)."""
    return _digest({"problem": problem, "method": method, "grid": grid, "options": options, "plugin": plugin})
