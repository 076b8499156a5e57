"""The switching-point search in NumPy and SciPy: the tests' oracle of the compiled one.

:class:`PythonMvcAnalysis` is :class:`toppbench.methods.phase_plane.switching_points.MvcAnalysis`
with the other row source: the rows and the MVC from any function of s (default: the exact path
dynamics), and the root findings, the switch function and the singular points' starts in
NumPy and SciPy (brentq). On the table's rows it gives the compiled search's points bitwise
(tests/test_methods/test_singular_kernels.py); with the exact rows it is the search of the SciPy
oracle of ``switching-robust`` (tests/oracle_solves.py).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.optimize import brentq

from toppbench.methods.phase_plane.mvc import maximum_velocity_curve, mvc_acceleration
from toppbench.methods.phase_plane.rows import RowCoefficients, bound_quadratics, row_bounds
from toppbench.methods.phase_plane.switching_points import (
    ROOT_XTOL,
    START_RTOL,
    START_XTOL,
    SWITCH_STEP,
    TANGENT_XTOL,
    MvcAnalysis,
)
from toppbench.robots.problem import PathProblem


class PythonMvcAnalysis(MvcAnalysis):
    """The MVC and its switching points from ``rows(s)`` and ``mvc(s)`` (default: the exact
    rows and their closed-form MVC), in NumPy and SciPy."""

    def __init__(self, problem: PathProblem, grid: int, singular_step: float,
                 rows: Callable[[np.ndarray], RowCoefficients] | None = None,
                 mvc: Callable[[np.ndarray], np.ndarray] | None = None) -> None:
        self._rows = rows or (lambda s: RowCoefficients.of(problem.path_constraints(s)))
        self._mvc_of = mvc or (lambda s: maximum_velocity_curve(self._rows(s), problem.constraint_limit))
        super().__init__(problem, grid, singular_step, table=None)  # type: ignore[arg-type]  # no table: own rows

    def rows(self, s: np.ndarray) -> RowCoefficients:
        return self._rows(s)

    def _mvc(self, s: np.ndarray) -> np.ndarray:
        return self._mvc_of(s)

    def _mvc_acceleration(self, s: np.ndarray, mvc: np.ndarray) -> np.ndarray:
        return mvc_acceleration(self.rows(s), self.limit, mvc)

    def switch_function(self, s: np.ndarray, step: float = SWITCH_STEP, mvc: np.ndarray | None = None) -> np.ndarray:
        s = np.atleast_1d(s)
        left, right = np.clip(s - step, 0.0, 1.0), np.clip(s + step, 0.0, 1.0)
        values = self.at(np.concatenate((s, left, right)))
        mvc, mvc_left, mvc_right = values[: s.size], values[s.size: 2 * s.size], values[2 * s.size:]
        slope = (mvc_right - mvc_left) / np.maximum(right - left, 1e-300)
        accel = mvc_acceleration(self.rows(s), self.limit, mvc)
        return accel / mvc - slope

    def singular_joints(self, a: float, b: float) -> list[int]:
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

    def _singular_arcs(self, joint: int, s_star: float) -> tuple[float, float, float, float, float, float] | None:
        j = joint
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
            self._singular_start(s_star, sd, accel, curvature, side * self.singular_step) for side in (-1.0, 1.0))
        return sd, accel, b_left, accel_left, b_right, accel_right

    def _inertia_root(self, joint: int, a: float, b: float) -> float:
        return brentq(lambda s: self.rows(np.array([s])).acceleration[0, joint], a, b, xtol=ROOT_XTOL)

    def _switch_root(self, a: float, b: float) -> float:
        return brentq(self._switch_function_at(), a, b, xtol=TANGENT_XTOL)

    def _switch_function_at(self):
        return lambda x: float(self.switch_function(np.array([x]))[0])

    def _screened(self, safety: float) -> tuple[np.ndarray, np.ndarray]:
        return self._screened_grid(safety)

    def _switch_turns(self, roots: list[float], margin: float) -> list[bool]:
        function = self._switch_function_at()
        return [function(s_star - margin) > 0.0 >= function(s_star + margin) for s_star in roots]

    def _waypoint_kink(self, a: float, b: float) -> float | None:
        return None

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
