"""toppra (Pham & Pham 2018, reachability analysis) as its authors configure it.

Two methods:

``toppra``
    ``toppra.algorithm.TOPPRA`` with a ``JointTorqueConstraint`` and the ``seidel`` solver
    wrapper on N+1 uniform gridpoints. The inverse dynamics handed to toppra is
    :meth:`robots.robot.Robot.rnea` — Pinocchio's RNEA with the armature, i.e.
    ``Robot.inverse_dynamics`` without its friction terms — and Coulomb friction goes in
    through toppra's own ``fs_coef`` (passing it inside the inverse dynamics would count it
    as an ṡ² term). The discretization scheme is an option, ``discretization``:
    ``"interpolation"`` (default: toppra's recommended, more accurate scheme, which also
    imposes each stage's constraints at the next gridpoint) or ``"collocation"``.
    Viscous friction p(s)·ṡ is not linear in (s̈, ṡ²); toppra cannot model it (toppra
    issues #32 and #92), and an inverse dynamics containing it would silently become
    p(s)·ṡ². So ``toppra`` answers ``unsupported`` on any problem with viscous friction.

``toppra-viscous``
    The same algorithm with the viscous term bounded CONSERVATIVELY by affine functions of
    x = ṡ², iterated to a fixed point (see :class:`ViscousTorqueConstraint`). Every iterate is
    feasible for the true model at the gridpoints, so an accepted answer never relies on
    friction that is not there.

Joint velocity and acceleration limits go in through toppra's ``JointVelocityConstraint`` and
``JointAccelerationConstraint`` (the latter with the same discretization scheme).

The returned profile is toppra's own gridpoint profile (ṡ at the gridpoints), not a spline
fitted through it, so the verifier judges the method itself. toppra caps ṡ at
``toppra.constants.MAXSD`` (100); a solution on the cap is reported as ``failed`` with that
reason instead of as a (falsely slow) optimum.
"""

from __future__ import annotations

import logging
import time
from typing import Any

import numpy as np

from toppbench.methods.base import MethodOptions, register
from toppbench.methods.solution import PhaseProfile, Solution, Status
from toppbench.robots.problem import PathProblem

DISCRETIZATIONS = ("interpolation", "collocation")


def _toppra():
    import toppra  # heavy; imported when a toppra method runs
    import toppra.algorithm
    import toppra.constants
    import toppra.constraint

    return toppra


def _path_wrapper(problem: PathProblem):
    """Our path as a toppra geometric path (no second spline fit)."""
    ta = _toppra()

    class _Path(ta.interpolator.AbstractGeometricPath):
        def __init__(self) -> None:
            self._path = problem.path

        def __call__(self, path_positions, order: int = 0) -> np.ndarray:
            s = np.asarray(path_positions, dtype=float)
            evaluate = (self._path.q, self._path.dq_ds, self._path.d2q_ds2)[order]
            values = evaluate(np.atleast_1d(s))
            return values[0] if s.ndim == 0 else values

        @property
        def dof(self) -> int:
            return problem.dof

        @property
        def path_interval(self) -> np.ndarray:
            return np.array([0.0, 1.0])

    return _Path()


def _discretization(options: MethodOptions):
    name = options.get("discretization", "interpolation")
    if name not in DISCRETIZATIONS:
        raise ValueError(f"discretization: unknown scheme {name!r} (valid: {', '.join(DISCRETIZATIONS)})")
    kind = _toppra().constraint.DiscretizationType
    return name, kind.Interpolation if name == "interpolation" else kind.Collocation


def _grid(options: MethodOptions) -> int:
    return 100 if options.grid is None else int(options.grid)


def _quiet(verbose: bool) -> None:
    logging.getLogger("toppra").setLevel(logging.INFO if verbose else logging.CRITICAL)


def _status_of(code) -> Status:
    codes = _toppra().algorithm.ParameterizationReturnCode
    return {
        codes.Ok: Status.OK,
        codes.FailUncontrollable: Status.INFEASIBLE,
        codes.ErrForwardPassFail: Status.FAILED,
        codes.ErrShortPath: Status.ERROR,
    }.get(code, Status.ERROR)


def _kinematic_constraints(problem: PathProblem, scheme) -> list:
    """toppra's own joint velocity and acceleration constraints for the robot's limits."""
    ta = _toppra()
    robot, out = problem.robot, []
    if robot.velocity_limit is not None:
        out.append(ta.constraint.JointVelocityConstraint(np.column_stack((-robot.velocity_limit, robot.velocity_limit))))
    if robot.acceleration_limit is not None:
        out.append(ta.constraint.JointAccelerationConstraint(
            np.column_stack((-robot.acceleration_limit, robot.acceleration_limit)), discretization_scheme=scheme))
    return out


def _run(problem: PathProblem, constraint, gridpoints: np.ndarray, scheme=None) -> tuple[Any, float, float]:
    """Build TOPPRA (this evaluates the constraint parameters) and solve; time each part."""
    ta = _toppra()
    start = time.process_time()
    constraints = [constraint] + (_kinematic_constraints(problem, scheme) if scheme is not None else [])
    instance = ta.algorithm.TOPPRA(constraints, _path_wrapper(problem), gridpoints=gridpoints, solver_wrapper="seidel")
    setup_s = time.process_time() - start
    start = time.process_time()
    _, sd, _, controllable = instance.compute_parameterization(problem.start_path_speed, problem.end_path_speed,
                                                              return_data=True)
    solve_s = time.process_time() - start
    instance.problem_data.K = controllable  # toppra keeps K only on success; it also says where a failure is
    return (instance, sd), setup_s, solve_s


def _capped(sd: np.ndarray, gridpoints: np.ndarray) -> str:
    cap = float(_toppra().constants.MAXSD)
    on_cap = sd >= cap * (1.0 - 1e-6)
    if not np.any(on_cap):
        return ""
    s = gridpoints[on_cap]
    return (
        f"path speed sits on toppra's cap ṡ <= {cap:g} (MAXSD) for s in [{s.min():.4g}, {s.max():.4g}]: "
        "the duration is floored by the cap, not the torque limits"
    )


def _uncontrollable_at(instance, gridpoints: np.ndarray) -> str:
    """Where toppra's controllable sets K (squared path speeds, shape (N+1, 2)) became empty."""
    controllable = instance.problem_data.K
    if controllable is None:
        return ""
    empty = np.isnan(controllable).any(axis=1)
    if np.any(empty):  # computed backward from the end: the last empty set is the first one found
        i = int(np.flatnonzero(empty)[-1])
        return f"; no controllable path speed at s={gridpoints[i]:.6g} (gridpoint {i} of {gridpoints.size - 1})"
    low, high = np.sqrt(np.maximum(controllable[0], 0.0))
    return f"; start path speed outside the controllable set [{low:.6g}, {high:.6g}] at s=0"


def _solution_from(instance, sd, gridpoints, setup_s, solve_s, details) -> Solution:
    code = instance.problem_data.return_code
    status = _status_of(code)
    details = {**details, "return_code": str(code.name)}
    if status is not Status.OK or sd is None:
        where = _uncontrollable_at(instance, gridpoints) if status is Status.INFEASIBLE else ""
        return Solution(status, f"toppra: {code.value}{where}", setup_s=setup_s, solve_s=solve_s, details=details)
    sd = np.maximum(np.asarray(sd, dtype=float), 0.0)
    profile = PhaseProfile(gridpoints, sd)
    cap = _capped(sd, gridpoints)
    if cap:
        return Solution(Status.FAILED, cap, profile, setup_s, solve_s, details)
    return Solution(Status.OK, "", profile, setup_s, solve_s, details)


@register("toppra")
class ToppraMethod:
    """toppra with its joint-torque constraint; ``unsupported`` with viscous friction.

    Options: ``grid`` (intervals, default 100); ``extra["discretization"]``
    (``"interpolation"`` default, or ``"collocation"``).
    """

    name = "toppra"
    uses_grid = True

    def solve(self, problem: PathProblem, options: MethodOptions) -> Solution:
        if problem.robot.has_viscous_friction:
            return Solution(
                Status.UNSUPPORTED,
                "viscous friction p(s)·ṡ is not linear in (s̈, ṡ²): toppra's torque constraint cannot "
                "model it (toppra issues #32, #92); use toppra-viscous",
            )
        ta = _toppra()
        _quiet(options.verbose)
        scheme_name, scheme = _discretization(options)
        limit = problem.torque_limit
        constraint = ta.constraint.JointTorqueConstraint(
            problem.robot.rnea,
            np.column_stack((-limit, limit)),
            problem.robot.coulomb_friction,
            discretization_scheme=scheme,
        )
        gridpoints = np.linspace(0.0, 1.0, _grid(options) + 1)
        (instance, sd), setup_s, solve_s = _run(problem, constraint, gridpoints, scheme)
        return _solution_from(instance, sd, gridpoints, setup_s, solve_s, {"discretization": scheme_name})


def _sqrt_bounds(x_low: np.ndarray, x_high: np.ndarray, x_touch: np.ndarray):
    """Affine bounds of √x, each as (intercept, slope) per gridpoint.

    Upper: the tangent at ``x_touch`` (√x is concave, so it lies above √x for every x >= 0).
    Lower: the chord over [x_low, x_high] (below √x inside that interval only; the caller
    confines x to it).
    """
    root_touch = np.sqrt(x_touch)
    upper = (root_touch / 2.0, 1.0 / (2.0 * root_touch))
    root_low, root_high = np.sqrt(x_low), np.sqrt(x_high)
    total = root_low + root_high
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = np.where(total > 0.0, 1.0 / total, 0.0)
        intercept = np.where(total > 0.0, root_low * root_high / total, 0.0)
    return upper, (intercept, slope)


class ViscousTorqueConstraint:
    """Joint torques with viscous friction, made linear in (u, x) = (s̈, ṡ²) conservatively.

    ``tau = a u + b x + p √x + c`` with ``p = K dq/ds``. Around a reference profile the term
    ``p √x`` is replaced, separately for each side of ``|tau_j| <= τmax_j``, by an affine
    bound that can only make the constraint tighter: the tangent of √x (an upper bound
    everywhere) and its chord over a band ``[x_low, x_high]`` (a lower bound inside it), with
    ``x`` confined to the band at every gridpoint. Which bound goes to which side depends on
    the sign of p_j. The constraint has m = 2n rows: n for the upper side, n for the lower.
    """

    def __init__(self, dynamics, limit: np.ndarray, x_low, x_high, x_touch, scheme) -> None:
        ta = _toppra()
        base = ta.constraint.LinearConstraint

        class _Constraint(base):
            def __init__(inner) -> None:
                super().__init__()
                inner.set_discretization_type(scheme)
                inner.identical = True

            def compute_constraint_params(inner, path, gridpoints, *args, **kwargs):
                return self.params(gridpoints)

            def get_dof(inner):
                return dynamics.inertia.shape[1]

        self.dynamics = dynamics
        self.limit = limit
        self.x_low, self.x_high, self.x_touch = x_low, x_high, x_touch
        self.scheme = scheme
        self.toppra_constraint = _Constraint()

    def params(self, gridpoints: np.ndarray):
        ta = _toppra()
        d = self.dynamics
        n = d.inertia.shape[1]
        (up_c, up_s), (low_c, low_s) = _sqrt_bounds(self.x_low, self.x_high, self.x_touch)
        p = d.viscous
        positive = p >= 0.0
        # Upper side: p √x <= p × (upper bound of √x) if p >= 0, else p × (lower bound).
        hi_c = np.where(positive, p * up_c[:, None], p * low_c[:, None])
        hi_s = np.where(positive, p * up_s[:, None], p * low_s[:, None])
        # Lower side: p √x >= p × (lower bound) if p >= 0, else p × (upper bound).
        lo_c = np.where(positive, p * low_c[:, None], p * up_c[:, None])
        lo_s = np.where(positive, p * low_s[:, None], p * up_s[:, None])
        a = np.hstack((d.inertia, d.inertia))
        b = np.hstack((d.quadratic + hi_s, d.quadratic + lo_s))
        c = np.hstack((d.gravity + d.coulomb + hi_c, d.gravity + d.coulomb + lo_c))
        eye = np.eye(n)
        zero = np.zeros((n, n))
        F = np.block([[eye, zero], [zero, -eye]])
        g = np.concatenate((self.limit, self.limit))
        xbound = np.column_stack((self.x_low, self.x_high))
        if self.scheme == ta.constraint.DiscretizationType.Interpolation:
            a, b, c, F, g, _, _ = ta.constraint.linear_constraint.canlinear_colloc_to_interpolate(
                a, b, c, F, g, None, None, gridpoints, identical=True
            )
        return a, b, c, F, g, None, xbound


@register("toppra-viscous")
class ToppraViscousMethod:
    """toppra with viscous friction bounded conservatively and iterated to a fixed point.

    Iteration k bounds p·√x around the previous profile x_k (iteration 0: the profile toppra
    finds with viscous friction dropped, or a constant guess if that fails) inside a band
    ``[(1 − w) x_k, (1 + w) x_k]``; w starts at 1 and halves whenever no gridpoint ends on a
    band edge, and doubles when the band makes the problem infeasible. It stops when
    ``max |ṡ_k+1 − ṡ_k| <= tolerance × max ṡ_k`` (default 1e-6) or after ``max_iterations``
    (default 40). Without viscous friction it is plain ``toppra`` (one iteration).

    Options: ``grid``; ``extra``: ``discretization``, ``tolerance``, ``max_iterations``.
    """

    name = "toppra-viscous"
    uses_grid = True

    def solve(self, problem: PathProblem, options: MethodOptions) -> Solution:
        ta = _toppra()
        _quiet(options.verbose)
        scheme_name, scheme = _discretization(options)
        n_grid = _grid(options)
        gridpoints = np.linspace(0.0, 1.0, n_grid + 1)
        tolerance = float(options.get("tolerance", 1e-6))
        max_iterations = int(options.get("max_iterations", 40))
        start = time.process_time()
        dynamics = problem.path_dynamics(gridpoints)
        setup_s = time.process_time() - start
        limit = problem.torque_limit
        cap_x = float(ta.constants.MAXX)
        x_start, x_end = problem.start_path_speed**2, problem.end_path_speed**2

        def attempt(x_low, x_high, x_touch):
            constraint = ViscousTorqueConstraint(dynamics, limit, x_low, x_high, x_touch, scheme)
            return _run(problem, constraint.toppra_constraint, gridpoints, scheme)

        # The first reference profile: toppra with the viscous term dropped.
        start = time.process_time()
        x_ref = self._initial_guess(problem, dynamics, gridpoints, scheme)
        solve_s = time.process_time() - start
        width = 1.0
        history = []
        instance, sd = None, None
        for iteration in range(1, max_iterations + 1):
            x_low = np.maximum((1.0 - width) * x_ref, 0.0)
            x_high = np.minimum((1.0 + width) * x_ref, cap_x)
            x_low[0], x_high[0], x_low[-1], x_high[-1] = x_start, x_start, x_end, x_end
            x_touch = np.maximum(x_ref, np.maximum(x_high * 1e-3, 1e-12))
            (instance, sd), setup_i, solve_i = attempt(x_low, x_high, x_touch)
            setup_s += setup_i
            solve_s += solve_i
            if sd is None or np.any(~np.isfinite(sd)):
                history.append({"iteration": iteration, "band": width, "status": "infeasible"})
                if width >= 8.0:
                    break
                width *= 2.0
                continue
            x_new = np.asarray(sd, dtype=float) ** 2
            change = float(np.max(np.abs(np.sqrt(x_new) - np.sqrt(x_ref))) / max(np.max(np.sqrt(x_ref)), 1e-12))
            on_edge = bool(np.any((x_new[1:-1] >= x_high[1:-1] * (1 - 1e-9)) & (x_high[1:-1] < cap_x)))
            history.append({"iteration": iteration, "band": width, "change": change, "on_band_edge": on_edge})
            x_ref = x_new
            if change <= tolerance and not on_edge:
                break
            if not on_edge:
                width = max(width / 2.0, 1e-6)
        details = {"discretization": scheme_name, "iterations": len(history), "history": history}
        if instance is None or sd is None or np.any(~np.isfinite(sd)):
            code = instance.problem_data.return_code if instance is not None else None
            where = _uncontrollable_at(instance, gridpoints) if code is not None else ""
            message = f"toppra-viscous: no feasible profile within the bands ({code.value if code else 'no run'}){where}"
            return Solution(Status.INFEASIBLE if code is not None else Status.FAILED, message,
                            setup_s=setup_s, solve_s=solve_s, details=details)
        solution = _solution_from(instance, sd, gridpoints, setup_s, solve_s, details)
        if solution.status is Status.OK and history[-1].get("change", np.inf) > tolerance:
            return Solution(Status.FAILED, f"not converged after {len(history)} iterations "
                            f"(last change {history[-1].get('change', np.nan):.3g})", solution.profile,
                            setup_s, solve_s, details)
        return solution

    @staticmethod
    def _initial_guess(problem: PathProblem, dynamics, gridpoints, scheme) -> np.ndarray:
        """x = ṡ² of toppra without the viscous term (a starting point, not an answer)."""
        ta = _toppra()
        limit = problem.torque_limit

        class _Dry(ta.constraint.LinearConstraint):
            def __init__(inner) -> None:
                super().__init__()
                inner.set_discretization_type(scheme)
                inner.identical = True

            def compute_constraint_params(inner, path, grid, *args, **kwargs):
                n = dynamics.inertia.shape[1]
                F = np.vstack((np.eye(n), -np.eye(n)))
                g = np.concatenate((limit, limit))
                a, b, c = dynamics.inertia, dynamics.quadratic, dynamics.gravity + dynamics.coulomb
                if scheme == ta.constraint.DiscretizationType.Interpolation:
                    a, b, c, F, g, _, _ = ta.constraint.linear_constraint.canlinear_colloc_to_interpolate(
                        a, b, c, F, g, None, None, grid, identical=True
                    )
                return a, b, c, F, g, None, None

            def get_dof(inner):
                return dynamics.inertia.shape[1]

        (instance, sd), _, _ = _run(problem, _Dry(), gridpoints, scheme)
        if sd is None or np.any(~np.isfinite(sd)):
            return np.ones(gridpoints.size)
        return np.maximum(np.asarray(sd, dtype=float) ** 2, 1e-8)
