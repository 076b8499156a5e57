"""Reference optima: the best independently confirmed minimum time of each problem.

Candidates, each computed independently:

* ``closed_form``: the rest-to-rest point mass on a straight path, T = 2 sqrt(L m_eff / F);
* ``switching`` and ``switching_robust``: the integrated optima of the switching methods, when
  the verifier accepts them;
* ``toppra_extrapolated``: toppra (toppra-viscous with viscous friction) at N = 2000, 4000,
  8000, 16000, extrapolated to N → ∞ by Richardson's rule for T(N) = T* + a N + c/N + d/N²
  (:func:`extrapolate`, :data:`toppbench.reference_rules.GRID_RULES`: the measured orders);
* ``casadi_extrapolated``: the casadi transcription (hermite, second order, Ipopt to 1e-12;
  with viscous friction knots graded towards a rest end with power 1) at N = 1000, 2000, 4000,
  extrapolated by the rule for T* + c/N² + d/N³;
* ``casadi_moderate``: the same transcription at moderate N (``casadi-highs``, an LP, without
  viscous friction; ``casadi`` with it), extrapolated likewise (for T* + c/N + d/N² on a path
  with a stop inside it, where the transcription is first order; on a grid graded towards the
  ends with joint velocity limits, :mod:`toppbench.graded_path`): the cheap second family of
  the named set ``fast`` (:data:`toppbench.reference_rules.CANDIDATE_SETS`).

A candidate that raises is left out (its exception in the row's note); the others still count.

A reference is accepted only when candidates from at least two different method families
agree within ``AGREEMENT`` (1e-5 relative); its value is then the closed form, or else the
mean over the agreeing families, and ``spread`` records how far they lie apart. It is
confirmed to ``PRECISION`` (1e-6) when two families agree that closely (then only families
that close make the value); the note says when not. Otherwise the problem has no reference
(and no gap), and the row says why. A suite may compute only some candidates (its
``[references]`` table, e.g. to give a sweep two-family references without the costly casadi
extrapolation).
"""

from __future__ import annotations

import csv
import functools
import io
import math
import os
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import Any

import numpy as np
import pandas as pd

from toppbench.methods.solution import Status
from toppbench.reference_rules import CANDIDATES, FAMILIES, FULL, GRID_RULES, ORDER, TIE_BREAKER, GridRule

AGREEMENT = 1e-5
"""Two families this close (relative) confirm a reference."""
PRECISION = 1e-6
"""Two families this close confirm it to the accuracy the switching methods are judged by."""
COLUMNS = ("problem", "reference_duration", "confirmed", "source", "spread", "closed_form", "switching",
           "switching_robust", "toppra_extrapolated", "casadi_extrapolated", "note", "problem_hash",
           "casadi_moderate", "cpu_seconds")
"""The columns of ``reference.csv``; ``problem_hash`` (:func:`toppbench.spec_hash.problem_hash`)
is empty in a table written before it was recorded, and such a row is taken as it is; columns
appended since (``casadi_moderate``, ``cpu_seconds``: the worker's CPU time for the row's
candidates) are empty in older tables."""
NUMBER_COLUMNS = ("reference_duration", "spread", "closed_form", "switching", "switching_robust",
                  "toppra_extrapolated", "casadi_extrapolated", "casadi_moderate", "cpu_seconds")




def extrapolate(grids: Sequence[int], durations: Sequence[float], orders: Sequence[int] = (1, 2)) -> float:
    """T* from T(N) at N, 2N, 4N, ... by Richardson's rule for T(N) = T* + Σ_k c_k N^(-p_k).

    Parameters
    ----------
    grids
        Shape (K+1,): N, 2N, 4N, ...
    durations
        Shape (K+1,): T at those grids.
    orders
        Shape (K,): the exponents p_k of the error terms removed, one per doubling, in the order
        they are eliminated (a negative exponent is a term that GROWS with N, e.g. p = -1 for
        toppra's round-off, see :data:`TOPPRA`).

    Raises
    ------
    ValueError
        The grids are not successive doublings, or there is not one more grid than orders.
    """
    if len(grids) != len(durations) or len(grids) != len(orders) + 1:
        raise ValueError(f"extrapolation needs {len(orders) + 1} grids and durations for orders {tuple(orders)}")
    if any(b != 2 * a for a, b in zip(grids, grids[1:])):
        raise ValueError("extrapolation needs grids N, 2N, 4N, ...")
    values = [float(d) for d in durations]
    for order in orders:  # each pass removes c N^-p from every neighbouring pair
        factor = 2.0 ** order
        values = [(factor * fine - coarse) / (factor - 1.0) for coarse, fine in zip(values, values[1:])]
    return values[0]


def closed_form(problem) -> float | None:
    """T* for a rigid point mass moved rest to rest along a straight path, else None."""
    robot = problem.robot
    if robot.dof != 1 or robot.has_viscous_friction or robot.has_coulomb_friction:
        return None
    if problem.start_path_speed != 0.0 or problem.end_path_speed != 0.0:
        return None
    waypoints = getattr(problem.path, "waypoints", None)
    if waypoints is None or len(waypoints) != 2:
        return None
    q = np.asarray(waypoints[0], dtype=float)
    if (np.any(robot.gravity(q) != 0.0)
            or robot.model.joints[1].shortname() not in ("JointModelPX", "JointModelPY", "JointModelPZ")):
        return None
    length = float(abs(waypoints[1][0] - waypoints[0][0]))
    mass = float(robot.rnea(q, np.zeros(1), np.ones(1))[0])  # includes the armature
    return 2.0 * math.sqrt(length * mass / float(robot.torque_limit[0]))


def _duration(problem, method: str, grid: int | None, verified: bool,
              options: Mapping[str, Any] | None = None) -> float | None:
    """The duration of a method's answer: only if the verifier accepts it (``verified``), or
    for the inputs of an extrapolation, whenever the method itself reports ok (a coarse grid's
    answer may violate between gridpoints and still converge)."""
    from toppbench.methods.base import MethodOptions, get_method
    from toppbench.verify import verify

    solution = get_method(method).solve(problem, MethodOptions(grid=grid, extra=dict(options or {})))
    verdict = verify(problem, solution)
    if verified:
        return verdict.duration if verdict.success else None
    return verdict.duration if solution.status is Status.OK and solution.profile is not None else None


def inner_stops(problem) -> np.ndarray:
    """The s of the stops strictly inside the path (``path.stops``), shape (m,)."""
    stops = np.asarray(getattr(problem.path, "stops", ()), dtype=float)
    return stops[(stops > 0.0) & (stops < 1.0)]


def _grid_candidate(problem, rule: GridRule) -> float | None:
    """A grid rule's extrapolated T* (None when a grid gives no answer).

    The grids are those of ``rule`` in u of :class:`toppbench.graded_path.GradedPath` where the
    rule grades them towards the ends, or where a stop inside the path is not a gridpoint of
    every grid (the reparametrisation puts it on one), else in s.
    """
    from toppbench.graded_path import graded_problem

    rule = rule.for_friction(problem.robot.has_viscous_friction)
    grading = rule.grading_for(problem.robot.velocity_limit is not None)
    stops = inner_stops(problem)
    coarsest = min(rule.grids)
    off_grid = bool(np.any(np.abs(stops * coarsest - np.round(stops * coarsest)) > 1e-9))
    solved = graded_problem(problem, grading, tuple(stops.tolist()), coarsest) if grading or off_grid else problem
    durations = []
    for grid in rule.grids:
        duration = _duration(solved, rule.method, grid, verified=False, options=rule.options)
        if duration is None:
            return None  # one grid without an answer: no extrapolation (and no need for finer grids)
        durations.append(duration)
    return extrapolate(rule.grids, durations, rule.orders_for(stops.size > 0))


def candidates(problem, names: Sequence[str] = FULL,
               failures: dict[str, str] | None = None) -> dict[str, float | None]:
    """The independent estimates of T* for ``problem`` named in ``names`` (the others: None).

    A candidate whose computation raises is None, and ``failures`` (if given) gets its
    exception as one line: a crash costs that candidate only, not the problem's reference.
    """
    out: dict[str, float | None] = dict.fromkeys(CANDIDATES)
    computations: dict[str, Callable[[], float | None]] = {
        "closed_form": lambda: closed_form(problem),
        "switching": lambda: _duration(problem, "switching", None, verified=True),
        "switching_robust": lambda: _duration(problem, "switching-robust", None, verified=True),
        **{name: functools.partial(_grid_candidate, problem, rule) for name, rule in GRID_RULES.items()},
    }
    for name in CANDIDATES:
        if name not in names:
            continue
        try:
            out[name] = computations[name]()
        except Exception as error:  # noqa: BLE001 - any failure of one candidate is that candidate's
            if failures is not None:
                failures[name] = f"{type(error).__name__}: {error}".splitlines()[0][:200]
    return out


def _agreeing(present: Mapping[str, float], tolerance: float) -> dict[str, float] | None:
    """The first group (anchors in ``ORDER``) of two or more families within ``tolerance`` of
    its anchor, one representative per family (the first in ``ORDER``), else None."""
    for anchor in ORDER:
        if anchor not in present:
            continue
        agreeing: dict[str, float] = {}
        for name in ORDER:
            if name in present and FAMILIES[name] not in agreeing \
                    and abs(present[name] - present[anchor]) <= tolerance * present[anchor]:
                agreeing[FAMILIES[name]] = present[name]
        if len(agreeing) >= 2:
            return agreeing
    return None


def _upper_bound_note(present: Mapping[str, float]) -> str:
    """Where the grid extrapolations lie against the verified switching-robust duration (an upper
    bound on T*: its answer is feasible), for the note of an unconfirmed reference; "" without it.

    Below it, a family says the switching answer may be that far above T*; above it, the
    extrapolation is in error (T* cannot exceed a feasible duration). Neither confirms anything.
    """
    feasible = present.get("switching_robust")
    if feasible is None:
        return ""
    parts = []
    for name in GRID_RULES:
        if name in present:
            offset = (present[name] - feasible) / feasible
            verdict = ("switching-robust may lie above T*" if offset < 0
                       else "the extrapolation is off (T* <= feasible T)")
            parts.append(f"{name} {offset:+.1e} from the verified feasible T: {verdict}")
    return "; " + "; ".join(parts) if parts else ""


def decide(problem_name: str, values: Mapping[str, float | None]) -> dict[str, Any]:
    """The reference row from the candidates.

    Confirmed only if candidates of at least two different families (closed form, switching
    methods, toppra, casadi) agree within ``AGREEMENT``. The tightest agreement decides the
    group: families within ``PRECISION`` of each other if there are two, else within
    ``AGREEMENT`` (so a loose third family does not move a value two others pin down). The
    value is the closed form where the group has it, else the group's mean (one candidate per
    family, the first in ``ORDER``), so that no evaluated method is its own reference;
    ``spread`` is the group's (max − min) / value, and the note says when it exceeds
    ``PRECISION``.

    When no two families agree the row is unconfirmed (its value the first candidate in
    ``ORDER``, kept for the record) whatever the direction of the disagreement; the note says
    where each extrapolation lies against the verified switching-robust duration, an upper
    bound on T* (:func:`_upper_bound_note`). Families that agree without the switching family
    at a value more than ``AGREEMENT`` above that verified duration are off by more than the
    tolerance (T* cannot exceed a feasible duration): unconfirmed too.
    """
    present = {k: float(v) for k, v in values.items() if k in FAMILIES and v is not None and math.isfinite(float(v))}
    row = {"problem": problem_name, **{k: values.get(k) for k in ORDER}}
    agreeing = _agreeing(present, PRECISION) or _agreeing(present, AGREEMENT)
    if agreeing is None:
        spread = ((max(present.values()) - min(present.values())) / min(present.values()) if len(present) > 1
                  else math.nan)
        # Kept for the record (and marked): the first candidate in ORDER.
        fallback = next((present[k] for k in ORDER if k in present), math.nan)
        note = f"unconfirmed: no two method families agree within {AGREEMENT:g} ({len(present)} candidates)"
        return {**row, "reference_duration": fallback, "confirmed": False, "source": "", "spread": spread,
                "note": note + _upper_bound_note(present)}
    group = list(agreeing.values())
    value = agreeing.get("closed_form", float(np.mean(group)))
    feasible = present.get("switching_robust", present.get("switching"))
    if feasible is not None and FAMILIES["switching"] not in agreeing and value > feasible * (1.0 + AGREEMENT):
        # T* <= a verified (feasible) duration: families agreeing further above it are both off.
        note = (f"unconfirmed: {'+'.join(agreeing)} agree at {value:.9g}, {(value - feasible) / feasible:+.1e} "
                f"above the verified feasible T (T* <= feasible T)")
        return {**row, "reference_duration": feasible, "confirmed": False, "source": "",
                "spread": (max(present.values()) - min(present.values())) / min(present.values()),
                "note": note + _upper_bound_note(present)}
    spread = (max(group) - min(group)) / value
    note = "" if spread <= PRECISION else f"confirmed to {AGREEMENT:g} only: no two families within {PRECISION:g}"
    return {**row, "reference_duration": value, "confirmed": True, "source": "+".join(agreeing), "spread": spread,
            "note": note}


def reference_tasks(problems: Iterable, names: Sequence[str] = FULL) -> list[dict]:
    """One task per problem; ``names``: the candidates to compute (a suite's ``[references]``)."""
    return [{"kind": "reference", "problem": p.name, "spec": dict(p.spec), "base_dir": p.base_dir,
             "problem_hash": p.spec_hash, "candidates": list(names)} for p in problems]


def reference_row(task: Mapping[str, Any]) -> dict[str, Any]:
    """Computed in a worker: the reference row of one problem."""
    from toppbench.case import problem_of

    problem = problem_of(task)
    start = time.process_time()  # the candidates' solves and verifications, not the problem's setup
    failures: dict[str, str] = {}
    names = list(task.get("candidates", FULL))
    values = candidates(problem, names, failures)
    row = decide(task["problem"], values)
    answered = any(v is not None for v in values.values())  # none: most likely infeasible, nothing to decide
    if not row["confirmed"] and answered and TIE_BREAKER not in names:  # a third family decides (TIE_BREAKER)
        values = {**values, **{k: v for k, v in candidates(problem, [TIE_BREAKER], failures).items() if v is not None}}
        row = decide(task["problem"], values)
    if failures:
        failed = "; ".join(f"{name} failed: {message}" for name, message in failures.items())
        row["note"] = f"{row['note']}; {failed}" if row["note"] else failed
    return {**row, "problem_hash": task.get("problem_hash", ""), "cpu_seconds": time.process_time() - start}


def read_rows(file: FilePath) -> dict[str, dict]:
    """The complete rows of a ``reference.csv`` by problem, without changing the file (a torn
    last line, still being written, is skipped)."""
    file = FilePath(file)
    if not file.exists() or file.stat().st_size == 0:
        return {}
    text = file.read_text()
    if not text.endswith("\n"):
        text = text[:text.rfind("\n") + 1]
    # Names and labels as text: a problem "01" must stay "01" to be found again.
    frame = pd.read_csv(io.StringIO(text), keep_default_na=False, na_values={"reference_duration": [""]},
                        dtype={"problem": str, "confirmed": str, "source": str, "note": str, "problem_hash": str})
    if "problem_hash" not in frame.columns:  # written before the hash was recorded
        frame["problem_hash"] = ""
    return {row["problem"]: dict(row) for _, row in frame.iterrows()}


class ReferenceTable:
    """``reference.csv``: one row per problem, appended and flushed as computed; a row computed
    again replaces the old one in place (the file rewritten at once, never emptied first).

    A table written before ``problem_hash`` was a column is read as it is, and gains the column
    (empty) at its first write.

    Raises
    ------
    FolderError
        The file is not a reference table of the current schema (it is left as it is).
    """

    def __init__(self, file: FilePath) -> None:
        from toppbench.results import check_numbers, check_table, repair

        self.file = FilePath(file)
        self.rows: dict[str, dict] = {}
        check_table(self.file, COLUMNS, older=True)
        repair(self.file)
        check_numbers(self.file, NUMBER_COLUMNS)
        self.rows = read_rows(self.file)

    def _upgrade(self) -> None:
        """Before a write: a table of an older schema gains the columns appended since (empty)."""
        if self.file.exists() and self.file.stat().st_size and self._header() != list(COLUMNS):
            self._rewrite(self._lines()[1:])

    def has(self, problem: str, problem_hash: str | None = None) -> bool:
        """Whether ``problem`` has a row; with ``problem_hash``, one computed for that
        specification (a row without a hash, from an older table, counts)."""
        row = self.rows.get(problem)
        if row is None:
            return False
        stored = str(row.get("problem_hash") or "")
        return problem_hash is None or not stored or stored == problem_hash

    def duration(self, problem: str, problem_hash: str | None = None) -> float | None:
        """The confirmed reference of ``problem`` (of that specification, with ``problem_hash``), else None."""
        row = self.rows.get(problem)
        if row is None or str(row.get("confirmed")) != "True" or not self.has(problem, problem_hash):
            return None
        value = _number(row["reference_duration"])
        return value if math.isfinite(value) else None

    def _header(self) -> list[str]:
        with self.file.open(newline="") as handle:
            return next(csv.reader(handle), [])

    def _lines(self) -> list[list[str]]:
        """The file's rows as text, each padded to the current columns."""
        with self.file.open(newline="") as handle:
            lines = [line for line in csv.reader(handle) if line]
        return [lines[0]] + [line + [""] * (len(COLUMNS) - len(line)) for line in lines[1:]]

    def _rewrite(self, lines: list[list[str]]) -> None:
        """Replace the file by the header and ``lines`` at once (synced temporary file, renamed)."""
        buffer = io.StringIO()
        csv.writer(buffer).writerows([list(COLUMNS)] + lines)
        partial = self.file.with_name(self.file.name + ".partial")
        with partial.open("w", newline="") as handle:
            handle.write(buffer.getvalue())
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(partial, self.file)

    def drop(self, problems: frozenset[str]) -> None:
        """Remove the rows of ``problems``, rewriting the file atomically: the other rows, in
        their order, stay as they are."""
        if not self.file.exists() or not any(name in self.rows for name in problems):
            return
        self._upgrade()
        self._rewrite([line for line in self._lines()[1:] if line[0] not in problems])
        self.rows = {name: row for name, row in self.rows.items() if name not in problems}

    @staticmethod
    def _cells(row: Mapping[str, Any]) -> list[str]:
        return [ReferenceTable._cell(row.get(c)) for c in COLUMNS]

    @staticmethod
    def _cell(value: Any) -> str:
        if value is None or (isinstance(value, float) and not math.isfinite(value)):
            return ""
        return repr(value) if isinstance(value, float) else str(value)

    def put(self, row: Mapping[str, Any]) -> None:
        """Store ``row``: in place of the problem's old row if it has one, else appended."""
        if str(row["problem"]) not in self.rows:
            self.append(row)
            return
        self._upgrade()
        self._rewrite([self._cells(row) if line[0] == str(row["problem"]) else line for line in self._lines()[1:]])
        self.rows[str(row["problem"])] = dict(row)

    def append(self, row: Mapping[str, Any]) -> None:
        self.file.parent.mkdir(parents=True, exist_ok=True)
        self._upgrade()
        new = not self.file.exists() or self.file.stat().st_size == 0
        buffer = io.StringIO()
        writer = csv.writer(buffer)
        if new:
            writer.writerow(COLUMNS)
        writer.writerow(self._cells(row))
        with self.file.open("a", newline="") as handle:
            handle.write(buffer.getvalue())
            handle.flush()
            os.fsync(handle.fileno())
        self.rows[str(row["problem"])] = dict(row)


class PendingRerun:
    """What an interrupted ``reference --rerun`` has still to recompute: ``reference.rerun.json``
    next to the table, written at once before the first row and after each, removed at the end.

    Started again with the same selection, the rerun goes on with the problems left (the rows
    it replaced already stay); with another selection it starts over for that one.
    """

    def __init__(self, table_file: FilePath) -> None:
        self.file = FilePath(table_file).with_name("reference.rerun.json")

    def _read(self) -> dict[str, list[str]]:
        import json

        try:
            data = json.loads(self.file.read_text())
        except (OSError, ValueError):
            return {}
        if not isinstance(data, dict) or not all(isinstance(data.get(k), list) for k in ("requested", "left")):
            return {}
        return {"requested": [str(n) for n in data["requested"]], "left": [str(n) for n in data["left"]]}

    def _write(self, requested: Sequence[str], left: Sequence[str]) -> None:
        import json

        partial = self.file.with_name(self.file.name + ".partial")
        partial.write_text(json.dumps({"requested": list(requested), "left": list(left)}) + "\n")
        os.replace(partial, self.file)

    def start(self, requested: Sequence[str]) -> list[str]:
        """The problems of ``requested`` still to recompute (all of them unless an interrupted
        rerun of the same selection left fewer), recorded before any is computed."""
        old = self._read()
        left = [name for name in requested if name in old["left"]] if old.get("requested") == list(requested) \
            else list(requested)
        self._write(requested, left)
        return left

    def done(self, problem: str) -> None:
        """``problem``'s row is stored; the rerun ends (the file goes) when none is left."""
        old = self._read()
        left = [name for name in old.get("left", []) if name != problem]
        if left:
            self._write(old.get("requested", []), left)
        else:
            self.file.unlink(missing_ok=True)


def _number(value: Any) -> float:
    """A table cell as a float (NaN for an empty cell)."""
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


@dataclass(frozen=True)
class GapCheck:
    """One referenced problem against one method's answer.

    ``gap`` is (T − T*)/T* of the method's verified answer against a confirmed reference (NaN
    otherwise); ``independent_gap`` is the largest |T − T_f|/T* over the reference's families
    other than the switching methods', whose candidates did not come from the method's family
    (NaN if the source has none). When the source includes the switching family, the
    reference holds the switching method's own earlier value, and |gap| ≤ spread then says
    only that its answer has not moved further than the families' disagreement; the
    independent gap is the comparison with the other family.
    """

    problem: str
    confirmed: bool
    spread: float
    source: str
    verified: bool
    gap: float
    independent_gap: float

    @property
    def precise(self) -> bool:
        """Confirmed to :data:`PRECISION`."""
        return self.confirmed and self.spread <= PRECISION

    @property
    def within(self) -> bool:
        """|gap| ≤ spread against a confirmed reference: a pass (never against an unconfirmed one)."""
        return self.confirmed and self.verified and math.isfinite(self.gap) and abs(self.gap) <= self.spread


@dataclass(frozen=True)
class GapSummary:
    """:func:`gap_checks` of one suite, counted; maxima over the counted rows (NaN if none)."""

    referenced: int
    """Problems with a reference row."""
    confirmed: int
    """... whose reference is confirmed (two families within AGREEMENT)."""
    precise: int
    """... confirmed to PRECISION."""
    with_switching: int
    """Confirmed references whose source includes the switching family."""
    verified: int
    """Confirmed references where the method's answer is verified."""
    within: int
    """... with |gap| ≤ spread."""
    max_gap: float
    """Largest |gap| over the verified answers against confirmed references."""
    max_spread: float
    """Largest spread of the confirmed references."""
    max_independent_gap: float
    """Largest independent gap over the verified answers."""


def gap_checks(results: pd.DataFrame, references: Mapping[str, Mapping[str, Any]], method: str) -> list[GapCheck]:
    """Every referenced problem (in the table's order) against ``method``'s result row.

    Parameters
    ----------
    results
        Result rows (``results.csv``): columns problem, method, repeat, verified, duration.
    references
        Reference rows by problem (:func:`read_rows`).
    method
        The method judged; its first repeat counts. A problem without its row is not verified.
    """
    from toppbench.feasible import relative_gap

    rows = results[(results["method"] == method) & (results["repeat"].astype(int) == 0)]
    answers = {str(row["problem"]): row for _, row in rows.iterrows()}
    checks = []
    for problem, reference in references.items():
        confirmed = str(reference.get("confirmed")) == "True"
        value = _number(reference.get("reference_duration"))
        source = str(reference.get("source") or "")
        answer = answers.get(problem)
        verified = answer is not None and str(answer["verified"]) == "True"
        duration = _number(answer["duration"]) if verified and answer is not None else math.nan
        gap = relative_gap(duration, value) if confirmed else math.nan
        others = []
        for family in source.split("+") if confirmed else ():
            if family and family != FAMILIES["switching"]:
                # The family's value: its first candidate in ORDER that the row has (a "fast" set's
                # casadi family is casadi_moderate alone).
                values = [_number(reference.get(n)) for n in ORDER if FAMILIES[n] == family]
                finite = [v for v in values if math.isfinite(v)]
                others.append(abs(duration - finite[0]) / value if finite else math.nan)
        independent = max(others) if others and all(math.isfinite(o) for o in others) else math.nan
        checks.append(GapCheck(problem, confirmed, _number(reference.get("spread")), source, verified, gap,
                               independent))
    return checks


def summarize(checks: Sequence[GapCheck]) -> GapSummary:
    """The counts and maxima of :func:`gap_checks`."""
    confirmed = [c for c in checks if c.confirmed]
    verified = [c for c in confirmed if c.verified and math.isfinite(c.gap)]

    def largest(values: Iterable[float]) -> float:
        values = [v for v in values if math.isfinite(v)]
        return max(values) if values else math.nan

    return GapSummary(len(checks), len(confirmed), sum(c.precise for c in confirmed),
                      sum(FAMILIES["switching"] in c.source.split("+") for c in confirmed), len(verified),
                      sum(c.within for c in verified), largest(abs(c.gap) for c in verified),
                      largest(c.spread for c in confirmed), largest(c.independent_gap for c in verified))
