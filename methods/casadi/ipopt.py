"""Direct transcription with CasADi + Ipopt (name ``casadi``).

The convex-optimization TOPP of Verscheure et al. (IEEE TAC 54(10), 2009) on N intervals of
s, in one of three schemes (option ``discretization``):

* ``"hermite"`` (default) and ``"quadratic"``, second order: b = ṡ² a cubic Hermite (resp. C¹
  quadratic) in s with s̈ continuous, every limit row imposed at the gridpoints and at each
  interval's Bernstein control values, so that it holds between gridpoints too; gridpoints
  graded towards a rest end under viscous friction; objective max ∫ b ds (a linear program
  without viscous friction). See :mod:`toppbench.methods.casadi.transcription`. The answer
  is a :class:`~toppbench.methods.solution.SmoothPhaseProfile`.
* ``"endpoints"`` and ``"midpoint"``, first order, on the N+1 uniform gridpoints with the path
  speed itself as the variable:

  - variables ``w_i = ṡ_i = √b_i >= 0``. With √b as the variable the viscous term p √b is the
    smooth p w, and nothing is evaluated at a square root's singular point;
  - ``a_i = (w_i+1² − w_i²) / (2 Δs)``, the constant s̈ on interval i;
  - objective ``Σ 2 Δs / (w_i + w_i+1)``, the exact time of constant-s̈ intervals; Ipopt's
    interior point keeps every free w_i > 0 (only w_0 and w_N are fixed, by the boundary
    speeds);
  - the limit rows ``−1 <= (m a + n b + p √b + r + c) / τmax <= 1`` (torques, then joint
    acceleration and velocity limits, :meth:`robots.problem.PathProblem.path_constraints`):
    ``"endpoints"`` at BOTH gridpoints of each interval, with that interval's a and the
    gridpoint's own b (toppra's interpolation scheme: conservative by O(Δs) in time);
    ``"midpoint"`` (Verscheure's choice) once per interval at its midpoint with
    b = (b_i + b_i+1)/2 (violates by O(Δs) at the gridpoints).

  The answer is a constant-s̈ :class:`~toppbench.methods.solution.PhaseProfile`.

Viscous friction is modelled exactly by the p √b term. It makes the problem NON-CONVEX (the
convexity of Verscheure's formulation rests on the constraints being linear in (a, b)), so
Ipopt returns a local solution.

The NLP is built symbolically once per shape (rows, N, scheme) with every path coefficient,
interval length, torque limit and boundary speed as a parameter, and cached: a second problem
of the same shape reuses it. Building is timed as setup (with the coefficient evaluation); the
Ipopt call is the solve. Ipopt prints nothing unless ``verbose``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from toppbench.methods.base import MethodOptions, Option, OptionKind, register
from toppbench.methods.casadi import transcription
from toppbench.methods.phase_plane.feasibility import check_feasibility, infeasible_solution
from toppbench.methods.solution import PhaseProfile, Solution, Status
from toppbench.robots.problem import PathProblem

DISCRETIZATIONS = ("hermite", "quadratic", "endpoints", "midpoint")

# Ipopt return status -> our Status; anything else is 'failed' with Ipopt's word for it.
IPOPT_STATUS = {
    "Solve_Succeeded": Status.OK,
    "Solved_To_Acceptable_Level": Status.OK,
    "Infeasible_Problem_Detected": Status.INFEASIBLE,
    "Maximum_Iterations_Exceeded": Status.FAILED,
    "Maximum_CpuTime_Exceeded": Status.TIMEOUT,
    "Maximum_WallTime_Exceeded": Status.TIMEOUT,
    "Restoration_Failed": Status.FAILED,
    "Error_In_Step_Computation": Status.FAILED,
    "Not_Enough_Degrees_Of_Freedom": Status.ERROR,
    "Invalid_Number_Detected": Status.ERROR,
}


@dataclass
class _Nlp:
    solver: Any
    n_points: int
    build_s: float
    builds: int = 1


_CACHE: dict[tuple, _Nlp] = {}
BUILD_COUNT = {"count": 0}


def _build(dof: int, grid: int, scheme: str, verbose: bool, tolerance: float | None = None) -> _Nlp:
    import casadi as ca

    start = time.process_time()
    n_points = 2 * grid if scheme == "endpoints" else grid
    w = ca.SX.sym("w", grid + 1)
    step = ca.SX.sym("ds")
    inertia = ca.SX.sym("m", n_points, dof)
    quadratic = ca.SX.sym("n", n_points, dof)
    viscous = ca.SX.sym("p", n_points, dof)
    offset = ca.SX.sym("r", n_points, dof)  # gravity plus Coulomb
    inverse_limit = ca.SX.sym("inv_tau", 1, dof)
    accel = (w[1:] ** 2 - w[:-1] ** 2) / (2.0 * step)
    if scheme == "endpoints":
        # Rows 2i and 2i+1: interval i at its left and right gridpoint.
        a_at = ca.vertcat(*[accel[i // 2] for i in range(n_points)])
        w_at = ca.vertcat(*[w[i // 2 + (i % 2)] for i in range(n_points)])
        b_at = w_at**2
    else:
        a_at = accel
        b_at = (w[:-1] ** 2 + w[1:] ** 2) / 2.0
        w_at = ca.sqrt(b_at)
    ones = ca.DM.ones(1, dof)
    torque = inertia * (a_at @ ones) + quadratic * (b_at @ ones) + viscous * (w_at @ ones) + offset
    scaled = torque * (ca.DM.ones(n_points, 1) @ inverse_limit)
    constraints = ca.reshape(scaled.T, -1, 1)
    objective = ca.sum1(2.0 * step / (w[:-1] + w[1:]))
    parameters = ca.vertcat(
        step,
        ca.reshape(inertia, -1, 1),
        ca.reshape(quadratic, -1, 1),
        ca.reshape(viscous, -1, 1),
        ca.reshape(offset, -1, 1),
        inverse_limit.T,
    )
    solver = ca.nlpsol("topp", "ipopt", {"x": w, "p": parameters, "f": objective, "g": constraints},
                       ipopt_options(verbose, tolerance))
    BUILD_COUNT["count"] += 1
    return _Nlp(solver, n_points, time.process_time() - start)


def ipopt_options(verbose: bool, tolerance: float | None = None) -> dict[str, Any]:
    """Ipopt's settings; ``tolerance`` (option ``tolerance``) replaces both its ``tol`` and its
    ``acceptable_tol``, so that it never stops at a looser "acceptable" point (measured with the
    default 1e-7: on the viscous problems T at N = 4000 lies 1e-5 above the converged value)."""
    return {
        "print_time": False,
        "ipopt.print_level": 5 if verbose else 0,
        "ipopt.sb": "yes",
        "ipopt.max_iter": 3000,
        "ipopt.tol": 1e-10 if tolerance is None else tolerance,
        "ipopt.acceptable_tol": 1e-7 if tolerance is None else tolerance,
        "ipopt.mu_strategy": "adaptive",
    }


def _build_second_order(scheme: str, rows: int, grid: int, viscous: bool, verbose: bool,
                        tolerance: float | None = None) -> _Nlp:
    import casadi as ca

    start = time.process_time()
    options = ipopt_options(verbose, tolerance)
    if not viscous:
        # A linear program: Ipopt need not re-evaluate constant derivatives. (Mehrotra's
        # predictor-corrector would save iterations, 22 instead of 27 on the UR5 path at
        # N = 1000, but then Ipopt no longer detects an infeasible problem: it runs to max_iter.)
        options.update({"ipopt.hessian_constant": "yes", "ipopt.jac_c_constant": "yes", "ipopt.jac_d_constant": "yes"})
    solver = ca.nlpsol("topp", "ipopt", transcription.build(scheme, rows, grid, viscous), options)
    BUILD_COUNT["count"] += 1
    return _Nlp(solver, 2 * grid + 1, time.process_time() - start)


def nlp_for(dof: int, grid: int, scheme: str, verbose: bool = False, viscous: bool = False,
            tolerance: float | None = None) -> tuple[_Nlp, bool]:
    """The cached NLP for this shape and Ipopt ``tolerance``, building it on first use: (nlp, built_now).

    ``dof`` counts the limit rows per point; ``viscous`` matters for the second-order schemes only.
    """
    second_order = scheme in transcription.SCHEMES
    key = (dof, grid, scheme, verbose, viscous and second_order, tolerance)
    if key in _CACHE:
        return _CACHE[key], False
    if second_order:
        _CACHE[key] = _build_second_order(scheme, dof, grid, viscous, verbose, tolerance)
    else:
        _CACHE[key] = _build(dof, grid, scheme, verbose, tolerance)
    return _CACHE[key], True


def _collocation_s(grid: int, scheme: str) -> np.ndarray:
    s = np.linspace(0.0, 1.0, grid + 1)
    if scheme == "endpoints":
        return np.repeat(s, 2)[1:-1]  # 0, s1, s1, s2, s2, ..., 1: each interval's two ends
    return (s[:-1] + s[1:]) / 2.0




def ipopt_solution(return_status: str, iterations: int) -> tuple[Status, str]:
    """Our status and message for Ipopt's return status."""
    status = IPOPT_STATUS.get(return_status, Status.FAILED)
    message = "" if return_status == "Solve_Succeeded" else f"Ipopt: {return_status}"
    return status, message


def _solve_first_order(problem: PathProblem, grid: int, scheme: str, options: MethodOptions, start: float) -> Solution:
    """The ``endpoints`` / ``midpoint`` schemes (w = ṡ at uniform gridpoints)."""
    limit = problem.constraint_limit
    nlp, built = nlp_for(limit.size, grid, scheme, options.verbose, tolerance=_tolerance(options))
    s_grid = np.linspace(0.0, 1.0, grid + 1)
    d = problem.path_constraints(_collocation_s(grid, scheme))
    parameters = np.concatenate(
        (
            [1.0 / grid],
            d.inertia.ravel(order="F"),
            d.quadratic.ravel(order="F"),
            d.viscous.ravel(order="F"),
            (d.gravity + d.coulomb).ravel(order="F"),
            1.0 / limit,
        )
    )
    warm = options.get("warm_start", None)
    guess = (np.interp(s_grid, warm.s, warm.path_velocity) if warm is not None
             else transcription.slow_profile(problem, s_grid))
    lower = np.zeros(grid + 1)
    upper = np.full(grid + 1, np.inf)
    lower[0] = upper[0] = problem.start_path_speed
    lower[-1] = upper[-1] = problem.end_path_speed
    guess = np.clip(guess, lower, np.where(np.isfinite(upper), upper, guess))
    setup_s = time.process_time() - start
    start = time.process_time()
    result = nlp.solver(x0=guess, p=parameters, lbx=lower, ubx=upper, lbg=-1.0, ubg=1.0)
    solve_s = time.process_time() - start
    stats = nlp.solver.stats()
    return_status = str(stats.get("return_status", "unknown"))
    status, message = ipopt_solution(return_status, int(stats.get("iter_count", -1)))
    details = {
        "discretization": scheme,
        "iterations": int(stats.get("iter_count", -1)),
        "return_status": return_status,
        "nlp_built": built,
        "nlp_build_s": nlp.build_s if built else 0.0,
        "warm_start": warm is not None,
    }
    speeds = np.maximum(np.asarray(result["x"], dtype=float).ravel(), 0.0)
    profile = None
    if np.all(np.isfinite(speeds)) and np.all(speeds[:-1] + speeds[1:] > 0.0):
        profile = PhaseProfile(s_grid, speeds)
    return Solution(status, message, profile, setup_s, solve_s, details)


def _tolerance(options: MethodOptions) -> float | None:
    value = options.get("tolerance", None)
    if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))
                              or not 0.0 < float(value) < 1.0):
        raise ValueError(f"tolerance: expected a number in (0, 1) (Ipopt's tol and acceptable_tol), got {value!r}")
    return None if value is None else float(value)


MAX_REST_GRADING = 4.0


def _rest_grading(options: MethodOptions) -> float:
    """Option ``rest_grading``: the power of the knot spacing towards an end at rest under
    viscous friction (:func:`transcription.knots`; 0 is uniform), default 2."""
    value = options.get("rest_grading", 2.0)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 <= float(value) <= MAX_REST_GRADING:
        raise ValueError(f"rest_grading: expected a number from 0 to {MAX_REST_GRADING:g} (the knot spacing's power "
                         f"towards an end at rest; 0 is uniform), got {value!r}")
    return float(value)


def _solve_second_order(problem: PathProblem, grid: int, scheme: str, options: MethodOptions, start: float) -> Solution:
    warm = options.get("warm_start", None)
    transcribed = transcription.transcribe(problem, grid, scheme, warm, _rest_grading(options))
    _, rows, _, viscous = transcribed.shape
    nlp, built = nlp_for(rows, grid, scheme, options.verbose, viscous, _tolerance(options))
    setup_s = time.process_time() - start
    start = time.process_time()
    result = nlp.solver(x0=transcribed.x0, p=transcribed.p, lbx=transcribed.lbx, ubx=transcribed.ubx,
                        lbg=transcribed.lbg, ubg=transcribed.ubg)
    solve_s = time.process_time() - start
    stats = nlp.solver.stats()
    return_status = str(stats.get("return_status", "unknown"))
    iterations = int(stats.get("iter_count", -1))
    status, message = ipopt_solution(return_status, iterations)
    details = {
        "discretization": scheme,
        "iterations": iterations,
        "return_status": return_status,
        "nlp_built": built,
        "nlp_build_s": nlp.build_s if built else 0.0,
        "warm_start": warm is not None,
    }
    profile = None
    x = np.asarray(result["x"], dtype=float).ravel()
    if np.all(np.isfinite(x)):
        try:
            profile = transcribed.profile(x)
        except ValueError as error:  # e.g. an infeasible problem's iterate that never leaves rest
            message = message or f"no profile: {error}"
    return Solution(status, message, profile, setup_s, solve_s, details)


@register("casadi")
class CasadiMethod:
    """Direct transcription on a grid of N intervals, solved by Ipopt through CasADi.

    Options: ``grid`` (N, default 100); ``extra``: ``discretization`` (``"hermite"``
    default, ``"quadratic"``, ``"endpoints"`` or ``"midpoint"``), ``warm_start`` (a profile to start Ipopt
    from, e.g. another method's answer, interpolated onto the grid), ``tolerance`` (Ipopt's ``tol``
    and ``acceptable_tol``; default 1e-10 and 1e-7), ``rest_grading`` (second-order schemes with
    viscous friction: the knot spacing's power towards an end at rest, default 2; 1 for the
    reference extrapolation, see :func:`transcription.knots`).
    """

    name = "casadi"
    uses_grid = True
    option_schema = (
        Option("discretization", OptionKind.CHOICE, "hermite", "the transcription scheme", choices=DISCRETIZATIONS),
        Option("warm_start", OptionKind.PROFILE, None, "a profile to start Ipopt from (Python API only)"),
        Option("tolerance", OptionKind.NUMBER, None, "Ipopt's tol and acceptable_tol (default 1e-10 and 1e-7)",
               maximum=1.0, above=0.0),
        Option("rest_grading", OptionKind.NUMBER, 2.0, "the knot spacing's power towards an end at rest (0 uniform)",
               minimum=0.0, maximum=MAX_REST_GRADING),
    )

    def solve(self, problem: PathProblem, options: MethodOptions) -> Solution:
        scheme = options.get("discretization", "hermite")
        if scheme not in DISCRETIZATIONS:
            raise ValueError(f"discretization: unknown scheme {scheme!r} (valid: {', '.join(DISCRETIZATIONS)})")
        grid = 100 if options.grid is None else int(options.grid)
        start = time.process_time()
        feasibility = check_feasibility(problem)
        if not feasibility.feasible:
            # Presolve: no parameterization exists; Ipopt would only confirm it slowly.
            return infeasible_solution(feasibility, time.process_time() - start)
        if scheme in transcription.SCHEMES:
            return _solve_second_order(problem, grid, scheme, options, start)
        return _solve_first_order(problem, grid, scheme, options, start)
