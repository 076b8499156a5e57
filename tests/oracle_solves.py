"""The SciPy oracle of the switching methods: their algorithms on the SciPy integrator.

:class:`toppbench.methods.phase_plane.oracle.PhaseIntegrator` (``solve_ivp`` in time, DOP853,
with event location) and its dense constant-s̈ profile were the methods' previous engine; the
methods run only the compiled one now, and the tests hold the two together here.
:func:`solve_switching` and :func:`solve_switching_robust` answer as the methods do, with
``details["engine"] == "numpy"``. Options: ``rtol`` (1e-11), ``atol`` (1e-12),
``profile_tolerance`` (1e-7) and ``max_profile_knots`` (1 000 000) of the constant-s̈ profile,
and for switching-robust ``mvc_grid`` (2000) and ``singular_step`` (1e-6).
"""

from __future__ import annotations

import math
import time

import numpy as np

from oracle_search import PythonMvcAnalysis
from toppbench.methods.base import MethodOptions
from toppbench.methods.phase_plane.assembly import SELF_CHECK_TOLERANCE
from toppbench.methods.phase_plane.feasibility import check_feasibility, infeasible_solution, unreachable_boundary
from toppbench.methods.phase_plane.integrator import (
    BACKWARD,
    FORWARD,
    BranchEvent,
    EventKind,
    IntegrationSettings,
    StopKind,
)
from toppbench.methods.phase_plane.oracle import (
    Branch,
    PhaseIntegrator,
    assemble_profile,
    joint_intervals,
    meets_branch,
    self_check,
)
from toppbench.methods.phase_plane.stops import sampled_path_stops
from toppbench.methods.phase_plane.switching_points import START_TOLERANCE, PointKind
from toppbench.methods.phase_plane.velocity_cap import CurvePiece, SlideEnd, ride_cap, velocity_cap
from toppbench.methods.solution import Solution, Status
from toppbench.methods.switching_robust import forward_failure
from toppbench.robots.problem import PathProblem


class OracleProfile:
    """The profile built so far: branch pieces (branch, t_from, t_to) covering [0, s_end]."""

    def __init__(self, curve_speed=None) -> None:
        self.pieces: list = []
        # Exact ṡ on a CurvePiece (the velocity cap), so contacts are judged without the
        # interpolation error of its samples.
        self.curve_speed = curve_speed

    def s_range(self, piece) -> tuple[float, float]:
        if isinstance(piece, CurvePiece):
            return float(piece.s[0]), float(piece.s[-1])
        branch, t_from, t_to = piece
        a, b = branch.s_at(t_from), branch.s_at(t_to)
        return min(a, b), max(a, b)

    @property
    def s_end(self) -> float:
        return self.s_range(self.pieces[-1])[1] if self.pieces else 0.0

    def add(self, branch: Branch, t_from: float, t_to: float) -> None:
        self.pieces.append((branch, t_from, t_to))

    def add_curve(self, piece: CurvePiece) -> None:
        self.pieces.append(piece)

    def _piece_at(self, s: float) -> int | None:
        for index, piece in enumerate(self.pieces):
            low, high = self.s_range(piece)
            if low <= s <= high:
                return index
        return None

    def speed(self, s: float) -> float:
        index = self._piece_at(s)
        if index is None:
            return math.nan
        piece = self.pieces[index]
        if isinstance(piece, CurvePiece):
            if self.curve_speed is not None:
                return float(self.curve_speed(s))
            return float(np.interp(s, piece.s, piece.path_velocity))
        return piece[0].speed_at(s)

    def meet_event(self):
        """g(s, ṡ) = ṡ − ṡ_profile(s) on the covered part (−1 beyond it)."""
        def meet(s: float, sd: float) -> float:
            if s > self.s_end:
                return -1.0
            value = self.speed(max(s, 0.0))  # a step may overshoot s = 0
            return float(sd - value) if np.isfinite(value) else -1.0
        return meet

    def cut(self, s: float) -> None:
        """Keep the profile on [0, s] only."""
        index = self._piece_at(s)
        if index is None:
            return
        if isinstance(self.pieces[index], CurvePiece):
            piece = self.pieces[index]
            keep = piece.s < s
            end = self.curve_speed(s) if self.curve_speed is not None else np.interp(s, piece.s, piece.path_velocity)
            cut = CurvePiece(np.append(piece.s[keep], s), np.append(piece.path_velocity[keep], end), piece.label)
            self.pieces = self.pieces[:index] + ([cut] if cut.s.size > 1 else [])
            return
        branch, t_from, t_to = self.pieces[index]
        found = branch.time_at(s)
        t = float(found[1]) if found is not None else (t_to if branch.direction == FORWARD else t_from)
        self.pieces = self.pieces[:index] + [(branch, t_from, t) if branch.direction == FORWARD else (branch, t, t_to)]


def oracle_integrator(problem: PathProblem, options: MethodOptions) -> PhaseIntegrator:
    """The SciPy integrator at the oracle's tolerances (``rtol``, ``atol`` of ``options``)."""
    rtol, atol = options.get("rtol", None), options.get("atol", None)
    return PhaseIntegrator(problem, IntegrationSettings(rtol=1e-11 if rtol is None else rtol,
                                                        atol=1e-12 if atol is None else atol))


def _answer(problem: PathProblem, options: MethodOptions, loop) -> Solution:
    start = time.process_time()
    if problem.robot.has_kinematic_limits and loop is switching_loop:
        return Solution(Status.UNSUPPORTED, "the paper's method bounds joint torques only")
    integrator = oracle_integrator(problem, options)
    feasibility = check_feasibility(problem)
    if not feasibility.feasible:
        return infeasible_solution(feasibility, time.process_time() - start)
    solution = loop(problem, integrator, options)
    return Solution(solution.status, solution.message, solution.profile, solve_s=time.process_time() - start,
                    details={**solution.details, "dynamics_evaluations": integrator.evaluate.evaluations,
                             "engine": "numpy"})


def solve_switching(problem: PathProblem, options: MethodOptions | None = None) -> Solution:
    """``switching`` on the SciPy oracle."""
    return _answer(problem, options or MethodOptions(), switching_loop)


def solve_switching_robust(problem: PathProblem, options: MethodOptions | None = None) -> Solution:
    """``switching-robust`` on the SciPy oracle."""
    return _answer(problem, options or MethodOptions(), switching_robust_loop)


def switching_loop(problem: PathProblem, integrator: PhaseIntegrator, options: MethodOptions) -> Solution:
    """Steps 5-6 of ``switching`` on the SciPy integrator, with its constant-s̈ profile."""
    backward = integrator.branch((1.0, problem.end_path_speed), BACKWARD)
    details: dict = {"backward_switches": [event.as_record() for event in backward.events]}
    if backward.stop is not None and backward.stop.kind is not StopKind.MVC:
        return Solution(Status.FAILED, f"backward branch: {backward.stop}", details=details)
    if backward.stop is not None and backward.s_range[0] >= 1.0 - 1e-12:
        return Solution(Status.INFEASIBLE, f"end path speed is above the maximum-velocity curve: {backward.stop}",
                        details=details)
    s_low = backward.s_range[0]

    forward = integrator.branch((0.0, problem.start_path_speed), FORWARD,
                                extra_events=[("meet", meets_branch(backward), 1)])
    details["forward_switches"] = [event.as_record() for event in forward.events]
    if forward.stop is not None:
        if forward.stop.kind is StopKind.MVC and not forward.segments:
            return Solution(Status.INFEASIBLE,
                            f"start path speed is above the maximum-velocity curve: {forward.stop}",
                            details=details)
        return Solution(Status.FAILED, f"forward branch {forward.stop}", details=details)
    last = forward.events[-1]
    if last.kind is not EventKind.MEET:
        unreachable = unreachable_boundary(problem, backward.speed_at(0.0) if backward.stop is None else math.nan,
                                           forward.speed_at(1.0))
        if unreachable is not None:
            return infeasible_solution(unreachable)
        return Solution(Status.FAILED, "forward branch reached s=1 without meeting the backward branch",
                        details=details)
    s_meet, sd_meet = last.s, last.path_velocity
    if backward.stop is not None and s_meet <= s_low + 1e-9:
        return Solution(Status.FAILED, f"backward branch {backward.stop}", details=details)
    backward_time = _time_to_go(backward, s_meet)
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
            "determining_joint": joint_intervals(problem, forward, 0.0, forward.end_time)
            + joint_intervals(problem, backward, 0.0, backward_time)[::-1],
            "switch_count": sum(1 for event in forward.events + backward.events
                                if event.kind in (EventKind.CONSTRAINT, EventKind.INERTIA_SIGN))
            + 1,
        }
    )
    return Solution(Status.OK, "", profile, details=details)

def _time_to_go(backward: Branch, s: float) -> float:
    """Backward-branch time τ at which it passes path position s."""
    found = backward.time_at(s)
    return backward.end_time if found is None else float(found[1])


def switching_robust_loop(problem: PathProblem, integrator: PhaseIntegrator, options: MethodOptions) -> Solution:
    """The algorithm of ``switching-robust`` on the SciPy integrator (no stops of the path)."""
    stops = sampled_path_stops(problem.path)
    if stops.size:
        return Solution(Status.FAILED, f"the path stops (dq/ds = 0 on every joint) at s={stops[0]:.9g}: a "
                        "singular configuration the SciPy engine (the oracle, and the engine where the path "
                        "has no coefficient table) does not handle")
    analysis = PythonMvcAnalysis(problem, int(options.get("mvc_grid", 2000)),
                                 float(options.get("singular_step", 1e-6)))
    for label, s_end, speed in (("start", 0.0, problem.start_path_speed), ("end", 1.0, problem.end_path_speed)):
        limit = float(analysis.at(s_end)[0])
        if speed > limit * (1.0 + 1e-12):
            return Solution(Status.INFEASIBLE, f"{label} path speed {speed:g} is above the maximum-velocity curve "
                            f"({limit:.6g}) at s={s_end:g}")
    candidates = None  # computed only if the forward curve reaches the MVC
    final = integrator.branch((1.0, problem.end_path_speed), BACKWARD)
    if final.stop is not None and final.stop.kind is not StopKind.MVC:
        return Solution(Status.FAILED, f"final backward branch {final.stop}")
    points_used: list[dict] = []
    profile = OracleProfile(
        (lambda s: float(velocity_cap(problem, np.array([s]))[0])) if problem.robot.velocity_limit is not None
        else None
    )
    current = (0.0, problem.start_path_speed)
    start_kind = PointKind.START
    for _ in range(200):
        # From a velocity-cap switching point the motion rides the cap (see _solve_compiled).
        slide = (ride_cap(problem, final, current[0])
                 if problem.robot.velocity_limit is not None and start_kind is PointKind.VELOCITY_CAP else None)
        if slide is not None:
            s_hit = current[0]
        else:
            forward = integrator.branch(current, FORWARD, extra_events=[("meet", meets_branch(final), 1)],
                                        start_tolerance=0.0 if start_kind is PointKind.START else START_TOLERANCE)
            last = forward.events[-1] if forward.events else None
            if forward.stop is None and last is not None and last.kind is EventKind.MEET:
                profile.add(forward, 0.0, forward.end_time)
                found = final.time_at(last.s)
                profile.add(final, 0.0, final.end_time if found is None else float(found[1]))
                return _finish(problem, profile.pieces, points_used, options)
            if forward.stop is None or forward.stop.kind not in (StopKind.MVC, StopKind.STALL):
                return forward_failure(problem, final, forward, current[0])
            profile.add(forward, 0.0, forward.end_time)
            s_hit = forward.stop.s
            slide = ride_cap(problem, final, s_hit) if problem.robot.velocity_limit is not None else None
        if slide is not None:
            piece, kind, s_exit = slide
            profile.add_curve(piece)
            points_used.append({"s": float(piece.s[0]), "path_velocity": float(piece.path_velocity[0]),
                                "kind": PointKind.CAP_ENTER.value, "reached_mvc_at": s_hit})
            if kind is SlideEnd.MEET:
                found = final.time_at(s_exit)
                profile.add(final, 0.0, final.end_time if found is None else float(found[1]))
                return _finish(problem, profile.pieces, points_used, options)
            if kind is SlideEnd.LEAVE:  # the cap rises faster than the arm can accelerate: leave it below
                current, start_kind = (s_exit, float(piece.path_velocity[-1])), PointKind.CAP_LEAVE
                points_used.append({"s": s_exit, "path_velocity": current[1], "kind": PointKind.CAP_LEAVE.value,
                                    "reached_mvc_at": s_hit})
                continue
            s_hit = s_exit  # the cap falls too fast, or the torque MVC drops below it: brake before
        if candidates is None:
            candidates = analysis.switching_points()
        chosen = None
        for point in candidates:
            if point.s <= s_hit + 1e-12:
                continue
            # The braking arc must meet the profile built so far; where it does, the
            # profile beyond is replaced (it may pass under several earlier pieces).
            braking = integrator.branch(point.backward_start, BACKWARD,
                                        extra_events=[("meet", profile.meet_event(), 1)],
                                        start_tolerance=START_TOLERANCE)
            end = braking.events[-1] if braking.events else None
            if braking.stop is None and end is not None and end.kind is EventKind.MEET:
                chosen = (point, braking, end)
                break
            if braking.stop is not None and braking.stop.kind is StopKind.MVC:
                # Reaching the MVC exactly where the profile rides it (a slide along a
                # velocity cap) is meeting the profile there.
                s_c, sd_c = braking.stop.s, braking.stop.path_velocity
                on_profile = profile.speed(s_c) if s_c <= profile.s_end else math.nan
                if np.isfinite(on_profile) and abs(on_profile - sd_c) <= 1e-7 * max(sd_c, 1e-12):
                    chosen = (point, braking, BranchEvent(EventKind.MEET, s_c, sd_c))
                    break
        if chosen is None:
            return Solution(Status.FAILED, f"forward branch reached the maximum-velocity curve at s={s_hit:.9g} "
                            f"and no switching point after it yields a braking arc that meets the profile")
        point, braking, end = chosen
        profile.cut(end.s)
        # Switching points the new braking arc passed under are no longer on the profile.
        points_used = [p for p in points_used if p["s"] < end.s]
        profile.add(braking, 0.0, braking.end_time)
        points_used.append({"s": point.s, "path_velocity": point.path_velocity, "kind": point.kind.value,
                            "reached_mvc_at": s_hit})
        current, start_kind = point.forward_start, point.kind
    return Solution(Status.FAILED, "more than 200 switching points")


def _finish(problem: PathProblem, pieces: list, points_used: list[dict], options: MethodOptions) -> Solution:
    profile, error = assemble_profile(problem, pieces, float(options.get("profile_tolerance", 1e-7)),
                                      int(options.get("max_profile_knots", 1_000_000)))
    if problem.robot.velocity_limit is not None:
        # Cheap self-check before claiming success: the profile must stay under the cap.
        over = profile.path_velocity > velocity_cap(problem, profile.s) * (1.0 + SELF_CHECK_TOLERANCE)
        if np.any(over):
            s_over = float(profile.s[int(np.argmax(over))])
            return Solution(Status.FAILED, f"the assembled profile exceeds the joint-velocity cap "
                            f"at s={s_over:.6g} "
                            "(a velocity-cap configuration this method does not handle yet)", profile,
                            details={"switching_points": points_used})
    excess, s_bad, row = self_check(problem, profile)
    if excess > SELF_CHECK_TOLERANCE:
        # Never an infeasible answer called optimal: say where the assembly went wrong.
        return Solution(Status.FAILED, f"the assembled profile exceeds the limit of {row} by {excess:.3g} at "
                        f"s={s_bad:.6g} (a switching configuration this method does not handle yet)", profile,
                        details={"switching_points": points_used, "self_check_excess": excess})
    determining = []
    duration = 0.0
    for piece in pieces:
        if isinstance(piece, CurvePiece):
            determining.append({"s_from": float(piece.s[0]), "s_to": float(piece.s[-1]), "joint": piece.label,
                                "joint_index": -1, "sign": 0.0, "branch": "slide"})
            duration += piece.duration
            continue
        branch, t_from, t_to = piece
        rows = joint_intervals(problem, branch, t_from, t_to)
        determining += rows if branch.direction == FORWARD else rows[::-1]
        duration += t_to - t_from
    details = {
        "switching_points": points_used,
        "integrated_duration": float(duration),
        "time_law_duration": profile.time_law().duration,
        "profile_knots": int(profile.s.size),
        "profile_error_estimate": error,
        "self_check_excess": excess,
        "determining_joint": determining,
        "switch_count": len(points_used) + 1,
    }
    return Solution(Status.OK, "", profile, details=details)
