"""The switching method of Kulakov et al. (2007), faithful to the paper (name ``switching``).

The paper's algorithm (section 3, second branch), with I = s in [0, 1]:

1. the path q(s) is given (a :class:`toppbench.robots.path.Path`);
2. the n path-projected equations (9) come from :meth:`robots.problem.PathProblem.path_dynamics`;
3. the determining joint at each end is the one whose equation, with its force at the bound,
   gives the smallest |s̈|;
4. its force sign comes from (18) at the start and (19) at the end;
5. the determining equation is integrated FORWARD in time from (s, ṡ) = (0, 0) and BACKWARD
   in time from (1, 0) with an event-locating integrator (see the end of this docstring). During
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

The integration (step 5) runs on the compiled engine (:mod:`toppbench.methods.phase_plane.integrator`,
:mod:`toppbench.methods.phase_plane.kernels`): the branch is integrated in s rather than in time, with state
(ṡ², t), which describes the same phase curves; its event location finds the paper's moments
(another joint at its bound, a zero of m_j, the intersection) to the integrator's tolerance. The
returned profile is a :class:`toppbench.methods.solution.SmoothPhaseProfile` on the integrator's
own steps (plus one half step in each), with s̈ exact from the dynamics at every knot and
one-sided where the determining joint changes. The previous SciPy integrator (in time, DOP853)
with its dense constant-s̈ profile is the test oracle (tests/oracle_solves.py).
"""

from __future__ import annotations

import math
import time

from toppbench.methods.base import MethodOptions, register
from toppbench.methods.phase_plane.feasibility import infeasible_solution, unreachable_boundary
from toppbench.methods.phase_plane.integrator import (
    BACKWARD,
    ENGINE_OPTIONS,
    FORWARD,
    CompiledIntegrator,
    EventKind,
    KnotCurve,
    NoTableError,
    StopKind,
    engine_for,
    warm_up,
)
from toppbench.methods.solution import Solution, Status
from toppbench.robots.problem import PathProblem


@register("switching")
class SwitchingMethod:
    """Kulakov et al. (2007), faithful: one switch between a forward and a backward branch.

    Options (``MethodOptions.extra``): ``rtol`` (1e-10) and ``atol`` (1e-11) of the compiled
    integrator. ``grid`` is ignored.
    """

    name = "switching"
    uses_grid = False
    option_schema = ENGINE_OPTIONS

    def warm_up(self) -> float:
        """Compile or load the engine's kernels once; CPU seconds spent (reported apart)."""
        return warm_up()

    def solve(self, problem: PathProblem, options: MethodOptions) -> Solution:
        setup_start = time.process_time()
        if problem.robot.has_kinematic_limits:
            return Solution(Status.UNSUPPORTED, "the paper's method bounds joint torques only; use switching-robust "
                            "for joint velocity or acceleration limits")
        try:
            integrator, feasibility = engine_for(problem, options)
        except NoTableError as error:
            return error.answer()
        if not feasibility.feasible:
            return infeasible_solution(feasibility, time.process_time() - setup_start)
        setup_s = time.process_time() - setup_start
        start = time.process_time()
        solution = self._solve_compiled(problem, integrator)
        solve_s = time.process_time() - start
        return Solution(solution.status, solution.message, solution.profile, setup_s=setup_s, solve_s=solve_s,
                        details={**solution.details, "engine": "compiled"})

    def _solve_compiled(self, problem: PathProblem, integrator: CompiledIntegrator) -> Solution:
        """Steps 5-6 on the compiled engine; the profile is the integrator's own knots."""
        backward = integrator.branch((1.0, problem.end_path_speed), BACKWARD)
        details: dict = {"backward_switches": [event.as_record() for event in backward.events]}
        if backward.stop is not None and backward.stop.kind is not StopKind.MVC:
            return Solution(Status.FAILED, f"backward branch: {backward.stop}", details=details)
        if backward.stop is not None and backward.s_range[0] >= 1.0 - 1e-12:
            return Solution(Status.INFEASIBLE, f"end path speed is above the maximum-velocity curve: {backward.stop}",
                            details=details)
        s_low = backward.s_range[0]
        forward = integrator.branch((0.0, problem.start_path_speed), FORWARD, meet=backward.curve)
        details["forward_switches"] = [event.as_record() for event in forward.events]
        if forward.stop is not None:
            if forward.stop.kind is StopKind.MVC and forward.curve.s.size < 2:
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
        braking = backward.curve.cut(s_meet, 1.0)
        profile = KnotCurve.join([forward.curve, braking]).profile()
        backward_time = backward.time_at(s_meet)  # the branch's time runs from s = 1 back to s_meet
        integrated = float(forward.times[-1]) + backward_time
        names = problem.constraint_names
        details.update(
            {
                "switching_point": {"s": s_meet, "path_velocity": sd_meet},
                "integrated_duration": integrated,
                "time_law_duration": profile.time_law().duration,
                "profile_knots": int(profile.s.size),
                "determining_joint": forward.determining(names, 0.0, s_meet) + backward.determining(names, s_meet, 1.0),
                "switch_count": sum(1 for event in forward.events + backward.events
                                    if event.kind in (EventKind.CONSTRAINT, EventKind.INERTIA_SIGN))
                + 1,
            }
        )
        return Solution(Status.OK, "", profile, details=details)
