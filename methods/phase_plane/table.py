"""Path coefficient tables: the per-piece Chebyshev interpolant of the path dynamics, and the
compiled engine's :class:`PathTable` built from it.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from toppbench.methods.phase_plane.rows import RowCoefficients
from toppbench.robots.problem import PathDynamics, PathProblem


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


@functools.lru_cache(maxsize=16)
def half_basis(degree: int, samples: int, right: bool) -> np.ndarray:
    """The Chebyshev basis (C, deg+1), read-only, of a half of a piece at its parent's first
    ``samples`` sample positions (:func:`chebyshev_matrices`) on that half (x < 0: the left
    half, else the right), in the half's own coordinate: where a halved piece is checked."""
    x = chebyshev_matrices(degree, ChebyshevDynamics.PROBES)[2][:samples]
    x = 2.0 * x[x >= 0.0] - 1.0 if right else 2.0 * x[x < 0.0] + 1.0
    basis = np.polynomial.chebyshev.chebvander(x, degree)
    basis.setflags(write=False)
    return basis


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

    PROBES = 4
    """Exact evaluations between the nodes that check a piece (its halves are checked at their
    parent's samples instead): 4, not 7, gave the same tables, bitwise, on 84 of 84 random paths
    (7 robots, 5 and 20 waypoints, seeds 10-15), from 12 % fewer samples."""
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
            low, high, coefficients, error, _ = self._fit(breakpoints[:-1], breakpoints[1:], degree)
            self._store(breakpoints, coefficients, degree)
            self.error = float(np.max(error / self._scale))
            if self.error <= accuracy:
                break
            if degree >= 96:
                raise ValueError(f"Chebyshev interpolation reached only {self.error:.1e} (degree {degree})")
            degree = min(2 * degree, 96)

    def _fit(self, low: np.ndarray, high: np.ndarray, degree: int, checks: tuple | None = None):
        """Interpolants of degree ``degree`` on the pieces [low, high] (P,), from one batch of exact
        evaluations at their nodes and, without ``checks``, their probes: (low, high, coefficients
        (P, deg+1, columns), the largest absolute error at the check points of each piece and
        column (P, columns), the exact values at the piece's samples (P, samples, columns)). Sets
        ``_scale``.

        ``checks`` (halves of failed pieces: their parent's samples are known exactly): pairs
        (pieces (I,), (basis at the check points (C, deg+1), exact values there (I, C, columns)))
        whose pieces together are every piece once; then only the nodes are evaluated."""
        inverse, probe_basis, x = chebyshev_matrices(degree, self.PROBES)
        if checks is not None:
            x = x[: degree + 1]
        mid, half = (low + high) / 2.0, (high - low) / 2.0
        values = self._exact((mid[:, None] + half[:, None] * x[None, :]).ravel()).reshape(low.size, x.size, -1)
        self.samples += values.shape[0] * values.shape[1]
        at_nodes = values[:, : degree + 1]
        # Interpolation at the nodes: coefficients by the discrete Chebyshev transform.
        coefficients = self._transform(inverse, np.ascontiguousarray(at_nodes))  # (pieces, deg+1, 5n)
        if checks is None:
            error = np.max(np.abs(self._transform(probe_basis, coefficients) - values[:, degree + 1:]), axis=1)
        else:
            error = np.empty((low.size, values.shape[2]))
            for pieces, (basis, exact) in checks:
                approx = self._transform(basis, np.ascontiguousarray(coefficients[pieces]))
                error[pieces] = np.max(np.abs(approx - exact), axis=1)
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
        return low, high, coefficients, error, values

    def _transform(self, matrix: np.ndarray, values: np.ndarray) -> np.ndarray:
        """``einsum("kj,pjm->pkm", matrix, values)``: compiled where ``compiled`` (the same sums)."""
        if self.compiled:  # the engine's kernels: the same sums, compiled
            from toppbench.methods.phase_plane.kernels.table import chebyshev_apply

            return chebyshev_apply(matrix, values)
        return np.einsum("kj,pjm->pkm", matrix, values)

    def _build_split(self, breakpoints: np.ndarray, degree: int, accuracy: float) -> None:
        low, high = breakpoints[:-1], breakpoints[1:]
        kept: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
        checks = None  # the first pieces are checked at their probes
        for _ in range(self.MAX_SPLITS + 1):
            low, high, coefficients, error, values = self._fit(low, high, degree, checks)
            good = np.max(error / self._scale, axis=1) <= accuracy
            kept.append((low[good], high[good], coefficients[good], error[good]))
            if np.all(good):
                break
            # Halve each piece that misses the accuracy; the next batch fits the halves at their
            # nodes and checks each against its parent's samples on it (no probes of its own).
            low, high, values = low[~good], high[~good], values[~good]
            middle = (low + high) / 2.0
            low, high = np.concatenate((low, middle)), np.concatenate((middle, high))
            x = chebyshev_matrices(degree, self.PROBES)[2][: values.shape[1]]
            first, count = np.arange(middle.size), middle.size
            checks = ((first, (half_basis(degree, x.size, False), values[:, x < 0.0])),
                      (first + count, (half_basis(degree, x.size, True), values[:, x >= 0.0])))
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


def path_pieces(path) -> int:
    """How many knots (uniform on [0, 1], the path smooth between them) a path with waypoints
    has: its ``knots`` where it has them (a repeated waypoint, a stop, is one knot), else one
    per waypoint."""
    knots = getattr(path, "knots", None)
    return len(knots) if knots is not None else len(path.waypoints)


# ----------------------------------------------------------------------------- the compiled table
# The compiled engine (toppbench.methods.phase_plane.integrator) evaluates the rows of a problem from ONE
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
        from toppbench.methods.phase_plane.kernels.table import table_point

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
        from toppbench.methods.phase_plane.kernels.table import table_blocks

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
        from toppbench.methods.phase_plane.kernels.mvc import mvc_of_blocks

        s = np.atleast_1d(np.asarray(s, dtype=float))
        return mvc_of_blocks(self._blocks(s), np.ascontiguousarray(limit, dtype=float))

    def mvc_acceleration(self, s: np.ndarray, limit: np.ndarray, mvc: np.ndarray) -> np.ndarray:
        """:func:`mvc_acceleration` at the samples s (N,) from the table (compiled, bitwise its
        values), with ``mvc`` (N,) the path speeds there. Shape (N,)."""
        from toppbench.methods.phase_plane.kernels.mvc import upper_of_blocks

        s = np.atleast_1d(np.asarray(s, dtype=float))
        return upper_of_blocks(self._blocks(s), np.ascontiguousarray(limit, dtype=float),
                               np.ascontiguousarray(mvc, dtype=float))

    def screened_switch_function(self, s: np.ndarray, limit: np.ndarray, mvc: np.ndarray,
                                 safety: float) -> tuple[np.ndarray, np.ndarray]:
        """The grid part of :meth:`toppbench.methods.phase_plane.switching_points.MvcAnalysis.screened_switch_function`
        (compiled, bitwise its NumPy form) on a grid s (N >= 3) with its MVC (N,): (Δ from the
        grid's own MVC, NaN where it is infinite; the points whose Δ must be the exact one)."""
        from toppbench.methods.phase_plane.kernels.mvc import screened_delta

        s = np.atleast_1d(np.asarray(s, dtype=float))
        return screened_delta(s, np.ascontiguousarray(mvc, dtype=float), self._blocks(s),
                              np.ascontiguousarray(limit, dtype=float), float(safety))

    def switch_function(self, s: np.ndarray, limit: np.ndarray, step: float,
                        mvc: np.ndarray | None = None) -> np.ndarray:
        """Δ(s) of the switching-point search at the samples s (N,) from the table (compiled);
        ``mvc`` (N,), if given, is :meth:`mvc` at s (not computed again)."""
        from toppbench.methods.phase_plane.kernels.mvc import switch_values

        s = np.atleast_1d(np.asarray(s, dtype=float))
        known = np.zeros(0) if mvc is None else np.ascontiguousarray(mvc, dtype=float)
        return switch_values(self.breakpoints, self.mid, self.half, self.coefficients, self.moving_coefficient,
                             self.rows, self.dof, np.ascontiguousarray(limit, dtype=float), s, float(step), known)

    def switch_function_at(self, limit: np.ndarray, step: float = 1e-7):
        """:meth:`switch_function` at one s, as a function of a float: for root finding, where
        the call's own overhead is most of its cost."""
        from toppbench.methods.phase_plane.kernels.mvc import switch_values

        arguments = (self.breakpoints, self.mid, self.half, self.coefficients, self.moving_coefficient, self.rows,
                     self.dof, np.ascontiguousarray(limit, dtype=float))
        empty, step = np.zeros(0), float(step)
        return lambda s: float(switch_values(*arguments, np.array([s], dtype=float), step, empty)[0])

    def acceleration_coefficient_at(self, row: int):
        """Row ``row``'s s̈ coefficient a (bitwise as :meth:`row_coefficients` gives it) as a
        function of a float s: for root finding, where the call's own overhead is most of its cost."""
        from toppbench.methods.phase_plane.kernels.table import table_column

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
        from toppbench.methods.phase_plane.kernels.table import column_sign_bisection

        return column_sign_bisection(self.breakpoints, self.mid, self.half, self.coefficients,
                                     np.ascontiguousarray(rows, dtype=np.int64), np.ascontiguousarray(low, dtype=float),
                                     np.ascontiguousarray(high, dtype=float),
                                     np.ascontiguousarray(positive, dtype=np.bool_),
                                     int(iterations))

    def tangent(self, s: np.ndarray) -> np.ndarray:
        """dq/ds from the table, shape (N, dof)."""
        from toppbench.methods.phase_plane.kernels.table import table_points

        s = np.atleast_1d(np.asarray(s, dtype=float))
        values = table_points(self.breakpoints, self.mid, self.half, self.coefficients, self.moving_coefficient,
                              self.rows, self.dof, s)
        return values[:, 5, : self.dof]
