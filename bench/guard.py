"""The regression guard: the ``guard`` suite's results against committed per-case limits.

Limits live in ``bench/suites/guard/thresholds.toml`` (package data, next to the guard's
reference optima ``reference.csv``) and are WRITTEN by ``toppbench guard --update``
from a measured run, with the headroom below (relative to the measured value, with a floor);
never by hand. A case fails the guard when its
status or verdict changes, when its |gap| to the reference exceeds its limit, or when its
verified torque violation does.
"""

from __future__ import annotations

import math
import os
import shutil
import sys
from collections.abc import Mapping
from pathlib import Path as FilePath
from typing import Any

import pandas as pd

from toppbench.folder import locked_folder
from toppbench.reference import ReferenceTable
from toppbench.report import markdown_table, with_references
from toppbench.results import load_rows
from toppbench.runner import run_suite
from toppbench.suite import SUITES_DIR, load_suite

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

# Package data, so an installed toppbench carries them; in a checkout they are bench/suites/guard/.
GUARD_DIR = SUITES_DIR / "guard"
THRESHOLDS = GUARD_DIR / "thresholds.toml"
REFERENCES = GUARD_DIR / "reference.csv"
RELATIVE_HEADROOM = 0.5
"""A limit is the measured value times (1 + this), plus :data:`FLOOR`."""
FLOOR = 1e-8
"""The floor of every |gap| and torque-violation limit, near the verifier's own resolution.

The same answer verified on other time grids (``python -m toppbench.experiments.verifier_resolution``)
moves its violation by up to 9 % (switching-robust on ur10-s0-drives: 2.1e-9 of 2.3e-8): the
relative headroom is five times that, the floor five times that 2.1e-9, the largest such change of a
violation below 1e-7. Both are far above round-off (violations of 1e-14 ... 2e-11 for answers exact to
it), so last bits that differ between CPUs cannot cross a limit.
"""


def limit_of(measured: float) -> float:
    """The limit of a measured |gap| or torque violation: relative to it, with the floor."""
    return abs(measured) * (1.0 + RELATIVE_HEADROOM) + FLOOR


def case_name(row: Mapping[str, Any]) -> str:
    grid = str(row["grid"] or "")
    return f"{row['problem']}|{row['method']}|{grid}"


def measure(results_root: FilePath | str, jobs: int = 2) -> pd.DataFrame:
    """Run the guard suite into ``results_root/guard`` with the committed references."""
    suite = load_suite("guard")
    directory = FilePath(results_root) / suite.name
    directory.mkdir(parents=True, exist_ok=True)
    if REFERENCES.exists() and REFERENCES.resolve() != (directory / "reference.csv").resolve():
        # Under the folder's lock and by an atomic rename: a guard run already going on in
        # this folder refuses this one and never reads a half-copied table.
        with locked_folder(directory):
            staged = directory / ".reference.csv.tmp"
            shutil.copy(REFERENCES, staged)
            os.replace(staged, directory / "reference.csv")
    file = run_suite(suite, results_root, jobs=jobs, rerun=True, progress=False, compute_references=False)
    return with_references(load_rows(file), ReferenceTable(directory / "reference.csv"))


def limits_from(rows: pd.DataFrame) -> dict[str, dict[str, Any]]:
    """Per-case limits from measured rows, with the stated headroom."""
    limits = {}
    for _, row in rows.iterrows():
        entry: dict[str, Any] = {"status": str(row["status"]), "verified": bool(row["verified"])}
        if row["verified"] and math.isfinite(row["gap"]):
            entry["max_abs_gap"] = limit_of(row["gap"])
        if row["verified"] and math.isfinite(row["max_torque_violation"]):
            entry["max_violation"] = limit_of(row["max_torque_violation"])
        limits[case_name(row)] = entry
    return limits


def read_limits(file: FilePath = THRESHOLDS) -> dict[str, dict[str, Any]]:
    with open(file, "rb") as handle:
        return dict(tomllib.load(handle)["cases"])


def write_limits(limits: Mapping[str, Mapping[str, Any]], file: FilePath = THRESHOLDS) -> None:
    lines = ["# Written by `toppbench guard --update` from a measured run of the guard suite; do not edit.",
             f"# Headroom: |gap| and violation x {1 + RELATIVE_HEADROOM:g} + {FLOOR:g}.", ""]
    for name in sorted(limits):
        lines.append(f'[cases."{name}"]')
        for key, value in limits[name].items():
            text = ("true" if value else "false") if isinstance(value, bool) else (
                f'"{value}"' if isinstance(value, str) else repr(float(value)))
            lines.append(f"{key} = {text}")
        lines.append("")
    FilePath(file).write_text("\n".join(lines))


def check(rows: pd.DataFrame, limits: Mapping[str, Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Every case outside its limits: case, quantity, measured, limit, reference."""
    failures = []
    seen = set()
    for _, row in rows.iterrows():
        name = case_name(row)
        seen.add(name)
        limit = limits.get(name)
        if limit is None:
            failures.append({"case": name, "quantity": "case", "measured": "present", "limit": "no limit",
                             "reference": ""})
            continue
        reference = row["reference_duration"]
        def fail(quantity, measured, bound, name=name, reference=reference):  # this row's name and reference
            failures.append({"case": name, "quantity": quantity, "measured": measured, "limit": bound,
                             "reference": "" if not math.isfinite(reference) else f"{reference:.9g}"})
        if str(row["status"]) != limit["status"]:
            fail("status", row["status"], limit["status"])
        if bool(row["verified"]) != bool(limit["verified"]):
            fail("verified", bool(row["verified"]), bool(limit["verified"]))
        if "max_abs_gap" in limit and not abs(row["gap"]) <= limit["max_abs_gap"]:
            fail("|gap|", f"{abs(row['gap']):.3g}", f"{limit['max_abs_gap']:.3g}")
        if "max_violation" in limit and not row["max_torque_violation"] <= limit["max_violation"]:
            fail("violation", f"{row['max_torque_violation']:.3g}", f"{limit['max_violation']:.3g}")
    for name in sorted(set(limits) - seen):
        failures.append({"case": name, "quantity": "case", "measured": "missing", "limit": "present", "reference": ""})
    return failures


def failure_table(failures: list[dict[str, Any]]) -> str:
    return markdown_table(pd.DataFrame(failures, columns=["case", "quantity", "measured", "limit", "reference"]))


def changes(old: Mapping[str, Mapping[str, Any]], new: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """What an update changes, one line per changed limit."""
    lines = []
    for name in sorted(set(old) | set(new)):
        a, b = old.get(name, {}), new.get(name, {})
        for key in sorted(set(a) | set(b)):
            if a.get(key) != b.get(key):
                lines.append(f"{name} {key}: {a.get(key, '-')} -> {b.get(key, '-')}")
    return lines
