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
   s_hit are tried (a grid interval may hold three sign changes of Δ), then those within two
   singular steps of a singular point (where the grid's search keeps a margin), then those beside
   the singular points of grid intervals where Δ shows no turn.
4. A forward branch (from the start or the MVC) or the final one that comes to rest before the
   path's end bounds every motion: the problem is infeasible there. So does a braking arc from a
   switching point (every motion passes below it) that comes to rest where no candidate yields
   a braking arc that meets the profile.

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
  each ends ``singular_step`` short of it (the engine's ``s_end``, stop kind ``PATH_STOP``), a
  forward branch ending there goes on from the stop's switching point like one reaching the MVC.

The MVC is computed in closed form (each pair of joint bounds gives a quadratic in ṡ, viscous
friction included), see :func:`toppbench.methods.phase_plane.mvc.maximum_velocity_curve`; where
rest is inadmissible (the admissible speeds have a floor: centripetal terms help against gravity)
it is the top of the band above the floor, and a branch that falls to the floor bounds every
motion there as one that comes to rest (infeasible, step 4). The
MVC, the switching function and the branches run on the faithful method's compiled engine over
one table of path coefficients (:class:`toppbench.methods.phase_plane.table.PathTable`); the
profile is the branches' own knots as a :class:`toppbench.methods.solution.SmoothPhaseProfile`
(cap slides as b = c² with exact slopes), checked at every knot before it is returned
(:mod:`toppbench.methods.phase_plane.assembly`). The switching-point search, the stops and the
cap slides are modules of :mod:`toppbench.methods.phase_plane` of their own; this module is the
loop. The previous SciPy engine with its dense constant-s̈ profile is the tests' oracle
(tests/oracle_solves.py).
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from toppbench.methods.base import MethodOptions, Option, OptionKind, register
from toppbench.methods.phase_plane.assembly import (
    KnotProfile,
    PieceKind,
    ProfilePiece,
    continues_profile,
    finish,
    on_curve,
    same_mvc_point,
)
from toppbench.methods.phase_plane.feasibility import (
    Feasibility,
    Obstruction,
    infeasible_solution,
    unreachable_boundary,
)
from toppbench.methods.phase_plane.integrator import (
    BACKWARD,
    ENGINE_OPTIONS,
    FORWARD,
    BranchEvent,
    BranchStop,
    CompiledBranch,
    CompiledIntegrator,
    EventKind,
    NoTableError,
    StopKind,
    engine_for,
    warm_up,
)
from toppbench.methods.phase_plane.stops import InadmissibleStop, path_stops, stop_point
from toppbench.methods.phase_plane.switching_points import (
    START_TOLERANCE,
    LazyList,
    MvcAnalysis,
    PointKind,
    SwitchingPoint,
    with_stops,
)
from toppbench.methods.phase_plane.velocity_cap import SlideEnd, cap_curve, ride_cap
from toppbench.methods.solution import Solution, Status
from toppbench.robots.problem import PathProblem

MAX_SWITCHING_POINTS = 200
"""Most switching points one solve takes before it gives up (``failed``)."""


def forward_failure(problem: PathProblem, final, forward, s_from: float) -> Solution:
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
                  start: tuple[float, float], floor: bool = False) -> Solution:
    """``infeasible`` where a forward branch from the start or from a point on the MVC (or the
    final braking branch) comes to rest before the path's end, or (``floor``) falls to the floor
    of the admissible path speeds (slower ones inadmissible: centripetal terms help against gravity).

    Every motion passes the branch's start at most as fast (the MVC bounds ṡ; the start and end
    speeds are given), so it stays under the branch beyond (the branch's s̈ is the extreme one,
    and two phase curves of one equation do not cross): it is at rest (or at the floor) where the
    branch is, and there the determining row leaves only s̈ pointing back (or down).
    """
    row = int(branch.rows[-1]) if branch.rows.size else -1
    limits = (problem.constraint_names[row],) if row >= 0 else ()
    bound = f": {limits[0]} leaves no s̈ that moves on" if limits else ""
    where = (f"falls to the floor of the admissible path speeds here (path speed {stop.path_velocity:.6g}; "
             "slower ones are inadmissible)") if floor else "comes to rest here"
    detail = f"{which} (s={start[0]:.6g}, path speed {start[1]:.6g}) {where}, and no motion is faster{bound}"
    return infeasible_solution(Feasibility(False, Obstruction.PATH, stop.s, limits, detail))


@register("switching-robust")
class SwitchingRobustMethod:
    """The switching method with switching points on the MVC (Pham 2014's completion).

    Options (``MethodOptions.extra``): ``rtol`` (1e-10) and ``atol`` (1e-11) of the compiled
    integrator, ``mvc_grid`` (2000 intervals to locate switching points), ``singular_step``
    (1e-6). ``grid`` is ignored.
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
        try:
            integrator, feasibility = engine_for(problem, options)
        except NoTableError as error:
            return error.answer()
        if not feasibility.feasible:
            return infeasible_solution(feasibility, time.process_time() - start)
        setup_s = time.process_time() - start
        start = time.process_time()
        try:
            solution = RobustSolve(problem, integrator, options).run()
        except (ArithmeticError, ValueError, RuntimeError) as error:  # a root finding's breakdown: an honest status
            solution = Solution(Status.FAILED,
                                f"the switching-point search broke down: {type(error).__name__}: {error}")
        return Solution(solution.status, solution.message, solution.profile, setup_s=setup_s,
                        solve_s=time.process_time() - start, details={**solution.details, "engine": "compiled"})


class RobustSolve:
    """One solve of ``switching-robust``: the algorithm of the module docstring on the compiled
    engine (the profile is the branches' own knots)."""

    def __init__(self, problem: PathProblem, integrator: CompiledIntegrator, options: MethodOptions) -> None:
        self.problem = problem
        self.integrator = integrator
        self.table = integrator.table
        self.analysis = MvcAnalysis(problem, int(options.get("mvc_grid", 2000)),
                                    float(options.get("singular_step", 1e-6)), table=self.table)
        self.step = float(options.get("singular_step", 1e-6))
        self.stops: list[SwitchingPoint] = []
        self.profile = KnotProfile()
        self.points_used: list[dict] = []
        self.candidates: LazyList | None = None  # computed only if a forward curve reaches the MVC
        # The first braking arc from a switching point on the MVC that came to rest (with its point).
        self.stalled: tuple[SwitchingPoint, CompiledBranch, BranchStop] | None = None
        self.arc_hits: list[float] = []  # where the braking arcs tried for the current hit reached the MVC
        self.passed_above: set[float] = set()  # s* of singular points just before the hit, passed above ṡ*

    def run(self) -> Solution:
        problem = self.problem
        refused = self._boundary_above_mvc() or self._find_stops()
        if refused is not None:
            return refused
        final = self.integrator.branch((1.0, problem.end_path_speed), BACKWARD, s_end=self.branch_end(1.0, BACKWARD))
        if final.stop is not None and (final.stop.kind is StopKind.STALL or self._on_floor(final.stop)):
            return _came_to_rest(problem, final, final.stop, "the latest braking into the end",
                                 (1.0, problem.end_path_speed), floor=final.stop.kind is StopKind.MVC)
        if final.stop is not None and final.stop.kind not in (StopKind.MVC, StopKind.PATH_STOP):
            return Solution(Status.FAILED, f"final backward branch {final.stop}")
        self.final = final
        current, start_kind = (0.0, problem.start_path_speed), PointKind.START
        for _ in range(MAX_SWITCHING_POINTS):
            step = self._forward_or_slide(current, start_kind)
            if isinstance(step, Solution):
                return step
            if isinstance(step, _Restart):
                current, start_kind = step.start, step.kind
                continue
            outcome = self._brake_before(step)
            if isinstance(outcome, Solution):
                return outcome
            current, start_kind = outcome.forward_start, outcome.kind
        return Solution(Status.FAILED, f"more than {MAX_SWITCHING_POINTS} switching points")

    def _on_floor(self, stop: BranchStop) -> bool:
        """Whether a branch stopped where its s̈ interval closed at the floor of the admissible
        path speeds (not at the MVC): a stop no faster motion avoids."""
        return stop.kind is StopKind.MVC and self.analysis.on_floor(stop.s, stop.path_velocity)

    def _boundary_above_mvc(self) -> Solution | None:
        """``infeasible`` where a boundary path speed is above the MVC, else None."""
        problem = self.problem
        for label, s_end, speed in (("start", 0.0, problem.start_path_speed), ("end", 1.0, problem.end_path_speed)):
            limit = float(self.analysis.at(s_end)[0])
            if speed > limit * (1.0 + 1e-12):
                return Solution(Status.INFEASIBLE, f"{label} path speed {speed:g} is above the maximum-velocity curve "
                                f"({limit:.6g}) at s={s_end:g}")
        return None

    def _find_stops(self) -> Solution | None:
        """The stops of the path (dq/ds = 0) as switching points: no branch crosses one, each
        stops ``singular_step`` short. ``failed`` where one cannot be handled, else None."""
        step, table = self.step, self.table
        for s_stop in path_stops(table, self.problem.path):
            try:
                point = stop_point(table, self.problem.constraint_limit, float(s_stop), step)
            except InadmissibleStop as closed:  # no motion passes the stop
                return infeasible_solution(Feasibility(False, Obstruction.PATH, closed.s, (), closed.detail))
            if point is None or not step < s_stop < 1.0 - step:
                where = "no limit bounds the path speed there" if point is None else "next to an end of the path"
                return Solution(Status.FAILED, f"the path stops (dq/ds = 0 on every joint) at s={s_stop:.9g} and "
                                f"{where}: a singular configuration this method does not handle")
            self.stops.append(point)
        return None

    def branch_end(self, s0: float, direction: int) -> float | None:
        """The far end of a branch from s0: just short of the next stop that way (None: the path's end)."""
        step = self.step
        ahead = [p.s - direction * step for p in self.stops if direction * (p.s - s0) > 0.5 * step]
        return (min(ahead) if direction == FORWARD else max(ahead)) if ahead else None

    def next_stop(self, s0: float) -> float | None:
        """The next stop of the path after s0 (None: there is none)."""
        end = self.branch_end(s0, FORWARD)
        return None if end is None else end + self.step

    def _slide(self, s_start: float):
        """:func:`ride_cap` from s_start, up to the next stop of the path."""
        return ride_cap(self.problem, self.final, s_start, self.table.row_coefficients,
                        self.branch_end(s_start, FORWARD), self.next_stop(s_start))

    def _joined_final(self, s: float) -> Solution:
        """The answer with the final braking branch from s on."""
        self.profile.add(ProfilePiece(self.final.curve.cut(s, 1.0), self.final))
        return finish(self.problem, self.table, self.profile, self.points_used)

    def _forward_or_slide(self, current: tuple[float, float], start_kind: PointKind) -> Solution | _Restart | _Hit:
        """From ``current``: a forward branch (or, from a velocity-cap point, a slide along the
        cap) and what ended it: the answer, a restart from where a slide leaves the cap, or where
        the profile must brake before (:class:`_Hit`)."""
        problem, final, profile = self.problem, self.final, self.profile
        capped = problem.robot.velocity_limit is not None
        # From a velocity-cap switching point the arm can brake as fast as the cap falls and
        # accelerate faster: the optimal curve rides the cap from there (a forward branch
        # would leave it upwards, through the velocity rows).
        slide = self._slide(current[0]) if capped and start_kind is PointKind.VELOCITY_CAP else None
        mvc_end = None  # the forward branch's stop on the MVC where the profile ends there
        hit_kind: StopKind | None = None  # None: a slide from a velocity-cap point
        if slide is not None:
            s_hit = current[0]
        elif start_kind is PointKind.SINGULAR and (joined := self._bridge_meets_final(current[0])) is not None:
            return joined
        else:
            forward = self.integrator.branch(current, FORWARD, meet=final.curve,
                                             start_tolerance=0.0 if start_kind is PointKind.START else START_TOLERANCE,
                                             s_end=self.branch_end(current[0], FORWARD))
            last = forward.events[-1] if forward.events else None
            if forward.stop is None and last is not None and last.kind is EventKind.MEET:
                profile.add(ProfilePiece(forward.curve, forward))
                return self._joined_final(last.s)
            if forward.stop is not None and forward.stop.kind is StopKind.MVC and on_curve(final.curve, forward.stop):
                # The MVC reached where the final branch touches it (both pass a singular
                # point of the MVC there): the two meet at that point.
                profile.add(ProfilePiece(forward.curve, forward))
                return self._joined_final(forward.stop.s)
            if forward.stop is not None and (forward.stop.kind is StopKind.STALL or self._on_floor(forward.stop)):
                return _came_to_rest(problem, forward, forward.stop, "the fastest motion through", current,
                                     floor=forward.stop.kind is StopKind.MVC)
            if forward.stop is None or forward.stop.kind not in (StopKind.MVC, StopKind.PATH_STOP):
                return forward_failure(problem, final, forward, current[0])
            profile.add(ProfilePiece(forward.curve, forward))
            s_hit, hit_kind = forward.stop.s, forward.stop.kind
            mvc_end = forward.stop if hit_kind is StopKind.MVC else None
            if mvc_end is not None and final.stop is not None and same_mvc_point(mvc_end, final.stop, self.step):
                # The final branch reached the MVC where this one did, from the other side (a
                # trough of the MVC, e.g. at a singular point): the two meet there.
                return self._joined_final(s_hit)
            slide = self._slide(s_hit) if capped and hit_kind is not StopKind.PATH_STOP else None
        if slide is None:
            return _Hit(s_hit, hit_kind, mvc_end)
        piece, kind, s_exit = slide
        profile.add(ProfilePiece(cap_curve(problem, piece), None, piece.label))
        self.points_used.append({"s": float(piece.s[0]), "path_velocity": float(piece.path_velocity[0]),
                                 "kind": PointKind.CAP_ENTER.value, "reached_mvc_at": s_hit})
        if kind is SlideEnd.MEET:
            return self._joined_final(s_exit)
        if kind is SlideEnd.LEAVE:  # the cap rises faster than the arm can accelerate: leave it below
            start = (s_exit, float(piece.path_velocity[-1]))
            self.points_used.append({"s": s_exit, "path_velocity": start[1], "kind": PointKind.CAP_LEAVE.value,
                                     "reached_mvc_at": s_hit})
            return _Restart(start, PointKind.CAP_LEAVE)
        # The cap falls too fast, or the torque MVC drops below it: brake before.
        return _Hit(s_exit, hit_kind, None)

    def _bridge_meets_final(self, s_forward: float) -> Solution | None:
        """The answer where the final branch ends (on the MVC, at a singular point's V) before the
        singular point's accelerating arc would start, ``s_forward``, and the bridge crosses it: the
        profile takes the final branch from the crossing (a forward arc from s_forward would start
        above the final branch and never meet it). None where they do not cross."""
        profile, final = self.profile, self.final.curve
        low = final.s_range[0]
        if not (low < s_forward <= profile.s_end and profile.s_end - low <= 2.0 * self.step):
            return None

        def gap(s: float) -> float:
            return profile.speed(s) - final.speed_at(s)

        s = np.linspace(low, s_forward, 17)
        values = np.array([gap(x) for x in s])
        cross = np.flatnonzero((values[:-1] <= 0.0) & (values[1:] > 0.0))
        if cross.size == 0:
            return None
        k = int(cross[0])
        s_meet = float(brentq(gap, s[k], s[k + 1], xtol=1e-15)) if values[k] < 0.0 else float(s[k])
        profile.cut(s_meet)
        return self._joined_final(s_meet)

    def _candidate_groups(self, hit: _Hit, candidates: LazyList) -> Iterator[Iterable[SwitchingPoint]]:
        """The switching points a braking arc before ``hit`` may leave from, in groups tried in
        turn (each computed only if the ones before yield no arc): the grid's ``candidates``,
        then what the grid's search can miss."""
        analysis = self.analysis
        yield candidates
        if hit.kind is StopKind.MVC:
            # A grid interval may hold several turns of Δ (its root finding sees one): the
            # turns just after s_hit on a finer scan are the candidates the grid missed.
            yield analysis.turns_after(hit.s)
        # The turn of Δ a singular step beside a singular point, inside the margin of the
        # grid's search (see MvcAnalysis.turns_next_to).
        yield [turn for point in candidates if point.kind is PointKind.SINGULAR and point.s > hit.s
               for turn in analysis.turns_next_to(point)]
        # A turn of Δ beside a singular point of a grid interval that shows no turn (see
        # MvcAnalysis.turns_beside_hidden).
        yield analysis.turns_beside_hidden(hit.s)
        # The turn of Δ just before where a braking arc tried so far ran into the MVC (see
        # MvcAnalysis.turns_before), in increasing s.
        yield sorted({turn.s: turn for s_mvc in self.arc_hits
                      for turn in analysis.turns_before(s_mvc)}.values(), key=lambda point: point.s)
        if hit.mvc_end is not None:
            # A singular point the forward branch passed a hair before its stop, above ṡ* (the
            # V of the MVC there narrower than the branch's steps): the braking arc into it.
            speed = hit.mvc_end.path_velocity
            passed = [point for point in itertools.takewhile(lambda point: point.s <= hit.s, candidates)
                      if point.kind is PointKind.SINGULAR and point.s > hit.s - self.step
                      and point.path_velocity < speed]
            self.passed_above = {point.s for point in passed}
            yield passed

    def _brake_before(self, hit: _Hit) -> Solution | SwitchingPoint:
        """The braking arc from the first switching point after ``hit`` that meets the profile,
        put in the profile: the point (its forward start is the next branch's), or ``failed``."""
        analysis, profile = self.analysis, self.profile
        if self.candidates is None:
            self.candidates = LazyList(with_stops(analysis.iter_switching_points(), self.stops, analysis.s))
        so_far = profile.curve()
        self.arc_hits, self.passed_above = [], set()
        chosen = next((arc for group in self._candidate_groups(hit, self.candidates)
                       if (arc := self._braking_arc(group, hit, so_far)) is not None), None)
        if chosen is None and self.stalled is not None:
            # Every motion passes below a braking arc from a point on the MVC (one above it could
            # not brake enough to pass that point under the MVC): where it comes to rest, so do they.
            point, braking, rest = self.stalled
            return _came_to_rest(self.problem, braking, rest, "the latest braking into the switching point",
                                 point.backward_start, floor=rest.kind is StopKind.MVC)
        if chosen is None:
            reached = "a stop of the path" if hit.kind is StopKind.PATH_STOP else "the maximum-velocity curve"
            message = (f"forward branch reached {reached} at s={hit.s:.9g} "
                       "and no switching point after it yields a braking arc that meets the profile")
            floor = (analysis.s > hit.s) & analysis.floor
            if np.any(floor):
                message += (f"; at s={float(analysis.s[floor][0]):.6g} the maximum-velocity curve is 0 (no path speed "
                            "found admissible there)")
            return Solution(Status.FAILED, message)
        point, braking, meet = chosen
        profile.cut(meet.s)
        # Switching points the new braking arc passed under are no longer on the profile.
        self.points_used = [p for p in self.points_used if p["s"] < meet.s]
        profile.add(ProfilePiece(braking.curve, braking))
        if point.bridge is not None:  # through the singular point, from one arc's start to the other's
            profile.add(ProfilePiece(point.bridge, None, "singular point", kind=PieceKind.BRIDGE))
        self.points_used.append({"s": point.s, "path_velocity": point.path_velocity, "kind": point.kind.value,
                                 "reached_mvc_at": hit.s})
        return point

    def _braking_arc(self, points, hit: _Hit, so_far) -> tuple[SwitchingPoint, CompiledBranch, BranchEvent] | None:
        """The first of ``points`` after the hit whose braking arc meets the profile: (point,
        arc, meet), or None."""
        profile, s_hit, mvc_end = self.profile, hit.s, hit.mvc_end
        for point in points:
            if point.s <= s_hit + 1e-12 and not (point.kind is PointKind.SINGULAR and point.s in self.passed_above):
                continue
            # The braking arc must meet the profile built so far; where it does, the
            # profile beyond is replaced (it may pass under several earlier pieces).
            braking = self.integrator.branch(point.backward_start, BACKWARD, meet=so_far,
                                             start_tolerance=START_TOLERANCE,
                                             s_end=self.branch_end(point.backward_start[0], BACKWARD))
            end = braking.events[-1] if braking.events else None
            if (braking.stop is not None and self.stalled is None and braking.stop.s > self.step
                    # not at the path's start (a motion may start at rest)
                    and (braking.stop.kind is StopKind.STALL or self._on_floor(braking.stop))):
                self.stalled = (point, braking, braking.stop)
            # A meet is where the arc crosses the profile, not where it enters the profile's
            # s-range above it (the end of a branch stopped below the arc).
            if (braking.stop is None and end is not None and end.kind is EventKind.MEET
                    and continues_profile(profile, end)):
                return point, braking, end
            if braking.stop is not None and braking.stop.kind is StopKind.MVC:
                self.arc_hits.append(braking.stop.s)
                # Reaching the MVC exactly where the profile rides it (a slide along a
                # velocity cap) is meeting the profile there.
                s_c, sd_c = braking.stop.s, braking.stop.path_velocity
                on_profile = profile.speed(s_c) if s_c <= profile.s_end else math.nan
                if np.isfinite(on_profile) and abs(on_profile - sd_c) <= 1e-7 * max(sd_c, 1e-12):
                    return point, braking, BranchEvent(EventKind.MEET, s_c, sd_c)
                # So is reaching it where the forward branch did, from the other side.
                if mvc_end is not None and same_mvc_point(mvc_end, braking.stop, self.step):
                    return point, braking, BranchEvent(EventKind.MEET, min(s_c, s_hit), sd_c)
        return None


@dataclass(frozen=True)
class _Hit:
    """Where a forward branch (or a slide) ended and the profile must brake before: s, the stop's
    kind (None: a slide from a velocity-cap point), and the branch's stop on the MVC where it
    ended there (else None)."""

    s: float
    kind: StopKind | None
    mvc_end: BranchStop | None


@dataclass(frozen=True)
class _Restart:
    """A new forward branch from ``start`` (where a slide left the cap), of start kind ``kind``."""

    start: tuple[float, float]
    kind: PointKind
