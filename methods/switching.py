"""The switching method of Kulakov et al. (2007), faithful to the paper (name ``switching``).

The paper's algorithm (section 3, second branch), with I = s in [0, 1]:

1. the path q(s) is given (a :class:`toppbench.robots.path.Path`);
2. the n path-projected equations (9) come from :meth:`robots.problem.PathProblem.path_dynamics`;
3. the determining joint at each end is the one whose equation, with its force at the bound,
   gives the smallest |s̈|;
4. its force sign comes from (18) at the start and (19) at the end;
5. the determining equation is integrated FORWARD in time from (s, ṡ) = (0, 0) and BACKWARD
   in time from (1, 0) with an event-locating integrator (SciPy ``solve_ivp``, DOP853). During
   integration another joint's force reaching its bound makes that joint determining, and a
   zero crossing of the determining joint's m_j(s) flips the sign of its force;
6. the switching point is the intersection of the two phase curves, and
   T = (t_0 − t_b) + (τ_e − τ_0);
7. the branches, the moments the determining joint changed and the joint indices are
   recorded in ``Solution.details``.

Readings we had to choose where the paper is silent or ambiguous:

* Determining joint (step 3). The paper evaluates ``(Q_jmax − R_j)/M_j`` with the unsigned
  bound. We give each candidate's force the sign the paper prescribes in step 4 (eq. 18 at the
  start, eq. 19 at the end), so that "smallest |s̈|" selects the tightest bound: the largest
  admissible acceleration at the start and the largest admissible deceleration at the end.
  Joints with m_j = 0 there (the path does not move them to first order) cannot determine s̈
  and are skipped. Viscous and Coulomb terms are included when the start speed is not zero.
* Eq. (19) is written with ``M_j(I_b)``; we read it as ``M_i(I_e)``, the inertia term of the
  determining joint at the END, since the sign must hold where the backward integration starts.
* A change of the determining joint: the new joint's force is held at the bound it reached.
  If that bound limits s̈ from the wrong side (a lower bound on the forward branch, an upper
  bound on the backward one) the admissible interval of s̈ has closed: the branch has reached
  the maximum-velocity curve, where the paper's single switch cannot be right. The method then
  returns ``failed`` with the s where that happened.
* The switching point is the FIRST intersection: the forward branch is integrated with an
  event on ``ṡ − ṡ_backward(s)`` and stops there.
* Non-zero boundary speeds (not in the paper) start the branches at (0, ṡ_start) and
  (1, ṡ_end). Coulomb friction (not in the paper) makes the equations discontinuous where a
  joint's dq/ds changes sign; integration restarts there.

The returned profile samples the integrated branches densely (per integration step, refined
until the constant-s̈-per-interval time law changes joint torques by less than
``profile_tolerance`` of their limits between samples), so the verifier judges the integrated
curves, not a coarse approximation.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from toppbench.methods.base import MethodOptions, register
from toppbench.methods.feasibility import check_feasibility, infeasible_solution, unreachable_boundary
from toppbench.methods.phase_plane import ZERO_INERTIA, ChebyshevDynamics, PointEvaluator
from toppbench.methods.solution import PhaseProfile, Solution, Status
from toppbench.robots.problem import PathProblem

FORWARD = 1
BACKWARD = -1


class BranchStop(Exception):
    """A branch cannot go on: ``kind`` is 'mvc', 'stall', 'integration' or 'segments'."""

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

    solution: object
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
            f = lambda t: float(segment.solution(t)[0]) - distance  # noqa: E731
            f_a, f_b = f(t_a), f(t_b)
            if f_a >= 0.0:
                return segment, t_a
            if f_b <= 0.0:
                return segment, t_b
            return segment, brentq(f, t_a, t_b, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
        return None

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


class PhaseIntegrator:
    """Integrates one determining equation of (9) at a time, with event location.

    This is the machinery of the paper's step 5, shared with ``switching-robust``.
    """

    def __init__(self, problem: PathProblem, settings: IntegrationSettings) -> None:
        self.problem = problem
        self.settings = settings
        self.interpolation = None
        waypoints = getattr(problem.path, "waypoints", None)
        if settings.interpolate and waypoints is not None:
            try:
                self.interpolation = ChebyshevDynamics(problem, np.linspace(0.0, 1.0, len(waypoints)))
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
        lower, upper, lower_joint, upper_joint = point.acceleration_bounds(self.limit, path_velocity)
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
            sign = float(np.sign(point.inertia[joint]))
            return joint, sign, upper
        joint = lower_joint
        sign = -float(np.sign(point.inertia[joint]))
        return joint, sign, lower

    # ----------------------------------------------------------------- one segment
    def _segment(
        self,
        branch: Branch,
        t0: float,
        y0: np.ndarray,
        joint: int,
        sign: float,
        extra_events: list[tuple[str, Callable[[float, float], float], int]],
    ):
        """Integrate with ``joint`` held at ``sign`` × its limit until the first event.

        The state is (distance from the branch's origin, ṡ); d distance/dt = ṡ and
        dṡ/dt = direction × s̈ in the branch's own time.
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
                sdd = point.acceleration_at_bound(joint, sign, limit, key[1])
                hit = (s, sdd, point.torque(sdd, key[1]))
                if len(memo) > 32:
                    memo.clear()
                memo[key] = hit
            return hit

        def rhs(t: float, y: np.ndarray) -> list[float]:
            return [y[1], direction * state(y)[1]]

        events: list[Callable] = []
        labels: list[tuple[str, int, float]] = []

        def add(function: Callable, label: tuple[str, int, float], crossing: int) -> None:
            function.terminal = True
            function.direction = crossing
            events.append(function)
            labels.append(label)

        for k in others:
            for bound_sign in (1.0, -1.0):
                add(
                    (lambda k, b: lambda t, y: limit[k] - b * state(y)[2][k])(k, bound_sign),
                    ("torque", k, bound_sign),
                    -1,
                )
        add(lambda t, y: evaluate(state(y)[0]).inertia[joint], ("inertia", joint, 0.0), 0)
        for k in self.coulomb_joints:
            add(
                (lambda k: lambda t, y: float(self.problem.path.dq_ds(np.array([state(y)[0]]))[0, k]))(k),
                ("coulomb", k, 0.0),
                0,
            )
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
            raise BranchStop("integration", float(s), float(sd), f"branch did not end within {self.settings.max_time} s")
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
            branch.switches.append({"kind": "start", "s": s0, "path_velocity": sd0, "t": 0.0, "joint": joint, "sign": sign})
            while True:
                if len(branch.segments) >= self.settings.max_segments:
                    s = float(branch.to_s(y[0]))
                    raise BranchStop("segments", s, float(y[1]), f"more than {self.settings.max_segments} segments")
                sol, t_event, y_event, (kind, k, bound_sign) = self._segment(branch, t, y, joint, sign, extra_events)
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
        scale = float(np.max(np.abs(point.inertia)))
        m = point.inertia[joint]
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


# --------------------------------------------------------------------------- the profile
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
        edge_weight = np.max(np.abs(problem.path_constraints(edge_s).inertia) / problem.constraint_limit, axis=1)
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


@dataclass(frozen=True)
class CurvePiece:
    """A stretch of profile given by samples rather than by an integrated branch (e.g. a slide
    along a joint-velocity cap). ``s`` increasing, shape (K,); ``path_velocity`` shape (K,)."""

    s: np.ndarray
    path_velocity: np.ndarray
    label: str

    @property
    def duration(self) -> float:
        return PhaseProfile(self.s, self.path_velocity).time_law().duration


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
    s, sd = np.concatenate(s_parts), np.concatenate(sd_parts)
    # Segment ends and switching points appear twice; keep strictly increasing s.
    keep = np.concatenate(([True], np.diff(s) > 0.0))
    s, sd = s[keep], np.maximum(sd[keep], 0.0)
    s[0], s[-1] = max(s[0], 0.0), min(s[-1], 1.0)
    return PhaseProfile(s, sd), worst


def _joint_intervals(problem: PathProblem, branch: Branch, t_from: float, t_to: float) -> list[dict]:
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


# --------------------------------------------------------------------------- the method
@register("switching")
class SwitchingMethod:
    """Kulakov et al. (2007), faithful: one switch between a forward and a backward branch.

    Options (``MethodOptions.extra``): ``rtol`` (1e-11), ``atol`` (1e-12),
    ``profile_tolerance`` (1e-7, relative torque change allowed within one profile interval),
    ``max_profile_knots`` (1 000 000). ``grid`` is ignored.
    """

    name = "switching"
    uses_grid = False

    def solve(self, problem: PathProblem, options: MethodOptions) -> Solution:
        setup_start = time.process_time()
        if problem.robot.has_kinematic_limits:
            return Solution(Status.UNSUPPORTED, "the paper's method bounds joint torques only; use switching-robust "
                            "for joint velocity or acceleration limits")
        feasibility = check_feasibility(problem)
        if not feasibility.feasible:
            return infeasible_solution(feasibility, time.process_time() - setup_start)
        settings = IntegrationSettings(rtol=options.get("rtol", 1e-11), atol=options.get("atol", 1e-12))
        integrator = PhaseIntegrator(problem, settings)
        setup_s = time.process_time() - setup_start
        start = time.process_time()
        solution = self._solve(problem, integrator, options)
        solve_s = time.process_time() - start
        return Solution(
            solution.status,
            solution.message,
            solution.profile,
            setup_s=setup_s,
            solve_s=solve_s,
            details={**solution.details, "dynamics_evaluations": integrator.evaluate.evaluations},
        )

    def _solve(self, problem: PathProblem, integrator: PhaseIntegrator, options: MethodOptions) -> Solution:
        backward = integrator.branch((1.0, problem.end_path_speed), BACKWARD)
        details: dict = {"backward_switches": backward.switches}
        if backward.stop is not None and backward.stop.kind != "mvc":
            return Solution(Status.FAILED, f"backward branch: {backward.stop}", details=details)
        if backward.stop is not None and backward.s_range[0] >= 1.0 - 1e-12:
            return Solution(Status.INFEASIBLE, f"end path speed is above the maximum-velocity curve: {backward.stop}", details=details)
        s_low = backward.s_range[0]

        forward = integrator.branch((0.0, problem.start_path_speed), FORWARD, extra_events=[("meet", meets_branch(backward), 1)])
        details["forward_switches"] = forward.switches
        if forward.stop is not None:
            if forward.stop.kind == "mvc" and not forward.segments:
                return Solution(Status.INFEASIBLE, f"start path speed is above the maximum-velocity curve: {forward.stop}", details=details)
            return Solution(Status.FAILED, f"forward branch {forward.stop}", details=details)
        last = forward.switches[-1]
        if last["kind"] != "meet":
            unreachable = unreachable_boundary(problem, backward.speed_at(0.0) if backward.stop is None else math.nan,
                                               forward.speed_at(1.0))
            if unreachable is not None:
                return infeasible_solution(unreachable)
            return Solution(Status.FAILED, f"forward branch reached s=1 without meeting the backward branch", details=details)
        s_meet, sd_meet = last["s"], last["path_velocity"]
        if backward.stop is not None and s_meet <= s_low + 1e-9:
            return Solution(Status.FAILED, f"backward branch {backward.stop}", details=details)
        backward_time = self._time_to_go(backward, s_meet)
        profile_tolerance = float(options.get("profile_tolerance", 1e-7))
        max_knots = int(options.get("max_profile_knots", 1_000_000))
        profile, error = assemble_profile(
            problem, [(forward, 0.0, forward.end_time), (backward, 0.0, backward_time)], profile_tolerance, max_knots
        )
        integrated = forward.end_time + backward_time
        details.update(
            {
                "switching_point": {"s": s_meet, "path_velocity": sd_meet},
                "integrated_duration": integrated,
                "time_law_duration": profile.time_law().duration,
                "profile_knots": int(profile.s.size),
                "profile_error_estimate": error,
                "determining_joint": _joint_intervals(problem, forward, 0.0, forward.end_time)
                + _joint_intervals(problem, backward, 0.0, backward_time)[::-1],
                "switch_count": sum(1 for w in forward.switches + backward.switches if w["kind"] in ("constraint", "inertia_sign"))
                + 1,
            }
        )
        return Solution(Status.OK, "", profile, details=details)

    @staticmethod
    def _time_to_go(backward: Branch, s: float) -> float:
        """Backward-branch time τ at which it passes path position s."""
        found = backward.time_at(s)
        return backward.end_time if found is None else float(found[1])
