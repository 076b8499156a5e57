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

import functools
import math
from dataclasses import dataclass, field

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


@functools.lru_cache(maxsize=8)
def chebyshev_matrices(degree: int, probes: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For :class:`ChebyshevDynamics`: the inverse of the Chebyshev Vandermonde matrix at the
    degree's nodes (deg+1, deg+1), the basis at the probes (probes, deg+1), and the sample
    positions on [-1, 1], the nodes then the probes (deg+1+probes,); read-only."""
    nodes = np.cos(np.pi * (np.arange(degree + 1) + 0.5) / (degree + 1))
    probe_x = np.linspace(-0.97, 0.97, probes)
    inverse = np.linalg.inv(np.polynomial.chebyshev.chebvander(nodes, degree))
    basis = np.polynomial.chebyshev.chebvander(probe_x, degree)
    x = np.concatenate((nodes, probe_x))
    for matrix in (inverse, basis, x):
        matrix.setflags(write=False)
    return inverse, basis, x


class ChebyshevDynamics:
    """Path dynamics interpolated on each smooth piece of the path by Chebyshev polynomials.

    Within one piece of a spline path q(s) is a polynomial, so m, n, p, r are analytic in s and
    their Chebyshev interpolants converge exponentially. All Pinocchio calls happen at build time,
    in batches (``degree + 1`` nodes per piece); evaluating a point is then a few vector
    operations instead of three RNEA calls and three spline evaluations. The build checks the
    interpolant against exact evaluations between the nodes (PROBES per piece) until the largest
    relative error is below ``accuracy``, either by raising the degree of every piece (up to 96)
    or, with ``split``, by halving the pieces that miss it (at most MAX_SPLITS times, the degree
    kept): a path is rarely equally hard everywhere, so splitting spends samples only where the
    interpolant needs them, and keeps the degree, the cost of every later evaluation, low.
    ``ValueError`` if the accuracy is never reached. Coulomb friction keeps its exact
    sign(dq/ds) form, with dq/ds interpolated too (exact, as a cubic is a low-degree polynomial).
    """

    PROBES = 7
    MAX_SPLITS = 12

    def __init__(self, problem: PathProblem, breakpoints: np.ndarray, degree: int = 24, accuracy: float = 1e-12,
                 split: bool = False, compiled: bool = False) -> None:
        self.problem = problem
        self.compiled = compiled  # the transforms by the engine's compiled kernel (the same values)
        self.n = problem.constraint_limit.size  # rows: torques, then kinematic limits
        self.dof = problem.dof
        self.coulomb_coefficient = problem.robot.coulomb_friction
        self.samples = 0  # exact evaluations spent on the build
        self._scale: np.ndarray | None = None
        breakpoints = np.asarray(breakpoints, dtype=float)
        if split:
            self._build_split(breakpoints, degree, accuracy)
            return
        while True:
            self._scale = None  # each degree judged on its own samples
            low, high, coefficients, error = self._fit(breakpoints[:-1], breakpoints[1:], degree)
            self._store(breakpoints, coefficients, degree)
            self.error = float(np.max(error / self._scale))
            if self.error <= accuracy:
                break
            if degree >= 96:
                raise ValueError(f"Chebyshev interpolation reached only {self.error:.1e} (degree {degree})")
            degree = min(2 * degree, 96)

    def _fit(self, low: np.ndarray, high: np.ndarray, degree: int):
        """Interpolants of degree ``degree`` on the pieces [low, high] (P,), from one batch of exact
        evaluations at their nodes and probes: (low, high, coefficients (P, deg+1, columns), the
        largest absolute probe error of each piece and column (P, columns)). Sets ``_scale``."""
        inverse, probe_basis, x = chebyshev_matrices(degree, self.PROBES)
        mid, half = (low + high) / 2.0, (high - low) / 2.0
        values = self._exact((mid[:, None] + half[:, None] * x[None, :]).ravel()).reshape(low.size, x.size, -1)
        self.samples += values.shape[0] * values.shape[1]
        at_nodes, at_probes = values[:, : degree + 1], values[:, degree + 1:]
        # Interpolation at the nodes: coefficients by the discrete Chebyshev transform.
        if self.compiled:  # the engine's kernels: the same sums, compiled
            from toppbench.methods.kernels import chebyshev_apply

            coefficients = chebyshev_apply(inverse, np.ascontiguousarray(at_nodes))  # (pieces, deg+1, 5n)
            approx = chebyshev_apply(probe_basis, coefficients)
        else:
            coefficients = np.einsum("kj,pjm->pkm", inverse, at_nodes)  # (pieces, deg+1, 5n)
            approx = np.einsum("ik,pkm->pim", probe_basis, coefficients)
        # Relative to each block's size (m, n, p, r, dq/ds over all joints): a column that is
        # zero throughout, such as the gravity torque of a vertical axis, must not divide.
        n = self.n
        column = np.abs(at_nodes).max(axis=(0, 1))  # the largest |value| of each column (a max is exact)
        block = column[: 4 * n].reshape(4, n).max(axis=1).tolist() + [float(column[4 * n:].max())]
        # The inertia and quadratic terms are inverse dynamics less the gravity torque: their
        # exact values carry the round-off of that torque, and on a small motion (a wrist joint
        # out and back) they are far smaller than it, so they are judged on its scale.
        block[0], block[1] = max(block[0], block[3]), max(block[1], block[3])
        scale = np.repeat(block, [n, n, n, n, self.dof])
        previous = self._scale
        self._scale = np.maximum(scale if previous is None else np.maximum(previous, scale), 1e-300)
        return low, high, coefficients, np.max(np.abs(approx - at_probes), axis=1)

    def _build_split(self, breakpoints: np.ndarray, degree: int, accuracy: float) -> None:
        low, high = breakpoints[:-1], breakpoints[1:]
        kept: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
        for _ in range(self.MAX_SPLITS + 1):
            low, high, coefficients, error = self._fit(low, high, degree)
            good = np.max(error / self._scale, axis=1) <= accuracy
            kept.append((low[good], high[good], coefficients[good], error[good]))
            if np.all(good):
                break
            # Halve each piece that misses the accuracy; the next batch fits the halves.
            low, high = low[~good], high[~good]
            middle = (low + high) / 2.0
            low, high = np.concatenate((low, middle)), np.concatenate((middle, high))
        else:
            worst = float(np.max(error / self._scale))
            raise ValueError(f"Chebyshev interpolation reached only {worst:.1e} (degree {degree}, "
                             f"{self.MAX_SPLITS} halvings)")
        low, high, coefficients, error = (np.concatenate(parts) for parts in zip(*kept))
        order = np.argsort(low)
        self._store(np.append(low[order], high[order][-1]), coefficients[order], degree)
        self.error = float(np.max(error / self._scale))  # against the scale of every sample taken

    def _store(self, breakpoints: np.ndarray, coefficients: np.ndarray, degree: int) -> None:
        self.breakpoints = breakpoints
        self.mid = (breakpoints[:-1] + breakpoints[1:]) / 2.0
        self.half = (breakpoints[1:] - breakpoints[:-1]) / 2.0
        self.coefficients, self.degree = coefficients, degree
        self._orders = np.arange(degree + 1, dtype=float)

    def _exact(self, s: np.ndarray) -> np.ndarray:
        d = self.problem.path_constraints(s)
        tangent = self.problem.path.dq_ds(s)
        return np.hstack((d.inertia, d.quadratic, d.viscous, d.gravity, tangent))

    def _values_at(self, s: np.ndarray) -> np.ndarray:
        """:meth:`_values` at every s (N,), shape (N, columns)."""
        piece = np.clip(np.searchsorted(self.breakpoints, s, side="right") - 1, 0, self.mid.size - 1)
        x = np.clip((s - self.mid[piece]) / self.half[piece], -1.0, 1.0)
        basis = np.cos(self._orders[None, :] * np.arccos(x)[:, None])
        return np.einsum("nk,nkm->nm", basis, self.coefficients[piece])

    def _values(self, s: float) -> np.ndarray:
        piece = int(np.clip(np.searchsorted(self.breakpoints, s, side="right") - 1, 0, self.mid.size - 1))
        x = min(max((s - self.mid[piece]) / self.half[piece], -1.0), 1.0)
        # T_k(x) = cos(k arccos x), then one dot product with the piece's coefficients.
        return np.cos(self._orders * math.acos(x)) @ self.coefficients[piece]

    def __call__(self, s: float) -> RowCoefficients:
        v = self._values(s)
        n = self.n
        moving = np.zeros(n)
        moving[: self.dof] = self.coulomb_coefficient * np.sign(v[4 * n:])
        return RowCoefficients(s, v[:n], v[n:2 * n], v[2 * n:3 * n], v[3 * n:4 * n], moving)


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


def _first_negative_root(constant: np.ndarray, linear: np.ndarray, quadratic: np.ndarray) -> np.ndarray:
    """Smallest ṡ > 0 where q(ṡ) = constant + linear ṡ + quadratic ṡ² turns negative (inf if never).

    Where q(0) = constant < 0 already, the answer is 0.
    """
    out = np.full(constant.shape, np.inf)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        discriminant = linear**2 - 4.0 * quadratic * constant
        root_d = np.sqrt(np.maximum(discriminant, 0.0))
        # Numerically stable roots of a quadratic.
        sign = np.where(linear >= 0.0, 1.0, -1.0)
        big = -0.5 * (linear + sign * root_d)
        roots_a = np.where(quadratic != 0.0, big / quadratic, np.inf)
        roots_b = np.where(big != 0.0, constant / big, np.inf)
        linear_root = np.where(linear < 0.0, -constant / linear, np.inf)
    candidates = np.stack((roots_a, roots_b))
    candidates = np.where((candidates > 0.0) & np.isfinite(candidates), candidates, np.inf)
    # Keep a root only where q really goes from >= 0 to < 0 there: just past the root q < 0.
    def goes_negative(root):
        step = root * (1.0 + 1e-9) + 1e-300
        with np.errstate(invalid="ignore", over="ignore"):
            return constant + linear * step + quadratic * step**2 < 0.0
    for k in range(2):
        candidates[k] = np.where(goes_negative(candidates[k]), candidates[k], np.inf)
    quadratic_root = np.min(candidates, axis=0)
    is_linear = quadratic == 0.0
    out = np.where(is_linear, np.where(linear < 0.0, linear_root, np.inf), quadratic_root)
    return np.where(constant < 0.0, 0.0, out)


def maximum_velocity_curve(dynamics, limit: np.ndarray) -> np.ndarray:
    """The MVC at every sample of ``dynamics``: the largest ṡ with a non-empty s̈ interval.

    For rows j and k with a ≠ 0 the interval stays open while ``upper_j(ṡ) >= lower_k(ṡ)``; both
    are quadratics in ṡ (:func:`bound_quadratics`), so each pair gives a quadratic whose first
    positive root closes the interval. A zero-coefficient row bounds ṡ through
    ``|b ṡ² + c ṡ + d + e| <= limit``. The MVC is the smallest such root (``inf`` where the limits
    never bound ṡ). Assumes, as every TOPP method does, that the admissible ṡ at each s form one
    interval [0, MVC(s)].

    Parameters
    ----------
    dynamics
        :class:`toppbench.robots.problem.PathDynamics` or :class:`RowCoefficients` at N samples.
    limit
        Shape (R,).

    Returns
    -------
    np.ndarray
        Shape (N,).
    """
    rows = dynamics if isinstance(dynamics, RowCoefficients) else RowCoefficients.of(dynamics)
    quadratics = bound_quadratics(rows, limit)
    (up0, slope1, slope2), low0, active = quadratics.upper, quadratics.lower[0], quadratics.active
    limit = np.broadcast_to(limit, rows.acceleration.shape)
    offset = rows.constant + rows.moving
    mvc = np.full(rows.acceleration.shape[0], np.inf)
    count = rows.acceleration.shape[1]
    for j in range(count):
        for k in range(count):
            if j == k:
                continue
            pair = active[:, j] & active[:, k]
            root = _first_negative_root(up0[:, j] - low0[:, k], slope1[:, j] - slope1[:, k],
                                        slope2[:, j] - slope2[:, k])
            mvc = np.where(pair, np.minimum(mvc, root), mvc)
    for k in range(count):
        still = ~active[:, k]
        for side in (1.0, -1.0):
            # side * (b ṡ² + c ṡ + offset) <= limit  <=>  limit - side * (...) >= 0
            root = _first_negative_root(limit[:, k] - side * offset[:, k], -side * rows.speed[:, k],
                                        -side * rows.speed_squared[:, k])
            mvc = np.where(still, np.minimum(mvc, root), mvc)
    return mvc


def mvc_acceleration(rows: RowCoefficients, limit: np.ndarray, mvc: np.ndarray) -> np.ndarray:
    """The admissible s̈ on the MVC: the tightest upper bound of the rows with a ≠ 0 there (= the
    lower one; a zero-coefficient row that defines the MVC is on its bound, not over it). Shape (N,)."""
    return active_interval(rows, limit, mvc)[1]


def path_pieces(path) -> int:
    """How many knots (uniform on [0, 1], the path smooth between them) a path with waypoints
    has: its ``knots`` where it has them (a repeated waypoint, a stop, is one knot), else one
    per waypoint."""
    knots = getattr(path, "knots", None)
    return len(knots) if knots is not None else len(path.waypoints)


# ----------------------------------------------------------------------------- the compiled table
# The compiled engine (toppbench.methods.integration) evaluates the rows of a problem from ONE
# table: the per-piece Chebyshev interpolant of ChebyshevDynamics, built from one batch of
# Pinocchio calls. A point is an array (6, R): a, b, c, d, e of every row, then dq/ds (first dof).


TABLE_SUBDIVISION = 4
TABLE_DEGREE = 16


@dataclass(frozen=True)
class PathTable:
    """The coefficient table the compiled engine runs on (see :class:`ChebyshevDynamics`).

    ``coefficients`` has shape (pieces, degree + 1, 4 R + dof); ``moving_coefficient`` (R,) is
    the Coulomb coefficient of each torque row (0 elsewhere); ``error`` the build's checked
    relative interpolation error.
    """

    breakpoints: np.ndarray
    mid: np.ndarray
    half: np.ndarray
    coefficients: np.ndarray
    moving_coefficient: np.ndarray
    rows: int
    dof: int
    error: float
    _grid: dict = field(default_factory=dict, compare=False, repr=False)
    """The last large sample grid's blocks (6, N, R), read-only: the presolve, the MVC and the
    switching-point search all evaluate the table on the same uniform grid."""

    GRID_CACHE_SIZE = 256  # grids of at least this many samples are kept (one at a time)

    @classmethod
    def build(cls, problem: PathProblem) -> PathTable:
        """The table on the path's pieces (between waypoints). ValueError if it cannot be built."""
        waypoints = getattr(problem.path, "waypoints", None)
        if waypoints is None:
            raise ValueError("the compiled engine needs a piecewise-smooth path with waypoints")
        # Four sub-pieces per path piece (between the path's knots: a repeated waypoint, a stop,
        # is one knot), each halved where degree 16 misses 1e-12: a point costs (degree + 1) ×
        # columns multiply-adds, so a low degree on more pieces where the path is hard beats a
        # high degree everywhere (in Pinocchio calls and in every later evaluation).
        breakpoints = np.linspace(0.0, 1.0, (path_pieces(problem.path) - 1) * TABLE_SUBDIVISION + 1)
        chebyshev = ChebyshevDynamics(problem, breakpoints, degree=TABLE_DEGREE, split=True, compiled=True)
        rows = chebyshev.n
        moving = np.zeros(rows)
        moving[: problem.dof] = problem.robot.coulomb_friction
        return cls(chebyshev.breakpoints, chebyshev.mid, chebyshev.half, np.ascontiguousarray(chebyshev.coefficients),
                   moving, rows, problem.dof, chebyshev.error)

    def point(self, s: float) -> np.ndarray:
        from toppbench.methods.kernels import table_point

        out = np.empty((6, self.rows))
        table_point(self.breakpoints, self.mid, self.half, self.coefficients, self.moving_coefficient, self.rows,
                    self.dof, float(s), out)
        return out

    def row_coefficients(self, s: np.ndarray) -> RowCoefficients:
        """Rows at the samples s (N,) from the table, as :class:`RowCoefficients` (N, R)."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        values = self._blocks(s)
        return RowCoefficients(s, values[0], values[1], values[2], values[3], values[4])

    def _blocks(self, s: np.ndarray) -> np.ndarray:
        """The table at s (N,) as blocks (6, N, R); a large grid seen last time is not evaluated again."""
        from toppbench.methods.kernels import table_blocks

        key = s.tobytes() if s.size >= self.GRID_CACHE_SIZE else None
        if key is not None and self._grid.get("key") == key:
            return self._grid["blocks"]
        values = table_blocks(self.breakpoints, self.mid, self.half, self.coefficients, self.moving_coefficient,
                              self.rows, self.dof, s)
        if key is not None:
            values.setflags(write=False)  # shared by every caller of this grid
            self._grid.clear()
            self._grid.update(key=key, blocks=values)
        return values

    def mvc(self, s: np.ndarray, limit: np.ndarray) -> np.ndarray:
        """The MVC at the samples s (N,) from the table (compiled; see :func:`maximum_velocity_curve`)."""
        from toppbench.methods.kernels import mvc_of_blocks

        s = np.atleast_1d(np.asarray(s, dtype=float))
        return mvc_of_blocks(self._blocks(s), np.ascontiguousarray(limit, dtype=float))

    def mvc_acceleration(self, s: np.ndarray, limit: np.ndarray, mvc: np.ndarray) -> np.ndarray:
        """:func:`mvc_acceleration` at the samples s (N,) from the table (compiled, bitwise its
        values), with ``mvc`` (N,) the path speeds there. Shape (N,)."""
        from toppbench.methods.kernels import upper_of_blocks

        s = np.atleast_1d(np.asarray(s, dtype=float))
        return upper_of_blocks(self._blocks(s), np.ascontiguousarray(limit, dtype=float),
                               np.ascontiguousarray(mvc, dtype=float))

    def screened_switch_function(self, s: np.ndarray, limit: np.ndarray, mvc: np.ndarray,
                                 safety: float) -> tuple[np.ndarray, np.ndarray]:
        """The grid part of :meth:`toppbench.methods.switching_robust.MvcAnalysis.screened_switch_function`
        (compiled, bitwise its NumPy form) on a grid s (N >= 3) with its MVC (N,): (Δ from the
        grid's own MVC, NaN where it is infinite; the points whose Δ must be the exact one)."""
        from toppbench.methods.kernels import screened_delta

        s = np.atleast_1d(np.asarray(s, dtype=float))
        return screened_delta(s, np.ascontiguousarray(mvc, dtype=float), self._blocks(s),
                              np.ascontiguousarray(limit, dtype=float), float(safety))

    def switch_function(self, s: np.ndarray, limit: np.ndarray, step: float,
                        mvc: np.ndarray | None = None) -> np.ndarray:
        """Δ(s) of the switching-point search at the samples s (N,) from the table (compiled);
        ``mvc`` (N,), if given, is :meth:`mvc` at s (not computed again)."""
        from toppbench.methods.kernels import switch_values

        s = np.atleast_1d(np.asarray(s, dtype=float))
        known = np.zeros(0) if mvc is None else np.ascontiguousarray(mvc, dtype=float)
        return switch_values(self.breakpoints, self.mid, self.half, self.coefficients, self.moving_coefficient,
                             self.rows, self.dof, np.ascontiguousarray(limit, dtype=float), s, float(step), known)

    def switch_function_at(self, limit: np.ndarray, step: float = 1e-7):
        """:meth:`switch_function` at one s, as a function of a float: for root finding, where
        the call's own overhead is most of its cost."""
        from toppbench.methods.kernels import switch_values

        arguments = (self.breakpoints, self.mid, self.half, self.coefficients, self.moving_coefficient, self.rows,
                     self.dof, np.ascontiguousarray(limit, dtype=float))
        empty, step = np.zeros(0), float(step)
        return lambda s: float(switch_values(*arguments, np.array([s], dtype=float), step, empty)[0])

    def acceleration_coefficient_at(self, row: int):
        """Row ``row``'s s̈ coefficient a (bitwise as :meth:`row_coefficients` gives it) as a
        function of a float s: for root finding, where the call's own overhead is most of its cost."""
        from toppbench.methods.kernels import table_column

        arguments = (self.breakpoints, self.mid, self.half, self.coefficients)
        return lambda s: table_column(*arguments, float(s), row)

    def path_constraints(self, s: np.ndarray) -> PathDynamics:
        """The rows of :meth:`toppbench.robots.problem.PathProblem.path_constraints` at the samples
        s (N,) from the table (to its checked ``error``, no Pinocchio call), arrays (N, R)."""
        rows = self.row_coefficients(s)
        return PathDynamics(np.asarray(rows.s), rows.acceleration, rows.speed_squared, rows.speed, rows.constant,
                            rows.moving)

    def inertia_sign_bisection(self, low: np.ndarray, high: np.ndarray, rows: np.ndarray, positive: np.ndarray,
                               iterations: int) -> tuple[np.ndarray, np.ndarray]:
        """Bisection (compiled) of the brackets [low_i, high_i] (N,) on the sign of row
        ``rows[i]``'s s̈ coefficient a, which is > 0 at low_i where ``positive[i]`` (else < 0):
        a midpoint with that sign replaces low_i, any other high_i; ``iterations`` halvings.
        Returns (low, high), shape (N,) each."""
        from toppbench.methods.kernels import column_sign_bisection

        return column_sign_bisection(self.breakpoints, self.mid, self.half, self.coefficients,
                                     np.ascontiguousarray(rows, dtype=np.int64), np.ascontiguousarray(low, dtype=float),
                                     np.ascontiguousarray(high, dtype=float),
                                     np.ascontiguousarray(positive, dtype=np.bool_),
                                     int(iterations))

    def tangent(self, s: np.ndarray) -> np.ndarray:
        """dq/ds from the table, shape (N, dof)."""
        from toppbench.methods.kernels import table_points

        s = np.atleast_1d(np.asarray(s, dtype=float))
        values = table_points(self.breakpoints, self.mid, self.half, self.coefficients, self.moving_coefficient,
                              self.rows, self.dof, s)
        return values[:, 5, : self.dof]
