"""Integration of phase-plane branches: a determining row held at its bound, with event location.

A branch starts at (s, ṡ) and integrates forward (maximum acceleration) or backward (maximum
deceleration) until it reaches the far end of the path or an event stops it: the MVC, another
row reaching its bound (a change of determining row), a zero of the determining row's s̈
coefficient (its bound flips side), a sign change of a joint's dq/ds (Coulomb friction), meeting
another branch, or coming to rest.

The engine is :class:`CompiledIntegrator` (kernels in :mod:`toppbench.methods.phase_plane.kernels`,
integration in s over one :class:`PathTable`, branches as :class:`KnotCurve` knots). The SciPy
integrator of :mod:`toppbench.methods.phase_plane.oracle`, in time, is its test oracle.
"""

from __future__ import annotations

import enum
import functools
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from toppbench.methods.base import MethodOptions, Option, OptionKind
from toppbench.methods.phase_plane.feasibility import Feasibility, check_feasibility
from toppbench.methods.phase_plane.table import (
    TABLE_DEGREE,
    ChebyshevDynamics,
    PathTable,
    chebyshev_matrices,
)
from toppbench.methods.solution import SmoothPhaseProfile, Solution, Status
from toppbench.robots.problem import PathProblem

FORWARD = 1
BACKWARD = -1


class StopKind(str, enum.Enum):
    """Why a branch ended before the path's end (or its ``s_end``)."""

    MVC = "mvc"
    """The admissible interval of s̈ closed: the branch reached the maximum-velocity curve."""
    STALL = "stall"
    """The branch came to rest before the end."""
    SEGMENTS = "segments"
    """More segments (changes of determining row) than ``IntegrationSettings.max_segments``."""
    KNOTS = "knots"
    """More steps than ``IntegrationSettings.max_knots``."""
    INTEGRATION = "integration"
    """The integrator failed (step size underflow)."""
    PATH_STOP = "path stop"
    """The branch reached its ``s_end``, just short of a stop of the path (dq/ds = 0)."""


class EventKind(str, enum.Enum):
    """What happened at a point of a branch (:class:`BranchEvent`)."""

    START = "start"
    CONSTRAINT = "constraint"
    """Another row reached its bound: it determines s̈ from here."""
    INERTIA_SIGN = "inertia_sign"
    """The determining row's s̈ coefficient changed sign: its bound flips side."""
    COULOMB = "coulomb"
    """A joint with Coulomb friction reversed (its dq/ds changed sign)."""
    MEET = "meet"
    """The branch met the curve it was integrated against."""
    END = "end"
    """The branch reached the path's end."""


@dataclass(frozen=True)
class BranchStop:
    """Where and why a branch could not go on: ``message`` says it in one line."""

    kind: StopKind
    s: float
    path_velocity: float
    message: str

    def __str__(self) -> str:
        return self.message


@dataclass(frozen=True)
class BranchEvent:
    """A point of a branch where something happened: its kind, (s, ṡ), the determining row and
    its force sign from there, and the branch time where the integrator gives it (start, end)."""

    kind: EventKind
    s: float
    path_velocity: float
    joint: int = -1
    sign: float = 0.0
    t: float | None = None

    def as_record(self) -> dict:
        """The event as a record of ``Solution.details`` (plain values)."""
        record: dict = {"kind": self.kind.value, "s": self.s, "path_velocity": self.path_velocity}
        if self.t is not None:
            record["t"] = self.t
        record.update(joint=self.joint, sign=self.sign)
        return record



@dataclass(frozen=True)
class IntegrationSettings:
    """Integrator tolerances and limits; ``interpolate`` evaluates the path dynamics through a
    per-piece Chebyshev interpolant (:class:`toppbench.methods.phase_plane.table.ChebyshevDynamics`, checked to
    1e-12 relative at build) instead of three RNEA calls per point."""

    rtol: float = 1e-11
    atol: float = 1e-12
    max_segments: int = 500
    max_time: float = 1e4
    interpolate: bool = True
    max_step: float = 1.0 / 512.0
    """Largest step in s of the compiled integrator: bounds the knot spacing of its profiles."""
    max_knots: int = 50_000
    """Most knots of one branch. A branch that diverges next to a stop of the path (dq/ds = 0,
    where the MVC is finite only at the stop) takes ~4300 knots a decade of distance under the
    profile control before it ends 1e-6 short of it; the joined profile keeps only its part
    under the other branches and is thinned to 20 000 knots (methods/phase_plane/assembly.py)."""
    profile_tolerance: float = 2e-8
    """The compiled integrator's bound on the rows' error (relative to their limits) of the cubic
    Hermite profile between its knots, estimated at every step's middle."""



# ----------------------------------------------------------------------------- compiled branches
JUNCTION_GAP = 1e-9
"""Where two parts of a profile (segments of a branch, or branches) meet, knots closer than this
in s are one knot: the ends of two curves that meet agree in ṡ only to round-off, and an interval
of a few ulps between them would carry s̈ = Δ(ṡ²)/(2 Δs) of that round-off over nothing, a spike
the time law never spends time on but a check at the knots reads as a huge torque."""


@dataclass(frozen=True)
class KnotCurve:
    """A phase curve b = ṡ² on increasing knots, cubic Hermite with one-sided slopes db/ds.

    ``s``, ``b`` shape (K,); ``slope_start``, ``slope_end`` shape (K-1,) (db/ds = 2 s̈ at the
    start and end of each interval).
    """

    s: np.ndarray
    b: np.ndarray
    slope_start: np.ndarray
    slope_end: np.ndarray

    @property
    def s_range(self) -> tuple[float, float]:
        return float(self.s[0]), float(self.s[-1])

    def b_at(self, s) -> np.ndarray:
        s = np.atleast_1d(np.asarray(s, dtype=float))
        if self.s.size < 2:
            return np.where(s == self.s[0], self.b[0], np.nan)
        from toppbench.methods.phase_plane.kernels.hermite import hermite_values

        values = hermite_values(self.s, self.b, self.slope_start, self.slope_end, s)
        return np.where((s >= self.s[0]) & (s <= self.s[-1]), values, np.nan)

    def speed_at(self, s: float) -> float:
        """ṡ at s (NaN outside the curve)."""
        if not self.s[0] <= s <= self.s[-1]:
            return math.nan
        if self.s.size < 2:
            return math.sqrt(max(float(self.b[0]), 0.0))
        from toppbench.methods.phase_plane.kernels.hermite import hermite

        # The compiled Hermite at one point (what b_at evaluates at each of its points).
        return math.sqrt(max(hermite(self.s, self.b, self.slope_start, self.slope_end, float(s)), 0.0))

    def slope_at(self, s) -> np.ndarray:
        """db/ds of the Hermite interpolant at s (inside the curve). Shape like ``np.atleast_1d(s)``.
        The NumPy form of :func:`toppbench.methods.phase_plane.kernels.hermite.hermite_slope` (its test oracle)."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        k = np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, self.s.size - 2)
        h = self.s[k + 1] - self.s[k]
        x = (s - self.s[k]) / h
        return ((6 * x * x - 6 * x) * self.b[k] / h + (3 * x * x - 4 * x + 1) * self.slope_start[k]
                + (6 * x - 6 * x * x) * self.b[k + 1] / h + (3 * x * x - 2 * x) * self.slope_end[k])

    def cut(self, s_from: float, s_to: float) -> KnotCurve:
        """The part on [s_from, s_to]; an end inside an interval gets the interpolant's b and slope
        (compiled: :func:`toppbench.methods.phase_plane.kernels.hermite.knot_curve_cut`)."""
        from toppbench.methods.phase_plane.kernels.hermite import knot_curve_cut

        arrays = (np.ascontiguousarray(a) for a in (self.s, self.b, self.slope_start, self.slope_end))
        return KnotCurve(*knot_curve_cut(*arrays, float(s_from), float(s_to)))

    def parts_after(self, last_s: float, last_b: float) -> tuple[list[np.ndarray], ...] | None:
        """What :meth:`join` appends for this curve after curves that end at (last_s, last_b): lists
        of s, b, slope_start and slope_end parts; None where the whole curve lies within
        JUNCTION_GAP of that end (it adds nothing)."""
        # Knots within JUNCTION_GAP of the end so far are that end: the previous interval
        # keeps its end slope (the left s̈), the next its start slope (the right s̈), and no
        # bridge carries the round-off between the two ends as an s̈ spike.
        dropped = int(np.searchsorted(self.s, last_s + JUNCTION_GAP, side="right"))
        if dropped >= self.s.size:
            return None
        s, b, start, end = [], [], [], []
        if dropped == 0:  # a gap between pieces: bridge it linearly in b
            slope = (self.b[0] - last_b) / (self.s[0] - last_s)
            start.append(np.array([slope]))
            end.append(np.array([slope]))
            dropped = 1
            s.append(self.s[:1])
            b.append(self.b[:1])
        s.append(self.s[dropped:])
        b.append(self.b[dropped:])
        start.append(self.slope_start[dropped - 1:])
        end.append(self.slope_end[dropped - 1:])
        return s, b, start, end

    @staticmethod
    def join(curves: list[KnotCurve]) -> KnotCurve:
        """Curves listed in path order, each starting where the previous ends, as one curve."""
        s, b, start, end = [curves[0].s], [curves[0].b], [curves[0].slope_start], [curves[0].slope_end]
        for curve in curves[1:]:
            parts = curve.parts_after(s[-1][-1], b[-1][-1])
            if parts is not None:
                for whole, part in zip((s, b, start, end), parts):
                    whole += part
        return KnotCurve(*(np.concatenate(parts) for parts in (s, b, start, end)))

    def profile(self) -> SmoothPhaseProfile:
        return SmoothPhaseProfile(self.s, np.sqrt(np.maximum(self.b, 0.0)), self.slope_start / 2.0,
                                  self.slope_end / 2.0)


@dataclass
class CompiledBranch:
    """A branch from the compiled integrator, as a knot curve in increasing s.

    ``times`` (K,) is the branch's own time at each knot (0 at its start, growing along the
    integration); ``rows``/``signs`` (K-1,) the determining row of each interval.
    """

    direction: int
    origin: float
    curve: KnotCurve
    times: np.ndarray
    rows: np.ndarray
    signs: np.ndarray
    events: list[BranchEvent]
    stop: BranchStop | None
    end_s: float
    end_path_velocity: float

    @property
    def s_range(self) -> tuple[float, float]:
        return self.curve.s_range

    def speed_at(self, s: float) -> float:
        return self.curve.speed_at(s)

    def time_at(self, s: float) -> float:
        """Branch time at s: cubic Hermite in t with dt/ds = ±1/ṡ (linear next to a rest knot)."""
        s_k, t_k, b_k = self.curve.s, self.times, self.curve.b
        if s_k.size < 2:
            return 0.0
        k = min(max(int(np.searchsorted(s_k, s, side="right")) - 1, 0), s_k.size - 2)
        h = s_k[k + 1] - s_k[k]
        x = min(max((s - s_k[k]) / h, 0.0), 1.0)
        if b_k[k] <= 0.0 or b_k[k + 1] <= 0.0:
            return float(t_k[k] + x * (t_k[k + 1] - t_k[k]))
        d0, d1 = self.direction / math.sqrt(b_k[k]), self.direction / math.sqrt(b_k[k + 1])
        return float((1 + 2 * x) * (1 - x) ** 2 * t_k[k] + x * (1 - x) ** 2 * h * d0 + x * x * (3 - 2 * x) * t_k[k + 1]
                     + x * x * (x - 1) * h * d1)

    def determining(self, names: list[str], s_from: float, s_to: float) -> list[dict]:
        """The determining row along [s_from, s_to] as s intervals, in increasing s."""
        s = self.curve.s
        # Only the intervals from the one holding s_from to the one before the first knot at or
        # after s_to can reach into [s_from, s_to] (the knots increase; the others have high <= low).
        first = max(int(np.searchsorted(s, s_from, side="right")) - 1, 0)
        last = min(int(np.searchsorted(s, s_to, side="left")), s.size - 1)  # the intervals first .. last - 1
        if last - first < 1:
            return []
        low, high = max(float(s[first]), s_from), min(float(s[last]), s_to)
        if not (min(float(s[first + 1]), s_to) > low and high > max(float(s[last - 1]), s_from)):
            return self._determining_with_gaps(names, s_from, s_to)
        # Every interval between is a whole one inside [s_from, s_to]: the runs of one row and
        # sign there are the branch's runs (found once per branch) that start inside.
        starts = self._run_starts()
        inside = starts[int(np.searchsorted(starts, first, side="right")):
                        int(np.searchsorted(starts, last - 1, side="right"))]
        bounds = [low, *s[inside].tolist(), high]
        branch = "forward" if self.direction == FORWARD else "backward"
        rows, signs = self.rows, self.signs
        return [{"s_from": bounds[i], "s_to": bounds[i + 1], "joint": names[int(rows[k])], "joint_index": int(rows[k]),
                 "sign": float(signs[k]), "branch": branch} for i, k in enumerate([first, *inside.tolist()])]

    def _determining_with_gaps(self, names: list[str], s_from: float, s_to: float) -> list[dict]:
        """:meth:`determining` where an end interval is empty in [s_from, s_to] (each interval judged)."""
        s = self.curve.s
        first = max(int(np.searchsorted(s, s_from, side="right")) - 1, 0)
        s = s[first: int(np.searchsorted(s, s_to, side="left")) + 1]
        low, high = np.maximum(s[:-1], s_from), np.minimum(s[1:], s_to)
        used = np.flatnonzero(high > low)
        if not used.size:
            return []
        rows, signs = self.rows[first + used], self.signs[first + used]
        # A new run wherever the row or its sign changes.
        starts = np.flatnonzero(np.concatenate(([True], (rows[1:] != rows[:-1]) | (signs[1:] != signs[:-1]))))
        ends = np.concatenate((starts[1:], [used.size])) - 1
        branch = "forward" if self.direction == FORWARD else "backward"
        runs = zip(low[used[starts]].tolist(), high[used[ends]].tolist(), rows[starts].tolist(), signs[starts].tolist())
        return [{"s_from": a, "s_to": b, "joint": names[row], "joint_index": row, "sign": sign, "branch": branch}
                for a, b, row, sign in runs]

    def _run_starts(self) -> np.ndarray:
        """The intervals where the determining row or its sign changes (each starts a run), (M,)."""
        starts = self.__dict__.get("_starts")
        if starts is None:
            rows, signs = self.rows, self.signs
            starts = np.flatnonzero((rows[1:] != rows[:-1]) | (signs[1:] != signs[:-1])) + 1
            self.__dict__["_starts"] = starts
        return starts


class CompiledIntegrator:
    """The compiled branch integrator over one :class:`toppbench.methods.phase_plane.table.PathTable`."""

    def __init__(self, problem: PathProblem, settings: IntegrationSettings, table: PathTable | None = None) -> None:
        from toppbench.methods.phase_plane.kernels.settings import BranchSettings, path_table_arrays

        self.problem = problem
        self.settings = settings
        self.table = table if table is not None else PathTable.build(problem)
        self.limit = np.ascontiguousarray(problem.constraint_limit, dtype=float)
        self.coulomb = np.asarray(problem.robot.coulomb_friction != 0.0, dtype=np.bool_)
        self.branches = 0
        # What every branch passes the kernel, made once (a branch's own Python costs about what a
        # short branch's integration does).
        self._arrays = path_table_arrays(self.table)
        self._branch_settings = BranchSettings.of(settings)

    def branch(self, start: tuple[float, float], direction: int, meet: KnotCurve | None = None,
               start_tolerance: float = 0.0, s_end: float | None = None) -> CompiledBranch:
        """Integrate from ``start`` = (s, ṡ) until the far end, the MVC, a stop, or meeting ``meet``.

        ``s_end`` (default: the path's end in ``direction``) is where the branch must end short of
        a point it cannot pass, a stop of the path (dq/ds = 0, where ṡ of a branch heading for
        it grows without bound); a branch that reaches it ends with the stop kind ``PATH_STOP``.
        """
        integrate_branch, BranchStart, MeetCurve, event_of_code, stop_of_code, end_code, meet_code = _kernel()
        self.branches += 1
        curve = meet if meet is not None else _NO_CURVE
        s0, sd0 = float(start[0]), float(start[1])
        path_end = 1.0 if direction == FORWARD else 0.0
        branch_start = BranchStart(s0, sd0 * sd0, int(direction), float(start_tolerance),
                                   path_end if s_end is None else float(s_end))
        status, s, b, t, slope0, slope1, rows, signs, events = integrate_branch(
            self._arrays, self.limit, self.coulomb, branch_start,
            MeetCurve(curve.s, curve.b, curve.slope_start, curve.slope_end), self._branch_settings)
        end_s, end_sd = float(s[-1]), math.sqrt(max(float(b[-1]), 0.0))
        first_row, first_sign = (int(rows[0]), float(signs[0])) if rows.size else (-1, 0.0)
        found = [BranchEvent(EventKind.START, s0, sd0, first_row, first_sign, t=0.0)]
        for kind, es, eb, row, sign in events.tolist():
            found.append(BranchEvent(event_of_code[int(kind)], es, math.sqrt(max(eb, 0.0)), int(row), sign))
        stop = None
        status = int(status)
        reached_end = status == end_code and not (s_end is not None and float(s_end) != path_end)
        if reached_end or status == meet_code:
            last_row, last_sign = (int(rows[-1]), float(signs[-1])) if rows.size else (-1, 0.0)
            found.append(BranchEvent(EventKind.END if reached_end else EventKind.MEET, end_s, end_sd,
                                     last_row, last_sign, t=float(t[-1])))
        else:
            kind = stop_of_code[status]
            stop = BranchStop(kind, end_s, end_sd, _stop_message(kind, end_s, end_sd, self.settings))
        if direction == BACKWARD:
            # Reversed copies, contiguous: the curve is passed back to the kernel as another
            # branch's meet target.
            s, b, t, slope0, slope1 = s[::-1].copy(), b[::-1].copy(), t[::-1].copy(), slope1[::-1].copy(), \
                slope0[::-1].copy()
            rows, signs = rows[::-1], signs[::-1]
        return CompiledBranch(direction, s0, KnotCurve(s, b, slope0, slope1), t, rows, signs, found, stop,
                              end_s, end_sd)


_NO_CURVE = KnotCurve(np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0))
"""The meet curve of a branch that meets none (empty arrays)."""


def _stop_message(kind: StopKind, s: float, path_velocity: float, settings: IntegrationSettings) -> str:
    """The one-line message of a branch's stop of ``kind`` at (s, ṡ)."""
    if kind is StopKind.MVC:
        return f"reached the maximum-velocity curve at s={s:.9g} (path speed {path_velocity:.6g})"
    if kind is StopKind.STALL:
        return f"came to rest at s={s:.9g} before the end"
    if kind is StopKind.SEGMENTS:
        return f"more than {settings.max_segments} segments"
    if kind is StopKind.KNOTS:
        return f"more than {settings.max_knots} integration steps"
    if kind is StopKind.INTEGRATION:
        return f"integration failed at s={s:.9g}: step size underflow"
    return f"reached s={s:.9g}, next to a stop of the path (dq/ds = 0)"


@functools.cache
def _kernel() -> tuple[Any, ...]:
    """What :meth:`CompiledIntegrator.branch` takes from the kernels, imported once (they import
    numba): the integrator, the start and meet tuples, the event and stop kinds by code, and the
    codes of reaching the far end and of meeting."""
    from toppbench.methods.phase_plane.kernels import events as codes
    from toppbench.methods.phase_plane.kernels.branch import integrate_branch
    from toppbench.methods.phase_plane.kernels.settings import BranchStart, MeetCurve

    event_of_code, stop_of_code = _kinds_of_codes()
    return (integrate_branch, BranchStart, MeetCurve, {int(code): kind for code, kind in event_of_code.items()},
            {int(code): kind for code, kind in stop_of_code.items()}, int(codes.StopKind.END),
            int(codes.StopKind.MEET))


@functools.cache
def _kinds_of_codes() -> tuple[dict[Any, EventKind], dict[Any, StopKind]]:
    """The kernels' event and stop codes as this module's kinds (built on first use: the kernels
    module imports numba). A branch that ends at its ``s_end`` short of the path's end stopped
    next to a stop of the path."""
    from toppbench.methods.phase_plane.kernels import events as codes

    events = {codes.EventKind.CONSTRAINT: EventKind.CONSTRAINT, codes.EventKind.INERTIA_SIGN: EventKind.INERTIA_SIGN,
              codes.EventKind.COULOMB: EventKind.COULOMB}
    stops = {codes.StopKind.END: StopKind.PATH_STOP, codes.StopKind.MVC: StopKind.MVC,
             codes.StopKind.STALL: StopKind.STALL, codes.StopKind.SEGMENTS: StopKind.SEGMENTS,
             codes.StopKind.KNOTS: StopKind.KNOTS, codes.StopKind.UNDERFLOW: StopKind.INTEGRATION}
    return events, stops


def warm_up() -> float:
    """Compile (or load from numba's on-disk cache) the engine's kernels; CPU seconds spent."""
    start = time.process_time()
    from toppbench.methods.phase_plane.kernels.branch import integrate_branch
    from toppbench.methods.phase_plane.kernels.excess import knot_excess
    from toppbench.methods.phase_plane.kernels.hermite import hermite_values
    from toppbench.methods.phase_plane.kernels.mvc import mvc_of_blocks, switch_values
    from toppbench.methods.phase_plane.kernels.settings import (
        BranchSettings,
        BranchStart,
        MeetCurve,
        path_table_arrays,
        read_only,
    )
    from toppbench.methods.phase_plane.kernels.table import table_blocks, table_points

    table = _toy_table()
    limit = np.array([1.0])
    empty = np.zeros(0)
    integrate_branch(path_table_arrays(table), limit, np.zeros(1, dtype=np.bool_),
                     BranchStart(0.0, 0.0, FORWARD, 0.0, 1.0), MeetCurve(empty, empty, empty, empty),
                     BranchSettings(1e-9, 1e-10, 0.1, 1000, 10, 1e-8))
    hermite_values(np.array([0.0, 1.0]), np.array([0.0, 1.0]), np.ones(1), np.ones(1), np.array([0.5]))
    KnotCurve(np.array([0.0, 1.0]), np.array([0.0, 1.0]), np.ones(1), np.ones(1)).speed_at(0.5)  # kernels.hermite
    arguments = (table.breakpoints, table.mid, table.half, table.coefficients, table.moving_coefficient, table.rows,
                 table.dof)
    table_points(*arguments, np.array([0.5]))
    table_blocks(*arguments, np.array([0.5]))
    mvc_of_blocks(table_blocks(*arguments, np.array([0.5])), limit)
    table.mvc(np.linspace(0.0, 1.0, PathTable.GRID_CACHE_SIZE), limit)  # a cached grid's read-only blocks
    switch_values(*arguments, limit, np.array([0.5]), 1e-7, np.zeros(0))
    # numba compiles one version per read-only flag and memory order of its arguments: each kernel
    # below is called as the solves call it (read-only arrays where they pass them: a profile's
    # knots, the presolve's rows, the table build's cached matrices), not first in a timed solve.
    knot_excess(*arguments, limit, *(read_only(v) for v in ([0.0, 1.0], [0.0, 1.0], [1.0], [1.0])), False)
    table.inertia_sign_bisection(np.array([0.0]), np.array([1.0]), np.array([0]), np.array([True]), 1)
    table.acceleration_coefficient_at(0)(0.5)
    table.mvc_acceleration(np.array([0.5]), limit, np.ones(1))
    from toppbench.methods.phase_plane.kernels.mvc import crawl_gaps
    from toppbench.methods.phase_plane.kernels.table import chebyshev_apply

    crawl_gaps(*(read_only(v) for v in (*np.ones((5, 1, 1)), limit, np.ones(1))))  # as the presolve calls it
    # The table build's transforms, with its cached read-only matrices (their memory order as made).
    inverse, basis, _ = chebyshev_matrices(TABLE_DEGREE, ChebyshevDynamics.PROBES)
    for matrix in (inverse, basis):
        chebyshev_apply(matrix, np.ones((1, matrix.shape[1], 1)))
    law = KnotCurve(np.array([0.0, 1.0]), np.array([1.0, 1.0]), np.zeros(1), np.zeros(1)).profile().time_law()
    law.sample(np.array([0.25 * law.duration]))  # as the verifier samples it (hermite_half_times from Python)
    from toppbench.methods.phase_plane.kernels.rows import point_bounds

    point_bounds(np.zeros((6, 1)), limit, 0.0)  # the presolve's screen of the boundary states
    grid = np.linspace(0.0, 1.0, PathTable.GRID_CACHE_SIZE)  # the switching-point search's screened Δ
    table.screened_switch_function(grid, limit, table.mvc(grid, limit), 4.0)
    KnotCurve(np.array([0.0, 1.0]), np.array([0.0, 1.0]), np.ones(1), np.ones(1)).cut(0.25, 0.75)  # knot_curve_cut
    from toppbench.methods.phase_plane.kernels import singular

    singular.column_root(table.breakpoints, table.mid, table.half, table.coefficients, 0, 0.0, 1.0, 1e-15, 1e-15, 100)
    singular.switch_root(*arguments, limit, 1e-7, 0.0, 1.0, 1e-13, 1e-15, 100)
    singular.singular_joints_on(*arguments, limit, np.zeros(1), np.ones(1), 1e-15, 1e-15, 100)
    singular.switch_turns(*arguments, limit, 1e-7, np.array([0.5]), 2e-6)
    singular.singular_arcs(*arguments, limit, 0, 0.5, 1e-6, 1e-18, 1e-15, singular.EXPONENTS)
    return time.process_time() - start


def _toy_table() -> PathTable:
    """A one-row table (a unit mass pushed along a line) to compile the kernels against."""
    coefficients = np.zeros((1, 2, 5))
    coefficients[0, 0, 0] = 1.0  # a = 1
    coefficients[0, 0, 4] = 1.0  # dq/ds = 1
    return PathTable(np.array([0.0, 1.0]), np.array([0.5]), np.array([0.5]), coefficients, np.zeros(1), 1, 1, 0.0)


DEFAULT_RTOL, DEFAULT_ATOL = 1e-10, 1e-11
"""The compiled engine's Dormand–Prince tolerances: the knots' b and t to well under the 1e-9
its durations are compared at. Its steps are bounded by the profile's own error between the
knots too (``IntegrationSettings.profile_tolerance``, estimated at each step's middle), which is
what the verifier measures."""

ENGINE_OPTIONS = (
    Option("rtol", OptionKind.NUMBER, None, f"Dormand–Prince relative tolerance ({DEFAULT_RTOL:g})",
           maximum=1e-2, above=0.0),
    Option("atol", OptionKind.NUMBER, None, f"Dormand–Prince absolute tolerance ({DEFAULT_ATOL:g})",
           maximum=1e-2, above=0.0),
)
"""The options of the switching methods' engine (:func:`engine_for`)."""


class NoTableError(ValueError):
    """The path has no coefficient table (not piecewise smooth, or its interpolant misses its
    accuracy): the compiled engine cannot run on it."""

    def answer(self) -> Solution:
        """The method's answer for such a path: unsupported, naming why."""
        return Solution(Status.UNSUPPORTED, f"the switching methods' engine needs a coefficient table of the "
                        f"path, and this one has none: {self}")


def engine_for(problem: PathProblem, options: MethodOptions) -> tuple[CompiledIntegrator, Feasibility]:
    """The compiled integrator at a method's tolerances (``rtol``, ``atol``) and the feasibility
    presolve on its table: one batch of Pinocchio calls for both.

    Raises
    ------
    NoTableError
        Where the path has no coefficient table.
    """
    rtol, atol = options.get("rtol", None), options.get("atol", None)
    settings = IntegrationSettings(rtol=DEFAULT_RTOL if rtol is None else rtol,
                                   atol=DEFAULT_ATOL if atol is None else atol)
    try:
        table = PathTable.build(problem)
    except ValueError as error:
        raise NoTableError(str(error)) from error
    return CompiledIntegrator(problem, settings, table), check_feasibility(problem, table=table)
