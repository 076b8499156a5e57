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
   singular steps of a singular point (where the grid's search keeps a margin).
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

import functools
import heapq
import math
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from toppbench.methods.base import MethodOptions, Option, OptionKind, register
from toppbench.methods.feasibility import Feasibility, Obstruction, infeasible_solution, unreachable_boundary
from toppbench.methods.integration import (
    BACKWARD,
    ENGINE_OPTIONS,
    FORWARD,
    Branch,
    BranchStop,
    CompiledBranch,
    CompiledIntegrator,
    KnotCurve,
    PhaseIntegrator,
    engine_for,
    meets_branch,
    warm_up,
)
from toppbench.methods.phase_plane import (
    PathTable,
    RowCoefficients,
    active_interval,
    bound_quadratics,
    maximum_velocity_curve,
    mvc_acceleration,
    row_bounds,
)
from toppbench.methods.profile import (
    SELF_CHECK_TOLERANCE,
    CurvePiece,
    assemble_profile,
    joint_intervals,
    self_check,
    smooth_self_check,
    thin_curve,
)
from toppbench.methods.solution import Solution, Status
from toppbench.robots.problem import PathProblem

START_TOLERANCE = 1e-7  # on the MVC the s̈ interval is a point; accept its round-off closure
SWITCH_STEP = 1e-7  # the half-width of Δ's central differences in the switching-point search
ROOT_XTOL = 1e-15  # the absolute tolerance of a singular point's s* (the zero of an inertia term)
TANGENT_XTOL = 1e-13  # the same of a tangent point's s (the zero of Δ)
START_XTOL, START_RTOL = 1e-18, 1e-15  # the tolerances of b = ṡ² at an arc's start beside a singular point
FINE_INTERVALS, FINE_SAMPLES = 4, 400  # the finer scan of Δ after a forward branch's stop on the MVC


@dataclass(frozen=True)
class SwitchingPoint:
    """A point on the MVC from which braking (backward) and accelerating (forward) arcs leave.

    ``backward_start`` and ``forward_start`` are (s, ṡ); they differ only at singular points,
    where the arcs start one small step away on either side, and ``bridge`` (at a
    singular point) is the profile between them: knots at the two starts and at the point.
    """

    s: float
    path_velocity: float
    kind: str
    backward_start: tuple[float, float]
    forward_start: tuple[float, float]
    bridge: KnotCurve | None = field(default=None, compare=False)  # derived from the point (arrays)


class MvcAnalysis:
    """The MVC on a grid and its switching points.

    With a table the root findings and the singular points' starts run in compiled code
    (:mod:`toppbench.methods.singular_kernels`), in the arithmetic of the exact-rows path's steps
    (scipy's brentq iterates included): on the table's rows the two give the same points bitwise
    (tests/test_methods/test_singular_kernels.py holds them together).
    """

    def __init__(self, problem: PathProblem, grid: int, singular_step: float, table: PathTable | None = None) -> None:
        self.problem = problem
        self.limit = problem.constraint_limit
        # The row coefficients and the MVC at samples s (N,): exact by default, or from the engine's table.
        self.rows = table.row_coefficients if table is not None else (
            lambda s: RowCoefficients.of(problem.path_constraints(s)))
        self._mvc = (lambda s: table.mvc(s, problem.constraint_limit)) if table is not None else (
            lambda s: maximum_velocity_curve(self.rows(s), self.limit))
        self.table = table
        self.singular_step = singular_step
        self.s = np.linspace(0.0, 1.0, grid + 1)
        self.mvc = self._mvc(self.s)

    def at(self, s: float | np.ndarray) -> np.ndarray:
        s = np.clip(np.atleast_1d(np.asarray(s, dtype=float)), 0.0, 1.0)
        return self._mvc(s)

    def switch_function(self, s: np.ndarray, step: float = SWITCH_STEP, mvc: np.ndarray | None = None) -> np.ndarray:
        """Δ(s) = s̈_mvc/ṡ_mvc − dṡ_mvc/ds, with the derivative by central differences; ``mvc``
        (shape of s), if given, is the MVC at s already known (the compiled engine reuses it)."""
        s = np.atleast_1d(s)
        if self.table is not None:
            return self.table.switch_function(s, self.limit, step, mvc)
        left, right = np.clip(s - step, 0.0, 1.0), np.clip(s + step, 0.0, 1.0)
        values = self.at(np.concatenate((s, left, right)))
        mvc, mvc_left, mvc_right = values[: s.size], values[s.size: 2 * s.size], values[2 * s.size:]
        slope = (mvc_right - mvc_left) / np.maximum(right - left, 1e-300)
        accel = mvc_acceleration(self.rows(s), self.limit, mvc)
        return accel / mvc - slope

    def _inertia_of(self, joint: int):
        """m_joint(s) as a function of a float (for root finding): the table's compiled column
        (bitwise its row coefficients) or the exact rows."""
        if self.table is not None:
            return self.table.acceleration_coefficient_at(joint)
        return lambda s: self.rows(np.array([s])).acceleration[0, joint]

    def singular_joints(self, a: float, b: float) -> list[int]:
        """Every joint whose m_j changes sign in [a, b] and bounds the MVC there (a grid
        interval may hold the singular points of several), in increasing joint index. With a
        table the search is compiled (the same decisions; each s* is kept for the interval's
        other callers)."""
        if self.table is not None:
            from toppbench.methods import singular_kernels

            a, b = float(a), float(b)
            found = self._grid_singular_joints.get((a, b))
            if found is None:  # not a grid interval with a sign change of some m_j
                codes, roots, kept = singular_kernels.singular_joints_on(
                    *self._compiled_table, np.array([a]), np.array([b]), ROOT_XTOL,
                    singular_kernels.BRENT_RTOL_DEFAULT, singular_kernels.BRENT_MAXITER_DEFAULT)
                found = self._keep_singular_roots(a, b, int(codes[0]), roots[0].tolist(), kept[0].tolist())
            code, joints = found
            if code != singular_kernels.BRENT_CONVERGED:
                singular_kernels.raise_for(code, f"the zero of an inertia term in [{a}, {b}]")
            return list(joints)
        d = self.rows(np.array([a, b]))
        joints = []
        for j in np.flatnonzero(np.sign(d.acceleration[0]) != np.sign(d.acceleration[1])):
            s_star = self._singular_root(int(j), a, b)
            point = self.rows(np.array([s_star]))
            alone = self._mvc(np.array([s_star]))[0]
            if math.isfinite(alone):
                # Does row j's velocity-only bound (a_j = 0) define the MVC here?
                rest = point.rows(np.zeros(1), np.array([alone]))[0, j]
                if abs(abs(rest) - self.limit[j]) <= 1e-6 * self.limit[j]:
                    joints.append(int(j))
        return joints

    def singular_point(self, joint: int, a: float, b: float) -> SwitchingPoint | None:
        """The singular point of ``joint`` in [a, b] (None where its limiting acceleration is
        0/0 too); with a table computed by one compiled kernel in the arithmetic of the exact
        path's steps (the same point bitwise)."""
        j = joint
        s_star = self._singular_root(j, a, b)
        step = self.singular_step
        if self.table is not None:
            from toppbench.methods import singular_kernels

            code, values = singular_kernels.singular_arcs(*self._compiled_table, j, s_star, step, START_XTOL,
                                                          START_RTOL, singular_kernels.EXPONENTS)
            if code == singular_kernels.SINGULAR_DEGENERATE:
                return None
            if code != singular_kernels.BRENT_CONVERGED:
                singular_kernels.raise_for(code, f"the arcs' starts at the singular point s={s_star}")
            sd, accel, _, b_left, accel_left, b_right, accel_right = values.tolist()
        else:
            sd = float(self.at(s_star)[0])
            h = 1e-6
            d = self.rows(np.array([s_star - h, s_star, s_star + h]))
            derivative = lambda values: (values[2, j] - values[0, j]) / (2 * h)  # noqa: E731
            numerator = (derivative(d.speed_squared) * sd**2 + derivative(d.speed) * sd + derivative(d.constant)
                         + derivative(d.moving))
            denominator = derivative(d.acceleration) + 2.0 * d.speed_squared[1, j] + d.speed[1, j] / sd
            if denominator == 0.0:
                return None
            accel = -numerator / denominator
            # The arcs start on the curve to second order, b = ṡ² = b0 + b1 x + b2 x² (x = s − s*,
            # b1 = 2 s̈*): on the limiting-slope line alone the start's ṡ is off by ~b2 x²/(2ṡ*),
            # which the row's 0/0 s̈ there (m_j ~ m_j' x) turns into an s̈ off by ~b2 x, and the
            # bridge between the starts (s̈ ≈ s̈* on it) leaves another row that is nearly active.
            curvature = self._singular_curvature(j, s_star, sd, accel, d)
            (b_left, accel_left), (b_right, accel_right) = (
                self._singular_start(s_star, sd, accel, curvature, side * step) for side in (-1.0, 1.0))
        bridge = KnotCurve(np.array([s_star - step, s_star, s_star + step]), np.array([b_left, sd**2, b_right]),
                           2.0 * np.array([accel_left, accel]), 2.0 * np.array([accel, accel_right]))
        return SwitchingPoint(s_star, sd, "singular", backward_start=(s_star - step, math.sqrt(b_left)),
                              forward_start=(s_star + step, math.sqrt(b_right)), bridge=bridge)

    @functools.cached_property
    def _singular_roots(self) -> dict[tuple[int, float, float], float]:
        """s* of (joint, a, b): the zero of m_joint in the grid interval [a, b], kept once found
        (singular_joints, _hidden_singular_points and singular_point all ask for it)."""
        return {}

    @functools.cached_property
    def _inertia_sign_changes(self) -> np.ndarray:
        """The grid intervals (mask, shape (N,)) where some m_j changes sign."""
        inertia = self.rows(self.s).acceleration  # (N + 1, rows)
        return np.any(np.sign(inertia[:-1]) != np.sign(inertia[1:]), axis=1)

    @functools.cached_property
    def _grid_singular_joints(self) -> dict[tuple[float, float], tuple[int, list[int]]]:
        """With a table: :meth:`singular_joints` of every grid interval (a, b) where some m_j
        changes sign, all in one compiled call the first time one is asked for (each costs less
        than the call), as (outcome of its root findings, joints); their s* go to _singular_roots."""
        from toppbench.methods import singular_kernels

        intervals = np.flatnonzero(self._inertia_sign_changes)
        lows, highs = self.s[intervals], self.s[intervals + 1]
        codes, roots, kept = singular_kernels.singular_joints_on(
            *self._compiled_table, lows, highs, ROOT_XTOL, singular_kernels.BRENT_RTOL_DEFAULT,
            singular_kernels.BRENT_MAXITER_DEFAULT)
        return {(a, b): self._keep_singular_roots(a, b, code, interval_roots, interval_kept)
                for a, b, code, interval_roots, interval_kept in zip(lows.tolist(), highs.tolist(), codes.tolist(),
                                                                    roots.tolist(), kept.tolist())}

    def _keep_singular_roots(self, a: float, b: float, code: int, roots: list[float],
                             kept: list[bool]) -> tuple[int, list[int]]:
        """Keep the s* (NaN: m_j keeps its sign) of one interval's compiled search; (code, joints kept)."""
        for j, root in enumerate(roots):
            if not math.isnan(root):
                self._singular_roots[(j, a, b)] = root
        return code, [j for j, bounds in enumerate(kept) if bounds]

    @functools.cached_property
    def _compiled_table(self) -> tuple:
        """The table's arrays and sizes and the limits (R,), as the compiled kernels take them."""
        table = self.table
        if table is None:
            raise ValueError("the compiled kernels run on the engine's table")
        return (table.breakpoints, table.mid, table.half, table.coefficients, table.moving_coefficient, table.rows,
                table.dof, np.ascontiguousarray(self.limit, dtype=float))

    def _singular_root(self, joint: int, a: float, b: float) -> float:
        """s*: the zero of m_joint in [a, b] by Brent's method to ROOT_XTOL, found once per
        interval: compiled on the table (scipy's brentq iterates, bitwise), else brentq on the
        exact rows. Raises as brentq does."""
        key = (joint, float(a), float(b))
        if key not in self._singular_roots:
            if self.table is not None:
                from toppbench.methods import singular_kernels

                table = self.table
                code, root = singular_kernels.column_root(table.breakpoints, table.mid, table.half, table.coefficients,
                                                          joint, float(a), float(b), ROOT_XTOL,
                                                          singular_kernels.BRENT_RTOL_DEFAULT,
                                                          singular_kernels.BRENT_MAXITER_DEFAULT)
                if code != singular_kernels.BRENT_CONVERGED:
                    singular_kernels.raise_for(code, f"the zero of inertia term {joint} in [{a}, {b}]")
            else:
                root = brentq(self._inertia_of(joint), a, b, xtol=ROOT_XTOL)
            self._singular_roots[key] = float(root)
        return self._singular_roots[key]

    def _switch_root(self, a: float, b: float) -> float:
        """The zero of Δ in [a, b] by Brent's method to TANGENT_XTOL: compiled on the table
        (scipy's brentq iterates on :meth:`_switch_function_at`, bitwise), else brentq. Raises
        as brentq does (ValueError where Δ keeps its sign or is NaN)."""
        if self.table is None:
            return brentq(self._switch_function_at(), a, b, xtol=TANGENT_XTOL)
        from toppbench.methods import singular_kernels

        code, root = singular_kernels.switch_root(*self._compiled_table, SWITCH_STEP, float(a), float(b), TANGENT_XTOL,
                                                  singular_kernels.BRENT_RTOL_DEFAULT,
                                                  singular_kernels.BRENT_MAXITER_DEFAULT)
        if code != singular_kernels.BRENT_CONVERGED:
            singular_kernels.raise_for(code, f"the zero of the switch function in [{a}, {b}]")
        return root

    def _singular_start(self, s_star: float, sd: float, accel: float, curvature: float,
                        x: float) -> tuple[float, float]:
        """(b, s̈) of an arc's start at s* + x: the b that s̈ going linearly from s̈* at the
        singular point to the arc's own s̈ there (the lower bound of the admissible interval for
        the braking arc, x < 0; the upper one for the accelerating arc) reaches,
        ``b = ṡ*² + x (s̈* + s̈(b))``. Near s* another row may bound s̈ before the singular
        joint's curve does; the start is then on that row's curve, not on the joint's second-order
        curve ``ṡ*² + 2 s̈* x + b2 x²`` (the first guess, and the answer where no root is bracketed)."""
        s = np.array([s_star + x])
        rows = self.rows(s)
        b0, guess = sd**2, sd**2 + 2.0 * accel * x + curvature * x * x
        # active_interval's bounds with the rows' quadratics built once (moving, and at rest).
        quadratics = {moving: bound_quadratics(rows, self.limit, np.array([moving])) for moving in (True, False)}

        def own(b: float) -> float:
            speed = math.sqrt(max(b, 0.0))
            lower, upper = row_bounds(quadratics[speed > 0.0], np.array([[speed]]))
            return float(np.max(lower, axis=-1)[0] if x < 0.0 else np.min(upper, axis=-1)[0])

        def mismatch(b: float) -> float:
            return b - b0 - x * (accel + own(b))
        width = max(abs(curvature) * x * x, 1e-14 * b0)
        for _ in range(12):  # widen the bracket around the guess (the arc's s̈ is 0/0-sensitive to b)
            low, high = guess - width, guess + width
            f_low, f_high = mismatch(low), mismatch(high)
            if np.isfinite(f_low) and np.isfinite(f_high) and f_low * f_high <= 0.0 and low > 0.0:
                b = brentq(mismatch, low, high, xtol=START_XTOL, rtol=START_RTOL)
                return b, own(b)
            width *= 4.0
        return guess, own(guess)

    def _singular_curvature(self, j: int, s_star: float, sd: float, accel: float, d: RowCoefficients) -> float:
        """b2 = ds̈/ds at the singular point s* of joint j along the curve that keeps it at its
        bound: the x² term of ``m_j b'/2 + n_j b + p_j √b + r_j + c_j = ±τ_j`` with b = ṡ*² +
        2 s̈* x + b2 x² and m_j(s*) = 0; 0 where its coefficient vanishes (first order only).
        ``d`` holds the rows at s* ∓ 1e-6 and s* (first derivatives)."""
        h1, h2 = 1e-6, 1e-4  # first derivatives as in singular_point; second ones need the wider step
        wide = self.rows(np.array([s_star - h2, s_star + h2]))

        def taylor(name: str) -> tuple[float, float, float]:
            """(f, f', f''/2) of one row coefficient of joint j at s*."""
            mid = getattr(d, name)
            f1 = (mid[2, j] - mid[0, j]) / (2 * h1)
            f2 = (getattr(wide, name)[1, j] - 2.0 * mid[1, j] + getattr(wide, name)[0, j]) / (2 * h2**2)
            return float(mid[1, j]), float(f1), float(f2)
        _, m1, m2 = taylor("acceleration")
        n0, n1, n2 = taylor("speed_squared")
        p0, p1, p2 = taylor("speed")
        _, r1, r2 = taylor("constant")
        _, c1, c2 = taylor("moving")
        b1 = 2.0 * accel
        coefficient = m1 + n0 + p0 / (2.0 * sd)
        if coefficient == 0.0:
            return 0.0
        rest = (0.5 * m2 * b1 + n1 * b1 + n2 * sd**2 - p0 * b1**2 / (8.0 * sd**3) + p1 * b1 / (2.0 * sd)
                + p2 * sd + r2 + c2)
        return -rest / coefficient

    def _switch_function_at(self):
        """Δ at one s as a function of a float (for root finding): the compiled kernel called
        directly on the table, or :meth:`switch_function`."""
        if self.table is not None:
            return self.table.switch_function_at(self.limit, SWITCH_STEP)
        return lambda x: float(self.switch_function(np.array([x]))[0])

    def screened_switch_function(self, safety: float = 4.0) -> np.ndarray:
        """Δ on the grid (N,), NaN where the MVC is infinite, with the sign of :meth:`switch_function`.

        Only the signs of Δ on the grid decide where to look for a switching point. Δ from the
        grid's own MVC (central differences of spacing h instead of ``step``) differs from the
        exact one by the central difference's error, about h² |ṡ_mvc⁽³⁾|/6; a bound for it is
        ``safety`` × the largest |second difference|/h of the MVC at a point and its neighbours
        (h |ṡ_mvc″| >> h² |ṡ_mvc⁽³⁾| except at an inflection, where a neighbour's curvature
        takes over; at a kink or a drop the second difference is as large as the slope's jump).
        Where |Δ| is under that bound, at a sign change of Δ, next to an infinite MVC and at the
        grid's ends, and at the neighbours of all these, Δ is the exact :meth:`switch_function`;
        elsewhere the two cannot differ in sign, and the cheap value stands.
        """
        s, mvc = self.s, self.mvc
        if not np.any(np.isfinite(mvc)):
            return np.full(s.size, np.nan)
        if self.table is not None and s.size >= 3:  # the engine's kernel, in the arithmetic below
            delta, exact = self.table.screened_switch_function(s, self.limit, mvc, safety)
        else:
            delta, exact = self._screened_grid(safety)
        if np.any(exact):
            delta[exact] = self.switch_function(s[exact], mvc=mvc[exact])
        return delta

    def _screened_grid(self, safety: float) -> tuple[np.ndarray, np.ndarray]:
        """The grid part of :meth:`screened_switch_function` in NumPy: (Δ from the grid's own
        MVC, NaN where it is infinite; the points whose Δ must be the exact one). Shapes (N,)."""
        s, mvc = self.s, self.mvc
        finite = np.isfinite(mvc)
        delta = np.full(s.size, np.nan)
        exact = np.ones(s.size, dtype=bool)
        if s.size >= 3:
            safe = np.where(finite, mvc, 0.0)
            with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
                slope = np.gradient(safe, s)
                accel = (self.table.mvc_acceleration(s, self.limit, safe) if self.table is not None
                         else mvc_acceleration(self.rows(s), self.limit, safe))
                coarse = accel / safe - slope
                curvature = np.full(s.size, np.inf)  # one-sided differences at the ends: exact there
                curvature[1:-1] = np.abs(safe[2:] - 2.0 * safe[1:-1] + safe[:-2]) / np.diff(s)[:-1]
                bound = safety * np.maximum(curvature, np.maximum(np.roll(curvature, 1), np.roll(curvature, -1)))
                bound += 1e-6 * (np.abs(accel / safe) + np.abs(slope))  # the exact Δ's own round-off
                suspect = ~finite | ~np.isfinite(coarse) | ~(np.abs(coarse) > bound)
            sign = np.sign(np.where(np.isfinite(coarse), coarse, 0.0))
            change = sign[:-1] != sign[1:]
            suspect[:-1] |= change
            suspect[1:] |= change
            suspect[[0, -1]] = True
            exact = suspect | np.roll(suspect, 1) | np.roll(suspect, -1)
            delta = np.where(finite, coarse, np.nan)
        return delta, exact & finite

    def switching_points(self) -> list[SwitchingPoint]:
        """Every candidate switching point, in increasing s."""
        return list(self.iter_switching_points())

    def iter_switching_points(self) -> Iterator[SwitchingPoint]:
        """The candidate switching points in increasing s, each grid interval refined only when
        the points before it are taken: a solve seldom needs them all (see :class:`LazyList`)."""
        s, mvc = self.s, self.mvc
        finite = np.isfinite(mvc)
        delta = self.screened_switch_function()
        points: list[SwitchingPoint] = []
        if self.problem.robot.velocity_limit is not None:
            points += self._velocity_cap_points()
        # The grid intervals [s_k, s_k+1] that hold a candidate, screened on the whole grid at once.
        both = finite[:-1] & finite[1:]
        with np.errstate(invalid="ignore"):
            jump = mvc[1:] - mvc[:-1]
            before = np.abs(mvc[:-1] - mvc[np.maximum(np.arange(s.size - 1) - 1, 0)])
            # A drop of the MVC, or Δ turning from > 0 to <= 0. The MVC can jump only where
            # Coulomb friction changes sign: elsewhere a steep stretch is no drop (it is a V at a
            # singular point or a narrow peak), and its grid node no switching point.
            drop = (both & self._coulomb_reversals & (np.abs(jump) > 0.05 * np.maximum(mvc[:-1], mvc[1:]))
                    & (np.abs(jump) > 10 * before))
            turn = both & ~drop & (delta[:-1] > 0.0) & (delta[1:] <= 0.0)
        hidden = self._hidden_singular_intervals(both & ~drop & ~turn)
        for k in (int(k) for k in np.flatnonzero(drop | turn | hidden)):
            a, b = s[k], s[k + 1]
            # The points of this interval and of every later one lie at s >= a: those found so far
            # up to a come first (in the order a stable sort of all of them gives).
            ready = [point for point in points if point.s <= a]
            if ready:
                points = [point for point in points if point.s > a]
                yield from sorted(ready, key=lambda point: point.s)
            if hidden[k]:
                points += self._hidden_singular_points(a, b)
                continue
            if drop[k] and self._inertia_sign_changes[k]:
                # The steep side of a V of the MVC at a singular point looks like a drop on the
                # grid (the MVC changes by more than 5 % within one interval): where a singular
                # point is there, it is the switching point, and the grid node is none (arcs
                # leaving it cross the MVC).
                singular = self._singular_candidates(a, b)
                if singular:
                    points += singular
                    continue
            if drop[k]:
                # The lower side of the drop is where the motion must pass.
                lower_s = b if jump[k] < 0 else a
                sd = float(min(mvc[k], mvc[k + 1]))
                points.append(SwitchingPoint(lower_s, sd, "discontinuity", (lower_s, sd), (lower_s, sd)))
                continue
            singular = self._singular_candidates(a, b)
            if singular is not None:
                points += singular
                continue
            waypoint = self._waypoint_kink(a, b)
            if waypoint is not None:
                sd = float(self.at(waypoint)[0])
                points.append(SwitchingPoint(waypoint, sd, "tangent", (waypoint, sd), (waypoint, sd)))
                continue
            try:
                s_c = self._switch_root(a, b)
            except ValueError:
                s_c = a if abs(delta[k]) < abs(delta[k + 1]) else b
            sd = float(self.at(s_c)[0])
            points.append(SwitchingPoint(s_c, sd, "tangent", (s_c, sd), (s_c, sd)))
        yield from sorted(points, key=lambda point: point.s)

    def _singular_candidates(self, a: float, b: float) -> list[SwitchingPoint] | None:
        """The singular points in the grid interval [a, b] and the tangent points beside them;
        None where no m_j that bounds the MVC changes sign there."""
        joints = self.singular_joints(a, b)
        if not joints:
            return None
        singular = [point for point in (self.singular_point(j, a, b) for j in joints) if point is not None]
        if not singular:
            return []
        # Δ jumps at s* (the MVC has a kink there) and may keep its sign across it: the turn of Δ
        # that the grid saw is then a tangent point beside s*, in the same grid interval, and the
        # arcs must leave from there.
        return singular + self._tangent_points_beside([point.s for point in singular], a, b)

    @functools.cached_property
    def _coulomb_reversals(self) -> np.ndarray:
        """The grid intervals (mask, shape (N,)) where a joint with Coulomb friction may reverse
        (its dq/ds changes sign, or vanishes at an end): the only places the MVC can jump."""
        joints = np.flatnonzero(self.problem.robot.coulomb_friction != 0.0)
        if joints.size == 0:
            return np.zeros(self.s.size - 1, dtype=bool)
        sign = np.sign(self.problem.path.dq_ds(self.s)[:, joints])
        return np.any(sign[:-1] != sign[1:], axis=1)

    def turns_after(self, s_from: float, intervals: int = FINE_INTERVALS,
                    samples: int = FINE_SAMPLES) -> list[SwitchingPoint]:
        """The tangent points on (s_from, s_from + ``intervals`` grid intervals], in increasing s:
        where Δ, sampled ``samples`` times there, turns from + to − (at a waypoint if one is
        there, else at Δ's root). A grid interval with three sign changes of Δ shows the grid one
        (and its root finding finds one of them): a forward branch that reaches the MVC at the
        first turns here needs the third."""
        s_to = min(s_from + intervals * (self.s[1] - self.s[0]), 1.0)
        if not s_to > s_from:
            return []
        s = np.linspace(s_from, s_to, samples + 1)
        with np.errstate(invalid="ignore", divide="ignore"):
            delta = self.switch_function(s)
        out = []
        for k in np.flatnonzero((delta[:-1] > 0.0) & (delta[1:] <= 0.0)):
            a, b = float(s[k]), float(s[k + 1])
            s_c = self._waypoint_kink(a, b)
            if s_c is None:
                try:
                    s_c = self._switch_root(a, b) if delta[k + 1] < 0.0 else b
                except ValueError:
                    s_c = b
            sd = float(self.at(s_c)[0])
            if math.isfinite(sd):
                out.append(SwitchingPoint(s_c, sd, "tangent", (s_c, sd), (s_c, sd)))
        return out

    def turns_next_to(self, singular: SwitchingPoint) -> list[SwitchingPoint]:
        """The tangent points within 2 × ``singular_step`` of a singular point s*, inside the
        margin :meth:`_tangent_points_beside` keeps, down to 2 × SWITCH_STEP from s* (where Δ's
        central differences straddle the kink there), in increasing s.

        Where the MVC on one side of s* runs along the singular joint's own limiting curve, Δ is
        nearly 0 there and may turn from + to − a singular step or so before s*: the arc leaving
        s* from that side starts where Δ < 0, and leaves the MVC on the wrong side (it stops at
        its start); the switching point is that turn, and the profile passes s* below the MVC.
        """
        step = 2.0 * self.singular_step
        return self._tangent_points_beside([singular.s], singular.s - step, singular.s + step, 2.0 * SWITCH_STEP)

    def _hidden_singular_intervals(self, screened: np.ndarray) -> np.ndarray:
        """The grid intervals (mask, shape (N,)) among ``screened`` where some m_j changes sign:
        they may hold a singular point whose turn of Δ the grid cannot see (see
        :meth:`_hidden_singular_points`)."""
        return screened & self._inertia_sign_changes

    def _hidden_singular_points(self, a: float, b: float) -> list[SwitchingPoint]:
        """The singular points in the grid interval [a, b] whose turn of Δ the grid cannot see:
        Δ jumps at s*, and it may turn from + to − there and be + again at the interval's far
        node (the MVC dips in a V narrower than the grid's spacing). They are found by the sign
        change of m_j, which the grid does see, and kept where Δ turns from + to − across s* (at
        ``2 × singular_step`` from it, beyond the arcs' starts)."""
        margin = 2.0 * self.singular_step
        joints = self.singular_joints(a, b)
        # Where s* is (the root singular_point finds too) decides; the arcs' starts, which cost
        # root findings of their own, only for the points kept.
        roots = [self._singular_root(joint, a, b) for joint in joints]
        if not joints:
            turns = []
        elif self.table is not None:
            from toppbench.methods import singular_kernels

            turns = singular_kernels.switch_turns(*self._compiled_table, SWITCH_STEP, np.array(roots), margin).tolist()
        else:
            function = self._switch_function_at()
            turns = [function(s_star - margin) > 0.0 >= function(s_star + margin) for s_star in roots]
        out = []
        for joint, turn in zip(joints, turns):
            if not turn:
                continue
            point = self.singular_point(joint, a, b)
            if point is not None:
                out.append(point)
        return out

    def _tangent_points_beside(self, singular: list[float], a: float, b: float,
                               margin: float | None = None) -> list[SwitchingPoint]:
        """The tangent points in [a, b] beside its singular points s*: where Δ turns from + to −
        (at a waypoint if one is there) on a stretch between them (and the interval's ends) that keeps
        ``margin`` (default ε = 2 × ``singular_step``) from each (beyond the arcs' starts, so that Δ's
        central differences do not straddle the kink of the MVC at s*)."""
        function = self._switch_function_at()
        margin = 2.0 * self.singular_step if margin is None else margin
        cuts = sorted(singular)
        out = []
        for low, high in zip([a] + [x + margin for x in cuts], [x - margin for x in cuts] + [b]):
            if not high > low:
                continue
            at_low, at_high = function(low), function(high)
            if not (at_low > 0.0 >= at_high):
                continue
            # A waypoint beside s* is where Δ turns (see _waypoint_kink); Δ's root, smeared by its
            # central differences, would be up to their step before it, where the arcs leave on
            # the wrong row.
            s_c = self._waypoint_kink(low, high)
            if s_c is None:
                s_c = self._switch_root(low, high) if at_high < 0.0 else high
            sd = float(self.at(s_c)[0])
            out.append(SwitchingPoint(s_c, sd, "tangent", (s_c, sd), (s_c, sd)))
        return out

    def _waypoint_kink(self, a: float, b: float) -> float | None:
        """A breakpoint of the table in [a, b] across which Δ turns from + to −, else None.

        At a waypoint the third derivative of q jumps, so the MVC of acceleration (and torque)
        rows has a kink there; Δ from central differences smears it over their step, and its
        root would sit up to that step beside the waypoint, where the arcs leave on the wrong row.
        """
        if self.table is None:
            return None
        h = 1e-9
        for x in self.table.breakpoints[(self.table.breakpoints >= a) & (self.table.breakpoints <= b)]:
            if not 0.0 < x < 1.0:
                continue
            left, right = self.switch_function(np.array([x - 2.0 * h, x + 2.0 * h]), step=h)
            if left > 0.0 >= right:
                return float(x)
        return None

    def _velocity_cap_points(self) -> list[SwitchingPoint]:
        """Where the velocity cap bounds the MVC and becomes rideable again: the s̈ = c c' it
        needs rises through the lower bound L. A braking arc can end there on the cap (just
        before, the cap falls faster than the arm can brake)."""
        s = _with_kinks(self.problem, self.s)
        cap, required, lower, _ = cap_accelerations(self.problem, s, self.rows)
        on_cap = np.isfinite(cap) & (cap <= self.at(s) * (1.0 + 1e-9))
        margin = required - lower
        out = []
        def gap(x: float) -> float:
            _, need, low, _ = cap_accelerations(self.problem, np.array([x]), self.rows)
            return float(need[0] - low[0])

        for k in range(s.size - 1):
            if on_cap[k] and on_cap[k + 1] and margin[k] < 0.0 <= margin[k + 1]:
                # The braking arc and the slide leave the point with the same s̈ only at the root.
                s_v = brentq(gap, s[k], s[k + 1], xtol=1e-15) if margin[k + 1] > 0.0 else s[k + 1]
                sd = float(velocity_cap(self.problem, np.array([s_v]))[0])
                out.append(SwitchingPoint(float(s_v), sd, "velocity cap", (float(s_v), sd), (float(s_v), sd)))
        return out


STOP_TOLERANCE = 1e-9  # |dq/ds| relative to its largest value on the path, below which a joint is at rest


def path_stops(table: PathTable, path) -> np.ndarray:
    """The s where the path stops, dq/ds = 0 on every joint at once (its ends included).

    Every joint's dq/ds is a polynomial on each piece of the table (a spline's is quadratic, its
    Chebyshev interpolant exact to round-off): its real roots on the piece are the candidates,
    kept where every joint's dq/ds of the exact ``path`` vanishes there too (to
    ``STOP_TOLERANCE`` of the largest |dq/ds|). A root next to a piece boundary is that
    boundary (the knot of a repeated waypoint). Shape (m,), increasing.
    """
    tangent_column = 4 * table.rows
    tangent = table.coefficients[:, :, tangent_column:tangent_column + table.dof]  # (pieces, degree + 1, dof)
    # |Σ c_k T_k| <= Σ |c_k| bounds every joint's |dq/ds| on a piece; its largest is the scale.
    scale = float(np.max(np.abs(tangent).sum(axis=1))) if tangent.size else 0.0
    if scale == 0.0:
        return np.zeros(0)
    tolerance = STOP_TOLERANCE * scale
    # |c_0| − Σ_k>0 |c_k| bounds a joint's |dq/ds| from below on a piece (|T_k| <= 1): a piece where
    # some joint stays above twice the tolerance holds no point at rest (the interpolant is exact
    # to round-off far below the tolerance), and where every piece has one there is no stop.
    floor = np.abs(tangent[:, 0, :]) - np.abs(tangent[:, 1:, :]).sum(axis=1)  # (pieces, dof)
    if np.all(np.max(floor, axis=1) > 2.0 * tolerance):
        return np.zeros(0)
    series = tangent.transpose(0, 2, 1).reshape(-1, tangent.shape[1])  # (pieces × dof, degree + 1)
    piece = np.repeat(np.arange(tangent.shape[0]), table.dof)
    significant = np.abs(series) > 1e-3 * tolerance
    degree = int(np.max(np.nonzero(significant.any(axis=0))[0], initial=0))
    moving = significant[:, 1:].any(axis=1)  # a joint at rest on a whole piece stops nowhere in particular
    if degree <= 2:
        # c0 + c1 T1 + c2 T2 = (c0 - c2) + c1 x + 2 c2 x²: both roots at once.
        c0, c1, c2 = (series[:, k] if k < series.shape[1] else np.zeros(len(series)) for k in range(3))
        constant, linear, quadratic = c0 - c2, c1, 2.0 * c2
        discriminant = linear**2 - 4.0 * quadratic * constant
        flat = np.abs(quadratic) <= 1e-3 * tolerance
        with np.errstate(divide="ignore", invalid="ignore"):
            # Numerically stable roots; a double root (dq/ds touching 0) may come out slightly complex.
            root_d = np.sqrt(np.maximum(discriminant, 0.0))
            big = -0.5 * (linear + np.where(linear >= 0.0, root_d, -root_d))
            first = np.where(flat, -constant / linear, big / quadratic)
            second = np.where(flat, np.nan, constant / big)
        real = flat | (discriminant >= -1e-12 * scale**2)
        roots = np.where((moving & real)[:, None], np.stack((first, second), axis=1), np.nan)
        owners = np.repeat(piece[:, None], 2, axis=1)
        keep = np.isfinite(roots) & (np.abs(roots) <= 1.0 + 1e-9)
        x, owner = roots[keep], owners[keep]
    else:
        found = [(k, r.real) for k in np.flatnonzero(moving)
                 for r in np.polynomial.chebyshev.chebroots(
                     np.polynomial.chebyshev.chebtrim(series[k], 1e-3 * tolerance))
                 if abs(r.imag) <= 1e-6 and abs(r.real) <= 1.0 + 1e-9]
        owner = np.array([piece[k] for k, _ in found], dtype=int)
        x = np.array([r for _, r in found])
    if x.size == 0:
        return np.zeros(0)
    candidates = np.sort(table.mid[owner] + table.half[owner] * np.clip(x, -1.0, 1.0))
    # A root next to a piece boundary is that boundary.
    nearest = table.breakpoints[np.argmin(np.abs(table.breakpoints[None, :] - candidates[:, None]), axis=1)]
    candidates = np.unique(np.where(np.abs(nearest - candidates) <= 1e-9, nearest, candidates))
    at_rest = np.max(np.abs(path.dq_ds(candidates)), axis=1) <= tolerance
    stops: list[float] = []
    for s_c in candidates[at_rest]:
        if not stops or s_c - stops[-1] > 1e-9:
            stops.append(float(s_c))
    return np.array(stops)


def sampled_path_stops(path, samples: int = 4001) -> np.ndarray:
    """:func:`path_stops` for a path without a table: the roots of every joint's dq/ds between
    ``samples`` uniform samples (by root finding) and the samples where it vanishes, kept where
    every joint is at rest (to ``STOP_TOLERANCE`` of the largest |dq/ds|). Shape (m,), increasing."""
    s = np.linspace(0.0, 1.0, samples)
    tangent = path.dq_ds(s)
    tolerance = STOP_TOLERANCE * float(np.max(np.abs(tangent)))
    candidates = list(s[np.max(np.abs(tangent), axis=1) <= tolerance])
    for j in range(tangent.shape[1]):
        for k in np.flatnonzero(tangent[:-1, j] * tangent[1:, j] < 0.0):
            candidates.append(brentq(lambda x, j=j: float(path.dq_ds(np.array([x]))[0, j]), s[k], s[k + 1], xtol=1e-15))
    if not candidates:
        return np.zeros(0)
    stops = np.unique(candidates)
    at_rest = np.max(np.abs(path.dq_ds(stops)), axis=1) <= tolerance
    return stops[at_rest]


def _one_sided_columns(table: PathTable, s: float, side: float) -> tuple[np.ndarray, np.ndarray]:
    """The table's columns (a, b, c, d of every row, then dq/ds) at s as the limit from ``side``
    (−1: from below, +1: from above), and their s-derivatives: at a knot the path's d²q/ds²
    jumps, so each side has its own. Shapes (4 R + dof,) each."""
    breaks = table.breakpoints
    piece = int(np.searchsorted(breaks, s, side="left" if side < 0 else "right")) - 1
    piece = min(max(piece, 0), table.mid.size - 1)
    x = min(max((s - table.mid[piece]) / table.half[piece], -1.0), 1.0)
    series = table.coefficients[piece]
    values = np.polynomial.chebyshev.chebval(x, series)
    slopes = np.polynomial.chebyshev.chebval(x, np.polynomial.chebyshev.chebder(series, axis=0)) / table.half[piece]
    return values, slopes


def stop_point(table: PathTable, limit: np.ndarray, s_star: float, step: float) -> SwitchingPoint | None:
    """The switching point where the path stops (dq/ds = 0 on every joint at s*).

    There every inertia term m_j vanishes at once, so each row bounds ṡ alone: ṡ* is the largest
    ṡ with every |b_j ṡ² + c_j ṡ + d_j + e_j| <= limit_j (the MVC at s*, from the one-sided
    rows of both sides where d²q/ds² jumps). A braking curve reaches (s*, ṡ*) from below s* and an
    accelerating one leaves it above, each along the limiting slope of the row that bounds ṡ*
    on its side (:meth:`MvcAnalysis.singular_point`'s formula, Pham 2014); their starts are
    ``step`` away. None if no limit bounds ṡ at s*.
    """
    rows = limit.size
    sides = {}
    for side in (-1.0, 1.0):
        values, slopes = _one_sided_columns(table, s_star, side)
        block = lambda k, v=values: v[k * rows:(k + 1) * rows]  # noqa: E731
        moving = table.moving_coefficient.copy()
        # The friction sign of the motion on this side: dq_j/ds ≈ side × (s − s*) × d²q_j/ds².
        curvature = slopes[4 * rows: 4 * rows + table.dof]
        moving[: table.dof] *= np.sign(side * curvature)
        # Each row's own velocity-only bound: one row per sample, with a = 0.
        alone = RowCoefficients(np.full(rows, s_star), np.zeros((rows, 1)), block(1)[:, None], block(2)[:, None],
                                block(3)[:, None], moving[:, None])
        bounds = maximum_velocity_curve(alone, limit[:, None])
        sides[side] = (values, slopes, bounds)
    sd_star = float(min(np.min(sides[-1.0][2]), np.min(sides[1.0][2])))
    if not math.isfinite(sd_star) or sd_star <= 0.0:
        return None
    starts = {}
    for side, (values, slopes, bounds) in sides.items():
        j = int(np.argmin(bounds))
        accel = 0.0
        if bounds[j] <= sd_star * (1.0 + 1e-12):  # on this side's own singular curve
            d = lambda k, v=slopes, j=j: v[k * rows + j]  # noqa: E731
            numerator = d(1) * sd_star**2 + d(2) * sd_star + d(3)
            denominator = d(0) + 2.0 * values[rows + j] + values[2 * rows + j] / sd_star
            accel = -numerator / denominator if denominator != 0.0 else 0.0
        b = sd_star**2 + side * 2.0 * accel * step
        starts[side] = (s_star + side * step, math.sqrt(max(b, 0.0)))
    return SwitchingPoint(s_star, sd_star, "stop", backward_start=starts[-1.0], forward_start=starts[1.0])


def with_stops(points: Iterable[SwitchingPoint], stops: list[SwitchingPoint],
               grid: np.ndarray) -> Iterator[SwitchingPoint]:
    """The switching points of the MVC grid (in increasing s) with the path's stops in their
    place: the grid's points within two grid intervals of a stop are artefacts of it (every
    m_j, and the MVC with them, degenerate there) and are dropped. In increasing s (a grid
    point before a stop at the same s), read from ``points`` only as far as needed."""
    if not stops:
        return iter(points)
    spacing = 2.0 * float(np.max(np.diff(grid)))
    kept = (p for p in points if all(abs(p.s - stop.s) > spacing for stop in stops))
    return heapq.merge(kept, sorted(stops, key=lambda point: point.s), key=lambda point: point.s)


class LazyList:
    """A sequence read from an iterator only as far as it is iterated, and kept: every loop
    over it sees the same items, and the iterator's work for items no loop reaches is never done."""

    def __init__(self, items: Iterable) -> None:
        self._source = iter(items)
        self._items: list = []

    def __iter__(self) -> Iterator:
        index = 0
        while True:
            if index == len(self._items):
                try:
                    self._items.append(next(self._source))
                except StopIteration:
                    return
            yield self._items[index]
            index += 1


class _Profile:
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


SLIDE_STEP = 5e-5


def velocity_cap(problem: PathProblem, s: np.ndarray) -> np.ndarray:
    """min_j vmax_j / |dq_j/ds|: the path speed at which some joint reaches its velocity limit."""
    tangent = np.abs(problem.path.dq_ds(np.atleast_1d(s)))
    with np.errstate(divide="ignore"):
        return np.min(np.where(tangent > 0.0, problem.robot.velocity_limit / tangent, np.inf), axis=1)


def cap_accelerations(problem: PathProblem, s: np.ndarray, rows=None):
    """On the velocity cap c(s): (c, the s̈ = c c' that riding it needs, and the lower and upper
    s̈ bounds of the torque and acceleration rows at ṡ = c), each of shape (N,). ``rows(s)`` gives
    the row coefficients (default: exact)."""
    s = np.atleast_1d(np.asarray(s, dtype=float))
    caps, slopes = _joint_caps(problem, s)
    joint = np.argmin(caps, axis=1)
    index = np.arange(s.size)
    # c' of the joint that sets the cap, exact (a finite difference across a kink of the cap, or
    # one-sided at the ends of a sample grid, would misplace the points where riding it changes).
    cap, slope = caps[index, joint], slopes[index, joint]
    count = problem.dof + (problem.dof if problem.robot.acceleration_limit is not None else 0)
    d = rows(s) if rows is not None else RowCoefficients.of(problem.path_constraints(s))
    torque_and_acceleration = RowCoefficients(d.s, *(getattr(d, name)[:, :count] for name in
                                                     ("acceleration", "speed_squared", "speed", "constant", "moving")))
    lower, upper, _, _ = active_interval(torque_and_acceleration, problem.constraint_limit[:count],
                                         np.where(np.isfinite(cap), cap, 0.0))
    with np.errstate(invalid="ignore"):
        required = np.where(np.isfinite(cap), cap * slope, np.nan)
    return cap, required, lower, upper


SLIDE_RATIO = 1.02
"""Largest ratio of the distances to a stop of neighbouring slide knots: the cap grows like 1/d
at a distance d from a stop, and a cubic Hermite of c² over knots d and 1.02 d is within 5e-8
relative of it (at ratio 2, as the uniform knots have 5e-5 from the stop, it dips below zero
and a braking arc "meets" it there)."""


def _slide_knots(s_start: float, end: float, s_stop: float | None) -> np.ndarray:
    """The knots of a slide on [s_start, end] (increasing): SLIDE_STEP apart, and where a stop
    of the path lies at ``s_stop`` beyond ``end``, at distances from it growing by SLIDE_RATIO."""
    knots = np.append(np.arange(s_start, end, SLIDE_STEP), end)
    if s_stop is not None and s_stop > end:
        nearest = s_stop - end
        count = int(math.ceil(math.log(max(SLIDE_STEP / (SLIDE_RATIO - 1.0), nearest) / nearest)
                              / math.log(SLIDE_RATIO)))
        near = s_stop - nearest * SLIDE_RATIO ** np.arange(count + 1)
        knots = np.concatenate((knots, near[near > s_start]))
    return np.unique(knots)


def _slide(problem: PathProblem, final, s_start: float, rows=None, s_limit: float | None = None,
           s_stop: float | None = None):
    """Follow the joint-velocity cap ṡ = c(s) from s_start while the other limits allow it.

    Riding the cap needs s̈ = c c'(s); it is admissible while that lies in the s̈ interval of the
    torque and acceleration rows at ṡ = c. Returns (piece, kind, s_exit) with kind 'meet' (the
    final braking branch is reached), 'leave' (the cap rises faster than the arm can accelerate)
    or 'brake' (it falls faster than the arm can brake, or the torque MVC drops below it, or the
    slide reaches ``s_limit``: just short of a stop of the path at ``s_stop``, where the cap is
    infinite and the MVC finite at one point only, so no sample sees it), or None when the curve
    that stopped at s_start is not on a rideable velocity cap.
    """
    end = 1.0 if s_limit is None else float(s_limit)
    knots = _slide_knots(s_start, end, s_stop)
    s = _with_kinks(problem, knots)
    cap, required, lower, upper = cap_accelerations(problem, s, rows)
    if not np.all(np.isfinite(cap[:2])):
        return None
    slack = 1e-9 * np.maximum(np.abs(upper) + np.abs(lower), 1.0)
    low_s, high_s = final.s_range
    final_speed = np.array([final.speed_at(x) if low_s <= x <= high_s else np.inf for x in s])
    meet = final_speed <= cap * (1.0 + 1e-9)
    rise = required > upper + slack
    fall = (required < lower - slack) | (lower > upper + slack)
    if rise[0] or fall[0]:
        return None
    events = [(int(np.argmax(flag)), kind) for flag, kind in ((meet, "meet"), (rise, "leave"), (fall, "brake"))
              if flag.any()]
    if not events and s_limit is not None and knots.size >= 2:
        return CurvePiece(knots, velocity_cap(problem, knots), "velocity cap"), "brake", end
    if not events:
        return None
    k, kind = min(events)
    if kind == "meet" and k > 0:
        gap = lambda x: final.speed_at(x) - float(velocity_cap(problem, np.array([x]))[0])  # noqa: E731
        a_s, b_s = s[k - 1], s[k]
        try:
            s_exit = brentq(gap, max(a_s, low_s), b_s, xtol=1e-14) if gap(max(a_s, low_s)) > 0 else max(a_s, low_s)
        except ValueError:
            s_exit = b_s
    elif kind == "meet":
        s_exit = s[0]
    else:
        # Locate the exit between samples: where c c' crosses the bound that ends the slide.
        def margin(x: float) -> float:
            _, need, low_x, up_x = cap_accelerations(problem, np.array([x]), rows)
            return float(up_x[0] - need[0]) if kind == "leave" else float(need[0] - low_x[0])
        a_s, b_s = s[max(k - 1, 0)], s[k]
        try:
            s_exit = brentq(margin, a_s, b_s, xtol=1e-13) if margin(a_s) > 0.0 > margin(b_s) else a_s
        except ValueError:
            s_exit = a_s
    grid = np.append(knots[knots < s_exit], s_exit)
    if grid.size < 2:
        return None
    piece = CurvePiece(grid, velocity_cap(problem, grid), "velocity cap")
    return piece, kind, float(s_exit)


@dataclass
class _Piece:
    """A stretch of the profile: a knot curve in increasing s, from a branch (or a cap slide)."""

    curve: KnotCurve
    branch: CompiledBranch | None
    label: str = ""
    kind: str = "slide"  # of a piece without a branch: a cap slide or a singular point's bridge

    def cut(self, s_from: float, s_to: float) -> _Piece:
        return _Piece(self.curve.cut(s_from, s_to), self.branch, self.label, self.kind)

    @property
    def duration(self) -> float:
        low, high = self.curve.s_range
        if self.branch is None:
            return self.curve.profile().time_law().duration
        return abs(self.branch.time_at(high) - self.branch.time_at(low))


def _same_mvc_point(first, second, step: float, tolerance: float = 1e-7) -> bool:
    """Whether two branches that stopped on the MVC (their :class:`BranchStop` s) stopped at one
    point, reached from its two sides: ṡ agrees to ``tolerance`` relative (the profile's) and s
    to ``step``, the singular step (the scale below which the method takes a point of the phase
    plane as one). The profile's self-check judges the junction."""
    return bool(abs(first.s - second.s) <= step and abs(first.path_velocity - second.path_velocity)
                <= tolerance * max(first.path_velocity, second.path_velocity, 1e-12))


def _continues(profile: _KnotProfile, end: dict, tolerance: float = 1e-6) -> bool:
    """Whether a braking arc's meet ``end`` (s, path_velocity) is on the profile: ṡ agrees
    there to ``tolerance`` relative."""
    on_profile = profile.speed(end["s"])
    return bool(np.isfinite(on_profile)
                and abs(on_profile - end["path_velocity"]) <= tolerance * max(on_profile, 1e-12))


def _on_curve(curve: KnotCurve, stop, tolerance: float = 1e-9) -> bool:
    """Whether the point where a branch stopped, ``stop`` (its s and path_velocity), lies on
    ``curve``: ṡ agrees there to ``tolerance`` relative."""
    low, high = curve.s_range
    if not low <= stop.s <= high:
        return False
    speed = curve.speed_at(stop.s)
    return bool(np.isfinite(speed) and abs(speed - stop.path_velocity) <= tolerance * max(speed, 1e-12))


class _KnotProfile:
    """The profile built so far on the compiled engine: pieces covering [0, s_end] in path order."""

    def __init__(self) -> None:
        self.pieces: list[_Piece] = []
        # What KnotCurve.join appends for each piece (it looks at the pieces before only through
        # the end of the curve so far): kept for the pieces a cut leaves as they were, extended
        # on demand, concatenated once per new curve.
        self._parts: list[tuple[list[np.ndarray], ...] | None] = []
        self._curve: KnotCurve | None = None

    @property
    def s_end(self) -> float:
        return self.pieces[-1].curve.s_range[1] if self.pieces else 0.0

    def add(self, piece: _Piece) -> None:
        if piece.curve.s.size >= 2:
            self.pieces.append(piece)

    def curve(self) -> KnotCurve:
        """The pieces as one curve, :meth:`KnotCurve.join` of them (bitwise)."""
        if self._curve is not None and len(self._parts) == len(self.pieces):
            return self._curve
        for piece in self.pieces[len(self._parts):]:
            curve = piece.curve
            if not self._parts:
                self._parts.append(([curve.s], [curve.b], [curve.slope_start], [curve.slope_end]))
                continue
            last = next(parts for parts in reversed(self._parts) if parts is not None)
            self._parts.append(curve.parts_after(last[0][-1][-1], last[1][-1][-1]))
        fields = zip(*(parts for parts in self._parts if parts is not None))
        self._curve = KnotCurve(*(np.concatenate([part for parts in field for part in parts]) for field in fields))
        return self._curve

    def speed(self, s: float) -> float:
        for piece in self.pieces:
            low, high = piece.curve.s_range
            if low <= s <= high:
                return piece.curve.speed_at(s)
        return math.nan

    def cut(self, s: float) -> None:
        """Keep the profile on [0, s] only."""
        kept = []
        for piece in self.pieces:
            low, high = piece.curve.s_range
            if high <= s:
                kept.append(piece)
            elif low < s:
                kept.append(piece.cut(low, s))
        unchanged = next((i for i, (old, new) in enumerate(zip(self.pieces, kept)) if old is not new), len(kept))
        del self._parts[unchanged:]
        self._curve = None
        self.pieces = kept


def _joint_caps(problem: PathProblem, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """vmax_j / |q'_j| and its s-derivative for every joint, shape (N, n) each."""
    tangent, curvature = problem.path.dq_ds(s), problem.path.d2q_ds2(s)
    limit = problem.robot.velocity_limit
    if limit is None:
        raise ValueError("joint caps need the robot's velocity_limit")
    with np.errstate(divide="ignore", invalid="ignore"):
        caps = np.where(tangent != 0.0, limit / np.abs(tangent), np.inf)
        slopes = np.where(tangent != 0.0, -limit * np.sign(tangent) * curvature / tangent**2, 0.0)
    return caps, slopes


def _cap_kinks(problem: PathProblem, s: np.ndarray) -> dict[int, float]:
    """The cap's kinks between the samples s (N,) increasing: {k: s of the kink in (s_k, s_k+1)}
    where the joint that sets the cap changes (one per interval)."""
    caps, _ = _joint_caps(problem, s)
    joint = np.argmin(caps, axis=1)
    out = {}
    for k in (int(k) for k in np.flatnonzero(joint[1:] != joint[:-1])):
        j, nxt = joint[k], joint[k + 1]

        def gap(x: float, j: int = j, nxt: int = nxt) -> float:
            row = _joint_caps(problem, np.array([x]))[0][0]
            return float(row[j] - row[nxt])
        try:
            out[k] = brentq(gap, s[k], s[k + 1], xtol=1e-15)
        except ValueError:
            out[k] = 0.5 * (s[k] + s[k + 1])
    return out


def _with_kinks(problem: PathProblem, s: np.ndarray) -> np.ndarray:
    """Samples s (N,) with a point just after each kink of the cap added: the margin of a slide
    jumps down at a kink, and the stretch after it where the cap falls faster than the arm can
    brake may be narrower than the sample spacing."""
    kinks = np.array(list(_cap_kinks(problem, s).values()))
    return np.unique(np.concatenate((s, np.minimum(kinks + KINK_OFFSET, s[-1]))))


KINK_OFFSET = 1e-12


def _cap_curve(problem: PathProblem, piece: CurvePiece) -> KnotCurve:
    """A cap slide as a knot curve: b = c², b' = 2 c c' of the joint that sets the cap, with an
    exact knot (and one-sided slopes) where that joint changes, the cap's kinks."""
    s = np.asarray(piece.s, dtype=float)
    caps, slopes = _joint_caps(problem, s)
    joint = np.argmin(caps, axis=1)
    knot_list, start, end = [s[0]], [], []
    index = np.arange(s.size)
    cap, slope = caps[index, joint], slopes[index, joint]
    kinks = _cap_kinks(problem, s)
    for k in range(s.size - 1):
        j, nxt = joint[k], joint[k + 1]
        if j != nxt:
            kink = kinks[k]
            if s[k] < kink < s[k + 1]:
                kink_caps, kink_slopes = _joint_caps(problem, np.array([kink]))
                value = min(kink_caps[0, j], kink_caps[0, nxt])
                start.append(2.0 * cap[k] * slope[k])
                end.append(2.0 * value * kink_slopes[0, j])
                knot_list.append(kink)
                start.append(2.0 * value * kink_slopes[0, nxt])
                end.append(2.0 * cap[k + 1] * slope[k + 1])
                knot_list.append(s[k + 1])
                continue
            # The kink on a knot (a slide ends at the kink where braking takes over): the joint at
            # that knot is either one, and the interval takes both end slopes from the joint that
            # sets the cap inside it (the other's slope bent the Hermite 7.5e-5 above the cap).
            owner = j if kink >= s[k + 1] else nxt if kink <= s[k] else None
            if owner is not None:
                start.append(2.0 * caps[k, owner] * slopes[k, owner])
                end.append(2.0 * caps[k + 1, owner] * slopes[k + 1, owner])
                knot_list.append(s[k + 1])
                continue
        start.append(2.0 * cap[k] * slope[k])
        end.append(2.0 * cap[k + 1] * slope[k + 1])
        knot_list.append(s[k + 1])
    knots = np.array(knot_list)
    return KnotCurve(knots, velocity_cap(problem, knots) ** 2, np.array(start), np.array(end))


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
        profile = _KnotProfile()
        capped = problem.robot.velocity_limit is not None
        current = (0.0, problem.start_path_speed)
        start_kind = "start"
        for _ in range(200):
            # From a velocity-cap switching point the arm can brake as fast as the cap falls and
            # accelerate faster: the optimal curve rides the cap from there (a forward branch
            # would leave it upwards, through the velocity rows).
            slide = (_slide(problem, final, current[0], table.row_coefficients, branch_end(current[0], FORWARD),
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
                    profile.add(_Piece(forward.curve, forward))
                    profile.add(_Piece(final.curve.cut(last["s"], 1.0), final))
                    return self._finish_compiled(problem, integrator, profile, points_used)
                if forward.stop is not None and forward.stop.kind == "mvc" and _on_curve(final.curve, forward.stop):
                    # The MVC reached where the final branch touches it (both pass a singular
                    # point of the MVC there): the two meet at that point.
                    profile.add(_Piece(forward.curve, forward))
                    profile.add(_Piece(final.curve.cut(forward.stop.s, 1.0), final))
                    return self._finish_compiled(problem, integrator, profile, points_used)
                if forward.stop is not None and forward.stop.kind == "stall":
                    return _came_to_rest(problem, forward, forward.stop, "the fastest motion through", current)
                if forward.stop is None or forward.stop.kind not in ("mvc", "path stop"):
                    return _forward_failure(problem, final, forward, current[0])
                profile.add(_Piece(forward.curve, forward))
                s_hit, hit_kind = forward.stop.s, forward.stop.kind
                mvc_end = forward.stop if hit_kind == "mvc" else None
                if mvc_end is not None and final.stop is not None and _same_mvc_point(mvc_end, final.stop, step):
                    # The final branch reached the MVC where this one did, from the other side (a
                    # trough of the MVC, e.g. at a singular point): the two meet there.
                    profile.add(_Piece(final.curve.cut(s_hit, 1.0), final))
                    return self._finish_compiled(problem, integrator, profile, points_used)
                slide = (_slide(problem, final, s_hit, table.row_coefficients, branch_end(s_hit, FORWARD),
                                next_stop(s_hit))
                         if capped and hit_kind != "path stop" else None)
            if slide is not None:
                piece, kind, s_exit = slide
                profile.add(_Piece(_cap_curve(problem, piece), None, piece.label))
                mvc_end = None
                points_used.append({"s": float(piece.s[0]), "path_velocity": float(piece.path_velocity[0]),
                                    "kind": "velocity cap (enter)", "reached_mvc_at": s_hit})
                if kind == "meet":
                    profile.add(_Piece(final.curve.cut(s_exit, 1.0), final))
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
                    if braking.stop is None and end.get("kind") == "meet" and _continues(profile, end):
                        return point, braking, end
                    if braking.stop is not None and braking.stop.kind == "mvc":
                        # Reaching the MVC exactly where the profile rides it (a slide along a
                        # velocity cap) is meeting the profile there.
                        s_c, sd_c = braking.stop.s, braking.stop.path_velocity
                        on_profile = profile.speed(s_c) if s_c <= profile.s_end else math.nan
                        if np.isfinite(on_profile) and abs(on_profile - sd_c) <= 1e-7 * max(sd_c, 1e-12):
                            return point, braking, {"kind": "meet", "s": s_c, "path_velocity": sd_c}
                        # So is reaching it where the forward branch did, from the other side.
                        if mvc_end is not None and _same_mvc_point(mvc_end, braking.stop, step):
                            return point, braking, {"kind": "meet", "s": min(s_c, s_hit), "path_velocity": sd_c}
                return None

            chosen = braking_arc(candidates)
            if chosen is None and hit_kind == "mvc":
                # A grid interval may hold several turns of Δ (its root finding sees one): the
                # turns just after s_hit on a finer scan are the candidates the grid missed.
                chosen = braking_arc(analysis.turns_after(s_hit))
            if chosen is None:
                # The turn of Δ a singular step beside a singular point, inside the margin of the
                # grid's search (see MvcAnalysis.turns_next_to).
                chosen = braking_arc([turn for point in candidates if point.kind == "singular" and point.s > s_hit
                                      for turn in analysis.turns_next_to(point)])
            if chosen is None:
                reached = "a stop of the path" if hit_kind == "path stop" else "the maximum-velocity curve"
                return Solution(Status.FAILED, f"forward branch reached {reached} at s={s_hit:.9g} "
                                f"and no switching point after it yields a braking arc that meets the profile")
            point, braking, end = chosen
            profile.cut(end["s"])
            # Switching points the new braking arc passed under are no longer on the profile.
            points_used = [p for p in points_used if p["s"] < end["s"]]
            profile.add(_Piece(braking.curve, braking))
            if point.bridge is not None:  # through the singular point, from one arc's start to the other's
                profile.add(_Piece(point.bridge, None, "singular point", kind="bridge"))
            points_used.append({"s": point.s, "path_velocity": point.path_velocity, "kind": point.kind,
                                "reached_mvc_at": s_hit})
            current, start_kind = point.forward_start, point.kind
        return Solution(Status.FAILED, "more than 200 switching points")

    @staticmethod
    def _finish_compiled(problem: PathProblem, integrator: CompiledIntegrator, profile: _KnotProfile,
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
        profile = _Profile(
            (lambda s: float(velocity_cap(problem, np.array([s]))[0])) if problem.robot.velocity_limit is not None
            else None
        )
        current = (0.0, problem.start_path_speed)
        start_kind = "start"
        for _ in range(200):
            # From a velocity-cap switching point the motion rides the cap (see _solve_compiled).
            slide = (_slide(problem, final, current[0])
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
                slide = _slide(problem, final, s_hit) if problem.robot.velocity_limit is not None else None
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
