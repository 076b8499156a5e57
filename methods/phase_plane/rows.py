"""The phase plane of a path problem: coefficient tables, the s̈ bounds, the maximum-velocity curve.

Every constraint row j (a joint torque, and where the robot has them a joint acceleration or a
joint velocity) has the form of the paper's eq. (9),

    row_j = a_j s̈ + b_j ṡ² + c_j ṡ + d_j + e_j [ṡ > 0],   |row_j| <= limit_j,

so at a fixed (s, ṡ) it gives an interval of admissible path accelerations s̈ (when a_j ≠ 0) or
a condition on ṡ alone (when a_j = 0, e.g. a velocity row). Both ends of a row's interval are
quadratics in ṡ, ``(±limit − d − e − c ṡ − b ṡ²)/a`` (:func:`bound_quadratics`); their
intersection is [lower, upper] and the maximum-velocity curve (MVC) is where it closes.

The row coefficients use neutral names (:class:`RowCoefficients`): a row of a velocity limit
has a ṡ coefficient, not a "viscous" one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from toppbench.robots.problem import PathDynamics, PathProblem

# |a_j| below this fraction of the largest |a_k| counts as zero: such a row bounds ṡ, not s̈
# (dividing by it would turn round-off into huge accelerations).
ZERO_INERTIA = 1e-10


@dataclass(frozen=True)
class RowCoefficients:
    """Coefficients of the constraint rows, at N samples (arrays (N, R)) or one point ((R,)).

    ``row = acceleration s̈ + speed_squared ṡ² + speed ṡ + constant + moving [ṡ > 0]``.
    """

    s: np.ndarray | float
    acceleration: np.ndarray
    speed_squared: np.ndarray
    speed: np.ndarray
    constant: np.ndarray
    moving: np.ndarray

    @classmethod
    def of(cls, dynamics: PathDynamics) -> RowCoefficients:
        """The rows of :meth:`toppbench.robots.problem.PathProblem.path_constraints`."""
        return cls(dynamics.s, dynamics.inertia, dynamics.quadratic, dynamics.viscous, dynamics.gravity,
                   dynamics.coulomb)

    def at(self, index: int) -> RowCoefficients:
        """The point ``index`` of a sampled table."""
        return RowCoefficients(float(np.asarray(self.s)[index]), self.acceleration[index], self.speed_squared[index],
                               self.speed[index], self.constant[index], self.moving[index])

    def rows(self, path_acceleration, path_velocity) -> np.ndarray:
        """Row values for s̈ and ṡ (scalars, or shape (N,) for a table). Shape like the arrays."""
        sdd, sd = np.asarray(path_acceleration, dtype=float), np.asarray(path_velocity, dtype=float)
        if self.acceleration.ndim == 2:
            sdd, sd = sdd[..., None], sd[..., None]
        return (self.acceleration * sdd + self.speed_squared * sd**2 + self.speed * sd + self.constant
                + self.moving * (sd > 0.0))


@dataclass(frozen=True)
class BoundQuadratics:
    """Both ends of each row's s̈ interval as quadratics in ṡ: ``upper_j(ṡ) = upper[0] + upper[1] ṡ
    + upper[2] ṡ²`` and the same for ``lower`` (the linear and quadratic terms are shared), for
    the rows with ``active`` (non-zero) s̈ coefficient. Arrays shaped like the row coefficients."""

    upper: tuple[np.ndarray, np.ndarray, np.ndarray]
    lower: tuple[np.ndarray, np.ndarray, np.ndarray]
    active: np.ndarray


def bound_quadratics(rows: RowCoefficients, limit: np.ndarray, moving: bool | np.ndarray = True) -> BoundQuadratics:
    """The s̈ bounds of every row as quadratics in ṡ, the one formula all s̈ bounds come from.

    ``moving`` includes the ``moving`` term (ṡ > 0); False for a point at rest.
    """
    a = rows.acceleration
    scale = np.max(np.abs(a), axis=-1, keepdims=True) if a.size else np.zeros(a.shape[:-1] + (1,))
    active = np.abs(a) > ZERO_INERTIA * np.maximum(scale, 1e-300)
    safe = np.where(active, a, 1.0)
    sign = np.sign(safe)
    moving = np.asarray(moving, dtype=float)
    offset = rows.constant + rows.moving * (moving[..., None] if moving.ndim else moving)
    linear, quadratic = -rows.speed / safe, -rows.speed_squared / safe
    upper = ((sign * limit - offset) / safe, linear, quadratic)
    lower = ((-sign * limit - offset) / safe, linear, quadratic)
    return BoundQuadratics(upper, lower, active)


def _evaluate(quadratic: tuple[np.ndarray, np.ndarray, np.ndarray], sd) -> np.ndarray:
    return quadratic[0] + quadratic[1] * sd + quadratic[2] * sd**2


def row_bounds(quadratics: BoundQuadratics, path_velocity) -> tuple[np.ndarray, np.ndarray]:
    """Each row's lower and upper s̈ bound at ``path_velocity`` (broadcast against the rows'
    shape), -inf and +inf for a row whose s̈ coefficient is zero."""
    upper_rows = np.where(quadratics.active, _evaluate(quadratics.upper, path_velocity), np.inf)
    lower_rows = np.where(quadratics.active, _evaluate(quadratics.lower, path_velocity), -np.inf)
    return lower_rows, upper_rows


def active_interval(rows: RowCoefficients, limit: np.ndarray, path_velocity):
    """The s̈ interval of the rows with a ≠ 0 alone at (s, ṡ): (lower, upper, row of lower, row of
    upper), from :func:`bound_quadratics`. One point (scalars out) or a table with ṡ of shape (N,)
    (arrays (N,) out); rows -1 and ±inf where no row has a ≠ 0."""
    sd = np.asarray(path_velocity, dtype=float)
    quadratics = bound_quadratics(rows, limit, sd > 0.0)
    column = sd[..., None] if rows.acceleration.ndim == 2 else sd
    lower_rows, upper_rows = row_bounds(quadratics, column)
    upper_row = np.argmin(upper_rows, axis=-1)
    lower_row = np.argmax(lower_rows, axis=-1)
    upper = np.take_along_axis(upper_rows, np.expand_dims(upper_row, -1), -1)[..., 0]
    lower = np.take_along_axis(lower_rows, np.expand_dims(lower_row, -1), -1)[..., 0]
    none = ~np.any(quadratics.active, axis=-1)
    return lower, upper, np.where(none, -1, lower_row), np.where(none, -1, upper_row)


def acceleration_bounds(rows: RowCoefficients, limit: np.ndarray, path_velocity):
    """Admissible s̈ interval at (s, ṡ): (lower, upper, row of lower, row of upper).

    :func:`active_interval`, closed (lower = +inf, upper = -inf, that row's index for both) by a
    zero-coefficient row whose value at this ṡ already exceeds its limit. One point (scalars
    out) or a table with ṡ of shape (N,) (arrays (N,) out).
    """
    sd = np.asarray(path_velocity, dtype=float)
    lower, upper, lower_row, upper_row = active_interval(rows, limit, sd)
    active = bound_quadratics(rows, limit).active
    # A zero-coefficient row bounds ṡ only; round-off on its bound (as on a velocity cap the
    # profile rides) is not a violation.
    over = (~active) & (np.abs(rows.rows(0.0, sd)) > limit * (1.0 + 1e-12))
    closed = np.any(over, axis=-1)
    closing_row = np.argmax(over, axis=-1)
    upper, lower = np.where(closed, -np.inf, upper), np.where(closed, np.inf, lower)
    upper_row, lower_row = np.where(closed, closing_row, upper_row), np.where(closed, closing_row, lower_row)
    if np.ndim(upper) == 0:
        return float(lower), float(upper), int(lower_row), int(upper_row)
    return lower, upper, lower_row, upper_row


def acceleration_at_bound(rows: RowCoefficients, row: int, sign: float, limit: np.ndarray,
                          path_velocity: float) -> float:
    """s̈ that puts row ``row`` at ``sign * limit[row]`` at this (s, ṡ) (one point)."""
    rest = rows.rows(0.0, path_velocity)[row]
    return float((sign * limit[row] - rest) / rows.acceleration[row])



class PointEvaluator:
    """Evaluates :class:`RowCoefficients` at scalar s, caching the last few points.

    Integrators and their event functions ask for the same s many times in a row; the cache
    turns those repeats into dictionary look-ups. ``source`` evaluates a point (default: the
    exact path dynamics, three RNEA calls; or a :class:`ChebyshevDynamics`).
    """

    def __init__(self, problem: PathProblem, cache_size: int = 64, source=None) -> None:
        self.problem = problem
        self._cache: dict[float, RowCoefficients] = {}
        self._cache_size = cache_size
        self._source = source or self._exact
        self.evaluations = 0

    def _exact(self, s: float) -> RowCoefficients:
        return RowCoefficients.of(self.problem.path_constraints(np.array([s]))).at(0)

    def __call__(self, s: float) -> RowCoefficients:
        s = float(s)
        hit = self._cache.get(s)
        if hit is not None:
            return hit
        self.evaluations += 1
        point = self._source(s)
        if len(self._cache) >= self._cache_size:
            self._cache.pop(next(iter(self._cache)))
        self._cache[s] = point
        return point

