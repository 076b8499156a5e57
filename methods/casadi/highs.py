"""The ``casadi`` transcription solved as a linear program through CasADi's conic solvers.

``casadi-highs`` (HiGHS, dual simplex) here; ``casadi-ipqp`` (CasADi's own interior-point QP
solver) in :mod:`toppbench.methods.casadi.ipqp`, through the same :class:`LpMethod`.

Without viscous friction every row of the second-order schemes is linear in the unknowns
(b, s̈ at the gridpoints) and the objective max ∫ b ds is linear
(:mod:`toppbench.methods.casadi.transcription`): a linear program, the same problem
``casadi`` hands to Ipopt. Here it goes to HiGHS (``casadi.conic(..., "highs")``, its dual
simplex) instead: a vertex solution with exact activity, no barrier iterations. The
constraint matrix, its row bounds and the cost are assembled in numpy
(:mod:`toppbench.methods.casadi.linear_program`, the same numbers as the Jacobian of the
symbolic rows); the conic solver is built once per shape (rows, N, scheme) and cached.

The feasibility presolve (:func:`check_feasibility`) runs only when the LP solver finds no
optimum, to say where and why the path has no parameterization: on a feasible path it would
repeat what the optimum shows (18 ms of the 45 ms setup on the UR5 path at N = 1000).

With viscous friction (p √b, not linear) the method answers ``unsupported``; ``casadi``
(Ipopt) models it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from toppbench.methods.base import MethodOptions, Option, OptionKind, register
from toppbench.methods.casadi import linear_program, transcription
from toppbench.methods.phase_plane.feasibility import check_feasibility, infeasible_solution
from toppbench.methods.solution import Solution, Status
from toppbench.robots.problem import PathProblem

HIGHS_STATUS = {
    "Optimal": Status.OK,
    "Infeasible": Status.INFEASIBLE,
    "Primal infeasible or unbounded": Status.INFEASIBLE,
    "Time limit reached": Status.TIMEOUT,
}
IPQP_STATUS = {"success": Status.OK, "Maximum number of iterations reached": Status.FAILED}


@dataclass
class _Lp:
    solver: Any
    """casadi.conic on the constraint matrix's sparsity (:func:`linear_program.structure`)."""
    build_s: float


_CACHE: dict[tuple, _Lp] = {}


def _conic_options(solver: str, verbose: bool) -> dict[str, Any]:
    common = {"print_time": False, "error_on_fail": False}
    if solver == "highs":
        return {**common, "highs": {"output_flag": bool(verbose)}}
    return {**common, "print_iter": bool(verbose), "print_header": bool(verbose), "print_info": bool(verbose),
            "constr_viol_tol": 1e-9, "dual_inf_tol": 1e-9, "max_iter": 200}


def _call(solver: Any, args: dict[str, np.ndarray]) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Evaluate a conic solver on numpy arrays of its inputs' nonzeros, without copies into DMs.

    ``casadi.Function.buffer`` reads the arrays in place: at N = 1000 converting A's 60 000
    nonzeros and the bounds to DMs cost 9 ms per call (of a 52 ms ipqp solve on the UR5 path).
    Inputs not in ``args`` are zeros. Returns the outputs (arrays of their nonzeros) and the
    solver's statistics of this call.
    """
    buffer, evaluate = solver.buffer()
    inputs = [np.ascontiguousarray(args.get(name, np.zeros(solver.nnz_in(i))), dtype=float)
              for i, name in enumerate(solver.name_in())]
    for i, array in enumerate(inputs):
        if array.size != solver.nnz_in(i):
            raise ValueError(f"{solver.name_in(i)}: expected {solver.nnz_in(i)} values, got {array.size}")
        buffer.set_arg(i, array.data)
    outputs = {name: np.zeros(solver.nnz_out(i)) for i, name in enumerate(solver.name_out())}
    for i, name in enumerate(solver.name_out()):
        buffer.set_res(i, outputs[name].data)
    evaluate()
    return outputs, buffer.stats()


def lp_for(scheme: str, rows: int, grid: int, verbose: bool, solver: str = "highs") -> tuple[_Lp, bool]:
    """The cached conic solver for this shape and solver, building it on first use: (lp, built_now)."""
    key = (scheme, rows, grid, verbose, solver)
    if key in _CACHE:
        return _CACHE[key], False
    import casadi as ca

    start = time.process_time()
    shape = linear_program.structure(scheme, rows, grid)
    sparsity = ca.Sparsity(shape.shape[0], shape.shape[1], shape.column_starts.tolist(), shape.row_indices.tolist())
    structure = {"a": sparsity, "h": ca.Sparsity(shape.shape[1], shape.shape[1])}
    conic = ca.conic("topp_lp", solver, structure, _conic_options(solver, verbose))
    _CACHE[key] = _Lp(conic, time.process_time() - start)
    return _CACHE[key], True


class LpMethod:
    """``casadi``'s second-order transcription as a linear program, solved by a CasADi conic solver.

    Options: ``grid`` (N, default 100); ``extra["discretization"]`` (``"hermite"`` default,
    or ``"quadratic"``).
    """

    name = "casadi-lp"
    uses_grid = True
    option_schema = (Option("discretization", OptionKind.CHOICE, "hermite", "the transcription scheme",
                            choices=transcription.SCHEMES),)
    solver = "highs"
    label = "HiGHS"
    statuses = HIGHS_STATUS
    cost_scale: float | None = None
    """If set, the objective is scaled so that its largest coefficient is this (see casadi-ipqp)."""
    fallback: str | None = None
    """If set, a conic solver that takes over (same LP, its CPU added to the solve) when this one fails."""

    def solve(self, problem: PathProblem, options: MethodOptions) -> Solution:
        scheme = options.get("discretization", "hermite")
        if scheme not in transcription.SCHEMES:
            raise ValueError(f"discretization: unknown scheme {scheme!r} (valid: {', '.join(transcription.SCHEMES)})")
        if problem.robot.has_viscous_friction:
            return Solution(Status.UNSUPPORTED, "viscous friction p(s)·ṡ makes the rows nonlinear: not a linear "
                            "program; use casadi (Ipopt)")
        grid = 100 if options.grid is None else int(options.grid)
        start = time.process_time()
        transcribed = transcription.transcribe(problem, grid, scheme, start_point=False)
        _, rows, _, _ = transcribed.shape
        lp, built = lp_for(scheme, rows, grid, options.verbose, self.solver)
        numbers = linear_program.linear_program(transcribed)
        cost = numbers.cost
        scaled = cost if self.cost_scale is None else cost * (self.cost_scale / np.max(np.abs(cost)))
        bounds = {"a": numbers.values, "lba": numbers.lower, "uba": numbers.upper,
                  "lbx": transcribed.lbx, "ubx": transcribed.ubx}
        setup_s = time.process_time() - start
        start = time.process_time()
        result, stats = _call(lp.solver, {"g": scaled, **bounds})
        return_status = str(stats.get("return_status", "unknown"))
        status = self.statuses.get(return_status, Status.FAILED) if stats.get("success", False) else Status.FAILED
        details = {
            "discretization": scheme,
            "return_status": return_status,
            "rows": int(transcribed.lbg.size),
            "lp_built": built,
            "lp_build_s": lp.build_s if built else 0.0,
            "fallback": False,
        }
        if status is not Status.OK:
            # The presolve only where the LP found no optimum: it names where and why a path has
            # no parameterization (an LP solver's word for that is "infeasible" or an iteration
            # limit). On a feasible LP it would only repeat, at 18 ms on the UR5 path, what the
            # optimum shows. Its CPU counts as setup.
            presolve_start = time.process_time()
            feasibility = check_feasibility(problem)
            presolve_s = time.process_time() - presolve_start
            if not feasibility.feasible:  # everything spent so far, the LP solve that failed included
                return infeasible_solution(feasibility, setup_s + (presolve_start - start) + presolve_s)
            setup_s += presolve_s
            start += presolve_s
        backup = None if self.fallback is None else lp_for(scheme, rows, grid, options.verbose, self.fallback)[0]
        label = self.label
        if status is not Status.OK and backup is not None:
            # Same LP, the robust solver: the answer stays this transcription's optimum.
            result, stats = _call(backup.solver, {"g": cost, **bounds})
            return_status = str(stats.get("return_status", "unknown"))
            status = HIGHS_STATUS.get(return_status, Status.FAILED) if stats.get("success", False) else Status.FAILED
            details.update(fallback=True, fallback_status=return_status)
            label = f"{self.label} failed ({details['return_status']}), then HiGHS"
        if return_status in ("Infeasible", "Primal infeasible or unbounded"):
            status = Status.INFEASIBLE
        solve_s = time.process_time() - start
        message = "" if status is Status.OK else f"{label}: {return_status}"
        profile = None
        x = np.asarray(result["x"], dtype=float).ravel()
        if status is Status.OK and np.all(np.isfinite(x)):
            try:
                profile = transcribed.profile(x)
            except ValueError as error:
                status, message = Status.FAILED, f"no profile: {error}"
        return Solution(status, message, profile, setup_s, solve_s, details)


@register("casadi-highs")
class CasadiHighsMethod(LpMethod):
    """``casadi``'s second-order transcription as a linear program, solved by HiGHS (dual simplex)."""

    name = "casadi-highs"
