"""Integration of phase-plane branches: a determining row held at its bound, with event location.

A branch starts at (s, ṡ) and integrates forward (maximum acceleration) or backward (maximum
deceleration) until it reaches the far end of the path or an event stops it: the MVC, another
row reaching its bound (a change of determining row), a zero of the determining row's s̈
coefficient (its bound flips side), a sign change of a joint's dq/ds (Coulomb friction), meeting
another branch, or coming to rest.

Two engines: :class:`CompiledIntegrator` (the methods' engine: kernels in
:mod:`toppbench.methods.kernels`, integration in s over one :class:`PathTable`, branches as
:class:`KnotCurve` knots) and :class:`PhaseIntegrator` (the previous SciPy ``solve_ivp``
engine, in time, kept as the test oracle and for paths without a table).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from typing import TYPE_CHECKING, Any, overload

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from toppbench.methods.base import Option, OptionKind
from toppbench.methods.phase_plane import (
    TABLE_DEGREE,
    ZERO_INERTIA,
    ChebyshevDynamics,
    PathTable,
    PointEvaluator,
    acceleration_at_bound,
    acceleration_bounds,
    chebyshev_matrices,
    path_pieces,
)
from toppbench.methods.solution import SmoothPhaseProfile
from toppbench.robots.problem import PathProblem

if TYPE_CHECKING:
    from scipy.integrate import OdeSolution

    from toppbench.methods.feasibility import Feasibility

FORWARD = 1
BACKWARD = -1


class BranchStop(Exception):
    """A branch cannot go on: ``kind`` is 'mvc', 'stall', 'integration', 'segments' (and in the
    compiled engine 'knots', or 'path stop' where it reached its ``s_end`` short of a stop)."""

    def __init__(self, kind: str, s: float, path_velocity: float, message: str) -> None:
        super().__init__(message)
        self.kind = kind
        self.s = s
        self.path_velocity = path_velocity


@dataclass
class Segment:
    """One stretch of a branch with a fixed determining joint and force sign.

    ``solution`` is SciPy's dense output over [t_start, t_end] in the branch's own time
    (forward time, or time-to-go for a backward branch) of the state
    (distance travelled along s from the branch's start, ṡ). Integrating the distance instead
    of s keeps full relative precision close to the branch's start: near s = 1 the doubles are
    1.1e-16 apart, coarse next to the 1e-13 knot spacing a braking curve needs there.
    """

    solution: OdeSolution
    t_start: float
    t_end: float
    joint: int
    sign: float

    def steps(self, t_from: float = -math.inf, t_to: float = math.inf) -> np.ndarray:
        """Integration-step boundaries inside [max(t_start, t_from), min(t_end, t_to)]."""
        t_begin, t_stop = max(self.t_start, t_from), min(self.t_end, t_to)
        ts = np.asarray(self.solution.ts)
        return np.concatenate(([t_begin], ts[(ts > t_begin) & (ts < t_stop)], [t_stop]))


@dataclass
class Branch:
    """A forward or backward phase curve made of segments, starting at s = ``origin``."""

    direction: int
    origin: float
    segments: list[Segment] = field(default_factory=list)
    switches: list[dict] = field(default_factory=list)
    end_s: float = math.nan
    end_time: float = math.nan
    stop: BranchStop | None = None
    _step_distance: list[np.ndarray] = field(default_factory=list)

    @overload
    def to_s(self, distance: np.ndarray) -> np.ndarray: ...
    @overload
    def to_s(self, distance: float) -> float: ...
    def to_s(self, distance: np.ndarray | float) -> np.ndarray | float:
        return self.origin + self.direction * distance

    def to_distance(self, s: float) -> float:
        return self.direction * (s - self.origin)

    def finalize(self) -> None:
        """Record the distance at every integration step, for :meth:`speed_at`."""
        self._step_distance = [np.asarray(seg.solution(seg.steps()))[0] for seg in self.segments]

    @property
    def s_range(self) -> tuple[float, float]:
        values = self.to_s(np.concatenate(self._step_distance))
        return float(values.min()), float(values.max())

    def time_at(self, s: float) -> tuple[Segment, float] | None:
        """(segment, branch time) at which the branch passes path position s, or None."""
        distance = self.to_distance(s)
        for segment, step_distance in zip(self.segments, self._step_distance):
            if not step_distance[0] <= distance <= step_distance[-1]:
                continue
            steps = segment.steps()
            index = int(np.clip(np.searchsorted(step_distance, distance), 1, len(step_distance) - 1))
            t_a, t_b = steps[index - 1], steps[index]
            f = lambda t, segment=segment: float(segment.solution(t)[0]) - distance  # noqa: E731
            f_a, f_b = f(t_a), f(t_b)
            if f_a >= 0.0:
                return segment, t_a
            if f_b <= 0.0:
                return segment, t_b
            return segment, brentq(f, t_a, t_b, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
        return None

    def s_at(self, t: float) -> float:
        """Path position at branch time t (clamped to the branch's time span)."""
        if not self.segments:  # a branch stopped at its very start covers only its origin
            return float(self.origin)
        for segment in self.segments:
            if t <= segment.t_end:
                return float(self.to_s(segment.solution(max(t, segment.t_start))[0]))
        last = self.segments[-1]
        return float(self.to_s(last.solution(last.t_end)[0]))

    def speed_at(self, s: float) -> float:
        """ṡ of this branch at path position s (a branch is monotone in s), NaN outside it."""
        found = self.time_at(s)
        if found is None:
            return math.nan
        segment, t = found
        return float(segment.solution(t)[1])


@dataclass(frozen=True)
class IntegrationSettings:
    """Integrator tolerances and limits; ``interpolate`` evaluates the path dynamics through a
    per-piece Chebyshev interpolant (:class:`toppbench.methods.phase_plane.ChebyshevDynamics`, checked to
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
    under the other branches and is thinned to 20 000 knots (methods/profile.py)."""
    profile_tolerance: float = 2e-8
    """The compiled integrator's bound on the rows' error (relative to their limits) of the cubic
    Hermite profile between its knots, estimated at every step's middle."""


class PhaseIntegrator:
    """Integrates one determining equation of (9) at a time, with event location.

    This is the machinery of the paper's step 5, shared by ``switching`` and ``switching-robust``.
    """

    def __init__(self, problem: PathProblem, settings: IntegrationSettings) -> None:
        self.problem = problem
        self.settings = settings
        self.interpolation = None
        waypoints = getattr(problem.path, "waypoints", None)
        if settings.interpolate and waypoints is not None:
            try:
                self.interpolation = ChebyshevDynamics(problem, np.linspace(0.0, 1.0, path_pieces(problem.path)))
            except ValueError:  # not smooth enough to interpolate: evaluate exactly
                self.interpolation = None
        self.evaluate = PointEvaluator(problem, source=self.interpolation)
        self.limit = problem.constraint_limit  # torque rows, then acceleration and velocity rows
        robot = problem.robot
        self.coulomb_joints = [j for j in range(problem.dof) if robot.coulomb_friction[j] != 0.0]
        self.rows = self.limit.size

    # ----------------------------------------------------------------- determining joint
    def determining_joint(
        self, s: float, path_velocity: float, direction: int, tolerance: float = 0.0
    ) -> tuple[int, float, float]:
        """The paper's step 3-4 at (s, ṡ): (joint, force sign, s̈) for the given direction.

        Forward: every joint's force at the sign of eq. (18), ``sign(m_j)``; backward: at the
        sign of eq. (19), ``−sign(m_j)``. The determining joint gives the smallest |s̈|.
        ``tolerance`` (relative) accepts an interval closed by round-off, as on the MVC itself.

        Raises
        ------
        BranchStop
            'mvc' if the admissible interval of s̈ is empty here.
        """
        point = self.evaluate(s)
        lower, upper, lower_joint, upper_joint = acceleration_bounds(point, self.limit, path_velocity)
        closed = not (np.isfinite(lower) or np.isfinite(upper)) or lower == np.inf or upper == -np.inf
        if closed or lower > upper + tolerance * max(1.0, abs(upper), abs(lower)):
            raise BranchStop(
                "mvc",
                s,
                path_velocity,
                f"reached the maximum-velocity curve at s={s:.9g} (path speed {path_velocity:.6g})",
            )
        if direction == FORWARD:
            joint = upper_joint
            sign = float(np.sign(point.acceleration[joint]))
            return joint, sign, upper
        joint = lower_joint
        sign = -float(np.sign(point.acceleration[joint]))
        return joint, sign, lower

    # ----------------------------------------------------------------- sign-change events
    def _tangent(self, s: float, k: int) -> float:
        """dq_k/ds at s: where it changes sign, joint k reverses and its Coulomb friction flips."""
        return float(self.problem.path.dq_ds(np.array([s]))[0, k])

    def _event_sides(self, s: float, joint: int, direction: int,
                     crossed: dict[tuple[str, int], float]) -> dict[tuple[str, int], float]:
        """The sign of every sign-change event function on a segment starting at s: each joint's
        dq/ds (Coulomb joints) and ``joint``'s inertia m. ``crossed`` holds the side entered by the
        function whose zero ended the previous segment (its value at s may still have the old sign,
        or be 0); another function's sign at s, or 1e-12 past s where it is 0 there (as the
        compiled engine compares past a kink); 0 where that is 0 too."""
        functions: dict[tuple[str, int], Callable[[float], float]] = {
            ("coulomb", k): partial(self._tangent, k=k) for k in self.coulomb_joints}
        functions[("inertia", joint)] = lambda x: float(self.evaluate(x).acceleration[joint])
        s = min(max(s, 0.0), 1.0)
        sides = {}
        for key, function in functions.items():
            if crossed.get(key, 0.0) != 0.0:
                sides[key] = crossed[key]
                continue
            value = function(s)
            if value == 0.0:
                value = function(min(max(s + direction * 1e-12, 0.0), 1.0))
            sides[key] = float(np.sign(value))
        return sides

    # ----------------------------------------------------------------- one segment
    def _segment(
        self,
        branch: Branch,
        t0: float,
        y0: np.ndarray,
        joint: int,
        sign: float,
        extra_events: list[tuple[str, Callable[[float, float], float], int]],
        sides: dict[tuple[str, int], float],
    ):
        """Integrate with ``joint`` held at ``sign`` × its limit until the first event.

        The state is (distance from the branch's origin, ṡ); d distance/dt = ṡ and
        dṡ/dt = direction × s̈ in the branch's own time. ``sides`` (from :meth:`_event_sides`)
        is the sign each sign-change event (("coulomb", k), ("inertia", joint)) has on this
        segment; such an event fires only where it leaves that side (0: either way).
        """
        evaluate, limit, direction = self.evaluate, self.limit, branch.direction
        origin = branch.origin
        others = [k for k in range(self.rows) if k != joint]
        memo: dict[tuple[float, float], tuple[float, float, np.ndarray]] = {}

        def state(y: np.ndarray) -> tuple[float, float, np.ndarray]:
            """(s, s̈, joint torques) at the integrator's state y, cached per state."""
            key = (float(y[0]), float(y[1]))
            hit = memo.get(key)
            if hit is None:
                s = min(max(origin + direction * key[0], 0.0), 1.0)
                point = evaluate(s)
                sdd = acceleration_at_bound(point, joint, sign, limit, key[1])
                hit = (s, sdd, point.rows(sdd, key[1]))
                if len(memo) > 32:
                    memo.clear()
                memo[key] = hit
            return hit

        def rhs(t: float, y: np.ndarray) -> list[float]:
            return [y[1], direction * state(y)[1]]

        events: list[Callable] = []
        labels: list[tuple[str, int, float]] = []

        # A solve_ivp event is a callable carrying attributes (terminal, direction): no Callable type has them.
        def add(function: Any, label: tuple[str, int, float], crossing: int) -> None:
            function.terminal = True
            function.direction = crossing
            events.append(function)
            labels.append(label)

        for k in others:
            for bound_sign in (1.0, -1.0):
                add(
                    lambda t, y, k=k, b=bound_sign: limit[k] - b * state(y)[2][k],
                    ("torque", k, bound_sign),
                    -1,
                )
        # A segment starts where the previous one's event was located: on the zero of its function,
        # or an ulp before it. Armed both ways, that event would fire again in the first step, at
        # the start (a segment of no length, again and again): each fires only on leaving its side.
        def add_sign_change(function: Callable, key: tuple[str, int]) -> None:
            side = sides.get(key, 0.0)
            add(function if side == 0.0 else (lambda t, y: side * function(t, y)), (*key, 0.0), -1 if side else 0)

        add_sign_change(lambda t, y: evaluate(state(y)[0]).acceleration[joint], ("inertia", joint))
        for k in self.coulomb_joints:
            add_sign_change(lambda t, y, k=k: self._tangent(state(y)[0], k), ("coulomb", k))
        span = 1.0 - origin if direction == FORWARD else origin
        add(lambda t, y: y[0] - span, ("end", -1, 0.0), 1)
        if direction == FORWARD:
            add(lambda t, y: y[1], ("stall", -1, 0.0), -1)
        for name, function, crossing in extra_events:
            add((lambda f: lambda t, y: f(origin + direction * y[0], y[1]))(function), (name, -1, 0.0), crossing)

        result = solve_ivp(
            rhs,
            (t0, t0 + self.settings.max_time),
            y0,
            method="DOP853",
            rtol=self.settings.rtol,
            atol=self.settings.atol,
            events=events,
            dense_output=True,
        )
        if result.status == -1:
            s, sd = branch.to_s(result.y[0, -1]), result.y[1, -1]
            raise BranchStop("integration", float(s), float(sd), f"integration failed at s={s:.9g}: {result.message}")
        fired = [(times[0], i) for i, times in enumerate(result.t_events) if len(times)]
        if not fired:
            s, sd = branch.to_s(result.y[0, -1]), result.y[1, -1]
            raise BranchStop("integration", float(s), float(sd),
                             f"branch did not end within {self.settings.max_time} s")
        t_event, index = min(fired)
        y_event = np.asarray(result.y_events[index][0], dtype=float)
        if labels[index][0] == "end":
            y_event[0] = span  # land exactly on the end of the path
        return result.sol, float(t_event), y_event, labels[index]

    # ----------------------------------------------------------------- a whole branch
    def branch(
        self,
        start: tuple[float, float],
        direction: int,
        extra_events: list[tuple[str, Callable[[float, float], float], int]] | None = None,
        on_constraint_switch: Callable[[float, float, int, float, int], tuple[int, float]] | None = None,
        start_tolerance: float = 0.0,
    ) -> Branch:
        """Integrate from ``start`` = (s, ṡ) until s reaches the far end or an extra event fires.

        ``extra_events`` are (name, g(s, ṡ), crossing direction); a branch ends at the first
        zero of any of them. ``on_constraint_switch(s, ṡ, joint, bound_sign, direction)``
        decides what a torque event means; by default the paper's rule (:meth:`paper_switch`).
        A stop that is not an extra event or the end is stored in ``Branch.stop``.
        """
        extra_events = extra_events or []
        decide = on_constraint_switch or self.paper_switch
        s0, sd0 = start
        branch = Branch(direction, float(s0))
        t = 0.0
        y = np.array([0.0, sd0], dtype=float)
        try:
            joint, sign, _ = self.determining_joint(s0, sd0, direction, start_tolerance)
            branch.switches.append({"kind": "start", "s": s0, "path_velocity": sd0, "t": 0.0, "joint": joint,
                                    "sign": sign})
            crossed: dict[tuple[str, int], float] = {}
            while True:
                if len(branch.segments) >= self.settings.max_segments:
                    s = float(branch.to_s(y[0]))
                    raise BranchStop("segments", s, float(y[1]), f"more than {self.settings.max_segments} segments")
                sides = self._event_sides(float(branch.to_s(y[0])), joint, direction, crossed)
                sol, t_event, y_event, (kind, k, bound_sign) = self._segment(branch, t, y, joint, sign, extra_events,
                                                                             sides)
                # The function whose zero ended this segment has the other sign on the next one.
                crossed = {(kind, k): -sides[(kind, k)]} if (kind, k) in sides else {}
                branch.segments.append(Segment(sol, t, t_event, joint, sign))
                s, sd = float(branch.to_s(y_event[0])), float(y_event[1])
                zero_length = t_event - t <= 1e-12 * max(1.0, abs(t))
                t, y = t_event, y_event
                record = {"kind": kind, "s": s, "path_velocity": sd, "t": t}
                if kind == "torque":
                    if zero_length:
                        # Two constraints keep handing over to each other: both are at their
                        # bounds, so the admissible interval has closed.
                        raise BranchStop(
                            "mvc", s, sd, f"reached the maximum-velocity curve at s={s:.9g} (path speed {sd:.6g})"
                        )
                    joint, sign = decide(s, sd, k, bound_sign, direction)
                    record["kind"] = "constraint"
                elif kind == "inertia":
                    sign = -sign
                    record["kind"] = "inertia_sign"
                elif kind == "coulomb":
                    # Friction changed sign: step past the kink, then re-pick the tightest bound.
                    s_after = min(max(s + direction * 1e-12, 0.0), 1.0)
                    joint, sign, _ = self.determining_joint(s_after, sd, direction)
                elif kind == "stall":
                    raise BranchStop("stall", s, sd, f"came to rest at s={s:.9g} before the end")
                else:  # the end of the path, or one of the caller's events
                    branch.end_s, branch.end_time = s, t
                    branch.switches.append({**record, "joint": joint, "sign": sign})
                    break
                branch.switches.append({**record, "joint": joint, "sign": sign})
        except BranchStop as stop:
            branch.stop = stop
            branch.end_s, branch.end_time = stop.s, t
        branch.finalize()
        return branch

    def paper_switch(self, s: float, sd: float, joint: int, bound_sign: float, direction: int) -> tuple[int, float]:
        """Joint ``joint`` reached ``bound_sign`` × its limit: it becomes determining at that bound.

        Raises
        ------
        BranchStop
            'mvc' when that bound limits s̈ from the wrong side (the interval has closed).
        """
        point = self.evaluate(s)
        scale = float(np.max(np.abs(point.acceleration)))
        m = point.acceleration[joint]
        if abs(m) <= ZERO_INERTIA * scale or bound_sign * m * direction < 0.0:
            raise BranchStop("mvc", s, sd, f"reached the maximum-velocity curve at s={s:.9g} (path speed {sd:.6g})")
        return joint, bound_sign


def meets_branch(other: Branch):
    """Event g(s, ṡ) = ṡ − ṡ_other(s) inside the other branch's s-range (−1 outside)."""
    low, high = other.s_range

    def meet(s: float, sd: float) -> float:
        if s < low:
            return -1.0
        # Past the far end (an integration step may overshoot s = 1) compare with the end value,
        # so that the sign change inside the step is still seen and located.
        value = other.speed_at(min(s, high))
        return float(sd - value) if np.isfinite(value) else -1.0

    return meet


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
        from toppbench.methods.kernels import hermite_values

        values = hermite_values(self.s, self.b, self.slope_start, self.slope_end, s)
        return np.where((s >= self.s[0]) & (s <= self.s[-1]), values, np.nan)

    def speed_at(self, s: float) -> float:
        """ṡ at s (NaN outside the curve)."""
        if not self.s[0] <= s <= self.s[-1]:
            return math.nan
        if self.s.size < 2:
            return math.sqrt(max(float(self.b[0]), 0.0))
        from toppbench.methods.kernels import hermite

        # The compiled Hermite at one point (what b_at evaluates at each of its points).
        return math.sqrt(max(hermite(self.s, self.b, self.slope_start, self.slope_end, float(s)), 0.0))

    def slope_at(self, s) -> np.ndarray:
        """db/ds of the Hermite interpolant at s (inside the curve). Shape like ``np.atleast_1d(s)``.
        The NumPy form of :func:`toppbench.methods.kernels.hermite_slope` (its test oracle)."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        k = np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, self.s.size - 2)
        h = self.s[k + 1] - self.s[k]
        x = (s - self.s[k]) / h
        return ((6 * x * x - 6 * x) * self.b[k] / h + (3 * x * x - 4 * x + 1) * self.slope_start[k]
                + (6 * x - 6 * x * x) * self.b[k + 1] / h + (3 * x * x - 2 * x) * self.slope_end[k])

    def cut(self, s_from: float, s_to: float) -> KnotCurve:
        """The part on [s_from, s_to]; an end inside an interval gets the interpolant's b and slope
        (compiled: :func:`toppbench.methods.kernels.knot_curve_cut`)."""
        from toppbench.methods.kernels import knot_curve_cut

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
    switches: list[dict]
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


class CompiledIntegrator:
    """The compiled branch integrator over one :class:`toppbench.methods.phase_plane.PathTable`."""

    def __init__(self, problem: PathProblem, settings: IntegrationSettings, table: PathTable | None = None) -> None:
        self.problem = problem
        self.settings = settings
        self.table = table if table is not None else PathTable.build(problem)
        self.limit = np.ascontiguousarray(problem.constraint_limit, dtype=float)
        self.coulomb = np.asarray(problem.robot.coulomb_friction != 0.0, dtype=np.bool_)
        self.branches = 0

    def branch(self, start: tuple[float, float], direction: int, meet: KnotCurve | None = None,
               start_tolerance: float = 0.0, s_end: float | None = None) -> CompiledBranch:
        """Integrate from ``start`` = (s, ṡ) until the far end, the MVC, a stop, or meeting ``meet``.

        ``s_end`` (default: the path's end in ``direction``) is where the branch must end short of
        a point it cannot pass, a stop of the path (dq/ds = 0, where ṡ of a branch heading for
        it grows without bound); a branch that reaches it ends with the stop kind 'path stop'.
        """
        from toppbench.methods.kernels import EVENT_NAMES, STOP_NAMES, integrate_branch

        self.branches += 1
        table, settings = self.table, self.settings
        empty = np.zeros(0)
        curve = meet if meet is not None else KnotCurve(empty, empty, empty, empty)
        s0, sd0 = float(start[0]), float(start[1])
        path_end = 1.0 if direction == FORWARD else 0.0
        status, s, b, t, slope0, slope1, rows, signs, events = integrate_branch(
            table.breakpoints, table.mid, table.half, table.coefficients, table.moving_coefficient, table.rows,
            table.dof, self.limit, s0, sd0 * sd0, int(direction), float(start_tolerance), self.coulomb,
            curve.s, curve.b, curve.slope_start, curve.slope_end, settings.rtol, settings.atol, settings.max_step,
            settings.max_knots, settings.max_segments, path_end if s_end is None else float(s_end),
            settings.profile_tolerance)
        end_s, end_sd = float(s[-1]), float(math.sqrt(max(b[-1], 0.0)))
        switches = [{"kind": "start", "s": s0, "path_velocity": sd0, "t": 0.0,
                     "joint": int(rows[0]) if rows.size else -1, "sign": float(signs[0]) if signs.size else 0.0}]
        for kind, es, eb, row, sign in events:
            switches.append({"kind": EVENT_NAMES[int(kind)], "s": float(es), "path_velocity": math.sqrt(max(eb, 0.0)),
                             "joint": int(row), "sign": float(sign)})
        stop = None
        kind = STOP_NAMES[int(status)]
        if kind == "end" and s_end is not None and float(s_end) != path_end:
            kind = "path stop"
        if kind in ("end", "meet"):
            switches.append({"kind": kind, "s": end_s, "path_velocity": end_sd, "t": float(t[-1]),
                             "joint": int(rows[-1]) if rows.size else -1,
                             "sign": float(signs[-1]) if signs.size else 0.0})
        else:
            text = {"mvc": f"reached the maximum-velocity curve at s={end_s:.9g} (path speed {end_sd:.6g})",
                    "stall": f"came to rest at s={end_s:.9g} before the end",
                    "segments": f"more than {settings.max_segments} segments",
                    "knots": f"more than {settings.max_knots} integration steps",
                    "integration": f"integration failed at s={end_s:.9g}: step size underflow",
                    "path stop": f"reached s={end_s:.9g}, next to a stop of the path (dq/ds = 0)"}[kind]
            stop = BranchStop(kind, end_s, end_sd, text)
        if direction == BACKWARD:
            s, b, t = s[::-1], b[::-1], t[::-1]
            slope0, slope1 = slope1[::-1], slope0[::-1]
            rows, signs = rows[::-1], signs[::-1]
        # Contiguous arrays: the curve is passed back to the kernel as another branch's meet target.
        s, b, t, slope0, slope1 = (np.ascontiguousarray(v) for v in (s, b, t, slope0, slope1))
        return CompiledBranch(direction, s0, KnotCurve(s, b, slope0, slope1), t, rows, signs, switches, stop,
                              end_s, end_sd)


def warm_up() -> float:
    """Compile (or load from numba's on-disk cache) the engine's kernels; CPU seconds spent."""
    start = time.process_time()
    from toppbench.methods.kernels import (
        hermite_values,
        integrate_branch,
        knot_excess,
        mvc_of_blocks,
        read_only,
        switch_values,
        table_blocks,
        table_points,
    )

    table = _toy_table()
    limit = np.array([1.0])
    empty = np.zeros(0)
    integrate_branch(table.breakpoints, table.mid, table.half, table.coefficients, table.moving_coefficient,
                     table.rows, table.dof, limit, 0.0, 0.0, FORWARD, 0.0, np.zeros(1, dtype=np.bool_), empty, empty,
                     empty, empty, 1e-9, 1e-10, 0.1, 1000, 10, 1.0, 1e-8)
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
    from toppbench.methods.kernels import chebyshev_apply, crawl_gaps

    crawl_gaps(*(read_only(v) for v in (*np.ones((5, 1, 1)), limit, np.ones(1))))  # as the presolve calls it
    # The table build's transforms, with its cached read-only matrices (their memory order as made).
    inverse, basis, _ = chebyshev_matrices(TABLE_DEGREE, ChebyshevDynamics.PROBES)
    for matrix in (inverse, basis):
        chebyshev_apply(matrix, np.ones((1, matrix.shape[1], 1)))
    law = KnotCurve(np.array([0.0, 1.0]), np.array([1.0, 1.0]), np.zeros(1), np.zeros(1)).profile().time_law()
    law.sample(np.array([0.25 * law.duration]))  # as the verifier samples it (hermite_half_times from Python)
    from toppbench.methods.kernels import point_bounds

    point_bounds(np.zeros((6, 1)), limit, 0.0)  # the presolve's screen of the boundary states
    grid = np.linspace(0.0, 1.0, PathTable.GRID_CACHE_SIZE)  # the switching-point search's screened Δ
    table.screened_switch_function(grid, limit, table.mvc(grid, limit), 4.0)
    KnotCurve(np.array([0.0, 1.0]), np.array([0.0, 1.0]), np.ones(1), np.ones(1)).cut(0.25, 0.75)  # knot_curve_cut
    from toppbench.methods import singular_kernels as singular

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


def choose_integrator(problem: PathProblem, engine: str = "compiled", rtol: float | None = None,
                      atol: float | None = None) -> tuple[PhaseIntegrator | CompiledIntegrator, bool]:
    """The integrator a switching method runs on, and whether it is the SciPy oracle.

    The compiled engine is the method; the SciPy one (``engine = "numpy"``) is its test oracle,
    also used where the path has no table (not piecewise smooth: it evaluates exactly). The
    compiled engine's steps are bounded by two controls: its Dormand–Prince tolerances (1e-10,
    1e-11: the knots' b and t, to well under the 1e-9 its durations are compared at) and the
    profile's own error between the knots (``IntegrationSettings.profile_tolerance``, estimated
    at each step's middle), which is what the verifier measures.
    """
    oracle = engine == "numpy"
    default_rtol, default_atol = (1e-11, 1e-12) if oracle else (1e-10, 1e-11)
    settings = IntegrationSettings(rtol=default_rtol if rtol is None else rtol,
                                   atol=default_atol if atol is None else atol)
    try:
        return (PhaseIntegrator(problem, settings) if oracle else CompiledIntegrator(problem, settings)), oracle
    except ValueError:  # no table for this path
        return PhaseIntegrator(problem, IntegrationSettings()), True


ENGINE_OPTIONS = (
    Option("engine", OptionKind.CHOICE, "compiled", "the integrator: compiled, or numpy (the SciPy test oracle)",
           choices=("compiled", "numpy")),
    Option("rtol", OptionKind.NUMBER, None, "Dormand–Prince relative tolerance (1e-10; 1e-11 for the oracle)",
           maximum=1e-2, above=0.0),
    Option("atol", OptionKind.NUMBER, None, "Dormand–Prince absolute tolerance (1e-11; 1e-12 for the oracle)",
           maximum=1e-2, above=0.0),
    Option("profile_tolerance", OptionKind.NUMBER, 1e-7, "the oracle's constant-s̈ profile: relative torque error "
           "allowed between its knots", maximum=0.1, above=0.0),
    Option("max_profile_knots", OptionKind.INTEGER, 1_000_000, "the oracle's constant-s̈ profile: most knots",
           minimum=16, maximum=10_000_000),
)
"""The options of the switching methods' engine (:func:`engine_for`) and profile assembly."""


def engine_for(problem: PathProblem, options) -> tuple[PhaseIntegrator | CompiledIntegrator, bool, Feasibility]:
    """:func:`choose_integrator` from a method's options (``engine``, ``rtol``, ``atol``), and
    the feasibility presolve on the engine's own table: one batch of Pinocchio calls for both."""
    from toppbench.methods.feasibility import check_feasibility

    integrator, oracle = choose_integrator(problem, options.get("engine", "compiled"), options.get("rtol", None),
                                           options.get("atol", None))
    table = integrator.table if isinstance(integrator, CompiledIntegrator) else None  # not oracle
    return integrator, oracle, check_feasibility(problem, table=table)
