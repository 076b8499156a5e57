"""The switching method made complete (name ``switching-robust``).

The paper's forward/backward integration of the determining equation, with the missing piece
that the numerical-integration line of work (Bobrow 1985; Shin & McKay 1985; Pfeiffer &
Johanni 1987; Slotine & Yang 1989; Pham 2014) adds: when a forward curve reaches the
maximum-velocity curve (MVC), the motion must brake BEFORE it, from a switching point ON the
MVC further along the path. The algorithm:

1. Integrate backward (min acceleration) from (1, ṡ_end): the final branch.
2. Integrate forward (max acceleration) from (0, ṡ_start); stop where it meets the final branch
   (done) or reaches the MVC.
3. On reaching the MVC at s_hit, take the next switching point after s_hit; integrate backward
   from it until it meets the forward curve (the new braking arc), and forward from it; go to 2.
   Where no grid candidate yields a braking arc, the turns of Δ on a finer scan just after
   s_hit are tried (a grid interval may hold three sign changes of Δ).
4. A forward branch (from the start or the MVC) or the final one that comes to rest before the
   path's end bounds every motion: the problem is infeasible there.

Switching points on the MVC (found on a grid, refined by root finding):

* tangent points and kinks: where ``Δ(s) = s̈_mvc(s)/ṡ_mvc(s) − dṡ_mvc/ds`` changes sign from
  + to − (s̈_mvc is the single admissible s̈ on the MVC): just before such a point a backward
  curve leaves the MVC downwards, and just after it a forward curve does;
* discontinuity points: where the MVC drops (Coulomb friction changing sign), the point on
  the lower side;
* singular points: where the inertia term m_j(s) of the joint that bounds the MVC crosses zero.
  There s̈ = (±τ − n ṡ² − p ṡ − r)/m_j is 0/0; along a curve that keeps joint j at its bound,
  differentiating ``m_j s̈ + n_j ṡ² + p_j ṡ + r_j = ±τ_j`` in s at m_j = 0 gives the limiting
  acceleration (Pham 2014) ``s̈* = −(n_j' ṡ² + p_j' ṡ + r_j' + c_j') / (m_j' + 2 n_j + p_j/ṡ)``.
  The branches leave the singular point a path step of ``singular_step`` (1e-6) on each side,
  since the equation itself cannot be integrated through 0/0: each start is where s̈ going
  linearly from s̈* reaches that arc's own s̈ (another row may bound it there, not joint j), and
  a bridge through (s*, ṡ*) with s̈* there joins the two starts in the profile. Δ jumps at
  s* (the MVC has a kink there): the turn of Δ that the grid sees in the interval of s* may be
  a tangent point beside s* (Δ keeping its sign across it), which is a candidate too; and a
  turn across s* may be invisible to the grid (the MVC dips in a V narrower than its spacing),
  so every sign change of an m_j that bounds the MVC is looked at. A forward branch and one from
  the other side that reach the MVC at one point (a trough of the MVC, at a singular point)
  meet there.
* stops: where the path stops (dq/ds = 0 on every joint, :func:`path_stops`, from the roots of
  the tangent polynomials) every m_j vanishes at once and each row bounds ṡ alone; ṡ* is the
  MVC there (the velocity-only bounds of both one-sided limits, as d²q/ds² may jump), and the
  braking and accelerating arcs leave it along the limiting slopes (:func:`stop_point`). A
  branch heading for a stop from either side has ṡ growing without bound, so none crosses one:
  each ends ``singular_step`` short of it (the engine's ``s_end``, stop kind 'path stop'), a
  forward branch ending there goes on from the stop's switching point like one reaching the MVC.

The MVC is computed in closed form (each pair of joint bounds gives a quadratic in ṡ, viscous
friction included), see :func:`toppbench.methods.phase_plane.maximum_velocity_curve`. The MVC, the
switching function and the branches run on the faithful method's compiled engine over one table
of path coefficients (:class:`toppbench.methods.phase_plane.PathTable`); the profile is the
branches' own knots as a :class:`toppbench.methods.solution.SmoothPhaseProfile` (cap slides as
b = c² with exact slopes), checked at every knot before it is returned. ``engine = "numpy"``
runs the previous SciPy engine with its dense constant-s̈ profile: the test oracle.
"""

from __future__ import annotations

import math
import time

import numpy as np

from toppbench.methods.base import MethodOptions, Option, OptionKind, register
from toppbench.methods.phase_plane.assembly import (
    SELF_CHECK_TOLERANCE,
    KnotProfile,
    ProfilePiece,
    continues_profile,
    on_curve,
    same_mvc_point,
    smooth_self_check,
    thin_curve,
)
from toppbench.methods.phase_plane.engine import ENGINE_OPTIONS, engine_for
from toppbench.methods.phase_plane.feasibility import (
    Feasibility,
    Obstruction,
    infeasible_solution,
    unreachable_boundary,
)
from toppbench.methods.phase_plane.integrator import (
    BACKWARD,
    FORWARD,
    BranchStop,
    CompiledBranch,
    CompiledIntegrator,
    warm_up,
)
from toppbench.methods.phase_plane.oracle import (
    OracleProfile,
    PhaseIntegrator,
    assemble_profile,
    joint_intervals,
    meets_branch,
    self_check,
)
from toppbench.methods.phase_plane.stops import path_stops, sampled_path_stops, stop_point
from toppbench.methods.phase_plane.switching_points import START_TOLERANCE, LazyList, MvcAnalysis, with_stops
from toppbench.methods.phase_plane.velocity_cap import CurvePiece, cap_curve, ride_cap, velocity_cap
from toppbench.methods.solution import Solution, Status
from toppbench.robots.problem import PathProblem


def _forward_failure(problem: PathProblem, final, forward, s_from: float) -> Solution:
    """The answer when a forward branch from ``s_from`` ended neither on the MVC nor by meeting
    the final branch: infeasible if it reached s = 1 where a boundary speed cannot be reached,
    else failed with the branch's stop (either engine's branches)."""
    if forward.stop is None:
        unreachable = unreachable_boundary(problem, final.speed_at(0.0) if final.stop is None else math.nan,
                                           forward.speed_at(1.0))
        if unreachable is not None:
            return infeasible_solution(unreachable)
    reason = forward.stop or "reached s=1 without meeting the final backward branch"
    return Solution(Status.FAILED, f"forward branch from s={s_from:.6g}: {reason}")


def _came_to_rest(problem: PathProblem, branch: CompiledBranch, stop: BranchStop, which: str,
                  start: tuple[float, float]) -> Solution:
    """``infeasible`` where a forward branch from the start or from a point on the MVC (or the
    final braking branch) comes to rest before the path's end.

    Every motion passes the branch's start at most as fast (the MVC bounds ṡ; the start and end
    speeds are given), so it stays under the branch beyond (the branch's s̈ is the extreme one,
    and two phase curves of one equation do not cross): it is at rest where the branch is, and
    there the determining row leaves only s̈ pointing back (the branch was still slowing down).
    """
    row = int(branch.rows[-1]) if branch.rows.size else -1
    limits = (problem.constraint_names[row],) if row >= 0 else ()
    bound = f": {limits[0]} leaves no s̈ that moves on" if limits else ""
    detail = f"{which} (s={start[0]:.6g}, path speed {start[1]:.6g}) comes to rest here, and no motion is faster{bound}"
    return infeasible_solution(Feasibility(False, Obstruction.PATH, stop.s, limits, detail))


@register("switching-robust")
class SwitchingRobustMethod:
    """The switching method with switching points on the MVC (Pham 2014's completion).

    Options (``MethodOptions.extra``): ``engine`` ("compiled", or "numpy" for the SciPy test
    oracle), ``rtol`` (1e-10; 1e-11 for the oracle), ``atol`` (1e-11; 1e-12), ``mvc_grid`` (2000
    intervals to locate switching points), ``singular_step`` (1e-6), and for the oracle's
    constant-s̈ profile ``profile_tolerance`` (1e-7) and ``max_profile_knots`` (1 000 000).
    ``grid`` is ignored.
    """

    name = "switching-robust"
    uses_grid = False
    option_schema = ENGINE_OPTIONS + (
        Option("mvc_grid", OptionKind.INTEGER, 2000, "intervals to locate switching points on", minimum=10,
               maximum=1_000_000),
        Option("singular_step", OptionKind.NUMBER, 1e-6, "step in s around a singular point", maximum=1e-2, above=0.0),
    )

    def warm_up(self) -> float:
        """Compile or load the engine's kernels once; CPU seconds spent (reported apart)."""
        return warm_up()

    def solve(self, problem: PathProblem, options: MethodOptions) -> Solution:
        start = time.process_time()
        integrator, oracle, feasibility = engine_for(problem, options)
        if not feasibility.feasible:
            return infeasible_solution(feasibility, time.process_time() - start)
        setup_s = time.process_time() - start
        start = time.process_time()
        if isinstance(integrator, CompiledIntegrator):  # not the oracle
            solution = self._solve_compiled(problem, integrator, options)
            evaluations = None
        else:
            solution = self._solve(problem, integrator, options)
            evaluations = integrator.evaluate.evaluations
        return Solution(solution.status, solution.message, solution.profile, setup_s=setup_s,
                        solve_s=time.process_time() - start,
                        details={**solution.details, "dynamics_evaluations": evaluations,
                                 "engine": "numpy" if oracle else "compiled"})

    def _solve_compiled(self, problem: PathProblem, integrator: CompiledIntegrator, options: MethodOptions) -> Solution:
        """The algorithm of the module docstring on the compiled engine (profile = its own knots)."""
        table = integrator.table
        analysis = MvcAnalysis(problem, int(options.get("mvc_grid", 2000)), float(options.get("singular_step", 1e-6)),
                               table=table)
        for label, s_end, speed in (("start", 0.0, problem.start_path_speed), ("end", 1.0, problem.end_path_speed)):
            limit = float(analysis.at(s_end)[0])
            if speed > limit * (1.0 + 1e-12):
                return Solution(Status.INFEASIBLE, f"{label} path speed {speed:g} is above the maximum-velocity curve "
                                f"({limit:.6g}) at s={s_end:g}")
        # Where the path stops (dq/ds = 0): no branch crosses one, each stops `singular_step` short.
        step = float(options.get("singular_step", 1e-6))
        stops = []
        for s_stop in path_stops(table, problem.path):
            point = stop_point(table, problem.constraint_limit, float(s_stop), step)
            if point is None or not step < s_stop < 1.0 - step:
                where = "no limit bounds the path speed there" if point is None else "next to an end of the path"
                return Solution(Status.FAILED, f"the path stops (dq/ds = 0 on every joint) at s={s_stop:.9g} and "
                                f"{where}: a singular configuration this method does not handle")
            stops.append(point)

        def branch_end(s0: float, direction: int) -> float | None:
            """The far end of a branch from s0: just short of the next stop that way (None: the path's end)."""
            ahead = [p.s - direction * step for p in stops if direction * (p.s - s0) > 0.5 * step]
            return (min(ahead) if direction == FORWARD else max(ahead)) if ahead else None

        def next_stop(s0: float) -> float | None:
            """The next stop of the path after s0 (None: there is none)."""
            end = branch_end(s0, FORWARD)
            return None if end is None else end + step

        candidates = None  # computed only if the forward curve reaches the MVC
        final = integrator.branch((1.0, problem.end_path_speed), BACKWARD, s_end=branch_end(1.0, BACKWARD))
        if final.stop is not None and final.stop.kind == "stall":
            return _came_to_rest(problem, final, final.stop, "the latest braking into the end",
                                 (1.0, problem.end_path_speed))
        if final.stop is not None and final.stop.kind not in ("mvc", "path stop"):
            return Solution(Status.FAILED, f"final backward branch {final.stop}")
        points_used: list[dict] = []
        profile = KnotProfile()
        capped = problem.robot.velocity_limit is not None
        current = (0.0, problem.start_path_speed)
        start_kind = "start"
        for _ in range(200):
            # From a velocity-cap switching point the arm can brake as fast as the cap falls and
            # accelerate faster: the optimal curve rides the cap from there (a forward branch
            # would leave it upwards, through the velocity rows).
            slide = (ride_cap(problem, final, current[0], table.row_coefficients, branch_end(current[0], FORWARD),
                            next_stop(current[0]))
                     if capped and start_kind == "velocity cap" else None)
            mvc_end = None  # the forward branch's stop on the MVC where the profile ends there
            if slide is not None:
                s_hit, hit_kind = current[0], "velocity cap"
            else:
                forward = integrator.branch(current, FORWARD, meet=final.curve,
                                            start_tolerance=0.0 if start_kind == "start" else START_TOLERANCE,
                                            s_end=branch_end(current[0], FORWARD))
                last = forward.switches[-1] if forward.switches else {}
                if forward.stop is None and last.get("kind") == "meet":
                    profile.add(ProfilePiece(forward.curve, forward))
                    profile.add(ProfilePiece(final.curve.cut(last["s"], 1.0), final))
                    return self._finish_compiled(problem, integrator, profile, points_used)
                if forward.stop is not None and forward.stop.kind == "mvc" and on_curve(final.curve, forward.stop):
                    # The MVC reached where the final branch touches it (both pass a singular
                    # point of the MVC there): the two meet at that point.
                    profile.add(ProfilePiece(forward.curve, forward))
                    profile.add(ProfilePiece(final.curve.cut(forward.stop.s, 1.0), final))
                    return self._finish_compiled(problem, integrator, profile, points_used)
                if forward.stop is not None and forward.stop.kind == "stall":
                    return _came_to_rest(problem, forward, forward.stop, "the fastest motion through", current)
                if forward.stop is None or forward.stop.kind not in ("mvc", "path stop"):
                    return _forward_failure(problem, final, forward, current[0])
                profile.add(ProfilePiece(forward.curve, forward))
                s_hit, hit_kind = forward.stop.s, forward.stop.kind
                mvc_end = forward.stop if hit_kind == "mvc" else None
                if mvc_end is not None and final.stop is not None and same_mvc_point(mvc_end, final.stop, step):
                    # The final branch reached the MVC where this one did, from the other side (a
                    # trough of the MVC, e.g. at a singular point): the two meet there.
                    profile.add(ProfilePiece(final.curve.cut(s_hit, 1.0), final))
                    return self._finish_compiled(problem, integrator, profile, points_used)
                slide = (ride_cap(problem, final, s_hit, table.row_coefficients, branch_end(s_hit, FORWARD),
                                next_stop(s_hit))
                         if capped and hit_kind != "path stop" else None)
            if slide is not None:
                piece, kind, s_exit = slide
                profile.add(ProfilePiece(cap_curve(problem, piece), None, piece.label))
                mvc_end = None
                points_used.append({"s": float(piece.s[0]), "path_velocity": float(piece.path_velocity[0]),
                                    "kind": "velocity cap (enter)", "reached_mvc_at": s_hit})
                if kind == "meet":
                    profile.add(ProfilePiece(final.curve.cut(s_exit, 1.0), final))
                    return self._finish_compiled(problem, integrator, profile, points_used)
                if kind == "leave":  # the cap rises faster than the arm can accelerate: leave it below
                    current, start_kind = (s_exit, float(piece.path_velocity[-1])), "velocity cap (leave)"
                    points_used.append({"s": s_exit, "path_velocity": current[1], "kind": "velocity cap (leave)",
                                        "reached_mvc_at": s_hit})
                    continue
                s_hit = s_exit  # the cap falls too fast, or the torque MVC drops below it: brake before
            if candidates is None:
                candidates = LazyList(with_stops(analysis.iter_switching_points(), stops, analysis.s))
            so_far = profile.curve()

            def braking_arc(points, s_hit=s_hit, so_far=so_far, mvc_end=mvc_end):  # this iteration's
                """The first of ``points`` after s_hit whose braking arc meets the profile: (point,
                arc, meet), or None."""
                for point in points:
                    if point.s <= s_hit + 1e-12:
                        continue
                    # The braking arc must meet the profile built so far; where it does, the
                    # profile beyond is replaced (it may pass under several earlier pieces).
                    braking = integrator.branch(point.backward_start, BACKWARD, meet=so_far,
                                                start_tolerance=START_TOLERANCE,
                                                s_end=branch_end(point.backward_start[0], BACKWARD))
                    end = braking.switches[-1] if braking.switches else {}
                    # A meet is where the arc crosses the profile, not where it enters the profile's
                    # s-range above it (the end of a branch stopped below the arc).
                    if braking.stop is None and end.get("kind") == "meet" and continues_profile(profile, end):
                        return point, braking, end
                    if braking.stop is not None and braking.stop.kind == "mvc":
                        # Reaching the MVC exactly where the profile rides it (a slide along a
                        # velocity cap) is meeting the profile there.
                        s_c, sd_c = braking.stop.s, braking.stop.path_velocity
                        on_profile = profile.speed(s_c) if s_c <= profile.s_end else math.nan
                        if np.isfinite(on_profile) and abs(on_profile - sd_c) <= 1e-7 * max(sd_c, 1e-12):
                            return point, braking, {"kind": "meet", "s": s_c, "path_velocity": sd_c}
                        # So is reaching it where the forward branch did, from the other side.
                        if mvc_end is not None and same_mvc_point(mvc_end, braking.stop, step):
                            return point, braking, {"kind": "meet", "s": min(s_c, s_hit), "path_velocity": sd_c}
                return None

            chosen = braking_arc(candidates)
            if chosen is None and hit_kind == "mvc":
                # A grid interval may hold several turns of Δ (its root finding sees one): the
                # turns just after s_hit on a finer scan are the candidates the grid missed.
                chosen = braking_arc(analysis.turns_after(s_hit))
            if chosen is None:
                reached = "a stop of the path" if hit_kind == "path stop" else "the maximum-velocity curve"
                return Solution(Status.FAILED, f"forward branch reached {reached} at s={s_hit:.9g} "
                                f"and no switching point after it yields a braking arc that meets the profile")
            point, braking, end = chosen
            profile.cut(end["s"])
            # Switching points the new braking arc passed under are no longer on the profile.
            points_used = [p for p in points_used if p["s"] < end["s"]]
            profile.add(ProfilePiece(braking.curve, braking))
            if point.bridge is not None:  # through the singular point, from one arc's start to the other's
                profile.add(ProfilePiece(point.bridge, None, "singular point", kind="bridge"))
            points_used.append({"s": point.s, "path_velocity": point.path_velocity, "kind": point.kind,
                                "reached_mvc_at": s_hit})
            current, start_kind = point.forward_start, point.kind
        return Solution(Status.FAILED, "more than 200 switching points")

    @staticmethod
    def _finish_compiled(problem: PathProblem, integrator: CompiledIntegrator, profile: KnotProfile,
                         points_used: list[dict]) -> Solution:
        # At most MAX_PROFILE_KNOTS knots where the error allows it (cap slides are sampled densely).
        curve = thin_curve(profile.curve())
        smooth = curve.profile()
        if problem.robot.velocity_limit is not None:
            # Cheap self-check before claiming success: the profile must stay under the cap (to the
            # verifier's tolerance, as every check that decides `ok`).
            over = smooth.path_velocity > velocity_cap(problem, smooth.s) * (1.0 + SELF_CHECK_TOLERANCE)
            if np.any(over):
                s_over = float(smooth.s[int(np.argmax(over))])
                return Solution(Status.FAILED, f"the assembled profile exceeds the joint-velocity cap "
                                f"at s={s_over:.6g} "
                                "(a velocity-cap configuration this method does not handle yet)", smooth,
                                details={"switching_points": points_used})
        excess, s_bad, row = smooth_self_check(problem, smooth, integrator.table)
        # Between the knots too: the cubic Hermite may leave the limits where the knots do not.
        between, s_between, row_between = smooth_self_check(problem, smooth, integrator.table, at_midpoints=True)
        if max(excess, between) > SELF_CHECK_TOLERANCE:
            worst, s_bad, row = max((excess, s_bad, row), (between, s_between, row_between))
            return Solution(Status.FAILED, f"the assembled profile exceeds the limit of {row} by {worst:.3g} at "
                            f"s={s_bad:.6g} (a switching configuration this method does not handle yet)", smooth,
                            details={"switching_points": points_used, "self_check_excess": excess,
                                     "self_check_midpoint_excess": between})
        names = problem.constraint_names
        determining = []
        for piece in profile.pieces:
            low, high = piece.curve.s_range
            if piece.branch is None:
                determining.append({"s_from": low, "s_to": high, "joint": piece.label, "joint_index": -1, "sign": 0.0,
                                    "branch": piece.kind})
            else:
                determining += piece.branch.determining(names, low, high)
        details = {
            "switching_points": points_used,
            # The branches and cap slides (the singular points' bridges are not integrated, as on the oracle).
            "integrated_duration": float(sum(piece.duration for piece in profile.pieces if piece.kind != "bridge")),
            "time_law_duration": smooth.time_law().duration,
            "profile_knots": int(smooth.s.size),
            "self_check_excess": excess,
            "self_check_midpoint_excess": between,
            "determining_joint": determining,
            "switch_count": len(points_used) + 1,
        }
        return Solution(Status.OK, "", smooth, details=details)

    def _solve(self, problem: PathProblem, integrator: PhaseIntegrator, options: MethodOptions) -> Solution:
        stops = sampled_path_stops(problem.path)
        if stops.size:
            return Solution(Status.FAILED, f"the path stops (dq/ds = 0 on every joint) at s={stops[0]:.9g}: a "
                            "singular configuration the SciPy engine (the oracle, and the engine where the path "
                            "has no coefficient table) does not handle")
        analysis = MvcAnalysis(problem, int(options.get("mvc_grid", 2000)), float(options.get("singular_step", 1e-6)))
        for label, s_end, speed in (("start", 0.0, problem.start_path_speed), ("end", 1.0, problem.end_path_speed)):
            limit = float(analysis.at(s_end)[0])
            if speed > limit * (1.0 + 1e-12):
                return Solution(Status.INFEASIBLE, f"{label} path speed {speed:g} is above the maximum-velocity curve "
                                f"({limit:.6g}) at s={s_end:g}")
        candidates = None  # computed only if the forward curve reaches the MVC
        final = integrator.branch((1.0, problem.end_path_speed), BACKWARD)
        if final.stop is not None and final.stop.kind != "mvc":
            return Solution(Status.FAILED, f"final backward branch {final.stop}")
        points_used: list[dict] = []
        profile = OracleProfile(
            (lambda s: float(velocity_cap(problem, np.array([s]))[0])) if problem.robot.velocity_limit is not None
            else None
        )
        current = (0.0, problem.start_path_speed)
        start_kind = "start"
        for _ in range(200):
            # From a velocity-cap switching point the motion rides the cap (see _solve_compiled).
            slide = (ride_cap(problem, final, current[0])
                     if problem.robot.velocity_limit is not None and start_kind == "velocity cap" else None)
            if slide is not None:
                s_hit = current[0]
            else:
                forward = integrator.branch(current, FORWARD, extra_events=[("meet", meets_branch(final), 1)],
                                            start_tolerance=0.0 if start_kind == "start" else START_TOLERANCE)
                last = forward.switches[-1] if forward.switches else {}
                if forward.stop is None and last.get("kind") == "meet":
                    profile.add(forward, 0.0, forward.end_time)
                    found = final.time_at(last["s"])
                    profile.add(final, 0.0, final.end_time if found is None else float(found[1]))
                    return self._finish(problem, profile.pieces, points_used, options)
                if forward.stop is None or forward.stop.kind not in ("mvc", "stall"):
                    return _forward_failure(problem, final, forward, current[0])
                profile.add(forward, 0.0, forward.end_time)
                s_hit = forward.stop.s
                slide = ride_cap(problem, final, s_hit) if problem.robot.velocity_limit is not None else None
            if slide is not None:
                piece, kind, s_exit = slide
                profile.add_curve(piece)
                points_used.append({"s": float(piece.s[0]), "path_velocity": float(piece.path_velocity[0]),
                                    "kind": "velocity cap (enter)", "reached_mvc_at": s_hit})
                if kind == "meet":
                    found = final.time_at(s_exit)
                    profile.add(final, 0.0, final.end_time if found is None else float(found[1]))
                    return self._finish(problem, profile.pieces, points_used, options)
                if kind == "leave":  # the cap rises faster than the arm can accelerate: leave it below
                    current, start_kind = (s_exit, float(piece.path_velocity[-1])), "velocity cap (leave)"
                    points_used.append({"s": s_exit, "path_velocity": current[1], "kind": "velocity cap (leave)",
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
                end = braking.switches[-1] if braking.switches else {}
                if braking.stop is None and end.get("kind") == "meet":
                    chosen = (point, braking, end)
                    break
                if braking.stop is not None and braking.stop.kind == "mvc":
                    # Reaching the MVC exactly where the profile rides it (a slide along a
                    # velocity cap) is meeting the profile there.
                    s_c, sd_c = braking.stop.s, braking.stop.path_velocity
                    on_profile = profile.speed(s_c) if s_c <= profile.s_end else math.nan
                    if np.isfinite(on_profile) and abs(on_profile - sd_c) <= 1e-7 * max(sd_c, 1e-12):
                        chosen = (point, braking, {"kind": "meet", "s": s_c, "path_velocity": sd_c})
                        break
            if chosen is None:
                return Solution(Status.FAILED, f"forward branch reached the maximum-velocity curve at s={s_hit:.9g} "
                                f"and no switching point after it yields a braking arc that meets the profile")
            point, braking, end = chosen
            profile.cut(end["s"])
            # Switching points the new braking arc passed under are no longer on the profile.
            points_used = [p for p in points_used if p["s"] < end["s"]]
            profile.add(braking, 0.0, braking.end_time)
            points_used.append({"s": point.s, "path_velocity": point.path_velocity, "kind": point.kind,
                                "reached_mvc_at": s_hit})
            current, start_kind = point.forward_start, point.kind
        return Solution(Status.FAILED, "more than 200 switching points")

    @staticmethod
    def _finish(problem, pieces, points_used, options) -> Solution:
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
