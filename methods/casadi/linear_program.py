"""The rigid second-order transcription as a linear program, assembled numerically.

Without viscous friction every row of :func:`transcription.build` is linear in the unknowns
x = (a_0, b_1, a_1, ..., b_N−1, a_N−1, a_N) and the objective is linear, so the LP is the
constraint matrix A, the offsets g(x = 0) and the objective's gradient. This module writes
them from the scaled row coefficients (:class:`transcription.Rows`) with numpy, in the same
row and column order and with the same sparsity as the Jacobian of ``build``'s g: no symbolic
expression is built or evaluated per problem. (The symbolic route, a CasADi function of the
parameters built once per shape, cost 0.7 s to build and 10 ms per evaluation at N = 1000 on
the UR5 path; this assembly ~1 ms.)

Rows per interval k, each a linear form in (b_k, a_k, b_k+1, a_k+1) plus a constant:

``"hermite"``
    the gridpoint row ``m s̈ + n b + r`` at each knot; the control values
    ``c1 = (−5 g0 + 18 g⅓ − 9 g⅔ + 2 g1)/6`` and ``c2 = (2 g0 − 9 g⅓ + 18 g⅔ − 5 g1)/6`` with
    g at the fractions ⅓, ⅔ through the cubic Hermite's value and slope
    (:func:`transcription.hermite_point`, whose weights are linear in the four unknowns).
``"quadratic"``
    the N equality rows ``b_k+1 − b_k − h (a_k + a_k+1) = 0``, the gridpoint rows and the
    control value ``2 g½ − (g0 + g1)/2``.

b_0 and b_N are the boundary speeds squared: their terms go into the constants.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from toppbench.methods.casadi import transcription


@dataclass(frozen=True)
class LinearRows:
    """Rows ``coefficients · (b_k, a_k, b_k+1, a_k+1) + constant`` of one block of the LP.

    ``coefficients`` shape (4, K, rows), ``constant`` shape (K, rows): K = N for interval rows.
    """

    coefficients: np.ndarray
    constant: np.ndarray


@dataclass(frozen=True)
class Structure:
    """The sparsity of A for one shape (scheme, rows per point, N), in compressed-column form.

    ``order`` maps the coefficients, in the order :func:`_values` lists them, to the CSC
    nonzeros: ``data = values[order]``.
    """

    shape: tuple[int, int]
    column_starts: np.ndarray
    row_indices: np.ndarray
    order: np.ndarray


@dataclass(frozen=True)
class LinearProgram:
    """min cost·x subject to lower <= A x <= upper and lbx <= x <= ubx.

    ``values`` are A's nonzeros in :attr:`Structure` order, shape (nnz,); ``lower``, ``upper``
    shape (rows,); ``cost`` shape (2N,).
    """

    structure: Structure
    values: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    cost: np.ndarray


def _point_weights(t: float) -> np.ndarray:
    """Weights of (b_0, h a_0, b_1, h a_1) in the cubic Hermite's value (row 0) and h·slope/2 (row 1) at t."""
    (h00, h10, h01, h11), (d00, d10, d01, d11) = transcription.hermite_basis(t)
    return np.array([[h00, 2 * h10, h01, 2 * h11], [d00 / 2, d10, d01 / 2, d11]])


def _hermite_interior(block: tuple[np.ndarray, ...], h: np.ndarray, t: float) -> LinearRows:
    """The row ``m s̈ + n b + r`` at s_k + t h_k, through the Hermite interpolant, shape (4, N, rows)."""
    inertia, quadratic, offset = block
    value, slope = _point_weights(t)
    # Unknowns (b_k, a_k, b_k+1, a_k+1): the value's a-weights carry h, s̈'s b-weights 1/h.
    ones = np.ones_like(h)
    value_scale = np.stack([ones, h, ones, h])
    slope_scale = np.stack([1.0 / h, ones, 1.0 / h, ones])
    coefficients = (quadratic[None] * (value[:, None] * value_scale)[:, :, None]
                    + inertia[None] * (slope[:, None] * slope_scale)[:, :, None])
    return LinearRows(coefficients, offset)


def _knot_rows(knots: tuple[np.ndarray, ...]) -> tuple[LinearRows, LinearRows]:
    """The gridpoint rows as forms in the interval's (b_k, a_k, b_k+1, a_k+1): left end, right end."""
    inertia, quadratic, offset = knots
    zero = np.zeros_like(inertia[:-1])
    left = LinearRows(np.stack([quadratic[:-1], inertia[:-1], zero, zero]), offset[:-1])
    right = LinearRows(np.stack([zero, zero, quadratic[1:], inertia[1:]]), offset[1:])
    return left, right


def _combine(weights: tuple[float, ...], parts: tuple[LinearRows, ...]) -> LinearRows:
    coefficients = sum(w * p.coefficients for w, p in zip(weights, parts))
    constant = sum(w * p.constant for w, p in zip(weights, parts))
    return LinearRows(np.asarray(coefficients), np.asarray(constant))


def control_rows(rows: transcription.Rows, scheme: str) -> tuple[LinearRows, ...]:
    """The interior (Bernstein control value) rows of each interval, one block per control value."""
    h = np.diff(rows.s)
    left, right = _knot_rows(rows.knots)
    if scheme == "hermite":
        third = _hermite_interior(rows.inner[0], h, 1.0 / 3.0)
        two_thirds = _hermite_interior(rows.inner[1], h, 2.0 / 3.0)
        parts = (left, third, two_thirds, right)
        return (_combine((-5 / 6, 18 / 6, -9 / 6, 2 / 6), parts), _combine((2 / 6, -9 / 6, 18 / 6, -5 / 6), parts))
    inertia, quadratic, offset = rows.inner[0]
    hh = h[:, None]
    # g½ = m (a_k + a_k+1)/2 + n (b_k + h (3 a_k + a_k+1)/4) + r
    middle = LinearRows(np.stack([quadratic, inertia / 2 + quadratic * 3 * hh / 4, np.zeros_like(quadratic),
                                  inertia / 2 + quadratic * hh / 4]), offset)
    return (_combine((2.0, -0.5, -0.5), (middle, left, right)),)


def _columns(grid: int) -> tuple[np.ndarray, np.ndarray]:
    """Column of b_k (−1 where b_k is a boundary constant) and of a_k, k = 0..N."""
    b_column = np.full(grid + 1, -1)
    b_column[1:grid] = np.arange(1, 2 * grid - 1, 2)
    a_column = np.concatenate((np.arange(0, 2 * grid - 1, 2), [2 * grid - 1]))
    return b_column, a_column


def _entries(scheme: str, rows_count: int, grid: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(row, column, keep) of every coefficient in :func:`_values` order; ``keep`` false where the
    unknown is a boundary b (its term goes into the constant)."""
    b_column, a_column = _columns(grid)
    k = np.arange(grid)
    # (4, N): columns of (b_k, a_k, b_k+1, a_k+1) per interval
    interval_columns = np.stack([b_column[k], a_column[k], b_column[k + 1], a_column[k + 1]])
    row_parts, column_parts = [], []
    start = 0
    if scheme == "quadratic":
        row_parts.append(np.broadcast_to(k, (4, grid)).ravel())
        column_parts.append(interval_columns.ravel())
        start = grid
    # Gridpoint rows: b_k and a_k of knot k, row index start + k*rows + j.
    knot = np.arange(grid + 1)
    j = np.arange(rows_count)
    knot_rows = start + knot[:, None] * rows_count + j[None, :]
    row_parts += [np.broadcast_to(knot_rows, (2, grid + 1, rows_count)).ravel()]
    column_parts += [np.broadcast_to(np.stack([b_column, a_column])[:, :, None], (2, grid + 1, rows_count)).ravel()]
    start += (grid + 1) * rows_count
    for _ in range(1 if scheme == "quadratic" else 2):
        interval_rows = start + k[:, None] * rows_count + j[None, :]
        row_parts.append(np.broadcast_to(interval_rows, (4, grid, rows_count)).ravel())
        column_parts.append(np.broadcast_to(interval_columns[:, :, None], (4, grid, rows_count)).ravel())
        start += grid * rows_count
    row, column = np.concatenate(row_parts), np.concatenate(column_parts)
    return row, column, column >= 0


@lru_cache(maxsize=32)
def structure(scheme: str, rows_count: int, grid: int) -> Structure:
    """The (cached) sparsity of A for this shape."""
    row, column, keep = _entries(scheme, rows_count, grid)
    controls = 1 if scheme == "quadratic" else 2
    count = (grid if scheme == "quadratic" else 0) + rows_count * (grid + 1 + controls * grid)
    kept = np.flatnonzero(keep)
    order = kept[np.lexsort((row[kept], column[kept]))]
    starts = np.searchsorted(column[order], np.arange(2 * grid + 1))
    return Structure((count, 2 * grid), starts, row[order], order)


def _values(rows: transcription.Rows, scheme: str, start_b: float, end_b: float
            ) -> tuple[np.ndarray, np.ndarray]:
    """Every coefficient in :func:`_entries` order (boundary-b ones included) and the row constants g(x = 0)."""
    grid = rows.s.size - 1
    h = np.diff(rows.s)
    inertia, quadratic, offset = rows.knots
    values, constants = [], []
    if scheme == "quadratic":
        values.append(np.stack([-np.ones(grid), -h, np.ones(grid), -h]).ravel())
        equality = np.zeros(grid)
        equality[0] -= start_b
        equality[-1] += end_b
        constants.append(equality)
    values.append(np.stack([quadratic, inertia]).ravel())
    knot_constant = offset.copy()
    knot_constant[0] += quadratic[0] * start_b
    knot_constant[-1] += quadratic[-1] * end_b
    constants.append(knot_constant.ravel())
    for block in control_rows(rows, scheme):
        values.append(block.coefficients.ravel())
        constant = block.constant.copy()
        constant[0] += block.coefficients[0, 0] * start_b
        constant[-1] += block.coefficients[2, -1] * end_b
        constants.append(constant.ravel())
    return np.concatenate(values), np.concatenate(constants)


def cost(s: np.ndarray) -> np.ndarray:
    """Gradient of −∫ b ds of the interpolant over x, shape (2N,)."""
    grid = s.size - 1
    h = np.diff(s)
    left = np.concatenate(([0.0], h))  # h_k−1 at knot k (0 at k = 0)
    right = np.concatenate((h, [0.0]))  # h_k at knot k (0 at k = N)
    b_column, a_column = _columns(grid)
    gradient = np.zeros(2 * grid)
    inner = slice(1, grid)
    gradient[b_column[inner]] = -(left[inner] + right[inner]) / 2.0
    gradient[a_column] = -(right**2 - left**2) / 6.0
    return gradient


def linear_program(transcribed: transcription.Transcription) -> LinearProgram:
    """The LP of a rigid transcription (``hermite`` or ``quadratic``): A, its row bounds, the cost."""
    rows = transcribed.rows
    if rows.viscous:
        raise ValueError("viscous friction makes the rows nonlinear: not a linear program")
    grid = transcribed.grid
    shape = structure(transcribed.scheme, rows.knots[0].shape[1], grid)
    values, constants = _values(rows, transcribed.scheme, transcribed.start_speed**2, transcribed.end_speed**2)
    return LinearProgram(shape, values[shape.order], transcribed.lbg - constants, transcribed.ubg - constants,
                         cost(rows.s))
