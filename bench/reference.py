"""Reference optima: the best independently confirmed minimum time of each problem.

Candidates, each computed independently:

* ``closed_form``: the rest-to-rest point mass on a straight path, T = 2 sqrt(L m_eff / F);
* ``switching`` and ``switching_robust``: the integrated optima of the switching methods, when
  the verifier accepts them;
* ``toppra_extrapolated``: toppra (toppra-viscous with viscous friction) at N = 4000, 8000,
  16000, extrapolated to N → ∞ by Richardson's rule for T(N) = T* + c/N + d/N² (:func:`extrapolate`);
* ``casadi_extrapolated``: the casadi transcription at N = 1000, 2000, 4000, extrapolated alike.

A reference is accepted only when candidates from at least two different method families
agree within ``AGREEMENT`` (1e-5 relative); its value is then the closed form, or else the
mean over the agreeing families, and ``spread`` records how far they lie apart. Otherwise the
problem has no reference (and no gap), and the row says why.
"""

from __future__ import annotations

import csv
import io
import math
import os
from pathlib import Path as FilePath
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
import pandas as pd

from toppbench.methods.solution import Status

AGREEMENT = 1e-5
COLUMNS = ("problem", "reference_duration", "confirmed", "source", "spread", "closed_form", "switching",
           "switching_robust", "toppra_extrapolated", "casadi_extrapolated", "note")
TOPPRA_GRIDS = (4000, 8000, 16000)
CASADI_GRIDS = (1000, 2000, 4000)


def extrapolate(grids: Sequence[int], durations: Sequence[float]) -> float | None:
    """T* from T(N) at N, 2N, 4N by Richardson's rule for T(N) = T* + c/N + d/N².

    Both grid methods converge at first order with a second-order correction (measured: the
    differences between successive doublings fall by 1.92, 1.97, 2.00 for toppra on
    planar_2r from N = 1000 to 16000).
    """
    if not (grids[1] == 2 * grids[0] and grids[2] == 2 * grids[1]):
        raise ValueError("extrapolation needs grids N, 2N, 4N")
    t1, t2, t3 = durations
    first, second = 2 * t2 - t1, 2 * t3 - t2
    return float((4 * second - first) / 3)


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
    if np.any(robot.gravity(q) != 0.0) or robot.model.joints[1].shortname() not in ("JointModelPX", "JointModelPY", "JointModelPZ"):
        return None
    length = float(abs(waypoints[1][0] - waypoints[0][0]))
    mass = float(robot.rnea(q, np.zeros(1), np.ones(1))[0])  # includes the armature
    return 2.0 * math.sqrt(length * mass / float(robot.torque_limit[0]))


def _duration(problem, method: str, grid: int | None, verified: bool) -> float | None:
    """The duration of a method's answer: only if the verifier accepts it (``verified``), or
    for the inputs of an extrapolation, whenever the method itself reports ok (a coarse grid's
    answer may violate between gridpoints and still converge)."""
    from toppbench.verify import verify
    from toppbench.methods.base import MethodOptions, get_method
    from toppbench.methods.solution import Status

    solution = get_method(method).solve(problem, MethodOptions(grid=grid))
    verdict = verify(problem, solution)
    if verified:
        return verdict.duration if verdict.success else None
    return verdict.duration if solution.status is Status.OK and solution.profile is not None else None


def candidates(problem) -> dict[str, float | None]:
    """Every independent estimate of T* for ``problem``."""
    out: dict[str, float | None] = {"closed_form": closed_form(problem)}
    out["switching"] = _duration(problem, "switching", None, verified=True)
    out["switching_robust"] = _duration(problem, "switching-robust", None, verified=True)
    grid_method = "toppra-viscous" if problem.robot.has_viscous_friction else "toppra"
    for name, method, grids in (("toppra_extrapolated", grid_method, TOPPRA_GRIDS),
                                ("casadi_extrapolated", "casadi", CASADI_GRIDS)):
        durations = [_duration(problem, method, grid, verified=False) for grid in grids]
        out[name] = extrapolate(grids, durations) if all(d is not None for d in durations) else None
    return out


# Candidates that share code are one family: their agreement confirms nothing.
FAMILIES = {
    "closed_form": "closed_form",
    "switching": "switching",
    "switching_robust": "switching",
    "toppra_extrapolated": "toppra",
    "casadi_extrapolated": "casadi",
}
ORDER = ("closed_form", "switching_robust", "switching", "toppra_extrapolated", "casadi_extrapolated")


def decide(problem_name: str, values: Mapping[str, float | None]) -> dict[str, Any]:
    """The reference row from the candidates.

    Confirmed only if candidates of at least two different families (closed form, switching
    methods, toppra, casadi) agree within AGREEMENT. The value is the closed form where there is
    one, else the mean over the agreeing families (one candidate each, the first in ``ORDER``),
    so that no evaluated method is its own reference.
    """
    present = {k: float(v) for k, v in values.items() if k in FAMILIES and v is not None and math.isfinite(float(v))}
    row = {"problem": problem_name, **{k: values.get(k) for k in ORDER}}
    best = None
    for anchor in ORDER:
        if anchor not in present:
            continue
        agreeing: dict[str, float] = {}
        for name in ORDER:  # one representative per family, in ORDER
            if name in present and FAMILIES[name] not in agreeing \
                    and abs(present[name] - present[anchor]) <= AGREEMENT * present[anchor]:
                agreeing[FAMILIES[name]] = present[name]
        if len(agreeing) >= 2:
            group = list(agreeing.values())
            value = agreeing.get("closed_form", float(np.mean(group)))
            best = ("+".join(agreeing), value, (max(group) - min(group)) / value)
            break
    if best is None:
        spread = (max(present.values()) - min(present.values())) / min(present.values()) if len(present) > 1 else math.nan
        # Kept for the record (and marked): the first candidate in ORDER.
        fallback = next((present[k] for k in ORDER if k in present), math.nan)
        return {**row, "reference_duration": fallback, "confirmed": False, "source": "", "spread": spread,
                "note": f"unconfirmed: no two method families agree within {AGREEMENT:g} ({len(present)} candidates)"}
    source, value, spread = best
    return {**row, "reference_duration": value, "confirmed": True, "source": source, "spread": spread, "note": ""}


def reference_tasks(problems: Iterable) -> list[dict]:
    return [{"kind": "reference", "problem": p.name, "spec": dict(p.spec), "base_dir": p.base_dir} for p in problems]


def failure_row(task: Mapping[str, Any], status: Status, message: str) -> dict[str, Any]:
    """The row of a reference task that gave no answer (its worker timed out or died): an
    unconfirmed reference for that problem, with the reason, so the run goes on."""
    return {"problem": task["problem"], "confirmed": False, "note": f"{status.value}: {message}"}


def reference_row(task: Mapping[str, Any]) -> dict[str, Any]:
    """Computed in a worker: the reference row of one problem."""
    from toppbench.case import problem_of

    problem = problem_of(task)
    return decide(task["problem"], candidates(problem))


class ReferenceTable:
    """``reference.csv``: one row per problem, appended and flushed as computed.

    Raises
    ------
    FolderError
        The file is not a reference table of the current schema (it is left as it is).
    """

    def __init__(self, file: FilePath) -> None:
        from toppbench.results import check_table, repair

        self.file = FilePath(file)
        self.rows: dict[str, dict] = {}
        check_table(self.file, COLUMNS)
        repair(self.file)
        if self.file.exists() and self.file.stat().st_size:
            # Names and labels as text: a problem "01" must stay "01" to be found again.
            frame = pd.read_csv(self.file, keep_default_na=False, na_values={"reference_duration": [""]},
                                dtype={"problem": str, "confirmed": str, "source": str, "note": str})
            for _, row in frame.iterrows():
                self.rows[row["problem"]] = dict(row)

    def has(self, problem: str) -> bool:
        return problem in self.rows

    def duration(self, problem: str) -> float | None:
        row = self.rows.get(problem)
        if row is None or str(row.get("confirmed")) != "True":
            return None
        value = float(row["reference_duration"])
        return value if math.isfinite(value) else None

    def append(self, row: Mapping[str, Any]) -> None:
        self.file.parent.mkdir(parents=True, exist_ok=True)
        new = not self.file.exists() or self.file.stat().st_size == 0
        buffer = io.StringIO()
        writer = csv.writer(buffer)
        if new:
            writer.writerow(COLUMNS)
        writer.writerow(["" if row.get(c) is None or (isinstance(row.get(c), float) and not math.isfinite(row.get(c)))
                         else (repr(row[c]) if isinstance(row.get(c), float) else row[c]) for c in COLUMNS])
        with self.file.open("a", newline="") as handle:
            handle.write(buffer.getvalue())
            handle.flush()
            os.fsync(handle.fileno())
        self.rows[str(row["problem"])] = dict(row)
