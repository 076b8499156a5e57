"""The ``casadi`` transcription solved as a linear program by HiGHS through CasADi (``casadi-highs``).

Without viscous friction every row of the second-order schemes is linear in the unknowns
(b, s̈ at the gridpoints) and the objective max ∫ b ds is linear
(:mod:`toppbench.methods.casadi_transcription`): a linear program, the same problem
``casadi`` hands to Ipopt. Here it goes to HiGHS (``casadi.conic(..., "highs")``, its dual
simplex) instead: a vertex solution with exact activity, no barrier iterations. The
constraint matrix and offsets are CasADi functions of the parameters, built once per shape
(rows, N, scheme) and cached like ``casadi``'s NLP.

With viscous friction (p √b, not linear) the method answers ``unsupported``; ``casadi``
(Ipopt) models it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from toppbench.methods import casadi_transcription as transcription
from toppbench.methods.base import MethodOptions, register
from toppbench.methods.solution import Solution, Status
from toppbench.robots.problem import PathProblem

HIGHS_STATUS = {
    "Optimal": Status.OK,
    "Infeasible": Status.INFEASIBLE,
    "Primal infeasible or unbounded": Status.INFEASIBLE,
    "Time limit reached": Status.TIMEOUT,
}


@dataclass
class _Lp:
    matrices: Any
    """casadi.Function p -> (A, g at x = 0)."""
    cost: Any
    """casadi.Function p -> the objective's (constant) gradient."""
    solver: Any
    build_s: float


_CACHE: dict[tuple, _Lp] = {}


def lp_for(scheme: str, rows: int, grid: int, verbose: bool) -> tuple[_Lp, bool]:
    """The cached LP for this shape, building it on first use: (lp, built_now)."""
    key = (scheme, rows, grid, verbose)
    if key in _CACHE:
        return _CACHE[key], False
    import casadi as ca

    start = time.process_time()
    nlp = transcription.build(scheme, rows, grid, False)
    x, p, g = nlp["x"], nlp["p"], nlp["g"]
    jacobian = ca.jacobian(g, x)
    zero = ca.DM.zeros(x.numel())
    matrices = ca.Function("lp_rows", [p], [jacobian, ca.substitute(g, x, zero)])
    cost = ca.Function("lp_cost", [p], [ca.gradient(nlp["f"], x)])
    structure = {"a": jacobian.sparsity(), "h": ca.Sparsity(x.numel(), x.numel())}
    solver = ca.conic("topp_lp", "highs", structure, {"highs": {"output_flag": bool(verbose)}, "print_time": False, "error_on_fail": False})
    _CACHE[key] = _Lp(matrices, cost, solver, time.process_time() - start)
    return _CACHE[key], True


@register("casadi-highs")
class CasadiHighsMethod:
    """``casadi``'s second-order transcription as a linear program, solved by HiGHS.

    Options: ``grid`` (N, default 100); ``extra["discretization"]`` (``"hermite"`` default,
    or ``"quadratic"``).
    """

    name = "casadi-highs"
    uses_grid = True

    def solve(self, problem: PathProblem, options: MethodOptions) -> Solution:
        scheme = options.get("discretization", "hermite")
        if scheme not in transcription.SCHEMES:
            raise ValueError(f"discretization: unknown scheme {scheme!r} (valid: {', '.join(transcription.SCHEMES)})")
        if problem.robot.has_viscous_friction:
            return Solution(Status.UNSUPPORTED, "viscous friction p(s)·ṡ makes the rows nonlinear: not a linear "
                            "program; use casadi (Ipopt)")
        grid = 100 if options.grid is None else int(options.grid)
        start = time.process_time()
        static = problem.static_check()
        if not static.feasible:
            return Solution(Status.INFEASIBLE, f"statically infeasible: {static.reason()}",
                            setup_s=time.process_time() - start)
        transcribed = transcription.transcribe(problem, grid, scheme)
        _, rows, _, _ = transcribed.shape
        lp, built = lp_for(scheme, rows, grid, options.verbose)
        matrix, offset = lp.matrices(transcribed.p)
        offset = np.asarray(offset, dtype=float).ravel()
        cost = np.asarray(lp.cost(transcribed.p), dtype=float).ravel()
        setup_s = time.process_time() - start
        start = time.process_time()
        result = lp.solver(g=cost, a=matrix, lba=transcribed.lbg - offset, uba=transcribed.ubg - offset,
                           lbx=transcribed.lbx, ubx=transcribed.ubx)
        solve_s = time.process_time() - start
        stats = lp.solver.stats()
        return_status = str(stats.get("return_status", "unknown"))
        status = HIGHS_STATUS.get(return_status, Status.FAILED) if stats.get("success", False) or return_status != "Optimal" else Status.FAILED
        details = {
            "discretization": scheme,
            "return_status": return_status,
            "rows": int(transcribed.lbg.size),
            "lp_built": built,
            "lp_build_s": lp.build_s if built else 0.0,
        }
        message = "" if status is Status.OK else f"HiGHS: {return_status}"
        profile = None
        x = np.asarray(result["x"], dtype=float).ravel()
        if status is Status.OK and np.all(np.isfinite(x)):
            try:
                profile = transcribed.profile(x)
            except ValueError as error:
                status, message = Status.FAILED, f"no profile: {error}"
        return Solution(status, message, profile, setup_s, solve_s, details)
