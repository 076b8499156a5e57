"""Which method when, over several suites: per family of problems and per robot.

A user choosing a method reads, for their kind of problem (:class:`Family`) and their robot,
each method's success (verified / cases, with its 95 % Wilson interval), its gaps to the
confirmed references (median and worst), its solve CPU as a ratio to ``toppra N=1000`` (its
viscous variant where toppra declines) on the same problems of the same run, and how often its
own ``ok`` agrees with the verifier.

``toppbench report --suite A.toml --suite B.toml --which-method OUT.md`` writes the summary
(:func:`write_summary`); :func:`method_table` is the table of one group of rows.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import Any

import numpy as np
import pandas as pd

from toppbench.folder import FolderError
from toppbench.reference import PRECISION, ReferenceTable
from toppbench.report import ROBUST_SUCCESS, labelled, markdown_table, method_label, wilson_interval, with_references
from toppbench.results import load_rows
from toppbench.runner import results_dir
from toppbench.suite import Suite

BASELINE = method_label("toppra", "1000")
"""The CPU ratios' denominator: toppra on 1000 intervals, the common practitioner's choice."""
FALLBACK = method_label("toppra-viscous", "1000")
"""The denominator on a problem :data:`BASELINE` declines (``unsupported``: viscous friction)."""


class Family(str, enum.Enum):
    """The kind of problem a row belongs to (one per problem, :func:`problem_family`)."""

    RIGID = "rigid"
    DRIVES = "drives"
    VELOCITY_LIMITED = "velocity-limited"
    STOPS = "stops"


def _nonzero(value: Any) -> bool:
    return value is not None and bool(np.any(np.asarray(value, dtype=float) != 0.0))


def has_stop(waypoints: Sequence[Sequence[float]]) -> bool:
    """Whether a listed waypoint is repeated right after itself (the path stops there)."""
    array = np.asarray(waypoints, dtype=float)
    return array.ndim == 2 and array.shape[0] > 1 and bool(np.any(np.all(array[1:] == array[:-1], axis=1)))


def problem_family(spec: Mapping[str, Any]) -> Family:
    """The family of a problem from its specification (robot and path tables).

    The first that applies of: a stop (a listed waypoint repeated), drives (armature or
    viscous friction), velocity or acceleration limits; else rigid.
    """
    robot = spec.get("robot", {}) or {}
    path = spec.get("path", {}) or {}
    if "waypoints" in path and has_stop(path["waypoints"]):
        return Family.STOPS
    if _nonzero(robot.get("viscous_friction")) or _nonzero(robot.get("armature")):
        return Family.DRIVES
    if robot.get("velocity_limit") is not None or robot.get("acceleration_limit") is not None:
        return Family.VELOCITY_LIMITED
    return Family.RIGID


def family_rows(suite: Suite, rows: pd.DataFrame) -> pd.DataFrame:
    """``rows`` (of ``suite``) with a ``family`` column (:class:`Family` values)."""
    families = {problem.name: problem_family(problem.spec).value for problem in suite.problems}
    return rows.assign(family=[families.get(name, "") for name in rows["problem"]])


def suite_rows(suite: Suite, results: FilePath | str | None = None) -> pd.DataFrame:
    """The rows of ``suite``'s results folder with references, labels and families.

    Raises
    ------
    FolderError
        The folder has no results.csv.
    """
    directory = results_dir(suite, results)
    if not (directory / "results.csv").is_file():
        raise FolderError(f"no results for suite {suite.name} in {directory}: run "
                          f"'toppbench run --suite {suite.file}' first (with the same --results)")
    rows = load_rows(directory / "results.csv")
    rows = with_references(rows, ReferenceTable(directory / "reference.csv"))
    return family_rows(suite, labelled(rows)).assign(suite=suite.name)


@dataclass(frozen=True)
class MethodFigures:
    """One method × grid over one group of rows (repeat 0).

    ``proven`` counts its cases on problems that some method of the group verified (a verified
    answer proves the problem feasible; on the others every method fails alike, e.g. a robot too
    weak for the path). ``gap_*`` are over its verified answers that have a confirmed reference
    (``referenced`` of them); ``worst_gap`` is the signed gap of largest magnitude. ``cpu_ratio``
    is the median over the problems both it and the problem's baseline verified
    (``ratio_problems``) of its solve CPU over the baseline's (:func:`baseline_cpu`). ``agree``
    counts cases where ``status == ok`` ⇔ verified; ``wrong_ok`` the ``ok`` answers the verifier
    rejects.
    """

    label: str
    cases: int
    verified: int
    proven: int
    referenced: int
    gap_median: float
    worst_gap: float
    cpu_median: float
    cpu_ratio: float
    ratio_problems: int
    agree: int
    wrong_ok: int

    @property
    def success(self) -> float:
        return self.verified / self.cases if self.cases else math.nan

    @property
    def interval(self) -> tuple[float, float]:
        return wilson_interval(self.verified, self.cases)

    @property
    def proven_success(self) -> float:
        """Verified share of the cases on problems some method verified."""
        return self.verified / self.proven if self.proven else math.nan


def baseline_cpu(rows: pd.DataFrame) -> pd.Series:
    """The baseline's solve CPU per (suite, problem), where it verified its answer.

    The baseline of a problem is :data:`BASELINE`, or :data:`FALLBACK` where the former answers
    ``unsupported`` (toppra models no viscous friction; its viscous variant is the same library).
    """
    rows = rows[rows["repeat"] == 0].set_index(["suite", "problem"])
    first, second = rows[rows["label"] == BASELINE], rows[rows["label"] == FALLBACK]
    declined = first.index[first["status"] == "unsupported"]
    chosen = pd.concat([first[first["status"] != "unsupported"], second[second.index.isin(declined)]])
    return chosen.loc[chosen["verified"], "solve_s"].astype(float)


def method_figures(rows: pd.DataFrame) -> list[MethodFigures]:
    """:class:`MethodFigures` of every method × grid in ``rows`` (labelled), sorted by label."""
    rows = rows[rows["repeat"] == 0]
    solved = rows[rows["verified"]].set_index(["suite", "problem"]).index.unique()
    baseline = baseline_cpu(rows)
    out = []
    for label, group in rows.groupby("label", sort=True):
        verified = group[group["verified"]]
        gaps = verified["gap"].astype(float)
        gaps = gaps[np.isfinite(gaps)]
        own = verified.set_index(["suite", "problem"])["solve_s"].astype(float)
        both = own.index.intersection(baseline.index)
        ratios = (own.loc[both] / baseline.loc[both]).to_numpy()
        ratios = ratios[np.isfinite(ratios)]
        ok = group["status"] == "ok"
        out.append(MethodFigures(
            label=str(label), cases=len(group), verified=len(verified),
            proven=int(group.set_index(["suite", "problem"]).index.isin(solved).sum()), referenced=len(gaps),
            gap_median=float(np.median(gaps)) if len(gaps) else math.nan,
            worst_gap=float(gaps.iloc[int(np.argmax(gaps.abs().to_numpy()))]) if len(gaps) else math.nan,
            cpu_median=float(verified["solve_s"].astype(float).median()) if len(verified) else math.nan,
            cpu_ratio=float(np.median(ratios)) if ratios.size else math.nan, ratio_problems=int(ratios.size),
            agree=int((ok == group["verified"]).sum()), wrong_ok=int((ok & ~group["verified"]).sum())))
    return out


def _number(value: float, digits: int = 2) -> str:
    return f"{value:.{digits}g}" if math.isfinite(value) else "–"


def _gap(value: float) -> str:
    return f"{value:+.1e}" if math.isfinite(value) else "–"


def method_table(rows: pd.DataFrame) -> pd.DataFrame:
    """The formatted table of :func:`method_figures`, one line per method × grid."""
    table = []
    for f in method_figures(rows):
        low, high = f.interval
        table.append({
            "method": f.label,
            "verified": f"{f.verified}/{f.cases}",
            "95 % interval": f"{100 * low:.0f}–{100 * high:.0f} %",
            "of proven feasible": f"{f.verified}/{f.proven}",
            "median gap": _gap(f.gap_median),
            "worst gap": _gap(f.worst_gap),
            "referenced": f"{f.referenced}",
            "CPU / baseline (median)": _number(f.cpu_ratio),
            "ratio over": f"{f.ratio_problems}",
            "median solve CPU s": _number(f.cpu_median),
            "ok ⇔ verified": f"{f.agree}/{f.cases}",
            "wrong ok": f"{f.wrong_ok}",
        })
    return pd.DataFrame(table)


def recommendation(figures: Sequence[MethodFigures], robust: float = ROBUST_SUCCESS) -> list[str]:
    """The answer of one group, in words computed from its figures.

    Most reliable: the most verified cases (ties: the lower CPU ratio, then the label).
    Cheapest reliable: the lowest CPU ratio among methods verified on at least ``robust`` of the
    cases on proven-feasible problems (:attr:`MethodFigures.proven`). Closest to the optimum: the
    smallest median |gap| among those.
    """
    if not figures:
        return ["no rows"]

    def ratio(f: MethodFigures) -> float:
        return f.cpu_ratio if math.isfinite(f.cpu_ratio) else math.inf

    lines = []
    best = sorted(figures, key=lambda f: (-f.verified, ratio(f), f.label))[0]
    lines.append(f"most reliable `{best.label}` ({best.verified}/{best.cases})")
    pool = [f for f in figures if f.proven and f.proven_success >= robust]
    priced = [f for f in pool if math.isfinite(f.cpu_ratio)]
    if priced:
        cheap = sorted(priced, key=lambda f: (f.cpu_ratio, f.label))[0]
        lines.append(f"cheapest verified on ≥ {100 * robust:.0f} % of the proven feasible: `{cheap.label}` "
                     f"(CPU {_number(cheap.cpu_ratio)} × the baseline, {cheap.verified}/{cheap.proven})")
    else:
        lines.append(f"no method with a CPU ratio is verified on ≥ {100 * robust:.0f} %")
    close = [f for f in pool if math.isfinite(f.gap_median)]
    if close:
        nearest = sorted(close, key=lambda f: (abs(f.gap_median), f.label))[0]
        lines.append(f"closest to T* among those: `{nearest.label}` (median gap {_gap(nearest.gap_median)})")
    return lines


@dataclass(frozen=True)
class Group:
    """A titled subset of the rows."""

    title: str
    rows: pd.DataFrame


def groups(rows: pd.DataFrame) -> tuple[list[Group], list[Group]]:
    """(per family in :class:`Family` order, per robot sorted by name), each non-empty."""
    by_family = [Group(family.value, rows[rows["family"] == family.value]) for family in Family]
    by_robot = [Group(str(robot), part) for robot, part in rows.groupby("robot", sort=True)]
    return [g for g in by_family if not g.rows.empty], [g for g in by_robot if not g.rows.empty]


def verified_matrix(rows: pd.DataFrame, by: str) -> pd.DataFrame:
    """``by`` (a column: ``robot``, ``family``) × method: verified/cases, ``–`` where it has no case.

    Rows of ``by`` are sorted, except families, which keep the :class:`Family` order.
    """
    rows = rows[rows["repeat"] == 0]
    labels = sorted(rows["label"].unique())
    order = sorted(rows[by].unique())
    if by == "family":
        order = [family.value for family in Family if family.value in set(order)]
    table = []
    for key in order:
        counts = rows[rows[by] == key].groupby("label")["verified"].agg(["sum", "size"])
        table.append({by: key, **{label: f"{int(counts.loc[label, 'sum'])}/{int(counts.loc[label, 'size'])}"
                                  if label in counts.index else "–" for label in labels}})
    return pd.DataFrame(table, columns=[by, *labels])


def _cell(row: Mapping[str, Any], column: str) -> float:
    try:
        return float(row.get(column) or math.nan)
    except (TypeError, ValueError):
        return math.nan


def reference_costs(suite: Suite, results: FilePath | str | None = None) -> dict[str, Any]:
    """The references of ``suite``'s folder: how many, how many confirmed (to :data:`PRECISION`
    when their spread is within it), and the CPU per path of their candidates (``cpu_seconds``:
    median, worst, sum, over the rows that recorded it)."""
    rows = ReferenceTable(results_dir(suite, results) / "reference.csv").rows
    names = [problem.name for problem in suite.problems]
    mine = [rows[name] for name in names if name in rows]
    confirmed = [row for row in mine if str(row.get("confirmed")) == "True"]
    cpu = np.array([_cell(row, "cpu_seconds") for row in mine])
    cpu = cpu[np.isfinite(cpu)]
    return {"suite": suite.name, "problems": len(names), "referenced": len(mine), "confirmed": len(confirmed),
            "precise": sum(1 for row in confirmed if _cell(row, "spread") <= PRECISION),
            "cpu_median": float(np.median(cpu)) if cpu.size else math.nan,
            "cpu_worst": float(cpu.max()) if cpu.size else math.nan, "cpu_sum": float(cpu.sum())}


def reference_table(costs: Sequence[Mapping[str, Any]]) -> pd.DataFrame:
    """The formatted table of :func:`reference_costs` rows."""
    return pd.DataFrame([{"suite": f"`{c['suite']}`", "referenced": f"{c['referenced']}/{c['problems']}",
                          "confirmed": f"{c['confirmed']}", f"to {PRECISION:g}": f"{c['precise']}",
                          "CPU-s per path (median)": _number(c["cpu_median"]), "worst": _number(c["cpu_worst"]),
                          "sum CPU-s": _number(c["cpu_sum"], 4)} for c in costs])


def summary_lines(rows: pd.DataFrame, command: str, suites: Sequence[Suite],
                  costs: Sequence[Mapping[str, Any]] = ()) -> list[str]:
    """The Markdown summary of ``rows`` (from :func:`suite_rows` of ``suites``), made by ``command``."""
    by_family, by_robot = groups(rows)
    lines = ["# Which method when", "",
             f"Produced by `{command}` from the suites' `results.csv` and `reference.csv`:", "",
             *[f"- `{FilePath(s.file).name}` ({len(s.problems)} problems)" for s in suites], "",
             "Verified = status `ok` and accepted by the verifier (95 % Wilson interval). Gap = (T − T*)/T*"
             " over the verified answers with a confirmed reference (`referenced` of them; worst = largest"
             f" |gap|, signed). CPU ratio = median over the problems both verified of solve CPU / the baseline's,"
             f" `{BASELINE}`"
             f" (`{FALLBACK}` where `toppra` is unsupported: viscous friction), in the same run (`ratio over`"
             " problems). `ok ⇔ verified`: the method's own status agrees with the"
             " verifier; `wrong ok`: an `ok` the verifier rejects. `of proven feasible`: verified over the"
             " method's cases on problems some method verified (the others may be infeasible: every method fails"
             " there alike).", ""]
    lines += ["## The answer", "", "| group | problems | answer |", "| --- | --- | --- |"]
    for group in [*by_family, *by_robot]:
        kind = "family" if group in by_family else "robot"
        problems = group.rows["problem"].nunique()
        lines.append(f"| {kind} {group.title} | {problems} | "
                     + "; ".join(recommendation(method_figures(group.rows))) + " |")
    lines.append("")
    for heading, part in (("Per family", by_family), ("Per robot", by_robot)):
        lines += [f"## {heading}", ""]
        for group in part:
            lines += [f"### {group.title} ({group.rows['problem'].nunique()} problems)", "",
                      markdown_table(method_table(group.rows)), ""]
    if costs:
        lines += ["## References", "", "From each folder's `reference.csv` (`cpu_seconds`: the worker's process CPU"
                  " for the row's candidates; a row without it is not in the CPU figures).", "",
                  markdown_table(reference_table(costs)), ""]
    lines += ["## Verified per family and method", "", markdown_table(verified_matrix(rows, "family")), "",
              "## Verified per robot and method (all families)", "", markdown_table(verified_matrix(rows, "robot")), ""]
    return lines


def write_summary(suites: Sequence[Suite], results: FilePath | str | None, out: FilePath | str,
                  command: str) -> FilePath:
    """Write the summary of ``suites`` (results folders under ``results``) to ``out``."""
    rows = pd.concat([suite_rows(suite, results) for suite in suites], ignore_index=True)
    target = FilePath(out)
    target.parent.mkdir(parents=True, exist_ok=True)
    costs = [reference_costs(suite, results) for suite in suites]
    target.write_text("\n".join(summary_lines(rows, command, suites, costs)))
    return target
