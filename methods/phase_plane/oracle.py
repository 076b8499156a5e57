"""The SciPy integrator (``solve_ivp``, in time, DOP853): the test oracle of the compiled engine.

Imported by the tests only.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from typing import TYPE_CHECKING, Any, overload

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from toppbench.methods.phase_plane.integrator import (
    BACKWARD,
    FORWARD,
    JUNCTION_GAP,
    BranchEvent,
    BranchStop,
    EventKind,
    IntegrationSettings,
    StopKind,
)
from toppbench.methods.phase_plane.rows import (
    ZERO_INERTIA,
    PointEvaluator,
    RowCoefficients,
    acceleration_at_bound,
    acceleration_bounds,
)
from toppbench.methods.phase_plane.table import ChebyshevDynamics, path_pieces
from toppbench.methods.phase_plane.velocity_cap import CurvePiece
from toppbench.methods.solution import ACCEPTED_VIOLATION, PhaseProfile

if TYPE_CHECKING:
    from scipy.integrate import OdeSolution

from toppbench.robots.problem import PathProblem


class _Stopped(Exception):
    """Raised inside :meth:`PhaseIntegrator.branch` where the branch cannot go on; ``stop`` says
    where and why (the branch's :class:`BranchStop`)."""

    def __init__(self, stop: BranchStop) -> None:
        super().__init__(stop.message)
        self.stop = stop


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
    events: list[BranchEvent] = field(default_factory=list)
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
        _Stopped
            with stop kind MVC if the admissible interval of s̈ is empty here.
        """
        point = self.evaluate(s)
        lower, upper, lower_joint, upper_joint = acceleration_bounds(point, self.limit, path_velocity)
        closed = not (np.isfinite(lower) or np.isfinite(upper)) or lower == np.inf or upper == -np.inf
        if closed or lower > upper + tolerance * max(1.0, abs(upper), abs(lower)):
            raise _Stopped(BranchStop(
                StopKind.MVC,
                s,
                path_velocity,
                f"reached the maximum-velocity curve at s={s:.9g} (path speed {path_velocity:.6g})",
            ))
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
            raise _Stopped(BranchStop(StopKind.INTEGRATION, float(s), float(sd),
                                      f"integration failed at s={s:.9g}: {result.message}"))
        fired = [(times[0], i) for i, times in enumerate(result.t_events) if len(times)]
        if not fired:
            s, sd = branch.to_s(result.y[0, -1]), result.y[1, -1]
            raise _Stopped(BranchStop(StopKind.INTEGRATION, float(s), float(sd),
                             f"branch did not end within {self.settings.max_time} s"))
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
            branch.events.append(BranchEvent(EventKind.START, s0, sd0, joint, sign, t=0.0))
            crossed: dict[tuple[str, int], float] = {}
            while True:
                if len(branch.segments) >= self.settings.max_segments:
                    s = float(branch.to_s(y[0]))
                    raise _Stopped(BranchStop(StopKind.SEGMENTS, s, float(y[1]),
                                              f"more than {self.settings.max_segments} segments"))
                sides = self._event_sides(float(branch.to_s(y[0])), joint, direction, crossed)
                sol, t_event, y_event, (kind, k, bound_sign) = self._segment(branch, t, y, joint, sign, extra_events,
                                                                             sides)
                # The function whose zero ended this segment has the other sign on the next one.
                crossed = {(kind, k): -sides[(kind, k)]} if (kind, k) in sides else {}
                branch.segments.append(Segment(sol, t, t_event, joint, sign))
                s, sd = float(branch.to_s(y_event[0])), float(y_event[1])
                zero_length = t_event - t <= 1e-12 * max(1.0, abs(t))
                t, y = t_event, y_event
                record = kind
                if kind == "torque":
                    if zero_length:
                        # Two constraints keep handing over to each other: both are at their
                        # bounds, so the admissible interval has closed.
                        raise _Stopped(BranchStop(StopKind.MVC, s, sd, f"reached the maximum-velocity curve at "
                                                  f"s={s:.9g} (path speed {sd:.6g})"))
                    joint, sign = decide(s, sd, k, bound_sign, direction)
                    record = EventKind.CONSTRAINT.value
                elif kind == "inertia":
                    sign = -sign
                    record = EventKind.INERTIA_SIGN.value
                elif kind == "coulomb":
                    # Friction changed sign: step past the kink, then re-pick the tightest bound.
                    s_after = min(max(s + direction * 1e-12, 0.0), 1.0)
                    joint, sign, _ = self.determining_joint(s_after, sd, direction)
                elif kind == "stall":
                    raise _Stopped(BranchStop(StopKind.STALL, s, sd, f"came to rest at s={s:.9g} before the end"))
                else:  # the end of the path, or one of the caller's events
                    branch.end_s, branch.end_time = s, t
                    branch.events.append(BranchEvent(EventKind(record), s, sd, joint, sign, t=t))
                    break
                branch.events.append(BranchEvent(EventKind(record), s, sd, joint, sign, t=t))
        except _Stopped as stopped:
            branch.stop = stopped.stop
            branch.end_s, branch.end_time = stopped.stop.s, t
        branch.finalize()
        return branch

    def paper_switch(self, s: float, sd: float, joint: int, bound_sign: float, direction: int) -> tuple[int, float]:
        """Joint ``joint`` reached ``bound_sign`` × its limit: it becomes determining at that bound.

        Raises
        ------
        _Stopped
            with stop kind MVC when that bound limits s̈ from the wrong side (the interval has
            closed).
        """
        point = self.evaluate(s)
        scale = float(np.max(np.abs(point.acceleration)))
        m = point.acceleration[joint]
        if abs(m) <= ZERO_INERTIA * scale or bound_sign * m * direction < 0.0:
            raise _Stopped(BranchStop(StopKind.MVC, s, sd,
                                      f"reached the maximum-velocity curve at s={s:.9g} (path speed {sd:.6g})"))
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



def _cut_steps(edges: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Times that cut step i of ``edges`` into ``counts[i]`` equal pieces, and each time's step."""
    step = np.repeat(np.arange(edges.size - 1), counts)
    first = np.concatenate(([0], np.cumsum(counts)[:-1]))
    fraction = (np.arange(step.size) - np.repeat(first, counts)) / np.repeat(counts, counts)
    times = edges[step] + (edges[step + 1] - edges[step]) * fraction
    return np.concatenate((times, edges[-1:])), np.concatenate((step, [edges.size - 2]))


@dataclass(frozen=True)
class _Samples:
    """Samples of one segment in branch order: distance, ṡ, the step of each, and s."""

    distance: np.ndarray
    path_velocity: np.ndarray
    step: np.ndarray
    s: np.ndarray


def _samples(branch: Branch, segment: Segment, times: np.ndarray, step: np.ndarray) -> _Samples:
    """Segment samples at ``times`` as consistent (s, ṡ) pairs.

    s is rounded to a double; ṡ is moved to that rounded s along the curve
    (ṡ² changes by d(ṡ²)/d(distance) × the rounding), so that neighbouring pairs stay
    consistent even where the knots are closer than the spacing of doubles near s = 1.
    Samples whose rounded s repeats the previous one are dropped.
    """
    distance, sd = np.asarray(segment.solution(times))
    s = branch.to_s(distance)
    keep = np.concatenate(([True], np.diff(s) * branch.direction > 0.0))
    distance, sd, step, s = distance[keep], sd[keep], step[keep], s[keep]
    if s.size > 1:
        rounding = branch.direction * (s - branch.origin) - distance
        slope = np.gradient(sd**2, distance)
        sd = np.sqrt(np.maximum(sd**2 + slope * rounding, 0.0))
    return _Samples(distance, sd, step, s)


def _interval_error(problem: PathProblem, samples: _Samples, step_weight: np.ndarray) -> np.ndarray:
    """Estimated relative torque error of each constant-s̈ interval between samples.

    Between two samples the time law replaces s̈(s) by its mean, which moves joint k's torque
    by up to ``|m_k| |Δs̈| / 2``; relative to the limit that is ``w |Δs̈| / 2`` with
    ``w = max_k |m_k| / τmax_k`` (taken per integration step).
    """
    # The same pairs the time law will use: rounded s, corrected ṡ.
    accel = np.diff(samples.path_velocity**2) / (2.0 * np.diff(samples.s))
    jump = np.abs(np.diff(accel))
    if not jump.size:
        return np.zeros(accel.size)
    change = np.concatenate(([jump[0]], np.maximum(jump[:-1], jump[1:]), [jump[-1]]))
    return step_weight[samples.step[:-1]] * change / 2.0


def _branch_samples(
    problem: PathProblem, branch: Branch, t_from: float, t_to: float, tolerance: float, max_knots: int
) -> tuple[list[np.ndarray], list[np.ndarray], float]:
    """Dense (s, ṡ) samples of each segment of ``branch`` between branch times t_from and t_to.

    Knots are placed so that the constant-s̈ time law moves no joint torque by more than
    ``tolerance`` of its limit (see :func:`_interval_error`); the error of an interval falls
    like its length, so a step whose error is E with k pieces gets ``k E / tolerance`` pieces.
    When that needs more than ``max_knots`` samples the tolerance is relaxed evenly.
    Returns per-segment s and ṡ arrays (in branch order) and the largest remaining error estimate.
    """
    probe = 8
    plans = []
    for segment in branch.segments:
        if segment.t_start >= t_to:
            break
        if segment.t_end <= t_from:
            continue
        edges = segment.steps(t_from, t_to)
        edge_s = np.clip(branch.to_s(np.asarray(segment.solution(edges))[0]), 0.0, 1.0)
        edge_weight = np.max(np.abs(RowCoefficients.of(problem.path_constraints(edge_s)).acceleration)
                             / problem.constraint_limit, axis=1)
        step_weight = np.maximum(edge_weight[:-1], edge_weight[1:])
        counts = np.full(edges.size - 1, probe)
        samples = _samples(branch, segment, *_cut_steps(edges, counts))
        error = _interval_error(problem, samples, step_weight) if samples.s.size > 1 else np.zeros(0)
        per_step = np.zeros(counts.size)
        np.maximum.at(per_step, samples.step[:-1], error)
        plans.append((segment, edges, step_weight, per_step * probe))
    needed = sum(float(np.sum(np.maximum(e / tolerance, 2.0))) for *_, e in plans)
    effective = tolerance * max(1.0, needed / max_knots)
    s_parts, sd_parts, worst = [], [], 0.0
    for segment, edges, step_weight, error_per_piece in plans:
        counts = np.maximum(np.ceil(error_per_piece / effective), 2).astype(int)
        samples = _samples(branch, segment, *_cut_steps(edges, counts))
        if samples.s.size > 1:
            worst = max(worst, float(np.max(_interval_error(problem, samples, step_weight), initial=0.0)))
        s_parts.append(samples.s)
        sd_parts.append(samples.path_velocity)
    return s_parts, sd_parts, worst


def _join_parts(s_parts: list[np.ndarray], sd_parts: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Parts listed in path order (each increasing in s) as one increasing profile: the samples
    of a part that fall within JUNCTION_GAP of (or before) the end of the parts before it are dropped."""
    s_out, sd_out, last = [], [], -np.inf
    for s, sd in zip(s_parts, sd_parts):
        keep = s > last + (JUNCTION_GAP if np.isfinite(last) else 0.0)
        if np.any(keep):
            s_out.append(s[keep])
            sd_out.append(sd[keep])
            last = float(s[keep][-1])
    return np.concatenate(s_out), np.concatenate(sd_out)



def assemble_profile(
    problem: PathProblem, pieces: list, tolerance: float, max_knots: int
) -> tuple[PhaseProfile, float]:
    """One increasing profile from pieces listed in path order.

    A piece is (branch, t_from, t_to), the stretch of branch time it contributes (forward pieces
    run with s, backward pieces against it and are reversed), or a :class:`CurvePiece`. Returns
    the profile and the largest remaining estimate of the constant-s̈ error (see
    :func:`_branch_samples`).
    """
    s_parts, sd_parts, worst = [], [], 0.0
    budget = max(max_knots // max(len(pieces), 1), 16)
    for piece in pieces:
        if isinstance(piece, CurvePiece):
            s_parts.append(piece.s)
            sd_parts.append(piece.path_velocity)
            continue
        branch, t_from, t_to = piece
        s_list, sd_list, error = _branch_samples(problem, branch, t_from, t_to, tolerance, budget)
        worst = max(worst, error)
        if branch.direction == BACKWARD:
            s_list, sd_list = [part[::-1] for part in s_list[::-1]], [part[::-1] for part in sd_list[::-1]]
        s_parts += s_list
        sd_parts += sd_list
    s, sd = _join_parts(s_parts, sd_parts)
    sd = np.maximum(sd, 0.0)
    s[0], s[-1] = max(s[0], 0.0), min(s[-1], 1.0)
    return PhaseProfile(s, sd), worst


def joint_intervals(problem: PathProblem, branch: Branch, t_from: float, t_to: float) -> list[dict]:
    """The determining joint along the used part [t_from, t_to] of a branch, as s intervals."""
    names = problem.constraint_names
    rows = []
    for segment in branch.segments:
        if segment.t_start >= t_to:
            break
        if segment.t_end <= t_from:
            continue
        ends = np.asarray(segment.solution([max(segment.t_start, t_from), min(segment.t_end, t_to)]))[0]
        s_a, s_b = (float(v) for v in branch.to_s(ends))
        rows.append(
            {
                "s_from": min(s_a, s_b),
                "s_to": max(s_a, s_b),
                "joint": names[segment.joint],
                "joint_index": segment.joint,
                "sign": segment.sign,
                "branch": "forward" if branch.direction == FORWARD else "backward",
            }
        )
    return rows


SELF_CHECK_SAMPLES = 4000
SELF_CHECK_TOLERANCE = ACCEPTED_VIOLATION
"""A profile whose own check finds a larger relative excess is not called ``ok``: the verifier's
default, so that the method's word and the verifier's agree (a real answer is far inside it, an
assembly error far outside)."""


def self_check(problem: PathProblem, profile) -> tuple[float, float, str]:
    """The largest relative excess of any constraint row over its bound on the profile's own
    time law, at both ends of SELF_CHECK_SAMPLES intervals spread over the profile, with the
    method's path coefficients (not the verifier's inverse dynamics): (excess, s, row name)."""
    law = profile.time_law()
    count = law.path_acceleration.size
    index = np.unique(np.linspace(0, count - 1, min(SELF_CHECK_SAMPLES, count)).astype(int))
    limit = problem.constraint_limit
    worst, where, name = 0.0, 0.0, ""
    for end in (0, 1):
        s = law.s[index + end]
        rows = problem.path_constraints(s)
        sd = law.path_velocity[index + end]
        sdd = law.path_acceleration[index]
        torque = rows.torque(sdd, sd)
        excess = np.max(np.abs(torque) / limit - 1.0, axis=1)
        k = int(np.argmax(excess))
        if excess[k] > worst:
            worst, where = float(excess[k]), float(s[k])
            name = problem.constraint_names[int(np.argmax(np.abs(torque[k]) / limit))]
    return worst, where, name
