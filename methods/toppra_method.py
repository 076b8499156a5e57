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

Joint velocity and acceleration limits: toppra's ``JointVelocityConstraint`` and
``JointAccelerationConstraint`` (the latter with the same discretization scheme).

The path parameter's scale
--------------------------
toppra works in its own path parameter, and its numbers are only good in a range of it. The
``seidel`` wrapper boxes every stage's variables, |u| <= U and x <= X with u = σ̈, x = σ̇²
(U = X = 1e8 in toppra 0.6: σ̇ <= 1e4; read from the wrapper at run time, see
:func:`solver_box`). ``toppra.constants.MAXSD`` (100) is NOT that bound: the seidel wrapper
never reads it. A profile on the box is floored by it, not by the robot: too slow, or — when
the box empties a controllable set — "not controllable". At the other end the forward pass
lowers each x_{i+1} by ``toppra.constants.TINY`` (1e-8, or by 1e-4 of x below x = 1e-4) to stay
inside the controllable sets, so a profile whose x is small against N·TINY is slowed by
toppra's round-off. toppra's users meet both ends on short, fast or slow moves (toppra issues
#15, #17, #26; its robustness problems ``small_joint``) and rescale the path so the path speed
is moderate; toppra once had a ``scaling`` argument for it (PR #21, since removed).

We do the same, from the problem: toppra's parameter is σ = L·s with L a power of two, so
q(σ/L), dq/dσ = q'/L, d²q/dσ² = q''/L² and the gridpoints L·s_i are exact in floating point,
and the profile maps back exactly, ṡ = σ̇ / L. The first solve uses L = 1. Its answer, in
toppra's own parameter, is accepted when no variable sits on the box and its peak x is at least
:func:`speed_floor` = N·TINY / 1e-4 (toppra's round-off at most 1e-4 of the duration — measured
on a point mass at N = 1000, about 0.14 of that). Otherwise L is chosen so the peak x lands at the
geometric mean of that floor and X (u must stay as far below U, as u scales with L and x with
L²) — from the measured peak, or, when the solve gave no profile, from an estimate of the path
speed (:func:`path_speed_estimate`) — and toppra solves again, at most
``MAX_SCALE_ATTEMPTS`` times in all. toppra does not solve every problem at every scale (on a
torque-limited path through a turn, where the moving joint reverses, it finds the scaled problem
"not controllable" beyond some L), so a scale it cannot solve is followed by the one halfway
back, in log L, to the last solved scale; the answer is the last solved one. Where L = 1 is
accepted (every problem of the default suite) the answer is bit for bit the unscaled one. An
answer still on the box is reported as ``failed`` with the bound named, never as an optimum.
``details["path_scale"]`` holds L and ``details["scale_attempts"]`` every attempt.

The returned profile is toppra's own gridpoint profile (ṡ at the gridpoints), so the verifier
judges the method itself; the spline a toppra user gets is ``Solution.delivered``, judged apart.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from toppbench.methods.base import MethodOptions, Option, OptionKind, register
from toppbench.methods.delivered import DeliveredTrajectory
from toppbench.methods.solution import PhaseProfile, Solution, Status
from toppbench.robots.problem import PathDynamics, PathProblem

DISCRETIZATIONS = ("interpolation", "collocation")
DISCRETIZATION_OPTION = Option("discretization", OptionKind.CHOICE, "interpolation", "toppra's discretization",
                               choices=DISCRETIZATIONS)
ROUND_OFF = 1e-4
"""Largest share of the duration toppra's TINY steps may cost before we rescale (see module doc)."""
MAX_SCALE_ATTEMPTS = 5
ON_BOX = 1.0 - 1e-6
"""A variable at this fraction of the seidel box or beyond is on it."""


def _toppra():
    import toppra  # heavy; imported when a toppra method runs
    import toppra.algorithm
    import toppra.constants
    import toppra.constraint

    return toppra


@dataclass(frozen=True)
class SolverBox:
    """The box the seidel wrapper puts on every stage: |u| <= ``path_acceleration``, x <= ``path_speed_squared``."""

    path_acceleration: float
    path_speed_squared: float


@lru_cache(maxsize=1)
def solver_box() -> SolverBox:
    """toppra's seidel box, read by solving one unconstrained stage (the bounds are not exported)."""
    ta = _toppra()
    from toppra.solverwrapper.cy_seidel_solverwrapper import seidelWrapper

    line = ta.SplineInterpolator([0.0, 1.0], [[0.0], [1.0]])
    wrapper = seidelWrapper([], line, np.array([0.0, 1.0]))
    free = np.nan
    # solve_stagewise_optim minimises (u, x)·g: g = (-1, 0) maximises u, g = (0, -1) maximises x.
    u_max = wrapper.solve_stagewise_optim(0, None, np.array([-1.0, 0.0]), free, free, free, free)[0]
    x_max = wrapper.solve_stagewise_optim(0, None, np.array([0.0, -1.0]), free, free, free, free)[1]
    return SolverBox(float(u_max), float(x_max))


def speed_floor(intervals: int) -> float:
    """Smallest peak x = σ̇² accepted: N·TINY within ``ROUND_OFF`` of it."""
    return intervals * float(_toppra().constants.TINY) / ROUND_OFF


@dataclass(frozen=True)
class PathScale:
    """toppra's path parameter σ = ``length`` · s, with ``length`` a power of two (exact maps)."""

    length: float = 1.0

    def gridpoints(self, s: np.ndarray) -> np.ndarray:
        return self.length * s

    def dynamics(self, d: PathDynamics) -> PathDynamics:
        """Eq. (9) coefficients per σ: m/L (of σ̈), n/L² (of σ̇²), p/L (of σ̇); r, c unchanged."""
        L = self.length
        return dataclasses.replace(d, inertia=d.inertia / L, quadratic=d.quadratic / L**2, viscous=d.viscous / L)


def _path_wrapper(problem: PathProblem, scale: PathScale):
    """Our path as a toppra geometric path in σ = L·s (no second spline fit)."""
    _toppra()
    from toppra.interpolator import AbstractGeometricPath  # a base class by name, for static tools

    L = scale.length

    class _Path(AbstractGeometricPath):
        def __init__(self) -> None:
            self._path = problem.path

        def __call__(self, path_positions, order: int = 0) -> np.ndarray:
            sigma = np.asarray(path_positions, dtype=float)
            evaluate = (self._path.q, self._path.dq_ds, self._path.d2q_ds2)[order]
            values = evaluate(np.atleast_1d(sigma) / L) / L**order
            return values[0] if sigma.ndim == 0 else values

        @property
        def dof(self) -> int:
            return problem.dof

        @property
        def path_interval(self) -> np.ndarray:
            return np.array([0.0, L])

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
        out.append(ta.constraint.JointVelocityConstraint(
            np.column_stack((-robot.velocity_limit, robot.velocity_limit))))
    if robot.acceleration_limit is not None:
        out.append(ta.constraint.JointAccelerationConstraint(
            np.column_stack((-robot.acceleration_limit, robot.acceleration_limit)), discretization_scheme=scheme))
    return out


@dataclass(frozen=True)
class Attempt:
    """One toppra solve at one scale; ``path_velocity``/``path_acceleration`` are σ̇, σ̈ (or None)."""

    scale: PathScale
    instance: Any
    path_velocity: np.ndarray | None
    path_acceleration: np.ndarray | None
    setup_s: float
    solve_s: float
    details: dict = dataclasses.field(default_factory=dict)

    @property
    def status(self) -> Status:
        if self.instance is None:
            return Status.FAILED
        return _status_of(self.instance.problem_data.return_code)

    @property
    def has_profile(self) -> bool:
        sd = self.path_velocity
        return self.status is Status.OK and sd is not None and bool(np.all(np.isfinite(sd)))

    def box_reason(self, s: np.ndarray) -> str:
        """Why this answer sits on toppra's seidel box (in toppra's own σ), or ""."""
        box = solver_box()
        x = np.asarray(self.path_velocity, dtype=float) ** 2
        u = np.abs(np.asarray(self.path_acceleration, dtype=float))
        reasons = []
        for name, values, bound, where in (("σ̇²", x, box.path_speed_squared, s),
                                           ("|σ̈|", u, box.path_acceleration, s[:-1])):
            on = values >= bound * ON_BOX
            if np.any(on):
                reasons.append(f"{name} <= {bound:.3g} for s in [{where[on].min():.4g}, {where[on].max():.4g}]")
        if not reasons:
            return ""
        return (f"toppra's seidel box binds at path scale σ = {self.scale.length:g}·s ({'; '.join(reasons)}): "
                "the duration is floored by the solver's bound, not the robot's limits")


def _run(problem: PathProblem, constraint, scale: PathScale, s: np.ndarray, scheme=None) -> Attempt:
    """Build TOPPRA in σ = L·s (this evaluates the constraint parameters) and solve; time each part."""
    ta = _toppra()
    start = time.process_time()
    constraints = [constraint] + (_kinematic_constraints(problem, scheme) if scheme is not None else [])
    instance = ta.algorithm.TOPPRA(constraints, _path_wrapper(problem, scale), gridpoints=scale.gridpoints(s),
                                   solver_wrapper="seidel")
    setup_s = time.process_time() - start
    start = time.process_time()
    L = scale.length
    sdd, sd, _, controllable = instance.compute_parameterization(L * problem.start_path_speed,
                                                                 L * problem.end_path_speed, return_data=True)
    solve_s = time.process_time() - start
    instance.problem_data.K = controllable  # toppra keeps K only on success; it also says where a failure is
    return Attempt(scale, instance, sd, sdd, setup_s, solve_s)


def path_speed_estimate(problem: PathProblem, s: np.ndarray) -> float:
    """A rough size of x = ṡ² (per our s) on the optimal profile, from the constraint rows.

    With ū(s) the largest s̈ any single row allows at rest (m_r s̈ + r_r + c_r within the
    row's bound), accelerating at ū over the path reaches x = 2∫ū ds; the estimate is half of
    that, capped by the largest speed the zero-inertia rows (joint velocities, joints at a turn)
    allow anywhere, and at least the square of the larger boundary speed (the profile passes
    through it). Only a starting point for the scale: the solve it leads to is measured.
    Returns 0 when no row bounds s̈ and the boundary is at rest (nothing to scale by).
    """
    rows = problem.path_constraints(s)
    limit = problem.constraint_limit
    m, n, p = rows.inertia, rows.quadratic, rows.viscous
    at_rest = rows.gravity + rows.coulomb
    scale_of_row = np.maximum(np.abs(m).max(axis=0), 1e-300)
    moving = np.abs(m) > 1e-12 * scale_of_row
    with np.errstate(divide="ignore", invalid="ignore"):
        headroom = np.where(moving, (limit - np.sign(m) * at_rest) / np.abs(m), np.inf)
        u_max = np.maximum(headroom.min(axis=1), 0.0)
        # Rows without inertia bound ṡ alone: |n| x + |p| ṡ <= limit - |r + c| (upper bound of x).
        room = np.maximum(limit - np.abs(at_rest), 0.0)
        b, c = np.abs(n), np.abs(p)
        root = np.where(b > 0.0, (-c + np.sqrt(c**2 + 4.0 * b * room)) / (2.0 * b),
                        np.where(c > 0.0, room / c, np.inf))
        cap = np.where(moving, np.inf, root**2).min(axis=1)
    # The profile passes through the boundary speeds: x is at least their square there (a
    # point mass coasting at ṡ = 1e5 needs a scale for x = 1e10, whatever its rows allow).
    boundary = max(problem.start_path_speed, problem.end_path_speed) ** 2
    finite = np.isfinite(u_max)
    if not np.any(finite):
        return boundary
    # Where no row has inertia (every joint at a turn) s̈ is free: take the largest bound elsewhere.
    u_max = np.where(finite, u_max, u_max[finite].max())
    estimate = float(np.trapezoid(u_max, s))
    if np.all(np.isfinite(cap)):
        estimate = min(estimate, float(cap.max()))
    return max(estimate if np.isfinite(estimate) else 0.0, boundary)


def _next_scale(attempt: Attempt, problem: PathProblem, s: np.ndarray) -> tuple[PathScale | None, str, float]:
    """The scale to try next, why, and the setup CPU time it took; None when the attempt stands."""
    box = solver_box()
    floor = speed_floor(s.size - 1)
    x_target = math.sqrt(floor * box.path_speed_squared)
    u_target = box.path_acceleration * math.sqrt(x_target / box.path_speed_squared)
    L = attempt.scale.length
    spent = 0.0
    if attempt.has_profile:
        sd, sdd = (np.asarray(v, dtype=float) for v in (attempt.path_velocity, attempt.path_acceleration))
        x_peak = float(np.max(sd**2))
        u_peak = float(np.max(np.abs(sdd))) if sdd.size else 0.0
        if attempt.box_reason(s):
            # On the box the true peak is at least the box: shrink as if it were the box.
            factor = min(math.sqrt(x_target / x_peak) if x_peak >= box.path_speed_squared * ON_BOX else 1.0,
                         u_target / u_peak if u_peak >= box.path_acceleration * ON_BOX else 1.0)
            why = "on the solver box"
        elif 0.0 < x_peak < floor:
            factor = math.sqrt(x_target / x_peak)
            if u_peak > 0.0:
                factor = min(factor, max(u_target / u_peak, 1.0))
            why = f"peak σ̇² {x_peak:.3g} below the round-off floor {floor:.3g}"
        else:
            return None, "", spent
    else:
        start = time.process_time()
        estimate = path_speed_estimate(problem, s)
        spent = time.process_time() - start
        if estimate <= 0.0:
            return None, "", spent
        factor = math.sqrt(x_target / estimate) / L
        why = f"no profile; estimated peak ṡ² {estimate:.3g} per s"
    length = 2.0 ** round(math.log2(L * factor))
    if length == L:
        return None, "", spent
    return PathScale(length), why, spent


def _scaled_solve(
    attempt_at: Callable[[PathScale], Attempt], problem: PathProblem, s: np.ndarray
) -> tuple[Attempt, list, float, float]:
    """Solve at L = 1, then rescale while the answer is on the box or below the floor.

    Returns the attempt to report (the last with an accepted profile, else the last one), the
    attempts' records, and the CPU seconds of setup and solve summed over every attempt.
    """
    scale, attempts, records = PathScale(), [], []
    setup_s = solve_s = 0.0
    tried = set()
    solved = None  # the last attempt with a profile off the box
    following: PathScale | None
    for _ in range(MAX_SCALE_ATTEMPTS):
        attempt = attempt_at(scale)
        tried.add(scale.length)
        attempts.append(attempt)
        setup_s += attempt.setup_s
        solve_s += attempt.solve_s
        record = {"path_scale": scale.length, "status": attempt.status.value}
        if attempt.has_profile:
            record["peak_toppra_path_speed"] = float(np.max(np.asarray(attempt.path_velocity, dtype=float)))
            if not attempt.box_reason(s):
                solved = attempt
        records.append(record)
        if not attempt.has_profile and solved is not None:
            # toppra solved at another scale but not at this one (it can lose a turn of the path,
            # where no joint moves, at some scales): try halfway back, in log L.
            halfway = 2.0 ** round((math.log2(scale.length) + math.log2(solved.scale.length)) / 2.0)
            following, why = PathScale(halfway), f"no profile; halfway back to σ = {solved.scale.length:g}·s"
        elif attempt.status is Status.ERROR and scale.length < 1.0:
            # The forward pass failed on a controllable instance: each step takes TINY off x
            # (module docstring), and at a small scale a step's reach 2 δ u (δ = L/N, u ∝ L)
            # is below it, so a prescribed boundary speed (a point mass coasting at ṡ = 1e5)
            # is lost on the way. A larger scale gives every step L² times more reach.
            following, why = PathScale(scale.length * 4.0), "forward pass lost to toppra's round-off"
        else:
            following, why, spent = _next_scale(attempt, problem, s)
            setup_s += spent
        if following is None or following.length in tried:
            break
        record["rescaled_because"] = why
        scale = following
    return (solved if solved is not None else attempts[-1]), records, setup_s, solve_s


def _uncontrollable_at(attempt: Attempt, s: np.ndarray) -> str:
    """Where toppra's controllable sets K (σ̇², shape (N+1, 2)) became empty, in our s and ṡ."""
    controllable = attempt.instance.problem_data.K if attempt.instance is not None else None
    if controllable is None:
        return ""
    empty = np.isnan(controllable).any(axis=1)
    if np.any(empty):  # computed backward from the end: the last empty set is the first one found
        i = int(np.flatnonzero(empty)[-1])
        return f"; no controllable path speed at s={s[i]:.6g} (gridpoint {i} of {s.size - 1})"
    low, high = np.sqrt(np.maximum(controllable[0], 0.0)) / attempt.scale.length
    return f"; start path speed outside the controllable set [{low:.6g}, {high:.6g}] at s=0"


def _solution_from(attempt: Attempt, s: np.ndarray, setup_s: float, solve_s: float, details: dict) -> Solution:
    details = {**details, "path_scale": attempt.scale.length}
    if attempt.instance is not None:
        details["return_code"] = str(attempt.instance.problem_data.return_code.name)
    if not attempt.has_profile:
        code = attempt.instance.problem_data.return_code if attempt.instance is not None else None
        message = f"toppra: {code.value}" if code is not None else "toppra: no run"
        if attempt.status is Status.INFEASIBLE:
            message += _uncontrollable_at(attempt, s)
        return Solution(attempt.status, message, setup_s=setup_s, solve_s=solve_s, details=details)
    sd = np.maximum(np.asarray(attempt.path_velocity, dtype=float), 0.0) / attempt.scale.length
    profile = PhaseProfile(s, sd)
    box = attempt.box_reason(s)
    if box:
        return Solution(Status.FAILED, box, profile, setup_s, solve_s, details)
    return Solution(Status.OK, "", profile, setup_s, solve_s, details, _delivered(attempt))


def _delivered(attempt: Attempt) -> DeliveredTrajectory:
    """What a toppra user runs: ``compute_trajectory()``'s spline q(t) from the same instance (solved
    again, deterministically, on first use, outside the timed solve); time is unchanged in σ = L·s."""
    instance, L = attempt.instance, attempt.scale.length

    def build():
        problem = instance.problem_data
        trajectory = instance.compute_trajectory(L * problem.sd_vec[0], L * problem.sd_vec[-1])
        if trajectory is None:
            raise RuntimeError("compute_trajectory() returned None")
        return float(trajectory.path_interval[1]), lambda t: tuple(trajectory(t, order) for order in range(3))

    return DeliveredTrajectory("toppra compute_trajectory()", build)


@register("toppra")
class ToppraMethod:
    """toppra with its joint-torque constraint; ``unsupported`` with viscous friction.

    Options: ``grid`` (intervals, default 100); ``extra["discretization"]``
    (``"interpolation"`` default, or ``"collocation"``).
    """

    name = "toppra"
    uses_grid = True
    option_schema = (DISCRETIZATION_OPTION,)

    def solve(self, problem: PathProblem, options: MethodOptions) -> Solution:
        if problem.robot.has_viscous_friction:
            return Solution(Status.UNSUPPORTED, "viscous friction p(s)·ṡ is not linear in (s̈, ṡ²): toppra's torque "
                            "constraint cannot model it (toppra issues #32, #92); use toppra-viscous")
        ta = _toppra()
        _quiet(options.verbose)
        scheme_name, scheme = _discretization(options)
        limit = problem.torque_limit
        s = np.linspace(0.0, 1.0, _grid(options) + 1)

        def attempt_at(scale: PathScale) -> Attempt:
            constraint = ta.constraint.JointTorqueConstraint(
                problem.robot.rnea,
                np.column_stack((-limit, limit)),
                problem.robot.coulomb_friction,
                discretization_scheme=scheme,
            )
            return _run(problem, constraint, scale, s, scheme)

        attempt, records, setup_s, solve_s = _scaled_solve(attempt_at, problem, s)
        details = {"discretization": scheme_name, "scale_attempts": records}
        return _solution_from(attempt, s, setup_s, solve_s, details)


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
    ``dynamics`` and the band are in toppra's parameter (see :meth:`PathScale.dynamics`).
    """

    def __init__(self, dynamics, limit: np.ndarray, x_low, x_high, x_touch, scheme) -> None:
        _toppra()
        from toppra.constraint import LinearConstraint  # a base class by name, for static tools

        class _Constraint(LinearConstraint):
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
    (default 40). Without viscous friction it is plain ``toppra`` (one iteration). The whole
    fixed point runs in toppra's parameter σ = L·s; when its result sits on toppra's box or
    below the round-off floor it runs again at another L (module docstring), so the
    iterations never settle on a profile floored by the solver.

    Options: ``grid``; ``extra``: ``discretization``, ``tolerance``, ``max_iterations``.
    """

    name = "toppra-viscous"
    uses_grid = True
    option_schema = (
        DISCRETIZATION_OPTION,
        Option("tolerance", OptionKind.NUMBER, 1e-6, "fixed point reached: relative change of ṡ", maximum=1.0,
               above=0.0),
        Option("max_iterations", OptionKind.INTEGER, 40, "most fixed-point iterations", minimum=1, maximum=1000),
    )

    def solve(self, problem: PathProblem, options: MethodOptions) -> Solution:
        _quiet(options.verbose)
        scheme_name, scheme = _discretization(options)
        s = np.linspace(0.0, 1.0, _grid(options) + 1)
        tolerance = float(options.get("tolerance", 1e-6))
        max_iterations = int(options.get("max_iterations", 40))
        start = time.process_time()
        dynamics = problem.path_dynamics(s)
        dynamics_s = time.process_time() - start

        def attempt_at(scale: PathScale, guess_required: bool = True) -> Attempt:
            return self._fixed_point(problem, scale.dynamics(dynamics), scale, s, scheme, tolerance, max_iterations,
                                     guess_required)

        attempt, records, setup_s, solve_s = _scaled_solve(attempt_at, problem, s)
        setup_s += dynamics_s
        if attempt.details.get("initial_guess") == "failed":
            # No scale gave a profile without the viscous term: start from a constant guess at L = 1.
            attempt = attempt_at(PathScale(), guess_required=False)
            setup_s += attempt.setup_s
            solve_s += attempt.solve_s
            records.append({"path_scale": 1.0, "status": attempt.status.value, "initial_guess": "constant"})
        history = attempt.details["history"]
        details = {"discretization": scheme_name, "iterations": len(history), "history": history,
                   "scale_attempts": records}
        if attempt.status is not Status.OK or attempt.path_velocity is None:
            code = attempt.instance.problem_data.return_code if attempt.instance is not None else None
            message = f"toppra-viscous: no feasible profile within the bands ({code.value if code else 'no run'})"
            if code is not None:
                message += _uncontrollable_at(attempt, s)
            details["path_scale"] = attempt.scale.length
            return Solution(Status.INFEASIBLE if code is not None else Status.FAILED, message,
                            setup_s=setup_s, solve_s=solve_s, details=details)
        solution = _solution_from(attempt, s, setup_s, solve_s, details)
        if solution.status is Status.OK and history[-1].get("change", np.inf) > tolerance:
            return Solution(Status.FAILED, f"not converged after {len(history)} iterations "
                            f"(last change {history[-1].get('change', np.nan):.3g})", solution.profile,
                            setup_s, solve_s, solution.details)
        return solution

    @classmethod
    def _fixed_point(cls, problem: PathProblem, dynamics: PathDynamics, scale: PathScale, s: np.ndarray, scheme,
                     tolerance: float, max_iterations: int, guess_required: bool) -> Attempt:
        """The band iterations at one scale; ``dynamics`` already per σ. The last iterate as an Attempt.

        When toppra finds no profile without the viscous term and ``guess_required``, the
        iterations do not start (a constant guess with a shrinking band converges on a profile
        floored by the band schedule); the failed dry solve is returned, marked
        ``details["initial_guess"] == "failed"``, so the caller can rescale.
        """
        limit = problem.torque_limit
        cap_x = solver_box().path_speed_squared
        L = scale.length
        x_start, x_end = (L * problem.start_path_speed) ** 2, (L * problem.end_path_speed) ** 2
        # The first reference profile: toppra with the viscous term dropped.
        dry = cls._initial_guess(problem, dynamics, scale, s, scheme)
        if not dry.has_profile:
            if guess_required:
                return dataclasses.replace(dry, details={"history": [], "initial_guess": "failed"})
            x_ref = np.ones(s.size)
        else:
            x_ref = np.maximum(np.asarray(dry.path_velocity, dtype=float) ** 2, 1e-8)
        setup_s, solve_s = 0.0, dry.setup_s + dry.solve_s  # the dry solve counts as solving, setup included
        width = 1.0
        history = []
        last = Attempt(scale, None, None, None, 0.0, 0.0)
        for iteration in range(1, max_iterations + 1):
            x_low = np.maximum((1.0 - width) * x_ref, 0.0)
            x_high = np.minimum((1.0 + width) * x_ref, cap_x)
            x_low[0], x_high[0], x_low[-1], x_high[-1] = x_start, x_start, x_end, x_end
            x_touch = np.maximum(x_ref, np.maximum(x_high * 1e-3, 1e-12))
            constraint = ViscousTorqueConstraint(dynamics, limit, x_low, x_high, x_touch, scheme)
            last = _run(problem, constraint.toppra_constraint, scale, s, scheme)
            setup_s += last.setup_s
            solve_s += last.solve_s
            sd = last.path_velocity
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
        return dataclasses.replace(last, setup_s=setup_s, solve_s=solve_s, details={"history": history})

    @staticmethod
    def _initial_guess(problem: PathProblem, dynamics: PathDynamics, scale: PathScale, s: np.ndarray,
                       scheme) -> Attempt:
        """toppra without the viscous term: its x = σ̇² is a starting point, not an answer."""
        ta = _toppra()
        limit = problem.torque_limit

        from toppra.constraint import LinearConstraint  # a base class by name, for static tools

        class _Dry(LinearConstraint):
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

        return _run(problem, _Dry(), scale, s, scheme)
