"""The Markdown report of a suite's results: ``results/<suite>/README.md``."""

from __future__ import annotations

import json
import math
from pathlib import Path as FilePath
from typing import Sequence

import numpy as np
import pandas as pd

from toppbench.folder import FolderError, locked_folder
from toppbench.reference import ReferenceTable
from toppbench.results import load_rows
from toppbench.runner import results_dir
from toppbench.suite import Suite

TIME_SHIFT = 0.01  # seconds added before the geometric mean, so tiny times do not dominate
PER_PROBLEM_LIMIT = 60  # larger suites (sweeps) list failures only
FAILURE_LIMIT = 200  # beyond this, failures are counted by method and status


def markdown_table(frame: pd.DataFrame) -> str:
    header = "| " + " | ".join(str(c) for c in frame.columns) + " |"
    rule = "| " + " | ".join("---" for _ in frame.columns) + " |"
    body = ["| " + " | ".join(str(v) for v in row) + " |" for row in frame.itertuples(index=False)]
    return "\n".join([header, rule, *body])


def shifted_geometric_mean(values: Sequence[float], shift: float = TIME_SHIFT) -> float:
    values = np.asarray(values, dtype=float)
    return float(np.exp(np.mean(np.log(values + shift))) - shift)


def _label(method: str, grid: str) -> str:
    return f"{method} N={grid}" if grid else method


def _fmt(value: float, digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "–"
    return f"{value:.{digits}g}"


def with_references(rows: pd.DataFrame, references: ReferenceTable) -> pd.DataFrame:
    """Fill reference_duration and gap from the reference table (confirmed references only)."""
    rows = rows.copy()
    rows["reference_duration"] = [references.duration(p) for p in rows["problem"]]
    rows["reference_duration"] = rows["reference_duration"].astype(float)
    rows["gap"] = (rows["duration"].astype(float) - rows["reference_duration"]) / rows["reference_duration"]
    return rows


def wilson_interval(successes: int, total: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """95 % Wilson score interval of a success rate."""
    if total == 0:
        return math.nan, math.nan
    p = successes / total
    centre = (p + z**2 / (2 * total)) / (1 + z**2 / total)
    half = z * math.sqrt(p * (1 - p) / total + z**2 / (4 * total**2)) / (1 + z**2 / total)
    return centre - half, centre + half


def aggregate(rows: pd.DataFrame, timeout: float) -> pd.DataFrame:
    """One row per method × grid: success, correctness, normalized CPU, gaps, violation."""
    out = []
    for (method, grid), group in rows.groupby(["method", "grid"], sort=True):
        verified = group["verified"].astype(bool)
        ok = group["status"] == "ok"
        cpu = np.where(verified, group["solve_s"].astype(float).fillna(timeout), timeout)
        gaps = group.loc[verified, "gap"].astype(float).dropna()
        violations = group.loc[group["max_torque_violation"].notna(), "max_torque_violation"].astype(float)
        low, high = wilson_interval(int(verified.sum()), len(group))
        out.append({
            "method": _label(method, grid),
            "cases": len(group),
            "success (verified)": f"{100 * verified.mean():.0f} %",
            "95 % interval": f"{100 * low:.0f}–{100 * high:.0f} %",
            "correct (ok ⇔ verified)": f"{100 * (ok == verified).mean():.0f} %",
            "_cpu": shifted_geometric_mean(cpu),
            "median gap": _fmt(float(gaps.median()) if len(gaps) else math.nan),
            "worst gap": _fmt(float(gaps.abs().max()) if len(gaps) else math.nan),
            "worst violation (verified)": _fmt(float(group.loc[verified, "max_torque_violation"].max())
                                               if verified.any() else math.nan),
            "worst violation (any)": _fmt(float(violations.max()) if len(violations) else math.nan),
        })
    table = pd.DataFrame(out)
    if not table.empty:
        best = table["_cpu"].min()
        table.insert(4, "solve CPU (shifted geo. mean, best = 1)", [f"{v / best:.1f}" for v in table["_cpu"]])
        table.insert(5, "solve CPU s (s.g.m.)", [f"{v:.3g}" for v in table["_cpu"]])
        table = table.drop(columns="_cpu")
    return table


def per_problem(rows: pd.DataFrame) -> pd.DataFrame:
    """Problem × method: duration when verified (gap in parentheses), else the status."""
    rows = rows[rows["repeat"] == 0]
    labels = sorted({_label(m, g) for m, g in zip(rows["method"], rows["grid"])})
    table = []
    for problem, group in rows.groupby("problem", sort=False):
        entry = {"problem": problem, "reference T* (s)": _fmt(group["reference_duration"].iloc[0], 9)}
        for row in group.itertuples(index=False):
            if row.verified:
                text = f"{row.duration:.6g}"
                if math.isfinite(row.gap):
                    text += f" ({row.gap:+.1e})"
            else:
                text = f"✗ {row.status}"
            entry[_label(row.method, row.grid)] = text
        table.append(entry)
    return pd.DataFrame(table, columns=["problem", "reference T* (s)", *labels]).fillna("")


def write_report(suite: Suite, results: FilePath | str | None = None) -> FilePath:
    """Write ``<results>/<suite>/README.md`` (holding the folder's lock) and return its path.

    Raises
    ------
    FolderError
        There are no results for the suite yet, or the folder is held by a run.
    """
    directory = results_dir(suite, results)
    if not (directory / "results.csv").is_file():
        raise FolderError(f"no results for suite {suite.name} in {directory}: run "
                          f"'toppbench run --suite {suite.name}' first (with the same --results)")
    with locked_folder(directory):
        return _write_report(suite, directory)


def _write_report(suite: Suite, directory: FilePath) -> FilePath:
    rows = load_rows(directory / "results.csv")
    references = ReferenceTable(directory / "reference.csv")
    rows = with_references(rows, references) if not rows.empty else rows
    run = json.loads((directory / "run.json").read_text()) if (directory / "run.json").exists() else {}
    machine = run.get("machine", {})
    lines = [
        f"# toppbench results: suite `{suite.name}`",
        "",
        "Produced by `toppbench run --suite {0}`, `toppbench report --suite {0}` and `toppbench plot --suite {0}`"
        " (all three run by `make bench` for the default suite). Every figure below comes from"
        " `results.csv` and `reference.csv` next to this file.".format(suite.name),
        "",
        f"- Date: {machine.get('date', '?')}; machine: {machine.get('cpu', '?')}, {machine.get('cores', '?')} cores;"
        f" Python {machine.get('python', '?')}; {machine.get('platform', '?')}",
        "- Packages: " + ", ".join(f"{k} {v}" for k, v in sorted(machine.get("packages", {}).items())),
        f"- Suite file: `{FilePath(suite.file).name}`: {len(suite.problems)} problems, methods "
        + ", ".join(_label(m.name, "/".join(str(g) for g in m.grids if g)) for m in suite.methods)
        + f"; {run.get('jobs', '?')} worker processes, one BLAS thread each; timeout {suite.timeout:g} s per case.",
        "",
        "Success is the verifier's verdict: torques recomputed by inverse dynamics on a 1 ms / 4000-sample"
        " grid within 1e-3 of the limits, boundary speeds within 1e-6. \"Correct\" is how often the method's own"
        " `ok` agrees with that verdict. CPU is `time.process_time()` around the solve only; failures are"
        f" charged the timeout; the shifted geometric mean uses a shift of {TIME_SHIFT} s. The gap"
        " (T − T*)/T* is signed: a grid method can undercut the optimum by violating between gridpoints,"
        " and is given only against a CONFIRMED reference (two independent estimates within 1e-5).",
        "",
        "## Methods",
        "",
    ]
    if rows.empty:
        lines.append("No results yet.")
    else:
        lines += [markdown_table(aggregate(rows, suite.timeout)), ""]
        confirmed = sum(1 for p in suite.problems if references.duration(p.name) is not None)
        if len(suite.problems) > PER_PROBLEM_LIMIT:
            lines += ["## Reference optima", "", f"{confirmed} of {len(suite.problems)} problems have a confirmed"
                      " reference (see `reference.csv`).", ""]
        lines += [] if len(suite.problems) > PER_PROBLEM_LIMIT else [
            "## Reference optima",
            "",
            f"{confirmed} of {len(suite.problems)} problems have a confirmed reference (see `reference.csv`:"
            " candidates, source, spread).",
            "",
        ]
        ref_rows = []
        for p in suite.problems:
            row = references.rows.get(p.name, {})
            ref_rows.append({"problem": p.name, "T* (s)": _fmt(float(row.get("reference_duration", math.nan) or math.nan), 9),
                             "confirmed": row.get("confirmed", "–"), "source": row.get("source", "") or "–",
                             "spread": _fmt(float(row.get("spread", math.nan) or math.nan), 2)})
        if len(suite.problems) <= PER_PROBLEM_LIMIT:
            lines += [markdown_table(pd.DataFrame(ref_rows)), ""]
        if len(suite.problems) <= PER_PROBLEM_LIMIT:
            lines += ["## Per problem", "", "Duration in seconds (gap to the reference); ✗ the method's status when"
                      " the verifier did not accept the answer.", "", markdown_table(per_problem(rows)), ""]
        else:
            lines += ["## Per problem", "", f"{len(suite.problems)} problems: listed in `results.csv`; the failures"
                      " are below.", ""]
        failures = rows[~rows["verified"].astype(bool)]
        lines += ["## Failures", ""]
        if failures.empty:
            lines.append("None.")
        elif len(failures) > FAILURE_LIMIT:
            counts = failures.groupby(["method", "grid", "status"]).size().reset_index(name="cases")
            lines += [f"{len(failures)} failures; by method and status:", "", markdown_table(counts), ""]
        else:
            table = failures[["problem", "method", "grid", "status", "message", "verifier_message"]].copy()
            table["message"] = table["message"].str.slice(0, 140)
            lines.append(markdown_table(table))
        lines.append("")
    plots = directory / "plots"
    if plots.exists():
        lines += ["## Figures", ""]
        for png in sorted(plots.glob("*.png")):
            lines += [f"![{png.stem}](plots/{png.name})", ""]
    target = directory / "README.md"
    target.write_text("\n".join(lines))
    return target
