"""The Markdown report of a suite's results: ``results/<suite>/README.md``.

It leads with the answer (:func:`which_method_when`, computed from the rows), then the method
table (CPU over solved cases beside the timeout-charged ranking), medians over the problems
every compared method solved, the references, the per-problem table and the failures, the
unexpected ones first.
"""

from __future__ import annotations

import enum
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path as FilePath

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
COMPARED_SUCCESS = 0.5
"""A method enters the common-problem medians when it answers at least this fraction of cases."""
ROBUST_SUCCESS = 0.9
""""Fastest verified" is chosen among the methods verified on at least this fraction of cases."""


class Feature(str, enum.Enum):
    """Problem features the summary reports on separately."""

    VISCOUS_FRICTION = "viscous friction"
    VELOCITY_LIMITS = "joint velocity limits"


class FailureKind(str, enum.Enum):
    """Why an answer was not accepted, as a reader needs to sort it."""

    EXPECTED = "expected"
    UNEXPECTED = "unexpected"


def markdown_table(frame: pd.DataFrame) -> str:
    header = "| " + " | ".join(str(c) for c in frame.columns) + " |"
    rule = "| " + " | ".join("---" for _ in frame.columns) + " |"
    body = ["| " + " | ".join(str(v) for v in row) + " |" for row in frame.itertuples(index=False)]
    return "\n".join([header, rule, *body])


def shifted_geometric_mean(values: Sequence[float] | np.ndarray | pd.Series, shift: float = TIME_SHIFT) -> float:
    array = np.asarray(values, dtype=float)
    if array.size == 0:
        return math.nan
    return float(np.exp(np.mean(np.log(array + shift))) - shift)


def method_label(method: str, grid: str) -> str:
    """How a method × grid is named in tables and figures."""
    return f"{method} N={grid}" if grid else method


def _fmt(value: float, digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "–"
    return f"{value:.{digits}g}"


def _median(values: Iterable[float]) -> float:
    array = np.asarray(list(values), dtype=float)
    array = array[np.isfinite(array)]
    return float(np.median(array)) if array.size else math.nan


def _commit_note(git: dict | None) -> str:
    if not git:
        return ""
    return f"; toppbench git {git['commit'][:12]}{' (modified)' if git.get('dirty') else ''}"


def with_references(rows: pd.DataFrame, references: ReferenceTable) -> pd.DataFrame:
    """Fill reference_duration, gap and feasible_gap from the reference table (confirmed only)."""
    rows = rows.copy()
    rows["reference_duration"] = [references.duration(p) for p in rows["problem"]]
    rows["reference_duration"] = rows["reference_duration"].astype(float)
    for duration, gap in (("duration", "gap"), ("feasible_duration", "feasible_gap")):
        rows[gap] = (rows[duration].astype(float) - rows["reference_duration"]) / rows["reference_duration"]
    return rows


def wilson_interval(successes: int, total: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """95 % Wilson score interval of a success rate."""
    if total == 0:
        return math.nan, math.nan
    p = successes / total
    centre = (p + z**2 / (2 * total)) / (1 + z**2 / total)
    half = z * math.sqrt(p * (1 - p) / total + z**2 / (4 * total**2)) / (1 + z**2 / total)
    return centre - half, centre + half


def labelled(rows: pd.DataFrame) -> pd.DataFrame:
    """``rows`` with a ``label`` column (method × grid) and ``feasible`` (has a feasible duration)."""
    rows = rows.copy()
    rows["label"] = [method_label(m, g) for m, g in zip(rows["method"], rows["grid"])]
    rows["verified"] = rows["verified"].astype(bool)
    rows["feasible"] = np.isfinite(rows["feasible_duration"].astype(float))
    return rows


def method_statistics(rows: pd.DataFrame, timeout: float) -> pd.DataFrame:
    """One row per method × grid, numbers only (the tables and the summary format them).

    Columns: label, cases, verified, success, cpu_solved_median, cpu_solved_sgm (over verified
    cases), cpu_charged_sgm (failures charged ``timeout``), median_abs_gap (verified, against
    confirmed references), feasible, median_feasible_gap, correct, worst_violation_verified,
    worst_violation_any.
    """
    rows = labelled(rows)
    out = []
    for label, group in rows.groupby("label", sort=True):
        verified = group["verified"]
        solved_cpu = group.loc[verified, "solve_s"].astype(float).dropna()
        charged = np.where(verified, group["solve_s"].astype(float).fillna(timeout), timeout)
        gaps = group.loc[verified, "gap"].astype(float).dropna()
        violations = group["max_torque_violation"].astype(float).dropna()
        out.append({
            "label": label,
            "cases": len(group),
            "verified": int(verified.sum()),
            "success": float(verified.mean()),
            "cpu_solved_median": float(solved_cpu.median()) if len(solved_cpu) else math.nan,
            "cpu_solved_sgm": shifted_geometric_mean(solved_cpu),
            "cpu_charged_sgm": shifted_geometric_mean(charged),
            "median_abs_gap": float(gaps.abs().median()) if len(gaps) else math.nan,
            "feasible": int(group["feasible"].sum()),
            "median_feasible_gap": _median(group["feasible_gap"].astype(float)),
            "correct": float(((group["status"] == "ok") == verified).mean()),
            "worst_violation_verified": float(group.loc[verified, "max_torque_violation"].max())
            if verified.any() else math.nan,
            "worst_violation_any": float(violations.max()) if len(violations) else math.nan,
        })
    return pd.DataFrame(out)


def aggregate(rows: pd.DataFrame, timeout: float) -> pd.DataFrame:
    """The method table: success, correctness, CPU over solved cases and timeout-charged, gaps."""
    stats = method_statistics(rows, timeout)
    if stats.empty:
        return stats
    best = stats["cpu_charged_sgm"].min()
    table = []
    for row in stats.itertuples(index=False):
        low, high = wilson_interval(row.verified, row.cases)
        table.append({
            "method": row.label,
            "cases": row.cases,
            "success (verified)": f"{100 * row.success:.0f} %",
            "95 % interval": f"{100 * low:.0f}–{100 * high:.0f} %",
            "solve CPU s, solved: median": _fmt(row.cpu_solved_median),
            "solved: s.g.m.": _fmt(row.cpu_solved_sgm),
            "timeout-charged s.g.m. (best = 1)": f"{row.cpu_charged_sgm / best:.1f}",
            "correct (ok ⇔ verified)": f"{100 * row.correct:.0f} %",
            "median abs. gap": _fmt(row.median_abs_gap),
            "feasible answers": f"{row.feasible}/{row.cases}",
            "median feasible gap": _fmt(row.median_feasible_gap),
            "worst violation (verified)": _fmt(row.worst_violation_verified),
            "worst violation (any)": _fmt(row.worst_violation_any),
        })
    return pd.DataFrame(table)


def common_problems(rows: pd.DataFrame, labels: Sequence[str], column: str = "verified") -> list[str]:
    """Problems (sorted) on which every method in ``labels`` has ``column`` true (repeat 0)."""
    rows = labelled(rows)
    rows = rows[(rows["repeat"] == 0) & rows["label"].isin(labels)]
    table = rows.pivot_table(index="problem", columns="label", values=column, aggfunc="max")
    table = table.reindex(columns=list(labels)).fillna(False).astype(bool)
    return sorted(table.index[table.all(axis=1)])


def compared_methods(rows: pd.DataFrame, column: str = "verified", share: float = COMPARED_SUCCESS) -> list[str]:
    """The method labels with ``column`` true on at least ``share`` of their repeat-0 cases."""
    rows = labelled(rows)
    rows = rows[rows["repeat"] == 0]
    rates = rows.groupby("label")[column].mean()
    return sorted(rates.index[rates >= share])


def common_medians(rows: pd.DataFrame) -> tuple[pd.DataFrame, list[str], list[str], list[str], list[str]]:
    """Medians over the problems every compared method solved.

    Returns the table (one row per compared method: median solve CPU and median abs. gap over
    the problems all compared methods verified; median feasible gap and slow-down over the
    problems all methods with feasible answers answered), the problems of each set and the
    methods compared in each.
    """
    rows = labelled(rows)
    solved_by = compared_methods(rows, "verified")
    solved = common_problems(rows, solved_by, "verified")
    feasible_by = compared_methods(rows, "feasible")
    feasible = common_problems(rows, feasible_by, "feasible")
    first = rows[rows["repeat"] == 0]
    table = []
    for label in sorted(set(solved_by) | set(feasible_by)):
        own = first[first["label"] == label]
        on_solved = own[own["problem"].isin(solved)] if label in solved_by else own.iloc[0:0]
        on_feasible = own[own["problem"].isin(feasible)] if label in feasible_by else own.iloc[0:0]
        table.append({
            "method": label,
            f"median solve CPU s ({len(solved)} solved by all)": _fmt(_median(on_solved["solve_s"].astype(float))),
            "median abs. gap (same problems)": _fmt(_median(on_solved["gap"].astype(float).abs())),
            f"median feasible gap ({len(feasible)} with feasible answers from all)":
                _fmt(_median(on_feasible["feasible_gap"].astype(float))),
            "median slow-down needed": _fmt(_median(on_feasible["feasible_slowdown"].astype(float)), 6),
        })
    return pd.DataFrame(table), solved, solved_by, feasible, feasible_by


def problem_features(suite: Suite) -> dict[str, frozenset[Feature]]:
    """Which :class:`Feature` each problem of ``suite`` has, from its robot table."""
    out = {}
    for problem in suite.problems:
        robot = problem.spec.get("robot", {}) or {}
        features = set()
        viscous = robot.get("viscous_friction")
        if viscous is not None and np.any(np.asarray(viscous, dtype=float) != 0.0):
            features.add(Feature.VISCOUS_FRICTION)
        if robot.get("velocity_limit") is not None:
            features.add(Feature.VELOCITY_LIMITS)
        out[problem.name] = frozenset(features)
    return out


def which_method_when(rows: pd.DataFrame, timeout: float, features: Mapping[str, frozenset[Feature]]) -> list[str]:
    """The summary bullets, each computed from the rows."""
    stats = method_statistics(rows, timeout)
    if stats.empty:
        return ["No results yet."]
    lines = []
    robust = stats[stats["success"] >= ROBUST_SUCCESS]
    pool = robust if not robust.empty else stats[stats["success"] == stats["success"].max()]
    pool = pool[np.isfinite(pool["cpu_solved_median"])]
    if not pool.empty:
        fastest = pool.sort_values(["cpu_solved_median", "label"]).iloc[0]
        lines.append(f"**Fastest verified**: `{fastest.label}`, median {_fmt(fastest.cpu_solved_median)} s solve CPU"
                     f" over its {fastest.verified} verified cases ({100 * fastest.success:.0f} % verified;"
                     f" chosen among"
                     f" methods verified on ≥ {100 * ROBUST_SUCCESS:.0f} % of cases"
                     + (")." if not robust.empty else ": none is, so among the most successful)."))
    accurate = stats[np.isfinite(stats["median_abs_gap"]) & (stats["success"] >= COMPARED_SUCCESS)]
    if not accurate.empty:
        best = accurate.sort_values(["median_abs_gap", "label"]).iloc[0]
        lines.append(f"**Most accurate**: `{best.label}`, median |gap| {_fmt(best.median_abs_gap)} to the confirmed"
                     f" references over its verified answers (among methods verified on"
                     f" ≥ {100 * COMPARED_SUCCESS:.0f} %"
                     " of cases).")
    most = stats.sort_values(["success", "cpu_solved_median", "label"], ascending=[False, True, True]).iloc[0]
    lines.append(f"**Most robust**: `{most.label}`, verified on {most.verified} of {most.cases} cases"
                 f" ({100 * most.success:.0f} %).")
    lines += _runnable_lines(rows)
    rows = labelled(rows)
    rows = rows[rows["repeat"] == 0]
    for feature in Feature:
        names = sorted(name for name, have in features.items() if feature in have)
        subset = rows[rows["problem"].isin(names)]
        if subset.empty:
            continue
        rates = subset.groupby("label").agg(verified=("verified", "sum"), cases=("verified", "size"),
                                            unsupported=("status", lambda s: int((s == "unsupported").sum())))
        rates = rates.assign(rate=rates["verified"] / rates["cases"]).sort_values(["rate"], ascending=False,
                                                                                  kind="stable")
        top = [f"`{label}` {int(r.verified)}/{int(r.cases)}" for label, r in rates.head(3).iterrows()]
        refused = sorted(label for label, r in rates.iterrows() if r.unsupported == r.cases)
        text = (f"**With {feature.value}** ({len(names)} problem{'' if len(names) == 1 else 's'}): verified by "
                + ", ".join(top))
        lines.append(text + (f"; unsupported by {', '.join(f'`{x}`' for x in refused)}." if refused else "."))
    return [f"- {line}" for line in lines]


def _runnable_lines(rows: pd.DataFrame) -> list[str]:
    """The shortest runnable motion and the cheapest runnable one, over the problems on which
    every method with feasible answers (on ≥ COMPARED_SUCCESS of its cases) has one."""
    rows = labelled(rows)
    methods = compared_methods(rows, "feasible")
    problems = common_problems(rows, methods, "feasible")
    if not problems:
        return []
    first = rows[(rows["repeat"] == 0) & rows["problem"].isin(problems)]
    table = pd.DataFrame([{"label": label,
                           "gap": _median(first.loc[first["label"] == label, "feasible_gap"].astype(float)),
                           "cpu": _median(first.loc[first["label"] == label, "solve_s"].astype(float))}
                          for label in methods])
    lines = []
    ranked = table[np.isfinite(table["gap"])].sort_values(["gap", "label"])
    if not ranked.empty:
        best = ranked.iloc[0]
        lines.append(f"**Shortest runnable motion**: `{best.label}`, median feasible gap {_fmt(best.gap)} (answers"
                     f" slowed until the verifier accepts them; over the {len(problems)} problems where all of"
                     f" {len(methods)} methods have one).")
    cheap = table[np.isfinite(table["cpu"])].sort_values(["cpu", "label"])
    if not cheap.empty:
        row = cheap.iloc[0]
        lines.append(f"**Cheapest runnable motion**: `{row.label}`, median {_fmt(row.cpu)} s solve CPU; slowed until"
                     f" accepted it is {_fmt(row.gap)} (median feasible gap) longer than the optimum, same problems.")
    return lines


_VIOLATION_WORDS = ("torque violation", "velocity violation", "acceleration violation")


def failure_kind(status: str, grid: str, verifier_message: str) -> tuple[FailureKind, str]:
    """Expected: the method declined (``unsupported``), or a grid method's ok answer violates
    the limits only (between its gridpoints). Everything else is unexpected."""
    if status == "unsupported":
        return FailureKind.EXPECTED, "unsupported by the method"
    reasons = [r.strip() for r in str(verifier_message or "").split(";") if r.strip()]
    if grid and status == "ok" and reasons and all(r.startswith(_VIOLATION_WORDS) for r in reasons):
        return FailureKind.EXPECTED, "violation between gridpoints"
    return FailureKind.UNEXPECTED, status


def failure_sections(rows: pd.DataFrame, limit: int = FAILURE_LIMIT) -> list[str]:
    """The failures, unexpected first (listed in full up to ``limit``), then the expected ones counted."""
    failures = rows[~rows["verified"].astype(bool)].copy()
    if failures.empty:
        return ["None."]
    kinds = [failure_kind(s, g, v)
             for s, g, v in zip(failures["status"], failures["grid"], failures["verifier_message"])]
    failures["kind"] = [k.value for k, _ in kinds]
    failures["why"] = [why for _, why in kinds]
    unexpected = failures[failures["kind"] == FailureKind.UNEXPECTED.value]
    expected = failures[failures["kind"] == FailureKind.EXPECTED.value]
    lines = [f"### Unexpected ({len(unexpected)})", ""]
    if unexpected.empty:
        lines += ["None.", ""]
    elif len(unexpected) > limit:
        counts = unexpected.groupby(["method", "grid", "status"]).size().reset_index(name="cases")
        lines += [f"{len(unexpected)} cases; by method and status:", "", markdown_table(counts), ""]
    else:
        table = unexpected[["problem", "method", "grid", "status", "message", "verifier_message",
                            "feasible_message"]].copy()
        table["message"] = table["message"].str.slice(0, 140)
        table["feasible_message"] = table["feasible_message"].str.slice(0, 100)
        lines += [markdown_table(table), ""]
    lines += [f"### Expected ({len(expected)})", "",
              "A method declining a problem it does not model (`unsupported`), or a grid method's `ok` answer that"
              " violates the limits between its gridpoints (see its feasible duration).", ""]
    if expected.empty:
        lines += ["None.", ""]
    else:
        counts = expected.groupby(["method", "grid", "why"]).agg(
            cases=("problem", "size"), worst_violation=("max_torque_violation", "max")).reset_index()
        counts["worst_violation"] = [_fmt(float(v)) for v in counts["worst_violation"]]
        lines += [markdown_table(counts.rename(columns={"worst_violation": "worst torque violation"})), ""]
    return lines


def per_problem(rows: pd.DataFrame) -> pd.DataFrame:
    """Problem × method: duration when verified (gap in parentheses), else the status and the
    feasible duration (feasible gap) when a slow-down makes the answer acceptable."""
    rows = rows[rows["repeat"] == 0]
    labels = sorted({method_label(m, g) for m, g in zip(rows["method"], rows["grid"])})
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
                if math.isfinite(row.feasible_duration):
                    text += f"; feasible {row.feasible_duration:.6g}"
                    if math.isfinite(row.feasible_gap):
                        text += f" ({row.feasible_gap:+.1e})"
                elif math.isfinite(row.duration):  # it has a profile
                    # No message: a row written before feasible durations were measured.
                    text += "; no slow-down is accepted" if row.feasible_message else "; feasible duration not measured"
            entry[method_label(row.method, row.grid)] = text
        table.append(entry)
    return pd.DataFrame(table, columns=["problem", "reference T* (s)", *labels]).fillna("")


def _common_section(rows: pd.DataFrame) -> list[str]:
    table, solved, solved_by, feasible, feasible_by = common_medians(rows)
    problems = rows["problem"].nunique()
    return [
        "## Over the problems every compared method solved",
        "",
        f"Each median below is over the same problems for every method: the {len(solved)} of {problems} problems"
        f" verified by all of {', '.join(f'`{x}`' for x in solved_by) or 'none'} (the methods verified on ≥"
        f" {100 * COMPARED_SUCCESS:.0f} % of the problems), and for feasible gaps the {len(feasible)} problems"
        f" where all of {', '.join(f'`{x}`' for x in feasible_by) or 'none'} have a feasible duration.",
        "",
        markdown_table(table) if not table.empty else "No method qualifies.",
        "",
    ]


def delivered_section(rows: pd.DataFrame) -> list[str]:
    """What each library hands its user (``delivered_*`` columns), beside the verdict on its profile.

    One row per method and grid that delivers a trajectory: of the cases where the profile was
    verified, how many delivered trajectories the verifier also accepts, and the worst delivered
    torque, velocity and acceleration violations over all delivered cases.
    """
    delivered = rows[(rows["repeat"] == 0) & (rows["delivered_verified"].fillna("") != "")]
    lines = ["## What each library hands its user", "",
             "The trajectory q(t) the method's own library builds from its answer (toppra's `compute_trajectory()`"
             " spline, Drake's s(t) with the path, C++ toppra's `ConstAccel`), judged by the same verifier on its"
             " own time span; the method's row is judged on its profile.", ""]
    if delivered.empty:
        return lines + ["No method in these rows delivers one.", ""]
    table = []
    for (method, grid), group in delivered.groupby(["method", "grid"], sort=True):
        kept = group["delivered_verified"] == "True"
        profile_ok = group["verified"].astype(bool)
        table.append({"method": method_label(method, grid), "cases": len(group),
                      "profile verified": int(profile_ok.sum()),
                      "delivered verified": int(kept.sum()),
                      "delivered verified where the profile is": int((kept & profile_ok).sum()),
                      **{f"worst delivered {name} violation":
                         _fmt(float(group[f"delivered_max_{name}_violation"].max()))
                         for name in ("torque", "velocity", "acceleration")}})
    return lines + [markdown_table(pd.DataFrame(table)), ""]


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
        "## Which method when",
        "",
        *(which_method_when(rows, suite.timeout, problem_features(suite)) if not rows.empty else ["No results yet."]),
        "",
        f"Produced by `toppbench run --suite {suite.name}`, `toppbench report --suite {suite.name}`"
        f" and `toppbench plot --suite {suite.name}`"
        " (all three run by `make bench` for the default suite). Every figure below comes from"
        " `results.csv`, `reference.csv` and the stored profiles in `profiles/` next to this file;"
        " `plot` solves nothing.",
        "",
        f"- Date: {machine.get('date', '?')}; machine: {machine.get('cpu', '?')}, {machine.get('cores', '?')} cores;"
        f" Python {machine.get('python', '?')}; {machine.get('platform', '?')}",
        "- Packages: " + ", ".join(f"{k} {v}" for k, v in sorted(machine.get("packages", {}).items()))
        + _commit_note(run.get("toppbench", {}).get("git")),
        f"- Suite file: `{FilePath(suite.file).name}`: {len(suite.problems)} problems, methods "
        + ", ".join(method_label(m.name, "/".join(str(g) for g in m.grids if g)) for m in suite.methods)
        + f"; {run.get('jobs', '?')} worker processes, one BLAS thread each; timeout {suite.timeout:g} s per case.",
        "",
        "Success is the verifier's verdict: torques (and joint velocities and accelerations where limited)"
        " recomputed by inverse dynamics on a 1 ms / 4000-sample grid plus every knot of the profile, within"
        " 1e-3 of the limits, boundary speeds within 1e-6, every quantity finite. \"Correct\" is how often"
        " the method's own"
        " `ok` agrees with that verdict. CPU is `time.process_time()` around the solve only, given over the solved"
        " (verified) cases and, for the ranking, with failures charged the timeout; the shifted geometric mean"
        f" uses a shift of {TIME_SHIFT} s. The gap (T − T*)/T* is signed: a grid method can undercut the optimum"
        " by violating between gridpoints, and is given only against a CONFIRMED reference (two independent"
        " estimates within 1e-5). The feasible duration is the duration of the smallest uniform slow-down"
        " (ṡ/λ, s̈/λ², found by bisection on λ ≤ 1000, each trial judged by the verifier) that the verifier"
        " accepts; the feasible gap compares it with the reference, so rejected and exact answers share one axis.",
        "",
        "## Methods",
        "",
    ]
    if rows.empty:
        lines.append("No results yet.")
    else:
        lines += [markdown_table(aggregate(rows, suite.timeout)), ""]
        lines += _common_section(rows)
        confirmed = sum(1 for p in suite.problems if references.duration(p.name) is not None)
        lines += ["## Reference optima", "", f"{confirmed} of {len(suite.problems)} problems have a confirmed"
                  " reference (see `reference.csv`: candidates, source, spread)."
                  + ("" if references.rows else f" None computed yet: `toppbench reference --suite {suite.file}"
                     f" --results {FilePath(directory).parent}`."), ""]
        if len(suite.problems) <= PER_PROBLEM_LIMIT:
            ref_rows = []
            for p in suite.problems:
                row = references.rows.get(p.name, {})
                ref_rows.append({"problem": p.name,
                                 "T* (s)": _fmt(float(row.get("reference_duration", math.nan) or math.nan), 9),
                                 "confirmed": row.get("confirmed", "–"), "source": row.get("source", "") or "–",
                                 "spread": _fmt(float(row.get("spread", math.nan) or math.nan), 2)})
            lines += [markdown_table(pd.DataFrame(ref_rows)), ""]
            lines += ["## Per problem", "", "Duration in seconds (gap to the reference); ✗ the method's status when"
                      " the verifier did not accept the answer, with its feasible duration (feasible gap) when a"
                      " slow-down makes it acceptable.", "", markdown_table(per_problem(rows)), ""]
        else:
            lines += ["## Per problem", "", f"{len(suite.problems)} problems: listed in `results.csv`; the failures"
                      " are below.", ""]
        lines += delivered_section(rows)
        lines += ["## Failures", "", *failure_sections(rows)]
    plots = directory / "plots"
    if plots.exists():
        lines += ["## Figures", ""]
        for png in sorted(plots.glob("*.png")):
            lines += [f"![{png.stem}](plots/{png.name})", ""]
    target = directory / "README.md"
    target.write_text("\n".join(lines))
    return target
