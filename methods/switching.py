"""The switching method of Kulakov et al. (2007), faithful to the paper (name ``switching``).

The paper's algorithm (section 3, second branch), with I = s in [0, 1]:

1. the path q(s) is given (a :class:`robots.path.Path`);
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

from methods.base import MethodOptions, register
from methods.phase_plane import ZERO_INERTIA, PointEvaluator
from methods.solution import PhaseProfile, Solution, Status
from robots.problem import PathProblem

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

    ``solution`` is SciPy's dense output of (s, ṡ) over [t_start, t_end] in the branch's own
    time (forward time, or time-to-go for the backward branch).
    """

    solution: object
    t_start: float
    t_end: float
    joint: int
    sign: float


@dataclass
class Branch:
    """A forward or backward phase curve made of segments."""

    direction: int
    segments: list[Segment] = field(default_factory=list)
    switches: list[dict] = field(default_factory=list)
    end_s: float = math.nan
    end_time: float = math.nan
    stop: BranchStop | None = None
    _step_s: list[np.ndarray] = field(default_factory=list)

    def state(self, t: float) -> np.ndarray:
        for segment in self.segments:
            if t <= segment.t_end:
                return segment.solution(t)
        return self.segments[-1].solution(self.segments[-1].t_end)

    def finalize(self) -> None:
        """Record s at every integration step, for :meth:`speed_at`."""
        self._step_s = [np.asarray(seg.solution(self._steps(seg)))[0] for seg in self.segments]

    @staticmethod
    def _steps(segment: Segment) -> np.ndarray:
        ts = np.asarray(segment.solution.ts)
        inside = ts[(ts > segment.t_start) & (ts < segment.t_end)]
        return np.concatenate(([segment.t_start], inside, [segment.t_end]))

    @property
    def s_range(self) -> tuple[float, float]:
        values = np.concatenate(self._step_s)
        return float(values.min()), float(values.max())

    def speed_at(self, s: float) -> float:
        """ṡ of this branch at path position s (the branch is monotone in s), NaN outside it."""
        for segment, step_s in zip(self.segments, self._step_s):
            low, high = min(step_s[0], step_s[-1]), max(step_s[0], step_s[-1])
            if not low <= s <= high:
                continue
            steps = self._steps(segment)
            ordered = step_s if step_s[-1] >= step_s[0] else step_s[::-1]
            index = int(np.clip(np.searchsorted(ordered, s), 1, len(ordered) - 1))
            if step_s[-1] < step_s[0]:
                index = len(step_s) - index
                t_a, t_b = steps[index - 1], steps[index]
            else:
                t_a, t_b = steps[index - 1], steps[index]
            f = lambda t: float(segment.solution(t)[0]) - s  # noqa: E731
            f_a, f_b = f(t_a), f(t_b)
            if f_a == 0.0:
                return float(segment.solution(t_a)[1])
            if f_b == 0.0 or f_a * f_b > 0.0:
                return float(segment.solution(t_b)[1])
            t = brentq(f, t_a, t_b, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
            return float(segment.solution(t)[1])
        return math.nan


@dataclass(frozen=True)
class IntegrationSettings:
    rtol: float = 1e-11
    atol: float = 1e-12
    max_segments: int = 500
    max_time: float = 1e4


class PhaseIntegrator:
    """Integrates one determining equation of (9) at a time, with event location.

    This is the machinery of the paper's step 5, shared with ``switching-robust``.
    """

    def __init__(self, problem: PathProblem, settings: IntegrationSettings) -> None:
        self.problem = problem
        self.settings = settings
        self.evaluate = PointEvaluator(problem)
        self.limit = problem.torque_limit
        robot = problem.robot
        self.coulomb_joints = [j for j in range(problem.dof) if robot.coulomb_friction[j] != 0.0]

    # ----------------------------------------------------------------- determining joint
    def determining_joint(self, s: float, path_velocity: float, direction: int) -> tuple[int, float, float]:
        """The paper's step 3-4 at (s, ṡ): (joint, force sign, s̈) for the given direction.

        Forward: every joint's force at the sign of eq. (18), ``sign(m_j)``; backward: at the
        sign of eq. (19), ``−sign(m_j)``. The determining joint gives the smallest |s̈|.

        Raises
        ------
        BranchStop
            'mvc' if the admissible interval of s̈ is empty here.
        """
        point = self.evaluate(s)
        lower, upper, lower_joint, upper_joint = point.acceleration_bounds(self.limit, path_velocity)
        if lower > upper:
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
        t0: float,
        y0: np.ndarray,
        joint: int,
        sign: float,
        direction: int,
        s_end: float,
        extra_events: list[tuple[str, Callable[[float, np.ndarray], float], int]],
    ):
        evaluate, limit = self.evaluate, self.limit
        others = [k for k in range(self.problem.dof) if k != joint]
        memo: dict[tuple[float, float], tuple[float, np.ndarray]] = {}

        def accel_and_torque(y: np.ndarray) -> tuple[float, np.ndarray]:
            key = (float(y[0]), float(y[1]))
            hit = memo.get(key)
            if hit is None:
                s, sd = key
                point = evaluate(min(max(s, 0.0), 1.0))
                sdd = point.acceleration_at_bound(joint, sign, limit, sd)
                hit = (sdd, point.torque(sdd, sd))
                if len(memo) > 32:
                    memo.clear()
                memo[key] = hit
            return hit

        def rhs(t: float, y: np.ndarray) -> list[float]:
            sdd, _ = accel_and_torque(y)
            return [direction * y[1], direction * sdd]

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
                    (lambda k, b: lambda t, y: limit[k] - b * accel_and_torque(y)[1][k])(k, bound_sign),
                    ("torque", k, bound_sign),
                    -1,
                )
        add(lambda t, y: evaluate(min(max(y[0], 0.0), 1.0)).inertia[joint], ("inertia", joint, 0.0), 0)
        for k in self.coulomb_joints:
            add(
                (lambda k: lambda t, y: float(self.problem.path.dq_ds(np.array([y[0]]))[0, k]))(k),
                ("coulomb", k, 0.0),
                0,
            )
        add(lambda t, y: (y[0] - s_end) * direction, ("end", -1, 0.0), 1)
        if direction == FORWARD:
            add(lambda t, y: y[1], ("stall", -1, 0.0), -1)
        for name, function, crossing in extra_events:
            add(function, (name, -1, 0.0), crossing)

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
            s, sd = result.y[:, -1]
            raise BranchStop("integration", float(s), float(sd), f"integration failed at s={s:.9g}: {result.message}")
        fired = [(times[0], i) for i, times in enumerate(result.t_events) if len(times)]
        if not fired:
            s, sd = result.y[:, -1]
            raise BranchStop("integration", float(s), float(sd), f"branch did not end within {self.settings.max_time} s")
        t_event, index = min(fired)
        y_event = result.y_events[index][0]
        return result.sol, float(t_event), np.asarray(y_event, dtype=float), labels[index]

    # ----------------------------------------------------------------- a whole branch
    def branch(
        self,
        start: tuple[float, float],
        direction: int,
        extra_events: list[tuple[str, Callable[[float, np.ndarray], float], int]] | None = None,
        on_constraint_switch: Callable[[float, float, int, float, int], tuple[int, float]] | None = None,
    ) -> Branch:
        """Integrate from ``start`` = (s, ṡ) until s reaches the far end or an extra event fires.

        ``on_constraint_switch(s, ṡ, joint, bound_sign, direction)`` decides what a torque
        event means; by default the paper's rule (:meth:`paper_switch`).
        A stop that is not an extra event or the end is stored in ``Branch.stop``.
        """
        extra_events = extra_events or []
        decide = on_constraint_switch or self.paper_switch
        branch = Branch(direction)
        s0, sd0 = start
        s_end = 1.0 if direction == FORWARD else 0.0
        t = 0.0
        y = np.array([s0, sd0], dtype=float)
        try:
            joint, sign, _ = self.determining_joint(s0, sd0, direction)
            branch.switches.append({"kind": "start", "s": s0, "path_velocity": sd0, "t": 0.0, "joint": joint, "sign": sign})
            while True:
                if len(branch.segments) >= self.settings.max_segments:
                    raise BranchStop("segments", float(y[0]), float(y[1]), f"more than {self.settings.max_segments} segments")
                sol, t_event, y_event, (kind, k, bound_sign) = self._segment(
                    t, y, joint, sign, direction, s_end, extra_events
                )
                branch.segments.append(Segment(sol, t, t_event, joint, sign))
                s, sd = float(y_event[0]), float(y_event[1])
                zero_length = t_event - t <= 1e-12 * max(1.0, abs(t))
                t, y = t_event, y_event
                if kind == "torque":
                    if zero_length:
                        # Two constraints keep handing over to each other: both are at their
                        # bounds, so the admissible interval has closed.
                        raise BranchStop(
                            "mvc", s, sd, f"reached the maximum-velocity curve at s={s:.9g} (path speed {sd:.6g})"
                        )
                    joint, sign = decide(s, sd, k, bound_sign, direction)
                    branch.switches.append({"kind": "constraint", "s": s, "path_velocity": sd, "t": t, "joint": joint, "sign": sign})
                elif kind == "inertia":
                    sign = -sign
                    branch.switches.append({"kind": "inertia_sign", "s": s, "path_velocity": sd, "t": t, "joint": joint, "sign": sign})
                elif kind == "coulomb":
                    # Friction changed sign: step past the kink, then re-pick the tightest bound.
                    s_after = min(max(s + direction * 1e-12, 0.0), 1.0)
                    new_joint, new_sign, _ = self.determining_joint(s_after, sd, direction)
                    if (new_joint, new_sign) != (joint, sign):
                        branch.switches.append({"kind": "coulomb", "s": s, "path_velocity": sd, "t": t, "joint": new_joint, "sign": new_sign})
                    joint, sign = new_joint, new_sign
                elif kind == "stall":
                    raise BranchStop("stall", s, sd, f"forward branch came to rest at s={s:.9g} before the end")
                else:  # the end of the path, or one of the caller's events
                    branch.end_s, branch.end_time = s, t
                    branch.switches.append({"kind": kind, "s": s, "path_velocity": sd, "t": t, "joint": joint, "sign": sign})
                    break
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


# --------------------------------------------------------------------------- the profile
def _segment_edges(segment: Segment, t_limit: float) -> np.ndarray:
    """Integration-step boundaries of ``segment`` inside [t_start, min(t_end, t_limit)]."""
    t_stop = min(segment.t_end, t_limit)
    ts = np.asarray(segment.solution.ts)
    return np.concatenate(([segment.t_start], ts[(ts > segment.t_start) & (ts < t_stop)], [t_stop]))


def _cut_steps(edges: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Times that cut step i of ``edges`` into ``counts[i]`` equal pieces, and each time's step."""
    step = np.repeat(np.arange(edges.size - 1), counts)
    first = np.concatenate(([0], np.cumsum(counts)[:-1]))
    fraction = (np.arange(step.size) - np.repeat(first, counts)) / np.repeat(counts, counts)
    times = edges[step] + (edges[step + 1] - edges[step]) * fraction
    return np.concatenate((times, edges[-1:])), np.concatenate((step, [edges.size - 2]))


def _interval_error(problem: PathProblem, s: np.ndarray, sd: np.ndarray, edges_s: np.ndarray, step: np.ndarray) -> np.ndarray:
    """Estimated relative torque error of a constant-s̈ interval, per sample interval.

    Between two samples the time law replaces s̈(s) by its mean, which moves joint k's torque
    by up to ``|m_k| |Δs̈| / 2``; relative to the limit that is ``w |Δs̈| / 2`` with
    ``w = max_k |m_k| / τmax_k`` (taken at the step's ends).
    """
    weight_at_edges = np.max(np.abs(problem.path_dynamics(edges_s).inertia) / problem.torque_limit, axis=1)
    weight = np.maximum(weight_at_edges[:-1], weight_at_edges[1:])[np.minimum(step[:-1], weight_at_edges.size - 2)]
    accel = (sd[1:] ** 2 - sd[:-1] ** 2) / (2.0 * np.diff(s))
    jump = np.abs(np.diff(accel))
    change = np.concatenate(([jump[0]], np.maximum(jump[:-1], jump[1:]), [jump[-1]])) if jump.size else np.zeros(accel.size)
    return weight[: change.size] * change / 2.0


def _branch_samples(
    problem: PathProblem, branch: Branch, t_limit: float, tolerance: float, max_knots: int
) -> tuple[list[np.ndarray], list[np.ndarray], float]:
    """Dense (s, ṡ) samples of each segment of ``branch`` up to ``t_limit``.

    Knots are placed so that the constant-s̈ time law moves no joint torque by more than
    ``tolerance`` of its limit (see :func:`_interval_error`); the error of an interval falls
    like its length, so a step whose error is E with k pieces gets ``k E / tolerance`` pieces.
    When that needs more than ``max_knots`` samples the tolerance is relaxed evenly.
    Returns per-segment s and ṡ arrays and the largest remaining error estimate.
    """
    probe = 8
    plans = []
    for segment in branch.segments:
        if segment.t_start >= t_limit:
            break
        edges = _segment_edges(segment, t_limit)
        counts = np.full(edges.size - 1, probe)
        times, step = _cut_steps(edges, counts)
        s, sd = np.asarray(segment.solution(times))
        edges_s = np.asarray(segment.solution(edges))[0]
        error = _interval_error(problem, s, sd, edges_s, step) if s.size > 2 else np.zeros(max(s.size - 1, 0))
        per_step = np.zeros(counts.size)
        np.maximum.at(per_step, step[:-1][: error.size], error)
        plans.append((segment, edges, edges_s, per_step * probe))
    needed = sum(float(np.sum(np.maximum(e / tolerance, 2.0))) for *_, e in plans)
    effective = tolerance * max(1.0, needed / max_knots)
    s_parts, sd_parts, worst = [], [], 0.0
    for segment, edges, edges_s, error_per_unit in plans:
        counts = np.maximum(np.ceil(error_per_unit / effective), 2).astype(int)
        times, step = _cut_steps(edges, counts)
        s, sd = np.asarray(segment.solution(times))
        if s.size > 2:
            worst = max(worst, float(np.max(_interval_error(problem, s, sd, edges_s, step))))
        s_parts.append(s)
        sd_parts.append(sd)
    return s_parts, sd_parts, worst


def _merge_profile(forward: tuple[list, list], backward: tuple[list, list]) -> tuple[np.ndarray, np.ndarray]:
    s = np.concatenate(forward[0] + [part[::-1] for part in backward[0][::-1]])
    sd = np.concatenate(forward[1] + [part[::-1] for part in backward[1][::-1]])
    # Segment ends and the switching point appear twice; keep strictly increasing s.
    keep = np.concatenate(([True], np.diff(s) > 1e-14))
    s, sd = s[keep], sd[keep]
    s[0], s[-1] = max(s[0], 0.0), min(s[-1], 1.0)
    return s, np.maximum(sd, 0.0)


def _joint_intervals(problem: PathProblem, branch: Branch, t_limit: float) -> list[dict]:
    names = problem.robot.joint_names
    rows = []
    for segment in branch.segments:
        if segment.t_start >= t_limit:
            break
        t_stop = min(segment.t_end, t_limit)
        s_a, s_b = float(segment.solution(segment.t_start)[0]), float(segment.solution(t_stop)[0])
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
        static = problem.static_check()
        settings = IntegrationSettings(rtol=options.get("rtol", 1e-11), atol=options.get("atol", 1e-12))
        integrator = PhaseIntegrator(problem, settings)
        setup_s = time.process_time() - setup_start
        if not static.feasible:
            return Solution(Status.INFEASIBLE, f"statically infeasible: {static.reason()}", setup_s=setup_s)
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

        def meet(t: float, y: np.ndarray) -> float:
            if y[0] < s_low:
                return -1.0
            other = backward.speed_at(min(float(y[0]), 1.0))
            return float(y[1] - other) if np.isfinite(other) else -1.0

        forward = integrator.branch((0.0, problem.start_path_speed), FORWARD, extra_events=[("meet", meet, 1)])
        details["forward_switches"] = forward.switches
        if forward.stop is not None:
            if forward.stop.kind == "mvc" and not forward.segments:
                return Solution(Status.INFEASIBLE, f"start path speed is above the maximum-velocity curve: {forward.stop}", details=details)
            return Solution(Status.FAILED, f"forward branch {forward.stop}", details=details)
        last = forward.switches[-1]
        if last["kind"] != "meet":
            return Solution(Status.FAILED, f"forward branch reached s=1 without meeting the backward branch", details=details)
        s_meet, sd_meet = last["s"], last["path_velocity"]
        if backward.stop is not None and s_meet <= s_low + 1e-9:
            return Solution(Status.FAILED, f"backward branch {backward.stop}", details=details)
        backward_time = self._time_to_go(backward, s_meet)
        profile_tolerance = float(options.get("profile_tolerance", 1e-7))
        max_knots = int(options.get("max_profile_knots", 1_000_000))
        f_s, f_sd, f_err = _branch_samples(problem, forward, forward.end_time, profile_tolerance, max_knots // 2)
        b_s, b_sd, b_err = _branch_samples(problem, backward, backward_time, profile_tolerance, max_knots // 2)
        s, sd = _merge_profile((f_s, f_sd), (b_s, b_sd))
        profile = PhaseProfile(s, sd)
        integrated = forward.end_time + backward_time
        details.update(
            {
                "switching_point": {"s": s_meet, "path_velocity": sd_meet},
                "integrated_duration": integrated,
                "time_law_duration": profile.time_law().duration,
                "profile_knots": int(s.size),
                "profile_error_estimate": max(f_err, b_err),
                "determining_joint": _joint_intervals(problem, forward, forward.end_time)
                + _joint_intervals(problem, backward, backward_time)[::-1],
                "switch_count": sum(1 for w in forward.switches + backward.switches if w["kind"] in ("constraint", "inertia_sign"))
                + 1,
            }
        )
        return Solution(Status.OK, "", profile, details=details)

    @staticmethod
    def _time_to_go(backward: Branch, s: float) -> float:
        """Backward-branch time τ at which it passes path position s."""
        for segment in backward.segments:
            s_a = float(segment.solution(segment.t_start)[0])
            s_b = float(segment.solution(segment.t_end)[0])
            if s_b <= s <= s_a:
                f = lambda t: float(segment.solution(t)[0]) - s  # noqa: E731
                if f(segment.t_end) == 0.0:
                    return segment.t_end
                if f(segment.t_start) == 0.0:
                    return segment.t_start
                return brentq(f, segment.t_start, segment.t_end, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=300)
        return backward.end_time
